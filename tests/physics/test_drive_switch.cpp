// A drive that switches where its value is not zero (issue 28, item 7): a force ended mid-cycle, a
// cosine switched on. The switch lies on a step boundary and the run rebuilds the integrator's
// history there (Batch::switch_drive), so each method keeps its order across it, the balance
// E + D - W = E(0) holds, and a free body under the force follows its closed form.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::number;
using chainsim::test::scene_from;
using chainsim::test::Snapshots;
using chainsim::test::worst_balance;

namespace {

// The Toda chain of tests/physics/test_orders.cpp (smooth over the run: its errors are the
// method's), grain 4 driven by 0.3 sin(2 pi t) or a cosine, and the switches `drive` gives.
std::string toda_driven(const std::string& drive) {
  return "[chain]\ngrains = 16\ngravity = 0.0\ndiameter = 1.0\npotential = \"toda\"\nbottom = \"free\"\n"
         "[chain.toda]\na = 1.3\nb = 0.7\n[kick]\nv_i = 0.5\n"
         "[drive]\ngrains = [4]\namplitude = 0.3\nperiod = 1.0\n" +
         drive;
}

struct Errors {
  std::vector<double> error;    // at dt = 2^-j for each j, against gear6 at 2^-11
  std::vector<double> balance;  // the worst |E + D - W - E(0)| / max(E(0), E + D) of each
};

// `method` at dt = 2^-j (j in js) and gear6 at 2^-11 on the chain: the larger of the relative rms
// differences of the velocities and of the displacements at t = 2, and each run's balance.
Errors errors(const std::string& chain, const std::string& method, const std::vector<int>& js) {
  std::string dts;
  for (int j : js) dts += number(std::ldexp(1.0, -j)) + ", ";
  const RunResults r = run_scene(scene_from(chain + "[integrator]\nmethod = [\"" + method + "\", \"gear6\"]\ndt = [" +
                                            dts + number(std::ldexp(1.0, -11)) +
                                            "]\n[run]\nt_end = 2.0\nsample_every = 0.125\n[observe]\n"
                                            "leading_peak = false\nenergy = true\nsnapshots = [2.0]\n"));
  const int n = int(js.size()) + 1, ref = 2 * n - 1;  // members: method slowest, dt fastest
  REQUIRE(r.members.method[ref] == "gear6");
  const Snapshots s(r);
  Errors e;
  for (int j = 0; j + 1 < n; ++j) {
    REQUIRE(r.status_code[j] == int(Status::Ok));
    double dv = 0, v = 0, dx = 0, x = 0;
    for (int i = 0; i < 16; ++i) {
      dv += std::pow(s.v(j, 0, i) - s.v(ref, 0, i), 2), v += std::pow(s.v(ref, 0, i), 2);
      dx += std::pow(s.psi(j, 0, i) - s.psi(ref, 0, i), 2), x += std::pow(s.psi(ref, 0, i), 2);
    }
    e.error.push_back(std::max(std::sqrt(dv / v), std::sqrt(dx / x)));
    e.balance.push_back(worst_balance(r, j));
  }
  return e;
}

std::string slopes_of(const std::vector<double>& e) {
  std::ostringstream out;
  for (std::size_t j = 0; j + 1 < e.size(); ++j) out << " " << std::log2(e[j] / e[j + 1]);
  return out.str();
}

}  // namespace

TEST_CASE("a drive switched where it is not zero keeps each method's order", "[drive][orders][switch]") {
  // Before the switches were placed on steps and the history rebuilt there, every method ran at
  // first order from the switch on (slopes 1.02-1.05 in both cases, all three methods, errors
  // 1.8e-3 / 2.0e-3 at dt = 2^-7). Measured now, slopes per halving:
  //   off     gear4 3.66 3.40 3.20 3.10, gear6 4.09 4.03 4.01, verlet 2.00 2.00 2.00
  //   on_off  gear4 3.32 3.11 3.05 3.03, gear6 6.23 6.06 5.05, verlet 2.00 2.00 2.00
  // Gear4 is third order, verlet second. Gear6 is fifth order across the cosine's switches, and
  // fourth in "off" for a reason of its own: a drive that starts at t = 0 starts gear6 without
  // the force's crackle (start_rows, host_batch.hpp), an O(dt^5) error in r5, dt^4 in the
  // velocity; the same chain driven with no switch measures 5.83 3.97 3.85.
  struct Case {
    const char* name;
    std::string drive;
    double gear6;  // gear6's order in this case
  };
  const Case cases[] = {{"off", "end = 1.25\n", 4},  // at sin(2.5 pi) = 1: the force drops by its amplitude
                        {"on_off", "shape = \"cosine\"\nstart = 0.5\nend = 1.125\n", 5}};  // on at 0.3, off at -0.21
  struct Method {
    const char* name;
    double order;  // 0: gear6's of the case
    std::vector<int> js;
  };
  const Method methods[] = {{"gear4", 3, {3, 4, 5, 6, 7}}, {"gear6", 0, {4, 5, 6, 7}}, {"verlet", 2, {4, 5, 6, 7}}};
  for (const Method& m : methods) {
    for (const Case& c : cases) {
      const double order = m.order > 0 ? m.order : c.gear6;
      const Errors e = errors(toda_driven(c.drive), m.name, m.js);
      INFO(c.name << " " << m.name << ": error " << e.error.front() << " at dt = 2^-" << m.js.front() << ", "
                  << e.error.back() << " at 2^-" << m.js.back() << "; slopes" << slopes_of(e.error) << " (order "
                  << order << ")");
      // Each halving at the method's order or above, within 0.5 (verlet: at it).
      for (std::size_t j = 0; j + 1 < e.error.size(); ++j) {
        const double slope = std::log2(e.error[j] / e.error[j + 1]);
        CHECK(slope > order - 0.5);
        if (std::string(m.name) == "verlet") CHECK(slope < order + 0.5);
      }
      CHECK(e.error.back() > 1e-12);  // far above round-off
    }
  }
}

TEST_CASE("the balance E - W = E(0) holds across a drive's switches", "[drive][balance][switch]") {
  // The Toda chain above with the cosine switched on and off, no losses: what the force put in
  // before it stopped is what the chain holds. Worst |drift| over the run at dt = 2^-5, 2^-6,
  // 2^-7, measured: gear4 1.3e-5, 1.7e-6, 2.1e-7 (ratios 7.6, 8.1), gear6 2.6e-7, 1.7e-8, 1.1e-9
  // (15.3, 15.5), verlet 2.0e-4, 5.1e-5, 1.3e-5 (3.9, 3.9: its own bounded energy error). Before:
  // ratios 2.0-2.1 (first order: gear4 2.8e-4, gear6 2.8e-4, verlet 2.9e-4 at 2^-7).
  struct Method {
    const char* name;
    double tolerance;  // at dt = 2^-7
    double ratio;      // at least, per halving
  };
  const Method methods[] = {{"gear4", 5e-7, 5}, {"gear6", 3e-9, 10}, {"verlet", 3e-5, 3}};
  for (const Method& m : methods) {
    const Errors e = errors(toda_driven("shape = \"cosine\"\nstart = 0.5\nend = 1.125\n"), m.name, {5, 6, 7});
    INFO(m.name << ": balance " << e.balance[0] << ", " << e.balance[1] << ", " << e.balance[2]);
    CHECK(e.balance[2] < m.tolerance);
    CHECK(e.balance[0] / e.balance[1] > m.ratio);
    CHECK(e.balance[1] / e.balance[2] > m.ratio);
  }
}

TEST_CASE("a wall that stops at speed keeps the Gear steps' balance converging", "[drive][balance][switch][wall]") {
  // The FPUT chain between walls of tests/physics/test_drive.cpp, its top wall stopped at t = 20
  // at speed (cos(2 pi 20 / 3) = -0.5): a kink in the top grain's force. Worst |drift| at dt =
  // 0.01, 0.005, measured: gear4 2.8e-7, 3.4e-8 (ratio 8.2), gear6 8.1e-9, 5.1e-10 (15.9). Before
  // the stop was rebuilt: ratio 4.1 and 4.0 (second order: 2.4e-6 / 6.0e-7, 2.4e-6 / 5.9e-7).
  struct Method {
    const char* name;
    double tolerance;  // at dt = 0.005
    double ratio;
  };
  const Method methods[] = {{"gear4", 1e-7, 6}, {"gear6", 1.5e-9, 12}};
  for (const Method& m : methods) {
    const RunResults r = run_scene(chainsim::test::fput_between_walls(
        "[drive]\nwall = \"top\"\namplitude = 0.2\nperiod = 3.0\nend = 20.0\n", m.name, "[0.01, 0.005]"));
    REQUIRE(r.status_code[0] == int(Status::Ok));
    REQUIRE(r.status_code[1] == int(Status::Ok));
    const double coarse = worst_balance(r, 0), fine = worst_balance(r, 1);
    INFO(m.name << ": balance " << coarse << " at dt = 0.01, " << fine << " at 0.005");
    CHECK(fine < m.tolerance);
    CHECK(coarse / fine > m.ratio);
  }
}

TEST_CASE("a free body under a force switched on and off follows its closed form", "[drive][oracle][switch]") {
  // Two grains, no gravity, both ends free, both driven alike (their contact never closes): each is
  // a free body under F(t) = A cos(omega (t - t0)) on [t0, t1), which gives it, from rest,
  //   v = A / (m omega) sin(omega (t - t0)),  x = A / (m omega^2) (1 - cos(omega (t - t0)))
  // and then coasting at v(t1) (t1 - t0 < T / 2: its energy never returns to 0, which the
  // balance's scale would divide by). The larger relative error of v and x at t = 2, measured at
  // dt = 2^-5, 2^-6: gear4 2.1e-6, 1.3e-7 (slope 4.0), gear6 1.9e-9, 3.0e-11 (6.0), verlet 3.2e-3,
  // 8.0e-4 (2.0): a free body is kinder to Gear's methods than their order says. Before: first
  // order for all three (3.7e-2, 2.0e-2 in v).
  const double A = 0.3, period = 1.0, omega = 2 * M_PI / period, t0 = 0.5, t1 = 0.875, t_end = 2.0;
  const double v1 = A / omega * std::sin(omega * (t1 - t0)),
               x1 = A / (omega * omega) * (1 - std::cos(omega * (t1 - t0)));
  const double v_exact = v1, x_exact = x1 + v1 * (t_end - t1);
  struct Method {
    const char* name;
    double order;      // measured, on this free body
    double tolerance;  // the relative error at dt = 2^-6
  };
  const Method methods[] = {{"gear4", 4, 3e-7}, {"gear6", 6, 1e-10}, {"verlet", 2, 2e-3}};
  for (const Method& m : methods) {
    std::vector<double> error;
    for (int j : {5, 6}) {
      const RunResults r = run_scene(
          scene_from("[chain]\ngrains = 2\ngravity = 0.0\ntop = \"free\"\nbottom = \"free\"\n[drive]\ngrains = [1, 2]\n"
                     "amplitude = " +
                     number(A) + "\nperiod = " + number(period) + "\nshape = \"cosine\"\nstart = " + number(t0) +
                     "\nend = " + number(t1) + "\n[integrator]\nmethod = \"" + m.name +
                     "\"\ndt = " + number(std::ldexp(1.0, -j)) + "\n[run]\nt_end = " + number(t_end) +
                     "\n[observe]\nleading_peak = false\nsnapshots = [" + number(t_end) + "]\n"));
      REQUIRE(r.status_code[0] == int(Status::Ok));
      const Snapshots s(r);
      for (int i = 0; i < 2; ++i) REQUIRE(s.psi(0, 0, i) == s.psi(0, 0, 0));  // moving as one: a free body
      error.push_back(std::max(std::abs(s.v(0, 0, 0) / v_exact - 1), std::abs(s.psi(0, 0, 0) / x_exact - 1)));
    }
    INFO(m.name << ": relative error " << error[0] << " at dt = 2^-5, " << error[1] << " at 2^-6, slope "
                << std::log2(error[0] / error[1]));
    CHECK(error[1] < m.tolerance);
    CHECK(std::abs(std::log2(error[0] / error[1]) - m.order) < 0.5);
  }
}
