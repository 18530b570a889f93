// The run loop: advance every member from sample to sample, observe, collect results.
#pragma once

#include <functional>
#include <string>

#include "results.hpp"
#include "scene.hpp"

namespace chainsim {

struct RunProgress {
  double time = 0, t_end = 0;
  double grain_steps = 0, wall_seconds = 0;
  int members = 0, finished = 0, failed = 0;
};

struct RunOptions {
  // Called after every sample; return false to stop the run early (results stay consistent).
  std::function<bool(const RunProgress&)> on_sample;
};

// Runs the scene on the default execution space of this build.
RunResults run_scene(const Scene& scene, const RunOptions& options = {});

// The same on a named host backend ("serial", "openmp", "threads"), for tests across backends.
RunResults run_scene_on(const std::string& backend, const Scene& scene, const RunOptions& options = {});

// Fills the provenance attributes (version, git revision, Kokkos version, backend).
void stamp_provenance(RunResults& results, const std::string& backend);

}  // namespace chainsim
