// [chain]'s potential, ends and stiffness, and the sections beyond the paper's chain read once
// (read_models) and joined into each member (finish_member).
#include <fmt/format.h>

#include <cmath>

#include "model/scene_sections.hpp"

namespace chainsim {
namespace detail {
namespace {

End end_of(const Reader& read, const std::string& key, const std::string& fallback) {
  const std::string s = read.string("chain", key, fallback);
  if (s == "free") return End::Free;
  if (s == "wall") return End::Wall;
  if (s == "periodic") return End::Periodic;
  fail("chain." + key, "\"" + s + "\"", "must be \"free\", \"wall\" or \"periodic\"");
}

// The spacing of every Lennard-Jones bond at t = 0 must lie outside the core, where the force
// is ~1e4 epsilon / spacing and dt = "auto" would be meaningless: above 0.8 of the rest spacing.
void check_lennard_jones_start(const MemberSpec& m) {
  if (m.lattice.potential != Potential::LennardJones || !m.initial) return;
  const std::vector<double>& psi = m.initial->displacement;  // positive downward
  const double s = m.lattice.spacing;
  auto check = [&](double d, const std::string& bond) {
    if (!(d > 0.8 * s))
      fail("initial", "",
           fmt::format("the bond {} starts at spacing d = {:.6g} <= 0.8 chain.lennard_jones.spacing = {}: inside the "
                       "Lennard-Jones core ({})",
                       bond, d, s, m.initial->summary));
  };
  const int n = m.grains;
  for (int i = 0; i + 1 < n; ++i) check(s - (psi[i] - psi[i + 1]), fmt::format("of grains {} and {}", i + 1, i + 2));
  if (m.top == End::Wall) check(s + psi[0], "of the top wall and grain 1");
  if (m.bottom == End::Wall) check(s - psi[n - 1], fmt::format("of grain {} and the bottom wall", n));
  if (m.bottom == End::Periodic) check(s - (psi[n - 1] - psi[0]), fmt::format("of grain {} and grain 1 (the ring)", n));
}

}  // namespace

double material_hertz_b(const Reader& read) {
  for (const char* key : {"radius", "young", "poisson"})
    if (!read.find("chain.material", key))
      fail(std::string("chain.material.") + key, "", "missing: [chain.material] needs radius, young and poisson");
  const double radius = read.number("chain.material", "radius", NAN);
  const double young = read.number("chain.material", "young", NAN);
  const double poisson = read.number("chain.material", "poisson", NAN);
  if (!(radius > 0) || !std::isfinite(radius))
    fail("chain.material.radius", read.text("chain.material", "radius", radius), "must be a finite number > 0");
  if (!(young > 0) || !std::isfinite(young))
    fail("chain.material.young", read.text("chain.material", "young", young), "must be a finite number > 0");
  if (!(poisson > -1 && poisson < 0.5))
    fail("chain.material.poisson", read.text("chain.material", "poisson", poisson), "must lie in (-1, 0.5)");
  const double D = 1.5 * (1 - poisson * poisson) / young;
  const double b = 2.0 / (5.0 * D) * std::sqrt(radius / 2.0);
  if (!std::isfinite(b) || !(b > 0))
    fail("chain.material", "",
         fmt::format("radius {}, young {} and poisson {} give b = {}: not a finite number > 0", radius, young, poisson,
                     b));
  return b;
}

Models read_models(const Reader& read, bool kick_given, const SceneFiles& files) {
  Models md;
  const std::string potential = read.string("chain", "potential", "power_law");
  const std::pair<const char*, Potential> names[] = {{"power_law", Potential::PowerLaw},
                                                     {"fput", Potential::Fput},
                                                     {"toda", Potential::Toda},
                                                     {"morse", Potential::Morse},
                                                     {"lennard_jones", Potential::LennardJones}};
  bool known = false;
  for (const auto& [n, p] : names)
    if (potential == n) md.potential = p, known = true;
  if (!known)
    fail("chain.potential", "\"" + potential + "\"",
         "must be \"power_law\", \"fput\", \"toda\", \"morse\" or \"lennard_jones\"");
  for (const auto& [n, p] : names)
    if (p != Potential::PowerLaw && p != md.potential && read.table(std::string("chain.") + n))
      fail(std::string("chain.") + n, "",
           fmt::format("given, but chain.potential = \"{}\": give the table of the chosen potential", potential));
  const std::pair<const char*, std::vector<const char*>> required[] = {
      {"toda", {"a", "b"}}, {"morse", {"depth", "alpha"}}, {"lennard_jones", {"epsilon"}}};
  for (const auto& [n, keys] : required)
    if (potential == n)
      for (const char* k : keys)
        if (!read.find(std::string("chain.") + n, k))
          fail(fmt::format("chain.{}.{}", n, k), "",
               fmt::format("missing: chain.potential = \"{}\" needs it", potential));
  // A lattice chain's ends are free unless given: a wall is what a user asks for (a power-law
  // chain's bottom is its floor).
  const bool lattice = md.potential != Potential::PowerLaw;
  md.top = end_of(read, "top", "free");
  md.bottom = end_of(read, "bottom", lattice ? "free" : "wall");

  md.has_profile = read.table("chain.profile") != nullptr;
  if (md.has_profile) read_profile(read, md.profile, files);
  md.has_initial = read.table("initial") != nullptr;
  if (md.has_initial) md.initial = read_initial(read, md.warnings, files);
  read_onsite_table(read, md.onsite);
  if (const toml::node* g = read.find("damping", "onsite_grains")) {
    md.onsite_grains = grain_list("damping.onsite_grains", *g);
    if (!read.find("damping", "onsite"))
      fail("damping.onsite_grains", repr(*g), "names the grains of damping.onsite, which is missing");
  }
  read_drive(read, md);
  md.has_striker = read.table("striker") != nullptr;
  if (md.has_striker && read.table("kick"))
    fail("striker", "", "give [kick] or [striker], not both: the striker replaces the kick");
  if (md.has_striker && !read.find("striker", "velocity")) fail("striker.velocity", "", "missing: the striker's speed");
  if (!md.has_striker && !md.has_initial && !kick_given && !md.any_drive())
    fail("kick.v_i", "",
         "missing: the kick velocity of the top grain (or a [striker], an [initial] state or a [drive])");
  return md;
}

void finish_member(Draft& m, Models& md, const KeyText& text) {
  m.lattice.potential = md.potential;
  m.top = md.top, m.bottom = md.bottom;
  if (md.potential == Potential::Fput && m.lattice.k1 == 0) m.lattice.k1 = 1;  // the default: harmonic, k = 1
  if (md.potential == Potential::LennardJones && m.lattice.spacing == 0)
    fail("chain.lennard_jones.spacing", "",
         "missing: the bond's rest spacing s, where V(d) = epsilon ((s/d)^12 - 2 (s/d)^6 + 1) has its minimum "
         "(chain.diameter is not taken for it)");
  m.striker.present = md.has_striker;
  if (!m.striker_mass_given) m.striker.mass = m.mass;
  if (!m.striker_radius_given) m.striker.radius = m.diameter / 2;
  const bool lattice = md.potential != Potential::PowerLaw, vertical = m.gravity > 0;
  const std::string gravity = text("chain.gravity", m.gravity);
  if ((m.top == End::Periodic) != (m.bottom == End::Periodic))
    fail(m.top == End::Periodic ? "chain.top" : "chain.bottom", "\"periodic\"",
         "periodic closes the chain into a ring: give it for both chain.top and chain.bottom");
  if (m.top == End::Periodic && vertical)
    fail("chain.gravity", gravity, "a ring has no floor: periodic ends need chain.gravity = 0");
  if (m.striker.present && m.top != End::Free)
    fail("chain.top", m.top == End::Wall ? "\"wall\"" : "\"periodic\"",
         "the [striker] comes onto grain 1 from above: it needs chain.top = \"free\" (it would pass through a top "
         "wall; a ring has no top)");
  if (m.precompression > 0 && vertical)
    fail("chain.precompression", text("chain.precompression", m.precompression),
         fmt::format(
             "a static force F0 is for horizontal chains (chain.gravity = {}: the weights precompress a vertical "
             "one); set chain.gravity = 0",
             gravity));
  if (lattice && vertical)
    fail("chain.potential", text("chain.potential", 0),
         fmt::format("lattice chains are horizontal here: set chain.gravity = 0 (it is {})", gravity));
  if (!lattice && vertical && m.top == End::Wall)
    fail("chain.top", "\"wall\"",
         "a wall on top of a vertical (chain.gravity > 0) power-law chain is not supported yet");
  if (!lattice && vertical && m.bottom == End::Free)
    fail("chain.bottom", "\"free\"",
         fmt::format("nothing holds a vertical chain up (chain.gravity = {}): a free bottom needs "
                     "chain.gravity = 0",
                     gravity));
  if (md.has_profile) {
    auto& slot = md.profiles[{m.grains, m.diameter, m.mass, m.taper}];
    if (!slot) slot = make_profile(md.profile, m.grains, m.diameter, m.mass, m.taper);
    m.profile = slot;
  }
  if (md.has_initial) {
    auto& slot = md.initials[m.grains];
    if (!slot) slot = make_initial(md.initial, m.grains);
    m.initial = slot;
  }
  check_lennard_jones_start(m);
  check_damping(m, md);
  check_drive(m, md);
}

}  // namespace detail
}  // namespace chainsim
