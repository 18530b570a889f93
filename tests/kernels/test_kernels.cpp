// The optimised kernel against the straightforward path: the active window, the force-law fast
// paths and the fused passes must not change the physics beyond round-off. Each case runs on
// every execution space of the build and equals Serial's run bitwise.
#include <catch2/catch.hpp>
#include <cmath>

#include "ensemble/batch.hpp"
#include "ensemble/footprint.hpp"
#include "kernels/advance.hpp"
#include "kernels/laws/hertz.hpp"  // the paper family (Widest below)
#include "execution_spaces.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::ExecutionSpaces;
using chainsim::test::members_built_on;
using chainsim::test::scene_from;

namespace {

const char* chain_scene = R"(
[chain]
grains = 2000
[kick]
v_i = [1e-6, 0.01, 1.0, 6.0]
[integrator]
method = ["gear4", "gear6", "verlet"]
dt = 5e-4
[run]
t_end = 12.0
[observe]
energy = true
pulse = true)";

double worst_relative(const Table& a, const Table& b, int& mismatched_nan) {
  double worst = 0;
  mismatched_nan = 0;
  for (std::size_t k = 0; k < a.data.size(); ++k) {
    const double x = a.data[k], y = b.data[k];
    if (std::isnan(x) || std::isnan(y)) {
      mismatched_nan += std::isnan(x) != std::isnan(y);
      continue;
    }
    if (x != y) worst = std::max(worst, std::abs(x - y) / std::max(std::abs(x), std::abs(y)));
  }
  return worst;
}

// The straightforward path: one chain, gear4, three plain loops over all grains, the general
// pow-based excess force, no window, no fused passes; the same peak rule.
std::vector<double> plain_gear4_peaks(const MemberSpec& s, double t_end) {
  const int N = s.grains;
  std::vector<double> r0(N + 1), r1(N + 1), r2(N + 1), r3(N + 1), force(N + 1), coef(N), inv(N);
  std::vector<double> peak(N, NAN);
  for (int i = 0; i < N; ++i) {
    coef[i] = s.mass * s.gravity * (i + 1);
    inv[i] = 1.0 / equilibrium_overlap(s.mass, s.gravity, s.eta, s.p, i + 1);
  }
  const double dt = s.dt, scale = dt * dt / (2 * s.mass);
  r1[0] = s.v_i * dt;
  const double f1 = coef[0] * s.p * inv[0];  // exact initial jerk, as the engine starts
  r3[0] = -f1 * s.v_i / s.mass * dt * dt * dt / 6;
  r3[1] = f1 * s.v_i / s.mass * dt * dt * dt / 6;
  peak[0] = s.v_i;
  const long steps = std::lround(t_end / dt);
  for (long step = 0; step < steps; ++step) {
    std::vector<double> v_old(r1.begin(), r1.end()), a_old(r2.begin(), r2.end());
    for (int i = 0; i < N; ++i) {  // predict
      r0[i] += r1[i] + r2[i] + r3[i];
      r1[i] += 2 * r2[i] + 3 * r3[i];
      r2[i] += 3 * r3[i];
    }
    for (int i = 0; i < N; ++i) {  // contact forces, general law
      const double x = std::max((r0[i] - r0[i + 1]) * inv[i], -1.0);
      force[i + 1] = coef[i] * std::expm1(s.p * std::log1p(x));
    }
    for (int i = 0; i < N; ++i) {  // correct
      const double c = (force[i] - force[i + 1]) * scale - r2[i];
      r0[i] += c / 6, r1[i] += 5 * c / 6, r2[i] += c, r3[i] += c / 3;
      if (std::isnan(peak[i]) && a_old[i] > 0 && r2[i] <= 0 && r1[i] > 1e-3 * s.v_i * dt) {
        double frac;
        peak[i] = step_maximum(v_old[i], a_old[i], r1[i], r2[i], frac) / dt;
      }
    }
  }
  return peak;
}

// Space's run of the scene's members whose families it has kernels for (all the build has, on its
// own space), checked bitwise against Serial's where Serial has them too (the cover's: itself, on
// Serial).
template <class Space>
RunResults run_against_serial(const Scene& scene) {
  using chainsim::test::ReferenceSpace;
  const std::string reference = chainsim::test::backend_name<ReferenceSpace>();
  const std::string backend = chainsim::test::backend_name<Space>();
  const Scene mine = members_built_on(scene, {backend});
  if (std::is_same<Space, ReferenceSpace>::value) return chainsim::test::cached_run(reference, mine);
  RunResults r = run_scene_on(backend, mine);
  const Scene both = members_built_on(scene, {reference, backend});
  INFO(backend << " against " << reference << " (" << both.members.size() << " of " << mine.members.size()
               << " members)");
  chainsim::test::require_same(chainsim::test::cached_run(reference, both),
                               both.members.size() == mine.members.size() ? r : run_scene_on(backend, both));
  return r;
}

}  // namespace

// The memory estimate's state sizes (footprint.cpp, which includes no Kokkos header) are the
// integrators' own.
TEST_CASE("the memory estimate counts each method's state values", "[kernels][footprint]") {
  CHECK(state_values(Method::Gear4) == method::Gear4::values);
  CHECK(state_values(Method::Gear6) == method::Gear6::values);
  CHECK(state_values(Method::Verlet) == method::Verlet::values);
}

TEMPLATE_LIST_TEST_CASE("active window on and off give the same peaks, energies and pulses", "[kernels][window]",
                        ExecutionSpaces) {
  const RunResults on = run_against_serial<TestType>(scene_from(chain_scene));
  const RunResults off = run_against_serial<TestType>(scene_from(chain_scene, {"run.active_window=false"}));
  int nan_peaks = 0, nan_pulse = 0, nan_energy = 0;
  const double peaks = worst_relative(on.peak_value, off.peak_value, nan_peaks);
  const double times = worst_relative(on.peak_time, off.peak_time, nan_peaks);
  (void)worst_relative(on.max_compression, off.max_compression, nan_pulse);
  // Compression ahead of the signal is ~1e-25 without the window and 0 with it: compare each
  // member's contacts against that member's largest compression.
  double pulse = 0;
  for (std::size_t m = 0; m < on.max_compression.rows; ++m) {
    double scale = 0;
    for (std::size_t i = 0; i < on.max_compression.cols; ++i)
      scale = std::max(scale, std::abs(off.max_compression(m, i)));
    for (std::size_t i = 0; i < on.max_compression.cols; ++i)
      if (scale > 0) pulse = std::max(pulse, std::abs(on.max_compression(m, i) - off.max_compression(m, i)) / scale);
  }
  const double energy = worst_relative(on.energy_total, off.energy_total, nan_energy);
  INFO("worst relative differences: peaks " << peaks << ", times " << times << ", compression " << pulse << ", energy "
                                            << energy << "; grain-steps " << on.grain_steps << " vs "
                                            << off.grain_steps);
  CHECK(nan_peaks == 0);
  CHECK(nan_pulse == 0);
  // Neglected: a field below 1e-20 v_i beyond the window; the strong kicks' opening contacts
  // amplify that to round-off. Measured: peaks 2.7e-14, times 5.7e-15, energy 1.8e-13 (the
  // margins 3x that).
  CHECK(peaks < 8e-14);
  CHECK(times < 2e-14);
  CHECK(pulse < 1e-6);  // stored in float
  CHECK(energy < 5e-13);
  CHECK(on.grain_steps < 0.8 * off.grain_steps);  // the window saved work
}

// grain_steps counts what the kernels integrated: each step's window, summed in the kernel. It
// is an integer, M N steps without the window, and the same however the run is cut into launches
// (the trapezoid over a launch's first and last window it replaced was neither: 32035508.5).
TEST_CASE("grain-steps are counted exactly, whatever the launches", "[kernels][window]") {
  const Scene scene = scene_from(chain_scene, {"kick.v_i=[0.01, 6.0]", "integrator.method=\"gear4\"", "run.t_end=4.0"});
  RunOptions few, many;
  few.launch_seconds = 10;     // a launch per sample
  many.launch_seconds = 1e-4;  // launches of a step or a few, each growing the window
  const RunResults a = run_scene(scene, few), b = run_scene(scene, many);
  INFO("grain-steps " << a.grain_steps << " and " << b.grain_steps);
  CHECK(a.grain_steps == b.grain_steps);
  CHECK(a.grain_steps == std::floor(a.grain_steps));
  CHECK(a.grain_steps < 0.5 * 2 * 2000 * 8000.0);  // the window saved work
  const RunResults off = run_scene(scene_from(chain_scene, {"kick.v_i=[0.01, 6.0]", "integrator.method=\"gear4\"",
                                                            "run.t_end=4.0", "run.active_window=false"}),
                                   many);
  CHECK(off.grain_steps == 2 * 2000 * 8000.0);  // M N steps, t_end / dt = 8000
}

TEMPLATE_LIST_TEST_CASE("the fused host step, the two-pass step and team scratch agree bitwise", "[kernels][fused]",
                        ExecutionSpaces) {
  // Same arithmetic per grain in another order of loops, or on copies of the rows in team
  // scratch (the GPU's path, run here on the host): every observer must be bitwise equal,
  // across the laws' fast and general paths, both precisions, gravity on and off.
  const char* scene_text = R"(
    [chain]
    grains = 500
    p = [1.5, 1.37, 2.5]
    gravity = [1.0, 0.0]
    [kick]
    v_i = [0.01, 3.0]
    [integrator]
    method = ["gear4", "gear6", "verlet"]
    precision = ["double", "float"]
    dt = 1e-3
    [run]
    t_end = 6.0
    [observe]
    energy = true
    pulse = true
    snapshots = [3.0])";
  // The largest scratch request here (gear6 double, two passes: 7 rows of 504) fits the host's
  // level-0 limit, so "on" really runs every member from scratch.
  using Widest = Advance<Kokkos::DefaultHostExecutionSpace, double, method::Gear6, family_index("paper")>;
  AdvanceOptions two_pass_options;
  two_pass_options.fused_host = false;
  CHECK(Widest(Widest::State(), two_pass_options).scratch_bytes(504) <=
        std::size_t(Widest::Policy::scratch_size_max(0)));

  const std::string backend = chainsim::test::backend_name<TestType>();
  const RunResults fused = run_against_serial<TestType>(scene_from(scene_text));
  auto differences = [](const Table& a, const Table& b) { return test::count_differences(a.data, b.data); };
  for (const auto& sets :
       std::vector<std::vector<std::string>>{{"run.fused_host_kernel=false"},
                                             {"run.team_scratch=\"on\""},
                                             {"run.team_scratch=\"on\"", "run.fused_host_kernel=false"}}) {
    const RunResults other = run_scene_on(backend, members_built_on(scene_from(scene_text, sets), {backend}));
    INFO("fused, global rows vs " << sets.front() << (sets.size() > 1 ? ", " + sets.back() : std::string()));
    CHECK(differences(fused.peak_value, other.peak_value) == 0);
    CHECK(differences(fused.peak_time, other.peak_time) == 0);
    CHECK(differences(fused.max_compression, other.max_compression) == 0);
    CHECK(differences(fused.pulse_displacement, other.pulse_displacement) == 0);
    CHECK(differences(fused.energy_total, other.energy_total) == 0);
    CHECK(differences(fused.window_grains, other.window_grains) == 0);
    CHECK(test::count_differences(fused.snapshot_velocity, other.snapshot_velocity) == 0);
  }
  REQUIRE(scene_from(scene_text).members.size() == 72);
  CHECK(fused.member_count() == members_built_on(scene_from(scene_text), {backend}).members.size());
  int peaks = 0;
  for (double v : fused.peak_value.data) peaks += !std::isnan(v);
  CHECK(peaks > 140 * int(fused.member_count()));  // the observers had something to see
}

TEMPLATE_LIST_TEST_CASE("the kernel's peaks equal a plain three-loop gear4 with the pow law, to round-off",
                        "[kernels][reference]", ExecutionSpaces) {
  const Scene scene = scene_from(R"(
    [chain]
    grains = 400
    [kick]
    v_i = [0.01, 2.0]
    [integrator]
    dt = 5e-4
    [run]
    t_end = 4.0)");
  const RunResults r = run_against_serial<TestType>(scene);
  for (std::size_t m = 0; m < scene.members.size(); ++m) {
    const std::vector<double> plain = plain_gear4_peaks(scene.members[m], 4.0);
    double worst = 0;
    int compared = 0, mismatched = 0;
    for (int i = 0; i < 400; ++i) {
      const double a = r.peak_value(m, i), b = plain[i];
      if (std::isnan(a) || std::isnan(b)) {
        mismatched += std::isnan(a) != std::isnan(b);
        continue;
      }
      worst = std::max(worst, std::abs(a - b) / std::abs(b));
      ++compared;
    }
    INFO("v_i = " << scene.members[m].v_i << ": " << compared << " peaks, worst relative difference " << worst);
    CHECK(compared > 100);
    CHECK(mismatched == 0);
    // The order of operations differs (Hertz fast path vs expm1/log1p): round-off, not bitwise.
    // Measured 1.5e-14.
    CHECK(worst < 4.5e-14);
  }
}
