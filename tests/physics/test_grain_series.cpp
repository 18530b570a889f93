// observe.series (issue 28): each chosen grain's displacement, velocity, acceleration, kinetic
// energy and the potential energy of the contact below it, at every sample and every k steps;
// snapshot times as ranges, and the acceleration in snapshots.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "ensemble/run.hpp"
#include "analysis/info.hpp"
#include "helpers.hpp"
#include "io/hdf5_file.hpp"

using namespace chainsim;
using chainsim::test::scene_from;

namespace {

// The paper's chain, short: precompressed Hertz contacts, a floor, a kicked top grain.
const char* hertz_chain = R"(
[chain]
grains = 60
[kick]
v_i = 1.0
[integrator]
method = "gear4"
dt = 1e-3
[run]
t_end = 1.0
sample_every = 0.1
[observe]
energy = true
snapshots = [0.5]
snapshot_acceleration = true
[observe.series]
grains = { first = 1, last = 60 }
)";

// An FPUT chain between walls, every grain displaced (a sine), k2 and k3 both on.
const char* fput_walls = R"(
[chain]
grains = 16
gravity = 0.0
potential = "fput"
top = "wall"
bottom = "wall"
[chain.fput]
k1 = 1.0
k2 = 0.3
k3 = 0.5
[initial]
displacement = { grains = [2, 5, 6, 11, 16], values = [0.2, -0.3, 0.25, 0.1, -0.15] }
velocity = { grains = [1, 9], values = [0.3, -0.2] }
[integrator]
method = "verlet"
dt = 2e-3
[run]
t_end = 4.0
sample_every = 0.25
active_window = false
[observe]
leading_peak = false
energy = true
[observe.series]
grains = { first = 1, last = 16 }
)";

// A Toda ring, a horizontal Hertz chain struck by a striker, and a lattice driven by its top wall.
const char* toda_ring = R"(
[chain]
grains = 12
gravity = 0.0
potential = "toda"
top = "periodic"
bottom = "periodic"
[chain.toda]
a = 1.0
b = 2.0
[kick]
v_i = 0.8
[integrator]
method = "gear6"
dt = 2e-3
[run]
t_end = 3.0
sample_every = 0.2
[observe]
leading_peak = false
energy = true
[observe.series]
grains = { first = 1, last = 12 }
)";

const char* struck = R"(
[chain]
grains = 30
gravity = 0.0
[striker]
mass = 2.0
velocity = 1.0
[integrator]
method = "gear6"
dt = 1e-3
[run]
t_end = 2.0
sample_every = 0.1
[observe]
energy = true
[observe.series]
grains = { first = 1, last = 30 }
)";

const char* wall_driven = R"(
[chain]
grains = 20
gravity = 0.0
potential = "morse"
top = "wall"
bottom = "wall"
[chain.morse]
depth = 1.0
alpha = 1.5
[drive]
wall = "top"
amplitude = 0.05
period = 1.7
[integrator]
method = "gear6"
dt = 2e-3
[run]
t_end = 3.0
sample_every = 0.2
[observe]
leading_peak = false
energy = true
[observe.series]
grains = { first = 1, last = 20 }
)";

std::size_t T(const RunResults& r) { return r.series_time.cols; }
std::size_t G(const RunResults& r) { return r.series_grains.size(); }
double at(const std::vector<double>& v, const RunResults& r, std::size_t m, std::size_t t, std::size_t g) {
  return v[(m * T(r) + t) * G(r) + g];
}

}  // namespace

TEST_CASE("the grains' kinetic and potential energies sum to /energy/total at every sample", "[physics][series]") {
  const std::string scene = GENERATE(as<std::string>{}, hertz_chain, fput_walls, toda_ring, struck, wall_driven);
  const RunResults r = run_scene(scene_from(scene));
  REQUIRE(r.complete);
  REQUIRE(r.has_series);
  REQUIRE(G(r) == std::size_t(r.members.grains[0]));
  // Without every_steps the stops are the samples: the same times, bitwise.
  REQUIRE(T(r) == r.energy_time.cols);
  double worst = 0;
  for (std::size_t s = 0; s < T(r); ++s) {
    CHECK(r.series_time(0, s) == r.energy_time(0, s));
    double sum = 0, scale = 0;
    for (std::size_t g = 0; g < G(r); ++g) {
      const double ke = at(r.series_kinetic, r, 0, s, g), pe = at(r.series_potential, r, 0, s, g);
      sum += ke + pe;
      scale += std::abs(ke) + std::abs(pe);
    }
    if (r.has_striker) {  // the striker's own kinetic energy (no weight: a horizontal chain)
      const double v = r.striker_velocity(0, s);
      sum += 0.5 * r.striker_mass[0] * v * v;
      scale += 0.5 * r.striker_mass[0] * v * v;
    }
    INFO("sample " << s << ": sum " << sum << ", /energy/total " << r.energy_total(0, s));
    if (scale == 0) {  // at rest (the driven wall's chain at t = 0): nothing anywhere
      CHECK(r.energy_total(0, s) == 0);
      continue;
    }
    worst = std::max(worst, std::abs(sum - r.energy_total(0, s)) / scale);
  }
  // Measured at most 4.4e-16 on these chains (the sums' order differs): 1.2e-15 allows 2.7x.
  INFO("largest relative difference " << worst);
  CHECK(worst <= 1.2e-15);
}

TEST_CASE("at a snapshot the series' velocity, displacement and acceleration are the snapshot's, bitwise",
          "[physics][series]") {
  const RunResults r = run_scene(scene_from(hertz_chain));
  REQUIRE(r.has_snapshot_acceleration);
  const std::size_t K = r.snapshot_request.size(), N = r.max_grains();
  REQUIRE(K == 1);
  std::size_t s = 0;
  while (s < T(r) && r.series_time(0, s) != r.snapshot_time(0, 0)) ++s;
  REQUIRE(s < T(r));
  int differ = 0, moving = 0;
  for (std::size_t g = 0; g < G(r); ++g) {
    const std::size_t i = std::size_t(r.series_grains[g] - 1);
    differ += at(r.series_velocity, r, 0, s, g) != r.snapshot_velocity[i];
    differ += at(r.series_displacement, r, 0, s, g) != r.snapshot_displacement[i];
    differ += at(r.series_acceleration, r, 0, s, g) != r.snapshot_acceleration[i];
    moving += r.snapshot_acceleration[i] != 0;
  }
  CHECK(differ == 0);
  CHECK(moving > 10);  // the pulse is inside the chain at t = 0.5: a comparison of something
  CHECK(r.snapshot_acceleration.size() == K * N);
}

TEST_CASE("the recorded acceleration is the bonds' force over the mass at the recorded positions",
          "[physics][series]") {
  // F(d) = k1 d - k2 d^2 + k3 d^3 at compression d = psi_i - psi_i+1 (kernels/bonds/fput.hpp);
  // the walls stand at psi = 0. Verlet evaluates the force at the positions it keeps; Gear at its
  // predicted ones, which the corrector then moves by 3/20 of the step's acceleration error.
  const std::string method = GENERATE(as<std::string>{}, "verlet", "gear6");
  const RunResults r = run_scene(scene_from(fput_walls, {"integrator.method=" + method}));
  REQUIRE(r.complete);
  auto force = [](double d) { return d * (1.0 - 0.3 * d + 0.5 * d * d); };
  const std::size_t N = G(r);
  double worst = 0, scale = 0;
  for (std::size_t s = 1; s < T(r); ++s)
    for (std::size_t i = 0; i < N; ++i) {
      const double above = i == 0 ? 0.0 : at(r.series_displacement, r, 0, s, i - 1);
      const double below = i + 1 == N ? 0.0 : at(r.series_displacement, r, 0, s, i + 1);
      const double psi = at(r.series_displacement, r, 0, s, i);
      const double a = force(above - psi) - force(psi - below);  // m = 1
      worst = std::max(worst, std::abs(at(r.series_acceleration, r, 0, s, i) - a));
      scale = std::max(scale, std::abs(a));
    }
  INFO(method << ": largest difference " << worst << " of accelerations up to " << scale);
  REQUIRE(scale > 0.1);
  // Measured 2.6e-16 (verlet) and 6.4e-16 (gear6: its corrector's move is below round-off on this
  // smooth chain at dt = 2e-3) of the largest acceleration: 3x that.
  CHECK(worst <= (method == "verlet" ? 8e-16 : 2e-15) * scale);
}

TEST_CASE("a grain range is the explicit list and a list keeps its order", "[scene][series]") {
  const Scene range = scene_from(hertz_chain, {"observe.series.grains={ first = 3, last = 7 }"});
  const Scene list = scene_from(hertz_chain, {"observe.series.grains=[3, 4, 5, 6, 7]"});
  CHECK(range.observe.series.grains == std::vector<int>{2, 3, 4, 5, 6});
  CHECK(list.observe.series.grains == range.observe.series.grains);
  CHECK(scene_from(hertz_chain, {"observe.series.grains=[9, 1, 4]"}).observe.series.grains ==
        std::vector<int>{8, 0, 3});
  const RunResults a = run_scene(range), b = run_scene(list);
  CHECK(a.series_grains == std::vector<std::int64_t>{3, 4, 5, 6, 7});
  CHECK(chainsim::test::differing_outputs(a, b).empty());
}

TEST_CASE("every_steps records every k steps and leaves every other output bitwise as it was", "[physics][series]") {
  const Scene plain = scene_from(hertz_chain, {"observe.series.grains=[1, 2, 30]"});
  const Scene every = scene_from(hertz_chain, {"observe.series.grains=[1, 2, 30]", "observe.series.every_steps=7"});
  const RunResults a = run_scene(plain), b = run_scene(every);
  // The observers the launches could disturb: bitwise the same (the launches end every 7 steps).
  CHECK(chainsim::test::count_differences(a.energy_total.data, b.energy_total.data) == 0);
  CHECK(chainsim::test::count_differences(a.peak_time.data, b.peak_time.data) == 0);
  CHECK(chainsim::test::count_differences(a.snapshot_velocity, b.snapshot_velocity) == 0);
  CHECK(chainsim::test::count_differences(a.snapshot_acceleration, b.snapshot_acceleration) == 0);
  // Stops: every multiple of 7 steps of 1000 and every sample (0, 100, ..., 1000), once each.
  std::vector<std::int64_t> steps;
  for (std::size_t s = 0; s < T(b); ++s) steps.push_back(std::llround(b.series_time(0, s) / 1e-3));
  std::vector<std::int64_t> want;
  for (std::int64_t k = 0; k <= 1000; ++k)
    if (k % 7 == 0 || k % 100 == 0) want.push_back(k);
  CHECK(steps == want);
  // At the samples, the values of the series without every_steps, bitwise.
  int differ = 0;
  for (std::size_t s = 0; s < T(a); ++s) {
    const auto j =
        std::size_t(std::find(steps.begin(), steps.end(), std::llround(a.series_time(0, s) / 1e-3)) - steps.begin());
    REQUIRE(j < T(b));
    for (std::size_t g = 0; g < G(a); ++g)
      for (std::vector<double> RunResults::*q :
           {&RunResults::series_displacement, &RunResults::series_velocity, &RunResults::series_acceleration,
            &RunResults::series_kinetic, &RunResults::series_potential})
        differ += at(a.*q, a, 0, s, g) != at(b.*q, b, 0, j, g);
  }
  CHECK(differ == 0);
}

TEST_CASE("members of different steps each stop at their own multiples of every_steps", "[physics][series]") {
  const RunResults r = run_scene(scene_from(
      hertz_chain, {"integrator.dt=[1e-3, 4e-4]", "observe.series.grains=[1]", "observe.series.every_steps=9"}));
  REQUIRE(r.member_count() == 2);
  for (std::size_t m = 0; m < 2; ++m) {
    const double dt = r.members.dt[m];
    std::size_t stops = 0;
    for (std::size_t s = 0; s < T(r); ++s) {
      if (std::isnan(r.series_time(m, s))) continue;
      const std::int64_t k = std::llround(r.series_time(m, s) / dt);
      const bool sample = std::abs(k * dt / 0.1 - std::round(k * dt / 0.1)) < 1e-9;
      INFO("member " << m << " stop " << s << " at step " << k);
      CHECK((k % 9 == 0 || sample));
      CHECK(!std::isnan(at(r.series_velocity, r, m, s, 0)));
      ++stops;
    }
    const std::int64_t last = std::llround(1.0 / dt), per_sample = std::llround(0.1 / dt);
    std::size_t want = 0;
    for (std::int64_t k = 0; k <= last; ++k) want += k % 9 == 0 || k % per_sample == 0;
    CHECK(stops == want);
  }
}

TEST_CASE("snapshot times as ranges: { every = dt } and { linear = [a, b], count = n }", "[scene][series]") {
  const Scene every = scene_from(hertz_chain, {"observe.snapshots={ every = 0.25 }"});
  CHECK(every.observe.snapshots == std::vector<double>{0.0, 0.25, 0.5, 0.75, 1.0});
  const Scene linear = scene_from(hertz_chain, {"observe.snapshots={ linear = [0.2, 0.8], count = 4 }"});
  REQUIRE(linear.observe.snapshots.size() == 4);
  CHECK(linear.observe.snapshots.front() == 0.2);
  CHECK(linear.observe.snapshots.back() == 0.8);
  CHECK(linear.observe.snapshots[1] == Approx(0.4).epsilon(1e-15));
  // Beyond t_end: skipped with the list's warning.
  const Scene beyond = scene_from(hertz_chain, {"observe.snapshots={ linear = [0.5, 1.5], count = 3 }"});
  CHECK(beyond.observe.snapshots == std::vector<double>{0.5, 1.0});
  CHECK_FALSE(beyond.warnings.empty());
  // A range runs as the list of its times.
  const RunResults a = run_scene(scene_from(hertz_chain, {"observe.snapshots={ every = 0.25 }"}));
  const RunResults b = run_scene(scene_from(hertz_chain, {"observe.snapshots=[0.0, 0.25, 0.5, 0.75, 1.0]"}));
  CHECK(chainsim::test::differing_outputs(a, b).empty());
}

TEST_CASE("the series and snapshot accelerations survive the file, info and analyze", "[io][series]") {
  chainsim::test::TempDir dir("series");
  const std::string path = dir.file("series.h5");
  const RunResults r = run_scene(scene_from(hertz_chain, {"observe.series.every_steps=50"}));
  write_results(r, path);
  const RunResults back = read_results(path);
  CHECK(back.has_series);
  CHECK(back.has_snapshot_acceleration);
  CHECK(back.series_grains == r.series_grains);
  CHECK(chainsim::test::differing_outputs(r, back).empty());
  std::ostringstream os;
  print_info(back, os);
  INFO(os.str());
  CHECK_THAT(os.str(), Catch::Matchers::Contains("series (grains 1 to 60; " + std::to_string(T(r)) + " stops)"));
  CHECK_THAT(os.str(), Catch::Matchers::Contains("snapshots at t = 0.5, with acceleration"));
  CHECK(chainsim::test::run_cli("info " + path).status == 0);
  REQUIRE(chainsim::test::run_cli("analyze " + path).status == 0);
  const RunResults analyzed = read_results(path);
  CHECK(chainsim::test::differing_outputs(r, analyzed).empty());
}
