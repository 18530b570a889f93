// Scene files: parsing, sweeps, and every kind of bad input the CLI must refuse cleanly.

#include <catch2/catch.hpp>
#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <sstream>

#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::Outcome;
using chainsim::test::run_cli;
using chainsim::test::scene_from;
namespace fs = std::filesystem;

namespace {

const char* minimal = chainsim::test::minimal_scene;

fs::path scratch_dir() {
  const fs::path d = fs::temp_directory_path() / ("chainsim-test-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST_CASE("a scene expands its sweeps as a Cartesian product, last key fastest", "[scene]") {
  const Scene s = scene_from(minimal, {"kick.v_i={ log = [1e-3, 10.0], count = 5 }", "chain.p=[1.5, 2.0]",
                                       "integrator.method=[\"gear4\", \"verlet\"]"});
  REQUIRE(s.members.size() == 20);
  CHECK(s.swept == std::vector<std::string>{"chain.p", "kick.v_i", "integrator.method"});
  CHECK(s.members[0].p == 1.5);
  CHECK(s.members[0].v_i == 1e-3);
  CHECK(s.members[0].method == Method::Gear4);
  CHECK(s.members[1].method == Method::Verlet);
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
      {"not UTF-8",
       "'i*L\xff"
       "2.' = 1\n",
       "", "not valid UTF-8 (byte"},
      {"unknown key", "", "--set chain.grain=10", "chain.grain: unknown key"},
      {"unknown section", "[solver]\nx = 1\n", "", "solver: unknown section"},
      {"p = 0", "", "--set chain.p=0", "chain.p = 0: must be a finite number > 0"},
      {"p < 0", "", "--set chain.p=-1.5", "chain.p = -1.5"},
      {"p huge", "", "--set chain.p=50", "chain.p = 50"},
      {"N = 1", "", "--set chain.grains=1", "chain.grains = 1: a chain needs at least 2 grains"},
      {"N fractional", "", "--set chain.grains=10.5", "chain.grains = 10.5"},
      {"N not a number", "", "--set chain.grains='\"many\"'", "chain.grains = \"many\": must be a number"},
      {"dt = 0", "", "--set integrator.dt=0", "integrator.dt = 0"},
      {"dt < 0", "", "--set integrator.dt=-1e-3", "integrator.dt = -1e-3"},
      {"dt >= t_end", "", "--set integrator.dt=0.5", "integrator.dt = 0.5: must be smaller than run.t_end"},
      {"t_end = 0", "", "--set run.t_end=0", "run.t_end = 0"},
      {"negative mass", "", "--set chain.mass=-1", "chain.mass = -1"},
      {"zero diameter", "", "--set chain.diameter=0", "chain.diameter = 0"},
      {"negative gravity", "", "--set chain.gravity=-1", "chain.gravity = -1"},
      {"negative kick", "", "--set kick.v_i=-2", "kick.v_i = -2"},
      {"kick of wrong type", "", "--set kick.v_i=true", "kick.v_i = true: must be a number, not a boolean"},
      {"unknown method", "", "--set integrator.method=rk4", "integrator.method = \"rk4\": unknown method"},
      {"unknown precision", "", "--set integrator.precision=half", "integrator.precision = \"half\""},
      {"unknown team scratch", "", "--set run.team_scratch=always",
       "run.team_scratch = \"always\": must be \"auto\", \"on\" or \"off\""},
      {"b and eta", "", "--set chain.b=1.0 --set chain.eta=2.0", "give only one of b, eta"},
      {"log range through 0", "", "--set 'kick.v_i={ log = [0.0, 1.0], count = 3 }'", "log range needs positive"},
      {"range of count 0", "", "--set 'kick.v_i={ linear = [0.0, 1.0], count = 0 }'", "count must be an integer"},
      {"empty sweep", "", "--set kick.v_i=[]", "kick.v_i = []: an empty list sweeps nothing"},
      {"sweep too big", "", "--set 'kick.v_i={ linear = [0.0, 1.0], count = 200001 }'", "run.max_members = 100000"},
      {"sample_every = 0", "", "--set run.sample_every=0", "run.sample_every = 0"},
      {"snapshots not a list", "", "--set observe.snapshots=5.0", "observe.snapshots = 5.0: must be a list"},
      {"negative snapshot", "", "--set observe.snapshots=[-1.0]", "observe.snapshots = [-1.0]"},
      {"threshold out of range", "", "--set observe.peak_threshold=2.0", "observe.peak_threshold = 2.0"},
      {"observer not a boolean", "", "--set observe.energy=1", "observe.energy = 1: must be true or false"},
      {"material with p != 1.5", "",
       "--set 'chain.material={ radius = 1.0, young = 1.0, poisson = 0.3 }' --set chain.p=2.0", "chain.p = 1.5"},
      {"--set without =", "", "--set kick.v_i", "--set = \"kick.v_i\": expected key=value"},
      {"missing kick", "", "--set kick={}", "kick.v_i: missing"},
      {"kick and striker", "[striker]\nvelocity = 1.0\n", "", "striker: give [kick] or [striker], not both"},
      {"taper ratio 0", "[chain.profile]\nradius = { taper = 0.0 }\n", "", "chain.profile.radius.taper = 0.0"},
      {"ring with a floor", "", "--set chain.top=periodic --set chain.bottom=periodic", "a ring has no floor"},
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
    CHECK(std::count(o.err.begin(), o.err.end(), '\n') == 1);
    CHECK_THAT(o.err, Catch::Matchers::Contains(c.expect));
    CHECK(!fs::exists(out));
    CHECK(!fs::exists(out.string() + ".partial"));
  }
  // A missing scene file, and an existing output without --overwrite (left untouched).
  const Outcome missing = run_cli("run " + (dir / "nope.toml").string());
  CHECK(missing.status == 2);
  CHECK_THAT(missing.err, Catch::Matchers::Contains("nope.toml: cannot open scene file"));
  std::ofstream(dir / "scene.toml") << minimal;
  std::ofstream(dir / "taken.h5") << "keep me";
  const Outcome taken = run_cli("run " + (dir / "scene.toml").string() + " -q -o " + (dir / "taken.h5").string());
  CHECK(taken.status == 2);
  CHECK_THAT(taken.err, Catch::Matchers::Contains("file exists (pass --overwrite"));
  std::ifstream kept(dir / "taken.h5");
  std::string content;
  std::getline(kept, content);
  CHECK(content == "keep me");
  fs::remove_all(dir);
}

// ---- Issue 16, item 9-15: hostile scenes. Each must end in one SceneError line (or parse), fast.

namespace {

// The SceneError's text, or "" when the scene parses.
std::string scene_error(const std::string& toml, const std::vector<std::string>& sets = {}) {
  try {
    (void)parse_scene(toml, "test-scene", sets, scene_file_readers());
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

// The error must be one line (no control character at all) and name what the user wrote.
void check_error(const std::string& what, const std::string& toml, const std::vector<std::string>& sets,
                 const std::vector<std::string>& expect) {
  INFO(what);
  const std::string e = scene_error(toml, sets);
  INFO(e.substr(0, 300));
  REQUIRE(!e.empty());
  CHECK(std::none_of(e.begin(), e.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7F; }));
  for (const auto& s : expect) CHECK_THAT(e, Catch::Matchers::Contains(s));
}

template <class F>
double seconds(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string repeat(const std::string& s, std::size_t n) {
  std::string out;
  out.reserve(s.size() * n);
  for (std::size_t i = 0; i < n; ++i) out += s;
  return out;
}

}  // namespace

// Linear time without a wall-clock bound: the parse of 10x the text may take at most 30x the
// time of the smaller one, both measured in this run, the best of five each so that a busy
// machine does not decide (measured 6x to 22x with the best of three on 2 loaded cores: caches and
// allocation; quadratic parsing, as toml11's, takes 100x). Refusals by depth or size do no work
// that grows with the text: they are checked by their messages.
template <class Make, class F>
void check_linear(const char* what, Make&& make, std::size_t n, F&& parse) {
  const std::string small = make(n), large = make(10 * n);
  double t_small = 1e300, t_large = 1e300;
  for (int k = 0; k < 5; ++k) {
    t_small = std::min(t_small, seconds([&] { parse(small); }));
    t_large = std::min(t_large, seconds([&] { parse(large); }));
  }
  INFO(what << ": " << small.size() << " bytes in " << t_small << " s, " << large.size() << " in " << t_large << " s");
  CHECK(t_large < 30 * t_small);
}

TEST_CASE("deep nesting is refused, not a stack overflow (toml11 crashed at depth 10000)", "[scene][hostile]") {
  const std::string deep = repeat("[", 10000) + repeat("]", 10000);
  check_error("depth 10000 list", std::string(minimal) + "[observe]\nsnapshots = " + deep + "\n", {},
              {"observe.snapshots = [[[[", "nested value depth"});
  check_error("depth 10000 via --set", minimal, {"kick.v_i=" + deep}, {"kick.v_i = [[[[", "--set"});
  const std::string tables = "x = " + repeat("{a=", 10000) + "1" + repeat("}", 10000) + "\n";
  check_error("depth 10000 inline tables", tables + minimal, {}, {"nested value depth"});
  // Dotted keys and headers nest tables without toml++'s value limit: 1e5 levels parse (on the
  // parser's big stack) and are refused as unknown keys, in linear time.
  const auto dotted = [](std::size_t n) { return std::string(minimal) + "[observe]\n" + repeat("x.", n) + "x = 1\n"; };
  check_error("1e5-deep dotted key", dotted(100000), {}, {"observe.x: unknown key"});
  check_linear("dotted key", dotted, 10000, [](const std::string& t) { CHECK_FALSE(scene_error(t, {}).empty()); });
  const auto header = [](std::size_t n) { return std::string(minimal) + "[observe." + repeat("x.", n) + "x]\n"; };
  check_error("1e5-deep header", header(100000), {}, {"observe.x: unknown key"});
  check_linear("header", header, 10000, [](const std::string& t) { CHECK_FALSE(scene_error(t, {}).empty()); });
}

TEST_CASE("long scenes: capped at 1 MiB, and parsed in linear time below it (toml11 was quadratic)",
          "[scene][hostile]") {
  // 2 MB on one line (toml11: > 200 s) and 1e6 dotted keys (> 120 s): refused by size, unparsed.
  const std::string list2mb =
      std::string(minimal) + "[observe]\nsnapshots = [" + repeat("0.001, ", 300000) + "0.001]\n";
  REQUIRE(list2mb.size() > 2000000);
  check_error("2 MB list", list2mb, {}, {"test-scene: ", "bytes; a scene is at most 1 MiB"});
  std::string keys = std::string(minimal) + "[observe]\n";
  for (int i = 0; i < 1000000; ++i) keys += "x.k" + std::to_string(i) + " = 1\n";
  check_error("1e6 dotted keys", keys, {}, {"at most 1 MiB"});
  check_error("2 MB --set", minimal, {"observe.snapshots=[" + repeat("0.001, ", 300000) + "0.001]"},
              {"with its --set values", "at most 1 MiB"});
  // Just below the cap: a 0.9 MB one-line list parses (and is a valid list of snapshots) ...
  const auto list = [](std::size_t n) {
    return std::string(minimal) + "[observe]\nsnapshots = [" + repeat("0.001, ", n) + "0.001]\n";
  };
  REQUIRE(list(140000).size() < (1u << 20));
  CHECK(scene_from(list(140000)).observe.snapshots.size() == 140001);
  check_linear("one-line list", list, 14000,
               [](const std::string& t) { CHECK(scene_from(t).observe.snapshots.size() > 1); });
  // ... and so do 60000 dotted keys (0.8 MB), refused by name.
  const auto some = [](std::size_t n) {
    std::string s = std::string(minimal) + "[observe]\n";
    for (std::size_t i = 0; i < n; ++i) s += "x.k" + std::to_string(i) + " = 1\n";
    return s;
  };
  REQUIRE(some(60000).size() < (1u << 20));
  check_error("6e4 dotted keys", some(60000), {}, {"observe.x: unknown key in [observe]"});
  check_linear("dotted keys", some, 6000, [](const std::string& t) { CHECK_FALSE(scene_error(t, {}).empty()); });
}

TEST_CASE("UTF-8: every ill-formed class is refused wherever it stands (toml11 over-read in literal strings)",
          "[scene][hostile]") {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"overlong 2-byte", "\xC0\xAF"},        {"overlong 2-byte C1", "\xC1\xBF"},
      {"overlong 3-byte", "\xE0\x80\xAF"},    {"overlong 3-byte E0 9F", "\xE0\x9F\xBF"},
      {"overlong 4-byte", "\xF0\x80\x80\xAF"}, {"overlong 4-byte F0 8F", "\xF0\x8F\xBF\xBF"},
      {"surrogate D800", "\xED\xA0\x80"},     {"surrogate DFFF", "\xED\xBF\xBF"},
      {"U+110000", "\xF4\x90\x80\x80"},       {"F5 lead", "\xF5\x80\x80\x80"},
      {"FF", "\xFF"},                         {"lone continuation", "\x80"},
      {"truncated 2-byte", "\xC3"},           {"truncated 3-byte", "\xE2\x82"},
      {"truncated 4-byte", "\xF0\x9F\x98"},
  };
  for (const auto& [what, bytes] : bad) {
    const std::vector<std::pair<std::string, std::string>> places = {
        {"literal string", "[output]\npath = 'a" + bytes + "b'\n"},
        {"basic string", "[output]\npath = \"a" + bytes + "b\"\n"},
        {"multi-line literal", "[output]\npath = '''a" + bytes + "b'''\n"},
        {"comment", "# a" + bytes + "b\n"},
        {"bare key position", "[output]\n" + bytes + " = 1\n"},
        {"quoted key", "[output]\n'" + bytes + "' = 1\n"},
        {"at the end", "[output]\npath = 'a" + bytes},
    };
    for (const auto& [where, extra] : places)
      check_error(what + " in " + where, std::string(minimal) + extra, {}, {"not valid UTF-8 (byte "});
    check_error(what + " in a bare --set", minimal, {"output.path=a" + bytes}, {"--set", "not valid UTF-8"});
    check_error(what + " in a --set string", minimal, {"output.path='a" + bytes + "'"}, {"--set", "not valid UTF-8"});
  }
  // The boundaries of the valid ranges pass, in strings and keys alike.
  for (const std::string good : {"\xC2\x80", "\xDF\xBF", "\xE0\xA0\x80", "\xED\x9F\xBF", "\xEE\x80\x80", "\xEF\xBF\xBF",
                                 "\xF0\x90\x80\x80", "\xF4\x8F\xBF\xBF", "\xC3\xA9"}) {
    const Scene s = scene_from(std::string(minimal) + "# " + good + "\n[output]\npath = 'o" + good + ".h5'\n");
    CHECK(s.output_path == "o" + good + ".h5");
  }
}

TEST_CASE("numbers the parser cannot hold are refused by key and text, never clamped", "[scene][hostile]") {
  // toml11 made 1e-400 a 0 (an un-kicked run), 1e400 DBL_MAX and 2^63 INT64_MAX.
  check_error("underflow", std::string(minimal) + "[observe]\npeak_threshold = 1e-400\n", {},
              {"observe.peak_threshold = 1e-400: underflows to 0"});
  check_error("underflow in --set", minimal, {"kick.v_i=1e-400"}, {"kick.v_i = 1e-400: underflows to 0"});
  check_error("negative underflow in a list", minimal, {"kick.v_i=[1.0, -2.5e-400]"},
              {"kick.v_i = -2.5e-400: underflows"});
  check_error("overflow", "[run]\nt_end = 1e400\n" + std::string(minimal).substr(0, std::string(minimal).find("[run]")),
              {}, {"run.t_end = 1e400", "out of range"});
  check_error("negative overflow", minimal, {"kick.v_i=-1e400"}, {"kick.v_i = -1e400", "out of range"});
  check_error("overflow in [run] is t_end's", std::string(minimal) + "sample_every = 1e-3\n", {"run.t_end=1e400"},
              {"run.t_end = 1e400"});
  CHECK_THAT(scene_error(std::string(minimal) + "sample_every = 1e-3\n", {"run.t_end=1e400"}),
             !Catch::Matchers::Contains("sample_every"));
  check_error("2^63", std::string(minimal) + "max_members = 9223372036854775808\n", {},
              {"run.max_members = 9223372036854775808", "out of range"});
  check_error("-2^63 - 1", minimal, {"chain.grains=-9223372036854775809"},
              {"chain.grains = -9223372036854775809", "out of range"});
  // Huge floats for whole-number keys: refused by name before any cast.
  check_error("max_members = 1e300", minimal, {"run.max_members=1e300"},
              {"run.max_members = 1e300: must be a whole number"});
  check_error("grains = 1e20", minimal, {"chain.grains=1e20"}, {"chain.grains = 1e20"});
  check_error("window_margin = 1e300", minimal, {"run.window_margin=1e300"}, {"run.window_margin = 1e300"});
  check_error("window_margin = 2.5", minimal, {"run.window_margin=2.5"}, {"run.window_margin = 2.5"});
  check_error("max_members = nan", minimal, {"run.max_members=nan"}, {"run.max_members = nan"});
  CHECK(scene_from(minimal, {"run.max_members=2e3"}).run.max_members == 2000);
  // Subnormals are representable (with fewer digits): accepted. A zero written as one is zero.
  CHECK(scene_from(minimal, {"run.window_tolerance=4.9e-324"}).run.window_tolerance == 4.9406564584124654e-324);
  CHECK(scene_from(minimal, {"run.window_tolerance=2.2e-310"}).run.window_tolerance ==
        std::strtod("2.2e-310", nullptr));
  CHECK(scene_from(minimal, {"kick.v_i=0.0e-400"}).members[0].v_i == 0.0);
  CHECK(scene_from(minimal, {"run.checkpoint_wall_seconds=1.7976931348623157e308"}).run.checkpoint_wall_seconds ==
        DBL_MAX);
}

TEST_CASE("valid numbers parse to the same double as strtod, bit for bit", "[scene]") {
  // As toml11 did (both round correctly): the literal forms of TOML, many exponents.
  std::vector<std::string> lits = {"0.1",
                                   "1e-3",
                                   "5e-4",
                                   "2.5e-3",
                                   "6.02214076e23",
                                   "2.2250738585072014e-308",
                                   "1_000.000_1",
                                   "+3.5",
                                   "0.30000000000000004",
                                   "1E2",
                                   "9007199254740993.0",
                                   "123456789012345678901234567890.0"};
  std::uint64_t state = 12345;
  for (int i = 0; i < 3000; ++i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const int exp = int((state >> 33) % 400) - 300;
    lits.push_back(fmt::format("{}.{}e{}", (state >> 20) % 10, (state >> 7) % 1000000000000ULL, exp));
  }
  std::string list = "[";
  for (const auto& l : lits) list += (list.size() > 1 ? ", " : "") + l;
  const Scene s = scene_from(minimal, {"kick.v_i=" + list + "]", "chain.gravity=0", "chain.mass=1e-300"});
  REQUIRE(s.members.size() == lits.size());
  for (std::size_t i = 0; i < lits.size(); ++i) {
    std::string plain = lits[i];
    plain.erase(std::remove(plain.begin(), plain.end(), '_'), plain.end());
    INFO(lits[i]);
    CHECK(s.members[i].v_i == std::strtod(plain.c_str(), nullptr));
  }
}

TEST_CASE("step and sample counts must fit: no run of 1e298 steps reported complete", "[scene][hostile]") {
  check_error("dt = 1e-300", minimal, {"integrator.dt=1e-300"},
              {"integrator.dt = 1e-300", "run.t_end = 0.01", "at most 1e15"});
  check_error("t_end = 1e30", minimal, {"run.t_end=1e30", "run.sample_every=1e28"},
              {"integrator.dt = 1e-3", "run.t_end = 1e30", "at most 1e15"});
  check_error("auto at accuracy 1e-300", minimal, {"integrator.dt=\"auto\"", "integrator.accuracy=1e-300"},
              {"integrator.dt = \"auto\"", "integrator.accuracy = 1e-300", "at most 1e15"});
  check_error("one member of a sweep", minimal, {"integrator.dt=[1e-3, 1e-300]"},
              {"integrator.dt = 1e-300 for member 1"});
  // The longest member's step count, for the CLI's bound.
  const Scene s = scene_from(minimal, {"integrator.dt=[1e-3, 2.5e-4]"});
  CHECK(s.members[0].steps == 10);
  CHECK(s.members[1].steps == 40);
  CHECK(scene_from(minimal, {"run.t_end=1e12"}).members[0].steps == 1000000000000000LL);
}

TEST_CASE("sample_every below a member's dt is refused, naming both", "[scene][hostile]") {
  check_error("explicit dt", minimal, {"run.sample_every=1e-4"}, {"run.sample_every = 1e-4", "integrator.dt = 1e-3"});
  check_error("a swept dt", minimal, {"run.sample_every=2e-3", "integrator.dt=[1e-3, 5e-3]"},
              {"run.sample_every = 2e-3", "integrator.dt = 0.005 for member 1"});
  check_error("dt = auto", minimal, {"run.sample_every=1e-6", "integrator.dt=\"auto\""},
              {"run.sample_every = 1e-6", "integrator.dt = \"auto\" (= "});
  // Left out, it is t_end / 100 but at least the largest step: no sample time twice.
  CHECK(scene_from(minimal).run.sample_every == 1e-3);
  CHECK(scene_from(minimal, {"run.t_end=1.0"}).run.sample_every == 0.01);
  const std::vector<double> times = sample_times(scene_from(minimal));
  CHECK(times.size() == 10);
}

TEST_CASE("overrides (--set): one line per value, a dotted key, and errors that name the --set", "[scene][hostile]") {
  // toml11 read the first line and stored the rest in the scene's text.
  check_error("newline", minimal, {"kick.v_i=1.0\nchain.grains=3"},
              {"--set = \"kick.v_i=1.0\\nchain.grains=3\"", "control character"});
  check_error("CR", minimal, {"kick.v_i=1.0\r"}, {"--set", "\\r", "control character"});
  check_error("NUL", minimal, {std::string("kick.v_i=1.0\0x", 14)}, {"--set", "\\x00"});
  check_error("escape", minimal, {"output.path=a\x1b[2Jb"}, {"--set", "\\x1B"});
  CHECK(scene_from(minimal, {"kick.v_i=\t2.0"}).members[0].v_i == 2.0);  // a tab is whitespace
  for (const std::string key : {"chain..grains", ".kick", "kick.", "chain grains", "chain.\"p\"", "ch/ain.p", " "})
    check_error("key " + key, minimal, {key + "=3"}, {"--set = \"" + key + "=3\"", "not a dotted key"});
  check_error("unknown key from --set", minimal, {"chain.grain=10"},
              {"chain.grain: unknown key in [chain] (from --set chain.grain=10)"});
  check_error("number error in --set", minimal, {"chain.p=1e999"}, {"chain.p = 1e999", "--set", "out of range"});
  // The stored text is the scene plus one comment line per --set, as before.
  const Scene s = scene_from(minimal, {"kick.v_i=2.0", "output.path=out/a.h5"});
  CHECK(s.text == std::string(minimal) + "\n# --set kick.v_i=2.0\n# --set output.path=out/a.h5");
  CHECK(s.output_path == "out/a.h5");
}

TEST_CASE("physically impossible chains are refused before the run, with the reason", "[scene][hostile]") {
  // The bottom's static overlap (m g N / eta)^(1/p) = (1e6 * 2000 / 14142.5)^(2/3) ~ 2700 > D = 100.
  check_error("self-overlapping static chain", minimal, {"chain.grains=2000", "chain.mass=1e6"},
              {"chain: the static chain overlaps itself", "(m g N / eta)^(1/p)", "chain.diameter = 100"});
  check_error("member of a sweep", minimal, {"chain.mass=[1.0, 1e6]", "chain.grains=2000"},
              {"overlaps itself (member 1)"});
  check_error("mass 1e308", minimal, {"chain.mass=1e308"}, {"chain.mass = 1e308", "beyond a double"});
  check_error("mass 1e39 in float", minimal,
              {"chain.mass=1e39", "integrator.precision=\"float\"", "chain.gravity=0", "kick.v_i=0"},
              {"chain.mass = 1e39", "beyond a float"});
  check_error("young = inf", minimal, {"chain.material={ radius = 50.0, young = inf, poisson = 0.3 }"},
              {"chain.material.young = inf", "finite"});
  check_error("eta = inf", minimal, {"chain.eta=inf"}, {"chain.eta = inf", "finite"});
  check_error("b = 1e308", minimal, {"chain.b=1e308"}, {"chain.b = 1e308: makes eta = inf, beyond a double"});
  // Just touching is fine: gravity 0, or light grains.
  CHECK(scene_from(minimal, {"chain.grains=2000", "chain.mass=1.0"}).members.size() == 1);
}

TEST_CASE("every message is one line with control characters escaped", "[scene][hostile]") {
  check_error("control character in a key", std::string(minimal) + "\"a\\u0001b\" = 1\n", {},
              {"run.a\\x01b: unknown key"});
  check_error("newline in a string value", minimal, {"integrator.method=\"rk\\n4\""},
              {"integrator.method = \"rk\\n4\""});
  check_error("parse error", "[chain\ngrains = 3\n", {}, {"test-scene:", "not valid TOML"});
  // toml++ 3.3 breaks a precondition of its own on these (an assert, or an assumption: UB).
  for (const std::string bad : {"[[[a]]]\n", "[[ [1]]]\n", "[[[]]\n", "[[=\n"})
    check_error("header " + bad, std::string(minimal) + bad, {}, {"test-scene:", "not valid TOML"});
  // ... and reaches an "unreachable" on non-ASCII where whitespace may stand (UB before the fix).
  for (const std::string bad : {"gr\xC3\xB6\xC3\x9F"
                                "e = 1\n",
                                "x\xD2\x87 = 1\n", "x = 1 \xE2\xB4\x80\n", "x\xEF\xBB\xBE = 1\n"})
    check_error("non-ASCII bare key " + bad, std::string(minimal) + bad, {}, {"test-scene:", "not valid TOML"});
  check_error("long value", minimal, {"integrator.method=\"" + std::string(5000, 'x') + "\""},
              {"(5002 bytes)", "unknown method"});
}

// ---- Issue 14: the chain-model keys. Each rule one line naming the key, the value and the reason.

namespace {

// A striker instead of the kick, on a horizontal chain.
const char* struck_flat = R"(
[chain]
grains = 50
gravity = 0
[striker]
velocity = 1.0
[integrator]
dt = 1e-3
[run]
t_end = 0.01
)";

}  // namespace

TEST_CASE("chain models: bad masses and radii and profiles are refused by key and value and reason",
          "[scene][models]") {
  check_error("negative mass in a pattern", minimal, {"chain.profile.mass={ pattern = [1.0, -0.5] }"},
              {"chain.profile.mass.pattern = [1.0, -0.5]", "-0.5 must be a finite number > 0"});
  check_error("zero mass in a list", minimal, {"chain.profile.mass={ list = [0.0, 1.0] }"},
              {"chain.profile.mass.list = [0.0, 1.0]", "0.0 must be a finite number > 0"});
  check_error("zero impurity mass", minimal, {"chain.profile.impurities={ grains = [3], mass = 0.0 }"},
              {"chain.profile.impurities.mass = 0.0: must be a finite number > 0"});
  check_error("negative striker mass", struck_flat, {"striker.mass=-1.0"},
              {"striker.mass = -1.0: must be a finite number > 0"});
  check_error("zero striker velocity", struck_flat, {"striker.velocity=0"},
              {"striker.velocity = 0: must be a finite number > 0"});
  check_error("zero radius in a list", minimal, {"chain.profile.radius={ list = [50.0, 0.0] }"},
              {"chain.profile.radius.list = [50.0, 0.0]", "0.0 must be a finite number > 0"});
  check_error("negative impurity radius", minimal, {"chain.profile.impurities={ grains = [2], radius = -1.0 }"},
              {"chain.profile.impurities.radius = -1.0: must be a finite number > 0"});
  check_error("zero striker radius", struck_flat, {"striker.radius=0.0"},
              {"striker.radius = 0.0: must be a finite number > 0"});
  check_error("taper 0", minimal, {"chain.profile.radius={ taper = 0.0 }"},
              {"chain.profile.radius.taper = 0.0: must be a finite number > 0"});
  check_error("taper < 0 in a sweep", minimal, {"chain.profile.radius={ taper = [0.9, -0.9] }"},
              {"chain.profile.radius.taper = -0.9: must be a finite number > 0"});
  check_error("taper underflows", minimal, {"chain.profile.radius={ taper = 1e-300 }"},
              {"chain.profile.radius: grain 3 gets radius 0", "chain.grains = 50"});
  check_error("radius list of the wrong length", minimal, {"chain.profile.radius={ list = [50.0, 40.0, 30.0] }"},
              {"chain.profile.radius.list: 3 values for chain.grains = 50"});
  check_error("mass list of the wrong length", minimal, {"chain.profile.mass={ list = [1.0, 2.0] }"},
              {"chain.profile.mass.list: 2 values for chain.grains = 50"});
  check_error("linear radius needs two", minimal, {"chain.profile.radius={ linear = [50.0] }"},
              {"chain.profile.radius.linear = [50.0]: needs two radii"});
  check_error("two radius forms", minimal, {"chain.profile.radius={ taper = 0.9, list = [1.0] }"},
              {"chain.profile.radius = { taper = 0.9, list = [1.0] }: give one of"});
  check_error("mass form unknown", minimal, {"chain.profile.mass=heavy"}, {"chain.profile.mass = \"heavy\": must be"});
  check_error("impurity beyond N", minimal, {"chain.profile.impurities={ grains = [10, 51], mass = 2.0 }"},
              {"chain.profile.impurities.grains = 51: grains are numbered 1 to chain.grains = 50"});
  check_error("impurity at grain 0", minimal, {"chain.profile.impurities={ grains = [0], mass = 2.0 }"},
              {"chain.profile.impurities.grains = [0]: 0 is not a grain number"});
  check_error("impurity without mass or radius", minimal, {"chain.profile.impurities={ grains = [3] }"},
              {"chain.profile.impurities: give the impurity's mass, radius or both"});
  check_error("random kind unknown", minimal, {"chain.profile.random={ mass = \"gaussian\", width = 0.1 }"},
              {"chain.profile.random.mass = \"gaussian\": must be \"lognormal\""});
  check_error("uniform random width 1", minimal, {"chain.profile.random={ mass = \"uniform\", width = 1.0 }"},
              {"chain.profile.random.width = 1.0: must lie in [0, 1)"});
  check_error("negative seed", minimal, {"chain.profile.random={ mass = \"lognormal\", width = 0.1, seed = -1 }"},
              {"chain.profile.random.seed = -1"});
  // A heavy impurity under gravity overlaps its contact, which chain.mass alone would not show.
  check_error(
      "a sweep of chain lengths that would fill memory", minimal,
      {"chain.gravity=0", "chain.profile.radius={ taper = 1.0 }", "chain.grains={ linear = [1e7, 1e8], count = 100 }"},
      {"chain.profile: the sweeps make per-grain arrays of 5.5e+09 grains", "at most 2e+08 are kept"});
  check_error(
      "initial states too", minimal,
      {"chain.gravity=0", "initial.random={ velocity = 1e-3 }", "chain.grains={ linear = [1e7, 1e8], count = 100 }"},
      {"initial: the sweeps make per-grain arrays"});
  check_error("heavy impurity overlaps", minimal, {"chain.profile.impurities={ grains = [1], mass = 1e8 }"},
              {"chain: the static chain overlaps itself: contact 1"});
}

TEST_CASE("chain models: ends and precompression and lattices and strikers and initial states that cannot be",
          "[scene][models]") {
  const std::string flat = "chain.gravity=0";
  check_error("periodic top only", minimal, {flat, "chain.top=periodic"},
              {"chain.top = \"periodic\": periodic closes the chain into a ring"});
  check_error("periodic bottom only", minimal, {flat, "chain.bottom=periodic"}, {"chain.bottom = \"periodic\""});
  check_error("ring under gravity", minimal, {"chain.top=periodic", "chain.bottom=periodic"},
              {"chain.gravity = 1: a ring has no floor"});
  check_error("unknown end", minimal, {"chain.top=open"},
              {"chain.top = \"open\": must be \"free\", \"wall\" or \"periodic\""});
  check_error("wall on a vertical power-law chain", minimal, {"chain.top=wall"},
              {"chain.top = \"wall\"", "not supported yet"});
  check_error("free bottom under gravity", minimal, {"chain.bottom=free"}, {"chain.bottom = \"free\": nothing holds"});
  check_error("negative precompression", minimal, {flat, "chain.precompression=-1.0"},
              {"chain.precompression = -1.0: must be a finite number >= 0"});
  check_error("precompression under gravity", minimal, {"chain.precompression=10.0"},
              {"chain.precompression = 10.0: a static force F0 is for horizontal chains"});
  check_error("lattice under gravity", minimal, {"chain.potential=toda", "chain.toda={ a = 1.0, b = 1.0 }"},
              {"chain.potential = \"toda\": lattice chains are horizontal here"});
  check_error("unknown potential", minimal, {flat, "chain.potential=hooke"}, {"chain.potential = \"hooke\": must be"});
  check_error("fput k1 = 0", minimal, {flat, "chain.potential=fput", "chain.fput.k1=0.0"},
              {"chain.fput.k1 = 0.0: must be a finite number > 0"});
  check_error("fput k1 < 0", minimal, {flat, "chain.potential=fput", "chain.fput.k1=-1.0"}, {"chain.fput.k1 = -1.0"});
  check_error("fput k3 infinite", minimal, {flat, "chain.potential=fput", "chain.fput.k3=inf"},
              {"chain.fput.k3 = inf: must be a finite number"});
  check_error("toda a = 0", minimal, {flat, "chain.potential=toda", "chain.toda={ a = 0.0, b = 1.0 }"},
              {"chain.toda.a = 0.0: must be a finite number > 0"});
  check_error("toda b < 0", minimal, {flat, "chain.potential=toda", "chain.toda={ a = 1.0, b = -1.0 }"},
              {"chain.toda.b = -1.0"});
  check_error("toda b missing", minimal, {flat, "chain.potential=toda", "chain.toda={ a = 1.0 }"},
              {"chain.toda.b: missing"});
  check_error("morse depth 0", minimal, {flat, "chain.potential=morse", "chain.morse={ depth = 0.0, alpha = 1.0 }"},
              {"chain.morse.depth = 0.0"});
  check_error("morse alpha < 0", minimal, {flat, "chain.potential=morse", "chain.morse={ depth = 1.0, alpha = -2.0 }"},
              {"chain.morse.alpha = -2.0"});
  check_error("LJ epsilon 0", minimal, {flat, "chain.potential=lennard_jones", "chain.lennard_jones={ epsilon = 0.0 }"},
              {"chain.lennard_jones.epsilon = 0.0"});
  check_error("LJ spacing < 0", minimal,
              {flat, "chain.potential=lennard_jones", "chain.lennard_jones={ epsilon = 1.0, spacing = -1.0 }"},
              {"chain.lennard_jones.spacing = -1.0"});
  check_error("another potential's table", minimal, {flat, "chain.potential=fput", "chain.toda={ a = 1.0, b = 1.0 }"},
              {"chain.toda: given, but chain.potential = \"fput\""});
  // psi positive downward: grain 3 down by 30 closes the bond to grain 4 to 70 < 0.8 * 100.
  const std::vector<std::string> lj = {flat, "chain.potential=lennard_jones",
                                       "chain.lennard_jones={ epsilon = 1.0, spacing = 100.0 }"};
  auto with = [](std::vector<std::string> a, const std::string& b) { return a.push_back(b), a; };
  check_error(
      "LJ started in its core", minimal, with(lj, "initial.displacement={ grains = [3], values = [30.0] }"),
      {"initial: the bond of grains 3 and 4 starts at spacing d = 70 <= 0.8 chain.lennard_jones.spacing = 100"});
  check_error("LJ started in its core against the wall", minimal,
              with(with(lj, "chain.bottom=wall"), "initial.displacement={ grains = [50], values = [21.0] }"),
              {"of grain 50 and the bottom wall"});
  CHECK(scene_from(minimal, with(lj, "initial.displacement={ grains = [3], values = [19.0] }")).members.size() == 1);
  check_error("kick and striker", minimal, {"striker.velocity=1.0"}, {"striker: give [kick] or [striker], not both"});
  check_error("striker without speed", struck_flat, {"striker={ mass = 2.0 }"}, {"striker.velocity: missing"});
  check_error("initial lists of unequal length", minimal, {"initial.velocity={ grains = [1, 5], values = [0.1] }"},
              {"initial.velocity = { grains = [1, 5], values = [0.1] }: grains has 2 entries and values 1"});
  check_error("initial grain beyond N", minimal, {"initial.velocity={ grains = [60], values = [0.1] }"},
              {"initial.velocity.grains = 60: grains are numbered 1 to chain.grains = 50"});
  check_error("initial random < 0", minimal, {"initial.random={ velocity = -1e-3 }"},
              {"initial.random.velocity = -1e-3: must be a finite number >= 0"});
}

TEST_CASE("chain models: unknown keys in the new tables are refused", "[scene][models]") {
  check_error("fput", minimal, {"chain.fput.k4=1.0"}, {"chain.fput.k4: unknown key in [chain.fput]"});
  check_error("toda", minimal, {"chain.toda.c=1.0"}, {"chain.toda.c: unknown key in [chain.toda]"});
  check_error("morse", minimal, {"chain.morse.width=1.0"}, {"chain.morse.width: unknown key"});
  check_error("lennard_jones", minimal, {"chain.lennard_jones.sigma=1.0"}, {"chain.lennard_jones.sigma: unknown key"});
  check_error("profile", minimal, {"chain.profile.colour=1"}, {"chain.profile.colour: unknown key in [chain.profile]"});
  check_error("radius", minimal, {"chain.profile.radius.tapr=0.9"}, {"chain.profile.radius.tapr: unknown key"});
  check_error("impurities", minimal, {"chain.profile.impurities.grain=[1]"},
              {"chain.profile.impurities.grain: unknown key"});
  check_error("random", minimal, {"chain.profile.random.sed=1"}, {"chain.profile.random.sed: unknown key"});
  check_error("striker", struck_flat, {"striker.speed=1.0"}, {"striker.speed: unknown key in [striker]"});
  check_error("initial", minimal, {"initial.temperature=1.0"}, {"initial.temperature: unknown key in [initial]"});
  check_error("initial.random", minimal, {"initial.random.sed=1"}, {"initial.random.sed: unknown key"});
  check_error("initial.velocity", minimal, {"initial.velocity.value=[1.0]"}, {"initial.velocity.value: unknown key"});
  check_error("profile not a table", minimal, {"chain.profile=3"}, {"chain.profile = 3: must be a table"});
}

TEST_CASE("every scene shipped in runs/ loads and writes under out/", "[scene]") {
  // The docs point users at these files: one that no longer parses (a key renamed, a value
  // now refused) fails here, not in a user's hands.
  int scenes = 0;
  for (const auto& entry : fs::recursive_directory_iterator(fs::path(CHAINSIM_SOURCE_DIR) / "runs")) {
    if (entry.path().extension() != ".toml") continue;
    INFO(entry.path().string());
    Scene s;
    REQUIRE_NOTHROW(s = load_scene(entry.path().string(), {}, scene_file_readers()));
    CHECK_FALSE(s.members.empty());
    CHECK(s.output_path.rfind("out/", 0) == 0);  // never beside the sources
    ++scenes;
  }
  CHECK(scenes >= 18);
}

TEST_CASE("chainsim-bench's scenes load, each sweeping its signal alone", "[scene]") {
  // src/bench/scenes/*.toml are compiled into the bench, which sets the one sweep's count to a
  // case's members (src/bench/kernel_cases.cpp, bench_members).
  int scenes = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(CHAINSIM_SOURCE_DIR) / "src" / "bench" / "scenes")) {
    if (entry.path().extension() != ".toml") continue;
    INFO(entry.path().string());
    Scene s;
    REQUIRE_NOTHROW(s = load_scene(entry.path().string()));
    REQUIRE(s.swept.size() == 1);
    CHECK((s.swept[0] == "kick.v_i" || s.swept[0] == "striker.velocity"));
    CHECK(s.members.size() == 8);
    ++scenes;
  }
  CHECK(scenes >= 13);
}
