// Shared test helpers: scenes from inline TOML, runs on each enabled backend compared output by
// output, and the chainsim binary run as a user would (start, signal, finish).
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Kokkos_Core.hpp>
#include <catch2/catch.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "chainsim_config.hpp"
#include "ensemble/laws.hpp"
#include "ensemble/run.hpp"
#include "execution_spaces.hpp"
#include "io/scene_files.hpp"
#include "model/scene.hpp"
#include "skip.hpp"

namespace chainsim::test {

// A fresh directory under /tmp (chainsim-PREFIX-XXXXXX), removed with everything in it.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix) {
    std::string tmpl = (std::filesystem::temp_directory_path() / ("chainsim-" + prefix + "-XXXXXX")).string();
    REQUIRE(mkdtemp(tmpl.data()) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// Built with -fsanitize=address (the asan preset): some limits (ulimit -v) cannot hold then.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool address_sanitizer = true;
#else
constexpr bool address_sanitizer = false;
#endif

// Runs a shell command and returns its exit status (-1 if it did not exit normally).
inline int exit_status(const std::string& command) {
  const int raw = std::system(command.c_str());
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}

// The chainsim binary the CLI cases run: this build's, or CHAINSIM_TEST_BINARY (to run the same
// cases against another build, e.g. an older commit).
inline std::string cli_binary() {
  const char* other = std::getenv("CHAINSIM_TEST_BINARY");
  return other && *other ? other : CHAINSIM_BINARY;
}

// Runs `chainsim ARGS` (the binary of this build) with its output redirected as `redirect` says.
inline int chainsim_exit(const std::string& args, const std::string& redirect = "> /dev/null 2>&1") {
  return exit_status(cli_binary() + " " + args + " " + redirect);
}

// The smallest complete scene (50 grains, one kick, ten steps): the scene tests' base.
inline constexpr const char* minimal_scene = R"(
[chain]
grains = 50
[kick]
v_i = 1.0
[integrator]
dt = 1e-3
[run]
t_end = 0.01
)";

inline Scene scene_from(const std::string& toml, const std::vector<std::string>& sets = {}) {
  return parse_scene(toml, "test-scene", sets, scene_file_readers());
}

// The one-line error of a scene with `sets` applied, or "" where it loads.
inline std::string scene_error(const std::vector<std::string>& sets, const std::string& toml = minimal_scene) {
  try {
    (void)scene_from(toml, sets);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

// A number as TOML reads it back exactly.
inline std::string number(double x) {
  std::ostringstream out;
  out.precision(17);
  out << x;
  std::string s = out.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

// A horizontal chain at rest, one member, the given integrator; the chain models are set on the
// returned scene's member afterwards. `observe` is appended to [observe] as it is.
inline Scene horizontal_scene(int grains, const std::string& method, double dt, double t_end,
                              const std::string& observe, double v_i = 0, const std::string& precision = "double") {
  return scene_from("[chain]\ngrains = " + std::to_string(grains) + "\ngravity = 0.0\n[kick]\nv_i = " + number(v_i) +
                    "\n[integrator]\nmethod = \"" + method + "\"\nprecision = \"" + precision +
                    "\"\ndt = " + number(dt) + "\n[run]\nt_end = " + number(t_end) + "\n[observe]\n" + observe + "\n");
}

// The driven chain of the drive tests: a horizontal FPUT chain (k1 = 1, k2 = 0.3, k3 = 0.5) of 40
// grains between two walls, driven as `drives` says ([drive] or [[drive]] tables, as TOML), on
// `method` at `dt` (a TOML value: one, or a list that sweeps), to t = 30, its energy sampled every 1.
inline Scene fput_between_walls(const std::string& drives, const std::string& method, const std::string& dt) {
  return scene_from(
      "[chain]\ngrains = 40\ngravity = 0.0\npotential = \"fput\"\ntop = \"wall\"\nbottom = \"wall\"\n"
      "[chain.fput]\nk1 = 1.0\nk2 = 0.3\nk3 = 0.5\n" +
      drives + "[integrator]\nmethod = \"" + method + "\"\ndt = " + dt +
      "\n[run]\nt_end = 30.0\nsample_every = 1.0\n[observe]\nenergy = true\n");
}

// Snapshot k of member m (the M x K x N_max layout of RunResults), grain i.
struct Snapshots {
  const RunResults& r;
  std::size_t K, N;
  explicit Snapshots(const RunResults& results)
      : r(results),
        K(results.snapshot_request.size()),
        N(results.snapshot_velocity.size() / (results.member_count() * results.snapshot_request.size())) {}
  double v(int m, std::size_t k, int i) const { return r.snapshot_velocity[(m * K + k) * N + i]; }
  double psi(int m, std::size_t k, int i) const { return r.snapshot_displacement[(m * K + k) * N + i]; }
  double t(int m, std::size_t k) const { return r.snapshot_time(m, k); }
};

// The worst |/energy/drift| of member m over the record: the balance (E + D - W - E(0)) / E(0)
// (over max(E(0), E + D) with a drive) where a member has losses or a drive.
inline double worst_balance(const RunResults& r, int m = 0) {
  double worst = 0;
  for (std::size_t k = 0; k < r.energy_drift.cols; ++k) worst = std::max(worst, std::abs(r.energy_drift(m, k)));
  return worst;
}

// The paper's chain (runs/paper-fig2.toml): N = 2000, t_end = 20 takes the leading peak past
// grain 1700, so the default window [20, 1500] is fully used. An explicit dt, so that chains of
// any length (--set chain.grains) take the same steps (dt = "auto" depends on the deepest contact).
inline constexpr const char* paper_chain = R"(
  [chain]
  grains = 2000
  diameter = 100.0
  mass = 1.0
  b = 5657.0
  p = 1.5
  gravity = 1.0
  [kick]
  v_i = 0.01
  [integrator]
  method = "gear4"
  dt = 5e-4
  [run]
  t_end = 20.0
  [observe]
  leading_peak = true)";

// Host backends compiled into this Kokkos, by run_scene_on's names.
inline std::vector<std::string> host_backends() {
  std::vector<std::string> b;
#if CHAINSIM_KERNELS_ON_SERIAL
  b.push_back("serial");
#endif
#if CHAINSIM_KERNELS_ON_OPENMP
  b.push_back("openmp");
#endif
#if CHAINSIM_KERNELS_ON_THREADS
  b.push_back("threads");
#endif
  return b;
}

// Bitwise equality where NaN (no value) equals NaN.
inline bool same_value(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// How many entries differ (same_value); -1 when the sizes differ.
inline int count_differences(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return -1;
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += !same_value(a[i], b[i]);
  return n;
}

inline double relative_difference(double a, double b) {
  return std::abs(a - b) / std::max(std::abs(a), std::abs(b));
}

// The results of two runs that are arrays of reals, each handed to compare(name, x, y, count):
// count is true for the two that count grains (a threshold crossed), which a tolerance may
// allow one grain of. One list for every comparison of two runs.
template <class Compare>
void for_each_real_output(const RunResults& a, const RunResults& b, Compare compare) {
  compare("peaks/value", a.peak_value.data, b.peak_value.data, false);
  compare("peaks/time", a.peak_time.data, b.peak_time.data, false);
  compare("pulse/max_compression", a.max_compression.data, b.max_compression.data, false);
  compare("pulse/displacement", a.pulse_displacement.data, b.pulse_displacement.data, false);
  compare("energy/time", a.energy_time.data, b.energy_time.data, false);
  compare("energy/total", a.energy_total.data, b.energy_total.data, false);
  compare("energy/drift", a.energy_drift.data, b.energy_drift.data, false);
  compare("drive/work", a.drive_work.data, b.drive_work.data, false);
  compare("front/time", a.front_time.data, b.front_time.data, false);
  compare("front/grain", a.front_grain.data, b.front_grain.data, true);
  compare("front/window_grains", a.window_grains.data, b.window_grains.data, true);
  compare("snapshots/time", a.snapshot_time.data, b.snapshot_time.data, false);
  compare("snapshots/velocity", a.snapshot_velocity, b.snapshot_velocity, false);
  compare("snapshots/displacement", a.snapshot_displacement, b.snapshot_displacement, false);
  compare("snapshots/acceleration", a.snapshot_acceleration, b.snapshot_acceleration, false);
  compare("series/time", a.series_time.data, b.series_time.data, false);
  compare("series/displacement", a.series_displacement, b.series_displacement, false);
  compare("series/velocity", a.series_velocity, b.series_velocity, false);
  compare("series/acceleration", a.series_acceleration, b.series_acceleration, false);
  compare("series/kinetic_energy", a.series_kinetic, b.series_kinetic, false);
  compare("series/potential_energy", a.series_potential, b.series_potential, false);
}

// Every result of two runs, bitwise (NaN equals NaN): "name: k of n differ" for each output that
// differs, empty when none does. Wall time and provenance are no results, and neither is
// grain_steps: a work estimate (trapezoids over each stretch of steps), so a stop mid-sample
// and its resume add it up in other pieces.
inline std::string differing_outputs(const RunResults& a, const RunResults& b) {
  std::string out;
  auto compare = [&](const char* name, const std::vector<double>& x, const std::vector<double>& y, bool = false) {
    const int n = count_differences(x, y);
    if (n != 0)
      out += std::string(name) + ": " +
             (n < 0 ? "sizes differ" : std::to_string(n) + " of " + std::to_string(x.size())) + " differ; ";
  };
  auto numbers = [](const auto& v) { return std::vector<double>(v.begin(), v.end()); };
  for_each_real_output(a, b, compare);
  compare("status/code", numbers(a.status_code), numbers(b.status_code));
  compare("status/step", numbers(a.status_step), numbers(b.status_step));
  compare("status/time", a.status_time, b.status_time);
  if (a.status_message != b.status_message) out += "status/message differs; ";
  if (a.complete != b.complete) out += "complete differs; ";
  return out;
}

// Two runs of one scene on a host space and a device space: each output normwise within
// steps * 16 eps of its largest magnitude. A step rounds each grain's force and update within a
// few eps of the host's (the device bounds of tests/kernels/test_device_math.cpp: at most 8 eps of
// their scale); the differences add up over the steps at most linearly while the motion is stable
// (an unstable member stops on both alike: the status is compared exactly). Front and window
// counts are thresholds crossed: within one grain.
inline std::string outputs_beyond_device_bound(const RunResults& a, const RunResults& b) {
  std::int64_t steps = 1;
  for (auto s : a.status_step) steps = std::max<std::int64_t>(steps, s);
  const double tolerance = 16 * std::numeric_limits<double>::epsilon() * double(steps);
  std::string out;
  auto compare = [&](const char* name, const std::vector<double>& x, const std::vector<double>& y,
                     double absolute = 0) {
    if (x.size() != y.size()) {
      out += std::string(name) + ": sizes differ; ";
      return;
    }
    double largest = 0;
    for (double v : y)
      if (std::isfinite(v)) largest = std::max(largest, std::abs(v));
    int n = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (std::isnan(x[i]) != std::isnan(y[i]) ||
          (!std::isnan(x[i]) && !(std::abs(x[i] - y[i]) <= std::max(absolute, tolerance * largest))))
        ++n;
    if (n != 0) out += std::string(name) + ": " + std::to_string(n) + " of " + std::to_string(x.size()) + " beyond; ";
  };
  auto numbers = [](const auto& v) { return std::vector<double>(v.begin(), v.end()); };
  for_each_real_output(a, b, [&](const char* name, const auto& x, const auto& y, bool count) {
    compare(name, x, y, count ? 1.0 : 0.0);
  });
  if (count_differences(numbers(a.status_code), numbers(b.status_code)) != 0) out += "status/code differs; ";
  if (count_differences(numbers(a.status_step), numbers(b.status_step)) != 0) out += "status/step differs; ";
  if (a.complete != b.complete) out += "complete differs; ";
  return out;
}

// Two runs that must agree (a resume and the whole run, two backends, two thread counts):
// bitwise, where both ran on host spaces or on the same space; within the device bound above
// where one ran on a device space and the other on the host.
inline void require_same(const RunResults& a, const RunResults& b) {
  const bool across = a.backend != b.backend && (is_device_backend(a.backend) || is_device_backend(b.backend));
  const std::string differences = across ? outputs_beyond_device_bound(a, b) : differing_outputs(a, b);
  INFO((across ? "host against device (" + a.backend + ", " + b.backend + "): " : std::string()) << differences);
  CHECK(differences.empty());
}

// Which of the build's family lists a backend's kernels come from (ensemble/laws.hpp): the
// build's own space has every family it builds, the other host spaces (Serial) the cover.
inline SpaceRole role_of(const std::string& backend) {
  return backend == CHAINSIM_BACKEND_NAME ? SpaceRole::Own : SpaceRole::OtherHost;
}

// The scene with only the members whose kernel family and precision this build compiles on each
// of `backends` (elsewhere a run refuses them), its text naming the families kept (cached_run's
// key) and the precisions.
inline Scene members_built_on(Scene scene, const std::vector<std::string>& backends) {
  std::vector<MemberSpec> kept;
  std::vector<bool> family_kept(kFamilyCount, false);
  for (const MemberSpec& m : scene.members) {
    const int f = family_of(m, scene.run.grain_masses_always);
    bool built = precision_built(m.precision);
    for (const std::string& b : backends) built = built && (f < 0 || family_built(f, role_of(b)));
    if (!built) continue;
    kept.push_back(m);
    if (f >= 0) family_kept[f] = true;
  }
  if (kept.size() == scene.members.size()) return scene;
  scene.members = kept;
  scene.text += "\n# tests: the members of the families";
  for (int f = 0; f < kFamilyCount; ++f)
    if (family_kept[f]) scene.text += std::string(" ") + kFamilies[f].name;
  scene.text += std::string(" in ") + CHAINSIM_PRECISIONS_OPTION;
  return scene;
}

// The scene on Kokkos::Serial-or-whatever `backend` names, once per process and scene text: the
// kernel tests compare every backend with it, and a templated test's Serial instance reuses it.
inline const RunResults& cached_run(const std::string& backend, const Scene& scene) {
  static std::map<std::pair<std::string, std::string>, RunResults> runs;
  const auto key = std::make_pair(backend, scene.text + "\n# members " + std::to_string(scene.members.size()));
  auto it = runs.find(key);
  if (it == runs.end()) it = runs.emplace(key, run_scene_on(backend, scene)).first;
  return it->second;
}

// ---- The chainsim binary as a user runs it ----

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline int lines(const std::string& s) { return int(std::count(s.begin(), s.end(), '\n')); }

struct Outcome {
  int status = -1;         // exit status, 128 + n when signal n ended it
  int signal = 0;          // that signal (0: it exited)
  bool timed_out = false;  // killed by the caller's limit
  std::string err;         // stderr, where it was captured
  double seconds = 0;
  // The non-empty lines of stderr.
  std::vector<std::string> err_lines() const {
    std::vector<std::string> out;
    std::istringstream in(err);
    for (std::string line; std::getline(in, line);)
      if (line.find_first_not_of(" \t\r") != std::string::npos) out.push_back(line);
    return out;
  }
};

// Starts `sh -c "PREFIX chainsim ARGS REDIRECT"` in a process group of its own (PREFIX default
// "exec", so the pid is chainsim's and a signal sent to it reaches chainsim).
inline pid_t start_cli(const std::string& args, const std::string& redirect = "2>/dev/null",
                       const std::string& prefix = "") {
  const std::string cmd = (prefix.empty() ? "exec" : prefix) + " " + cli_binary() + " " + args + " " + redirect;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setpgid(0, 0);
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

// Waits for a start_cli; after `limit` its process group is killed (a hang fails the case instead
// of stalling the suite). `err_file`, when given, is read into Outcome::err and removed.
inline Outcome finish_cli(pid_t pid, std::chrono::milliseconds limit = std::chrono::hours(1),
                          const std::string& err_file = "") {
  const auto t0 = std::chrono::steady_clock::now();
  Outcome o;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() - t0 > limit) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      o.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  o.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + o.signal;
  if (!err_file.empty()) {
    o.err = slurp(err_file);
    std::remove(err_file.c_str());
  }
  return o;
}

// Runs `chainsim ARGS` to the end with stderr captured (in `err_file`, a fresh name by default).
inline Outcome run_cli(const std::string& args, const std::string& prefix = "",
                       std::chrono::milliseconds limit = std::chrono::seconds(120)) {
  static int calls = 0;
  const std::string err_file = (std::filesystem::temp_directory_path() /
                                ("chainsim-stderr-" + std::to_string(::getpid()) + "-" + std::to_string(++calls)))
                                   .string();
  const Outcome o = finish_cli(start_cli(args, "2> " + err_file + " > /dev/null", prefix), limit, err_file);
  if (o.timed_out) FAIL_CHECK("chainsim " << args << ": still running after " << limit.count() / 1000 << " s (a hang)");
  return o;
}

// Waits (at most `limit`) until `f` holds; whether it does.
template <class F>
bool wait_for(F f, std::chrono::milliseconds limit = std::chrono::milliseconds(60000)) {
  for (auto t0 = std::chrono::steady_clock::now(); std::chrono::steady_clock::now() - t0 < limit;) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return f();
}

}  // namespace chainsim::test
