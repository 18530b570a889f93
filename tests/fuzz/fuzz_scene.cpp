// libFuzzer target: any bytes as a scene file, plus the first line as a --set override. The
// parser must either accept or throw SceneError: no crash, no hang, no sanitizer report.
#include <cstddef>
#include <cstdint>
#include <string>

#include "model/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> overrides;
  const auto newline = text.find('\n');
  if (newline != std::string::npos && text.rfind("#set ", 0) == 0) overrides.push_back(text.substr(5, newline - 5));
  try {
    const chainsim::Scene scene = chainsim::parse_scene(text, "fuzz", overrides);
    (void)chainsim::sample_times(scene);
  } catch (const chainsim::SceneError&) {
  }
  return 0;
}
