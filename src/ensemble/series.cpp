#include "ensemble/series.hpp"

#include <algorithm>
#include <cmath>

#include "ensemble/batch.hpp"

namespace chainsim {
namespace {

// Member m's stops: step 0, each sample's step (as advance_to_sample's targets) and, with
// every_steps = k, every multiple of k up to the last step.
std::vector<std::int64_t> stops_of(const MemberSpec& m, const std::vector<double>& times, std::int64_t every) {
  std::vector<std::int64_t> s = {0};
  for (double t : times) s.push_back(std::llround(t / m.dt));
  const std::int64_t last = s.back();  // t_end's: the sample times are sorted
  if (every > 0)
    for (std::int64_t k = every; k <= last; k += every) s.push_back(k);
  std::sort(s.begin(), s.end());
  s.erase(std::unique(s.begin(), s.end()), s.end());
  return s;
}

}  // namespace

std::size_t series_stop_count(const Scene& scene, const std::vector<double>& sample_times) {
  std::size_t t = 0;
  if (!scene.observe.series.any()) return 0;
  for (const MemberSpec& m : scene.members)
    t = std::max(t, stops_of(m, sample_times, scene.observe.series.every_steps).size());
  return t;
}

SeriesRecorder::SeriesRecorder(const Scene& scene, const std::vector<double>& sample_times)
    : scene_(&scene), on_(scene.observe.series.any()), every_(scene.observe.series.every_steps) {
  if (!on_) return;
  for (const MemberSpec& m : scene.members) stops_.push_back(stops_of(m, sample_times, every_));
  recorded_.assign(scene.members.size(), -1);
}

void SeriesRecorder::allocate(RunResults& res) const {
  if (!on()) return;
  const std::size_t M = stops_.size(), G = scene_->observe.series.grains.size();
  std::size_t T = 0;
  for (const auto& s : stops_) T = std::max(T, s.size());
  res.has_series = true;
  for (int g : scene_->observe.series.grains) res.series_grains.push_back(g + 1);
  res.series_time = Table(M, T, NAN);
  for (auto* v : {&res.series_displacement, &res.series_velocity, &res.series_acceleration, &res.series_kinetic,
                  &res.series_potential})
    v->assign(M * T * G, NAN);
}

std::int64_t SeriesRecorder::steps_to_next(const std::vector<std::int64_t>& steps,
                                           const std::vector<int>& stopped) const {
  std::int64_t most = std::int64_t(1) << 62;
  if (every_ <= 0) return most;
  for (std::size_t m = 0; m < steps.size(); ++m)
    if (!stopped[m]) most = std::min(most, every_ - steps[m] % every_);
  return most;
}

void SeriesRecorder::record(std::vector<std::unique_ptr<Batch>>& batches, const std::vector<std::int64_t>& steps,
                            const std::vector<int>& stopped, RunResults& res) {
  // T and G from the tables: a rank's share of a resumed MPI run holds the whole file's T.
  const std::size_t T = res.series_time.cols, G = res.series_grains.size();
  std::vector<double>* quantity[kSeriesQuantities] = {&res.series_displacement, &res.series_velocity,
                                                      &res.series_acceleration, &res.series_kinetic,
                                                      &res.series_potential};
  for (auto& b : batches) {
    std::vector<std::pair<std::size_t, std::size_t>> due;  // (batch index, stop index)
    for (std::size_t j = 0; j < b->members.size(); ++j) {
      const int m = b->members[j];
      const auto& s = stops_[m];
      const auto at = std::lower_bound(s.begin(), s.end(), steps[m]);
      if (stopped[m] || recorded_[m] == steps[m] || at == s.end() || *at != steps[m]) continue;
      due.emplace_back(j, std::size_t(at - s.begin()));
    }
    if (due.empty()) continue;
    b->series(values_);
    for (const auto& [j, k] : due) {
      const int m = b->members[j];
      recorded_[m] = steps[m];
      res.series_time(m, k) = double(steps[m]) * scene_->members[m].dt;
      for (std::size_t g = 0; g < G; ++g)
        for (int q = 0; q < kSeriesQuantities; ++q)
          (*quantity[q])[(m * T + k) * G + g] = values_[(j * G + g) * kSeriesQuantities + q];
    }
  }
}

}  // namespace chainsim
