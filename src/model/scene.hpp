// A scene: what to simulate, read from TOML, validated, and expanded into ensemble members.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "model/scene_files.hpp"

namespace chainsim {

// Bad input, one line: "chain.p = -1: must be > 0". The CLI prints it and exits with status 2.
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class Precision { Double, Float };

// integrator.method: the kernels' steps (kernels/integrators.hpp) by the scene's names.
enum class Method { Gear4, Gear6, Verlet };
inline constexpr Method kMethods[] = {Method::Gear4, Method::Gear6, Method::Verlet};
constexpr const char* method_name(Method m) {
  return m == Method::Gear6 ? "gear6" : m == Method::Verlet ? "verlet" : "gear4";
}
// The method of that name; false (m untouched) if there is none.
inline bool method_named(const std::string& name, Method& m) {
  for (Method k : kMethods)
    if (name == method_name(k)) return m = k, true;
  return false;
}

// The paper's units and chain (g = 1, diameter 100, mass 1) and its Hertz constant: the potential
// V = b delta^(5/2), so the force f = eta delta^(3/2) with eta = 5b/2 (paper, after Eq. 3).
namespace paper {
constexpr double b = 5657.0;
constexpr double hertz_eta = 2.5 * b;
}  // namespace paper

// Grains that differ ([chain.grains]): one mass and one radius per grain, top (grain 1) first.
// The members made from one profile share it. Absent (null): every grain has chain.mass and
// chain.diameter / 2, and the member runs on the uniform chain's kernels.
struct GrainProfile {
  std::vector<double> mass, radius;
  std::string summary;  // how it was made, one line for `info`: "radius taper q = 0.98, mass ~ radius^3"
};

// The interaction of neighbouring grains.
//   power_law: one-sided contact f = eta overlap^p (the paper's; default)
//   Two-sided lattice bonds, r = elongation of a bond from its rest length, f = -dV/dr:
//   fput:  V = k1 r^2 / 2 + k2 r^3 / 3 + k3 r^4 / 4     (harmonic: k2 = k3 = 0)
//   toda:  V = (a / b) (exp(-b r) - 1 + b r)
//   morse: V = depth (1 - exp(-alpha r))^2
//   lennard_jones: V = epsilon ((s / d)^12 - 2 (s / d)^6 + 1), d = s + r, s the rest spacing
enum class Potential : int { PowerLaw = 0, Fput = 1, Toda = 2, Morse = 3, LennardJones = 4 };
struct LatticeSpec {
  Potential potential = Potential::PowerLaw;
  double k1 = 0, k2 = 0, k3 = 0;    // fput
  double a = 0, b = 0;              // toda
  double depth = 0, alpha = 0;      // morse
  double epsilon = 0, spacing = 0;  // lennard_jones
};

// What bounds the chain at each end. The floor under a vertical chain is the bottom wall.
// Periodic closes the chain into a ring (grain N touches grain 1): no gravity, both ends.
enum class End : int { Free = 0, Wall = 1, Periodic = 2 };

// [striker]: a grain of its own mass and radius arriving at the top grain with `velocity`, just
// touching it at t = 0 (the laboratory's impact). It replaces the kick.
struct StrikerSpec {
  bool present = false;
  double mass = 1, velocity = 0, radius = 50;
};

// [damping]: losses, each sweepable, all 0 by default (no losses: the elastic kernels).
//   onsite         -gamma v on every grain, or on onsite_grains only (PULSEDYN's dissipation)
//   contact        a dashpot gamma_c d(overlap)/dt in every contact, the floor's included
//   kuwabara_kono  viscoelastic Hertz: gamma_kk overlap^(1/2) d(overlap)/dt (Kuwabara & Kono)
// A contact never pulls: elastic + dissipative force is clamped at 0. The striker's and a top
// wall's contacts stay elastic. Velocity Verlet is refused for such members (its second half
// kick would need the force at the new velocity: an implicit step).
//   onsite_values  one gamma per grain instead (damping.onsite = { grains, values } or { per_mass }):
//                  onsite is then their largest, onsite_grains null
struct DampingSpec {
  double onsite = 0, contact = 0, kuwabara_kono = 0;
  std::shared_ptr<const std::vector<int>> onsite_grains;     // 0-based; null: every grain
  std::shared_ptr<const std::vector<double>> onsite_values;  // per grain; null: onsite (on onsite_grains)
  bool any() const { return onsite > 0 || contact > 0 || kuwabara_kono > 0; }
  bool onsite_at(int grain) const;
  double onsite_gamma(int grain) const;  // the drag coefficient on this grain (0 where none)
};

// [drive] (one table) or [[drive]] (any number): each a sinusoid switched on at `start` and off at
// `end`, its frequency ramped linearly; with phase = "start" (the default) the phase counts from start,
//   phase(t) = 2 pi ((t - start) / period + ramp (t - start)^2 / 2)   (+ pi/2 for "cosine"),
// with phase = "absolute" from t = 0 (PULSEDYN's), phase(t) = 2 pi (t / period + ramp t^2 / 2) (+ pi/2),
// either a force amplitude sin(phase) on `grains` (1-based in the scene, or every grain) or the
// displacement amplitude sin(phase) of a wall, top or bottom (a wall holds its place after
// `end`; at most one per end). PULSEDYN's forcing (PULSEDYN has no moving boundary). The work W
// they do is booked: the energy observer's balance is E + D - W = E(0).
enum class DriveKind : int { None = 0, Force = 1, TopWall = 2, BottomWall = 3 };
struct DriveSpec {
  DriveKind kind = DriveKind::None;
  std::shared_ptr<const std::vector<int>> grains;  // Force: 0-based, sorted; null: every grain
  double amplitude = 0, period = 1, start = 0, end = HUGE_VAL, ramp = 0;
  bool cosine = false;
  bool absolute_phase = false;  // phase = "absolute": the phase counts from t = 0, not from start
  // A switch where the value jumps (model/chain.hpp, drive_switches) is moved onto the nearest step
  // boundary (place_drive_switches): start and end are then as run, these as the scene gave them
  // (NaN: no switch there).
  double start_given = NAN, end_given = NAN;
  bool any() const { return kind != DriveKind::None; }
  bool wall() const { return kind == DriveKind::TopWall || kind == DriveKind::BottomWall; }
  // The fastest angular frequency it reaches before run.t_end: dt = "auto" resolves it. (Its
  // value at time t is the kernels' SineDrive, kernels/chain_state.hpp: one formula.)
  double omega_max = 0;
};

// [initial]: displacement and velocity of every grain at t = 0 (beside the kick), from lists,
// seeded random perturbations, a chainsim output or a text file of columns. Null: the chain starts at rest in its
// static state.
struct InitialState {
  std::vector<double> displacement, velocity;  // size grains each
  std::string summary;
};

// One member of the ensemble: a chain, a kick and an integrator.
struct MemberSpec {
  int grains = 2000;
  double diameter = 100.0, mass = 1.0, eta = paper::hertz_eta, p = 1.5, gravity = 1.0;
  double v_i = 0.0;
  Method method = Method::Gear4;
  Precision precision = Precision::Double;
  double dt = 5e-4;
  bool auto_dt = false;    // dt = "auto": chosen by auto_time_step from `accuracy`
  double accuracy = 1e-4;  // target relative error of the leading peak, for dt = "auto"
  std::int64_t steps = 0;  // llround(run.t_end / dt), at most 1e15: filled once the scene is validated

  // Beyond the paper's chain (docs/models.md); the defaults are the paper's.
  std::shared_ptr<const GrainProfile> profile;  // null: uniform grains
  LatticeSpec lattice;                          // potential = power_law: the contact above
  End top = End::Free, bottom = End::Wall;
  double precompression = 0;  // static force F0 on every contact (gravity = 0)
  StrikerSpec striker;
  std::shared_ptr<const InitialState> initial;  // null: at rest, the top grain kicked with v_i
  DampingSpec damping;
  std::vector<DriveSpec> drives;  // [drive] or [[drive]]: every drive of the member, in the scene's order

  bool driven() const { return !drives.empty(); }
  double mass_of(int grain) const { return profile ? profile->mass[grain] : mass; }
  double radius_of(int grain) const { return profile ? profile->radius[grain] : diameter / 2; }
  // The speed the signal starts with: the striker's or the kick's (it scales the thresholds).
  double signal_speed() const { return striker.present ? striker.velocity : v_i; }
};

// The two frequencies that bound the time step: the fastest linear mode of the precompressed
// chain, omega = 2 sqrt(k / m) with k = p eta delta^(p-1) at the stiffest static contact (paper
// Eq. 4 and 8), and the kick's collision, the same with the overlap o of m v_i^2 / 2 =
// eta o^(p+1) / (p+1). Zero where there is none (no gravity, no kick).
struct TimeScales {
  double linear = 0, kick = 0;
};
TimeScales time_scales(const MemberSpec& m);

// dt = "auto": dt = min over the two scales of C * accuracy^(1/q) / omega (omega dt <= 0.5),
// with C and q measured per method (docs/performance.md "Speed against accuracy"). Throws SceneError when
// there is no time scale at all.
double auto_time_step(const MemberSpec& m);

// dt = "auto", second bound (applied once the run section is known): Gear4 and Gear6 are not
// symplectic, so their energy error grows with the run; the step keeps the worst case (the
// highest linear mode fully excited, as in very short chains) below a quarter of
// run.max_energy_drift over run.t_end. Infinite for Verlet and where there is no linear mode.
double energy_time_step(const MemberSpec& m, double t_end, double max_energy_drift);

struct RunSpec {
  double t_end = 0;
  double sample_every = 0;  // 0: t_end / 100
  bool active_window = true;
  bool fused_host_kernel = true;      // false: the device's two-pass step on the host (for checks)
  bool grain_masses_always = false;   // true: every member on the per-grain-mass kernels (for checks)
  std::string team_scratch = "auto";  // state in team scratch: auto (devices, where it fits), on, off
  int window_margin = 16;
  double window_tolerance = 1e-20;  // relative to v_i dt
  long max_members = 100000;
  double max_energy_drift = 1e-2;       // |E(t) - E(0)| / E(0) beyond this stops a member (energy observer)
  double checkpoint_every = 0;          // simulated time between checkpoints (0: off)
  double checkpoint_wall_seconds = 60;  // wall time between checkpoints (0: off)
};

// [observe.series]: the time series of chosen grains (PULSEDYN's per-grain output): displacement,
// velocity, acceleration, kinetic energy and the potential energy of the contact below each.
struct SeriesSpec {
  std::vector<int> grains;       // 0-based, in the order given; empty: no series
  std::int64_t every_steps = 0;  // also every k steps of each member (0: at the samples only)
  bool any() const { return !grains.empty(); }
};

struct ObserveSpec {
  bool leading_peak = true;
  bool energy = false;
  bool front = false;
  bool pulse = false;  // largest compression per contact, displacement left by the pulse
  std::vector<double> snapshots;
  bool snapshot_acceleration = false;  // the acceleration profile in snapshots too
  double peak_threshold = 1e-3;  // a leading peak must exceed this fraction of v_i
  SeriesSpec series;
};

struct Scene {
  std::vector<MemberSpec> members;
  std::vector<std::string> swept;  // keys that vary across members, in expansion order
  RunSpec run;
  ObserveSpec observe;
  std::string output_path;
  std::string text;  // the scene as given (after --set), stored in the output
  std::vector<std::pair<std::string, std::string>> input_files;  // (key, path as named): the files it reads
  std::vector<std::string> warnings;                             // accepted but worth telling the user
};

// Reads a scene file; `overrides` are "key=value" strings (value in TOML syntax, or a bare
// string) applied before validation. Throws SceneError, one line naming the key and the text
// written. A scene (with its overrides) is at most 1 MiB of UTF-8; numbers must fit their type
// (int64, or a double: 1e400 and 1e-400 are refused, subnormals such as 4.9e-324 accepted); a
// member may take at most 1e15 steps; a given sample_every must not be below any member's dt.
// The files the scene names are read by `files` (a run's: io/scene_files.hpp); without them, a
// scene that names one is refused.
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {}, const SceneFiles& files = {});
Scene parse_scene(const std::string& toml_text, const std::string& origin,
                  const std::vector<std::string>& overrides = {}, const SceneFiles& files = {});

// The sample times of a run: every sample_every, the snapshot times, and t_end, sorted, unique.
std::vector<double> sample_times(const Scene& scene);

}  // namespace chainsim
