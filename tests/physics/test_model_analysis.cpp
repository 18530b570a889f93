// `chainsim analyze` on the chain models (analysis/model_analysis.hpp) against physics: a
// striker's restitution and contact time in an exact two-body collision, a striker on a Hertz
// chain, the force on the floor of a chain at rest and of a grain hitting the wall (Hertz's closed
// forms), a taper sweep's transmitted force, and a Toda chain against Toda's exact soliton, with
// the laws that do not apply to a lattice reported as skipped.
#include <fmt/format.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "analysis/analysis.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::scene_from;

namespace {

// Hertz's two-body collision at relative speed v, reduced mass mu: the largest overlap and the
// contact time tau = (4/5) B(2/5, 1/2) delta_max / v.
struct HertzCollision {
  double delta_max, tau;
  HertzCollision(double mu, double eta, double v) {
    delta_max = std::pow(5 * mu * v * v / (4 * eta), 0.4);
    tau = 0.8 * std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9) * delta_max / v;
  }
};

Analysis run_and_analyze(const std::string& toml) {
  const RunResults r = run_scene(scene_from(toml));
  for (std::size_t m = 0; m < r.member_count(); ++m) {
    INFO("member " << m << ": " << r.status_message[m]);
    REQUIRE(r.status_code[m] == int(Status::Ok));
  }
  return analyze(r);
}

}  // namespace

TEST_CASE("a striker on a free grain: restitution (M - m)/(M + m) and Hertz's contact time",
          "[model_analysis][striker]") {
  // Striker (M = m and M = 3m, v = 1) onto grain 1; grain 2 waits 50 below, out of reach
  // during the contact: an isolated elastic Hertz collision. The striker leaves with
  // (M - m)/(M + m) v: 0 (it stops) and 0.5, handing over 1 - e^2 of its energy.
  const Analysis an = run_and_analyze(R"(
[chain]
grains = 2
gravity = 0.0
bottom = "free"
[striker]
mass = [1.0, 3.0]
velocity = 1.0
[initial]
displacement = { grains = [2], values = [50.0] }
[integrator]
method = "gear6"
dt = 1e-5
[run]
t_end = 0.3
sample_every = 0.002
[observe]
energy = true
)");
  REQUIRE(an.members.size() == 2);
  for (const MemberAnalysis& a : an.members) {
    REQUIRE(a.model.has_striker);
    const StrikerImpact& s = a.model.striker;
    const double M = s.mass, m = 1.0, e = (M - m) / (M + m);
    const HertzCollision hertz(M * m / (M + m), a.eta, 1.0);
    INFO("M = " << M << ": restitution " << s.restitution << " (exact " << e << "), separated in (" << s.separated_after
                << ", " << s.separated_by << "], Hertz's tau " << hertz.tau << "; handed " << s.handed_fraction
                << " of the energy, contacts " << s.contacts);
    // Measured (gear6, dt = 1e-5): restitution 9.7e-12 and 0.5 to 1e-12; separated in
    // (0.052, 0.054] and (0.062, 0.064] around tau = 0.0533 and 0.0627.
    CHECK(std::abs(s.restitution - e) < 1e-8);
    CHECK(std::abs(s.handed_fraction - (1 - e * e)) < 1e-8);
    CHECK(s.separated_after < hertz.tau);
    CHECK(hertz.tau <= s.separated_by);
    CHECK(s.contacts == 1);
  }
}

TEST_CASE(
    "a striker of the grains' mass hands a Hertz chain nearly all it has and a heavy one bounces on a vertical chain",
    "[model_analysis][striker]") {
  // Horizontal chain of 100 touching grains: M = m hands over all but the small rebound a kicked
  // grain keeps (-0.071 v, test_chain_models.cpp); M = m / 2 bounces back, faster than off a
  // free grain (-1/3 v): grain 1 is backed by the chain.
  const Analysis horizontal = run_and_analyze(R"(
[chain]
grains = 100
gravity = 0.0
[striker]
mass = [1.0, 0.5]
velocity = 1.0
[integrator]
dt = 1e-4
[run]
t_end = 1.0
sample_every = 0.005
[observe]
energy = true
)");
  const StrikerImpact& equal = horizontal.members[0].model.striker;
  const StrikerImpact& light = horizontal.members[1].model.striker;
  INFO("M = m: restitution " << equal.restitution << ", handed " << equal.handed_fraction
                             << "; M = m/2: " << light.restitution << ", handed " << light.handed_fraction);
  // Measured: -0.0711 (handing over 0.9949 of the energy) and -0.3634.
  CHECK(std::abs(equal.restitution) < 0.1);
  CHECK(equal.handed_fraction > 0.99);
  CHECK(light.restitution < -1.0 / 3);
  CHECK(light.restitution > -1);
  // Energy: what the striker lost, the chain holds (the observer's E(0) is the striker's).
  CHECK(std::abs(horizontal.members[0].model.far_end.input_energy / 0.5 - 1) < 1e-12);

  // Under gravity a heavy striker (M = 4m) sinks into the chain, is thrown back up, falls back:
  // several contacts, the first separation on the way up.
  const Analysis vertical = run_and_analyze(R"(
[chain]
grains = 50
gravity = 1.0
[striker]
mass = 4.0
velocity = 0.5
[integrator]
dt = 2e-4
[run]
t_end = 10.0
sample_every = 0.005
)");
  const StrikerImpact& heavy = vertical.members[0].model.striker;
  INFO("M = 4m under gravity: restitution " << heavy.restitution << " separated in (" << heavy.separated_after << ", "
                                            << heavy.separated_by << "], contacts " << heavy.contacts);
  // Measured: restitution -0.812, separated in (2.05, 2.055], 10 contacts by t = 10.
  CHECK(heavy.contacts >= 3);
  CHECK(heavy.restitution < 0);
  CHECK(heavy.restitution > -1);
}

TEST_CASE("the force on the floor: a chain's weight at rest and Hertz's peak for a grain hitting the wall",
          "[model_analysis][far_end]") {
  // A tapered chain at rest under gravity: the floor carries g sum m_n, m_n = m q^(3(n-1)).
  const Analysis rest = run_and_analyze(R"(
[chain]
grains = 30
gravity = 1.0
[chain.profile]
radius = { taper = 0.97 }
[kick]
v_i = 0.0
[integrator]
dt = 1e-3
[run]
t_end = 1.0
[observe]
leading_peak = true
pulse = true
)");
  double weight = 0;
  for (int n = 0; n < 30; ++n) weight += std::pow(0.97, 3 * n);
  const FarEnd& floor = rest.members[0].model.far_end;
  INFO("at rest: floor force " << floor.peak_force << ", weight " << weight);
  CHECK(std::abs(floor.peak_force / weight - 1) < 1e-6);
  CHECK(std::abs(floor.static_force / weight - 1) < 1e-12);

  // Horizontal: grain 2 at v onto the wall, grain 1 far above it: F_max = eta delta_max^(3/2),
  // delta_max = (5 m v^2 / (4 eta))^(2/5) (the wall of infinite mass).
  const Analysis wall = run_and_analyze(R"(
[chain]
grains = 2
gravity = 0.0
[kick]
v_i = 0.0
[initial]
displacement = { grains = [1], values = [-50.0] }
velocity = { grains = [2], values = [1.0] }
[integrator]
method = "gear6"
dt = 1e-5
[run]
t_end = 0.2
[observe]
pulse = true
)");
  const double eta = wall.members[0].eta, delta_max = std::pow(5.0 / (4 * eta), 0.4);
  const double peak = wall.members[0].model.far_end.peak_force, exact = eta * std::pow(delta_max, 1.5);
  INFO("grain onto the wall: peak force " << peak << ", Hertz " << exact);
  CHECK(std::abs(peak / exact - 1) < 1e-6);  // /pulse stores the overlap as float
}

TEST_CASE("a forward taper lowers the force and the energy that reach the wall", "[model_analysis][far_end]") {
  // Horizontal Hertz chains of 40, each grain q times the one above: the lighter the grains
  // toward the wall, the less force arrives (a tapered chain is a shock absorber).
  const Analysis an = run_and_analyze(R"(
[chain]
grains = 40
gravity = 0.0
[chain.profile]
radius = { taper = [0.9, 0.94, 0.97, 1.0] }
[kick]
v_i = 1.0
[integrator]
dt = "auto"
[run]
t_end = 3.0
[observe]
leading_peak = true
pulse = true
energy = true
)");
  REQUIRE(an.members.size() == 4);
  std::string table;
  for (const auto& a : an.members)
    table +=
        " " + std::to_string(a.model.far_end.peak_force) + " / " + std::to_string(a.model.far_end.transmitted_fraction);
  INFO("q = 0.9, 0.94, 0.97, 1: peak force / energy fraction" << table);
  // Measured: peak force 8.45, 19.8, 36.7, 51.2 and energy fraction 0.047, 0.22, 0.39, 0.46.
  for (std::size_t i = 0; i + 1 < an.members.size(); ++i) {
    const FarEnd &tapered = an.members[i].model.far_end, &less = an.members[i + 1].model.far_end;
    CHECK(tapered.peak_force < less.peak_force);
    CHECK(tapered.transmitted_fraction < less.transmitted_fraction);
    CHECK(tapered.arrival_time < less.arrival_time);  // lighter grains, faster pulse
  }
  // Every member has the pulse arrive and holds its energy below what was put in.
  for (const auto& a : an.members) CHECK(a.model.far_end.transmitted_fraction < 1);
}

namespace {

// Toda's soliton on V(r) = (a/b)(exp(-b r) - 1 + b r), a = b = m = 1, centred on grain n0 at
// t = 0: psi_n = (kappa - ln(cosh xi_n / cosh xi_(n-1))) / b, v_n = (beta / b)(tanh xi_n -
// tanh xi_(n-1)), xi_n = kappa (n - n0), beta = sinh(kappa) (test_chain_models.cpp's).
std::string toda_soliton_state(int grains, double kappa, double n0) {
  const double beta = std::sinh(kappa);
  std::string index, psi, v;
  for (int n = 1; n <= grains; ++n) {
    const double xi = kappa * (n - n0), xi_above = xi - kappa;
    const double displacement = kappa - std::log(std::cosh(xi) / std::cosh(xi_above));
    const double velocity = beta * (std::tanh(xi) - std::tanh(xi_above));
    index += (n > 1 ? ", " : "") + std::to_string(n);
    psi += (n > 1 ? ", " : "") + fmt::format("{:.17g}", displacement);
    v += (n > 1 ? ", " : "") + fmt::format("{:.17g}", velocity);
  }
  return "[initial]\ndisplacement = { grains = [" + index + "], values = [" + psi + "] }\nvelocity = { grains = [" +
         index + "], values = [" + v + "] }\n";
}

}  // namespace

TEST_CASE("a Toda chain skips the power-law speed law and its soliton moves at Toda's exact speed",
          "[model_analysis][lattice]") {
  const std::string toda = R"(
[chain]
grains = 200
diameter = 1.0
gravity = 0.0
potential = "toda"
bottom = "free"
[chain.toda]
a = 1.0
b = 1.0
[integrator]
method = "gear6"
dt = 0.005
[observe]
leading_peak = true
energy = true
)";
  // Kicked at two speeds: a soliton leaves each kick with a tail, nearly converged by grain 100.
  const Analysis kicked = run_and_analyze(toda + "[kick]\nv_i = [0.5, 1.0]\n[run]\nt_end = 100.0\n");
  for (const auto& a : kicked.members) {
    const MemberModel& model = a.model;
    CHECK(model.spec.potential == "toda");
    CHECK_FALSE(model.speed_law);
    REQUIRE_FALSE(model.skipped.empty());
    CHECK(model.skipped[0].law.find("v_peak^((p-1)/(p+1))") != std::string::npos);
    REQUIRE(model.toda);
    INFO("kick " << a.v_i << ": measured " << model.soliton.measured_speed << ", exact " << model.soliton.exact_speed);
    CHECK(std::abs(model.soliton.relative_error) < 1e-2);
  }
  CHECK(kicked.solitary.empty());  // two kicks of one chain, but no power-law speed law to fit

  // Launched as the exact soliton (kappa = 1): speed and peak as Toda says.
  const Analysis exact = run_and_analyze(toda + toda_soliton_state(200, 1.0, 15.0) + "[run]\nt_end = 140.0\n");
  const TodaSolitonCheck& c = exact.members[0].model.soliton;
  INFO("exact launch: kappa " << c.kappa << " from v_peak " << c.peak_velocity << " over grains " << c.grains[0] << "-"
                              << c.grains[1] << "; speed " << c.measured_speed << " against " << c.exact_speed << " ("
                              << c.relative_error << ")");
  // Measured: kappa 1 and the speed to 1.3e-11 over grains 140-180 (the kicks: -3.0e-3 and
  // -1.9e-4 near grain 100, still shedding their tails).
  CHECK(std::abs(c.kappa - 1) < 1e-6);
  CHECK(std::abs(c.relative_error) < 1e-6);
  CHECK(c.grains[1] > 150);
}

TEST_CASE("a damped member books the energy its drag took and skips the speed law", "[model_analysis][losses]") {
  // Grain 1 kicked with v, grain 2 far below: a free grain under on-site drag gamma v slows as
  // v exp(-gamma t / m), so by t the drag has taken 1 - exp(-2 gamma t / m) of m v^2 / 2.
  const double gamma = 0.5, t_end = 1.0;
  const Analysis an = run_and_analyze(R"(
[chain]
grains = 2
gravity = 0.0
bottom = "free"
[kick]
v_i = 1.0
[initial]
displacement = { grains = [2], values = [50.0] }
[damping]
onsite = 0.5
[integrator]
method = "gear6"
dt = 1e-4
[run]
t_end = 1.0
[observe]
energy = true
)");
  const MemberModel& model = an.members[0].model;
  REQUIRE(model.has_losses);
  const double exact = 1 - std::exp(-2 * gamma * t_end);
  INFO("dissipated " << model.losses.dissipated << " by t = " << model.losses.time << ": " << model.losses.fraction
                     << " of the kick, exact " << exact << "; worst balance " << model.losses.worst_balance);
  // Measured (gear6, dt = 1e-4): the fraction to 8.3e-10, the balance 5.3e-10.
  CHECK(model.losses.time == Approx(t_end));
  CHECK(std::abs(model.losses.fraction / exact - 1) < 1e-6);
  CHECK(model.losses.worst_balance < 1e-8);
  CHECK_FALSE(model.speed_law);
}

TEST_CASE("a driven member books the drive's work and skips the speed law", "[model_analysis][drive]") {
  // A free grain under F = A sin(omega t) from rest: v = A / (m omega) (1 - cos omega t), so by half
  // a period the drive has put in m v^2 / 2 = 2 A^2 / (m omega^2). Grain 2 far below never touches it.
  const double amplitude = 0.1, omega = 2 * M_PI, t_end = 0.5;
  const Analysis an = run_and_analyze(R"(
[chain]
grains = 2
gravity = 0.0
bottom = "free"
[initial]
displacement = { grains = [2], values = [50.0] }
[drive]
grains = [1]
amplitude = 0.1
period = 1.0
[integrator]
method = "gear6"
dt = 1e-4
[run]
t_end = 0.5
[observe]
energy = true
)");
  const MemberModel& model = an.members[0].model;
  REQUIRE(model.has_drive);
  const double exact = 2 * amplitude * amplitude / (omega * omega);
  INFO("work " << model.drive.work << " by t = " << model.drive.time << ", exact " << exact << "; worst balance "
               << model.drive.worst_balance);
  CHECK(model.drive.time == Approx(t_end));
  CHECK(std::abs(model.drive.work / exact - 1) < 1e-6);
  CHECK(model.drive.worst_balance < 1e-8);
  CHECK_FALSE(model.speed_law);
  CHECK_FALSE(model.has_losses);
}
