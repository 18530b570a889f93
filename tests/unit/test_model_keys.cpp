// Chain models in the scene (issue 14): grain profiles, lattices, ends, strikers and initial
// states as MemberSpec carries them to the kernels, and the time scales dt = "auto" takes from them.

#include <catch2/catch.hpp>
#include <cmath>
#include <numeric>
#include <fstream>
#include <set>

#include "hdf5_helpers.hpp"
#include "helpers.hpp"
#include "model/chain.hpp"
#include "model/random.hpp"
#include "io/hdf5_file.hpp"

using namespace chainsim;
using chainsim::test::minimal_scene;
using chainsim::test::scene_error;
using chainsim::test::scene_from;
using chainsim::test::write_datasets;

namespace {

// A horizontal chain struck by a striker of the grains' mass (no [kick]).
const char* struck50 = R"(
[chain]
grains = 50
gravity = 0
[striker]
velocity = 2.0
[integrator]
dt = 1e-3
[run]
t_end = 0.01
)";

MemberSpec member(const std::vector<std::string>& sets, const char* scene = minimal_scene) {
  const Scene s = scene_from(scene, sets);
  REQUIRE(s.members.size() == 1);
  return s.members[0];
}

}  // namespace

TEST_CASE("the paper's scene keeps the paper's member: no profile or lattice and a free top over the floor",
          "[scene][models]") {
  const MemberSpec m = member({});
  CHECK(!m.profile);
  CHECK(!m.initial);
  CHECK(m.lattice.potential == Potential::PowerLaw);
  CHECK(m.top == End::Free);
  CHECK(m.bottom == End::Wall);
  CHECK(m.precompression == 0);
  CHECK(!m.striker.present);
  CHECK(m.signal_speed() == 1.0);
  CHECK(!needs_grain_masses(m));
}

TEST_CASE("a taper of q: R_n = R_1 q^(n-1) and masses as R^3", "[scene][models]") {
  const MemberSpec m = member({"chain.profile.radius={ taper = 0.98 }", "chain.mass=2.0"});
  REQUIRE(m.profile);
  REQUIRE(m.profile->radius.size() == 50);
  CHECK(m.profile->radius[0] == 50.0);
  for (int n = 1; n <= 50; ++n) {
    CHECK(m.profile->radius[n - 1] == Approx(50.0 * std::pow(0.98, n - 1)).epsilon(1e-14));
    CHECK(m.profile->mass[n - 1] == Approx(2.0 * std::pow(0.98, 3 * (n - 1))).epsilon(1e-13));
  }
  CHECK_THAT(m.profile->summary, Catch::Matchers::Contains("taper q = 0.98"));
  CHECK(needs_grain_masses(m));
  // q = 1 stores a profile (the kernels' uniform check), equal to the uniform chain exactly.
  const MemberSpec one = member({"chain.profile.radius={ taper = 1.0 }"});
  REQUIRE(one.profile);
  CHECK(std::all_of(one.profile->radius.begin(), one.profile->radius.end(), [](double r) { return r == 50.0; }));
  CHECK(std::all_of(one.profile->mass.begin(), one.profile->mass.end(), [](double x) { return x == 1.0; }));
  CHECK(!needs_grain_masses(one));
}

TEST_CASE("a taper ratio sweeps and each ratio has its own profile", "[scene][models]") {
  const Scene s = scene_from(minimal_scene, {"chain.profile.radius={ taper = [0.9, 0.95] }", "kick.v_i=[0.1, 1.0]"});
  REQUIRE(s.members.size() == 4);
  CHECK(s.swept == std::vector<std::string>{"chain.profile.radius.taper", "kick.v_i"});
  CHECK(s.members[0].profile == s.members[1].profile);
  CHECK(s.members[2].profile == s.members[3].profile);
  CHECK(s.members[0].profile != s.members[2].profile);
  CHECK(s.members[0].profile->radius[1] == Approx(45.0));
  CHECK(s.members[2].profile->radius[1] == Approx(47.5));
}

TEST_CASE("a sweep over v_i shares one profile object and a sweep over the mass does not", "[scene][models]") {
  const Scene s = scene_from(
      minimal_scene, {"chain.profile.radius={ pattern = [50.0, 35.0] }", "kick.v_i={ log = [1e-3, 1.0], count = 20 }"});
  REQUIRE(s.members.size() == 20);
  for (const auto& m : s.members) CHECK(m.profile.get() == s.members[0].profile.get());
  CHECK(s.members[0].profile.use_count() == 20);  // one object, held by the members only
  const Scene masses =
      scene_from(minimal_scene, {"chain.profile.radius={ pattern = [50.0, 35.0] }", "chain.mass=[1.0, 2.0]"});
  CHECK(masses.members[0].profile != masses.members[1].profile);
  CHECK(masses.members[1].profile->mass[0] == 2.0);
}

TEST_CASE("a pattern repeats down the chain - linear and list radii - from_radius masses", "[scene][models]") {
  const MemberSpec dimer = member({"chain.profile.radius={ pattern = [50.0, 35.0] }"});
  const double light = std::pow(35.0 / 50.0, 3);
  for (int i = 0; i < 50; ++i) {
    CHECK(dimer.profile->radius[i] == (i % 2 == 0 ? 50.0 : 35.0));
    CHECK(dimer.profile->mass[i] == Approx(i % 2 == 0 ? 1.0 : light).epsilon(1e-15));
  }
  const MemberSpec masses = member({"chain.profile.mass={ pattern = [1.0, 0.5, 0.25] }"});
  for (int i = 0; i < 50; ++i) {
    CHECK(masses.profile->mass[i] == std::vector<double>{1.0, 0.5, 0.25}[i % 3]);
    CHECK(masses.profile->radius[i] == 50.0);  // the radii stay uniform
  }
  const MemberSpec linear =
      member({"chain.profile.radius={ linear = [50.0, 25.0] }", "chain.profile.mass=\"uniform\""});
  CHECK(linear.profile->radius.front() == 50.0);
  CHECK(linear.profile->radius.back() == 25.0);
  CHECK(linear.profile->radius[7] == Approx(50.0 - 25.0 * 7 / 49).epsilon(1e-15));
  CHECK(std::all_of(linear.profile->mass.begin(), linear.profile->mass.end(), [](double x) { return x == 1.0; }));
  // A list of equal radii is stored, and equals the uniform chain exactly.
  std::string fifty = "[" + std::string("50.0, ") + "50.0";
  for (int i = 2; i < 50; ++i) fifty += ", 50.0";
  const MemberSpec same = member({"chain.profile.radius={ list = " + fifty + "] }"});
  REQUIRE(same.profile);
  CHECK(same.profile->mass == std::vector<double>(50, 1.0));
  CHECK(!needs_grain_masses(same));
}

TEST_CASE("impurities land on the listed grains numbered from 1 at the top", "[scene][models]") {
  const MemberSpec m = member({"chain.profile.impurities={ grains = [1, 10, 50], mass = 2.0 }"});
  for (int i = 0; i < 50; ++i) CHECK(m.profile->mass[i] == (i == 0 || i == 9 || i == 49 ? 2.0 : 1.0));
  CHECK(m.profile->radius == std::vector<double>(50, 50.0));
  // An impurity of the chain's own mass: stored, and the uniform chain.
  const MemberSpec same = member({"chain.profile.impurities={ grains = [7], mass = 1.0 }"});
  REQUIRE(same.profile);
  CHECK(!needs_grain_masses(same));
  // A radius impurity takes the mass of its size (same material) unless a mass is given.
  const MemberSpec small = member({"chain.profile.impurities={ grains = [5], radius = 25.0 }"});
  CHECK(small.profile->radius[4] == 25.0);
  CHECK(small.profile->mass[4] == 0.125);
  CHECK(small.profile->mass[3] == 1.0);
}

TEST_CASE("random masses: a seed gives one profile everywhere and another seed another", "[scene][models]") {
  const std::string seven = "chain.profile.random={ mass = \"lognormal\", width = 0.1, seed = 7 }";
  const MemberSpec a = member({seven}), b = member({seven});
  const MemberSpec c = member({"chain.profile.random={ mass = \"lognormal\", width = 0.1, seed = 8 }"});
  CHECK(a.profile->mass == b.profile->mass);
  CHECK(a.profile->mass != c.profile->mass);
  CHECK_THAT(a.profile->summary, Catch::Matchers::Contains("seed 7"));
  // The generator's numbers are fixed by the standard's mt19937_64 and our own transforms: the
  // 10000th draw of mt19937_64 with the default seed is 9981545732273789042 (C++ standard).
  std::mt19937_64 engine;
  engine.discard(9999);
  CHECK(engine() == 9981545732273789042ull);
  PortableRandom r(5489);
  CHECK(r.uniform01() == double(14514284786278117030ull >> 11) * 0x1p-53);  // mt19937_64's first draw
  const MemberSpec u = member({"chain.profile.random={ mass = \"uniform\", width = 0.3, seed = 1 }"});
  CHECK(std::all_of(u.profile->mass.begin(), u.profile->mass.end(), [](double x) { return x >= 0.7 && x < 1.3; }));
  CHECK(std::set<double>(u.profile->mass.begin(), u.profile->mass.end()).size() == 50);
}

TEST_CASE("lognormal masses: log m has mean 0 and standard deviation width over 1e5 grains", "[scene][models]") {
  const int n = 100000;
  const double width = 0.1;
  const MemberSpec m = member({"chain.grains=100000", "chain.gravity=0",
                               "chain.profile.random={ mass = \"lognormal\", width = 0.1, seed = 3 }"});
  REQUIRE(m.profile->mass.size() == std::size_t(n));
  double sum = 0, sum2 = 0;
  for (double x : m.profile->mass) sum += std::log(x), sum2 += std::log(x) * std::log(x);
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // Sampling errors of a normal sample: width / sqrt(n) for the mean, width / sqrt(2 n) for the sd.
  CHECK(std::abs(mean) < 3 * width / std::sqrt(double(n)));
  CHECK(std::abs(sd - width) < 3 * width / std::sqrt(2.0 * n));
}

TEST_CASE("a striker replaces the kick: mass and speed and radius with defaults from the chain", "[scene][models]") {
  const char* struck = R"(
[chain]
grains = 50
diameter = 80.0
mass = 3.0
gravity = 0
[striker]
velocity = 2.0
[integrator]
dt = 1e-3
[run]
t_end = 0.01
)";
  const MemberSpec m = member({}, struck);
  CHECK(m.striker.present);
  CHECK(m.striker.mass == 3.0);
  CHECK(m.striker.radius == 40.0);
  CHECK(m.striker.velocity == 2.0);
  CHECK(m.v_i == 0);
  CHECK(m.signal_speed() == 2.0);
  const Scene sweep = scene_from(struck, {"striker.mass=[1.5, 3.0, 6.0]", "striker.radius=30.0"});
  REQUIRE(sweep.members.size() == 3);
  CHECK(sweep.swept == std::vector<std::string>{"striker.mass"});
  CHECK(sweep.members[2].striker.mass == 6.0);
  CHECK(sweep.members[2].striker.radius == 30.0);
}

TEST_CASE("an initial state: listed grains (from 1) and seeded random perturbations with kick 0 by default",
          "[scene][models]") {
  const MemberSpec m = member({"kick={}", "initial.velocity={ grains = [1, 5], values = [0.1, -0.1] }",
                               "initial.displacement={ grains = [3], values = [0.01] }"});
  REQUIRE(m.initial);
  CHECK(m.v_i == 0);
  CHECK(m.initial->velocity[0] == 0.1);
  CHECK(m.initial->velocity[4] == -0.1);
  CHECK(m.initial->displacement[2] == 0.01);
  CHECK(std::accumulate(m.initial->velocity.begin(), m.initial->velocity.end(), 0.0) == Approx(0.0).margin(1e-17));
  const std::string noise = "initial.random={ velocity = 1e-3, displacement = 1e-4, seed = 1 }";
  const MemberSpec a = member({noise}), b = member({noise});
  const MemberSpec c = member({"initial.random={ velocity = 1e-3, displacement = 1e-4, seed = 2 }"});
  CHECK(a.initial->velocity == b.initial->velocity);
  CHECK(a.initial->displacement == b.initial->displacement);
  CHECK(a.initial->velocity != c.initial->velocity);
  CHECK(std::all_of(a.initial->velocity.begin(), a.initial->velocity.end(),
                    [](double v) { return std::abs(v) <= 1e-3; }));
  CHECK(std::all_of(a.initial->displacement.begin(), a.initial->displacement.end(),
                    [](double x) { return std::abs(x) <= 1e-4; }));
  CHECK_THAT(a.initial->summary, Catch::Matchers::Contains("seed 1"));
  CHECK(a.v_i == 1.0);  // beside a kick given in the scene
  const Scene sweep = scene_from(minimal_scene, {noise, "kick.v_i=[0.5, 1.0]"});
  CHECK(sweep.members[0].initial == sweep.members[1].initial);
}

TEST_CASE("lattice chains and ends: fields and defaults and the rest stiffness dt = auto uses", "[scene][models]") {
  const std::vector<std::string> flat = {"chain.gravity=0", "integrator.dt=\"auto\"", "run.t_end=10.0"};
  auto with = [&](std::vector<std::string> more) {
    more.insert(more.begin(), flat.begin(), flat.end());
    return member(more);
  };
  // The fastest linear mode 2 sqrt(k / m), k the bond's curvature at rest.
  const MemberSpec fput = with({"chain.potential=fput", "chain.fput={ k1 = 4.0, k3 = 1.0 }", "chain.mass=0.25",
                                "kick.v_i=1e-6", "chain.top=periodic", "chain.bottom=periodic"});
  CHECK(fput.lattice.potential == Potential::Fput);
  CHECK(fput.lattice.k1 == 4.0);
  CHECK(fput.lattice.k2 == 0.0);
  CHECK(fput.lattice.k3 == 1.0);
  CHECK(fput.top == End::Periodic);
  CHECK(fput.bottom == End::Periodic);
  CHECK(time_scales(fput).linear == Approx(2 * std::sqrt(4.0 / 0.25)).epsilon(1e-14));
  CHECK(with({"chain.potential=fput"}).lattice.k1 == 1.0);  // harmonic, k = 1, by default
  const MemberSpec toda = with({"chain.potential=toda", "chain.toda={ a = 2.0, b = 3.0 }", "kick.v_i=1e-6"});
  CHECK(time_scales(toda).linear == Approx(2 * std::sqrt(6.0)).epsilon(1e-14));
  const MemberSpec morse = with({"chain.potential=morse", "chain.morse={ depth = 2.0, alpha = 0.5 }", "kick.v_i=1e-6"});
  CHECK(time_scales(morse).linear == Approx(2 * std::sqrt(2 * 2.0 * 0.25)).epsilon(1e-14));
  const MemberSpec lj = with({"chain.potential=lennard_jones", "chain.lennard_jones={ epsilon = 1.0, spacing = 100.0 }",
                              "kick.v_i=1e-6", "chain.top=wall", "chain.bottom=wall"});
  CHECK(lj.lattice.spacing == 100.0);
  CHECK(lj.top == End::Wall);
  CHECK(time_scales(lj).linear == Approx(2 * std::sqrt(72.0 / 1e4)).epsilon(1e-12));
  // A strong kick into a Toda chain stiffens the compressed bond: V(-r) = m v^2 / 2, k = a b e^(b r).
  const MemberSpec hard = with({"chain.potential=toda", "chain.toda={ a = 1.0, b = 1.0 }", "kick.v_i=10.0"});
  const double r = 4.0;  // e^r - 1 - r = 50 near r = 4.0: solve it exactly
  double x = r;
  for (int k = 0; k < 100; ++k) x -= (std::exp(x) - 1 - x - 50) / (std::exp(x) - 1);
  CHECK(time_scales(hard).kick == Approx(2 * std::sqrt(std::exp(x))).epsilon(1e-9));
  CHECK(hard.dt < with({"chain.potential=toda", "chain.toda={ a = 1.0, b = 1.0 }", "kick.v_i=1e-6"}).dt);
}

TEST_CASE("dt = auto for unequal grains and precompression and strikers", "[scene][models]") {
  // Precompression F0: every contact at (F0 / eta)^(1/p), k = p eta o^(p-1).
  const MemberSpec pre = member({"chain.gravity=0", "chain.precompression=10.0", "kick.v_i=1e-4"});
  const double eta = 2.5 * 5657, o = std::pow(10.0 / eta, 1 / 1.5);
  CHECK(time_scales(pre).linear == Approx(2 * std::sqrt(1.5 * eta * std::sqrt(o))).epsilon(1e-12));
  // A profile: the stiffest static contact (the bottom's, under all the weight) and the lightest grain.
  const MemberSpec light = member({"chain.profile.impurities={ grains = [20], mass = 0.25 }"});
  const std::vector<double> ov = static_overlaps(light);
  const double k_bottom = 1.5 * eta * std::sqrt(ov[49]);
  CHECK(static_forces(light)[49] == Approx(49.25));
  CHECK(time_scales(light).linear == Approx(2 * std::sqrt(k_bottom / 0.25)).epsilon(1e-12));
  // A profile equal to the uniform chain gives the uniform chain's step (the paper's formula).
  for (const std::string v : {"1e-3", "1.0", "10.0"}) {
    const std::vector<std::string> sets = {"integrator.dt=\"auto\"", "run.t_end=10.0", "chain.grains=2000",
                                           "kick.v_i=" + v};
    std::vector<std::string> tapered = sets;
    tapered.push_back("chain.profile.radius={ taper = 1.0 }");
    CHECK(member(tapered).dt == Approx(member(sets).dt).epsilon(1e-12));
  }
  // A striker of the top grain's mass leaves grain 1 with the striker's speed: the kick's scale.
  const MemberSpec kicked = member({"chain.gravity=0", "kick.v_i=2.0"});
  const MemberSpec struck = member({}, struck50);
  CHECK(time_scales(struck).kick == Approx(time_scales(kicked).kick).epsilon(1e-14));
  // A heavy striker drives the top grain faster (up to 2 v): a shorter step.
  const MemberSpec heavy = member({"striker.mass=10.0"}, struck50);
  CHECK(time_scales(heavy).kick > time_scales(kicked).kick);
}

TEST_CASE("initial.file: the last snapshot of member 0 of a chainsim output", "[scene][models][cli]") {
  chainsim::test::TempDir dir("initial-file");
  const std::string scene = dir.file("first.toml"), out = dir.file("first.h5");
  std::ofstream(scene) << minimal_scene << "[observe]\nsnapshots = [0.002, 0.005]\n";
  REQUIRE(chainsim::test::chainsim_exit("run " + scene + " -q -o " + out) == 0);
  const RunResults first = read_results(out);
  const std::size_t k = first.snapshot_request.size(), width = first.snapshot_velocity.size() / k;
  REQUIRE(k == 2);
  const std::vector<double> v(first.snapshot_velocity.begin() + width, first.snapshot_velocity.begin() + width + 50);
  const std::vector<double> psi(first.snapshot_displacement.begin() + width,
                                first.snapshot_displacement.begin() + width + 50);
  CHECK(std::any_of(v.begin(), v.end(), [](double x) { return x != 0; }));  // the kick has moved it
  const MemberSpec m = member({"initial.file=\"" + out + "\""});
  REQUIRE(m.initial);
  CHECK(m.initial->velocity == v);
  CHECK(m.initial->displacement == psi);
  CHECK_THAT(m.initial->summary, Catch::Matchers::Contains(out));
  // Listed grains are set on top of the file's state.
  const MemberSpec set = member({"initial.file=\"" + out + "\"", "initial.velocity={ grains = [50], values = [0.5] }"});
  CHECK(set.initial->velocity[49] == 0.5);
  CHECK(set.initial->velocity[0] == v[0]);
  CHECK_THAT(scene_error({"chain.grains=40", "initial.file=\"" + out + "\""}),
             Catch::Matchers::Contains("its member 0 has 50 grains, chain.grains = 40"));
  CHECK_THAT(scene_error({"initial.file=\"" + dir.file("none.h5") + "\""}),
             Catch::Matchers::Contains("initial.file = \""));
  std::ofstream(dir.file("plain.toml")) << minimal_scene;
  REQUIRE(chainsim::test::chainsim_exit("run " + dir.file("plain.toml") + " -q -o " + dir.file("plain.h5")) == 0);
  CHECK_THAT(scene_error({"initial.file=\"" + dir.file("plain.h5") + "\""}),
             Catch::Matchers::Contains("holds no snapshots"));
}

TEST_CASE("chain.profile.file: /radius and /mass of length N from an HDF5 file", "[scene][models]") {
  chainsim::test::TempDir dir("profile-file");
  std::vector<double> radius(50), mass(50);
  for (int i = 0; i < 50; ++i) radius[i] = 50.0 - 0.5 * i, mass[i] = 1.0 + 0.01 * i;
  write_datasets(dir.file("both.h5"), {{"/radius", radius}, {"/mass", mass}});
  write_datasets(dir.file("radius.h5"), {{"/radius", radius}});
  write_datasets(dir.file("short.h5"), {{"/mass", std::vector<double>(30, 1.0)}});
  write_datasets(dir.file("negative.h5"), {{"/mass", std::vector<double>(50, -1.0)}});
  write_datasets(dir.file("other.h5"), {{"/weights", mass}});
  const auto file = [&](const std::string& name) { return "chain.profile.file=\"" + dir.file(name) + "\""; };
  const MemberSpec both = member({file("both.h5")});
  CHECK(both.profile->radius == radius);
  CHECK(both.profile->mass == mass);
  CHECK_THAT(both.profile->summary, Catch::Matchers::Contains("both.h5"));
  const MemberSpec r = member({file("radius.h5")});  // masses from the radii, as for a radius list
  CHECK(r.profile->mass[10] == Approx(std::pow(45.0 / 50.0, 3)).epsilon(1e-15));
  CHECK_THAT(scene_error({file("short.h5")}),
             Catch::Matchers::Contains("short.h5\": /mass: 30 values for chain.grains = 50"));
  CHECK_THAT(scene_error({file("negative.h5")}),
             Catch::Matchers::Contains("/mass[0] = -1: must be a finite number > 0"));
  CHECK_THAT(scene_error({file("other.h5")}), Catch::Matchers::Contains("holds neither /mass nor /radius"));
  CHECK_THAT(scene_error({file("none.h5")}), Catch::Matchers::Contains("chain.profile.file = \""));
  CHECK_THAT(scene_error({file("radius.h5"), "chain.profile.radius={ taper = 0.9 }"}),
             Catch::Matchers::Contains("has /radius and chain.profile.radius is given too"));
}
