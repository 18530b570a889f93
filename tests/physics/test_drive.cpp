// Oracles of the drive ([drive], issue 14): the work it books is the energy the chain gains (with
// losses beside it: E + D - W = E(0), converging in dt), and on a harmonic chain a force at the
// end inside the band (omega < 2 sqrt(k/m)) travels at the group velocity, one above the band
// edge stays at the end, each grain's amplitude the last one's times the root z of
// z + 1/z = 2 - m omega^2 / k (the dispersion relation at q = pi + i kappa).
#include <catch2/catch.hpp>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::number;
using chainsim::test::scene_from;
using chainsim::test::Snapshots;
using chainsim::test::worst_balance;

namespace {

// The work at the end of the record.
double final_work(const RunResults& r, int m = 0) { return r.drive_work(m, r.drive_work.cols - 1); }

// Snapshot times k T / per_period for k = first .. last, as a TOML list.
std::string snapshot_list(double period, int per_period, int first, int last) {
  std::string s = "snapshots = [";
  for (int k = first; k <= last; ++k) s += (k > first ? ", " : "") + number(k * period / per_period);
  return s + "]";
}

// A harmonic chain (k = m = 1) at rest, free top, wall below, grain 1 driven by F sin(omega t).
std::string harmonic_driven(int grains, double period, double amplitude, double dt, double t_end,
                            const std::string& observe) {
  return "[chain]\ngrains = " + std::to_string(grains) +
         "\ngravity = 0.0\npotential = \"fput\"\n[chain.fput]\nk1 = 1.0\n"
         "[drive]\ngrains = [1]\namplitude = " +
         number(amplitude) + "\nperiod = " + number(period) + "\n[integrator]\nmethod = \"gear6\"\ndt = " + number(dt) +
         "\n[run]\nt_end = " + number(t_end) + "\n[observe]\n" + observe + "\n";
}

}  // namespace

TEST_CASE("the drive's work is the energy the chain gains, beside its losses: E + D - W = E(0)", "[drive][balance]") {
  // The paper's vertical chain, kicked, with on-site and contact losses, driven three ways: a
  // force on grain 1, a force on every grain, the floor shaken. /energy/drift is the balance.
  const std::string base = R"(
[chain]
grains = 60
[kick]
v_i = 0.05
[damping]
onsite = 0.05
contact = 0.05
[integrator]
method = "gear4"
dt = 4e-4
[run]
t_end = 6.0
sample_every = 0.5
[observe]
energy = true
)";
  struct Case {
    const char* name;
    std::string drive;
    double tolerance;  // the residual at dt = 2e-4
  };
  const Case cases[] = {
      {"force on grain 1", "[drive]\ngrains = [1]\namplitude = 0.5\nperiod = 0.7\n", 1e-8},
      {"force on every grain", "[drive]\ngrains = \"all\"\namplitude = 0.05\nperiod = 0.9\nshape = \"cosine\"\n", 1e-8},
      {"shaken floor", "[drive]\nwall = \"bottom\"\namplitude = 1e-3\nperiod = 0.5\nramp = 0.2\n", 1e-8},
  };
  for (const Case& c : cases) {
    std::vector<double> residual;
    for (const char* dt : {"4e-4", "2e-4"}) {
      const RunResults r = run_scene(scene_from(base + c.drive, {std::string("integrator.dt = ") + dt}));
      REQUIRE(r.status_code[0] == int(Status::Ok));
      REQUIRE(r.has_drive);
      const double e0 = r.energy_total(0, 0), work = final_work(r), lost = r.dissipated(0, r.dissipated.cols - 1);
      residual.push_back(worst_balance(r));
      INFO(c.name << ", dt = " << dt << ": W = " << work << ", D = " << lost << ", E(0) = " << e0
                  << ", balance residual at most " << residual.back());
      CHECK(std::abs(work) > 0.1 * e0);  // the drive matters to the balance
      CHECK(lost > 0.1 * e0);
    }
    INFO(c.name << ": residual " << residual[0] << " (dt 4e-4), " << residual[1] << " (dt 2e-4), ratio "
                << residual[0] / residual[1]);
    CHECK(residual[1] < c.tolerance);      // measured 3.1e-9, 3.2e-9, 3.4e-9
    CHECK(residual[0] / residual[1] > 5);  // measured 8.7, 9.6, 7.2
  }
}

TEST_CASE("an elastic chain driven by a top wall gains what the wall's work says", "[drive][balance][wall]") {
  // A horizontal FPUT chain between two walls, the top one moved (no losses: E - W = E(0)), on
  // velocity Verlet and Gear. The wall stops at t = 20.25, at rest at its farthest place (a stop
  // at speed is a kink in the top grain's force, rebuilt on its step: test_drive_switch.cpp).
  for (const char* method : {"verlet", "gear4", "gear6"}) {
    const RunResults r = run_scene(chainsim::test::fput_between_walls(
        "[drive]\nwall = \"top\"\namplitude = 0.2\nperiod = 3.0\nend = 20.25\n", method, "0.005"));
    REQUIRE(r.status_code[0] == int(Status::Ok));
    const std::size_t last = r.energy_total.cols - 1;
    INFO(method << ": W = " << final_work(r) << ", E = " << r.energy_total(0, last) << ", balance at most "
                << worst_balance(r));
    CHECK(final_work(r) > 0.01);
    // The wall stands still after t = 20.25: the energy stays what the work put in.
    CHECK(std::abs(r.energy_total(0, last) - final_work(r)) < 1e-4 * final_work(r));
    // measured: verlet 1.2e-5 (its bounded energy error), gear4 3.4e-8, gear6 4.8e-10
    CHECK(worst_balance(r) < (std::string(method) == "verlet" ? 1e-4 : 1e-7));
  }
}

TEST_CASE("a drive inside a harmonic chain's band travels at the group velocity", "[drive][dispersion]") {
  // Grain 1 of a harmonic chain (k = m = 1) driven by F sin(omega t), omega = 2 sin(q / 2) < 2:
  // the wave it sends has the velocity amplitude F / sqrt(k m) everywhere, and its front moves at
  // v_g = d omega / dq = cos(q / 2) (the phase velocity omega / q is 10% faster, the sound speed
  // 1 faster still). Each grain's velocity is demodulated over one period (which takes out the
  // drift the switch-on leaves, exactly); the front is where that amplitude reaches F / 2.
  const double period = 6.4, omega = 2 * M_PI / period, F = 0.01;
  const double q = 2 * std::asin(omega / 2), group = std::cos(q / 2), phase_velocity = omega / q;
  const int per_period = 16, grains = 600;
  const double t_end = 560.0;
  const int samples = int(std::lround(t_end / period * per_period));
  const RunResults r = run_scene(
      scene_from(harmonic_driven(grains, period, F, 0.01, t_end, snapshot_list(period, per_period, 1, samples))));
  REQUIRE(r.status_code[0] == int(Status::Ok));
  const Snapshots snap(r);
  REQUIRE(snap.K == std::size_t(samples));
  std::vector<double> depth, arrival;
  for (int n = 60; n <= 420; n += 40) {
    double previous = 0;
    for (int j = per_period - 1; j < samples; ++j) {
      std::complex<double> c = 0;
      for (int l = j - per_period + 1; l <= j; ++l)
        c += snap.v(0, l, n) * std::exp(std::complex<double>(0, -omega * snap.t(0, l)));
      const double amplitude = 2.0 / per_period * std::abs(c);
      if (amplitude >= F / 2) {
        const double frac = (F / 2 - previous) / (amplitude - previous);
        arrival.push_back(snap.t(0, j - 1) + frac * (snap.t(0, j) - snap.t(0, j - 1)));
        depth.push_back(n);
        break;
      }
      previous = amplitude;
    }
  }
  REQUIRE(depth.size() == 10);
  // The front's speed: the least-squares slope of depth against arrival time.
  double mt = 0, mn = 0;
  for (std::size_t k = 0; k < depth.size(); ++k) mt += arrival[k] / depth.size(), mn += depth[k] / depth.size();
  double stt = 0, stn = 0;
  for (std::size_t k = 0; k < depth.size(); ++k)
    stt += (arrival[k] - mt) * (arrival[k] - mt), stn += (arrival[k] - mt) * (depth[k] - mn);
  const double speed = stn / stt;
  INFO("front speed " << speed << " against v_g = " << group << " (relative " << speed / group - 1
                      << "); phase velocity " << phase_velocity);
  CHECK(std::abs(speed / group - 1) < 3e-3);  // measured -7.5e-4 (the front's Airy spreading, ~ n^(1/3))
  // Behind the front, the steady amplitude F / sqrt(k m) (over the last period at grain 60).
  std::complex<double> c = 0;
  for (int l = samples - per_period; l < samples; ++l)
    c += snap.v(0, l, 60) * std::exp(std::complex<double>(0, -omega * snap.t(0, l)));
  const double steady = 2.0 / per_period * std::abs(c);
  INFO("steady velocity amplitude " << steady << " against F / sqrt(k m) = " << F);
  CHECK(std::abs(steady / F - 1) < 1e-3);  // measured 5e-5
}

TEST_CASE("a drive above a harmonic chain's band edge stays evanescent, as the dispersion relation says",
          "[drive][dispersion]") {
  // omega > 2: no wave carries it; x_n = A z^n sin(omega t) with z + 1/z = 2 - omega^2
  // (|z| < 1, z < 0: neighbours in antiphase), exactly in the steady state of a semi-infinite
  // chain. Each grain's displacement is demodulated at omega over 120 periods (a Hann window
  // keeps out the band's transients from the switch-on, which run away down the chain).
  const double period = 2.56, omega = 2 * M_PI / period, F = 0.01;
  const double b = 2 - omega * omega, z = (b + std::sqrt(b * b - 4)) / 2;  // the root inside the unit circle
  REQUIRE(std::abs(z) < 1);
  // 120 periods from t = 102.4: the band's transients from the switch-on (near the band edge,
  // where they barely move away) have faded to well below the sixth grain's amplitude, z^5 ~ 1e-3;
  // 300 grains: nothing comes back from the floor before t = 600.
  const int per_period = 16, first = 40 * per_period, count = 120 * per_period;
  const double t_end = (first + count) * period / per_period;
  const RunResults r = run_scene(scene_from(
      harmonic_driven(300, period, F, 0.005, t_end, snapshot_list(period, per_period, first, first + count - 1))));
  REQUIRE(r.status_code[0] == int(Status::Ok));
  const Snapshots snap(r);
  std::vector<std::complex<double>> amplitude;
  for (int n = 0; n < 6; ++n) {
    std::complex<double> c = 0;
    for (int l = 0; l < count; ++l) {
      const double hann = std::pow(std::sin(M_PI * (l + 0.5) / count), 2);
      c += hann * snap.psi(0, l, n) * std::exp(std::complex<double>(0, -omega * snap.t(0, l)));
    }
    amplitude.push_back(c);
  }
  for (int n = 0; n + 1 < 6; ++n) {
    const std::complex<double> ratio = amplitude[n + 1] / amplitude[n];
    INFO("grain " << n + 2 << " / grain " << n + 1 << ": " << ratio << " against z = " << z);
    CHECK(std::abs(ratio - z) < 5e-4 * std::abs(z));  // measured 3e-8 (grain 2) .. 1.4e-4 (grain 6)
  }
}

TEST_CASE("a member without a drive runs exactly as before beside a driven one", "[drive][bitwise]") {
  // The drive's step runs only for driven members: an undriven member's peaks and energies in a
  // batch with a driven one equal those of the same member run alone, bit for bit.
  const std::string text =
      "[chain]\ngrains = 200\n[kick]\nv_i = 0.5\n[integrator]\ndt = 5e-4\n[run]\nt_end = 5.0\n[observe]\nenergy = "
      "true\n";
  Scene both = scene_from(text);
  both.members.push_back(both.members[0]);
  both.members[1].drives.resize(1);
  both.members[1].drives[0].kind = DriveKind::Force;
  both.members[1].drives[0].amplitude = 0.3;
  both.members[1].drives[0].period = 0.5;
  const RunResults alone = run_scene(scene_from(text)), beside = run_scene(both);
  REQUIRE(beside.status_code[1] == int(Status::Ok));
  for (std::size_t i = 0; i < alone.peak_value.cols; ++i) {
    INFO("grain " << i + 1);
    CHECK(chainsim::test::same_value(alone.peak_value(0, i), beside.peak_value(0, i)));
    CHECK(chainsim::test::same_value(alone.peak_time(0, i), beside.peak_time(0, i)));
  }
  for (std::size_t k = 0; k < alone.energy_total.cols; ++k)
    CHECK(chainsim::test::same_value(alone.energy_total(0, k), beside.energy_total(0, k)));
  // And the driven one differs: the drive did something.
  CHECK(beside.energy_total(1, beside.energy_total.cols - 1) != alone.energy_total(0, alone.energy_total.cols - 1));
}

TEST_CASE("a force on every grain, folded into the corrector, is the same force listed grain by grain",
          "[drive][every_grain]") {
  // grains = "all" takes the corrector's acceleration (one step, its work from the sums over the
  // grains); the same grains listed one by one take the drive's own pass. In exact arithmetic the
  // two are one method (the corrector is linear in the acceleration), so they differ by rounding.
  std::string all_listed = "[";
  for (int g = 1; g <= 80; ++g) all_listed += (g > 1 ? ", " : "") + std::to_string(g);
  all_listed += "]";
  const std::string text = R"(
[chain]
grains = 80
[kick]
v_i = 0.05
[damping]
onsite = 0.02
[drive]
amplitude = 0.05
period = 0.9
start = 0.3
end = 4.1
[integrator]
method = "gear4"
dt = 2e-4
[run]
t_end = 5.0
sample_every = 0.5
[observe]
energy = true
snapshots = [2.0, 5.0]
)";
  const RunResults folded = run_scene(scene_from(text, {"drive.grains = \"all\""}));
  const RunResults listed = run_scene(scene_from(text, {"drive.grains = " + all_listed}));
  REQUIRE(folded.status_code[0] == int(Status::Ok));
  REQUIRE(listed.status_code[0] == int(Status::Ok));
  const double work = final_work(listed);
  INFO("W = " << work << " listed, " << final_work(folded) << " folded");
  CHECK(std::abs(work) > 1e-3);
  CHECK(std::abs(final_work(folded) - work) < 1e-12 * std::abs(work) + 1e-15);
  REQUIRE(listed.snapshot_velocity.size() == folded.snapshot_velocity.size());
  REQUIRE(!listed.snapshot_velocity.empty());
  double worst = 0, largest = 0;
  for (std::size_t k = 0; k < listed.snapshot_velocity.size(); ++k) {
    largest = std::max(largest, std::abs(listed.snapshot_velocity[k]));
    worst = std::max(worst, std::abs(folded.snapshot_velocity[k] - listed.snapshot_velocity[k]));
  }
  INFO("snapshot velocities differ by at most " << worst << " of " << largest);
  CHECK(worst < 1e-12 * largest);
  CHECK(worst_balance(folded) < 1e-7);
}
