// The chain models' kernel variants on every backend (issue 14): lattice bonds (each kind), per-
// grain masses (Hertz and the general law, under gravity and horizontal), a striker, a top wall,
// a ring, the drives (a force on grains, a moving top wall, a moving floor) and the losses (lossy contacts and
// bonds), in both precisions and all three integrators (the losses: both Gear steps), bitwise against Serial; and
// on each backend the fused host step, the two-pass step and team scratch bitwise the same. The
// scene holds a member of every kernel family of kernels/families.hpp (issue 24: checked here).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <memory>

#include <sstream>

#include "analysis/info.hpp"
#include "chainsim_config.hpp"
#include "ensemble/laws.hpp"
#include "execution_spaces.hpp"
#include "helpers.hpp"

using namespace chainsim;
using chainsim::test::ExecutionSpaces;
using chainsim::test::ReferenceSpace;
using chainsim::test::members_built_on;
using chainsim::test::scene_from;

namespace {

// Every model variant the kernels compile, each once per (method, precision): 6 members per
// model, those named in `models` (all when empty). `sets` are --set overrides of the run (fused
// step, scratch); the scene text names them and the models, so cached_run keeps them apart.
// Lattice bonds stiff (V''(0) = 100, 10 grains per unit time) so that their signal travels as
// far as the contacts' in the short run.
Scene chain_model_scene(const std::vector<std::string>& sets = {}, const std::vector<std::string>& models = {}) {
  Scene scene = scene_from(R"(
    [chain]
    grains = 300
    gravity = 0.0
    [kick]
    v_i = 0.2
    [integrator]
    method = ["gear4", "gear6", "verlet"]
    precision = ["double", "float"]
    dt = 1e-3
    [run]
    t_end = 5.0
    sample_every = 0.5
    [observe]
    energy = true
    pulse = true
    front = true
    snapshots = [2.5])",
                           sets);
  scene.text += "\n# tests/kernels/test_chain_kernels.cpp: chain-model members set in code:";
  for (const std::string& name : models) scene.text += " " + name;
  const std::vector<MemberSpec> plain = scene.members;
  scene.members.clear();
  const int N = plain[0].grains;

  auto dimer = std::make_shared<GrainProfile>();  // masses 1, 0.5 and radii 50, 40 alternating
  for (int i = 0; i < N; ++i) dimer->mass.push_back(i % 2 ? 0.5 : 1.0), dimer->radius.push_back(i % 2 ? 40.0 : 50.0);
  dimer->summary = "dimer";
  auto bump = std::make_shared<InitialState>();  // a smooth displacement near the top, at rest
  for (int i = 0; i < N; ++i) bump->displacement.push_back(0.02 * std::exp(-std::pow((i - 30) / 5.0, 2)));
  bump->velocity.assign(N, 0.0);

  for (const MemberSpec& base : plain) {
    auto add = [&](const std::string& name, auto&& change) {
      if (!models.empty() && std::find(models.begin(), models.end(), name) == models.end()) return;
      MemberSpec m = base;
      change(m);
      scene.members.push_back(m);
    };
    add("toda", [&](MemberSpec& m) {  // from a given state, free bottom
      m.lattice.potential = Potential::Toda, m.lattice.a = 10.0, m.lattice.b = 10.0;
      m.v_i = 0, m.initial = bump, m.bottom = End::Free;
    });
    add("fput", [&](MemberSpec& m) {  // kicked between two walls
      m.lattice.potential = Potential::Fput, m.lattice.k1 = 100.0, m.lattice.k2 = 50.0, m.lattice.k3 = 100.0;
      m.top = End::Wall;
    });
    add("morse",
        [&](MemberSpec& m) { m.lattice.potential = Potential::Morse, m.lattice.depth = 2.0, m.lattice.alpha = 5.0; });
    add("lennard_jones", [&](MemberSpec& m) {
      m.lattice.potential = Potential::LennardJones, m.lattice.epsilon = 1.5, m.lattice.spacing = 1.04;
    });
    add("ring", [&](MemberSpec& m) {  // of FPUT bonds
      m.lattice.potential = Potential::Fput, m.lattice.k1 = 100.0, m.lattice.k3 = 200.0;
      m.top = m.bottom = End::Periodic;
    });
    add("dimer_gravity", [&](MemberSpec& m) { m.profile = dimer, m.gravity = 1.0; });  // Hertz, per-grain masses
    add("dimer_general", [&](MemberSpec& m) { m.profile = dimer, m.p = 1.37; });       // the general law
    add("dimer_general_gravity", [&](MemberSpec& m) { m.profile = dimer, m.p = 1.37, m.gravity = 1.0; });
    // Uniform chains of every law's family, precompressed (gravity) and free.
    for (const auto& [law, p] : std::vector<std::pair<std::string, double>>{
             {"hertz", 1.5}, {"linear", 1.0}, {"quadratic", 2.0}, {"five_halves", 2.5}, {"general", 1.37}}) {
      add(law + "_gravity", [&, p = p](MemberSpec& m) { m.p = p, m.gravity = 1.0; });
      if (law != "hertz") add(law, [&, p = p](MemberSpec& m) { m.p = p; });  // hertz: the plain member
    }
    add("striker_gravity", [&](MemberSpec& m) {
      m.v_i = 0, m.gravity = 1.0;
      m.striker.present = true, m.striker.mass = 0.7, m.striker.velocity = 0.2, m.striker.radius = 45.0;
    });
    add("striker_dimer", [&](MemberSpec& m) {  // horizontal
      m.v_i = 0, m.profile = dimer;
      m.striker.present = true, m.striker.mass = 2.0, m.striker.velocity = 0.2, m.striker.radius = 50.0;
    });
    // Driven ([drive]): a force on two grains of a kicked Hertz chain (its observers after the
    // drive's term), and the walls of FPUT chains moved, the top one and the floor.
    auto drive = [](MemberSpec& m, DriveKind kind, double amplitude) {
      m.drives.resize(1);
      DriveSpec& d = m.drives[0];
      d.kind = kind, d.amplitude = amplitude, d.period = 0.8, d.ramp = 0.3;
    };
    static const auto driven = std::make_shared<const std::vector<int>>(std::vector<int>{0, 49});
    add("driven_grains", [&](MemberSpec& m) {
      drive(m, DriveKind::Force, 2.0);
      m.drives[0].grains = driven, m.drives[0].start = 0.5;
    });
    add("driven_top", [&](MemberSpec& m) {
      m.lattice.potential = Potential::Fput, m.lattice.k1 = 100.0, m.lattice.k2 = 50.0, m.lattice.k3 = 100.0;
      m.top = End::Wall;
      drive(m, DriveKind::TopWall, 0.01);
    });
    add("driven_floor", [&](MemberSpec& m) {
      m.lattice.potential = Potential::Fput, m.lattice.k1 = 100.0, m.lattice.k2 = 50.0, m.lattice.k3 = 100.0;
      drive(m, DriveKind::BottomWall, 0.01);
      m.drives[0].end = 3.0;
    });
    // Several drives ([[drive]]): both walls moved, a force on two grains and a cosine on every
    // grain, switched on late (each its own slots of work and power, grain 1 under two forces).
    static const auto top_two = std::make_shared<const std::vector<int>>(std::vector<int>{0, 1});
    add("driven_many", [&](MemberSpec& m) {
      m.lattice.potential = Potential::Fput, m.lattice.k1 = 100.0, m.lattice.k2 = 50.0, m.lattice.k3 = 100.0;
      m.top = End::Wall;
      drive(m, DriveKind::TopWall, 0.01);
      m.drives.resize(4, m.drives[0]);
      m.drives[1].kind = DriveKind::BottomWall, m.drives[1].period = 0.6, m.drives[1].end = 3.0;
      m.drives[2].kind = DriveKind::Force, m.drives[2].grains = top_two, m.drives[2].amplitude = 1.0;
      m.drives[3].kind = DriveKind::Force, m.drives[3].amplitude = 0.5, m.drives[3].cosine = true;
      m.drives[3].start = 0.5, m.drives[3].absolute_phase = true;
    });
    // Losses ([damping]), Gear steps only (the scene refuses Verlet for them): the lossy Hertz
    // and general-law contacts (LossyContact) and the lossy bonds (LossyBond), a ring's included.
    if (base.method == Method::Verlet) continue;
    add("lossy_hertz", [&](MemberSpec& m) {
      m.gravity = 1.0, m.damping.onsite = 0.05, m.damping.contact = 0.05, m.damping.kuwabara_kono = 0.5;
    });
    add("lossy_hertz_free", [&](MemberSpec& m) {  // horizontal: the free contact's variant
      m.damping.onsite = 0.05, m.damping.contact = 0.05, m.damping.kuwabara_kono = 0.5;
    });
    add("lossy_general", [&](MemberSpec& m) { m.profile = dimer, m.p = 1.37, m.damping.contact = 0.1; });
    add("lossy_general_gravity", [&](MemberSpec& m) {
      m.profile = dimer, m.p = 1.37, m.gravity = 1.0, m.damping.contact = 0.1, m.damping.onsite = 0.02;
    });
    add("lossy_toda", [&](MemberSpec& m) {
      m.lattice.potential = Potential::Toda, m.lattice.a = 10.0, m.lattice.b = 10.0;
      m.damping.onsite = 0.05, m.damping.contact = 0.1;
    });
    add("lossy_morse", [&](MemberSpec& m) {
      m.lattice.potential = Potential::Morse, m.lattice.depth = 2.0, m.lattice.alpha = 5.0;
      m.damping.contact = 0.1;
    });
    add("lossy_lennard_jones", [&](MemberSpec& m) {
      m.lattice.potential = Potential::LennardJones, m.lattice.epsilon = 1.5, m.lattice.spacing = 1.04;
      m.damping.onsite = 0.05;
    });
    add("lossy_ring", [&](MemberSpec& m) {
      m.lattice.potential = Potential::Fput, m.lattice.k1 = 100.0, m.lattice.k3 = 200.0;
      m.top = m.bottom = End::Periodic;
      m.damping.onsite = 0.1;
    });
  }
  return scene;
}

const std::vector<std::string> all_but_the_ring = {"toda",
                                                   "fput",
                                                   "morse",
                                                   "lennard_jones",
                                                   "dimer_gravity",
                                                   "dimer_general",
                                                   "striker_gravity",
                                                   "striker_dimer",
                                                   "driven_grains",
                                                   "driven_top",
                                                   "driven_floor",
                                                   "lossy_hertz",
                                                   "lossy_hertz_free",
                                                   "lossy_general",
                                                   "lossy_general_gravity",
                                                   "lossy_toda"};

// The device's two passes (run on the host), team scratch, and both: each must equal the fused
// host step on global rows, bitwise.
void require_step_paths_agree(const std::string& backend, const std::vector<std::string>& models) {
  const RunResults fused = run_scene_on(backend, members_built_on(chain_model_scene({}, models), {backend}));
  for (const auto& sets :
       std::vector<std::vector<std::string>>{{"run.fused_host_kernel=false"},
                                             {"run.team_scratch=\"on\""},
                                             {"run.team_scratch=\"on\"", "run.fused_host_kernel=false"}}) {
    const RunResults other = run_scene_on(backend, members_built_on(chain_model_scene(sets, models), {backend}));
    for (std::size_t m = 0; m < fused.member_count(); ++m)
      if (fused.status_code[m] != other.status_code[m])
        FAIL_CHECK("member " << m << ": " << fused.status_message[m] << " | " << sets.front() << ": "
                             << other.status_message[m]);
    INFO(backend << ": fused, global rows against " << sets.front()
                 << (sets.size() > 1 ? ", " + sets.back() : std::string()));
    chainsim::test::require_same(fused, other);
  }
}

}  // namespace

TEMPLATE_LIST_TEST_CASE(
    "chain models: lattice bonds and per-grain masses and strikers and walls and rings equal Serial bitwise",
    "[kernels][chain_models]", ExecutionSpaces) {
  const std::string backend = chainsim::test::backend_name<TestType>();
  const std::string reference = chainsim::test::backend_name<ReferenceSpace>();
  // (the families the reference space has kernels for: the cover on Serial beside OpenMP)
  const Scene scene = members_built_on(chain_model_scene(), {reference, backend});
  const RunResults& serial = chainsim::test::cached_run(reference, scene);
  REQUIRE(serial.member_count() == scene.members.size());
  for (std::size_t m = 0; m < serial.member_count(); ++m) {
    int found = 0;
    for (std::size_t i = 0; i < serial.peak_value.cols; ++i) found += std::isfinite(serial.peak_value(m, i));
    INFO("member " << m << ": " << serial.status_message[m] << ", " << found << " leading peaks");
    CHECK(serial.status_code[m] == int(Status::Ok));
    CHECK(found > 20);  // every member's signal went somewhere
  }
  if (!std::is_same<TestType, ReferenceSpace>::value) {
    INFO(backend << " against " << reference);
    chainsim::test::require_same(serial, run_scene_on(backend, scene));
  }
}

TEMPLATE_LIST_TEST_CASE("chain models: the fused step and the two passes and team scratch agree bitwise",
                        "[kernels][chain_models]", ExecutionSpaces) {
  require_step_paths_agree(chainsim::test::backend_name<TestType>(), all_but_the_ring);
}

// A ring's ghost column (grain N, the closing bond's partner of grain N - 1) lives in team
// scratch during a launch and must be written back: the probe reads the global one between
// launches (before 95428d6 it was stale, and every ring on a GPU was stopped as drifting).
TEMPLATE_LIST_TEST_CASE("chain models: a ring's step paths agree bitwise with team scratch included",
                        "[kernels][chain_models]", ExecutionSpaces) {
  require_step_paths_agree(chainsim::test::backend_name<TestType>(), {"ring", "lossy_ring"});
}

// Every family of the table has members here, so the cases above run each on every backend of
// the build that has its kernels (a family no test runs is dead code: the build's own space has
// all it builds, Serial the cover); `chainsim info` names each member's family.
TEST_CASE("chain models: every kernel family has members, and info names them", "[kernels][families]") {
  const std::string reference = chainsim::test::backend_name<ReferenceSpace>();
  const Scene all = chain_model_scene();
  REQUIRE(all.members.size() == 23 * 6 + 8 * 4);  // 23 models x 6, 8 lossy x 4 (no Verlet)
  const Scene scene = members_built_on(all, {reference});
  std::vector<int> count(kFamilyCount, 0);
  for (const MemberSpec& m : scene.members) {
    const int f = family_of(m, scene.run.grain_masses_always);
    REQUIRE(f >= 0);
    ++count[f];
  }
  std::vector<int> all_count(kFamilyCount, 0), built_count(kFamilyCount, 0);
  for (const MemberSpec& m : all.members) {
    ++all_count[family_of(m, all.run.grain_masses_always)];
    if (precision_built(m.precision)) ++built_count[family_of(m, all.run.grain_masses_always)];
  }
  for (int f = 0; f < kFamilyCount; ++f) {
    INFO(kFamilies[f].name);
    CHECK(all_count[f] >= (kFamilies[f].lossy ? 4 : 6));  // each method and precision the family takes
    CHECK(count[f] == (family_built(f, chainsim::test::role_of(reference)) ? built_count[f] : 0));
  }
  const RunResults& r = chainsim::test::cached_run(reference, scene);
  std::ostringstream os;
  print_info(r, os);
  std::istringstream lines(os.str());
  std::string line;
  std::size_t member = 0;
  while (std::getline(lines, line) && line.find("kernel family") == std::string::npos) {
  }
  const std::size_t column = line.find("kernel family");
  REQUIRE(column != std::string::npos);
  while (std::getline(lines, line) && member < scene.members.size()) {
    const std::string name = kFamilies[family_of(scene.members[member])].name;
    INFO("member " << member << ": " << line);
    CHECK(line.compare(column, name.size() + 1, name + " ") == 0);
    ++member;
  }
  CHECK(member == scene.members.size());
}

// Serial holds the kernels of CHAINSIM_HOST_SPACE_FAMILIES only (the cover and hertz_free by
// default): a Serial run of another family the build has is refused before any work, naming the
// option, where a missing kernel would otherwise leave its members unstepped.
TEST_CASE("a Serial run of a family Serial has no kernels for is refused, naming the option", "[kernels][families]") {
  const Scene all = chain_model_scene();
  int missing = -1;
  for (int f = 0; f < kFamilyCount && missing < 0; ++f)
    if (family_built(f) && !family_built(f, SpaceRole::OtherHost)) missing = f;
  if (!CHAINSIM_KERNELS_ON_SERIAL || std::string(CHAINSIM_BACKEND_NAME) == "serial" || missing < 0)
    return;  // (Serial is the build's own space, or it has every family the build has)
  Scene scene = all;
  scene.members.clear();
  for (const MemberSpec& m : all.members)
    if (family_of(m, all.run.grain_masses_always) == missing && precision_built(m.precision))
      scene.members.push_back(m);
  REQUIRE(!scene.members.empty());
  INFO("family " << kFamilies[missing].name);
  CHECK_THROWS_WITH(run_scene_on("serial", scene),
                    Catch::Matchers::Contains(std::string("no kernels for the '") + kFamilies[missing].name) &&
                        Catch::Matchers::Contains("CHAINSIM_HOST_SPACE_FAMILIES"));
  CHECK_NOTHROW(run_scene_on(CHAINSIM_BACKEND_NAME, scene));  // the build's own space has it
}

// A build of one precision (-DCHAINSIM_PRECISIONS=double, as CI's Kokkos 3.4 build) refuses a
// member in the other before any work, naming the member, the key and the option.
TEST_CASE("a member in a precision the build has no kernels for is refused, naming the option", "[kernels][families]") {
  for (const Precision missing : {Precision::Double, Precision::Float}) {
    if (precision_built(missing)) continue;  // (a build of both precisions has nothing to refuse)
    Scene scene = members_built_on(chain_model_scene(), {CHAINSIM_BACKEND_NAME});
    REQUIRE(scene.members.size() >= 2);
    scene.members.resize(2);
    scene.members[1].precision = missing;
    const char* name = missing == Precision::Float ? "float" : "double";
    CHECK_THROWS_WITH(run_scene_on(CHAINSIM_BACKEND_NAME, scene),
                      Catch::Matchers::Contains(std::string("member 1: integrator.precision = \"") + name) &&
                          Catch::Matchers::Contains("-DCHAINSIM_PRECISIONS=double,float"));
    scene.members.resize(1);
    CHECK_NOTHROW(run_scene_on(CHAINSIM_BACKEND_NAME, scene));
  }
}
