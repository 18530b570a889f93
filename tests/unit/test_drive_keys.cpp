// [drive] in the scene (issue 14): what each key sets on a member, the sweeps, dt = "auto", and the
// refusals, one line naming the key, the value and the reason.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "helpers.hpp"
#include "model/chain.hpp"

using namespace chainsim;
using chainsim::test::minimal_scene;
using chainsim::test::scene_error;
using chainsim::test::scene_from;

TEST_CASE("drive keys set the member's drive and sweep", "[scene][drive]") {
  CHECK(!scene_from(minimal_scene).members[0].driven());
  const Scene s =
      scene_from(minimal_scene, {"drive.grains=[3, 1, 3]", "drive.amplitude=[0.5, 2.0]", "drive.period=0.25",
                                 "drive.start=1.0", "drive.end=4.0", "drive.ramp=0.5", "drive.shape=\"cosine\"",
                                 "run.t_end=5.0"});  // (a drive that starts after t_end is refused)
  REQUIRE(s.members.size() == 2);
  REQUIRE(s.members[1].drives.size() == 1);
  const DriveSpec& d = s.members[1].drives[0];
  CHECK(d.kind == DriveKind::Force);
  REQUIRE(d.grains);
  CHECK(*d.grains == std::vector<int>{0, 2});  // 0-based, sorted, once each
  CHECK(d.amplitude == 2.0);
  CHECK(s.members[0].drives.at(0).amplitude == 0.5);
  CHECK(d.period == 0.25);
  CHECK(d.start == 1.0);
  CHECK(d.end == 4.0);
  CHECK(d.ramp == 0.5);
  CHECK(d.cosine);
  CHECK_THAT(model_summary(s.members[1]),
             Catch::Matchers::Contains(
                 "drive: force on grains 1, 3: 2 cos(2 pi t / 0.25), frequency ramp 0.5 from t = 1 to 4"));

  const MemberSpec all =
      scene_from(minimal_scene, {"drive.grains=\"all\"", "drive.amplitude=1", "drive.period=1"}).members[0];
  CHECK(all.drives.at(0).kind == DriveKind::Force);
  CHECK(!all.drives.at(0).grains);  // every grain
  CHECK(!all.drives.at(0).cosine);
  CHECK(std::isinf(all.drives.at(0).end));
  const std::string horizontal = "chain.gravity=0";
  const MemberSpec wall = scene_from(minimal_scene, {horizontal, "chain.top=\"wall\"", "drive.wall=\"top\"",
                                                     "drive.amplitude=0.1", "drive.period=2"})
                              .members[0];
  CHECK(wall.drives.at(0).kind == DriveKind::TopWall);
  const MemberSpec floor =
      scene_from(minimal_scene, {"drive.wall=\"bottom\"", "drive.amplitude=0.001", "drive.period=2"}).members[0];
  CHECK(floor.drives.at(0).kind == DriveKind::BottomWall);  // a shaken vertical column
  // A drive needs no kick.
  const char* unkicked =
      "[chain]\ngrains = 50\n[drive]\ngrains = [1]\namplitude = 1.0\nperiod = 1.0\n"
      "[integrator]\ndt = 1e-3\n[run]\nt_end = 0.01\n";
  CHECK(scene_from(unkicked).members[0].v_i == 0);
}

TEST_CASE("dt = auto resolves the drive's fastest period, its ramp's included", "[scene][drive]") {
  const std::string horizontal = "chain.gravity=0", lattice = "chain.potential=\"fput\"", t_end = "run.t_end=10";
  const MemberSpec slow = scene_from(minimal_scene, {horizontal, lattice, t_end, "integrator.dt=\"auto\""}).members[0];
  const MemberSpec fast = scene_from(minimal_scene, {horizontal, lattice, t_end, "integrator.dt=\"auto\"",
                                                     "drive.grains=[1]", "drive.amplitude=1", "drive.period=0.01"})
                              .members[0];
  CHECK(fast.dt < slow.dt);
  CHECK(fast.dt * 2 * M_PI / 0.01 < 0.5);
  // A ramp to 10x the frequency by run.t_end (0.01): omega_max = 2 pi (1 + 900 * 0.01) = 2 pi 10.
  const MemberSpec ramped =
      scene_from(minimal_scene, {"drive.grains=[1]", "drive.amplitude=1", "drive.period=1", "drive.ramp=900"})
          .members[0];
  CHECK(ramped.drives.at(0).omega_max == Approx(2 * M_PI * 10));
  // A driven free chain with no kick has a time scale now: the drive's.
  CHECK(scene_error({horizontal, "chain.bottom=\"free\"", "kick.v_i=0", t_end, "integrator.dt=\"auto\"",
                     "drive.grains=[1]", "drive.amplitude=1", "drive.period=1"})
            .empty());
}

TEST_CASE("a drive is refused where it cannot act", "[scene][drive]") {
  using Catch::Matchers::Contains;
  const std::vector<std::string> force = {"drive.grains=[1]", "drive.amplitude=1", "drive.period=1"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> sets = force;
    sets.insert(sets.end(), extra.begin(), extra.end());
    return scene_error(sets);
  };
  CHECK(with({}).empty());
  CHECK_THAT(scene_error({"drive.amplitude=1", "drive.period=1"}), Contains("drive") && Contains("drive.grains"));
  CHECK_THAT(with({"drive.wall=\"top\""}), Contains("drive") && Contains("one of the two"));
  CHECK_THAT(scene_error({"drive.grains=[1]", "drive.period=1"}), Contains("drive.amplitude") && Contains("missing"));
  CHECK_THAT(scene_error({"drive.grains=[1]", "drive.amplitude=1"}), Contains("drive.period") && Contains("missing"));
  CHECK_THAT(with({"drive.amplitude=-1"}), Contains("drive.amplitude = -1") && Contains("> 0"));
  CHECK_THAT(with({"drive.period=0"}), Contains("drive.period = 0") && Contains("> 0"));
  CHECK_THAT(with({"drive.start=-1"}), Contains("drive.start = -1") && Contains(">= 0"));
  CHECK_THAT(with({"drive.start=2", "drive.end=1"}), Contains("drive.end = 1") && Contains("after drive.start = 2"));
  CHECK_THAT(with({"drive.ramp=\"fast\""}), Contains("drive.ramp"));
  CHECK_THAT(with({"drive.shape=\"square\""}), Contains("drive.shape = \"square\"") && Contains("sine"));
  CHECK_THAT(with({"drive.phase=1"}), Contains("drive.phase = 1") && Contains("a string"));
  CHECK_THAT(with({"drive.phase=\"middle\""}), Contains("drive.phase = \"middle\"") && Contains("\"absolute\""));
  CHECK_THAT(with({"drive.colour=1"}), Contains("drive.colour") && Contains("unknown key"));
  CHECK_THAT(scene_error({"drive.grains=[51]", "drive.amplitude=1", "drive.period=1"}),
             Contains("drive.grains = 51") && Contains("50 grains"));
  CHECK_THAT(scene_error({"drive.grains=[0]", "drive.amplitude=1", "drive.period=1"}), Contains("drive.grains"));
  CHECK_THAT(scene_error({"drive.grains=\"some\"", "drive.amplitude=1", "drive.period=1"}), Contains("drive.grains"));
  CHECK_THAT(scene_error({"drive.wall=\"left\"", "drive.amplitude=1", "drive.period=1"}),
             Contains("drive.wall = \"left\"") && Contains("\"top\" or \"bottom\""));
  CHECK_THAT(scene_error({"drive.wall=\"top\"", "drive.amplitude=1", "drive.period=1"}),
             Contains("drive.wall = \"top\"") && Contains("chain.top = \"wall\""));
  CHECK_THAT(scene_error({"chain.gravity=0", "chain.bottom=\"free\"", "drive.wall=\"bottom\"", "drive.amplitude=1",
                          "drive.period=1"}),
             Contains("drive.wall = \"bottom\"") && Contains("chain.bottom = \"wall\""));
  CHECK_THAT(scene_error({"drive.wall=\"bottom\"", "drive.amplitude=1", "drive.period=1", "drive.shape=\"cosine\""}),
             Contains("drive.shape = \"cosine\"") && Contains("jump"));
}

TEST_CASE("a switch between steps moves onto the nearest one, and says so", "[scene][drive]") {
  const std::string chain =
      "[chain]\ngrains = 20\ngravity = 0.0\npotential = \"fput\"\n[chain.fput]\nk1 = 1.0\n"
      "[integrator]\ndt = 0.01\n[run]\nt_end = 10.0\n[drive]\ngrains = [1]\namplitude = 0.1\n"
      "period = 2.0\n";
  // A sine's start is no jump (its value is 0): left where it is.
  const Scene sine = scene_from(chain + "start = 1.234\n");
  CHECK(sine.members[0].drives.at(0).start == 1.234);
  CHECK(sine.warnings.empty());
  CHECK(drive_switches(sine.members[0].drives.at(0), 10.0).empty());
  // A cosine's start and an end before t_end are: each on a step, the given times kept.
  const Scene moved = scene_from(chain + "shape = \"cosine\"\nstart = 1.234\nend = 5.6789\n");
  const DriveSpec& d = moved.members[0].drives.at(0);
  CHECK(d.start == 123 * 0.01);
  CHECK(d.end == 568 * 0.01);
  CHECK(d.start_given == 1.234);
  CHECK(d.end_given == 5.6789);
  CHECK(drive_switches(d, 10.0) == std::vector<double>{d.start, d.end});
  REQUIRE(moved.warnings.size() == 1);
  CHECK_THAT(moved.warnings[0], Catch::Contains("drive.start = 1.234 is not a whole number of steps") &&
                                    Catch::Contains("moved to 1.23") && Catch::Contains("2 switches moved"));
  CHECK_THAT(model_summary(moved.members[0]), Catch::Contains("(drive.start = 1.234 moved onto a step)") &&
                                                  Catch::Contains("(drive.end = 5.6789 moved onto a step)"));
  // On a step already (but for round-off): not moved, no warning.
  const Scene on_step = scene_from(chain + "end = 4.57\n");
  CHECK(on_step.warnings.empty());
  CHECK(on_step.members[0].drives.at(0).end_given == 4.57);
  CHECK(on_step.members[0].drives.at(0).end == 457 * 0.01);  // the kernel's t = (step + 1) dt, exactly
  CHECK_THAT(model_summary(on_step.members[0]), Catch::EndsWith("to 4.57"));
  CHECK(std::isnan(on_step.members[0].drives.at(0).start_given));  // a sine's start: no switch
  // Left shorter than a step, the drive would never act.
  CHECK_THROWS_WITH(scene_from(chain + "shape = \"cosine\"\nstart = 1.0\nend = 1.004\n"),
                    Catch::Contains("drive.end") && Catch::Contains("within a step of drive.start"));
}

TEST_CASE("[[drive]] entries: each its own drive, one moving wall per end, one value a key", "[scene][drive][drives]") {
  using Catch::Matchers::Contains;
  const std::string chain =
      "[chain]\ngrains = 20\ngravity = 0.0\npotential = \"fput\"\ntop = \"wall\"\nbottom = \"wall\"\n[chain.fput]\nk1 "
      "= 1.0\n"
      "[integrator]\ndt = 0.01\n[run]\nt_end = 10.0\n";
  const std::string top = "[[drive]]\nwall = \"top\"\namplitude = 0.1\nperiod = 2.0\n";
  const std::string bottom = "[[drive]]\nwall = \"bottom\"\namplitude = 0.05\nperiod = 3.0\nend = 4.0\n";
  const std::string force =
      "[[drive]]\ngrains = [3, 1]\namplitude = 0.2\nperiod = 0.5\nshape = \"cosine\"\nphase = \"absolute\"\n"
      "start = 1.25\nend = 6.0\nramp = 0.1\n";
  const Scene s = scene_from(chain + top + bottom + force);
  REQUIRE(s.members.size() == 1);
  const std::vector<DriveSpec>& d = s.members[0].drives;
  REQUIRE(d.size() == 3);
  CHECK(d[0].kind == DriveKind::TopWall);
  CHECK(d[1].kind == DriveKind::BottomWall);
  CHECK(d[1].end == 4.0);
  CHECK(d[2].kind == DriveKind::Force);
  CHECK(*d[2].grains == std::vector<int>{0, 2});
  CHECK(d[2].cosine);
  CHECK(d[2].absolute_phase);
  CHECK(!d[0].absolute_phase);
  CHECK(d[2].ramp == 0.1);
  // Every drive's switches, each time once, sorted: the floor's end, the cosine's start and end.
  CHECK(drive_switches(s.members[0], 10.0) == std::vector<double>{d[2].start, d[1].end, d[2].end});
  CHECK(d[2].start == Approx(1.25));
  // The model line shows every drive.
  CHECK_THAT(model_summary(s.members[0]), Contains("drive: top wall: 0.1 sin(2 pi t / 2) from t = 0") &&
                                              Contains("drive: bottom wall: 0.05 sin(2 pi t / 3) from t = 0 to 4") &&
                                              Contains("drive: force on grains 1, 3: 0.2 cos") &&
                                              Contains("absolute phase (t from 0) from t = 1.25"));
  // dt = "auto" takes the fastest of them.
  CHECK(s.members[0].drives[2].omega_max > s.members[0].drives[0].omega_max);

  auto refused = [&](const std::string& drives) {
    try {
      (void)scene_from(chain + drives);
    } catch (const SceneError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK_THAT(refused(top + bottom + top), Contains("drive[3].wall = \"top\"") && Contains("drive[1] moves this wall"));
  CHECK_THAT(refused(top + "colour = \"red\"\n"), Contains("drive[1].colour") && Contains("unknown key"));
  CHECK_THAT(refused(top + "phase = \"middle\"\n" + force), Contains("drive[1].phase = \"middle\""));
  CHECK_THAT(refused(top + "[[drive]]\ngrains = [1]\namplitude = [0.1, 0.2]\nperiod = 1.0\n"),
             Contains("drive[2].amplitude") && Contains("a single [drive] table"));
  CHECK_THAT(refused(top + "[[drive]]\ngrains = [1]\namplitude = 0.1\n"),
             Contains("drive[2].period") && Contains("missing"));
  CHECK_THAT(refused(top + "[[drive]]\ngrains = [21]\namplitude = 0.1\nperiod = 1.0\n"),
             Contains("drive[2].grains = 21") && Contains("20 grains"));
  CHECK_THAT(refused(top + "[[drive]]\ngrains = [1]\namplitude = 0.1\nperiod = 1.0\nstart = 2.0\nend = 1.0\n"),
             Contains("drive[2].end = 1") && Contains("after drive[2].start = 2"));
  // A wall whose absolute phase is not at a whole cycle at its start would jump there.
  CHECK_THAT(refused("[[drive]]\nwall = \"top\"\namplitude = 0.1\nperiod = 2.0\nstart = 0.5\nphase = \"absolute\"\n"),
             Contains("drive[1].phase") && Contains("jump"));
  CHECK(
      refused("[[drive]]\nwall = \"top\"\namplitude = 0.1\nperiod = 2.0\nstart = 4.0\nphase = \"absolute\"\n").empty());
  CHECK_THAT(refused("[drive]\ngrains = [1]\namplitude = 0.1\nperiod = 1.0\n" + top), Contains("drive"));
}
