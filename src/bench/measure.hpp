// What the bench's measurements share (src/bench only): a row of results, the matrix of cases,
// and how a case is timed.
#pragma once

#include <sys/resource.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "bench/bench.hpp"

namespace chainsim {
namespace bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// CPU seconds of this process (all threads): over a case's wall time it says how many cores the
// case really had. On a shared machine a 2-thread case at cpu 1.0 was measured on one core.
inline double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// What a child measured, one line each (tab-separated) in the file the parent reads.
struct Row {
  std::string kind;     // kernel, plain, fig2, clock
  std::string backend;  // serial, openmp, plain
  int threads = 1;
  std::string variant;  // kernel: gear4/gear6/verlet; plain: three/two/tiled; fig2: window-on/off
  std::string real;     // double, float
  std::string law;      // kernel rows: law_name (hertz, general, ...); plain rows: hertz, linear, pow-libm, pow-vec
  double p = 0;
  int members = 0, grains = 0;
  std::string watch;
  std::int64_t steps = 0;  // steps per repetition
  double bytes_per_grain = 0;
  bool ok = true;              // all grains finite afterwards
  std::vector<double> values;  // per repetition: grain-steps/s (fig2: seconds)
  double extra = 0;            // fig2: grain-steps of the run
  double cpu = 0;              // kernel, plain: CPU seconds / wall seconds over the timed repetitions
  int group = -1;              // parent only: the (backend, threads) group that measured it
  std::string family;          // kernel rows: the members' kernel family (kernels/families.hpp)

  double median() const {
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    if (v.empty()) return NAN;
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  }
  double min() const { return values.empty() ? NAN : *std::min_element(values.begin(), values.end()); }
  double max() const { return values.empty() ? NAN : *std::max_element(values.begin(), values.end()); }
};

// The matrix: the axes of the cases.
struct Axes {
  std::vector<std::string> backends;
  std::vector<int> threads, members, grains;
  std::vector<double> exponents;
  std::vector<std::string> methods, precisions;
};

// A GPU build's default execution space is not the host's: the "device" group measures it.
constexpr bool has_device =
    !Kokkos::SpaceAccessibility<Kokkos::HostSpace, Kokkos::DefaultExecutionSpace::memory_space>::accessible;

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

}  // namespace bench
}  // namespace chainsim
