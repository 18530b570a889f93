// Speed against accuracy: convergence orders, long-run energy, the extremes, dt = "auto".
#include <catch2/catch.hpp>
#include <cmath>

#include "analysis/fit.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::scene_from;

namespace {

// Least-squares slope of log(err) against log(dt).
double loglog_slope(const std::vector<double>& x, const std::vector<double>& y) { return fit_power_law(x, y).exponent; }

double rms_difference(const RunResults& r, int a, int b, int grains) {
  double num = 0, den = 0;
  for (int i = 0; i < grains; ++i) {
    const double x = r.snapshot_velocity[a * grains + i], y = r.snapshot_velocity[b * grains + i];
    num += (x - y) * (x - y), den += y * y;
  }
  return std::sqrt(num / den);
}

}  // namespace

TEST_CASE("each integrator converges at its order on a smooth (weak-kick) case", "[integrators][convergence]") {
  // Velocities of all grains at t = 4, a whole number of steps for every dt: no interpolation.
  const std::vector<double> dts = {2e-3, 1e-3, 5e-4, 2.5e-4};
  const Scene scene = scene_from(R"(
    [chain]
    grains = 500
    [kick]
    v_i = 0.01
    [integrator]
    method = ["gear4", "gear6", "verlet"]
    dt = [2e-3, 1e-3, 5e-4, 2.5e-4, 3.125e-5]
    [run]
    t_end = 4.0
    [observe]
    leading_peak = false
    snapshots = [4.0])");
  const RunResults r = run_scene(scene);
  // Members: method slowest, dt fastest; the reference is gear6 at dt = 3.125e-5 (member 9).
  const int reference = 9;
  REQUIRE(r.members.method[reference] == "gear6");
  REQUIRE(r.members.dt[reference] == 3.125e-5);
  // Measured orders 3.95, 5.89, 2.0. The 4-value Gear is the paper's "third-order" method (it
  // carries derivatives to the third); on positions of this near-linear problem it converges as
  // dt^4, and the 6-value one with c0 = 3/20 as dt^6 (5.0 with 3/16: tests/physics/test_orders.cpp).
  const std::vector<std::pair<std::string, double>> expected = {{"gear4", 4.0}, {"gear6", 6.0}, {"verlet", 2.0}};
  for (std::size_t k = 0; k < expected.size(); ++k) {
    std::vector<double> errors;
    for (std::size_t j = 0; j < dts.size(); ++j) errors.push_back(rms_difference(r, int(k * 5 + j), reference, 500));
    const double slope = loglog_slope(dts, errors);
    INFO(expected[k].first << " slope " << slope << " errors " << errors[0] << " .. " << errors.back());
    CHECK(std::abs(slope - expected[k].second) < 0.15);  // the measured departures: 0.05, 0.11, 0.0
  }
}

TEST_CASE("velocity Verlet's energy error stays bounded over 1e6 steps", "[integrators][energy]") {
  // A short chain on its floor: the pulse reflects for the whole run, every grain busy.
  const RunResults r = run_scene(scene_from(R"(
    [chain]
    grains = 40
    [kick]
    v_i = 0.5
    [integrator]
    method = "verlet"
    dt = 1e-3
    [run]
    t_end = 1000.0
    sample_every = 1.0
    [observe]
    leading_peak = false
    energy = true)"));
  REQUIRE(r.status_step[0] == 1000000);
  double first = 0, second = 0;
  const std::size_t n = r.energy_drift.cols;
  for (std::size_t s = 1; s < n; ++s)
    (s < n / 2 ? first : second) = std::max(s < n / 2 ? first : second, std::abs(r.energy_drift(0, s)));
  INFO("max |drift| first half " << first << ", second half " << second);
  CHECK(second < 8e-4);                 // measured 3.1e-4, then 2.7e-4: symplectic, oscillating, not growing
  CHECK(second < 1.5 * first + 1e-6);   // no secular growth
}

TEST_CASE("extremes in one ensemble: each completes within bounds or is marked, neighbours unharmed",
          "[integrators][extremes]") {
  // Each member is the scene with its --set values, parsed as a user's run parses it: dt =
  // "auto" is resolved by the parser (the accuracy step and the energy bound), not here.
  const std::string base = R"(
    [chain]
    grains = 3000
    [kick]
    v_i = 1.0
    [integrator]
    dt = "auto"
    [run]
    t_end = 10.0
    [observe]
    energy = true)";
  Scene scene = scene_from(base);
  std::vector<std::pair<std::string, MemberSpec>> cases;
  std::vector<double> drift_bound;  // dt = auto at peak accuracy 1e-4: measured worst 2.3e-4 (v_i = 1e3)
  auto add = [&](const std::string& name, const std::vector<std::string>& sets, double bound = 1e-3) {
    drift_bound.push_back(bound);
    const Scene one = scene_from(base, sets);
    REQUIRE(one.members.size() == 1);
    cases.emplace_back(name, one.members.front());
  };
  add("v_i = 1e-9", {"kick.v_i=1e-9"});
  add("v_i = 1e3", {"kick.v_i=1e3"});
  add("p = 1", {"chain.p=1.0"});  // eta = (p + 1) b from the default b, as the scene has it
  add("p = 1.01", {"chain.p=1.01"});
  add("p = 3", {"chain.p=3.0"});
  add("N = 2", {"chain.grains=2"});
  // Both modes of a 2-grain chain fully excited, p near 1: the peak-accuracy step alone let
  // Gear4 drift past the 1% stop by t = 0.7; the energy bound keeps the drift near its design
  // value, a quarter of run.max_energy_drift (measured 2.4e-3, 1.5e-3, 2.2e-3).
  const double energy_bound = 0.3 * scene.run.max_energy_drift;
  add("N = 2, v_i = 1e-9, p = 1.01", {"chain.grains=2", "kick.v_i=1e-9", "chain.p=1.01"}, energy_bound);
  add("N = 2, v_i = 1e-9, p = 1.01, gear6",
      {"chain.grains=2", "kick.v_i=1e-9", "chain.p=1.01", "integrator.method=\"gear6\""}, energy_bound);
  add("N = 3, v_i = 1e-6, p = 0.5", {"chain.grains=3", "kick.v_i=1e-6", "chain.p=0.5"}, energy_bound);
  add("N = 1e5", {"chain.grains=100000"});
  add("1e6 steps", {"chain.grains=30", "integrator.dt=1e-5"});
  add("dt far too large", {"integrator.dt=0.05"});
  // The stated stiffness of each p (paper Eq. 3: eta = (p + 1) b), so that the cases are the chains they name.
  for (const auto& [name, m] : cases) {
    INFO(name);
    CHECK(m.eta == (m.p + 1) * paper::b);
  }
  scene.members.clear();
  for (const auto& c : cases) scene.members.push_back(c.second);
  const RunResults r = run_scene(scene);
  for (std::size_t m = 0; m < cases.size(); ++m) {
    double drift = 0;
    for (std::size_t s = 0; s < r.energy_drift.cols; ++s)
      if (std::isfinite(r.energy_drift(m, s))) drift = std::max(drift, std::abs(r.energy_drift(m, s)));
    INFO(cases[m].first << ": status " << r.status_code[m] << " (" << r.status_message[m] << "), dt " << r.members.dt[m]
                        << ", steps " << r.status_step[m] << ", max |drift| " << drift);
    if (cases[m].first == "dt far too large") {
      CHECK(r.status_code[m] != int(Status::Ok));
      CHECK(r.status_message[m].find("step") != std::string::npos);
      int numbers = 0;
      for (std::size_t i = 0; i < r.peak_value.cols; ++i) numbers += std::isfinite(r.peak_value(m, i));
      CHECK(numbers == 0);  // an unstable member's peaks are not written as numbers
    } else {
      CHECK(r.status_code[m] == int(Status::Ok));
      CHECK(drift < drift_bound[m]);
    }
  }
  for (std::size_t m = 0; m < cases.size(); ++m)
    if (cases[m].first == "1e6 steps") CHECK(r.status_step[m] == 1000000);
}

TEST_CASE("dt = auto meets its accuracy target from v_i = 1e-6 to 1e3", "[integrators][auto]") {
  const std::string chain = R"(
    [chain]
    grains = 700
    [kick]
    v_i = 1.0
    [integrator]
    dt = "auto"
    accuracy = 1e-4
    [run]
    t_end = 8.0)";
  for (double v : {1e-6, 1e-2, 6.0, 1e3}) {
    // Each number as TOML reads it back exactly (std::to_string keeps six decimals: dt / 16 was another dt).
    const std::string kick = "kick.v_i=" + chainsim::test::number(v);
    const RunResults run = run_scene(scene_from(chain, {kick}));
    const double dt = run.members.dt[0];
    const RunResults ref = run_scene(
        scene_from(chain, {kick, "integrator.method=\"gear6\"", "integrator.dt=" + chainsim::test::number(dt / 16)}));
    REQUIRE(ref.members.dt[0] == dt / 16);  // the reference runs at the dt it is meant to
    double worst = 0;
    for (int depth : {100, 300, 600})
      worst = std::max(worst, std::abs(run.peak_value(0, depth - 1) / ref.peak_value(0, depth - 1) - 1));
    INFO("v_i = " << v << ", dt = " << dt << ", worst peak error " << worst);
    CHECK(worst < 1e-4);
  }
}
