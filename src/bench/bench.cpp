// chainsim-bench (also `chainsim bench`): how many grain-steps per second the ensemble kernel does, and how that
// compares with a plain serial C++ loop of the same Gear4 step, measured in the same run.
//
// How it measures
//   * One (backend, thread count) group per child process: the parent re-launches this
//     executable as `chainsim-bench ... --child-backend=B --child-threads=T --kokkos-num-threads=T`
//     (OpenMP fixes its thread count when Kokkos starts), waits for it, reads its rows, and
//     prints, writes JSON and plots once all groups are in. Groups run one after another.
//   * Kernel cases: a BatchOf<ExecSpace, Real, Method> of M members (one chain: N grains,
//     gravity-compacted, p; kicks v_i spread from 0.01 to 10), active window OFF, so every
//     launch integrates whole chains and grain-steps = M * N * steps exactly. A calibration
//     launch (also the warm-up) sizes a repetition to ~`seconds`; then `reps` timed launches,
//     each advancing every member by the same number of steps. Reported: median, min, max.
//   * Plain loops: the same Gear4 step over plain arrays of one chain (no Kokkos), M chains
//     shared out over T std::threads, each chain taking all steps of a repetition in turn.
//     "three" is predict, forces, correct as three loops (the baseline of issue 5); "two" is
//     the kernel's structure (forces from re-predicted positions, then predict + correct);
//     "tiled" is "two" done tile by tile (bitwise the same result, the tile stays in L1).
//     Laws: "hertz" = law::Hertz::excess (precompressed form); "pow-libm" = expm1(p log1p(x))
//     from libm (the scalar baseline); "pow-vec" = law::General, the kernel's branch-free
//     log1p/expm1 that the compiler vectorises (kernels/fast_math.hpp).
//   * fig2: runs/paper-fig2.toml through run_scene (simulation only: no HDF5 output, no
//     analysis), active window on and off, in the group with the most OpenMP threads.
#include "bench/bench.hpp"
#include "kernels/force_law.hpp"  // the plain loops' laws

#include <fmt/format.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "chainsim_config.hpp"
#include "cli/kokkos_start.hpp"
#include "common/process.hpp"
#include "ensemble/batch.hpp"
#include "common/revision.hpp"
#include "common/share_files.hpp"
#include "io/json.hpp"
#include "io/posix_files.hpp"
#include "ensemble/footprint.hpp"
#include "ensemble/run.hpp"
#include "model/scene.hpp"

extern char** environ;

namespace chainsim {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// CPU seconds of this process (all threads): over a case's wall time it says how many cores the
// case really had. On a shared machine a 2-thread case at cpu 1.0 was measured on one core.
double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// ---------------------------------------------------------------------------------------------
// Rows: what a child measured, one line each (tab-separated) in the file the parent reads.

struct Row {
  std::string kind;      // kernel, plain, fig2, clock
  std::string backend;   // serial, openmp, plain
  int threads = 1;
  std::string variant;   // kernel: gear4/gear6/verlet; plain: three/two/tiled; fig2: window-on/off
  std::string real;      // double, float
  std::string law;       // kernel rows: law_name (hertz, general, ...); plain rows: hertz, linear, pow-libm, pow-vec
  double p = 0;
  int members = 0, grains = 0;
  std::string watch;
  std::int64_t steps = 0;  // steps per repetition
  double bytes_per_grain = 0;
  bool ok = true;          // all grains finite afterwards
  std::vector<double> values;  // per repetition: grain-steps/s (fig2: seconds)
  double extra = 0;        // fig2: grain-steps of the run
  double cpu = 0;          // kernel, plain: CPU seconds / wall seconds over the timed repetitions
  int group = -1;          // parent only: the (backend, threads) group that measured it
  std::string family;      // kernel rows: the members' kernel family (kernels/families.hpp)

  double median() const {
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    if (v.empty()) return NAN;
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  }
  double min() const { return values.empty() ? NAN : *std::min_element(values.begin(), values.end()); }
  double max() const { return values.empty() ? NAN : *std::max_element(values.begin(), values.end()); }
};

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

// ---------------------------------------------------------------------------------------------
// The matrix.

struct Axes {
  std::vector<std::string> backends;
  std::vector<int> threads, members, grains;
  std::vector<double> exponents;
  std::vector<std::string> methods, precisions;
};

// A GPU build's default execution space is not the host's: the "device" group measures it.
constexpr bool has_device =
    !Kokkos::SpaceAccessibility<Kokkos::HostSpace, Kokkos::DefaultExecutionSpace::memory_space>::accessible;

// The largest case's batch (members x grains, the richest method's state in double, the observers
// and each member's spec) against 80% of the memory available: refused before it is allocated.
void check_memory(const Axes& a) {
  if (a.members.empty() || a.grains.empty()) return;
  int values = 0;
  for (const auto& m : a.methods) values = std::max(values, state_values(m));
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
         {"double", "float"}};
  } else {
    a = {{"openmp"}, {1, 2}, {2, 8}, {2000}, {1.5, 1.37}, {"gear4"}, {"double", "float"}};
  }
#ifndef KOKKOS_ENABLE_OPENMP
  a.backends = {"serial"};  // a CUDA or Threads build
#endif
  if (has_device) {
    // A GPU needs many teams (one per member) to fill its multiprocessors.
    a.backends.push_back("device");
    if (s.full) a.members.push_back(1024);
    else a.members = {8, 128, 1024};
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
      throw std::invalid_argument(std::string("bench: --backends: serial") + (has_device ? ", openmp or device" : " or openmp") + ", not " + b);
  for (const auto& m : a.methods)
    if (m != "gear4" && m != "gear6" && m != "verlet")
      throw std::invalid_argument("bench: --methods: gear4, gear6 or verlet, not " + m);
  for (const auto& p : a.precisions)
    if (p != "double" && p != "float") throw std::invalid_argument("bench: --precisions: double or float, not " + p);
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
    if (b == "serial" || b == "device") g.emplace_back(b, 1);
    else
      for (int t : a.threads) g.emplace_back(b, t);
  }
  return g;
}

// ---------------------------------------------------------------------------------------------
// The three precompressed excess laws of the plain loops: (1 + x)^p - 1, -1 once separated.
struct HertzExcess {
  [[maybe_unused]] static constexpr const char* name = "hertz";
  template <class Real>
  static Real excess(Real x, Real p) { return law::Hertz::excess(x, p); }
};
struct LinearExcess {  // p = 1: no sqrt, no division; against hertz it prices the sqrt and the divide
  [[maybe_unused]] static constexpr const char* name = "linear";
  template <class Real>
  static Real excess(Real x, Real p) { return law::Linear::excess(x, p); }
};
struct LibmExcess {
  [[maybe_unused]] static constexpr const char* name = "pow-libm";
  template <class Real>
  static Real excess(Real x, Real p) {
    const Real xc = x > Real(-1) ? x : Real(-1);
    return std::expm1(p * std::log1p(xc));
  }
};
struct VecExcess {  // the kernel's general law on the host: fast::excess_power
  [[maybe_unused]] static constexpr const char* name = "pow-vec";
  template <class Real>
  static Real excess(Real x, Real p) { return law::General::excess(x, p); }
};

// Worst relative error of VecExcess against a long-double reference, in units of epsilon.
template <class Real>
double vec_excess_error(double p) {
  double worst = 0;
  std::uint64_t seed = 88172645463325252ULL;
  auto uniform = [&]() {
    seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
    return double(seed >> 11) * 0x1p-53;
  };
  for (int i = 0; i < 200000; ++i) {
    const double mag = std::pow(10.0, -16 + 17.5 * uniform());  // 1e-16 .. 30
    const Real x = Real(uniform() < 0.5 ? -std::min(mag, 0.999) : mag);
    const long double exact = std::expm1l((long double)Real(p) * std::log1pl((long double)x));
    const long double got = VecExcess::excess(x, Real(p));
    if (exact != 0) worst = std::max(worst, double(std::fabs((got - exact) / exact)));
  }
  for (Real x : {Real(-1), Real(-1.5), Real(-1e30)})  // separated: exactly -1
    if (VecExcess::excess(x, Real(p)) != Real(-1)) return INFINITY;
  return worst / std::numeric_limits<Real>::epsilon();
}

// ---------------------------------------------------------------------------------------------
// The plain loop: one chain in plain 64-byte aligned arrays.

template <class Real>
struct PlainChain {
  int n = 0;
  Real accel = 0, peak_threshold = 0;
  double dt = 0;
  std::int64_t step = 0;  // steps done (the peak detector needs the time)
  std::vector<std::unique_ptr<void, void (*)(void*)>> store;
  Real *r0, *r1, *r2, *r3, *force, *coef, *inv;
  double *peak_value, *peak_time;

  template <class T>
  T* allocate(std::size_t count) {
    const std::size_t bytes = (count * sizeof(T) + 63) / 64 * 64;
    void* x = std::aligned_alloc(64, bytes);
    if (!x) throw std::bad_alloc();
    std::memset(x, 0, bytes);
    store.emplace_back(x, std::free);
    return static_cast<T*>(x);
  }

  PlainChain(int grains, double p, double v_i, double dt_) : n(grains), dt(dt_) {
    Real* a[7];
    for (Real*& x : a) x = allocate<Real>(std::size_t(grains) + 1);  // + the floor grain
    r0 = a[0], r1 = a[1], r2 = a[2], r3 = a[3], force = a[4], coef = a[5], inv = a[6];
    peak_value = allocate<double>(grains);
    peak_time = allocate<double>(grains);
    const double mass = 1, gravity = 1, eta = paper::hertz_eta;
    for (int i = 0; i < n; ++i) {
      coef[i] = Real(mass * gravity * (i + 1));
      inv[i] = Real(1.0 / equilibrium_overlap(mass, gravity, eta, p, i + 1));
      peak_time[i] = -1;
    }
    r1[0] = Real(v_i * dt);
    accel = Real(dt * dt / (2 * mass));
    peak_threshold = Real(1e-3 * v_i * dt);
  }
};

// Predict, forces, correct: three loops over plain arrays (grain n is the floor, never moves).
template <class Law, class Real>
void plain_three(PlainChain<Real>& c, std::int64_t steps, Real p) {
  const int n = c.n;
  Real* __restrict r0 = c.r0;
  Real* __restrict r1 = c.r1;
  Real* __restrict r2 = c.r2;
  Real* __restrict r3 = c.r3;
  Real* __restrict f = c.force;
  const Real* __restrict coef = c.coef;
  const Real* __restrict inv = c.inv;
  const Real accel = c.accel;
  for (std::int64_t s = 0; s < steps; ++s) {
    for (int i = 0; i < n; ++i) {
      r0[i] = r0[i] + r1[i] + r2[i] + r3[i];
      r1[i] = r1[i] + Real(2) * r2[i] + Real(3) * r3[i];
      r2[i] = r2[i] + Real(3) * r3[i];
    }
    for (int i = 0; i < n; ++i) f[i + 1] = coef[i] * Law::excess((r0[i] - r0[i + 1]) * inv[i], p);
    for (int i = 0; i < n; ++i) {
      const Real a = (f[i] - f[i + 1]) * accel, d = a - r2[i];
      r0[i] += Real(1.0 / 6.0) * d;
      r1[i] += Real(5.0 / 6.0) * d;
      r2[i] = a;
      r3[i] += Real(1.0 / 3.0) * d;
    }
  }
  c.step += steps;
}

// Bitwise select without a branch: GCC cannot sink `a`'s computation into a conditional block.
inline double blend(bool pick_a, double a, double b) {
  const std::uint64_t m = -std::uint64_t(pick_a);
  return fast::from_bits<double>((fast::to_bits(a) & m) | (fast::to_bits(b) & ~m));
}

enum class PlainPeaks { None, Branchy, BranchFree, Split };
constexpr int max_split_tile = 256;

// The kernel's two passes (forces from re-predicted positions; predict + correct), over tiles
// of `tile` grains: pass 1 of a tile reads grain b (the next tile's first, not yet stepped),
// pass 2 needs force[a] (the tile below's last contact): the same arithmetic, bitwise, as two
// whole-chain passes (tile >= n), with the tile still in L1 when pass 2 reads it.
// Peaks: the kernel's leading-peak detector as advance.hpp writes it (Branchy: && and the
// division inside the if, which keeps GCC from vectorising pass 2), or the same arithmetic
// branch-free (every condition evaluated, frac always computed, bitwise blends): the same
// peaks, bit for bit, and pass 2 vectorises. Split: pass 2 only tests for a hit (compares and
// an OR, vectorised) and keeps the tile's old v and a in a stack buffer; the detector proper
// runs, scalar and exactly as written, on the rare tiles that had a hit: any detector (the
// cubic one too) costs nothing per grain-step that has no hit.
template <class Law, PlainPeaks Peaks, class Real>
void plain_two(PlainChain<Real>& c, std::int64_t steps, Real p, int tile) {
  const int n = c.n;
  Real* __restrict r0 = c.r0;
  Real* __restrict r1 = c.r1;
  Real* __restrict r2 = c.r2;
  Real* __restrict r3 = c.r3;
  Real* __restrict f = c.force;
  const Real* __restrict coef = c.coef;
  const Real* __restrict inv = c.inv;
  double* __restrict peak_value = c.peak_value;
  double* __restrict peak_time = c.peak_time;
  const Real accel = c.accel, threshold = c.peak_threshold;
  const double dt = c.dt;
  if (Peaks == PlainPeaks::Split && tile > max_split_tile) throw std::invalid_argument("bench: split tile too large");
  Real old_v[Peaks == PlainPeaks::Split ? max_split_tile : 1], old_a[Peaks == PlainPeaks::Split ? max_split_tile : 1];
  for (std::int64_t s = 0; s < steps; ++s) {
    const std::int64_t step = c.step + s;
    const double step_d = double(step);
    for (int a = 0; a < n; a += tile) {
      const int b = std::min(n, a + tile);
      int any_hit = 0;
      // ivdep, as in the kernel: with this many arrays GCC gives up on runtime alias checks
      // (local __restrict pointers do not carry into the tile loop).
#pragma GCC ivdep
      for (int i = a; i < b; ++i) {
        const Real here = r0[i] + r1[i] + r2[i] + r3[i];
        const Real below = r0[i + 1] + r1[i + 1] + r2[i + 1] + r3[i + 1];
        f[i + 1] = coef[i] * Law::excess((here - below) * inv[i], p);
      }
#pragma GCC ivdep
      for (int i = a; i < b; ++i) {
        const Real v_old = r1[i], a_old = r2[i];
        const Real q0 = r0[i] + r1[i] + r2[i] + r3[i];
        const Real q1 = r1[i] + Real(2) * r2[i] + Real(3) * r3[i];
        const Real q2 = r2[i] + Real(3) * r3[i];
        const Real acc = (f[i] - f[i + 1]) * accel, d = acc - q2;
        const Real v_new = q1 + Real(5.0 / 6.0) * d;
        r0[i] = q0 + Real(1.0 / 6.0) * d;
        r1[i] = v_new;
        r2[i] = acc;
        r3[i] = r3[i] + Real(1.0 / 3.0) * d;
        if constexpr (Peaks == PlainPeaks::Branchy) {
          if (peak_time[i] < 0 && a_old > Real(0) && acc <= Real(0) && v_new > threshold) {
            const Real frac = a_old / (a_old - acc);
            peak_value[i] = double(v_old + frac * a_old) / dt;
            peak_time[i] = (double(step) + double(frac)) * dt;
          }
        }
        if constexpr (Peaks == PlainPeaks::BranchFree) {
          const bool hit = (peak_time[i] < 0) & (a_old > Real(0)) & (acc <= Real(0)) & (v_new > threshold);
          const Real frac = a_old / (a_old - acc);
          peak_value[i] = blend(hit, double(v_old + frac * a_old) / dt, peak_value[i]);
          peak_time[i] = blend(hit, (step_d + double(frac)) * dt, peak_time[i]);
        }
        if constexpr (Peaks == PlainPeaks::Split) {
          old_v[i - a] = v_old, old_a[i - a] = a_old;
          any_hit |= int(peak_time[i] < 0) & int(a_old > Real(0)) & int(acc <= Real(0)) & int(v_new > threshold);
        }
      }
      if constexpr (Peaks == PlainPeaks::Split) {
        if (any_hit) {
          for (int i = a; i < b; ++i) {
            const Real v_old = old_v[i - a], a_old = old_a[i - a];
            if (peak_time[i] < 0 && a_old > Real(0) && r2[i] <= Real(0) && r1[i] > threshold) {
              const Real frac = a_old / (a_old - r2[i]);
              peak_value[i] = double(v_old + frac * a_old) / dt;
              peak_time[i] = (double(step) + double(frac)) * dt;
            }
          }
        }
      }
    }
  }
  c.step += steps;
}

struct PlainCase {
  std::string variant, law, real;  // variant: three, two, tiled; + "+pk" or "+pkbf" for peaks
  int tile = 256;
};

template <class Law, class Real>
void plain_steps(const PlainCase& pc, PlainChain<Real>& c, std::int64_t steps, double p) {
  const std::string& v = pc.variant;
  if (v == "three") return plain_three<Law>(c, steps, Real(p));
  const int tile = v.rfind("tiled", 0) == 0 ? pc.tile : c.n;
  const auto suffix = v.find('+') == std::string::npos ? std::string() : v.substr(v.find('+'));
  if (suffix == "+pk") return plain_two<Law, PlainPeaks::Branchy>(c, steps, Real(p), tile);
  if (suffix == "+pkbf") return plain_two<Law, PlainPeaks::BranchFree>(c, steps, Real(p), tile);
  if (suffix == "+pksplit") return plain_two<Law, PlainPeaks::Split>(c, steps, Real(p), std::min(tile, max_split_tile));
  return plain_two<Law, PlainPeaks::None>(c, steps, Real(p), tile);
}

// Calibrates the step count to about s.seconds per repetition, then times s.reps repetitions
// of run(steps) (which returns wall seconds) into r: grain-steps/s per repetition, CPU/wall.
template <class Run>
void time_repetitions(Run&& run, double grain_steps_per_step, const BenchSettings& s, Row& r) {
  std::int64_t steps = std::max<std::int64_t>(1, std::int64_t(2e7 / grain_steps_per_step));
  double t = run(steps);
  while (t < 0.03) {
    steps = std::int64_t(std::ceil(steps * std::min(50.0, 0.06 / std::max(t, 1e-6))));
    t = run(steps);
  }
  r.steps = std::max<std::int64_t>(1, std::llround(steps * s.seconds / t));
  const double cpu0 = process_cpu_seconds();
  double wall = 0;
  for (int k = 0; k < s.reps; ++k) {
    const double dt = run(r.steps);
    wall += dt;
    r.values.push_back(grain_steps_per_step * r.steps / dt);
  }
  r.cpu = (process_cpu_seconds() - cpu0) / wall;
}

template <class Real, class Law>
Row measure_plain(const PlainCase& pc, int members, int grains, double p, int threads, const BenchSettings& s) {
  std::vector<PlainChain<Real>> chains;
  chains.reserve(members);
  for (int m = 0; m < members; ++m)
    chains.emplace_back(grains, p, members > 1 ? 0.01 * std::pow(1000.0, double(m) / (members - 1)) : 1.0, 5e-4);
  auto run = [&](std::int64_t steps) {
    const auto t0 = Clock::now();
    if (threads == 1) {
      for (auto& c : chains) plain_steps<Law>(pc, c, steps, p);
    } else {
      std::vector<std::thread> pool;
      for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t]() {
          for (int m = t; m < members; m += threads) plain_steps<Law>(pc, chains[m], steps, p);
        });
      for (auto& th : pool) th.join();
    }
    return seconds_since(t0);
  };
  Row r;
  r.kind = "plain", r.backend = "plain", r.threads = threads, r.variant = pc.variant, r.real = pc.real;
  r.law = pc.law, r.p = p, r.members = members, r.grains = grains;
  r.watch = pc.variant.rfind("tiled", 0) == 0 ? fmt::format("tile={}", pc.tile) : "";
  // 4 values, force, 2 contact-table entries; the peak detector reads peak_time (and writes both)
  r.bytes_per_grain = 7 * sizeof(Real) + (pc.variant.find("+pk") != std::string::npos ? 16 : 0);
  time_repetitions(run, double(members) * grains, s, r);
  for (const auto& c : chains)
    for (int i = 0; i < grains; ++i) r.ok = r.ok && std::isfinite(double(c.r0[i])) && std::isfinite(double(c.r1[i]));
  return r;
}

// The branch-free peak detector against the kernel's: same chain, same steps, peaks compared
// bit for bit (and the number found, so that "equal" is not "both empty").
template <class Real>
std::pair<bool, int> branch_free_peaks_agree() {
  PlainChain<Real> a(2000, 1.5, 1.0, 5e-4), b(2000, 1.5, 1.0, 5e-4), c(2000, 1.5, 1.0, 5e-4);
  plain_two<HertzExcess, PlainPeaks::Branchy>(a, 40000, Real(1.5), a.n);
  plain_two<HertzExcess, PlainPeaks::BranchFree>(b, 40000, Real(1.5), 256);
  plain_two<HertzExcess, PlainPeaks::Split>(c, 40000, Real(1.5), 256);
  bool same = true;
  int found = 0;
  for (const PlainChain<Real>* o : {&b, &c})
    for (int i = 0; i < a.n; ++i)
      same = same && std::memcmp(&a.peak_time[i], &o->peak_time[i], 8) == 0 &&
             std::memcmp(&a.peak_value[i], &o->peak_value[i], 8) == 0 &&
             std::memcmp(&a.r0[i], &o->r0[i], sizeof(Real)) == 0;
  for (int i = 0; i < a.n; ++i) found += a.peak_time[i] >= 0;
  return {same, found};
}

Row measure_plain_case(const PlainCase& pc, int members, int grains, double p, int threads, const BenchSettings& s) {
  auto with_law = [&](auto real) -> Row {
    using Real = decltype(real);
    if (pc.law == "hertz") return measure_plain<Real, HertzExcess>(pc, members, grains, p, threads, s);
    if (pc.law == "pow-libm") return measure_plain<Real, LibmExcess>(pc, members, grains, p, threads, s);
    if (pc.law == "linear") return measure_plain<Real, LinearExcess>(pc, members, grains, p, threads, s);
    return measure_plain<Real, VecExcess>(pc, members, grains, p, threads, s);
  };
  return pc.real == "double" ? with_law(double{}) : with_law(float{});
}

// ---------------------------------------------------------------------------------------------
// Kernel cases.

Watch watch_of(const std::string& w) { return w == "nothing" ? Watch::Nothing : w == "pulse" ? Watch::Pulse : Watch::Peaks; }

// A member of a chain model beside the paper's (BenchSettings::models): the same chain, kick
// sweep and dt, changed only where the model is.
void apply_model(const std::string& model, MemberSpec& spec) {
  const std::string lossy_suffix = "_losses";  // a lattice model with on-site drag and bond dashpots (LossyBond)
  if (model.size() > lossy_suffix.size() &&
      model.compare(model.size() - lossy_suffix.size(), std::string::npos, lossy_suffix) == 0) {
    apply_model(model.substr(0, model.size() - lossy_suffix.size()), spec);
    spec.damping.onsite = 0.01, spec.damping.contact = 0.01;
    return;
  }
  // The power-law families beside the paper's: another exponent (p_of), or the chain horizontal
  // and uncompressed (_free), combined with the models below (general_masses_free, ...).
  const std::string free_suffix = "_free";
  if (model.size() > free_suffix.size() &&
      model.compare(model.size() - free_suffix.size(), std::string::npos, free_suffix) == 0) {
    apply_model(model.substr(0, model.size() - free_suffix.size()), spec);
    spec.gravity = 0;
    return;
  }
  static const std::vector<std::pair<std::string, double>> exponents = {
      {"hertz", 1.5}, {"linear", 1.0}, {"quadratic", 2.0}, {"five_halves", 2.5}, {"general", 1.37}};
  for (const auto& [law, p] : exponents) {
    if (model.compare(0, law.size(), law) != 0 || (model.size() > law.size() && model[law.size()] != '_')) continue;
    spec.p = p;
    if (model.size() > law.size()) apply_model(model.substr(law.size() + 1), spec);  // general_masses
    return;
  }
  if (model == "masses") {  // a gentle taper: every grain's mass differs (the per-grain-mass kernel)
    auto profile = std::make_shared<GrainProfile>();
    for (int i = 0; i < spec.grains; ++i) {
      profile->radius.push_back(spec.diameter / 2 * std::pow(0.9999, i));
      profile->mass.push_back(spec.mass * std::pow(0.9999, 3 * i));
    }
    profile->summary = "radius taper q = 0.9999, mass ~ radius^3";
    spec.profile = profile;
  } else if (model == "striker") {
    spec.striker = {true, spec.mass, spec.v_i, spec.diameter / 2};
    spec.v_i = 0;
  } else if (model == "losses") {  // every loss at once: the lossy kernel (Kuwabara-Kono Hertz)
    spec.damping.onsite = 0.01, spec.damping.contact = 0.01, spec.damping.kuwabara_kono = 0.1;
  } else if (model == "drive" || model == "drive_all" || model == "shaken") {  // [drive], outside the vector loop
    DriveSpec& d = spec.drive;
    d.kind = model == "shaken" ? DriveKind::BottomWall : DriveKind::Force;
    d.amplitude = model == "shaken" ? 1e-4 : 0.01, d.period = 1.0;
    if (model == "drive") d.grains = std::make_shared<const std::vector<int>>(std::vector<int>{0});  // grain 1
  } else if (model == "wall") {  // horizontal and precompressed between walls (F0 = m g N / 2)
    spec.gravity = 0, spec.precompression = spec.mass * spec.grains / 2, spec.top = End::Wall;
  } else if (model != "paper") {  // lattice bonds, stiffness at rest as the paper chain's bottom contact
    spec.gravity = 0;
    const double k = 1.5 * spec.eta * std::pow(spec.mass * spec.grains / spec.eta, 0.5 / 1.5);
    spec.lattice.potential = model == "toda"            ? Potential::Toda
                             : model == "morse"         ? Potential::Morse
                             : model == "lennard_jones" ? Potential::LennardJones
                                                        : Potential::Fput;
    spec.lattice.k1 = k, spec.lattice.k3 = k;                 // fput (and ring): k1 = k3 = k
    spec.lattice.a = k, spec.lattice.b = 1;                   // toda: a b = k
    spec.lattice.depth = k / 2, spec.lattice.alpha = 1;       // morse: 2 D alpha^2 = k
    spec.lattice.epsilon = k / 72, spec.lattice.spacing = 1;  // lj: 72 eps / s^2 = k
    if (model == "ring") spec.top = spec.bottom = End::Periodic;
  }
}

// The kernel path a model's rows take, for the law column.
std::string model_law(const std::string& model, const MemberSpec& spec) {
  if (model == "paper") return law_name(spec);
  if (spec.lattice.potential == Potential::PowerLaw) return model;  // masses, general_free, ...
  if (spec.damping.any()) return std::string(law_name(spec)) + "+losses";
  return model == "ring" ? std::string(law_name(spec)) + "+ring" : law_name(spec);
}

template <class Exec, class Real, class Method>
Row measure_kernel(int members, int grains, double p, const std::string& watch, int threads, const BenchSettings& s,
                   const std::string& model = "paper") {
  std::vector<MemberSpec> specs(members);
  for (int m = 0; m < members; ++m) {
    MemberSpec& spec = specs[m];
    spec.grains = grains;
    spec.p = p;
    spec.gravity = 1.0;
    spec.v_i = members > 1 ? 0.01 * std::pow(1000.0, double(m) / (members - 1)) : 1.0;
    spec.method = Method::name;
    spec.precision = std::is_same<Real, float>::value ? Precision::Float : Precision::Double;
    spec.dt = 5e-4;
    apply_model(model, spec);
  }
  std::vector<int> chosen(members);
  std::iota(chosen.begin(), chosen.end(), 0);
  BatchOptions o;
  o.advance.watch = watch_of(watch);
  o.advance.active_window = false;  // whole chains: grain-steps = M N steps, exactly
  const std::unique_ptr<Batch> batch = make_batch<Exec, Real>(Method::name, specs, chosen, o);
  std::vector<std::int64_t> target(members, 0);
  auto run = [&](std::int64_t steps) {
    for (auto& t : target) t += steps;
    const auto t0 = Clock::now();
    batch->advance(target);  // one launch, fenced
    return seconds_since(t0);
  };
  Row r;
  r.kind = "kernel";
  r.backend = !Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename Exec::memory_space>::accessible ? "device"
              : std::is_same<Exec, Kokkos::Serial>::value                                              ? "serial"
                                                                                                      : "openmp";
  r.threads = threads, r.variant = Method::name, r.real = std::is_same<Real, float>::value ? "float" : "double";
  r.law = model_law(model, specs[0]);
  r.family = kFamilies[family_of(specs[0])].name;
  r.p = p, r.members = members, r.grains = grains, r.watch = watch;
  r.bytes_per_grain = double(batch->bytes_per_grain());
  time_repetitions(run, double(members) * grains, s, r);
  std::vector<MemberProbe> probes;
  batch->probe(false, false, probes);
  for (const auto& pr : probes) r.ok = r.ok && pr.non_finite == 0;
  return r;
}

template <class Exec>
Row measure_kernel_case(const std::string& method, const std::string& real, int members, int grains, double p,
                        const std::string& watch, int threads, const BenchSettings& s,
                        const std::string& model = "paper") {
  auto with = [&](auto r, auto m) {
    return measure_kernel<Exec, decltype(r), decltype(m)>(members, grains, p, watch, threads, s, model);
  };
  const bool dbl = real == "double";
  if (method == "gear4") return dbl ? with(double{}, method::Gear4{}) : with(float{}, method::Gear4{});
  if (method == "gear6") return dbl ? with(double{}, method::Gear6{}) : with(float{}, method::Gear6{});
  return dbl ? with(double{}, method::Verlet{}) : with(float{}, method::Verlet{});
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
                      r.variant, r.real, r.law, r.p, r.members, r.grains, r.watch, r.median(), r.ok ? "" : "  NON-FINITE"));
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
  const int concurrency = 1;  // no OpenMP in this Kokkos (a CUDA or Threads build): serial only
#endif
  if (concurrency != threads)
    throw std::runtime_error(fmt::format("bench: child asked for {} threads, Kokkos runs {}", threads, concurrency));
}

// The baseline of issue 5 first, then the variants that locate the kernel's limits.
void run_plain_cases(const BenchSettings& s, const Axes& a, int threads, Emitter& emit) {
  const int members = std::max(8, threads);
  const std::vector<PlainCase> plain = {
      {"three", "hertz", "double"},      {"three", "hertz", "float"},      {"two", "hertz", "double"},
      {"two", "hertz", "float"},         {"two", "linear", "double"},         {"two+pk", "hertz", "double"},
      {"two+pkbf", "hertz", "double"},   {"two+pkbf", "hertz", "float"},   {"tiled+pkbf", "hertz", "double"},
      {"tiled+pkbf", "hertz", "float"},  {"tiled+pksplit", "hertz", "double"}, {"tiled+pksplit", "hertz", "float"},
      {"three", "pow-libm", "double"},  {"three", "pow-vec", "double"},
      {"three", "pow-vec", "float"},     {"tiled+pkbf", "pow-vec", "double"}, {"tiled+pkbf", "pow-vec", "float"}};
  for (int grains : a.grains)
    for (const PlainCase& pc : plain) {
      if (s.baselines == "required" && !(pc.variant == "three" && pc.law == "hertz")) continue;
      const double p = pc.law == "hertz" ? 1.5 : pc.law == "linear" ? 1.0 : 1.37;
      emit(measure_plain_case(pc, members, grains, p, threads, s));
    }
}

Row measure_kernel_on(const std::string& backend, const std::string& method, const std::string& real, int members,
                      int grains, double p, const std::string& watch, int threads, const BenchSettings& s,
                      const std::string& model = "paper") {
  if (backend == "device")
    return measure_kernel_case<Kokkos::DefaultExecutionSpace>(method, real, members, grains, p, watch, threads, s,
                                                              model);
  if (backend == "serial") {
#ifdef KOKKOS_ENABLE_SERIAL
    return measure_kernel_case<Kokkos::Serial>(method, real, members, grains, p, watch, threads, s, model);
#else
    throw std::runtime_error("bench: this Kokkos has no Serial backend");
#endif
  }
#ifdef KOKKOS_ENABLE_OPENMP
  return measure_kernel_case<Kokkos::OpenMP>(method, real, members, grains, p, watch, threads, s, model);
#else
  throw std::runtime_error("bench: this Kokkos has no OpenMP backend");
#endif
}

}  // namespace

// --models all: every kernel family once (the paper's is the paper row), then the features that
// run outside the vector loops (a striker, walls, drives, the ring's closing bond).
std::vector<std::string> bench_models(const std::vector<std::string>& asked) {
  static const std::vector<std::string> all = {"hertz_free",
                                               "linear",
                                               "linear_free",
                                               "quadratic",
                                               "quadratic_free",
                                               "five_halves",
                                               "five_halves_free",
                                               "general",
                                               "general_free",
                                               "masses",
                                               "masses_free",
                                               "general_masses",
                                               "general_masses_free",
                                               "losses",
                                               "losses_free",
                                               "general_losses",
                                               "general_losses_free",
                                               "fput",
                                               "toda",
                                               "morse",
                                               "lennard_jones",
                                               "fput_losses",
                                               "toda_losses",
                                               "morse_losses",
                                               "lennard_jones_losses",
                                               "striker",
                                               "wall",
                                               "drive",
                                               "drive_all",
                                               "shaken",
                                               "ring"};
  std::vector<std::string> models;
  for (const std::string& m : asked)
    if (m == "all")
      models.insert(models.end(), all.begin(), all.end());
    else
      models.push_back(m);
  return models;
}

namespace {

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
    say(fmt::format("  fig2 {:<10} {:.3f} s (median of {}), {:.3g} grain-steps", r.variant, r.median(),
                    r.values.size(), r.extra));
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
struct Report {
  const BenchSettings& s;
  const Axes& a;
  const std::vector<std::pair<std::string, int>>& groups;
  std::vector<Row> rows;
  double total_seconds = 0, clock_hz = 0;
  double err_d = 0, err_f = 0;  // law::General's worst error, in epsilons
  const Row *on = nullptr, *off = nullptr;  // the fig2 rows

  const Row* find_kernel(const std::string& backend, int threads, const std::string& real, double p, int members,
                         int grains) const {
    for (const Row& r : rows)
      if (r.kind == "kernel" && r.backend == backend && r.threads == threads && r.variant == "gear4" && r.real == real &&
          r.p == p && r.members == members && r.grains == grains && r.watch == s.watch)
        return &r;
    return nullptr;
  }
};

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
  o << fmt::format("chainsim bench ({}), {} | {} ({} logical CPUs, core clock ~{:.2f} GHz from dependent adds) | "
                   "g++ {} | Kokkos {} | {} | {:.0f} s\n",
                   s.full ? "full" : "quick", today(), cpu_model(), std::thread::hardware_concurrency(),
                   rep.clock_hz / 1e9, __VERSION__, kokkos_version(), git_revision(), rep.total_seconds);
  o << fmt::format("flags: {}\n", build_flags());
  o << fmt::format("grain-steps/s: median of {} repetitions of ~{} s [min .. max]; kernel: active window off, watch = {}; "
                   "per core = / threads; cyc/gs = core cycles per grain-step per core; cpu = CPU s / wall s (below the thread "
                   "count: the machine was shared, the row is not a clean measurement)\n",
                   s.reps, s.seconds, s.watch);
  o << fmt::format("{:<7} {:>3} {:<13} {:<6} {:<8} {:>4} {:>4} {:>6} {:>10} {:>25} {:>10} {:>6} {:>4} {:>7} {:>8}\n",
                   "backend", "thr", "method", "real", "law", "p", "M", "N", "median", "[min .. max]", "per core", "cyc/gs",
                   "cpu", "B/grain", "vs plain");
  auto print_row = [&](const Row& r, const std::string& vs) {
    const double per_core = r.median() / r.threads;
    o << fmt::format("{:<7} {:>3} {:<13} {:<6} {:<8} {:>4g} {:>4} {:>6} {:>10.3e} [{:.3e} .. {:.3e}] {:>10.3e} {:>6.2f} {:>4.2f} {:>7g} {:>8}{}{}\n",
                     r.backend, r.threads, r.variant, r.real, r.law, r.p, r.members, r.grains, r.median(), r.min(),
                     r.max(), per_core, rep.clock_hz > 0 ? rep.clock_hz / per_core : 0.0, r.cpu, r.bytes_per_grain, vs,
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
  o << fmt::format("law::General (vectorised) accuracy, (1+x)^1.37 - 1 over |x| in [1e-16, 30]: worst {:.2f} eps (double), "
                   "{:.2f} eps (float); separated contacts give exactly -1\n", rep.err_d, rep.err_f);
  const auto [same_d, found_d] = branch_free_peaks_agree<double>();
  const auto [same_f, found_f] = branch_free_peaks_agree<float>();
  o << fmt::format("branch-free (+pkbf) and split (+pksplit) peak detectors vs the kernel's (+pk), 2000 grains, 40000 steps: {} "
                   "({} peaks, double), {} ({} peaks, float)\n", same_d ? "bitwise equal" : "DIFFERENT", found_d,
                   same_f ? "bitwise equal" : "DIFFERENT", found_f);
  if (rep.on && rep.off) {
    const Row &on = *rep.on, &off = *rep.off;
    o << fmt::format("paper-fig2 job (simulation only, {} members x {} grains, {} thread{}): window on {:.3f} s "
                     "[{:.3f} .. {:.3f}], off {:.3f} s [{:.3f} .. {:.3f}], on/off = {:.0f}% (target <= 60%){}\n",
                     on.members, on.grains, on.threads, on.threads > 1 ? "s" : "", on.median(), on.min(), on.max(),
                     off.median(), off.min(), off.max(), 100 * on.median() / off.median(),
                     on.ok && off.ok ? "" : "  (some members failed)");
  }
}

// The throughput targets of issue 5 (OpenMP, N = 2000), the GPU against the CPU, the memory.
void print_targets(std::ostream& o, const Report& rep) {
  o << "targets (issue 5), gear4 N=2000, openmp:\n";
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
    if (d1) line += fmt::format(" double p=1.5: {:.3g}/core (>= 7e8 {})", d1->median(), d1->median() >= 7e8 ? "ok" : "MISSED");
    if (d2) line += fmt::format(", {:.3g} on 2 (>= 1.5e9 {})", d2->median(), d2->median() >= 1.5e9 ? "ok" : "MISSED");
    if (d1 && d2) line += fmt::format(", scaling {:.2f}x (>= 1.8 {})", d2->median() / d1->median(), d2->median() / d1->median() >= 1.8 ? "ok" : "MISSED");
    if (g1) line += fmt::format("; p=1.37: {:.3g}/core (>= 2.5e8 {})", g1->median(), g1->median() >= 2.5e8 ? "ok" : "MISSED");
    if (f1 && d1) line += fmt::format("; float/double {:.2f}x on 1", f1->median() / d1->median());
    if (f2 && d2) line += fmt::format(", {:.2f}x on 2 (>= 2 {})", f2->median() / d2->median(), f2->median() / d2->median() >= 2 ? "ok" : "MISSED");
    if (shared) line += "  [some of these rows ran on a shared core (cpu column): rerun on an idle machine]";
    o << line << "\n";
  }
  // The GPU against the best CPU figure of the same case in this run (issue 7).
  for (int members : rep.a.members)
    for (const std::string real : {"double", "float"}) {
      const Row* dev = rep.find_kernel("device", 1, real, 1.5, members, 2000);
      if (!dev) continue;
      const Row* cpu = nullptr;
      for (int t : rep.a.threads)
        if (const Row* r = rep.find_kernel("openmp", t, real, 1.5, members, 2000); r && (!cpu || r->median() > cpu->median())) cpu = r;
      if (!cpu) cpu = rep.find_kernel("serial", 1, real, 1.5, members, 2000);
      o << fmt::format("  device M={:<4} {} p=1.5: {:.3g} grain-steps/s", members, real, dev->median());
      if (cpu) o << fmt::format(" = {:.1f}x {} on {} thread{} ({:.3g})", dev->median() / cpu->median(), cpu->backend, cpu->threads,
                                cpu->threads > 1 ? "s" : "", cpu->median());
      o << "\n";
    }
  double worst_bytes = 0;
  for (const Row& r : rep.rows)
    if (r.kind == "kernel") worst_bytes = std::max(worst_bytes, r.bytes_per_grain);
  o << fmt::format("  memory, state plus observers: at most {:g} bytes per grain per member (target <= 64)\n", worst_bytes);
}

std::string json_list(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += fmt::format("{}{:.6g}", i ? ", " : "", v[i]);
  return out + "]";
}

// Whole or not at all (write_whole: a full disk is an error, and leaves nothing).
void write_json(const std::string& json_path, const Report& rep) {
  const BenchSettings& s = rep.s;
  std::ostringstream j;
  j << "{\n";
  j << fmt::format("  \"tool\": \"chainsim bench\", \"mode\": \"{}\", \"date\": \"{}\",\n", s.full ? "full" : "quick", today());
  j << fmt::format("  \"chainsim_version\": \"{}\", \"git_revision\": \"{}\", \"kokkos_version\": \"{}\",\n",
                   CHAINSIM_VERSION, git_revision(), kokkos_version());
  j << fmt::format("  \"machine\": {{\"cpu\": {}, \"logical_cpus\": {}, \"core_clock_hz\": {:.4g}, \"compiler\": {}, "
                   "\"flags\": {}}},\n",
                   json::string(cpu_model()), std::thread::hardware_concurrency(), rep.clock_hz,
                   json::string(std::string("g++ ") + __VERSION__), json::string(build_flags()));
  j << fmt::format("  \"settings\": {{\"reps\": {}, \"seconds_per_rep\": {}, \"watch\": \"{}\", \"active_window\": false, "
                   "\"grain_steps\": \"members * grains * steps\"}},\n",
                   s.reps, s.seconds, s.watch);
  j << "  \"rows\": [\n";
  bool first = true;
  for (const Row& r : rep.rows) {
    if (r.kind != "kernel" && r.kind != "plain") continue;
    const Row* base = r.kind == "kernel" ? plain_for(rep.rows, r) : nullptr;
    j << fmt::format("{}    {{\"kind\": \"{}\", \"group\": \"{}-{}\", \"backend\": \"{}\", \"threads\": {}, \"variant\": \"{}\", \"precision\": \"{}\", "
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
    j << fmt::format("  \"fig2\": {{\"threads\": {}, \"members\": {}, \"grains\": {}, \"window_on_s\": {}, \"window_off_s\": {}, "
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

// An output's folder exists (made as run makes -o's) and takes files, before any measuring.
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

  print_table(std::cout, rep);
  print_checks(std::cout, rep);
  print_targets(std::cout, rep);
  // JSON (the plot reads it: with --plot alone it goes beside the PNG).
  const std::string json_path = !s.json_path.empty() ? s.json_path : !s.plot_path.empty() ? s.plot_path + ".json" : "";
  if (!json_path.empty()) write_json(json_path, rep);
  if (!s.plot_path.empty()) plot(json_path, s.plot_path);
  return 0;
}

}  // namespace

int run_bench(const BenchSettings& settings) {
  if (!settings.child_backend.empty()) return run_child(settings);
  return run_parent(settings);
}

}  // namespace chainsim
