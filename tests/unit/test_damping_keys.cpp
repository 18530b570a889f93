// [damping] in the scene (issue 14): what each key sets on a member, the kernel path it takes,
// and the refusals, one line naming the key, the value and the reason.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "ensemble/laws.hpp"
#include "helpers.hpp"
#include "model/chain.hpp"

using namespace chainsim;
using chainsim::test::minimal_scene;
using chainsim::test::scene_error;
using chainsim::test::scene_from;

TEST_CASE("damping keys set the member's losses and sweep", "[scene][damping]") {
  const Scene none = scene_from(minimal_scene);
  CHECK(!none.members[0].damping.any());
  CHECK(!needs_grain_masses(none.members[0]));
  CHECK(model_summary(none.members[0]).empty());

  const Scene s =
      scene_from(minimal_scene, {"damping.onsite=[0.0, 0.1]", "damping.contact=0.2", "damping.kuwabara_kono=3"});
  REQUIRE(s.members.size() == 2);
  const DampingSpec& d = s.members[1].damping;
  CHECK(d.onsite == 0.1);
  CHECK(d.contact == 0.2);
  CHECK(d.kuwabara_kono == 3);
  CHECK(d.onsite_at(0));
  CHECK(d.onsite_at(49));
  CHECK(!s.members[0].damping.onsite_at(0));  // onsite = 0: no drag anywhere
  // The lossy kernel runs with per-grain masses: Hertz stays Hertz, other exponents take the general law.
  CHECK(needs_grain_masses(s.members[1]));
  CHECK(law_for(s.members[1]) == ForceLaw::Hertz);
  CHECK(law_for(scene_from(minimal_scene, {"damping.contact=0.2", "chain.p=2.0"}).members[0]) == ForceLaw::General);
  CHECK_THAT(model_summary(s.members[1]), Catch::Matchers::Contains("damping onsite 0.1 contact 0.2 kuwabara_kono 3"));

  const MemberSpec listed =
      scene_from(minimal_scene, {"damping.onsite=0.5", "damping.onsite_grains=[3, 1, 3]"}).members[0];
  REQUIRE(listed.damping.onsite_grains);
  CHECK(*listed.damping.onsite_grains == std::vector<int>{0, 2});  // 0-based, sorted, once each
  CHECK(listed.damping.onsite_at(0));
  CHECK(!listed.damping.onsite_at(1));
  CHECK(listed.damping.onsite_at(2));
}

TEST_CASE("damping is refused where the lossy kernel cannot take it", "[scene][damping]") {
  using Catch::Matchers::Contains;
  CHECK_THAT(scene_error({"damping.onsite=-0.1"}), Contains("damping.onsite = -0.1") && Contains(">= 0"));
  CHECK_THAT(scene_error({"damping.contact=\"a\""}), Contains("damping.contact"));
  CHECK_THAT(scene_error({"damping.viscous=1"}), Contains("damping.viscous"));
  CHECK_THAT(scene_error({"damping.contact=0.1", "integrator.method=\"verlet\""}),
             Contains("integrator.method = \"verlet\"") && Contains("implicit"));
  CHECK(scene_error({"damping.contact=0", "integrator.method=\"verlet\""}).empty());  // no losses: Verlet is fine
  CHECK_THAT(scene_error({"damping.kuwabara_kono=1", "chain.p=2.0"}),
             Contains("damping.kuwabara_kono") && Contains("chain.p = 1.5"));
  CHECK_THAT(scene_error({"damping.onsite_grains=[1]"}),
             Contains("damping.onsite_grains") && Contains("damping.onsite"));
  CHECK_THAT(scene_error({"damping.onsite=0.1", "damping.onsite_grains=[51]"}),
             Contains("damping.onsite_grains = 51") && Contains("50 grains"));
  CHECK_THAT(scene_error({"damping.onsite=0.1", "damping.onsite_grains=[0]"}), Contains("damping.onsite_grains"));
  const std::string horizontal = "chain.gravity=0";
  CHECK_THAT(scene_error({horizontal, "chain.top=\"wall\"", "damping.contact=0.1"}), Contains("chain.top = \"wall\""));
  // Lattice bonds take on-site drag and a bond dashpot, at any end where only the drag acts.
  const std::string toda = "chain.potential=\"toda\"", toda_ab = "chain.toda={ a = 1.0, b = 1.0 }";
  CHECK(scene_error({horizontal, toda, toda_ab, "damping.onsite=0.1", "damping.contact=0.2"}).empty());
  CHECK_THAT(scene_error({horizontal, toda, toda_ab, "damping.kuwabara_kono=1"}),
             Contains("damping.kuwabara_kono = 1") && Contains("lattice bonds"));
  CHECK_THAT(scene_error({horizontal, toda, toda_ab, "damping.contact=0.1", "integrator.method=\"verlet\""}),
             Contains("integrator.method = \"verlet\""));
  const std::string ring[] = {"chain.top=\"periodic\"", "chain.bottom=\"periodic\""};
  CHECK(scene_error({horizontal, toda, toda_ab, ring[0], ring[1], "damping.onsite=0.1"}).empty());
  CHECK_THAT(scene_error({horizontal, toda, toda_ab, ring[0], ring[1], "damping.contact=0.1"}),
             Contains("chain.top = \"periodic\"") && Contains("damping.onsite takes any end"));
  CHECK(scene_error({horizontal, "chain.top=\"wall\"", "damping.onsite=0.1"}).empty());
}

TEST_CASE("a lattice member with damping takes the lossy bond kernel and resolves its decay", "[scene][damping]") {
  const std::vector<std::string> toda = {"chain.gravity=0", "chain.potential=\"toda\"",
                                         "chain.toda={ a = 1.0, b = 1.0 }", "integrator.dt=\"auto\"", "run.t_end=10"};
  std::vector<std::string> damped = toda;
  damped.push_back("damping.onsite=1e4");
  const MemberSpec slow = scene_from(minimal_scene, toda).members[0],
                   fast = scene_from(minimal_scene, damped).members[0];
  CHECK(fast.damping.any());
  CHECK(needs_grain_masses(fast));  // the lossy kernel's mass and damping rows
  CHECK(fast.dt < slow.dt);
  CHECK(fast.dt * 1e4 < 1.0);
}

TEST_CASE("dt = auto resolves the fastest decay of the losses", "[scene][damping]") {
  // An on-site drag gamma / m far faster than the chain's modes sets the step: the explicit step
  // would otherwise overshoot the decay.
  const MemberSpec slow = scene_from(minimal_scene, {"integrator.dt=\"auto\""}).members[0];
  const MemberSpec fast = scene_from(minimal_scene, {"integrator.dt=\"auto\"", "damping.onsite=1e5"}).members[0];
  CHECK(fast.dt < slow.dt);
  CHECK(fast.dt * 1e5 < 1.0);  // dt gamma / m below 1
}
