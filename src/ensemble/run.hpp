// The run loop: advance every member from sample to sample, observe, collect results.
#pragma once

#include <functional>
#include <string>

#include "ensemble/results.hpp"
#include "model/scene.hpp"

namespace chainsim {

struct RunProgress {
  double time = 0, t_end = 0;
  double grain_steps = 0, wall_seconds = 0;
  int members = 0, finished = 0, failed = 0;
};

struct RunOptions {
  // Called after every sample; return false to stop the run early (results stay consistent,
  // marked incomplete, with a checkpoint to resume from).
  std::function<bool(const RunProgress&)> on_sample;
  // Periodic checkpoints: every `checkpoint_every` of simulated time and/or every
  // `checkpoint_wall_seconds` of wall time (0: off), handed to on_checkpoint (which writes them).
  double checkpoint_every = 0, checkpoint_wall_seconds = 0;
  std::function<void(const RunResults&)> on_checkpoint;
  // An outside request to checkpoint after this sample (MPI: the ranks' agreed wall-clock
  // decision), asked after every sample that does not stop the run.
  std::function<bool()> checkpoint_due;
  // Asked between launches, each of at most about `launch_seconds` of wall time (the steps of a
  // launch adapt to the measured speed): true stops the run there, mid-sample if need be, with
  // a checkpoint to resume from. So a signal is honoured within about that time whatever dt.
  // MPI ranks leave it unset: they stop together at an agreed sample (on_sample).
  std::function<bool()> stop_requested;
  double launch_seconds = 0.1;
  // Continue from this file's checkpoint instead of starting at t = 0.
  const RunResults* resume = nullptr;
};

// Runs the scene on the default execution space of this build.
RunResults run_scene(const Scene& scene, const RunOptions& options = {});

// The same on a named host backend ("serial", "openmp", "threads"), for tests across backends:
// in the library chainsim_host_spaces (run_on.cpp), which the tests and the bench link.
RunResults run_scene_on(const std::string& backend, const Scene& scene, const RunOptions& options = {});

// Fills the provenance attributes (version, git revision, Kokkos version, backend).
void stamp_provenance(RunResults& results, const std::string& backend);

}  // namespace chainsim
