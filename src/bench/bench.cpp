// chainsim-bench (also `chainsim bench`): how many grain-steps per second the ensemble kernel does, and how that
// compares with a plain serial C++ loop of the same Gear4 step, measured in the same run.
//
// How it measures
//   * One (backend, thread count) group per child process: the parent re-launches this
//     executable as `chainsim-bench ... --child-backend=B --child-threads=T --kokkos-num-threads=T`
//     (OpenMP fixes its thread count when Kokkos starts), waits for it, reads its rows, and
//     prints, writes JSON and plots once all groups are in (bench/report.hpp). Groups run one
//     after another.
//   * Kernel cases (bench/kernel_cases.hpp): a BatchOf<ExecSpace, Real, Method> of M members
//     made from the bench's scenes (src/bench/scenes: the paper's chain of N grains,
//     gravity-compacted, p; kicks v_i spread from 0.01 to 10), active window OFF, so every
//     launch integrates whole chains and grain-steps = M * N * steps exactly. A calibration
//     launch (also the warm-up) sizes a repetition to ~`seconds`; then `reps` timed launches,
//     each advancing every member by the same number of steps. Reported: median, min, max.
//   * Plain loops (bench/plain_loops.hpp): the same Gear4 step over plain arrays of one chain
//     (no Kokkos), M chains shared out over T std::threads, each chain taking all steps of a
//     repetition in turn.
//   * fig2: runs/paper-fig2.toml through run_scene (simulation only: no HDF5 output, no
//     analysis), active window on and off, in the group with the most OpenMP threads.
#include "bench/bench.hpp"

#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "chainsim_config.hpp"
#include "bench/kernel_cases.hpp"
#include "bench/measure.hpp"
#include "bench/plain_loops.hpp"
#include "bench/report.hpp"
#include "cli/kokkos_start.hpp"
#include "common/process.hpp"
#include "common/share_files.hpp"
#include "ensemble/footprint.hpp"
#include "ensemble/run.hpp"
#include "model/scene.hpp"

extern char** environ;

namespace chainsim {
namespace bench {
namespace {

// Rows travel from a child to the parent as one line each, tab-separated.
std::string encode(const Row& r) {
  std::string v;
  for (double x : r.values) v += fmt::format("{}{:.17g}", v.empty() ? "" : ",", x);
  return fmt::format("{}\t{}\t{}\t{}\t{}\t{}\t{:.17g}\t{}\t{}\t{}\t{}\t{:.17g}\t{}\t{}\t{:.17g}\t{:.17g}\t{}\n", r.kind,
                     r.backend, r.threads, r.variant, r.real, r.law, r.p, r.members, r.grains,
                     r.watch.empty() ? "-" : r.watch, r.steps, r.bytes_per_grain, r.ok ? 1 : 0, v.empty() ? "-" : v,
                     r.extra, r.cpu, r.family.empty() ? "-" : r.family);
}

Row decode(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream in(line);
  for (std::string x; std::getline(in, x, '\t');) f.push_back(x);
  if (f.size() != 17) throw std::runtime_error("bench: malformed row from a child: " + line);
  Row r;
  r.kind = f[0], r.backend = f[1], r.threads = std::stoi(f[2]), r.variant = f[3], r.real = f[4], r.law = f[5];
  r.p = std::stod(f[6]), r.members = std::stoi(f[7]), r.grains = std::stoi(f[8]);
  r.watch = f[9] == "-" ? "" : f[9];
  r.steps = std::stoll(f[10]), r.bytes_per_grain = std::stod(f[11]), r.ok = f[12] == "1";
  if (f[13] != "-") {
    std::stringstream vs(f[13]);
    for (std::string x; std::getline(vs, x, ',');) r.values.push_back(std::stod(x));
  }
  r.extra = std::stod(f[14]);
  r.cpu = std::stod(f[15]);
  r.family = f[16] == "-" ? "" : f[16];
  return r;
}

// The largest case's batch (members x grains, the richest method's state in double, the observers
// and each member's spec) against 80% of the memory available: refused before it is allocated.
void check_memory(const Axes& a) {
  if (a.members.empty() || a.grains.empty()) return;
  int values = 0;
  for (const auto& name : a.methods) {
    Method m = Method::Gear4;
    if (method_named(name, m)) values = std::max(values, state_values(m));
  }
  const double members = *std::max_element(a.members.begin(), a.members.end());
  const double grains = *std::max_element(a.grains.begin(), a.grains.end());
  const double need = members * (sizeof(MemberSpec) + grains * (8.0 * (values + 8)));
  const long have = available_memory_bytes();
  if (have >= 0 && need > 0.8 * double(have))
    throw std::invalid_argument(
        fmt::format("bench: --members {} and --grains {}: the largest case needs about {:.3g} GB, "
                    "more than 80% of the {:.3g} GB available",
                    static_cast<long long>(members), static_cast<long long>(grains), need / 1e9, double(have) / 1e9));
}

Axes axes_for(const BenchSettings& s) {
  Axes a;
  if (s.full) {
    a = {{"serial", "openmp"}, {1, 2}, {1, 2, 8, 32, 128}, {2000, 20000}, {1.5, 1.37}, {"gear4", "gear6", "verlet"},
         kernel_precisions()};
  } else {
    a = {{"openmp"}, {1, 2}, {2, 8}, {2000}, {1.5, 1.37}, {"gear4"}, kernel_precisions()};
  }
#ifndef KOKKOS_ENABLE_OPENMP
  a.backends = {"serial"};  // a CUDA or Threads build
#endif
  if (has_device) {
    // A GPU needs many teams (one per member) to fill its multiprocessors.
    a.backends.push_back("device");
    if (s.full)
      a.members.push_back(1024);
    else
      a.members = {8, 128, 1024};
  }
  if (!s.backends.empty()) a.backends = s.backends;
  if (!s.thread_counts.empty()) a.threads = s.thread_counts;
  if (!s.members.empty()) a.members = s.members;
  if (!s.grains.empty()) a.grains = s.grains;
  if (!s.exponents.empty()) a.exponents = s.exponents;
  if (!s.methods.empty()) a.methods = s.methods;
  if (!s.precisions.empty()) a.precisions = s.precisions;
  for (const auto& b : a.backends)
    if (b != "serial" && b != "openmp" && !(has_device && b == "device"))
      throw std::invalid_argument(std::string("bench: --backends: serial") +
                                  (has_device ? ", openmp or device" : " or openmp") + ", not " + b);
  for (const auto& m : a.methods)
    if (Method k = Method::Gear4; !method_named(m, k))
      throw std::invalid_argument("bench: --methods: gear4, gear6 or verlet, not " + m);
  const std::vector<std::string> built = kernel_precisions();
  for (const auto& p : a.precisions)
    if (std::find(built.begin(), built.end(), p) == built.end())
      throw std::invalid_argument("bench: --precisions: " + p + ": this build's kernels are " +
                                  (built.size() == 2 ? "double and float" : built[0]) + " (CHAINSIM_PRECISIONS)");
  for (int t : a.threads)
    if (t < 1) throw std::invalid_argument(fmt::format("bench: --thread-counts: {} is not a thread count", t));
  for (int t : a.threads)
    if (t > thread_cap())
      throw std::invalid_argument(
          fmt::format("bench: --thread-counts: {} is more threads than this machine runs well (at most {}: {})", t,
                      thread_cap(), thread_cap_reason()));
  for (int m : a.members)
    if (m < 1) throw std::invalid_argument(fmt::format("bench: --members: {} must be >= 1", m));
  for (int n : a.grains)
    if (n < 2) throw std::invalid_argument(fmt::format("bench: --grains: {} must be >= 2", n));
  check_memory(a);
  for (double p : a.exponents)
    if (!(p > 0 && p <= 20)) throw std::invalid_argument(fmt::format("bench: --exponents: {} must lie in (0, 20]", p));
  return a;
}

// The (backend, threads) groups, in the order they run; serial runs once, on one thread.
std::vector<std::pair<std::string, int>> groups_for(const Axes& a) {
  std::vector<std::pair<std::string, int>> g;
  for (const auto& b : a.backends) {
    if (b == "serial" || b == "device")
      g.emplace_back(b, 1);
    else
      for (int t : a.threads) g.emplace_back(b, t);
  }
  return g;
}

// ---------------------------------------------------------------------------------------------
// The core clock, from a chain of dependent adds (one cycle each): turns rates into cycles.
// 0 (the cyc/gs column stays empty) on an architecture without the one-line loop below.

double core_clock_hz() {
#if defined(__x86_64__) || defined(__aarch64__)
  std::uint64_t x = 1;
  const std::int64_t n = 200000000;
  double best = 1e30;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = Clock::now();
#if defined(__x86_64__)
    for (std::int64_t i = 0; i < n; ++i) asm volatile("add $1, %0" : "+r"(x));
#else
    for (std::int64_t i = 0; i < n; ++i) asm volatile("add %0, %0, #1" : "+r"(x));
#endif
    best = std::min(best, seconds_since(t0));
  }
  return double(n) / best;
#else
  return 0;
#endif
}

// ---------------------------------------------------------------------------------------------
// The child: one (backend, threads) group.

void say(const std::string& text) { print_or_drop(stderr, "{}\n", text); }

// Writes each row to the parent's file as soon as it is measured, and a line to stderr.
class Emitter {
 public:
  explicit Emitter(const std::string& path) : path_(path), out_(path) {
    if (!out_) throw std::runtime_error("bench: cannot write " + path);
  }
  void operator()(const Row& r) {
    out_ << encode(r);
    out_.flush();
    if (!out_) throw std::runtime_error("bench: cannot write " + path_);  // the parent would miss the row
    if (r.kind == "kernel" || r.kind == "plain")
      say(fmt::format("  {:<7} {:<13} {:<6} {:<8} p={:<5g} M={:<4} N={:<6} {:<8} {:9.3e} grain-steps/s{}", r.backend,
                      r.variant, r.real, r.law, r.p, r.members, r.grains, r.watch, r.median(),
                      r.ok ? "" : "  NON-FINITE"));
  }

 private:
  std::string path_;
  std::ofstream out_;
};

// Kokkos started with the thread count the parent asked for (--kokkos-num-threads).
void check_thread_count(const std::string& backend, int threads) {
#ifdef KOKKOS_ENABLE_OPENMP
  // An instance call: concurrency() is static in Kokkos 3, a member function in Kokkos 4.
  const int concurrency = backend != "openmp" ? 1 : Kokkos::OpenMP().concurrency();
#else
  (void)backend;
  const int concurrency = 1;  // no OpenMP in this Kokkos (a CUDA or Threads build): serial only
#endif
  if (concurrency != threads)
    throw std::runtime_error(fmt::format("bench: child asked for {} threads, Kokkos runs {}", threads, concurrency));
}

void run_plain_cases(const BenchSettings& s, const Axes& a, int threads, Emitter& emit) {
  const int members = std::max(8, threads);
  const std::vector<PlainCase> plain = {
      {"three", "hertz", "double"},        {"three", "hertz", "float"},          {"two", "hertz", "double"},
      {"two", "hertz", "float"},           {"two", "linear", "double"},          {"two+pk", "hertz", "double"},
      {"two+pkbf", "hertz", "double"},     {"two+pkbf", "hertz", "float"},       {"tiled+pkbf", "hertz", "double"},
      {"tiled+pkbf", "hertz", "float"},    {"tiled+pksplit", "hertz", "double"}, {"tiled+pksplit", "hertz", "float"},
      {"three", "pow-libm", "double"},     {"three", "pow-vec", "double"},       {"three", "pow-vec", "float"},
      {"tiled+pkbf", "pow-vec", "double"}, {"tiled+pkbf", "pow-vec", "float"}};
  for (int grains : a.grains)
    for (const PlainCase& pc : plain) {
      if (s.baselines == "required" && !(pc.variant == "three" && pc.law == "hertz")) continue;
      const double p = pc.law == "hertz" ? 1.5 : pc.law == "linear" ? 1.0 : 1.37;
      emit(measure_plain_case(pc, members, grains, p, threads, s));
    }
}

void run_kernel_cases(const BenchSettings& s, const Axes& a, const std::string& backend, int threads, Emitter& emit) {
  // Quick mode adds the observer-free kernel for gear4 p=1.5 at the largest M: what the
  // leading-peak detector costs.
  auto watches_for = [&](const std::string& method, double p, int members) {
    std::vector<std::string> w{s.watch};
    if (!s.full && s.watch != "nothing" && method == "gear4" && p == 1.5 && members == a.members.back())
      w.push_back("nothing");
    return w;
  };
  for (int grains : a.grains)
    for (const std::string& method : a.methods)
      for (const std::string& real : a.precisions)
        for (double p : a.exponents)
          for (int members : a.members)
            for (const std::string& watch : watches_for(method, p, members))
              emit(measure_kernel_on(backend, method, real, members, grains, p, watch, threads, s));
  // Each chain model beside the paper's rows: gear4, Hertz, the largest M.
  for (const std::string& model : bench_models(s.models))
    for (int grains : a.grains)
      for (const std::string& real : a.precisions)
        emit(measure_kernel_on(backend, "gear4", real, a.members.back(), grains, 1.5, s.watch, threads, s, model));
}

// The paper's fig-2 scene through run_scene, active window on and off.
void run_fig2(const BenchSettings& s, int threads, Emitter& emit) {
  const std::string path = !s.fig2_scene.empty() ? s.fig2_scene : share_file("paper-fig2.toml");
  for (const bool window : {true, false}) {
    const Scene scene = load_scene(path, {fmt::format("run.active_window={}", window ? "true" : "false")});
    Row r;
    r.kind = "fig2", r.backend = CHAINSIM_BACKEND_NAME, r.threads = threads;
    r.variant = window ? "window-on" : "window-off";
    r.members = int(scene.members.size());
    r.grains = scene.members.empty() ? 0 : scene.members[0].grains;
    for (int k = 0; k < s.fig2_reps; ++k) {
      const RunResults res = run_scene(scene);  // simulation only: no output file, no analysis
      r.values.push_back(res.wall_seconds);
      r.extra = res.grain_steps;
      for (int c : res.status_code) r.ok = r.ok && c == int(Status::Ok);
    }
    emit(r);
    say(fmt::format("  fig2 {:<10} {:.3f} s (median of {}), {:.3g} grain-steps", r.variant, r.median(), r.values.size(),
                    r.extra));
  }
}

int run_child(const BenchSettings& s) {
  const Axes a = axes_for(s);
  const std::string backend = s.child_backend;
  const int threads = s.child_threads;
  check_thread_count(backend, threads);
  Emitter emit(s.child_out);
  say(fmt::format("bench: {} on {} thread{}", backend, threads, threads > 1 ? "s" : ""));
  if (s.baseline && backend != "device") run_plain_cases(s, a, threads, emit);  // the plain loops are host code
  run_kernel_cases(s, a, backend, threads, emit);
  if (s.fig2) run_fig2(s, threads, emit);
  Row clock;
  clock.kind = "clock", clock.backend = backend, clock.threads = threads;
  clock.values = {core_clock_hz()};
  emit(clock);
  return 0;
}
// ---------------------------------------------------------------------------------------------
// The parent: runs the groups, then the report.

std::string join_ints(const std::vector<int>& v) {
  std::string s;
  for (int x : v) s += fmt::format("{}{}", s.empty() ? "" : ",", x);
  return s;
}

std::vector<Row> run_group(const BenchSettings& s, const std::string& backend, int threads, bool fig2,
                           const std::string& scratch) {
  std::vector<std::string> args = {own_executable().string()};
  if (s.full) args.push_back("--full");
  args.push_back(fmt::format("--reps={}", s.reps));
  args.push_back(fmt::format("--seconds={:.17g}", s.seconds));
  args.push_back("--watch=" + s.watch);
  if (!s.members.empty()) args.push_back("--members=" + join_ints(s.members));
  if (!s.grains.empty()) args.push_back("--grains=" + join_ints(s.grains));
  if (!s.exponents.empty()) {
    std::string e;
    for (double p : s.exponents) e += fmt::format("{}{:.17g}", e.empty() ? "" : ",", p);
    args.push_back("--exponents=" + e);
  }
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& x : v) out += (out.empty() ? "" : ",") + x;
    return out;
  };
  if (!s.methods.empty()) args.push_back("--methods=" + join(s.methods));
  if (!s.models.empty()) args.push_back("--models=" + join(s.models));
  if (!s.precisions.empty()) args.push_back("--precisions=" + join(s.precisions));
  if (!s.baseline) args.push_back("--no-baseline");
  args.push_back("--baselines=" + s.baselines);
  if (!fig2) args.push_back("--no-fig2");
  if (!s.fig2_scene.empty()) args.push_back("--fig2-scene=" + s.fig2_scene);
  args.push_back(fmt::format("--fig2-reps={}", s.fig2_reps));
  args.push_back("--child-backend=" + backend);
  args.push_back(fmt::format("--child-threads={}", threads));
  const std::string out = fmt::format("{}/{}-{}.tsv", scratch, backend, threads);
  args.push_back("--child-out=" + out);
#if KOKKOS_VERSION >= 30700
  args.push_back(fmt::format("--kokkos-num-threads={}", threads));
#else
  args.push_back(fmt::format("--kokkos-threads={}", threads));
#endif
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("bench: cannot start a child process");
  int status = 0;
  if (waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error(fmt::format("bench: the {} {}-thread group failed", backend, threads));
  std::vector<Row> rows;
  std::ifstream in(out);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) rows.push_back(decode(line));
  std::remove(out.c_str());
  return rows;
}

// The group fig2 runs in (run_scene: the default execution space): the device group, else the
// OpenMP group with the most threads, else the first.
std::size_t fig2_group_of(const std::vector<std::pair<std::string, int>>& groups) {
  std::size_t fig2_group = 0;
  for (std::size_t g = 0; g < groups.size(); ++g)
    if (groups[g].first == "device" ||
        (groups[g].first == "openmp" && groups[fig2_group].first != "device" &&
         (groups[fig2_group].first != "openmp" || groups[g].second > groups[fig2_group].second)))
      fig2_group = g;
  return fig2_group;
}

// Every group in its own child process, one after another; the rows tagged with their group.
std::vector<Row> run_groups(const BenchSettings& s, const std::vector<std::pair<std::string, int>>& groups) {
  const std::size_t fig2_group = fig2_group_of(groups);
  char scratch_tmpl[] = "/tmp/chainsim-bench-XXXXXX";
  const char* scratch = mkdtemp(scratch_tmpl);
  if (!scratch) throw std::runtime_error("bench: cannot make a scratch folder in /tmp");
  std::vector<Row> rows;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    auto got = run_group(s, groups[g].first, groups[g].second, s.fig2 && g == fig2_group, scratch);
    for (Row& r : got) r.group = int(g);
    rows.insert(rows.end(), got.begin(), got.end());
  }
  rmdir(scratch);
  return rows;
}

// What the parent learnt: the rows and the few figures the table, the checks and JSON share.
int run_parent(const BenchSettings& s) {
  const Axes a = axes_for(s);
  const auto groups = groups_for(a);
  if (groups.empty()) throw std::invalid_argument("bench: nothing to run");
  check_output("--json", s.json_path);
  check_output("--plot", s.plot_path);
  print_or_drop(stderr, "chainsim bench ({}): {} group{}, {} reps of ~{} s per case; flags: {}\n",
                s.full ? "full" : "quick", groups.size(), groups.size() > 1 ? "s" : "", s.reps, s.seconds,
                build_flags());
  const auto t0 = Clock::now();
  Report rep{s, a, groups, run_groups(s, groups)};
  rep.total_seconds = seconds_since(t0);
  for (const Row& r : rep.rows) {
    if (r.kind == "clock") rep.clock_hz = std::max(rep.clock_hz, r.values.at(0));
    if (r.kind == "fig2") (r.variant == "window-on" ? rep.on : rep.off) = &r;
  }
  rep.err_d = vec_excess_error<double>(1.37), rep.err_f = vec_excess_error<float>(1.37);

  print_report(std::cout, rep);
  // JSON (the plot reads it: with --plot alone it goes beside the PNG).
  const std::string json_path = !s.json_path.empty() ? s.json_path : !s.plot_path.empty() ? s.plot_path + ".json" : "";
  if (!json_path.empty()) write_json(json_path, rep);
  if (!s.plot_path.empty()) plot(json_path, s.plot_path);
  return 0;
}

}  // namespace
}  // namespace bench

int run_bench(const BenchSettings& settings) {
  if (!settings.child_backend.empty()) return bench::run_child(settings);
  return bench::run_parent(settings);
}

}  // namespace chainsim
