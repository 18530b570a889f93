// `chainsim import-pulsedyn`: PULSEDYN parameter files of each model, end and forcing become the
// chainsim scene of the same problem (docs/pulsedyn.md), refusals name the line and the reason,
// and an imported scene runs bitwise as the hand-written chainsim scene of the same problem.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "ensemble/run.hpp"
#include "helpers.hpp"
#include "model/scene.hpp"

using namespace chainsim;
using chainsim::test::number;
using chainsim::test::run_cli;
using chainsim::test::TempDir;

namespace {

// PULSEDYN's 2 pi / period with its pi = 3.14159, as chainsim's period.
const double pulsedyn_period_factor = M_PI / 3.14159;

struct Imported {
  int status = -1;
  std::string error;  // stderr
  Scene scene;
};

Imported import(const TempDir& dir, const std::string& parameters, const std::string& name = "parameters.txt") {
  const std::string p = dir.file(name), out = dir.file("scene.toml");
  std::ofstream(p, std::ios::binary) << parameters;
  std::remove(out.c_str());
  const chainsim::test::Outcome o = run_cli("import-pulsedyn " + p + " -o " + out);
  Imported r;
  r.status = o.status;
  r.error = o.err;
  if (o.status == 0) r.scene = load_scene(out, {}, scene_file_readers());
  return r;
}

const char* base = "systemsize: 10\ntimestep: 0.01\nrecsteps: 11\nprintint: 10\n";

}  // namespace

TEST_CASE("import-pulsedyn translates each model's constants", "[cli][import_pulsedyn]") {
  TempDir dir("pulsedyn");
  struct Case {
    std::string line;
    Potential potential;
    std::vector<double> expected;
  };
  const std::vector<Case> cases = {
      // FPUT: k1 r^2 + k2 r^3 + k3 r^4 there, k1 r^2 / 2 + k2 r^3 / 3 + k3 r^4 / 4 here.
      {"model: fput 0.5 0.25 1.5", Potential::Fput, {1.0, 0.75, 6.0}},
      {"model: toda 2 3", Potential::Toda, {2.0, 3.0}},
      {"model: morse 1.5 2", Potential::Morse, {1.5, 2.0}},
      {"model: lennardjones 1.2 0.7", Potential::LennardJones, {1.2, 0.7}},
  };
  for (const Case& c : cases) {
    INFO(c.line);
    const Imported r = import(dir, std::string(base) + c.line + "\ninit: 3 vel 0.01\n");
    REQUIRE(r.status == 0);
    const MemberSpec& m = r.scene.members.at(0);
    CHECK(m.lattice.potential == c.potential);
    const LatticeSpec& l = m.lattice;
    const std::vector<double> got = c.potential == Potential::Fput    ? std::vector<double>{l.k1, l.k2, l.k3}
                                    : c.potential == Potential::Toda  ? std::vector<double>{l.a, l.b}
                                    : c.potential == Potential::Morse ? std::vector<double>{l.depth, l.alpha}
                                                                      : std::vector<double>{l.spacing, l.epsilon};
    CHECK(got == c.expected);
    // PULSEDYN's defaults: periodic ends; (recsteps - 1) printint steps, one record per printint.
    CHECK(m.top == End::Periodic);
    CHECK(m.bottom == End::Periodic);
    CHECK(m.method == Method::Gear6);
    CHECK(m.dt == 0.01);
    CHECK(m.steps == 100);
    CHECK(r.scene.run.sample_every == 0.1);
    CHECK(m.gravity == 0.0);
    REQUIRE(m.initial);
    CHECK(m.initial->velocity[2] == 0.01);
  }
  // PULSEDYN's default parameters (0.2, 0, 1) for FPUT, and its default record interval int(1 / dt).
  const Imported d = import(dir, "systemsize: 4\ntimestep: 0.01\nrecsteps: 3\ninit: 1 pos 0.1\n");
  REQUIRE(d.status == 0);
  CHECK(d.scene.members[0].lattice.k1 == 0.4);
  CHECK(d.scene.members[0].lattice.k3 == 4.0);
  CHECK(d.scene.members[0].steps == 200);
}

TEST_CASE("import-pulsedyn translates the ends, masses, drag and initial state", "[cli][import_pulsedyn]") {
  TempDir dir("pulsedyn");
  const std::vector<std::tuple<std::string, End, End>> ends = {
      {"boundary: left fixed\nboundary: right open\n", End::Wall, End::Free},
      {"boundary: left open\nboundary: right fixed\n", End::Free, End::Wall},
      {"boundary: left fixed\nboundary: right fixed\n", End::Wall, End::Wall},
      {"boundary: left open\nboundary: right periodic\n", End::Periodic, End::Periodic},
  };
  for (const auto& [lines, top, bottom] : ends) {
    INFO(lines);
    const Imported r = import(dir, std::string(base) + "model: fput 0.5 0 0\n" + lines + "init: 1 vel 0.1\n");
    REQUIRE(r.status == 0);
    CHECK(r.scene.members[0].top == top);
    CHECK(r.scene.members[0].bottom == bottom);
  }
  // Masses in order ("all" first), the drag an acceleration: gamma_i = gamma m_i.
  const Imported r = import(dir, std::string(base) +
                                     "# a comment\nmodel: toda 1 1\nmass: all 2\nmass: 5 0.5\nmass: 7 3\n"
                                     "dissipation: all 0.1\ninit: 2 pos 0.05\ninit: 4 vel -0.2\nmethod: gear5\n");
  REQUIRE(r.status == 0);
  const MemberSpec& m = r.scene.members[0];
  CHECK(m.mass == 2.0);
  REQUIRE(m.profile);
  CHECK(m.profile->mass[4] == 0.5);
  CHECK(m.profile->mass[6] == 3.0);
  CHECK(m.profile->mass[0] == 2.0);
  for (int i = 0; i < 10; ++i) CHECK(m.damping.onsite_gamma(i) == 0.1 * m.mass_of(i));
  CHECK(m.initial->displacement[1] == 0.05);
  CHECK(m.initial->velocity[3] == -0.2);
  // Dissipation on some particles only.
  const Imported some = import(dir, std::string(base) + "dissipation: 3 0.5\ndissipation: 4 0.25\ninit: 1 vel 1\n");
  REQUIRE(some.status == 0);
  CHECK(some.scene.members[0].damping.onsite_gamma(2) == 0.5);
  CHECK(some.scene.members[0].damping.onsite_gamma(3) == 0.25);
  CHECK(some.scene.members[0].damping.onsite_gamma(0) == 0.0);
  // init: file: its rows are the system; random values on every particle are chainsim's seeded draw.
  std::ofstream(dir.file("state.dat")) << "0.1 0 0\n0.2 0 0\n0.3 0 0\n0 0.5 0\n";
  const Imported f = import(dir, "init: file " + dir.file("state.dat") + "\ninit: 2 vel 0.7\nrecsteps: 3\n");
  REQUIRE(f.status == 0);
  CHECK(f.scene.members[0].grains == 4);
  CHECK(f.scene.members[0].initial->displacement[2] == 0.3);
  CHECK(f.scene.members[0].initial->velocity[3] == 0.5);
  CHECK(f.scene.members[0].initial->velocity[1] == 0.7);
  std::string random = "systemsize: 3\nrecsteps: 3\n";
  for (int i = 1; i <= 3; ++i) random += "init: " + std::to_string(i) + " vel random -0.1 0.3\n";
  const Imported g = import(dir, random);
  REQUIRE(g.status == 0);
  for (double v : g.scene.members[0].initial->velocity) CHECK((v >= -0.1 && v < 0.3));
  CHECK_THAT(g.error, Catch::Contains("not PULSEDYN's rand() % 100 steps"));
}

TEST_CASE("import-pulsedyn translates the force: pi, period, chirp, end", "[cli][import_pulsedyn]") {
  TempDir dir("pulsedyn");
  for (const char* type : {"sine", "cosine"}) {
    INFO(type);
    const Imported r = import(
        dir, std::string(base) + "force: 1 " + type + " 0.5 0 2 0.8 0.01\nforce: 4 " + type + " 0.5 0 2 0.8 0.01\n");
    REQUIRE(r.status == 0);
    REQUIRE(r.scene.members[0].drives.size() == 1);
    const DriveSpec& d = r.scene.members[0].drives[0];
    CHECK(d.kind == DriveKind::Force);
    REQUIRE(d.grains);
    CHECK(*d.grains == std::vector<int>{0, 3});
    CHECK(d.amplitude == 0.5);
    CHECK(d.period == 2 * pulsedyn_period_factor);
    CHECK(d.ramp == 0.01 / M_PI);  // (omega + ramp t) t = 2 pi (t / P + rho t^2 / 2)
    CHECK(d.end == 0.8);
    CHECK(d.start == 0.0);
    CHECK(d.cosine == (std::string(type) == "cosine"));
  }
  // On every particle, an acceleration: the force on a particle of mass 2 is twice the amplitude.
  const Imported all = import(dir, std::string(base) + "mass: all 2\nforce: all sine 0.5 0 2 5 0\n");
  REQUIRE(all.status == 0);
  CHECK(!all.scene.members[0].drives.at(0).grains);
  CHECK(all.scene.members[0].drives.at(0).amplitude == 1.0);
}

TEST_CASE("import-pulsedyn makes several forces [[drive]] entries, late ones from t = 0 in phase",
          "[cli][import_pulsedyn][drives]") {
  TempDir dir("pulsedyn");
  // Two forces (one from t1 = 1.5 with a ramp), and the first on particles of two masses: three
  // drives, in the order of their first particles.
  const Imported r = import(dir, std::string(base) +
                                     "mass: 3 2\nforce: 1 sine 0.5 0 2 8 0\nforce: 3 sine 0.5 0 2 8 0\n"
                                     "force: 6 cosine 0.25 1.5 0.7 9 0.02\n");
  REQUIRE(r.status == 0);
  const std::vector<DriveSpec>& d = r.scene.members[0].drives;
  REQUIRE(d.size() == 3);
  CHECK(*d[0].grains == std::vector<int>{0});
  CHECK(d[0].amplitude == 0.5);
  CHECK(*d[1].grains == std::vector<int>{2});
  CHECK(d[1].amplitude == 1.0);  // PULSEDYN's acceleration on mass 2
  CHECK(!d[0].absolute_phase);   // from t = 0: both conventions alike
  CHECK(*d[2].grains == std::vector<int>{5});
  CHECK(d[2].absolute_phase);
  CHECK(d[2].cosine);
  CHECK(d[2].end == 9.0);
  // PULSEDYN's force on particle 6, A cos((2 3.14159 / T + ramp t) t) for t1 < t < t3, is the
  // drive's absolute phase 2 pi (t / P + rho t^2 / 2) + pi/2 at every t from its start on.
  for (double t : {1.5, 2.0, 4.75, 8.5}) {
    INFO("t = " << t);
    const double pulsedyn = 0.25 * std::cos((2 * 3.14159 / 0.7 + 0.02 * t) * t);
    const double chainsim = d[2].amplitude * std::cos(2 * M_PI * (t / d[2].period + d[2].ramp * t * t / 2));
    CHECK(chainsim == Approx(pulsedyn).margin(1e-12));
  }
  CHECK(d[2].start == Approx(1.5));
}

TEST_CASE("import-pulsedyn refuses what it cannot translate, naming the line", "[cli][import_pulsedyn]") {
  TempDir dir("pulsedyn");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"model: fput 1 0 0\nrun: 5\n", ":2: run: 5: not a PULSEDYN command"},
      {"force: 1 sine -0.5 0 2 8 0\n", ":1: force: 1 sine -0.5 0 2 8 0: a negative amplitude"},
      {"force: 1 square 0.5 0 2 8 0\n", "the force's type must be sine or cosine"},
      {"method: velocityverlet\nforce: 1 sine 0.5 0 2 8 0\n",
       ":2: force: 1 sine 0.5 0 2 8 0: PULSEDYN's velocityverlet"},
      {"dissipation: 2 0.1\nmethod: velocityverlet\n", ":1: dissipation: 2 0.1: PULSEDYN's velocityverlet"},
      {"timestep: 0.0l\n", ":1: timestep: 0.0l: the time step \"0.0l\" is not a finite number"},
      {"systemsize: 5\nmass: 6 2\n", ":2: mass: 6 2: particle 6 beyond the system's 5"},
      {"mass: 2 0\n", ":1: mass: 2 0: a mass <= 0"},
      {"systemsize: 3\ninit: 1 vel random 0 1\n", "random values on 1 of the 3 particles"},
      {"init: 1 acc 0.5\n", "an initial acceleration"},
      {"boundary: top fixed\n", "the side must be left or right"},
      {"model: toda 1\n", ":1: model: toda 1: Toda's a = k1 and b = k2 must be > 0"},
  };
  for (const auto& [text, message] : bad) {
    INFO(text);
    const Imported r = import(dir, std::string(base) + "init: 1 vel 0.1\n" + text, "p.txt");
    CHECK(r.status == 2);
    const std::vector<std::string> lines = chainsim::test::Outcome{0, 0, false, r.error, 0}.err_lines();
    REQUIRE(lines.size() == 1);
    CHECK_THAT(lines[0], Catch::Contains("p.txt:") && Catch::Contains(message.substr(0, 1) == ":" ? "" : message));
    if (message.substr(0, 1) == ":") {
      // The line number counts the 5 lines above the case's own.
      const std::size_t colon = message.find(':', 1);
      const int own = std::stoi(message.substr(1, colon - 1));
      CHECK_THAT(lines[0], Catch::Contains("p.txt:" + std::to_string(own + 5) + message.substr(colon)));
    }
    CHECK(!std::ifstream(dir.file("scene.toml")).good());  // nothing written
  }
  // The parameter file itself is never the output.
  const std::string p = dir.file("p.txt");
  std::ofstream(p) << base << "init: 1 vel 0.1\n";
  CHECK(run_cli("import-pulsedyn " + p + " -o " + p).status == 2);
  CHECK(chainsim::test::slurp(p) == std::string(base) + "init: 1 vel 0.1\n");
  // Without -o the scene is printed.
  const std::string printed = dir.file("printed.toml");
  REQUIRE(chainsim::test::chainsim_exit("import-pulsedyn " + p, "> " + printed + " 2>/dev/null") == 0);
  CHECK(load_scene(printed, {}, scene_file_readers()).members.at(0).grains == 10);
}

TEST_CASE("an imported PULSEDYN scene runs bitwise as the hand-written chainsim scene", "[cli][import_pulsedyn]") {
  TempDir dir("pulsedyn");
  // An FPUT-beta ring with an impurity, drag on every particle and a chirped sine force on two.
  const Imported r = import(dir,
                            "systemsize: 16\nmodel: fput 0.5 0.1 0.25\ntimestep: 0.005\nrecsteps: 21\n"
                            "printint: 20\nmass: 3 2\ndissipation: all 0.05\n"
                            "force: 1 sine 0.2 0 3 1.5 0.02\nforce: 9 sine 0.2 0 3 1.5 0.02\ninit: 5 vel 0.3\n");
  REQUIRE(r.status == 0);
  const std::string hand =
      "[chain]\ngrains = 16\ngravity = 0.0\npotential = \"fput\"\ntop = \"periodic\"\n"
      "bottom = \"periodic\"\n[chain.fput]\nk1 = 1.0\nk2 = " +
      number(3 * 0.1) +
      "\nk3 = 1.0\n[chain.profile]\nimpurities = { grains = [3], mass = 2.0 }\n"
      "[damping]\nonsite = { grains = [" +
      [] {
        std::string g;
        for (int i = 1; i <= 16; ++i) g += (i > 1 ? ", " : "") + std::to_string(i);
        return g;
      }() +
      "], values = [0.05, 0.05, 0.1, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, "
      "0.05, 0.05, 0.05, 0.05, 0.05] }\n"
      "[drive]\ngrains = [1, 9]\namplitude = 0.2\nperiod = " +
      number(3 * pulsedyn_period_factor) + "\nend = 1.5\nramp = " + number(0.02 / M_PI) +
      "\n[initial]\nvelocity = { grains = [5], values = [0.3] }\n"
      "[integrator]\nmethod = \"gear6\"\ndt = 0.005\n[run]\nt_end = 2.0\nsample_every = 0.1\n"
      "[observe]\nleading_peak = false\nenergy = true\nsnapshots = [0.5, 2.0]\n";
  Scene imported = r.scene;
  imported.observe.snapshots = {0.5, 2.0};  // the per-grain state too
  const Scene written = chainsim::test::scene_from(hand);
  REQUIRE(imported.members.at(0).steps == 400);
  const RunResults a = run_scene(imported), b = run_scene(written);
  REQUIRE(a.snapshot_velocity.size() == 32);
  CHECK(chainsim::test::differing_outputs(a, b).empty());
  CHECK(a.snapshot_velocity[16 + 4] != 0.0);  // it moved
  CHECK(a.drive_work(0, a.drive_work.cols - 1) != 0.0);
}
