// A scene read: the text parsed (model/scene_toml.hpp), its sweeps expanded into members
// (scene_sweep.cpp), each section read, finished and checked (scene_sections.hpp), in this order.
#include "model/scene.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <exception>
#include <functional>

#include "model/scene_sections.hpp"
#include "model/scene_sweep.hpp"
#include "model/scene_toml.hpp"

namespace chainsim {
namespace {

using namespace detail;

// A scene is a few kB; 1 MiB still holds an explicit 100000-member sweep list. The cap bounds
// the parse (toml++ is linear: ~0.3 s for 1 MiB of list) and the depth of the tree it builds.
constexpr std::size_t kMaxSceneBytes = std::size_t(1) << 20;
// toml++ builds, walks and destroys its tree recursively, and dotted keys (a.a.a... = 1) nest
// tables without the 256 limit: 1 MiB of them is 5e5 levels, ~30 MB of stack (over 256 MB under
// ASan). The parse runs on a thread whose stack is reserved that large (touched pages only).
constexpr std::size_t kParserStack = std::size_t(1) << 30;

// Runs f on a thread with a stack of `bytes` (reserved, touched as used); on the caller's
// thread if none can be made.
void on_big_stack(std::size_t bytes, const std::function<void()>& f) {
  struct Job {
    const std::function<void()>* f;
    std::exception_ptr error;
  } job{&f, nullptr};
  pthread_attr_t attr;
  pthread_t thread;
  const bool made = pthread_attr_init(&attr) == 0 && pthread_attr_setstacksize(&attr, bytes) == 0 &&
                    pthread_create(
                        &thread, &attr,
                        [](void* p) -> void* {
                          auto* j = static_cast<Job*>(p);
                          try {
                            (*j->f)();
                          } catch (...) {
                            j->error = std::current_exception();
                          }
                          return nullptr;
                        },
                        &job) == 0;
  pthread_attr_destroy(&attr);
  if (!made) return f();
  pthread_join(thread, nullptr);
  if (job.error) std::rethrow_exception(job.error);
}

Scene parse_here(const std::string& text, const std::string& origin, const std::vector<std::string>& overrides,
                 const SceneFiles& files) {
  std::size_t size = text.size();
  for (const auto& o : overrides) size += o.size();
  if (size > kMaxSceneBytes)
    throw SceneError(
        fmt::format("{}: {} bytes{}; a scene is at most 1 MiB ({} bytes): sweep with "
                    "{{ log = [a, b], count = n }} rather than long lists",
                    escaped(origin), size, overrides.empty() ? "" : " with its --set values", kMaxSceneBytes));
  if (const std::size_t bad = invalid_utf8(text); bad != std::string::npos)
    throw SceneError(fmt::format("{}: not valid UTF-8 (byte {}); a scene file is UTF-8 text", escaped(origin), bad));
  Sources sources;
  const QuotedAsWritten quoted(sources);
  std::deque<std::string> texts;  // the --set documents, which the nodes' sources point into
  toml::table root;
  try {
    root = toml::parse(std::string_view(text), std::string_view(origin));
  } catch (const toml::parse_error& e) {
    parse_failed(e, text, origin, "");
  }
  sources.add(root, text);
  check_numbers(root, {}, sources);
  SetKeys set_keys;
  for (const auto& o : overrides) set_override(root, o, texts, sources, set_keys);
  reject_unknown(root, "", set_keys);

  Reader read(root);
  Scene scene;
  scene.text = text;
  for (const auto& o : overrides) scene.text += "\n# --set " + o;

  Stiffness stiffness;
  stiffness.has_b = read.find("chain", "b"), stiffness.has_eta = read.find("chain", "eta");
  stiffness.has_material = read.find("chain", "material");
  if (int(stiffness.has_b) + int(stiffness.has_eta) + int(stiffness.has_material) > 1)
    fail("chain", "", "give only one of b, eta and [chain.material]");

  const Sweeps sweeps = read_sweeps(read, scene.swept);
  Models models = read_models(read, read.find("kick", "v_i"), files);
  if (!models.profile.file.empty()) scene.input_files.emplace_back("chain.profile.file", models.profile.file);
  if (!models.initial.file.empty()) scene.input_files.emplace_back("initial.file", models.initial.file);
  if (!models.initial.text_file.empty()) scene.input_files.emplace_back("initial.text_file", models.initial.text_file);
  scene.warnings.insert(scene.warnings.end(), models.warnings.begin(), models.warnings.end());
  if (!read.find("integrator", "dt")) fail("integrator.dt", "", "missing: the time step");

  scene.run.max_members =
      long(read.integer("run", "max_members", scene.run.max_members, 1, 1e12, "must be a whole number from 1 to 1e12"));
  double count = 1;
  for (const auto& s : sweeps) count *= double(s.second.size());
  if (count > double(scene.run.max_members))
    fail("run.max_members", read.text("run", "max_members", double(scene.run.max_members)),
         fmt::format("the sweeps make {} members; raise run.max_members to run them", count));

  if (stiffness.has_material) stiffness.material_b = material_hertz_b(read);
  expand_members(read, sweeps, long(count), stiffness, models, scene);
  read_run(read, scene);
  check_step_counts(read, scene);
  check_drive_start(read, scene);
  place_drive_switches(read, scene);
  read_observe(read, scene);
  scene.output_path = read.string("output", "path", "");
  return scene;
}

}  // namespace

Scene parse_scene(const std::string& text, const std::string& origin, const std::vector<std::string>& overrides,
                  const SceneFiles& files) {
  Scene scene;
  // The tree is built, read and destroyed on the big stack (see kParserStack).
  on_big_stack(kParserStack, [&] { scene = parse_here(text, origin, overrides, files); });
  return scene;
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides, const SceneFiles& files) {
  // Checked on the opened file, opened without blocking: a FIFO or a device would wait for ever.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) throw SceneError(fmt::format("{}: cannot open scene file: {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw SceneError(fmt::format("{}: not a regular file (a directory, FIFO or device): give a scene file", path));
  }
  std::string text;
  char chunk[1 << 14];
  ssize_t n = 0;
  while ((n = ::read(fd, chunk, sizeof chunk)) > 0 || (n < 0 && errno == EINTR))
    if (n > 0) text.append(chunk, std::size_t(n));
  const int err = errno;
  ::close(fd);
  if (n < 0) throw SceneError(fmt::format("{}: cannot read scene file: {}", path, std::strerror(err)));
  return parse_scene(text, path, overrides, files);
}

bool DampingSpec::onsite_at(int grain) const {
  if (onsite_values) return grain >= 0 && grain < int(onsite_values->size()) && (*onsite_values)[grain] > 0;
  if (!(onsite > 0)) return false;
  return !onsite_grains || std::binary_search(onsite_grains->begin(), onsite_grains->end(), grain);
}

double DampingSpec::onsite_gamma(int grain) const {
  if (onsite_values) return grain >= 0 && grain < int(onsite_values->size()) ? (*onsite_values)[grain] : 0.0;
  return onsite_at(grain) ? onsite : 0.0;
}

std::vector<double> sample_times(const Scene& scene) {
  const RunSpec& run = scene.run;
  std::vector<double> times;
  const long n = long(std::floor(run.t_end / run.sample_every * (1 + 1e-12)));
  for (long k = 1; k <= n; ++k) times.push_back(double(k) * run.sample_every);
  times.insert(times.end(), scene.observe.snapshots.begin(), scene.observe.snapshots.end());
  times.push_back(run.t_end);
  std::sort(times.begin(), times.end());
  std::vector<double> unique;
  for (double t : times)
    if (t > 0 && (unique.empty() || t - unique.back() > 1e-12 * run.t_end)) unique.push_back(t);
  if (unique.empty() || unique.back() < run.t_end) unique.push_back(run.t_end);
  return unique;
}

}  // namespace chainsim
