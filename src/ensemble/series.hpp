// observe.series in the run loop: each member's stops (the samples, t = 0 first, and every
// every_steps steps), the launches held to them, and the chosen grains recorded there.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "ensemble/results.hpp"
#include "model/scene.hpp"

namespace chainsim {

class Batch;

// The largest number of stops of any member: the T of /series (MPI: of the whole scene's).
std::size_t series_stop_count(const Scene& scene, const std::vector<double>& sample_times);

class SeriesRecorder {
 public:
  SeriesRecorder() = default;  // records nothing
  // `sample_times`: the run loop's (sample_times(scene), without t = 0).
  SeriesRecorder(const Scene& scene, const std::vector<double>& sample_times);

  bool on() const { return on_; }
  // The /series tables of a fresh run, NaN (nothing without observe.series).
  void allocate(RunResults& res) const;
  // At most how many steps the next launch may take: to the nearest member's next multiple of
  // every_steps (no limit without every_steps, or once every member has stopped).
  std::int64_t steps_to_next(const std::vector<std::int64_t>& steps, const std::vector<int>& stopped) const;
  // Records the members that stand at one of their stops (batch by batch: one launch of the
  // series kernel where any does). `steps`, `stopped`: by ensemble index.
  void record(std::vector<std::unique_ptr<Batch>>& batches, const std::vector<std::int64_t>& steps,
              const std::vector<int>& stopped, RunResults& res);

 private:
  const Scene* scene_ = nullptr;
  bool on_ = false;  // even for no members (an MPI rank without any writes the group)
  std::int64_t every_ = 0;
  std::vector<std::vector<std::int64_t>> stops_;  // per member, ascending steps
  std::vector<std::int64_t> recorded_;            // the step last recorded, per member (-1: none)
  std::vector<double> values_;                    // a batch's (member, grain, quantity)
};

}  // namespace chainsim
