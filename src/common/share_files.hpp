// Files chainsim ships beside its binaries (plot scripts, scenes): PREFIX/share/chainsim/NAME for
// an installed binary in PREFIX/bin, BUILD/share/chainsim/NAME for one in a build tree (CMake
// copies runs/ there). Found from the running executable's own path, so an installed or moved
// chainsim never reads the source tree it was built from.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace chainsim {

inline std::filesystem::path own_executable() {
  std::error_code ec;
  std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find my own executable (/proc/self/exe): " + ec.message());
  return exe;
}

inline std::string share_file(const std::string& name) {
  const std::filesystem::path bin = own_executable().parent_path();
  for (const auto& dir : {bin.parent_path() / "share" / "chainsim", bin / "share" / "chainsim"})
    if (std::filesystem::exists(dir / name)) return (dir / name).string();
  throw std::runtime_error("cannot find " + name + " in " + (bin.parent_path() / "share" / "chainsim").string() +
                           " or " + (bin / "share" / "chainsim").string() + " (an incomplete install?)");
}

}  // namespace chainsim
