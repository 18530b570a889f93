// `chainsim bench`: grain-steps per second of the ensemble kernel across members, grains,
// exponents, integrators, precisions and backends, against a plain serial C++ loop of the same
// Gear4 step measured in the same run. See bench.cpp for how it measures.
#pragma once

#include <string>
#include <vector>

namespace chainsim {

struct BenchSettings {
  bool full = false;               // the whole matrix; default: the quick subset
  int reps = 5;                    // timed repetitions per case (median, min, max)
  double seconds = 0.3;            // target wall time of one repetition
  std::string json_path, plot_path;
  // Empty: the quick or full defaults. Non-empty: override that axis.
  std::vector<int> thread_counts, members, grains;
  std::vector<double> exponents;
  std::vector<std::string> backends, methods, precisions;
  std::string watch = "peaks";     // observer in the kernel: nothing, peaks or pulse
  // Chain models beyond the paper's, measured on gear4 beside it (docs/performance.md): masses (a
  // tapered profile, the per-grain-mass kernel), striker, wall (a top wall), fput, toda, morse,
  // lennard_jones (lattice bonds), ring (fput, periodic), other exponents, ...; "all" (every
  // kernel family and feature, bench_models). Default: none.
  std::vector<std::string> models;
  bool baseline = true;            // the plain loops
  std::string baselines = "all";   // all: the variants that locate the limits too; required: three-loop hertz
  bool fig2 = true;                // the paper-fig2 job, window on and off
  std::string fig2_scene;          // default: runs/paper-fig2.toml in the source tree
  int fig2_reps = 3;
  // Internal: a child process measures one (backend, threads) group and writes rows here.
  std::string child_backend, child_out;
  int child_threads = 0;
};

// The models --models names, "all" expanded; bench_models({"all"}) is every model there is.
std::vector<std::string> bench_models(const std::vector<std::string>& asked);

// Parent: re-launches itself once per (backend, thread count), collects, prints, writes.
// Child (child_backend set): measures its group and writes the rows to child_out.
int run_bench(const BenchSettings& settings);

}  // namespace chainsim
