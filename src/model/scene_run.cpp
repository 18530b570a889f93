// [run] and [observe], read once the members are made: the duration against each member's
// step, the drive's start, the observers and snapshot times.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "model/chain.hpp"
#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {
namespace {

// Step counters are int64; 1e15 leaves a margin of 9000 and keeps t = k dt within 2^53 steps.
constexpr double kMaxSteps = 1e15;

}  // namespace

void read_run(const Reader& read, Scene& scene) {
  RunSpec& run = scene.run;
  if (!read.find("run", "t_end")) fail("run.t_end", "", "missing: how long to simulate");
  run.t_end = read.number("run", "t_end", 0);
  const std::string t_end_text = read.text("run", "t_end", 0);
  if (!(run.t_end > 0) || !std::isfinite(run.t_end)) fail("run.t_end", t_end_text, "must be a finite number > 0");
  run.sample_every = read.number("run", "sample_every", run.t_end / 100);
  const std::string sample_text = read.text("run", "sample_every", run.sample_every);
  if (!(run.sample_every > 0) || run.sample_every > run.t_end)
    fail("run.sample_every", sample_text, fmt::format("must be > 0 and at most run.t_end = {}", t_end_text));
  if (run.t_end / run.sample_every > 1e6)
    fail("run.sample_every", sample_text, fmt::format("more than 1e6 samples in run.t_end = {}", t_end_text));
  run.active_window = read.boolean("run", "active_window", run.active_window);
  run.fused_host_kernel = read.boolean("run", "fused_host_kernel", run.fused_host_kernel);
  run.grain_masses_always = read.boolean("run", "grain_masses_always", run.grain_masses_always);
  run.team_scratch = read.string("run", "team_scratch", run.team_scratch);
  if (run.team_scratch != "auto" && run.team_scratch != "on" && run.team_scratch != "off")
    fail("run.team_scratch", "\"" + run.team_scratch + "\"", "must be \"auto\", \"on\" or \"off\"");
  run.window_margin = int(read.integer("run", "window_margin", run.window_margin, 1, 1e6,
                                       "must be a whole number of grains from 1 to 1e6"));
  run.window_tolerance = read.number("run", "window_tolerance", run.window_tolerance);
  if (!(run.window_tolerance > 0 && run.window_tolerance < 1))
    fail("run.window_tolerance", read.text("run", "window_tolerance", run.window_tolerance), "must lie in (0, 1)");
  run.max_energy_drift = read.number("run", "max_energy_drift", run.max_energy_drift);
  if (!(run.max_energy_drift > 0) || !std::isfinite(run.max_energy_drift))
    fail("run.max_energy_drift", read.text("run", "max_energy_drift", run.max_energy_drift),
         "must be a finite number > 0");
  run.checkpoint_every = read.number("run", "checkpoint_every", run.checkpoint_every);
  if (!(run.checkpoint_every >= 0))
    fail("run.checkpoint_every", read.text("run", "checkpoint_every", run.checkpoint_every), "must be >= 0 (0: off)");
  run.checkpoint_wall_seconds = read.number("run", "checkpoint_wall_seconds", run.checkpoint_wall_seconds);
  if (!(run.checkpoint_wall_seconds >= 0))
    fail("run.checkpoint_wall_seconds", read.text("run", "checkpoint_wall_seconds", run.checkpoint_wall_seconds),
         "must be >= 0 (0: off)");
  for (auto& m : scene.members)
    if (m.auto_dt) m.dt = std::min(m.dt, energy_time_step(m, run.t_end, run.max_energy_drift));
}

void check_step_counts(const Reader& read, Scene& scene) {
  RunSpec& run = scene.run;
  const std::string t_end_text = read.text("run", "t_end", 0);
  const bool sample_given = read.find("run", "sample_every");
  const std::string sample_text = read.text("run", "sample_every", run.sample_every);
  const toml::node* dt_node = read.find("integrator", "dt");
  const bool dt_swept = dt_node && (dt_node->is_array() || dt_node->is_table());
  for (std::size_t k = 0; k < scene.members.size(); ++k) {
    const MemberSpec& m = scene.members[k];
    const std::string member = scene.members.size() > 1 ? fmt::format(" for member {}", k) : "";
    const std::string dt_text =
        m.auto_dt ? fmt::format("\"auto\" (= {:.3g}{} from integrator.accuracy = {})", m.dt, member,
                                read.text("integrator", "accuracy", m.accuracy))
                  : (dt_swept || !dt_node ? fmt::format("{}", m.dt) : repr(*dt_node)) + (dt_swept ? member : "");
    if (m.dt >= run.t_end)
      fail("integrator.dt", dt_text, fmt::format("must be smaller than run.t_end = {}", t_end_text));
    const double steps = run.t_end / m.dt;
    if (!(steps <= kMaxSteps))
      fail("integrator.dt", dt_text,
           fmt::format("run.t_end = {} takes {:.3g} steps; at most 1e15 are supported (int64 step counts, with margin)",
                       t_end_text, steps));
    if (sample_given && run.sample_every < m.dt)
      fail("run.sample_every", sample_text,
           fmt::format("shorter than integrator.dt = {}: samples would repeat a step; make it at least the step",
                       dt_text));
  }
  // Left out, sample_every is t_end / 100, but never below a step (no sample twice at one step).
  if (!sample_given)
    for (const auto& m : scene.members) run.sample_every = std::max(run.sample_every, m.dt);
  for (auto& m : scene.members) m.steps = std::llround(run.t_end / m.dt);
}

namespace {

// A member's drive k by the key that gave it: "drive" for the [drive] table, "drive[k]" (from 1) for [[drive]].
std::string drive_name(const Reader& read, std::size_t k) {
  return read.table("drive") ? std::string("drive") : fmt::format("drive[{}]", k + 1);
}

}  // namespace

void check_drive_start(const Reader& read, Scene& scene) {
  std::size_t driven = 0, idle = 0, first = 0, first_drive = 0;
  for (std::size_t k = 0; k < scene.members.size(); ++k)
    for (std::size_t j = 0; j < scene.members[k].drives.size(); ++j) {
      ++driven;
      if (scene.members[k].drives[j].start >= scene.run.t_end && idle++ == 0) first = k, first_drive = j;
    }
  if (idle == 0) return;
  const std::string name = drive_name(read, first_drive);
  const toml::node* start = read.table("drive") ? read.find("drive", "start") : nullptr;
  const bool swept = start && (start->is_array() || start->is_table());
  const double at = scene.members[first].drives[first_drive].start;
  const std::string start_text = swept || !start ? fmt::format("{}", at) : repr(*start);
  const std::string t_end = read.text("run", "t_end", scene.run.t_end);
  if (idle == driven)
    fail(name + ".start", start_text,
         fmt::format("not before run.t_end = {}{}: the drive would never act; start it earlier or run longer", t_end,
                     swept ? " in any member" : ""));
  if (!read.table("drive")) {  // a [[drive]] entry: each member has it alike
    scene.warnings.push_back(
        fmt::format("{}.start = {} is not before run.t_end = {}: that drive never acts", name, start_text, t_end));
    return;
  }
  scene.warnings.push_back(
      fmt::format("drive.start: {} of {} driven members start at or after run.t_end = {} (the "
                  "first: member {}, drive.start = {}): they run undriven",
                  idle, driven, t_end, first, start_text));
}

void place_drive_switches(const Reader& read, Scene& scene) {
  std::size_t moved = 0, first = 0;
  std::string what;
  for (std::size_t k = 0; k < scene.members.size(); ++k) {
    MemberSpec& m = scene.members[k];
    for (std::size_t j = 0; j < m.drives.size(); ++j) {
      DriveSpec& d = m.drives[j];
      const std::string name = drive_name(read, j);
      for (const double t : drive_switches(d, scene.run.t_end)) {
        const bool start = t == d.start;                               // a start at a phase; else the end
        const double on_step = double(std::llround(t / m.dt)) * m.dt;  // as the kernel's t = (step + 1) dt
        (start ? d.start : d.end) = on_step;
        (start ? d.start_given : d.end_given) = t;
        if (std::abs(on_step - t) <= 1e-9 * m.dt) continue;  // on a step but for round-off: not moved
        if (moved++ == 0)
          first = k, what = fmt::format("{}.{} = {} is not a whole number of steps of integrator.dt = {}: moved to {}",
                                        name, start ? "start" : "end", t, m.dt, on_step);
      }
      if (!(d.end > d.start))
        fail(name + ".end", fmt::format("{}", std::isnan(d.end_given) ? d.end : d.end_given),
             fmt::format("within a step of {}.start = {} (integrator.dt = {}): the drive would never act", name,
                         d.start, m.dt));
    }
  }
  if (moved == 0) return;
  scene.warnings.push_back(fmt::format(
      "{}, the nearest step, where the run rebuilds the integrator's history (a jump in the drive between "
      "steps would cost every method its order); {} switch{} moved in all, the first in member {} (chainsim "
      "info shows each member's drive as run)",
      what, moved, moved == 1 ? "" : "es", first));
}

void read_observe(const Reader& read, Scene& scene) {
  const RunSpec& run = scene.run;
  ObserveSpec& obs = scene.observe;
  obs.leading_peak = read.boolean("observe", "leading_peak", obs.leading_peak);
  obs.energy = read.boolean("observe", "energy", obs.energy);
  obs.front = read.boolean("observe", "front", obs.front);
  obs.pulse = read.boolean("observe", "pulse", obs.pulse);
  obs.peak_threshold = read.number("observe", "peak_threshold", obs.peak_threshold);
  if (!(obs.peak_threshold > 0 && obs.peak_threshold < 1))
    fail("observe.peak_threshold", read.text("observe", "peak_threshold", obs.peak_threshold), "must lie in (0, 1)");
  obs.snapshot_acceleration = read.boolean("observe", "snapshot_acceleration", obs.snapshot_acceleration);
  if (const toml::node* snaps = read.find("observe", "snapshots")) {
    if (!snaps->is_array() && !snaps->is_table())
      fail("observe.snapshots", repr(*snaps),
           "must be a list of times, { every = dt } or { linear = [a, b], count = n }");
    if (snaps->is_array() && snaps->as_array()->size() > 1000000)
      fail("observe.snapshots", repr(*snaps), "more than 1e6 snapshots");
    std::vector<double> times;
    if (snaps->is_table()) times = snapshot_range(*snaps, run.t_end);
    for (std::size_t k = 0; snaps->is_array() && k < snaps->as_array()->size(); ++k) {
      const toml::node& t = *snaps->as_array()->get(k);
      const double x = Reader::as_number("observe.snapshots", t);
      if (!(x >= 0) || !std::isfinite(x))
        fail("observe.snapshots", repr(*snaps), fmt::format("time {} must be finite and >= 0", repr(t)));
      times.push_back(x);
    }
    std::vector<double> beyond;  // e.g. --set run.t_end shortened a scene: not an error, but say so (once)
    for (double x : times) (x > run.t_end ? beyond : obs.snapshots).push_back(x);
    if (beyond.size() == 1)
      scene.warnings.push_back(
          fmt::format("observe.snapshots: t = {} lies beyond run.t_end = {}, skipped", beyond[0], run.t_end));
    else if (beyond.size() > 1)
      scene.warnings.push_back(fmt::format(
          "observe.snapshots: {} times (t = {} to {}) lie beyond run.t_end = {}, skipped", beyond.size(),
          *std::min_element(beyond.begin(), beyond.end()), *std::max_element(beyond.begin(), beyond.end()), run.t_end));
  }
  read_series(read, scene);
}

}  // namespace detail
}  // namespace chainsim
