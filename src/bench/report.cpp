// The bench's report (bench/report.hpp): table, checks, targets, JSON, plot.
#include "bench/report.hpp"

#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "chainsim_config.hpp"
#include "bench/plain_loops.hpp"
#include "common/process.hpp"
#include "common/revision.hpp"
#include "common/share_files.hpp"
#include "io/json.hpp"
#include "io/posix_files.hpp"

extern char** environ;

namespace chainsim {
namespace bench {
namespace {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

std::string today() {
  const std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M %Z", std::localtime(&t));
  return buf;
}

// The plain "three" hertz loop (or pow-libm for general p) of the same grains, precision and
// thread count: what a kernel row's speed-up is against.
const Row* plain_for(const std::vector<Row>& rows, const Row& k) {
  const std::string law = k.law == "hertz" ? "hertz" : "pow-libm";
  for (const Row& r : rows)
    if (r.kind == "plain" && r.variant == "three" && r.law == law && r.real == k.real && r.grains == k.grains &&
        r.group == k.group)
      return &r;
  if (law == "pow-libm")  // only double has a libm row: compare float against it too
    for (const Row& r : rows)
      if (r.kind == "plain" && r.variant == "three" && r.law == law && r.grains == k.grains && r.group == k.group)
        return &r;
  return nullptr;
}

std::string kokkos_version() {
  return fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, KOKKOS_VERSION / 100 % 100, KOKKOS_VERSION % 100);
}

// The chain models of one group against the paper's chain measured in the same run (gear4, the
// same M, N, precision and observer): one line per model, both precisions side by side.
void print_models(std::ostream& o, const Report& rep, int group) {
  auto paper_of = [&](const Row& m) -> const Row* {
    for (const Row& r : rep.rows)
      if (r.kind == "kernel" && r.group == group && r.law == "hertz" && r.variant == "gear4" && r.real == m.real &&
          r.members == m.members && r.grains == m.grains && r.watch == m.watch && r.p == 1.5)
        return &r;
    return nullptr;
  };
  if (rep.s.models.empty()) return;
  std::vector<std::string> models;  // the general law's row: the p = 1.37 one of the matrix, or the model's
  for (const Row& r : rep.rows)
    if (r.kind == "kernel" && r.group == group && r.law != "hertz" &&
        std::find(models.begin(), models.end(), r.law) == models.end())
      models.push_back(r.law);
  o << fmt::format("{:<22} {:<20} {:>10} {:>9} {:>10} {:>9} {:>9}\n", "model (gear4)", "kernel family", "double",
                   "vs paper", "float", "vs paper", "B/grain");
  for (const std::string& model : models) {
    std::string line = fmt::format("{:<22} ", model), family, bytes;
    for (const char* real : {"double", "float"}) {
      const Row* row = nullptr;
      for (const Row& r : rep.rows)
        if (r.kind == "kernel" && r.group == group && r.law == model && r.real == real) row = &r;
      const Row* paper = row ? paper_of(*row) : nullptr;
      if (row) family = row->family, bytes += fmt::format("{}{:g}", bytes.empty() ? "" : "/", row->bytes_per_grain);
      line += row ? fmt::format(" {:>10.3e} {:>9}", row->median(),
                                paper ? fmt::format("{:.2f}x", row->median() / paper->median()) : "-")
                  : fmt::format(" {:>10} {:>9}", "-", "-");
    }
    o << fmt::format("{:<22} {:<20}{} {:>9}\n", model, family, line.substr(23), bytes);
  }
}

void print_table(std::ostream& o, const Report& rep) {
  const BenchSettings& s = rep.s;
  o << fmt::format(
      "chainsim bench ({}), {} | {} ({} logical CPUs, core clock ~{:.2f} GHz from dependent adds) | "
      "g++ {} | Kokkos {} | {} | {:.0f} s\n",
      s.full ? "full" : "quick", today(), cpu_model(), std::thread::hardware_concurrency(), rep.clock_hz / 1e9,
      __VERSION__, kokkos_version(), git_revision(), rep.total_seconds);
  o << fmt::format("flags: {}\n", build_flags());
  o << fmt::format(
      "grain-steps/s: median of {} repetitions of ~{} s [min .. max]; kernel: active window off, watch = {}; "
      "per core = / threads; cyc/gs = core cycles per grain-step per core; cpu = CPU s / wall s (below the thread "
      "count: the machine was shared, the row is not a clean measurement)\n",
      s.reps, s.seconds, s.watch);
  o << fmt::format("{:<7} {:>3} {:<13} {:<6} {:<8} {:>4} {:>4} {:>6} {:>10} {:>25} {:>10} {:>6} {:>4} {:>7} {:>8}\n",
                   "backend", "thr", "method", "real", "law", "p", "M", "N", "median", "[min .. max]", "per core",
                   "cyc/gs", "cpu", "B/grain", "vs plain");
  auto print_row = [&](const Row& r, const std::string& vs) {
    const double per_core = r.median() / r.threads;
    o << fmt::format(
        "{:<7} {:>3} {:<13} {:<6} {:<8} {:>4g} {:>4} {:>6} {:>10.3e} [{:.3e} .. {:.3e}] {:>10.3e} {:>6.2f} {:>4.2f} "
        "{:>7g} {:>8}{}{}\n",
        r.backend, r.threads, r.variant, r.real, r.law, r.p, r.members, r.grains, r.median(), r.min(), r.max(),
        per_core, rep.clock_hz > 0 ? rep.clock_hz / per_core : 0.0, r.cpu, r.bytes_per_grain, vs,
        r.watch.empty() ? "" : "  " + r.watch, r.ok ? "" : "  NON-FINITE");
  };
  for (std::size_t g = 0; g < rep.groups.size(); ++g) {
    const auto& [backend, threads] = rep.groups[g];
    o << fmt::format("-- {} on {} thread{} --\n", backend, threads, threads > 1 ? "s" : "");
    for (const Row& r : rep.rows)
      if (r.kind == "kernel" && r.group == int(g)) {
        const Row* base = plain_for(rep.rows, r);
        print_row(r, base ? fmt::format("{:.2f}x", r.median() / base->median()) : "-");
      }
    for (const Row& r : rep.rows)
      if (r.kind == "plain" && r.group == int(g)) print_row(r, "");
    print_models(o, rep, int(g));
  }
  o << "plain = C++ loops without Kokkos, M chains on std::threads, same process: three = predict, forces, correct "
       "(the baseline); two = the kernel's two passes; tiled = two, 256 grains at a time; +pk = with the kernel's "
       "peak detector as written, +pkbf = the same detector branch-free, +pksplit = vectorised hit test, detector "
       "run scalar on tiles with a hit; B/grain = arrays touched.\n"
       "vs plain = kernel / plain three-loop (hertz; pow-libm for general p) of the same group, N and precision. "
       "watch: kernel observer (peaks = leading-peak detector, as runs use it)\n";
}

// The vectorised general law's accuracy, and the plain loops' peak detectors against the kernel's.
void print_checks(std::ostream& o, const Report& rep) {
  o << fmt::format(
      "law::General (vectorised) accuracy, (1+x)^1.37 - 1 over |x| in [1e-16, 30]: worst {:.2f} eps (double), "
      "{:.2f} eps (float); separated contacts give exactly -1\n",
      rep.err_d, rep.err_f);
  const auto [same_d, found_d] = branch_free_peaks_agree<double>();
  const auto [same_f, found_f] = branch_free_peaks_agree<float>();
  o << fmt::format(
      "branch-free (+pkbf) and split (+pksplit) peak detectors vs the kernel's (+pk), 2000 grains, 40000 steps: {} "
      "({} peaks, double), {} ({} peaks, float)\n",
      same_d ? "bitwise equal" : "DIFFERENT", found_d, same_f ? "bitwise equal" : "DIFFERENT", found_f);
  if (rep.on && rep.off) {
    const Row &on = *rep.on, &off = *rep.off;
    o << fmt::format(
        "paper-fig2 job (simulation only, {} members x {} grains, {} thread{}): window on {:.3f} s "
        "[{:.3f} .. {:.3f}], off {:.3f} s [{:.3f} .. {:.3f}], on/off = {:.0f}% (target <= 60%){}\n",
        on.members, on.grains, on.threads, on.threads > 1 ? "s" : "", on.median(), on.min(), on.max(), off.median(),
        off.min(), off.max(), 100 * on.median() / off.median(), on.ok && off.ok ? "" : "  (some members failed)");
  }
}

// The throughput targets (OpenMP, N = 2000), the GPU against the CPU, the memory.
void print_targets(std::ostream& o, const Report& rep) {
  o << "throughput targets, gear4 N=2000, openmp:\n";
  for (int members : rep.a.members) {
    if (members < 2) continue;
    const Row* d1 = rep.find_kernel("openmp", 1, "double", 1.5, members, 2000);
    const Row* d2 = rep.find_kernel("openmp", 2, "double", 1.5, members, 2000);
    const Row* g1 = rep.find_kernel("openmp", 1, "double", 1.37, members, 2000);
    const Row* f2 = rep.find_kernel("openmp", 2, "float", 1.5, members, 2000);
    const Row* f1 = rep.find_kernel("openmp", 1, "float", 1.5, members, 2000);
    std::string line = fmt::format("  M={:<4}", members);
    bool shared = false;
    for (const Row* r : {d1, d2, g1, f1, f2}) shared = shared || (r && r->cpu < 0.9 * r->threads);
    if (d1)
      line +=
          fmt::format(" double p=1.5: {:.3g}/core (>= 7e8 {})", d1->median(), d1->median() >= 7e8 ? "ok" : "MISSED");
    if (d2) line += fmt::format(", {:.3g} on 2 (>= 1.5e9 {})", d2->median(), d2->median() >= 1.5e9 ? "ok" : "MISSED");
    if (d1 && d2)
      line += fmt::format(", scaling {:.2f}x (>= 1.8 {})", d2->median() / d1->median(),
                          d2->median() / d1->median() >= 1.8 ? "ok" : "MISSED");
    if (g1)
      line += fmt::format("; p=1.37: {:.3g}/core (>= 2.5e8 {})", g1->median(), g1->median() >= 2.5e8 ? "ok" : "MISSED");
    if (f1 && d1) line += fmt::format("; float/double {:.2f}x on 1", f1->median() / d1->median());
    if (f2 && d2)
      line += fmt::format(", {:.2f}x on 2 (>= 2 {})", f2->median() / d2->median(),
                          f2->median() / d2->median() >= 2 ? "ok" : "MISSED");
    if (shared) line += "  [some of these rows ran on a shared core (cpu column): rerun on an idle machine]";
    o << line << "\n";
  }
  // The GPU against the best CPU figure of the same case in this run.
  for (int members : rep.a.members)
    for (const std::string real : {"double", "float"}) {
      const Row* dev = rep.find_kernel("device", 1, real, 1.5, members, 2000);
      if (!dev) continue;
      const Row* cpu = nullptr;
      for (int t : rep.a.threads)
        if (const Row* r = rep.find_kernel("openmp", t, real, 1.5, members, 2000);
            r && (!cpu || r->median() > cpu->median()))
          cpu = r;
      if (!cpu) cpu = rep.find_kernel("serial", 1, real, 1.5, members, 2000);
      o << fmt::format("  device M={:<4} {} p=1.5: {:.3g} grain-steps/s", members, real, dev->median());
      if (cpu)
        o << fmt::format(" = {:.1f}x {} on {} thread{} ({:.3g})", dev->median() / cpu->median(), cpu->backend,
                         cpu->threads, cpu->threads > 1 ? "s" : "", cpu->median());
      o << "\n";
    }
  double worst_bytes = 0;
  for (const Row& r : rep.rows)
    if (r.kind == "kernel") worst_bytes = std::max(worst_bytes, r.bytes_per_grain);
  o << fmt::format("  memory, state plus observers: at most {:g} bytes per grain per member (target <= 64)\n",
                   worst_bytes);
}

std::string json_list(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += fmt::format("{}{:.6g}", i ? ", " : "", v[i]);
  return out + "]";
}

}  // namespace

// The flags this build compiled the bench and the kernels with (CMake's, cmake/flags.cmake), and
// which vector instruction set they let the compiler use.
std::string build_flags() {
  std::string f = CHAINSIM_BENCH_FLAGS;
#if defined(__AVX512F__)
  f += " (AVX-512)";
#elif defined(__AVX2__)
  f += " (AVX2)";
#elif defined(__ARM_FEATURE_SVE)
  f += " (SVE)";
#endif
  return f;
}

void print_report(std::ostream& o, const Report& rep) {
  print_table(o, rep);
  print_checks(o, rep);
  print_targets(o, rep);
}

void write_json(const std::string& json_path, const Report& rep) {
  const BenchSettings& s = rep.s;
  std::ostringstream j;
  j << "{\n";
  j << fmt::format("  \"tool\": \"chainsim bench\", \"mode\": \"{}\", \"date\": \"{}\",\n", s.full ? "full" : "quick",
                   today());
  j << fmt::format("  \"chainsim_version\": \"{}\", \"git_revision\": \"{}\", \"kokkos_version\": \"{}\",\n",
                   CHAINSIM_VERSION, git_revision(), kokkos_version());
  j << fmt::format(
      "  \"machine\": {{\"cpu\": {}, \"logical_cpus\": {}, \"core_clock_hz\": {:.4g}, \"compiler\": {}, "
      "\"flags\": {}}},\n",
      json::string(cpu_model()), std::thread::hardware_concurrency(), rep.clock_hz,
      json::string(std::string("g++ ") + __VERSION__), json::string(build_flags()));
  j << fmt::format(
      "  \"settings\": {{\"reps\": {}, \"seconds_per_rep\": {}, \"watch\": \"{}\", \"active_window\": false, "
      "\"grain_steps\": \"members * grains * steps\"}},\n",
      s.reps, s.seconds, s.watch);
  j << "  \"rows\": [\n";
  bool first = true;
  for (const Row& r : rep.rows) {
    if (r.kind != "kernel" && r.kind != "plain") continue;
    const Row* base = r.kind == "kernel" ? plain_for(rep.rows, r) : nullptr;
    j << fmt::format(
        "{}    {{\"kind\": \"{}\", \"group\": \"{}-{}\", \"backend\": \"{}\", \"threads\": {}, \"variant\": \"{}\", "
        "\"precision\": \"{}\", "
        "\"law\": \"{}\", \"p\": {}, \"members\": {}, \"grains\": {}, \"watch\": \"{}\", \"steps_per_rep\": {}, "
        "\"median\": {:.6g}, \"min\": {:.6g}, \"max\": {:.6g}, \"per_core\": {:.6g}, \"bytes_per_grain\": {}, "
        "\"speedup_vs_plain\": {}, \"finite\": {}, \"cpu_per_wall\": {:.3g}, \"grain_steps_per_s\": {}}}",
        first ? "" : ",\n", r.kind, rep.groups[r.group].first, rep.groups[r.group].second, r.backend, r.threads,
        r.variant, r.real, r.law, r.p, r.members, r.grains, r.watch, r.steps, r.median(), r.min(), r.max(),
        r.median() / r.threads, r.bytes_per_grain, base ? fmt::format("{:.4g}", r.median() / base->median()) : "null",
        r.ok ? "true" : "false", r.cpu, json_list(r.values));
    first = false;
  }
  j << "\n  ],\n";
  if (rep.on && rep.off) {
    const Row &on = *rep.on, &off = *rep.off;
    j << fmt::format(
        "  \"fig2\": {{\"threads\": {}, \"members\": {}, \"grains\": {}, \"window_on_s\": {}, \"window_off_s\": {}, "
        "\"median_on_s\": {:.6g}, \"median_off_s\": {:.6g}, \"on_over_off\": {:.4g}, \"grain_steps_on\": {:.6g}, "
        "\"grain_steps_off\": {:.6g}}},\n",
        on.threads, on.members, on.grains, json_list(on.values), json_list(off.values), on.median(), off.median(),
        on.median() / off.median(), on.extra, off.extra);
  }
  j << fmt::format("  \"pow_vec_error_eps\": {{\"double\": {:.4g}, \"float\": {:.4g}}}\n", rep.err_d, rep.err_f);
  j << "}\n";
  const std::string text = j.str();
  write_whole(json_path, std::vector<unsigned char>(text.begin(), text.end()));
  print_or_drop(stderr, "wrote {}\n", json_path);
}

void plot(const std::string& json_path, const std::string& plot_path) {
  const std::string python = std::string(CHAINSIM_PYTHON).empty() ? "/usr/bin/python3" : CHAINSIM_PYTHON;
  const std::string script = share_file("plot_bench.py");
  std::vector<std::string> args = {python, script, json_path, plot_path};
  std::vector<char*> argv;
  for (auto& x : args) argv.push_back(x.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  int status = 0;
  drop_broken_streams();
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0 || waitpid(pid, &status, 0) < 0 ||
      !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(fmt::format("bench: the plot failed ({} {})", python, script));
  print_or_drop(stderr, "wrote {}\n", plot_path);
}

void check_output(const std::string& option, const std::string& path) {
  if (path.empty()) return;
  namespace fs = std::filesystem;
  const fs::path parent = fs::path(path).parent_path();
  const std::string dir = parent.empty() ? "." : parent.string();
  std::error_code ec;
  if (!parent.empty() && !fs::exists(fs::symlink_status(parent, ec))) {
    fs::create_directories(parent, ec);
    if (ec)
      throw std::invalid_argument(
          fmt::format("bench: {} = {:?}: cannot create the directory {:?}: {}", option, path, dir, ec.message()));
  }
  if (!fs::is_directory(dir, ec))
    throw std::invalid_argument(fmt::format("bench: {} = {:?}: {:?} is not a directory", option, path, dir));
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw std::invalid_argument(
        fmt::format("bench: {} = {:?}: cannot write in {:?}: {}", option, path, dir, std::strerror(errno)));
  if (fs::is_directory(path, ec))
    throw std::invalid_argument(fmt::format("bench: {} = {:?}: is a directory", option, path));
}

}  // namespace bench
}  // namespace chainsim
