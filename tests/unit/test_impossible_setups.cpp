// Set-ups that cannot run as given are refused before the run, exit 2, with one line naming the key
// that makes them so: a striker where the top is not free or too small for grain 1, tradeoff depths
// beyond the chain or the pulse, a grain given twice, a drive that never acts, and quantities beyond
// the precision (named by the key they come from, not by a fixed one). Run as a user runs chainsim
// (CHAINSIM_TEST_BINARY selects another build), and through the parser where it computes a bound.
#include <sys/mount.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "helpers.hpp"
#include "io/hdf5_file.hpp"

using namespace chainsim;
using Catch::Matchers::Contains;
using chainsim::test::Outcome;
namespace fs = std::filesystem;

namespace {

// A horizontal Hertz chain struck at grain 1: 20 grains, 100 steps.
const char* struck = R"(
[chain]
grains = 20
gravity = 0.0
[striker]
velocity = 1.0
[integrator]
dt = 1e-3
[run]
t_end = 0.1
[observe]
energy = true
)";

// The vertical chain of the paper, kicked: 20 grains, 100 steps.
const char* kicked = R"(
[chain]
grains = 20
[kick]
v_i = 1.0
[integrator]
dt = 1e-3
[run]
t_end = 0.1
)";

std::string quoted_sets(const std::vector<std::string>& sets) {
  std::string out;
  for (const std::string& s : sets) out += " --set '" + s + "'";
  return out;
}

// `chainsim run` on the scene with its --set values, into a fresh folder.
struct CliRun {
  test::TempDir dir{"impossible"};
  Outcome outcome;
  CliRun(const std::string& scene, const std::vector<std::string>& sets) {
    std::ofstream(dir.file("scene.toml")) << scene;
    outcome = test::run_cli("run " + dir.file("scene.toml") + " -q -o " + dir.file("out.h5") + quoted_sets(sets));
  }
  std::string output() const { return dir.file("out.h5"); }
};

// Refused before the run: exit 2, one line holding each of `texts`, no output file.
void check_refused(const std::string& scene, const std::vector<std::string>& sets,
                   const std::vector<std::string>& texts) {
  const CliRun run(scene, sets);
  INFO("--set" << quoted_sets(sets) << "\nstderr: " << run.outcome.err);
  CHECK(run.outcome.status == 2);
  CHECK(test::lines(run.outcome.err) == 1);
  for (const std::string& t : texts) CHECK_THAT(run.outcome.err, Contains(t));
  CHECK_FALSE(fs::exists(run.output()));
}

// The parser's message for a scene it refuses ("" if it accepts it).
std::string parse_error(const std::string& scene, const std::vector<std::string>& sets) {
  try {
    test::scene_from(scene, sets);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("a striker needs a free top: it would pass through a top wall, and a ring has no top", "[impossible]") {
  check_refused(struck, {"chain.top=\"wall\""}, {"chain.top = \"wall\"", "[striker]", "chain.top = \"free\""});
  check_refused(struck, {"chain.top=\"periodic\"", "chain.bottom=\"periodic\""},
                {"chain.top = \"periodic\"", "[striker]", "chain.top = \"free\""});
  const CliRun free(struck, {});  // the same striker onto a free top runs
  INFO(free.outcome.err);
  CHECK(free.outcome.status == 0);
}

TEST_CASE("a striker too small for grain 1 is refused with the radius it would need, and a huge one is a plane",
          "[impossible]") {
  check_refused(struck, {"striker.radius=1e-300"},
                {"striker.radius = 1e-300", "sink into grain 1", "striker.radius >= "});
  // The bound the message gives holds, a radius 1% below it does not.
  const std::string why = parse_error(struck, {"striker.radius=1e-300"});
  const std::size_t at = why.find(">= ");
  REQUIRE(at != std::string::npos);
  const double bound = std::stod(why.substr(at + 3));
  INFO(why);
  CHECK(bound > 1e-300);
  CHECK(bound < 1.0);  // a grain of radius 50 at v = 1 overlaps ~0.02 with an equal striker
  CHECK(parse_error(struck, {"striker.radius=" + test::number(bound)}).empty());
  CHECK_THAT(parse_error(struck, {"striker.radius=" + test::number(bound / 1.01)}), Contains("striker.radius"));
  // Too fast for grain 1 whatever its radius: the velocity is named.
  check_refused(struck, {"striker.velocity=1e6"}, {"striker.velocity = 1e6", "whatever striker.radius"});
  // A radius of 1e307 meets grain 1 as a plane (R* -> 50): a finite contact, the run ends ok.
  const CliRun plane(struck, {"striker.radius=1e307"});
  INFO(plane.outcome.err);
  REQUIRE(plane.outcome.status == 0);
  const RunResults r = read_results(plane.output());
  CHECK(r.status_code[0] == int(Status::Ok));
  CHECK(std::isfinite(test::worst_balance(r)));
  CHECK(test::worst_balance(r) < 1e-3);
}

TEST_CASE("a grain given twice in an initial list is refused, naming the grain", "[impossible]") {
  check_refused(kicked, {"initial.velocity={ grains = [1, 3, 1], values = [0.1, 0.2, 0.3] }"},
                {"initial.velocity.grains = [1, 3, 1]", "grain 1 is given twice", "0.1 and 0.3"});
  check_refused(kicked, {"initial.displacement={ grains = [4, 4], values = [0.01, 0.01] }"},
                {"initial.displacement.grains = [4, 4]", "grain 4 is given twice"});
  CHECK(parse_error(kicked, {"initial.velocity={ grains = [1, 3], values = [0.1, 0.2] }"}).empty());
}

TEST_CASE("a drive that starts at or after run.t_end is refused, and in a sweep its idle members are named once",
          "[impossible]") {
  const std::vector<std::string> drive = {"drive.grains=[1]", "drive.amplitude=0.1", "drive.period=0.05"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.begin(), drive.begin(), drive.end());
    return extra;
  };
  check_refused(kicked, with({"drive.start=0.5"}), {"drive.start = 0.5", "run.t_end = 0.1", "never act"});
  check_refused(kicked, with({"drive.start=0.1"}), {"drive.start = 0.1", "run.t_end = 0.1"});
  check_refused(kicked, with({"drive.start=[0.2, 0.3]"}), {"drive.start = 0.2", "run.t_end = 0.1", "any member"});
  // Some members driven, some not: accepted, with one line naming the idle ones.
  const CliRun sweep(kicked, with({"drive.start=[0.0, 0.05, 0.5]"}));
  INFO(sweep.outcome.err);
  CHECK(sweep.outcome.status == 0);
  CHECK_THAT(sweep.outcome.err, Contains("drive.start: 1 of 3 driven members") && Contains("member 2"));
  CHECK(test::lines(sweep.outcome.err) == 1);
}

TEST_CASE("a quantity beyond the precision names the key it comes from, and a missing key says so", "[impossible]") {
  // Each was blamed on "chain.eta = 14142.5" (or another fixed key), or on "= nan".
  check_refused(kicked, {"initial.velocity={ grains = [1], values = [1e160] }"},
                {"initial.velocity = { grains = [1], values = [1e160] }", "beyond a double"});
  check_refused(kicked, {"chain.gravity=0", "chain.potential=\"toda\"", "chain.toda={ a = 1.0, b = 1e300 }"},
                {"chain.toda.b = 1e300", "beyond a double"});
  check_refused(kicked, {"chain.material={ radius = 50.0, young = 1e3 }"}, {"chain.material.poisson: missing"});
  check_refused(kicked, {"chain.material={ young = 1e3, poisson = 0.3 }"}, {"chain.material.radius: missing"});
  check_refused(kicked, {"chain.grains=2000", "chain.diameter=1e306"}, {"chain.diameter = 1e306", "beyond a double"});
  check_refused(kicked, {"chain.mass=1e-10", "damping.onsite=1e308"}, {"damping.onsite = 1e308", "beyond a double"});
  check_refused(kicked, {"drive.grains=[1]", "drive.amplitude=1", "drive.period=1e-308"},
                {"drive.period = 1e-308", "beyond a double"});
  // In float: a striker's radius (was blamed on striker.velocity) and a grain's initial velocity.
  check_refused(struck, {"integrator.precision=\"float\"", "striker.radius=1e39"},
                {"striker.radius = 1e39", "beyond a float"});
  check_refused(kicked, {"integrator.precision=\"float\"", "initial.velocity={ grains = [2], values = [1e39] }"},
                {"initial.velocity = { grains = [2], values = [1e39] }", "beyond a float"});
}

// ---- tradeoff ----

namespace {

// A chain deep enough for the depths tradeoff scores (100, 500, 1000), long enough for the strong
// kick's leading peak to pass grain 1000, one factor and one repeat: a few seconds.
const char* deep = R"(
[chain]
grains = 1000
[kick]
v_i = 6.0
[integrator]
dt = 2e-3
[run]
t_end = 14.0
sample_every = 0.1
)";

Outcome tradeoff(const test::TempDir& dir, const std::string& scene, const std::string& args) {
  std::ofstream(dir.file("scene.toml")) << scene;
  return test::run_cli("tradeoff " + dir.file("scene.toml") + " --factors 1 --repeat 1 " + args);
}

// A small file system the test can fill: a tmpfs where it may mount one (root), else none.
struct SmallDisk {
  test::TempDir dir{"impossible-disk"};
  bool mounted = false;
  explicit SmallDisk(const std::string& size) {
    mounted = ::mount("tmpfs", dir.path.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted) ::umount2(dir.path.c_str(), MNT_DETACH);
  }
};

}  // namespace

TEST_CASE("tradeoff scores only depths in the chain that the reference's pulse reached", "[impossible][cli]") {
  const test::TempDir dir("impossible-tradeoff");
  // Exit 2, the last line the error (a refusal after the reference follows tradeoff's start line).
  auto refused = [](const Outcome& o, const std::vector<std::string>& texts) {
    INFO(o.err);
    CHECK(o.status == 2);
    const std::vector<std::string> lines = o.err_lines();
    REQUIRE_FALSE(lines.empty());
    CHECK_THAT(lines.back(), Contains("error: "));
    for (const std::string& t : texts) CHECK_THAT(lines.back(), Contains(t));
  };
  // A 50-grain chain has no grain 100, 500 or 1000: it reported 0 error there and recommended a row.
  refused(tradeoff(dir, deep, "--set chain.grains=50"), {"chain.grains = 50", "100, 500, 1000"});
  // The pulse has not reached grain 1000 by t_end: nothing to score it against there.
  refused(tradeoff(dir, deep, "--set run.t_end=1.0"), {"run.t_end = 1", "does not reach grain"});
}

TEST_CASE("tradeoff --json is written whole or not at all: a full disk is an error", "[impossible][cli]") {
  const test::TempDir dir("impossible-json");
  const Outcome fine = tradeoff(dir, deep, "--json " + dir.file("t.json"));
  INFO(fine.err);
  REQUIRE(fine.status == 0);
  const std::string json = test::slurp(dir.file("t.json"));
  CHECK_THAT(json, Contains("\"recommendation\""));
  CHECK(json.size() > 1000);
  CHECK(json.back() == '\n');

  SmallDisk disk("4k");  // one page, filled before the run
  if (!disk.mounted) {
    WARN("cannot mount a tmpfs here (not root?): the full-disk case is skipped");
    return;
  }
  {
    std::ofstream fill(disk.dir.file("fill"), std::ios::binary);
    fill << std::string(4096, 'x');
  }
  const std::string out = disk.dir.file("t.json");
  const Outcome full = tradeoff(dir, deep, "--json " + out);
  INFO(full.err);
  CHECK(full.status == 1);
  CHECK_THAT(full.err, Contains(out) && Contains("No space left on device"));
  CHECK_FALSE(fs::exists(out));  // no empty or partial file left
}
