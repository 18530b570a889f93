// Scene files: parsing, sweeps, and every kind of bad input the CLI must refuse cleanly.

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::scene_from;
namespace fs = std::filesystem;

namespace {

const char* minimal = R"(
[chain]
grains = 50
[kick]
v_i = 1.0
[integrator]
dt = 1e-3
[run]
t_end = 0.01
)";

struct Outcome {
  int status;
  std::string stderr_text;
};

fs::path scratch_dir() {
  const fs::path d = fs::temp_directory_path() / ("chainsim-test-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

Outcome run_cli(const std::string& args) {
  const fs::path err = scratch_dir() / "stderr.txt";
  const int status = chainsim::test::chainsim_exit(args, "> /dev/null 2> " + err.string());
  std::ifstream in(err);
  std::stringstream text;
  text << in.rdbuf();
  return {status, text.str()};
}

}  // namespace

TEST_CASE("a scene expands its sweeps as a Cartesian product, last key fastest", "[scene]") {
  const Scene s = scene_from(minimal, {"kick.v_i={ log = [1e-3, 10.0], count = 5 }", "chain.p=[1.5, 2.0]",
                                       "integrator.method=[\"gear4\", \"verlet\"]"});
  REQUIRE(s.members.size() == 20);
  CHECK(s.swept == std::vector<std::string>{"chain.p", "kick.v_i", "integrator.method"});
  CHECK(s.members[0].p == 1.5);
  CHECK(s.members[0].v_i == 1e-3);
  CHECK(s.members[0].method == "gear4");
  CHECK(s.members[1].method == "verlet");
  CHECK(s.members[2].v_i == Approx(1e-2).epsilon(1e-12));
  CHECK(s.members[9].v_i == 10.0);
  CHECK(s.members[10].p == 2.0);
  // b = 5657 by default: eta = (p + 1) b, 5b/2 for Hertz (paper Eq. 2).
  CHECK(s.members[0].eta == 2.5 * 5657.0);
  CHECK(s.members[10].eta == 3.0 * 5657.0);
  const Scene lin = scene_from(minimal, {"kick.v_i={ linear = [0.0, 1.0], count = 3 }"});
  CHECK(lin.members[1].v_i == 0.5);
}

TEST_CASE("stiffness from b, eta, or the material (paper Eq. 2-3)", "[scene]") {
  CHECK(scene_from(minimal, {"chain.eta=100.0"}).members[0].eta == 100.0);
  CHECK(scene_from(minimal, {"chain.b=10.0", "chain.p=2.0"}).members[0].eta == 30.0);
  // Equal spheres: D = (3/2)(1 - s^2)/E, b = 2/(5D) sqrt(R/2).
  const Scene m = scene_from(minimal, {"chain.material={ radius = 50.0, young = 1e3, poisson = 0.3 }"});
  const double D = 1.5 * (1 - 0.09) / 1e3;
  CHECK(m.members[0].eta == Approx(2.5 * 2.0 / (5 * D) * std::sqrt(25.0)).epsilon(1e-14));
}

TEST_CASE("sample times include snapshots and t_end, each once", "[scene]") {
  const Scene s = scene_from(minimal, {"run.t_end=1.0", "run.sample_every=0.25", "observe.snapshots=[0.1, 0.5]"});
  CHECK(sample_times(s) == std::vector<double>{0.1, 0.25, 0.5, 0.75, 1.0});
  const Scene shorter = scene_from(minimal, {"run.t_end=1.0", "observe.snapshots=[0.5, 3.0]"});
  CHECK(shorter.observe.snapshots == std::vector<double>{0.5});
  CHECK(shorter.warnings.size() == 1);
}

TEST_CASE("bad scenes and command lines: exit 2, one line naming the problem, no output", "[scene][cli]") {
  struct Case {
    std::string what, scene_extra, args, expect;
  };
  const std::vector<Case> cases = {
      {"malformed TOML", "[chain\ngrains = 3\n", "", "not valid TOML"},
      {"not UTF-8", "'i*L\xff" "2.' = 1\n", "", "not valid UTF-8 (byte"},
      {"unknown key", "", "--set chain.grain=10", "chain.grain: unknown key"},
      {"unknown section", "[solver]\nx = 1\n", "", "solver: unknown section"},
      {"p = 0", "", "--set chain.p=0", "chain.p = 0: must be a finite number > 0"},
      {"p < 0", "", "--set chain.p=-1.5", "chain.p = -1.5"},
      {"p huge", "", "--set chain.p=50", "chain.p = 50"},
      {"N = 1", "", "--set chain.grains=1", "chain.grains = 1: a chain needs at least 2 grains"},
      {"N fractional", "", "--set chain.grains=10.5", "chain.grains = 10.5"},
      {"N not a number", "", "--set chain.grains='\"many\"'", "chain.grains = \"many\": must be a number"},
      {"dt = 0", "", "--set integrator.dt=0", "integrator.dt = 0"},
      {"dt < 0", "", "--set integrator.dt=-1e-3", "integrator.dt = -0.001"},
      {"dt >= t_end", "", "--set integrator.dt=0.5", "integrator.dt = 0.5: must be smaller than run.t_end"},
      {"t_end = 0", "", "--set run.t_end=0", "run.t_end = 0"},
      {"negative mass", "", "--set chain.mass=-1", "chain.mass = -1"},
      {"zero diameter", "", "--set chain.diameter=0", "chain.diameter = 0"},
      {"negative gravity", "", "--set chain.gravity=-1", "chain.gravity = -1"},
      {"negative kick", "", "--set kick.v_i=-2", "kick.v_i = -2"},
      {"kick of wrong type", "", "--set kick.v_i=true", "kick.v_i = true: must be a number, not a boolean"},
      {"unknown method", "", "--set integrator.method=rk4", "integrator.method = \"rk4\": unknown method"},
      {"unknown precision", "", "--set integrator.precision=half", "integrator.precision = \"half\""},
      {"unknown team scratch", "", "--set run.team_scratch=always", "run.team_scratch = \"always\": must be \"auto\", \"on\" or \"off\""},
      {"b and eta", "", "--set chain.b=1.0 --set chain.eta=2.0", "give only one of b, eta"},
      {"log range through 0", "", "--set 'kick.v_i={ log = [0.0, 1.0], count = 3 }'", "log range needs positive"},
      {"range of count 0", "", "--set 'kick.v_i={ linear = [0.0, 1.0], count = 0 }'", "count must be an integer"},
      {"empty sweep", "", "--set kick.v_i=[]", "kick.v_i = []: an empty list sweeps nothing"},
      {"sweep too big", "", "--set 'kick.v_i={ linear = [0.0, 1.0], count = 200001 }'", "run.max_members = 100000"},
      {"sample_every = 0", "", "--set run.sample_every=0", "run.sample_every = 0"},
      {"snapshots not a list", "", "--set observe.snapshots=5.0", "observe.snapshots = 5: must be a list"},
      {"negative snapshot", "", "--set observe.snapshots=[-1.0]", "observe.snapshots = [-1]"},
      {"threshold out of range", "", "--set observe.peak_threshold=2.0", "observe.peak_threshold = 2"},
      {"observer not a boolean", "", "--set observe.energy=1", "observe.energy = 1: must be true or false"},
      {"material with p != 1.5", "", "--set 'chain.material={ radius = 1.0, young = 1.0, poisson = 0.3 }' --set chain.p=2.0", "chain.p = 1.5"},
      {"--set without =", "", "--set kick.v_i", "--set = \"kick.v_i\": expected key=value"},
      {"missing kick", "", "--set kick={}", "kick.v_i: missing"},
      {"unwritable output", "", "-o /proc/no/such/dir/x.h5", "output.path = \"/proc/no/such/dir/x.h5\": cannot write"},
      {"unknown flag", "", "--frobnicate", "frobnicate"},
  };
  const fs::path dir = scratch_dir();
  for (const Case& c : cases) {
    INFO(c.what);
    const fs::path scene = dir / "scene.toml", out = dir / "out.h5";
    fs::remove(out);
    std::ofstream(scene) << minimal << c.scene_extra;
    const bool own_output = c.args.find("-o ") != std::string::npos;
    const Outcome o = run_cli("run " + scene.string() + " " + c.args + (own_output ? "" : " -o " + out.string()));
    CHECK(o.status == 2);
    CHECK(std::count(o.stderr_text.begin(), o.stderr_text.end(), '\n') == 1);
    CHECK_THAT(o.stderr_text, Catch::Matchers::Contains(c.expect));
    CHECK(!fs::exists(out));
    CHECK(!fs::exists(out.string() + ".partial"));
  }
  // A missing scene file, and an existing output without --overwrite (left untouched).
  const Outcome missing = run_cli("run " + (dir / "nope.toml").string());
  CHECK(missing.status == 2);
  CHECK_THAT(missing.stderr_text, Catch::Matchers::Contains("nope.toml: cannot open scene file"));
  std::ofstream(dir / "scene.toml") << minimal;
  std::ofstream(dir / "taken.h5") << "keep me";
  const Outcome taken = run_cli("run " + (dir / "scene.toml").string() + " -q -o " + (dir / "taken.h5").string());
  CHECK(taken.status == 2);
  CHECK_THAT(taken.stderr_text, Catch::Matchers::Contains("file exists (pass --overwrite"));
  std::ifstream kept(dir / "taken.h5");
  std::string content;
  std::getline(kept, content);
  CHECK(content == "keep me");
  fs::remove_all(dir);
}
