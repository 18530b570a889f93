// Several drives on one member ([[drive]], issue 28 item 2) and the phase convention: a free body
// under two forces follows their superposition at each method's order, phase = "absolute" is the
// start convention where the two must agree (bitwise) and its own closed form where they differ,
// the balance E + D - W = E(0) holds with two forces and two walls, and a [[drive]] of one entry
// is the [drive] table, bitwise.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::fput_between_walls;
using chainsim::test::number;
using chainsim::test::require_same;
using chainsim::test::scene_from;
using chainsim::test::Snapshots;
using chainsim::test::worst_balance;

namespace {

// A sinusoidal force on [start, end) on a free unit mass at rest: its velocity and displacement
// at t (coasting after end). `origin`: where the phase counts from (start, or 0 for an absolute
// phase); `phase0`: pi/2 for a cosine. F = A sin(omega (t - origin) + phase0).
struct Pulse {
  double A, period, start, end, origin = 0, phase0 = 0;
  double omega() const { return 2 * M_PI / period; }
  // v and x at t <= end, from the antiderivatives of sin and -cos.
  void inside(double t, double& v, double& x) const {
    const double w = omega();
    auto phase = [&](double s) { return w * (s - origin) + phase0; };
    v = A / w * (std::cos(phase(start)) - std::cos(phase(t)));
    x = A / w * std::cos(phase(start)) * (t - start) - A / (w * w) * (std::sin(phase(t)) - std::sin(phase(start)));
  }
  void at(double t, double& v, double& x) const {
    if (t <= start) {
      v = x = 0;
      return;
    }
    if (t <= end) return inside(t, v, x);
    inside(end, v, x);
    x += v * (t - end);
  }
};

// Two grains, no gravity, both ends free, both driven alike (their contact never closes): a free
// body. `drives` are its [[drive]] tables; the larger relative error of v and x at t = 2 against
// the exact (v, x), at dt = 2^-j. A sine from rest puts E ~ t^4 into the balance's scale: the
// energy monitor is off (run.max_energy_drift 1e30).
double free_body_error(const std::string& drives, const std::string& method, int j, double v_exact, double x_exact) {
  const RunResults r =
      run_scene(scene_from("[chain]\ngrains = 2\ngravity = 0.0\ntop = \"free\"\nbottom = \"free\"\n" + drives +
                           "[integrator]\nmethod = \"" + method + "\"\ndt = " + number(std::ldexp(1.0, -j)) +
                           "\n[run]\nt_end = 2.0\nmax_energy_drift = 1e30\n[observe]\nleading_peak = false\n"
                           "snapshots = [2.0]\n"));
  REQUIRE(r.status_code[0] == int(Status::Ok));
  const Snapshots s(r);
  REQUIRE(s.psi(0, 0, 1) == s.psi(0, 0, 0));  // moving as one: a free body
  return std::max(std::abs(s.v(0, 0, 0) / v_exact - 1), std::abs(s.psi(0, 0, 0) / x_exact - 1));
}

struct Order {
  const char* name;
  double order;      // on a free body: measured, as tests/physics/test_drive_switch.cpp's
  double tolerance;  // the relative error at dt = 2^-6
};

}  // namespace

TEST_CASE("a free body under two forces follows their superposition", "[drive][drives][oracle]") {
  // 0.3 sin(2 pi t / 0.75) on every grain from 0 to 1.5 (ending mid-value) and 0.2 cos(2 pi (t -
  // 0.5) / 1.5) on the listed grains 1 and 2 from 0.5 (switched on at its amplitude) to 1.125: two
  // periods, starts and ends, the folded and the listed force paths together. (A sine started
  // later, at phase 0, is a kink in the force, not a jump, and not rebuilt: every method falls to
  // second order there, alone as beside another drive: 1.2e-3 at 2^-6 from t = 0.25, measured.)
  const Pulse sine{0.3, 0.75, 0.0, 1.5, 0.0, 0};
  const Pulse cosine{0.2, 1.5, 0.5, 1.125, 0.5, M_PI / 2};
  double v1, x1, v2, x2;
  sine.at(2.0, v1, x1);
  cosine.at(2.0, v2, x2);
  const std::string drives =
      "[[drive]]\ngrains = \"all\"\namplitude = 0.3\nperiod = 0.75\nend = 1.5\n"
      "[[drive]]\ngrains = [1, 2]\namplitude = 0.2\nperiod = 1.5\nshape = \"cosine\"\nstart = 0.5\nend = 1.125\n";
  // Measured at dt = 2^-5, 2^-6: gear4 3.5e-6, 2.2e-7 (slope 4.0), gear6 9.8e-6, 6.1e-7 (4.0:
  // a drive from t = 0 starts gear6 without the force's crackle, as tests/physics/
  // test_drive_switch.cpp's), verlet 3.2e-3, 8.0e-4 (2.0).
  const Order methods[] = {{"gear4", 4, 6e-7}, {"gear6", 4, 2e-6}, {"verlet", 2, 2.4e-3}};
  for (const Order& m : methods) {
    const double coarse = free_body_error(drives, m.name, 5, v1 + v2, x1 + x2);
    const double fine = free_body_error(drives, m.name, 6, v1 + v2, x1 + x2);
    INFO(m.name << ": relative error " << coarse << " at dt = 2^-5, " << fine << " at 2^-6, slope "
                << std::log2(coarse / fine));
    CHECK(fine < m.tolerance);
    CHECK(std::abs(std::log2(coarse / fine) - m.order) < 0.5);
  }
}

TEST_CASE("an absolute phase is the start's where start is whole periods, and its closed form elsewhere",
          "[drive][drives][phase]") {
  SECTION("start a whole number of periods, no ramp: bitwise the start convention") {
    const std::string drive =
        "[drive]\ngrains = [4]\namplitude = 0.3\nperiod = 0.5\nstart = 1.0\nend = 1.75\nshape = \"cosine\"\n";
    for (const char* method : {"gear4", "gear6", "verlet"}) {
      INFO(method);
      const Scene from_start = fput_between_walls(drive, method, "0.01");
      const Scene absolute = fput_between_walls(drive + "phase = \"absolute\"\n", method, "0.01");
      REQUIRE(absolute.members[0].drives.at(0).absolute_phase);
      require_same(run_scene(from_start), run_scene(absolute));
    }
  }
  SECTION("start 1/8 of a period: the force jumps on at sin(2 pi / 8), as sin(2 pi t) says") {
    // F = 0.3 sin(2 pi t) on [0.125, 0.75): a jump at both ends, each on a step (the body keeps
    // moving after its start: the balance's scale is never 0 there).
    const Pulse absolute{0.3, 1.0, 0.125, 0.75, 0.0, 0};
    double v, x;
    absolute.at(2.0, v, x);
    const std::string drive = "[[drive]]\ngrains = \"all\"\namplitude = 0.3\nperiod = 1.0\nstart = 0.125\nend = 0.75\n";
    // Measured at dt = 2^-5, 2^-6: gear4 2.1e-6, 1.3e-7 (slope 4.0), gear6 1.9e-9, 3.0e-11 (6.0),
    // verlet 4.4e-3, 1.1e-3 (2.0).
    const Order methods[] = {{"gear4", 4, 4e-7}, {"gear6", 6, 1e-10}, {"verlet", 2, 3e-3}};
    for (const Order& m : methods) {
      const double coarse = free_body_error(drive + "phase = \"absolute\"\n", m.name, 5, v, x);
      const double fine = free_body_error(drive + "phase = \"absolute\"\n", m.name, 6, v, x);
      INFO(m.name << ": relative error " << coarse << " at dt = 2^-5, " << fine << " at 2^-6, slope "
                  << std::log2(coarse / fine));
      CHECK(fine < m.tolerance);
      CHECK(std::abs(std::log2(coarse / fine) - m.order) < 0.5);
      // The start convention is another force: far from this closed form.
      CHECK(free_body_error(drive, m.name, 6, v, x) > 0.1);
    }
  }
}

TEST_CASE("two forces and two walls: E - W = E(0) converges at the Gear steps' order", "[drive][drives][balance]") {
  // The FPUT chain between walls: its top wall moved until t = 20 (it stops at speed), its floor
  // throughout, a cosine on grains 10 and 20 on [2, 15) and a ramped sine in absolute phase on
  // grains 20 and 30 (grain 20 under both). Worst |drift| at dt = 0.01, 0.005, measured: see the
  // tolerances: gear4 4.0e-7, 5.2e-8 (ratio 7.8), gear6 7.3e-9, 4.6e-10 (15.9). (A wall's sine started late is a kink
  // in its velocity, not rebuilt: with the floor from t = 1 gear6's ratio was 4.0, second order, as with that wall
  // alone.)
  const std::string drives =
      "[[drive]]\nwall = \"top\"\namplitude = 0.2\nperiod = 3.0\nend = 20.0\n"
      "[[drive]]\nwall = \"bottom\"\namplitude = 0.1\nperiod = 2.2\n"
      "[[drive]]\ngrains = [10, 20]\namplitude = 0.05\nperiod = 1.7\nshape = \"cosine\"\nstart = 2.0\nend = 15.0\n"
      "[[drive]]\ngrains = [20, 30]\namplitude = 0.04\nperiod = 2.5\nramp = 0.01\nphase = \"absolute\"\n";
  struct Method {
    const char* name;
    double tolerance;  // at dt = 0.005
    double ratio;      // dt halved: 2^order less 2^(order - 0.5)
  };
  const Method methods[] = {{"gear4", 1.5e-7, 5.6}, {"gear6", 1.5e-9, 11.3}};
  for (const Method& m : methods) {
    const RunResults r = run_scene(fput_between_walls(drives, m.name, "[0.01, 0.005]"));
    REQUIRE(r.status_code[0] == int(Status::Ok));
    REQUIRE(r.status_code[1] == int(Status::Ok));
    const double coarse = worst_balance(r, 0), fine = worst_balance(r, 1);
    const double work = r.drive_work(1, r.drive_work.cols - 1);
    INFO(m.name << ": balance " << coarse << " at dt = 0.01, " << fine << " at 0.005 (ratio " << coarse / fine
                << "), W = " << work);
    CHECK(std::abs(work) > 1e-3);
    CHECK(fine < m.tolerance);
    CHECK(coarse / fine > m.ratio);
  }
}

TEST_CASE("a [[drive]] of one entry is the [drive] table, bitwise", "[drive][drives][bitwise]") {
  for (const std::string body : {"grains = [2, 9]\namplitude = 0.1\nperiod = 0.8\nshape = \"cosine\"\nstart = 0.5\n"
                                 "end = 12.25\nramp = 0.02\n",
                                 "wall = \"top\"\namplitude = 0.2\nperiod = 3.0\nend = 20.0\n",
                                 "grains = \"all\"\namplitude = 0.05\nperiod = 1.5\nend = 7.0\n"}) {
    INFO(body);
    const Scene table = fput_between_walls("[drive]\n" + body, "gear6", "0.01");
    const Scene entry = fput_between_walls("[[drive]]\n" + body, "gear6", "0.01");
    require_same(run_scene(table), run_scene(entry));
  }
}
