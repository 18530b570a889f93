// The ensemble engine's physics: rest, equilibrium, energy, the linear limit, independence.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "kernels/force_law.hpp"
#include "io/hdf5_file.hpp"
#include "ensemble/batch.hpp"
#include "execution_spaces.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::count_differences;
using chainsim::test::relative_difference;
using chainsim::test::same_value;
using chainsim::test::scene_from;

TEMPLATE_LIST_TEST_CASE("an unkicked chain under gravity stays bitwise at rest for 1e5 steps", "[engine][rest]",
                        chainsim::test::ExecutionSpaces) {
  const std::string backend = chainsim::test::backend_name<TestType>();
  const Scene scene = scene_from(R"(
    [chain]
    grains = 300
    [kick]
    v_i = 0.0
    [integrator]
    method = ["gear4", "gear6", "verlet"]
    dt = 1e-4
    [run]
    t_end = 10.0
    active_window = false
    [observe]
    energy = true
    snapshots = [10.0])");
  const RunResults r = run_scene_on(backend, scene);
  for (std::size_t m = 0; m < r.member_count(); ++m) {
    INFO(backend << " " << r.members.method[m]);
    CHECK(r.status_step[m] == 100000);
    int moved = 0;
    for (int i = 0; i < 300; ++i)
      moved += r.snapshot_velocity[m * 300 + i] != 0.0 || r.snapshot_displacement[m * 300 + i] != 0.0;
    CHECK(moved == 0);
    CHECK(r.energy_total(m, r.energy_total.cols - 1) == 0.0);
  }
}

TEST_CASE("equilibrium overlaps obey Eq. 4 and the fast force laws equal the pow path", "[engine][laws]") {
  const double mass = 1, g = 1, eta = paper::hertz_eta, p = 1.5;
  double worst = 0;
  for (int n = 1; n <= 100000; n = n * 3 + 1) {
    const double delta = equilibrium_overlap(mass, g, eta, p, n);
    worst = std::max(worst, relative_difference(eta * std::pow(delta, p), mass * g * n));
  }
  CHECK(worst < 4 * std::numeric_limits<double>::epsilon());

  // excess(x) = (1 + x)^p - 1 against a long-double pow, from tiny x to separation.
  auto check_law = [](auto law, double p) {
    double worst = 0;
    for (double x : {1e-15, -3e-13, 1e-9, -1e-6, 1e-3, -0.3, 0.7, 3.0, 40.0, -0.999}) {
      const long double exact = std::expm1(p * std::log1p((long double)x));
      worst = std::max(worst, double(std::abs((decltype(law)::excess(x, p) - exact) / exact)));
      const double general = law::General::excess(x, p);
      worst = std::max(worst, double(std::abs((general - exact) / exact)));
      const double o = 1 + x;
      worst = std::max(worst, relative_difference(decltype(law)::power(o, p), std::pow(o, p)));
    }
    CHECK(decltype(law)::excess(-1.5, p) == -1.0);  // separated: no force at all
    CHECK(decltype(law)::power(-0.5, p) == 0.0);
    return worst;
  };
  CHECK(check_law(law::Linear{}, 1.0) < 1e-14);
  CHECK(check_law(law::Hertz{}, 1.5) < 1e-14);
  CHECK(check_law(law::Quadratic{}, 2.0) < 1e-14);
  CHECK(check_law(law::FiveHalves{}, 2.5) < 1e-14);
  CHECK(check_law(law::General{}, 1.37) < 1e-14);
  // The host's General law is a vectorisable log1p/expm1 (kernels/fast_math.hpp). Rounding
  // y = p log1p(x) already costs |y| eps / 2 whatever computes it (26 eps at p 7.5, x 280), so
  // the yardstick is libm's expm1(p log1p(x)) in the same precision: at most 2 eps worse,
  // over 1e-16 <= |x| <= 280, small and large p, and a separated contact gives exactly -1.
  auto check_general = [](auto real, double p) {
    using Real = decltype(real);
    double fast = 0, libm = 0;
    for (int e = -160; e <= 15; ++e)
      for (double mantissa : {1.0, 1.7, 3.1, 5.3, 8.9}) {
        const double mag = mantissa * std::pow(10.0, e / 10.0);
        for (double x : {mag, -std::min(mag, 0.9999)}) {
          const Real xr = Real(x);
          const long double exact = std::expm1l((long double)p * std::log1pl((long double)xr));
          const long double got = law::General::excess(xr, Real(p));
          const long double reference = std::expm1(Real(p) * std::log1p(xr));
          fast = std::max(fast, double(std::fabs((got - exact) / exact)));
          libm = std::max(libm, double(std::fabs((reference - exact) / exact)));
        }
      }
    for (Real x : {Real(-1), Real(-1.5), Real(-1e30), -std::numeric_limits<Real>::infinity()})
      CHECK(law::General::excess(x, Real(p)) == Real(-1));
    const double eps = std::numeric_limits<Real>::epsilon();
    INFO("p = " << p << ", " << sizeof(Real) * 8 << " bit: fast " << fast / eps << " eps, libm " << libm / eps
                << " eps");
    CHECK(fast <= libm + 2 * eps);
  };
  for (double p : {0.01, 0.5, 1.37, 3.0, 7.5}) check_general(double{}, p), check_general(float{}, p);
  CHECK(law_for_exponent(1.5) == ForceLaw::Hertz);
  CHECK(law_for_exponent(1.37) == ForceLaw::General);
}

TEST_CASE("gear4 conserves energy: p = 1.5, v_i = 1, N = 2000, dt = 1e-4", "[engine][energy]") {
  const Scene scene = scene_from(R"(
    [chain]
    grains = 2000
    [kick]
    v_i = 1.0
    [integrator]
    dt = 1e-4
    [run]
    t_end = 20.0
    sample_every = 0.1
    [observe]
    energy = true)");
  const RunResults r = run_scene(scene);
  double worst = 0;
  for (std::size_t s = 0; s < r.energy_drift.cols; ++s) worst = std::max(worst, std::abs(r.energy_drift(0, s)));
  // Measured 2.3e-9 (E(0) = m v_i^2 / 2 exactly, so drift is |H(t) - H(0)| / (m v_i^2 / 2)).
  INFO("max relative energy drift " << worst);
  CHECK(worst < 6e-9);
  CHECK(r.energy_total(0, 0) == 0.5);
}

TEST_CASE("weak kicks are linear: peak(n) / v_i agrees across v_i = 1e-6, 1e-9, 1e-12", "[engine][linear]") {
  const Scene scene = scene_from(R"(
    [chain]
    grains = 1100
    [kick]
    v_i = [1e-6, 1e-9, 1e-12, 1e-3]
    [integrator]
    dt = 5e-4
    [run]
    t_end = 14.0)");
  const RunResults r = run_scene(scene);
  const int depth = 1000 - 1;
  const double ref = r.peak_value(0, depth) / 1e-6;
  REQUIRE(std::isfinite(ref));
  CHECK(relative_difference(r.peak_value(1, depth) / 1e-9, ref) < 1e-6);
  CHECK(relative_difference(r.peak_value(2, depth) / 1e-12, ref) < 1e-6);
  // At 1e-3 the chain is still nonlinear at the 1e-4 level: the test would see it.
  const double nonlinear = relative_difference(r.peak_value(3, depth) / 1e-3, ref);
  INFO("v_i = 1e-3 departs by " << nonlinear);
  CHECK(nonlinear > 1e-5);
}

TEMPLATE_LIST_TEST_CASE("a member's peaks do not depend on the ensemble around it", "[engine][independence]",
                        chainsim::test::ExecutionSpaces) {
  const std::string backend = chainsim::test::backend_name<TestType>();
  const std::string base = R"(
    [chain]
    grains = 600
    p = 1.5
    [kick]
    v_i = 0.7
    [integrator]
    dt = 4e-4
    [run]
    t_end = 6.0
    [observe]
    energy = true)";
  const RunResults alone = run_scene_on(backend, scene_from(base));
  const RunResults crowd =
      run_scene_on(backend, scene_from(base, {"kick.v_i=[0.01, 0.7]", "chain.p=[1.5, 2.0]", "chain.grains=[600, 900]",
                                              "integrator.dt=[4e-4, 2e-4]"}));
  REQUIRE(crowd.member_count() == 16);
  // Expansion order: grains slowest, then p, v_i, dt fastest; member (600, 1.5, 0.7, 4e-4) is #2.
  const int m = 2;
  REQUIRE(crowd.members.v_i[m] == 0.7);
  REQUIRE(crowd.members.grains[m] == 600);
  REQUIRE(crowd.members.dt[m] == 4e-4);
  REQUIRE(crowd.members.p[m] == 1.5);
  int differ = 0;
  for (int i = 0; i < 600; ++i)
    differ += !same_value(alone.peak_value(0, i), crowd.peak_value(m, i)) +
              !same_value(alone.peak_time(0, i), crowd.peak_time(m, i));
  CHECK(differ == 0);
  CHECK(alone.energy_total(0, alone.energy_total.cols - 1) == crowd.energy_total(m, crowd.energy_total.cols - 1));
  if constexpr (!std::is_same<TestType, chainsim::test::ReferenceSpace>::value)
    chainsim::test::require_same(
        chainsim::test::cached_run(chainsim::test::backend_name<chainsim::test::ReferenceSpace>(), scene_from(base)),
        alone);
}

// Serial against every other backend: each templated case of tests/kernels/ compares its run with Serial's.

TEST_CASE("OpenMP with 1 and 2 threads writes the same results", "[engine][backends][threads]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("chainsim-threads-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << R"(
[chain]
grains = 800
[kick]
v_i = [0.01, 1.0, 6.0]
[integrator]
method = ["gear4", "gear6"]
dt = 5e-4
[run]
t_end = 5.0
[observe]
energy = true
pulse = true
)";
  std::vector<RunResults> runs;
  for (int threads : {1, 2}) {
    const fs::path out = dir / ("t" + std::to_string(threads) + ".h5");
    const std::string cmd = std::string(CHAINSIM_BINARY) + " run " + (dir / "scene.toml").string() + " -q -o " +
                            out.string() + " --kokkos-threads=" + std::to_string(threads);
    REQUIRE(std::system(cmd.c_str()) == 0);
    runs.push_back(read_results(out.string()));
  }
  fs::remove_all(dir);
  // A Serial build takes no threads: two runs of one thread would prove nothing here.
  if (runs[0].backend == "serial") {
    chainsim::test::skip("the chainsim binary runs on Serial: no threads to compare");
    return;
  }
  chainsim::test::require_same(runs[0], runs[1]);
}

// A batch copies its host-built state to its space View by View (for_each_view_pair): the list
// must name every member of ChainState, or that member is empty on a device. Their sizes add up
// to the struct's exactly when none is left out (each is a View, 8-byte aligned: no padding).
TEST_CASE("the state's list of Views names every member of ChainState", "[engine][state]") {
  auto listed_bytes = [](auto state) {
    std::size_t bytes = 0;
    for_each_view_pair(state, state, [&](auto& view, auto&) { bytes += sizeof(view); });
    return bytes;
  };
  CHECK(listed_bytes(ChainState<double, Kokkos::HostSpace>()) == sizeof(ChainState<double, Kokkos::HostSpace>));
  CHECK(listed_bytes(ChainState<float, Kokkos::HostSpace>()) == sizeof(ChainState<float, Kokkos::HostSpace>));
}
