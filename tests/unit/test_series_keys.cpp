// The keys of issue 28's per-grain output: [observe.series], snapshot ranges, snapshot
// accelerations; each bad value refused in one line naming the key and the value.
#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::minimal_scene;
using chainsim::test::scene_error;
using chainsim::test::scene_from;

TEST_CASE("observe.series and the snapshot ranges: bad values are refused by key and value", "[scene][series]") {
  struct Case {
    std::vector<std::string> sets;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"observe.series.grains=[51]"}, "observe.series.grains = [51]: grain 51 is beyond the 50 grains of the chain"},
      {{"observe.series.grains=[0, 3]"}, "observe.series.grains = [0, 3]: 0 is not a grain number"},
      {{"observe.series.grains=[]"}, "observe.series.grains = []: must be a list of grain numbers"},
      {{"observe.series.grains=[2, 5, 2]"}, "observe.series.grains = [2, 5, 2]: grain 2 is listed twice"},
      {{"observe.series.grains={ first = 5, last = 4 }"},
       "observe.series.grains = { first = 5, last = 4 }: an empty range: last must be at least first"},
      {{"observe.series.grains={ first = 0, last = 4 }"}, "observe.series.grains.first = 0: must be a grain number"},
      {{"observe.series.grains={ first = 1, last = 60 }"}, "grain 60 is beyond the 50 grains of the chain"},
      {{"observe.series.grains={ first = 1, end = 4 }"},
       "observe.series.grains.end = 4: unknown key in a grain range (first, last)"},
      {{"observe.series.grains={ first = 1 }"}, "a grain range is { first = a, last = b }"},
      {{"observe.series.grains=[1]", "observe.series.every_steps=0"},
       "observe.series.every_steps = 0: must be a whole number of steps >= 1"},
      {{"observe.series.grains=[1]", "observe.series.every_steps=-3"}, "observe.series.every_steps = -3"},
      {{"observe.series.grains=[1]", "observe.series.every_steps=2.5"}, "observe.series.every_steps = 2.5"},
      {{"observe.series.every_steps=2"}, "observe.series.grains: missing"},
      {{"observe.series.grains=[1]", "observe.series.grain=[1]"},
       "observe.series.grain: unknown key in [observe.series]"},
      {{"observe.series=3"}, "observe.series = 3: must be a table"},
      {{"observe.series.grains={ first = 1, last = 50 }", "observe.series.every_steps=1", "run.t_end=2500",
        "run.sample_every=1"},
       "observe.series.every_steps = 1: 1.25e+08 values per quantity"},
      {{"observe.snapshots={ every = 0 }"}, "observe.snapshots.every = 0: must be > 0 and at most run.t_end = 0.01"},
      {{"observe.snapshots={ every = -0.1 }"}, "observe.snapshots.every = -0.1: must be > 0"},
      {{"observe.snapshots={ every = 1.0 }"}, "observe.snapshots.every = 1.0: must be > 0 and at most run.t_end"},
      {{"observe.snapshots={ every = 1e-9 }"}, "observe.snapshots.every = 1e-9: more than 1e6 snapshots"},
      {{"observe.snapshots={ linear = [0.0, 0.01], count = 0 }"},
       "observe.snapshots.count = 0: must be a whole number from 1 to 1e6"},
      {{"observe.snapshots={ linear = [0.0, 0.01], count = 2.5 }"}, "observe.snapshots.count = 2.5"},
      {{"observe.snapshots={ linear = [0.005, 0.001], count = 3 }"},
       "observe.snapshots.linear = [0.005, 0.001]: the end points must be finite times with 0 <= a <= b"},
      {{"observe.snapshots={ linear = [0.001], count = 3 }"},
       "observe.snapshots.linear = [0.001]: a range needs two end points"},
      {{"observe.snapshots={ linear = [0.0, 0.01] }"},
       "observe.snapshots = { linear = [0.0, 0.01] }: a range of times"},
      {{"observe.snapshots={ every = 0.001, count = 3 }"}, "a range of times is { every = dt } or { linear"},
      {{"observe.snapshots={ every = 0.001, start = 0.0 }"},
       "observe.snapshots.start = 0.0: unknown key in a range of times (every; linear, count)"},
      {{"observe.snapshots={ log = [0.001, 0.01], count = 3 }"}, "observe.snapshots.log"},
      {{"observe.snapshots=0.5"}, "observe.snapshots = 0.5: must be a list of times, { every = dt } or { linear"},
      {{"observe.snapshot_acceleration=1"}, "observe.snapshot_acceleration = 1: must be true or false"},
  };
  for (const Case& c : cases) {
    std::string sets;
    for (const auto& s : c.sets) sets += s + "  ";
    INFO(sets);
    const std::string e = scene_error(c.sets);
    CHECK_THAT(e, Catch::Matchers::Contains(c.expect));
    CHECK(e.find('\n') == std::string::npos);
  }
}

TEST_CASE("without the new keys nothing is asked: no series, no accelerations", "[scene][series]") {
  const Scene s = scene_from(minimal_scene);
  CHECK_FALSE(s.observe.series.any());
  CHECK(s.observe.series.every_steps == 0);
  CHECK_FALSE(s.observe.snapshot_acceleration);
}

TEST_CASE("a bad series key stops chainsim run with exit 2 and one line", "[cli][series]") {
  chainsim::test::TempDir dir("series-cli");
  const std::string scene = dir.file("s.toml");
  { std::ofstream(scene) << minimal_scene; }
  const auto o = chainsim::test::run_cli("run " + scene + " -o " + dir.file("o.h5") +
                                         " --set 'observe.series.grains={ first = 1, last = 80 }'");
  CHECK(o.status == 2);
  REQUIRE(o.err_lines().size() == 1);
  CHECK_THAT(o.err_lines()[0], Catch::Matchers::Contains("observe.series.grains = { first = 1, last = 80 }: grain 80"));
  CHECK_FALSE(std::filesystem::exists(dir.file("o.h5")));
}
