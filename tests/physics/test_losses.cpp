// Oracles of the losses ([damping], issue 14): closed forms and balances no implementation detail
// can tune. Uniform on-site drag takes the total momentum of a free chain down as exp(-gamma t / m)
// whatever the contacts do; a dashpot contact between two grains is the damped linear oscillator
// until its force reaches zero; Kuwabara-Kono's restitution departs from 1 as v^(1/5); and every
// member books what it loses, so E(t) + D(t) = E(0) converges at second order in dt.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "analysis/fit.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::horizontal_scene;
using chainsim::test::scene_from;
using chainsim::test::Snapshots;

namespace {

// A lossy member's run at dt: the share of E(0) it lost by the end, and its worst balance
// |/energy/drift| over the record.
struct Balance {
  double lost, worst;
};
Balance balance_at(const std::string& text, const char* dt) {
  const RunResults r = run_scene(scene_from(text, {std::string("integrator.dt = ") + dt}));
  REQUIRE(r.status_code[0] == int(Status::Ok));
  REQUIRE(r.has_losses);
  REQUIRE(r.has_energy);
  REQUIRE(r.energy_drift.cols == r.losses_time.cols);  // the same samples
  return {r.dissipated(0, r.losses_time.cols - 1) / r.energy_total(0, 0), test::worst_balance(r)};
}

}  // namespace

TEST_CASE("uniform on-site drag takes a free chain's momentum down as exp(-gamma t / m)", "[losses][onsite]") {
  // Free at both ends, no gravity: the contacts are internal forces, only the drag changes the
  // total momentum, dP/dt = -(gamma / m) P exactly, from P(0) = m v.
  const double gamma = 0.5, v = 1.0;
  for (const char* method : {"gear4", "gear6"}) {
    Scene scene = horizontal_scene(20, method, 1e-4, 2.0, "snapshots = [1.0, 2.0]", v);
    MemberSpec& m = scene.members[0];
    m.bottom = End::Free;
    m.damping.onsite = gamma;
    const RunResults r = run_scene(scene);
    REQUIRE(r.status_code[0] == int(Status::Ok));
    const Snapshots snap(r);
    for (std::size_t k = 0; k < 2; ++k) {
      double momentum = 0;
      for (int i = 0; i < 20; ++i) momentum += snap.v(0, k, i);
      const double exact = v * std::exp(-gamma * snap.t(0, k)), error = std::abs(momentum / exact - 1);
      INFO(method << " t = " << snap.t(0, k) << ": P = " << momentum << " against " << exact << " (" << error << ")");
      CHECK(error < 1e-12);  // measured: gear4 5e-14, gear6 7e-15 (dt = 1e-4)
    }
  }
}

TEST_CASE("a dashpot contact between two grains is the damped oscillator until its force reaches zero",
          "[losses][dashpot]") {
  // Two unit masses, a linear contact (p = 1, eta) with a dashpot gamma_c, grain 1 kicked with v
  // into grain 2, touching. The overlap x obeys mu x'' = -eta x - gamma_c x' (mu = 1/2) from
  // x = 0, x' = v: x = (v / w) exp(-z w0 t) sin(w t). The grains part when eta x + gamma_c x'
  // reaches zero (the contact never pulls), at t_s, with relative speed -x'(t_s) ever after.
  const double eta = 100.0, gamma = 2.0, v = 1.0, mu = 0.5;
  const double w0 = std::sqrt(eta / mu), z = gamma / (2 * std::sqrt(eta * mu)), w = w0 * std::sqrt(1 - z * z);
  auto x = [&](double t) { return v / w * std::exp(-z * w0 * t) * std::sin(w * t); };
  auto xdot = [&](double t) {
    return v / w * std::exp(-z * w0 * t) * (w * std::cos(w * t) - z * w0 * std::sin(w * t));
  };
  auto force = [&](double t) { return eta * x(t) + gamma * xdot(t); };
  double lo = 0.5 * M_PI / w, hi = M_PI / w;  // force > 0 at the overlap's maximum, < 0 at its zero
  REQUIRE(force(lo) > 0);
  REQUIRE(force(hi) < 0);
  for (int k = 0; k < 200; ++k) (force(0.5 * (lo + hi)) > 0 ? lo : hi) = 0.5 * (lo + hi);
  const double t_part = 0.5 * (lo + hi), parting = -xdot(t_part);  // > 0: they fly apart
  REQUIRE(parting > 0);

  Scene scene = horizontal_scene(2, "gear6", 1e-5, 1.0, "snapshots = [1.0]", v);
  MemberSpec& m = scene.members[0];
  m.p = 1.0;
  m.eta = eta;
  m.bottom = End::Free;
  m.damping.contact = gamma;
  const RunResults r = run_scene(scene);
  REQUIRE(r.status_code[0] == int(Status::Ok));
  const Snapshots snap(r);
  const double relative = snap.v(0, 0, 1) - snap.v(0, 0, 0), error = std::abs(relative / parting - 1);
  INFO("parting speed " << relative << " against " << parting << " (relative " << error << "), t_s = " << t_part);
  CHECK(error < 1e-8);  // measured 3.7e-10 (gear6, dt = 1e-5)
  // Momentum is the kick's: the dashpot is an internal force.
  CHECK(std::abs(snap.v(0, 0, 0) + snap.v(0, 0, 1) - v) < 1e-12);
}

TEST_CASE("Kuwabara-Kono's restitution departs from 1 as v^(1/5)", "[losses][kuwabara_kono]") {
  // Two Hertz spheres with the viscoelastic term gamma_kk overlap^(1/2) d(overlap)/dt: to first
  // order in gamma_kk, 1 - e = C gamma_kk v^(1/5) (Brilliantov et al., PRE 53, 5382 (1996);
  // Schwager & Poschel, PRE 57, 650 (1998)). Small losses (1 - e ~ 1e-3 .. 1e-2) keep the
  // second-order term, relative size ~ 1 - e, out of the exponent's tolerance.
  std::vector<double> speeds = {1e-3, 1e-2, 1e-1, 1.0}, log_v, log_loss;
  for (double v : speeds) {
    // The contact lasts 2.94 delta_max / v (delta_max ~ v^(4/5)): about 0.30 at 1e-3, 0.05 at 1.
    const double delta_max = std::pow(5 * 0.5 * v * v / (4 * paper::hertz_eta), 0.4);
    const double tau = 2.943 * delta_max / v, dt = tau / 4000, t_end = 1.5 * tau;
    Scene scene = horizontal_scene(2, "gear6", dt, t_end, "snapshots = [" + chainsim::test::number(t_end) + "]", v);
    MemberSpec& m = scene.members[0];
    m.bottom = End::Free;
    m.damping.kuwabara_kono = 0.5;
    const RunResults r = run_scene(scene);
    REQUIRE(r.status_code[0] == int(Status::Ok));
    const Snapshots snap(r);
    const double e = (snap.v(0, 0, 1) - snap.v(0, 0, 0)) / v;
    INFO("v = " << v << ": e = " << e);
    REQUIRE(e < 1);
    REQUIRE(e > 0.9);
    log_v.push_back(std::log(v));
    log_loss.push_back(std::log(1 - e));
  }
  const LineFit fit = fit_line(log_v, log_loss);
  INFO("1 - e ~ v^" << fit.slope << " +- " << fit.slope_error);
  CHECK(std::abs(fit.slope - 0.2) < 0.002);  // measured 0.19984 +- 2e-5
}

TEST_CASE("what the losses take is booked: E(t) + D(t) = E(0) converges at second order in dt", "[losses][balance]") {
  // The paper's vertical chain, all three losses at once, kicked; /energy/drift is the balance
  // (E + D - E(0)) / E(0) for such members. Half the kick's energy is lost by t_end.
  const std::string text = R"(
[chain]
grains = 60
[kick]
v_i = 0.1
[damping]
onsite = 0.05
contact = 0.05
kuwabara_kono = 0.5
[integrator]
method = "gear4"
dt = 4e-4
[run]
t_end = 6.0
sample_every = 0.5
[observe]
energy = true
)";
  std::vector<double> residual;
  for (const char* dt : {"4e-4", "2e-4"}) {
    const Balance b = balance_at(text, dt);
    INFO("dt = " << dt << ": lost " << b.lost << " of E(0), balance residual at most " << b.worst);
    CHECK(b.lost > 0.3);
    CHECK(b.worst < 1e-6);  // measured 1.6e-7 and 2.3e-8
    residual.push_back(b.worst);
  }
  INFO("residual ratio for dt / 2: " << residual[0] / residual[1]);
  CHECK(residual[0] / residual[1] > 3);  // measured 7.1 (and 6.1 to dt = 1e-4)
}

TEST_CASE("a member without losses runs exactly as before beside one with them", "[losses][bitwise]") {
  // The lossless kernels are untouched: in one batch with a damped member, an undamped one's
  // leading peaks equal those of the same member run alone, bit for bit.
  const std::string text = "[chain]\ngrains = 200\n[kick]\nv_i = 0.5\n[integrator]\ndt = 5e-4\n[run]\nt_end = 5.0\n";
  Scene both = scene_from(text);
  both.members.push_back(both.members[0]);
  both.members[1].damping.onsite = 0.1;
  const RunResults alone = run_scene(scene_from(text)), beside = run_scene(both);
  REQUIRE(alone.status_code[0] == int(Status::Ok));
  REQUIRE(beside.status_code[1] == int(Status::Ok));
  for (std::size_t i = 0; i < alone.peak_value.cols; ++i) {
    INFO("grain " << i);
    REQUIRE(test::same_value(alone.peak_value(0, i), beside.peak_value(0, i)));
  }
  // And the damped one's peaks are lower at depth (measured 0.903 of the undamped at grain 100).
  CHECK(beside.peak_value(1, 100) < 0.95 * beside.peak_value(0, 100));
}

// Losses on lattice bonds (LossyBond): the dashpot is two-sided, as the bond is.

TEST_CASE("a bond's dashpot between two grains is the damped oscillator at every time", "[losses][lattice]") {
  // Two unit masses joined by a harmonic bond k with a dashpot gamma_c, free ends, grain 1 kicked
  // with v: the compression x obeys mu x'' = -k x - gamma_c x' (mu = 1/2) from x = 0, x' = v, so
  // x = (v / w) exp(-beta t) sin(w t) with beta = gamma_c / (2 mu), w^2 = k / mu - beta^2. Unlike a
  // contact, a bond pulls: no parting, the oscillator throughout.
  const double k = 1.0, gamma = 0.2, v = 1.0, mu = 0.5;
  const double beta = gamma / (2 * mu), w = std::sqrt(k / mu - beta * beta);
  const RunResults r = run_scene(scene_from(R"(
[chain]
grains = 2
gravity = 0.0
potential = "fput"
bottom = "free"
[chain.fput]
k1 = 1.0
[kick]
v_i = 1.0
[damping]
contact = 0.2
[integrator]
method = "gear6"
dt = 1e-3
[run]
t_end = 10.0
[observe]
snapshots = [2.5, 5.0, 7.5, 10.0]
)"));
  REQUIRE(r.status_code[0] == int(Status::Ok));
  const Snapshots snap(r);
  for (std::size_t s = 0; s < 4; ++s) {
    const double t = snap.t(0, s), envelope = v / w * std::exp(-beta * t);
    const double x = envelope * std::sin(w * t), xdot = envelope * (w * std::cos(w * t) - beta * std::sin(w * t));
    const double ex = std::abs(snap.psi(0, s, 0) - snap.psi(0, s, 1) - x) / envelope;
    const double ev = std::abs(snap.v(0, s, 0) - snap.v(0, s, 1) - xdot) / (w * envelope);
    INFO("t = " << t << ": compression error " << ex << ", rate error " << ev << " (of the envelope)");
    CHECK(ex < 1e-8);                                                // measured 2e-14 .. 1.0e-12 (gear6, dt = 1e-3)
    CHECK(ev < 1e-8);                                                // measured 5e-14 .. 1.5e-13
    CHECK(std::abs(snap.v(0, s, 0) + snap.v(0, s, 1) - v) < 1e-12);  // the dashpot is internal
  }
}

TEST_CASE("on-site drag on a harmonic ring takes its momentum down as exp(-gamma t / m)", "[losses][lattice]") {
  // A ring has no ends: the bonds are internal forces, dP/dt = -(gamma / m) P from P(0) = m v.
  const double gamma = 0.3, v = 0.5;
  const RunResults r = run_scene(scene_from(R"(
[chain]
grains = 16
gravity = 0.0
potential = "fput"
top = "periodic"
bottom = "periodic"
[chain.fput]
k1 = 1.0
k3 = 0.5
[kick]
v_i = 0.5
[damping]
onsite = 0.3
[integrator]
method = "gear4"
dt = 1e-3
[run]
t_end = 4.0
[observe]
snapshots = [2.0, 4.0]
)"));
  REQUIRE(r.status_code[0] == int(Status::Ok));
  const Snapshots snap(r);
  for (std::size_t s = 0; s < 2; ++s) {
    double momentum = 0;
    for (int i = 0; i < 16; ++i) momentum += snap.v(0, s, i);
    const double exact = v * std::exp(-gamma * snap.t(0, s)), error = std::abs(momentum / exact - 1);
    INFO("t = " << snap.t(0, s) << ": P = " << momentum << " against " << exact << " (" << error << ")");
    CHECK(error < 1e-10);  // measured 7.2e-12, 1.3e-11 (gear4, dt = 1e-3)
  }
}

TEST_CASE("a damped and driven Toda chain books both: E + D - W = E(0)", "[losses][lattice][balance]") {
  // Toda bonds against a wall, on-site drag and bond dashpots, kicked and driven at grain 1:
  // /energy/drift is (E + D - W - E(0)) / max(E(0), E + D); D's trapezoid makes it second order.
  const std::string text = R"(
[chain]
grains = 40
gravity = 0.0
potential = "toda"
bottom = "wall"
[chain.toda]
a = 1.0
b = 1.0
[kick]
v_i = 0.5
[damping]
onsite = 0.02
contact = 0.05
[drive]
grains = [1]
amplitude = 0.05
period = 5.0
[integrator]
method = "gear6"
dt = 2e-3
[run]
t_end = 30.0
sample_every = 1.0
[observe]
energy = true
)";
  std::vector<double> residual;
  for (const char* dt : {"2e-3", "1e-3"}) {
    const Balance b = balance_at(text, dt);
    INFO("dt = " << dt << ": lost " << b.lost << " of E(0), balance residual at most " << b.worst);
    CHECK(b.lost > 0.3);    // measured 0.95
    CHECK(b.worst < 3e-8);  // measured 8.8e-9 and 2.2e-9
    residual.push_back(b.worst);
  }
  INFO("residual ratio for dt / 2: " << residual[0] / residual[1]);
  CHECK(residual[0] / residual[1] > 3);  // measured 4.0
}
