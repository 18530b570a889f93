// The observers on every backend: probe_members' four reductions against plain sums on the host,
// each way a member stops reached on purpose, and the front against the depth the peaks give.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "ensemble/batch.hpp"
#include "execution_spaces.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::ExecutionSpaces;
using chainsim::test::ReferenceSpace;
using chainsim::test::scene_from;

namespace chainsim::test {

// What probe_members must give for one member, summed in grain order on the host.
MemberProbe host_probe(int m, const MemberConstants<double>& c, int window, const std::vector<double>& r0,
                       const std::vector<double>& r1, const std::vector<double>& force_scale,
                       const std::vector<double>& delta, const std::vector<double>& peak_time, int cols, int grains) {
  MemberProbe p;
  p.max_overlap = std::numeric_limits<double>::lowest();  // Kokkos::Max's identity
  for (int i = 0; i < window; ++i) {
    const double x0 = r0[m * cols + i], x1 = r0[m * cols + i + 1], v = r1[m * cols + i];
    p.non_finite += !(std::isfinite(x0) && std::isfinite(v));
    const double d = x0 - x1;
    const double overlap = c.precompressed ? d + delta[c.profile * grains + i] : d;
    if (overlap > p.max_overlap) p.max_overlap = overlap;
    const double coef = force_scale[c.profile * grains + i], speed = v / c.dt;
    double u;
    if (c.precompressed) {
      const double scale = delta[c.profile * grains + i];
      u = coef * scale * excess_energy(d / scale, c.p);
    } else {
      u = d > 0 ? coef * std::pow(d, c.p + 1.0) / (c.p + 1.0) : 0.0;
    }
    p.energy += 0.5 * c.mass * speed * speed + u;
    if (peak_time[m * grains + i] >= 0) p.front = i + 1;
  }
  return p;
}

// A state of random numbers (fixed seed) that probe_members reads: members of every window from 1
// to all grains, both contact kinds, non-finite values inside some windows and garbage (inf,
// huge overlaps, found peaks) beyond others, where the reductions must not look.
template <class Space, class Real>
void check_probe_against_host_sums() {
  using Memory = typename Space::memory_space;
  using State = ChainState<Real, Memory>;
  constexpr int members = 41, grains = 257, cols = grains + 1, profiles = 3;
  std::mt19937 rng(20261216);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };

  State s;
  s.r[0] = typename State::Grid("test::r0", members, cols);
  s.r[1] = typename State::Grid("test::r1", members, cols);
  s.force_scale = typename State::ContactTable("test::force_scale", profiles, grains);
  s.inverse_scale = typename State::ContactTable("test::inverse_scale", profiles, grains);
  s.constants = decltype(s.constants)("test::constants", members);
  s.window = decltype(s.window)("test::window", members);
  s.peak_time = decltype(s.peak_time)("test::peak_time", members, grains);
  auto r0 = Kokkos::create_mirror_view(s.r[0]);
  auto r1 = Kokkos::create_mirror_view(s.r[1]);
  auto force_scale = Kokkos::create_mirror_view(s.force_scale);
  auto inverse_scale = Kokkos::create_mirror_view(s.inverse_scale);
  auto constants = Kokkos::create_mirror_view(s.constants);
  auto window = Kokkos::create_mirror_view(s.window);
  auto peak_time = Kokkos::create_mirror_view(s.peak_time);

  // The host copies as the kernel reads them: Real rounded, then widened to double.
  std::vector<double> h_r0(members * cols, 0.0), h_r1(members * cols, 0.0), h_coef(profiles * grains),
      h_delta(profiles * grains), h_peak(members * grains);
  for (int c = 0; c < profiles; ++c)
    for (int i = 0; i < grains; ++i) {
      force_scale(c, i) = Real(uniform(1.0, 1e3));
      inverse_scale(c, i) = Real(1.0 / uniform(1e-3, 1e-1));
      h_coef[c * grains + i] = double(force_scale(c, i));
      h_delta[c * grains + i] = 1.0 / double(inverse_scale(c, i));
    }
  std::vector<MemberConstants<double>> h_constants(members);
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (int m = 0; m < members; ++m) {
    MemberConstants<Real> c;
    c.grains = grains;
    c.profile = m % profiles;
    c.precompressed = m % 3 != 2;
    c.p = Real(m % 2 ? 1.5 : 1.37);
    c.dt = 1e-3 * (1 + m % 4);
    c.mass = 1.0 + 0.25 * (m % 5);
    constants(m) = c;
    h_constants[m] = {c.grains, c.profile, c.law, c.precompressed, double(c.p), 0, 0, 0, c.dt, c.mass};
    window(m) = m == 0 ? 1 : m == 1 ? grains : 1 + int(rng() % grains);
    for (int i = 0; i < grains; ++i) {  // column `grains` is the floor: 0
      // Displacements of the size of the static overlaps: some contacts open, some compressed.
      r0(m, i) = Real(uniform(-0.05, 0.05));
      r1(m, i) = Real(uniform(-1e-4, 1e-4));
      peak_time(m, i) = rng() % 4 == 0 ? uniform(0.0, 10.0) : -1.0;
      if (i >= window(m)) {  // beyond the window: nothing here may count
        r0(m, i) = Real(m % 2 ? 1e3 : -1e3);
        r1(m, i) = Real(inf);
        peak_time(m, i) = 5.0;
      }
    }
    if (m % 7 == 3) r1(m, window(m) / 2) = Real(nan);  // non-finite inside the window
    if (m % 7 == 4) r0(m, window(m) - 1) = Real(-inf);
    for (int i = 0; i < cols; ++i) h_r0[m * cols + i] = double(r0(m, i)), h_r1[m * cols + i] = double(r1(m, i));
    for (int i = 0; i < grains; ++i) h_peak[m * grains + i] = peak_time(m, i);
  }
  Kokkos::deep_copy(s.r[0], r0);
  Kokkos::deep_copy(s.r[1], r1);
  Kokkos::deep_copy(s.force_scale, force_scale);
  Kokkos::deep_copy(s.inverse_scale, inverse_scale);
  Kokkos::deep_copy(s.constants, constants);
  Kokkos::deep_copy(s.window, window);
  Kokkos::deep_copy(s.peak_time, peak_time);

  Kokkos::View<MemberProbe*, Memory> out("test::probe", members);
  probe_members<Space, Real>(Space(), s, members, true, true, out);
  auto got = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), out);

  int non_finite_members = 0, front_members = 0;
  for (int m = 0; m < members; ++m) {
    const MemberProbe want =
        host_probe(m, h_constants[m], window(m), h_r0, h_r1, h_coef, h_delta, h_peak, cols, grains);
    INFO(test::backend_name<Space>() << ", " << sizeof(Real) * 8 << "-bit state, member " << m << " (window "
                                     << window(m) << "): energy " << got(m).energy << " vs " << want.energy
                                     << ", overlap " << got(m).max_overlap << " vs " << want.max_overlap);
    CHECK(got(m).non_finite == want.non_finite);
    CHECK(got(m).front == want.front);
    CHECK(test::same_value(got(m).max_overlap, want.max_overlap));  // a maximum: any order, bitwise
    if (want.non_finite == 0) {
      // Sums of non-negative terms in another order: within (window - 1) eps of each other.
      CHECK(std::abs(got(m).energy - want.energy) <= 1e-13 * want.energy);
      CHECK(want.energy > 0);
    } else {
      CHECK_FALSE(std::isfinite(got(m).energy));
    }
    non_finite_members += want.non_finite > 0;
    front_members += want.front > 0;
  }
  CHECK(non_finite_members == 12);  // the case mix above holds what it says
  CHECK(front_members > 30);

  // Without the energy and front requests those two stay at their defaults.
  probe_members<Space, Real>(Space(), s, members, false, false, out);
  Kokkos::deep_copy(got, out);
  int untouched = 0;
  for (int m = 0; m < members; ++m) untouched += got(m).energy == 0 && got(m).front == 0;
  CHECK(untouched == members);
}

}  // namespace chainsim::test

TEMPLATE_LIST_TEST_CASE("probe_members: energy and front sums and the overlap maximum equal plain host loops",
                        "[kernels][observers][probe]", ExecutionSpaces) {
  chainsim::test::check_probe_against_host_sums<TestType, double>();
  chainsim::test::check_probe_against_host_sums<TestType, float>();
}

namespace {

// Members that must each stop for one reason, in one ensemble with one that must not (its
// neighbours must not care), under `max_drift`.
Scene stopping_members(const std::string& max_drift, const std::vector<std::string>& others) {
  const std::string run = "\n[run]\nt_end = 2.0\nsample_every = 0.25\nmax_energy_drift = " + max_drift +
                          "\n[observe]\nenergy = true\nfront = true\n";
  Scene scene = scene_from("[chain]\ngrains = 300\n[kick]\nv_i = 0.01\n[integrator]\ndt = 5e-4" + run);
  for (const std::string& other : others) scene.members.push_back(scene_from(other + run).members.front());
  scene.text += "\n# + members that stop";
  return scene;
}

}  // namespace

TEMPLATE_LIST_TEST_CASE(
    "members stop for their own reason (overlap or non-finite or energy drift) while the rest run on",
    "[kernels][observers][status]", ExecutionSpaces) {
  // A horizontal chain whose kick overlaps two grains by more than the 0.05 diameter ((p+1) m
  // v^2 / (2 eta) to the 1/(p+1) is 0.22 at v_i = 10): overlap. Gear4 at 20x the paper's dt and
  // v_i = 6 against a 1e-5 drift limit: energy drift. Then, where no drift and no overlap can stop
  // it first (limit 1e300, diameter 1e300), a horizontal chain at omega dt = 5.7: non-finite.
  const Scene drift_and_overlap = stopping_members(
      "1e-5", {"[chain]\ngrains = 300\ngravity = 0.0\ndiameter = 0.05\n[kick]\nv_i = 10.0\n[integrator]\ndt = 1e-4",
               "[chain]\ngrains = 300\n[kick]\nv_i = 6.0\n[integrator]\ndt = 1e-2"});
  const Scene blow_up = stopping_members(
      "1e300", {"[chain]\ngrains = 300\ngravity = 0.0\ndiameter = 1e300\n[kick]\nv_i = 1.0\n[integrator]\ndt = 0.05"});
  const std::string backend = test::backend_name<TestType>();
  for (const auto& [scene, expected] :
       {std::make_pair(
            drift_and_overlap,
            std::vector<std::pair<Status, std::string>>{{Status::Ok, "ok"},
                                                        {Status::Overlap, "exceeds the diameter"},
                                                        {Status::EnergyDrift, "beyond run.max_energy_drift"}}),
        std::make_pair(blow_up, std::vector<std::pair<Status, std::string>>{{Status::Ok, "ok"},
                                                                            {Status::NonFinite, "non-finite"}})}) {
    const RunResults r = run_scene_on(backend, scene);
    REQUIRE(r.member_count() == expected.size());
    for (std::size_t m = 0; m < expected.size(); ++m) {
      INFO(backend << ", member " << m << ": status " << r.status_code[m] << " ("
                   << status_name(Status(r.status_code[m])) << "): " << r.status_message[m]);
      CHECK(r.status_code[m] == int(expected[m].first));
      // The name info prints is the one for the reason the run gave.
      CHECK(std::string(status_name(Status(r.status_code[m]))) == std::string(status_name(expected[m].first)));
      CHECK_THAT(r.status_message[m], Catch::Matchers::Contains(expected[m].second));
      if (m > 0) {
        CHECK(r.status_step[m] < std::llround(2.0 / r.members.dt[m]));  // stopped before t_end
        int numbers = 0;                                                // a stopped member's peaks are no results
        for (std::size_t i = 0; i < r.peak_value.cols; ++i) numbers += std::isfinite(r.peak_value(m, i));
        CHECK(numbers == 0);
      }
    }
    CHECK(r.status_step[0] == 4000);
    if constexpr (!std::is_same<TestType, ReferenceSpace>::value)
      test::require_same(test::cached_run(test::backend_name<ReferenceSpace>(), scene), r);
  }
  // One name per status, none "unknown", and a code this build does not know is "unknown".
  std::set<std::string> names;
  for (Status s :
       {Status::Ok, Status::Running, Status::NonFinite, Status::Overlap, Status::EnergyDrift, Status::Interrupted})
    names.insert(status_name(s));
  CHECK(names.size() == 6);
  CHECK(names.count("unknown") == 0);
  CHECK(std::string(status_name(Status(99))) == "unknown");
}

TEMPLATE_LIST_TEST_CASE("the front is the depth the peaks have reached and moves at the solitary wave's speed",
                        "[kernels][observers][front]", ExecutionSpaces) {
  // The horizontal Hertz chain carries a solitary wave at 38.44 grains per unit time for v_i = 1
  // (docs/results.md, "Horizontal chain"), formed within 20 grains.
  const Scene scene = scene_from(R"(
    [chain]
    grains = 1100
    gravity = 0.0
    [kick]
    v_i = [1.0, 0.1]
    [integrator]
    dt = 5e-4
    [run]
    t_end = 25.0
    sample_every = 0.5
    [observe]
    front = true)");
  const RunResults r = run_scene_on(test::backend_name<TestType>(), scene);
  REQUIRE(r.front_grain.cols == 51);
  for (std::size_t m = 0; m < r.member_count(); ++m) {
    int mismatched = 0;
    for (std::size_t s = 0; s < r.front_grain.cols; ++s) {
      // The reference depth at time t: the deepest grain whose leading peak came before t.
      const double t = r.front_time(m, s);
      int depth = 0;
      for (std::size_t i = 0; i < r.peak_time.cols; ++i)
        if (r.peak_time(m, i) <= t) depth = int(i) + 1;
      mismatched += r.front_grain(m, s) != depth;
    }
    CHECK(mismatched == 0);
  }
  // Speed from the front between t = 5 and t = 25 (about 770 grains: one grain is 0.13%).
  const double speed = (r.front_grain(0, 50) - r.front_grain(0, 10)) / (r.front_time(0, 50) - r.front_time(0, 10));
  INFO("front speed " << speed << " grains per unit time, README 38.44");
  CHECK(std::abs(speed / 38.44 - 1) < 0.004);
  // Speed ~ v^(1/5) (docs/results.md: 24.25 at v_i = 0.1).
  const double slow = (r.front_grain(1, 50) - r.front_grain(1, 10)) / (r.front_time(1, 50) - r.front_time(1, 10));
  INFO("v_i = 0.1: " << slow);
  CHECK(std::abs(slow / 24.25 - 1) < 0.006);
  if constexpr (!std::is_same<TestType, ReferenceSpace>::value)
    test::require_same(test::cached_run(test::backend_name<ReferenceSpace>(), scene), r);
}
