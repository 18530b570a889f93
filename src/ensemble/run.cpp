#include "ensemble/run.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "chainsim_config.hpp"
#include "ensemble/batch.hpp"
#include "ensemble/series.hpp"
#include "model/chain.hpp"
#include "common/revision.hpp"

namespace chainsim {
namespace {

MemberTable member_table(const Scene& scene) {
  MemberTable t;
  for (const MemberSpec& m : scene.members) {
    t.v_i.push_back(m.v_i);
    t.p.push_back(m.p);
    t.eta.push_back(m.eta);
    t.dt.push_back(m.dt);
    t.gravity.push_back(m.gravity);
    t.mass.push_back(m.mass);
    t.diameter.push_back(m.diameter);
    t.grains.push_back(m.grains);
    t.method.push_back(method_name(m.method));
    t.precision.push_back(m.precision == Precision::Float ? "float" : "double");
    t.law.push_back(law_name(m));
  }
  return t;
}

// Copies what the kernels observed per grain (peaks, pulse) from the batches into the results.
// Members stopped as unstable get NaN throughout: their numbers are not results.
void collect_grain_observers(const Scene& scene, std::vector<std::unique_ptr<Batch>>& batches,
                             const std::vector<int>& stopped, RunResults& res) {
  auto gather = [&](Table& a, Table& b, auto fetch, bool skip_unfound) {
    std::vector<double> x, y;
    for (auto& batch : batches) {
      fetch(*batch, x, y);
      for (std::size_t j = 0; j < batch->members.size(); ++j) {
        const int m = batch->members[j];
        for (int i = 0; i < scene.members[m].grains; ++i) {
          const std::size_t k = j * batch->max_grains + i;
          const bool unfound = (skip_unfound && y[k] < 0) || stopped[m];  // never found: NaN
          a(m, i) = unfound ? NAN : x[k];
          b(m, i) = unfound ? NAN : y[k];
        }
      }
    }
  };
  if (res.has_peaks)
    gather(res.peak_value, res.peak_time, [](Batch& b, auto& v, auto& t) { b.peaks(v, t); }, true);
  if (res.has_pulse)
    gather(res.max_compression, res.pulse_displacement, [](Batch& b, auto& c, auto& d) { b.pulse(c, d); }, false);
}

// How many steps the next launch may take so that it lasts about `seconds`: from the measured
// speed (grain-steps per second) and the work a launch of k steps can grow to. Each member's
// window grows at most at twice the stiffest contact's linear speed (time_scales: omega / 2
// grains per unit time), so k steps cost at most sum_m k (w_m + g_m k) grain-steps; solved for
// k. Without that bound a launch over a small window that reached the floor inside it took 100x
// its estimate. The first launch is one step; each may grow the next at most 8x.
class LaunchPacer {
 public:
  LaunchPacer(const Scene& scene, double seconds) : seconds_(seconds) {
    for (const MemberSpec& m : scene.members) {
      const TimeScales ts = time_scales(m);
      growth_.push_back(scene.run.active_window ? std::max(ts.linear, ts.kick) * m.dt : 0.0);
    }
  }

  std::int64_t steps(const std::vector<int>& windows, const std::vector<int>& stopped) {
    if (rate_ <= 0) return last_ = 1;
    double w = 0, g = 0;
    for (std::size_t m = 0; m < windows.size(); ++m)
      if (!stopped[m]) w += windows[m], g += growth_[m];
    const double budget = rate_ * seconds_;
    const double k = g > 0 ? (std::sqrt(w * w + 4 * g * budget) - w) / (2 * g) : w > 0 ? budget / w : 1e18;
    last_ = std::clamp<std::int64_t>(std::int64_t(std::min(k, 8.0 * double(last_))), 1, std::int64_t(1) << 40);
    return most_ ? last_ = std::max<std::int64_t>(1, std::min(last_, most_())) : last_;
  }

  // A bound on every launch besides the pacing (observe.series.every_steps: its stops).
  void limit(std::function<std::int64_t()> most) { most_ = std::move(most); }

  void measured(double grain_steps, double seconds) {
    if (grain_steps > 0 && seconds > 0) rate_ = grain_steps / seconds;
  }

 private:
  double seconds_;
  std::vector<double> growth_;  // grains per step, at most
  double rate_ = 0;
  std::int64_t last_ = 1;
  std::function<std::int64_t()> most_;
};

// The results of a fresh run before any step: every table the scene's observers fill, NaN.
RunResults empty_results(const Scene& scene, std::size_t samples) {
  const std::size_t M = scene.members.size();
  int n_max = 0;
  for (const auto& m : scene.members) n_max = std::max(n_max, m.grains);
  const auto& obs = scene.observe;
  const std::size_t K = obs.snapshots.size();
  RunResults res;
  res.members = member_table(scene);
  res.scene_text = scene.text;
  res.has_peaks = obs.leading_peak;
  if (res.has_peaks) res.peak_value = res.peak_time = Table(M, n_max, NAN);
  res.has_pulse = obs.pulse;
  if (res.has_pulse) res.max_compression = res.pulse_displacement = Table(M, n_max, NAN);
  res.has_energy = obs.energy;
  if (obs.energy) res.energy_time = res.energy_total = res.energy_drift = Table(M, samples, NAN);
  res.has_front = obs.front;
  if (obs.front) res.front_time = res.front_grain = res.window_grains = Table(M, samples, NAN);
  for (std::size_t m = 0; m < M; ++m) {
    const MemberSpec& spec = scene.members[m];
    res.has_grains |= bool(spec.profile);
    res.has_striker |= spec.striker.present;
    res.has_losses |= spec.damping.any();
    res.has_drive |= spec.driven();
    res.has_model |= !model_summary(spec).empty();
  }
  if (res.has_grains) {
    res.grain_mass = res.grain_radius = Table(M, n_max, NAN);
    for (std::size_t m = 0; m < M; ++m)
      for (int i = 0; i < scene.members[m].grains; ++i) {
        res.grain_mass(m, i) = scene.members[m].mass_of(i);
        res.grain_radius(m, i) = scene.members[m].radius_of(i);
      }
  }
  if (res.has_losses) res.losses_time = res.dissipated = Table(M, samples, NAN);
  if (res.has_drive) res.drive_time = res.drive_work = Table(M, samples, NAN);
  if (res.has_striker) {
    res.striker_time = res.striker_velocity = res.striker_displacement = Table(M, samples, NAN);
    for (const MemberSpec& spec : scene.members) {
      res.striker_mass.push_back(spec.striker.present ? spec.striker.mass : NAN);
      res.striker_speed.push_back(spec.striker.present ? spec.striker.velocity : NAN);
    }
  }
  if (res.has_model)
    for (const MemberSpec& spec : scene.members) res.model_summary.push_back(model_summary(spec));
  res.snapshot_request = obs.snapshots;
  res.snapshot_time = Table(M, K, NAN);
  res.snapshot_velocity.assign(M * K * n_max, NAN);
  res.snapshot_displacement.assign(M * K * n_max, NAN);
  res.has_snapshot_acceleration = obs.snapshot_acceleration && K > 0;
  if (res.has_snapshot_acceleration) res.snapshot_acceleration.assign(M * K * n_max, NAN);
  res.status_code.assign(M, int(Status::Running));
  res.status_step.assign(M, 0);
  res.status_time.assign(M, 0.0);
  res.status_message.assign(M, "running");
  return res;
}

// A checkpoint is resumed only into the scene it was made with. invalid_argument: alike on every
// MPI rank, before any work (exit 2, no abort).
void check_resumable(const RunResults& from, const Scene& scene, std::size_t sample_count) {
  const Checkpoint& c = from.checkpoint;
  const std::size_t M = scene.members.size();
  if (!c.present) throw std::runtime_error("resume: the file holds no checkpoint");
  // read_results has checked the checksums; what it could not check against is the scene.
  if (c.unchecked)
    throw std::invalid_argument(
        "resume: the checkpoint carries no checksums (written by an older chainsim), so nothing "
        "vouches for it; rerun with --overwrite");
  if (from.scene_text != scene.text)
    throw std::invalid_argument("resume: the scene differs from the one the checkpoint was made with");
  if (from.member_count() != M || c.energy0.size() != M || c.stopped.size() != M)
    throw std::runtime_error("resume: the checkpoint does not match the scene's members");
  const MemberTable expect = member_table(scene);
  const MemberTable& got = from.members;
  if (got.v_i != expect.v_i || got.p != expect.p || got.eta != expect.eta || got.dt != expect.dt ||
      got.gravity != expect.gravity || got.mass != expect.mass || got.diameter != expect.diameter ||
      got.grains != expect.grains || got.method != expect.method || got.precision != expect.precision ||
      got.law != expect.law)
    throw std::invalid_argument(
        "resume: the checkpoint's member table differs from the scene's; rerun with --overwrite");
  // The grains a profile file gave: read again from chain.profile.file, they must be the ones
  // the checkpoint ran with (an edited or moved file, or another directory's relative path).
  bool profiled = false;
  for (const MemberSpec& spec : scene.members) profiled |= bool(spec.profile);
  if (profiled != from.has_grains)
    throw std::invalid_argument(
        "resume: the checkpoint's grain profile (/grains) differs from the scene's; rerun with --overwrite");
  for (std::size_t m = 0; profiled && m < M; ++m)
    for (int i = 0; i < scene.members[m].grains; ++i) {
      const MemberSpec& spec = scene.members[m];
      const double mass = spec.mass_of(i), radius = spec.radius_of(i);
      if (std::size_t(i) >= from.grain_mass.cols || !(from.grain_mass(m, i) == mass) ||
          !(from.grain_radius(m, i) == radius))
        throw std::invalid_argument(fmt::format(
            "resume: member {} grain {}: the scene's profile gives mass {:.17g}, radius {:.17g}, the checkpoint "
            "{:.17g}, {:.17g}: an input of chain.profile changed since (a file edited, or a relative path read from "
            "another "
            "directory); restore it, or rerun with --overwrite",
            m, i + 1, mass, radius, std::size_t(i) < from.grain_mass.cols ? from.grain_mass(m, i) : NAN,
            std::size_t(i) < from.grain_radius.cols ? from.grain_radius(m, i) : NAN));
    }
  // Checkpoints are taken before the last sample; 0 is a stop inside the first one (a signal
  // between launches).
  if (c.samples_done < 0 || c.samples_done >= std::int64_t(sample_count))
    throw std::invalid_argument(
        fmt::format("resume: the checkpoint's samples_done = {} is outside [0, {}] for this scene; "
                    "rerun with --overwrite",
                    c.samples_done, std::int64_t(sample_count) - 1));
}

// One run of a scene over its batches: sample by sample, each sample in paced launches, with
// health checks, observers, snapshots and checkpoints between them.
class EnsembleRun {
 public:
  using clock = std::chrono::steady_clock;

  // `start`: when the run began (its set-up counts in wall_seconds).
  EnsembleRun(const Scene& scene, const RunOptions& options, clock::time_point start,
              std::vector<std::unique_ptr<Batch>> batches)
      : scene_(scene), options_(options), start_(start), times_(sample_times(scene)), batches_(std::move(batches)),
        M_(scene.members.size()), stopped_(M_, 0), energy0_(M_, 0.0), steps_(M_, 0), windows_(M_, 0),
        res_(empty_results(scene, times_.size() + 1)) {  // + t = 0
    for (const auto& m : scene.members) {
      n_max_ = std::max(n_max_, m.grains);
      switches_.emplace_back();
      for (const double t : drive_switches(m, scene.run.t_end))
        switches_.back().emplace_back(std::llround(t / m.dt), t);
    }
    series_ = SeriesRecorder(scene, times_);
    series_.allocate(res_);
    if (options.resume) resume_from(*options.resume);
  }

  RunResults run(const std::string& backend);

 private:
  void resume_from(const RunResults& from);
  void gather_progress();
  void observe(std::size_t sample);
  void take_snapshots(double t_sample);
  void checkpoint(std::size_t samples_done);
  bool advance_to_sample(std::size_t s, LaunchPacer& pacer);
  void launch(Batch& b, std::int64_t chunk, std::size_t s, bool& more);
  const std::pair<std::int64_t, double>* next_switch(int m) const;
  bool checkpoint_due(std::size_t s) const;
  void finish(bool interrupted);
  double wall() const { return wall_before_ + std::chrono::duration<double>(clock::now() - start_).count(); }

  const Scene& scene_;
  const RunOptions& options_;
  const clock::time_point start_;
  const std::vector<double> times_;
  std::vector<std::unique_ptr<Batch>> batches_;
  const std::size_t M_;
  int n_max_ = 0;
  std::vector<int> stopped_;
  std::vector<double> energy0_;
  std::vector<std::int64_t> steps_;
  std::vector<int> windows_;
  double kernel_grain_steps_ = 0;  // what the kernels counted in this process, all members
  // Per member, the (step, time) of each switch of its drives where a value jumps
  // (drive_switches, on step boundaries): launches end there, and the batch takes the jump.
  std::vector<std::vector<std::pair<std::int64_t, double>>> switches_;
  double grain_steps_ = 0, wall_before_ = 0;
  std::size_t first_sample_ = 0;
  double last_checkpoint_time_ = 0, last_checkpoint_wall_ = 0;
  RunResults res_;
  SeriesRecorder series_;
};

void EnsembleRun::resume_from(const RunResults& from) {
  check_resumable(from, scene_, times_.size());
  const Checkpoint& c = from.checkpoint;
  res_ = from;
  res_.checkpoint = Checkpoint{};
  energy0_ = c.energy0;
  stopped_ = c.stopped;
  first_sample_ = std::size_t(c.samples_done);
  grain_steps_ = from.grain_steps;
  wall_before_ = from.wall_seconds;
  for (std::size_t b = 0; b < batches_.size(); ++b)
    batches_[b]->load("batch" + std::to_string(b) + "/", c.blob_names, c.blobs);
}

void EnsembleRun::gather_progress() {
  std::vector<std::int64_t> s;
  std::vector<int> w;
  std::vector<double> g;
  double counted = 0;  // integers, exact in any order below 2^53
  for (auto& b : batches_) {
    b->progress(s, w, g);
    for (std::size_t j = 0; j < b->members.size(); ++j) {
      const int m = b->members[j];
      steps_[m] = s[j], windows_[m] = w[j], counted += g[j];
    }
  }
  kernel_grain_steps_ = counted;
  if (series_.on()) series_.record(batches_, steps_, stopped_, res_);  // wherever a launch ends on a stop
}

// Sample: health, energy and front for every member.
void EnsembleRun::observe(std::size_t sample) {
  const auto& obs = scene_.observe;
  std::vector<MemberProbe> probes;
  for (auto& b : batches_) {
    b->probe(true, obs.front, probes);  // energy always: it is the health check too
    for (std::size_t j = 0; j < b->members.size(); ++j) {
      const int m = b->members[j];
      if (stopped_[m]) continue;
      const MemberSpec& spec = scene_.members[m];
      const double t = double(steps_[m]) * spec.dt;
      const MemberProbe& pr = probes[j];
      auto stop = [&](Status code, const std::string& why) {
        stopped_[m] = 1;
        res_.status_code[m] = int(code);
        res_.status_step[m] = steps_[m];
        res_.status_time[m] = t;
        res_.status_message[m] = why;
      };
      if (pr.non_finite > 0) {
        stop(Status::NonFinite, fmt::format("{} grains non-finite at step {} (t = {:.6g}); dt too large?",
                                            pr.non_finite, steps_[m], t));
        continue;
      }
      // Grains passing through each other: the overlap beyond a diameter (a Lennard-Jones
      // chain's rest spacing).
      const double reach = spec.lattice.potential == Potential::LennardJones ? spec.lattice.spacing : spec.diameter;
      if (pr.max_overlap > reach) {
        stop(Status::Overlap,
             fmt::format("overlap {:.4g} exceeds the {} {:.4g} at step {} (t = {:.6g})", pr.max_overlap,
                         reach == spec.diameter ? "diameter" : "rest spacing", reach, steps_[m], t));
        continue;
      }
      if (sample == 0) energy0_[m] = pr.energy;
      // With losses and a drive, the balance: what the chain holds plus what it lost, less the
      // work done on it, is what it started with. A driven chain's scale is what it has held (it
      // may start at rest): E + D = E(0) + W.
      const double held = pr.energy + pr.dissipated - pr.work;
      const double scale = spec.driven() ? std::max(energy0_[m], pr.energy + pr.dissipated) : energy0_[m];
      const double drift = scale > 0 ? (held - energy0_[m]) / scale : held - energy0_[m];
      if (!(std::abs(drift) <= scene_.run.max_energy_drift)) {
        stop(Status::EnergyDrift,
             fmt::format("energy drift {:.3g} beyond run.max_energy_drift = {:.3g} at step {} (t = {:.6g})", drift,
                         scene_.run.max_energy_drift, steps_[m], t));
        continue;
      }
      if (obs.energy) {
        res_.energy_time(m, sample) = t;
        res_.energy_total(m, sample) = pr.energy;
        res_.energy_drift(m, sample) = drift;
      }
      if (spec.damping.any()) {
        res_.losses_time(m, sample) = t;
        res_.dissipated(m, sample) = pr.dissipated;
      }
      if (spec.driven()) {
        res_.drive_time(m, sample) = t;
        res_.drive_work(m, sample) = pr.work;
      }
      if (spec.striker.present) {
        res_.striker_time(m, sample) = t;
        res_.striker_velocity(m, sample) = pr.striker_velocity;
        res_.striker_displacement(m, sample) = pr.striker_displacement;
      }
      if (obs.front) {
        res_.front_time(m, sample) = t;
        res_.front_grain(m, sample) = pr.front;
        res_.window_grains(m, sample) = windows_[m];
      }
    }
  }
}

void EnsembleRun::take_snapshots(double t_sample) {
  const std::vector<double>& wanted = scene_.observe.snapshots;
  const std::size_t K = wanted.size();
  for (std::size_t k = 0; k < K; ++k) {
    if (std::abs(wanted[k] - t_sample) > 1e-12 * scene_.run.t_end) continue;
    std::vector<double> v, d, a;
    for (auto& b : batches_) {
      b->snapshot(v, d);
      if (res_.has_snapshot_acceleration) b->snapshot_acceleration(a);
      for (std::size_t j = 0; j < b->members.size(); ++j) {
        const int m = b->members[j];
        if (stopped_[m]) continue;
        res_.snapshot_time(m, k) = double(steps_[m]) * scene_.members[m].dt;
        for (int i = 0; i < scene_.members[m].grains; ++i) {
          res_.snapshot_velocity[(m * K + k) * n_max_ + i] = v[j * b->max_grains + i];
          res_.snapshot_displacement[(m * K + k) * n_max_ + i] = d[j * b->max_grains + i];
          if (res_.has_snapshot_acceleration)
            res_.snapshot_acceleration[(m * K + k) * n_max_ + i] = a[j * b->max_grains + i];
        }
      }
    }
  }
}

// The results so far plus the state to continue from; `samples_done` samples are finished.
void EnsembleRun::checkpoint(std::size_t samples_done) {
  collect_grain_observers(scene_, batches_, stopped_, res_);
  res_.complete = false;
  res_.grain_steps = grain_steps_;
  res_.wall_seconds = wall();
  Checkpoint& c = res_.checkpoint;
  c = Checkpoint{};
  c.present = true;
  c.samples_done = std::int64_t(samples_done);
  c.energy0 = energy0_;
  c.stopped = stopped_;
  for (std::size_t b = 0; b < batches_.size(); ++b)
    batches_[b]->save("batch" + std::to_string(b) + "/", c.blob_names, c.blobs);
  for (std::size_t m = 0; m < M_; ++m)
    if (!stopped_[m]) {
      res_.status_step[m] = steps_[m];
      res_.status_time[m] = double(steps_[m]) * scene_.members[m].dt;
    }
}

// Steps every member to sample s in launches of about options.launch_seconds, so that a stop
// request waits no longer than that. Where launches end changes nothing: a member's state carries
// its step and window, so the results are bitwise those of one launch per sample. False: a stop
// was requested before the sample was reached.
bool EnsembleRun::advance_to_sample(std::size_t s, LaunchPacer& pacer) {
  const double before = kernel_grain_steps_;
  bool stop_now = false, more = true;
  while (more && !stop_now) {
    const auto launch_start = clock::now();
    const std::int64_t chunk = pacer.steps(windows_, stopped_);
    const double launch_before = kernel_grain_steps_;
    more = false;
    for (auto& b : batches_) launch(*b, chunk, s, more);
    gather_progress();
    const double work = kernel_grain_steps_ - launch_before;
    pacer.measured(work, std::chrono::duration<double>(clock::now() - launch_start).count());
    stop_now = options_.stop_requested && options_.stop_requested();
  }
  // The kernels' counts (integers, exact in a double below 2^53), gathered after the last launch.
  grain_steps_ += kernel_grain_steps_ - before;
  return !more;
}

// One launch of batch b towards sample s, at most `chunk` steps, each member's ending at its next
// switch, where it takes the jump (so a checkpoint, always between launches, holds it: a resumed
// run starts after it, bitwise). `more`: some member has not reached the sample.
void EnsembleRun::launch(Batch& b, std::int64_t chunk, std::size_t s, bool& more) {
  std::vector<std::int64_t> targets;
  std::vector<const std::pair<std::int64_t, double>*> switching;
  for (int m : b.members) {
    const std::int64_t target = stopped_[m] ? steps_[m] : std::llround(times_[s] / scene_.members[m].dt);
    std::int64_t until = std::min(target, steps_[m] + chunk);
    const auto* next = next_switch(m);
    if (next && next->first <= until) until = next->first;
    switching.push_back(next && next->first == until ? next : nullptr);
    targets.push_back(until);
    more = more || until < target;
  }
  b.advance(targets);
  for (std::size_t j = 0; j < switching.size(); ++j)
    if (switching[j]) b.switch_drive(int(j), switching[j]->second);
}

// Member m's first switch after its present step (null: none left).
const std::pair<std::int64_t, double>* EnsembleRun::next_switch(int m) const {
  for (const auto& at : switches_[m])
    if (at.first > steps_[m]) return &at;
  return nullptr;
}

bool EnsembleRun::checkpoint_due(std::size_t s) const {
  const bool asked = options_.checkpoint_due && options_.checkpoint_due();
  return asked ||
         (options_.checkpoint_every > 0 &&
          times_[s] - last_checkpoint_time_ >= options_.checkpoint_every * (1 - 1e-12)) ||
         (options_.checkpoint_wall_seconds > 0 && wall() - last_checkpoint_wall_ >= options_.checkpoint_wall_seconds);
}

void EnsembleRun::finish(bool interrupted) {
  collect_grain_observers(scene_, batches_, stopped_, res_);
  for (std::size_t m = 0; m < M_; ++m) {
    if (stopped_[m]) continue;
    res_.status_step[m] = steps_[m];
    res_.status_time[m] = double(steps_[m]) * scene_.members[m].dt;
    res_.status_code[m] = int(interrupted ? Status::Interrupted : Status::Ok);
    res_.status_message[m] = interrupted ? "interrupted" : "ok";
  }
  res_.complete = !interrupted;
  res_.grain_steps = grain_steps_;
  res_.wall_seconds = wall();
}

RunResults EnsembleRun::run(const std::string& backend) {
  stamp_provenance(res_, backend);
  gather_progress();
  if (!options_.resume) {  // a resumed run has its t = 0 row (and energy0) from the checkpoint
    observe(0);
    take_snapshots(0.0);
  }
  RunProgress progress;
  progress.t_end = scene_.run.t_end;
  progress.members = int(M_);
  bool interrupted = false;
  last_checkpoint_time_ = first_sample_ ? times_[first_sample_ - 1] : 0.0;
  last_checkpoint_wall_ = wall();
  LaunchPacer pacer(scene_, options_.launch_seconds);
  if (scene_.observe.series.every_steps > 0) pacer.limit([this] { return series_.steps_to_next(steps_, stopped_); });
  for (std::size_t s = first_sample_; s < times_.size(); ++s) {
    if (!advance_to_sample(s, pacer)) {  // stopped mid-sample: sample s is not done
      interrupted = true;
      checkpoint(s);
      break;
    }
    observe(s + 1);
    take_snapshots(times_[s]);

    progress.time = times_[s];
    progress.grain_steps = grain_steps_;
    progress.wall_seconds = wall();
    progress.failed = int(std::count(stopped_.begin(), stopped_.end(), 1));
    progress.finished = s + 1 == times_.size() ? int(M_) - progress.failed : 0;
    if (options_.on_sample && !options_.on_sample(progress)) {
      interrupted = s + 1 < times_.size();
      if (interrupted) checkpoint(s + 1);
      break;
    }
    if (checkpoint_due(s) && options_.on_checkpoint && s + 1 < times_.size()) {
      checkpoint(s + 1);
      options_.on_checkpoint(res_);
      res_.checkpoint = Checkpoint{};
      last_checkpoint_time_ = times_[s];
      last_checkpoint_wall_ = wall();
    }
  }
  finish(interrupted);
  return std::move(res_);
}

}  // namespace

void stamp_provenance(RunResults& res, const std::string& backend) {
  res.chainsim_version = CHAINSIM_VERSION;
  res.git_revision = git_revision();
  res.kokkos_version =
      fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, KOKKOS_VERSION / 100 % 100, KOKKOS_VERSION % 100);
  res.backend = backend;
}

RunResults run_batches(const Scene& scene, const RunOptions& options, const std::string& backend,
                       std::chrono::steady_clock::time_point start, std::vector<std::unique_ptr<Batch>> batches) {
  return EnsembleRun(scene, options, start, std::move(batches)).run(backend);
}

RunResults run_scene(const Scene& scene, const RunOptions& options) {
  return run_on<CHAINSIM_EXECUTION_SPACE>(scene, options, CHAINSIM_BACKEND_NAME);
}

}  // namespace chainsim
