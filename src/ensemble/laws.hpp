// The host's choice of a member's kernel: its family in kernels/families.hpp (from its force
// law's exponent, lattice bond, precompression, masses and losses), and the names those choices
// have in output files and benchmark tables.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <utility>

#include "chainsim_families.hpp"
#include "kernels/families.hpp"
#include "model/chain.hpp"
#include "model/scene.hpp"

namespace chainsim {

// The fast path for an exponent, when there is one; exact comparisons on purpose.
inline ForceLaw law_for_exponent(double p) {
  if (p == 1.0) return ForceLaw::Linear;
  if (p == 1.5) return ForceLaw::Hertz;
  if (p == 2.0) return ForceLaw::Quadratic;
  if (p == 2.5) return ForceLaw::FiveHalves;
  return ForceLaw::General;
}

inline BondKind bond_for(const MemberSpec& m) {
  switch (m.lattice.potential) {
    case Potential::Fput:
      return BondKind::Fput;
    case Potential::Toda:
      return BondKind::Toda;
    case Potential::Morse:
      return BondKind::Morse;
    case Potential::LennardJones:
      return BondKind::LennardJones;
    default:
      return BondKind::None;
  }
}

// A member's kernel family (an index of kFamilies), as the table has it: a fast exponent
// without a family for its masses or losses takes the general law's. grain_masses_always puts
// every member on per-grain masses (run.grain_masses_always, for checks). -1: none (a lossy
// member stepped by Verlet, which the scene refuses).
inline int family_of(const MemberSpec& m, bool grain_masses_always = false) {
  const BondKind bond = bond_for(m);
  const bool lossy = m.damping.any(), grains = needs_grain_masses(m) || grain_masses_always;
  const int precompressed = bond == BondKind::None && (m.gravity > 0 || m.precompression > 0);
  const int f = find_family(bond == BondKind::None ? law_for_exponent(m.p) : ForceLaw::General, bond, precompressed,
                            grains, lossy);
  return f >= 0 || bond != BondKind::None ? f : find_family(ForceLaw::General, bond, precompressed, grains, lossy);
}

// Which of the build's lists a space's kernels come from: its own execution space's
// (CHAINSIM_FAMILIES) or that of the other host spaces of its Kokkos (Serial beside OpenMP, for the
// tests and the bench: CHAINSIM_HOST_SPACE_FAMILIES). chainsim_families.hpp is generated.
enum class SpaceRole { Own, OtherHost };

// Whether this build compiles family F on a space of that role.
constexpr bool family_built(int f, SpaceRole role = SpaceRole::Own) {
  for (const char* const* name = role == SpaceRole::Own ? kBuiltFamilies : kHostSpaceFamilies; *name; ++name)
    if (same_name(*name, kFamilies[f].name)) return true;
  return false;
}

// The one line that refuses a member of family F in a build without it.
inline std::string family_missing(int f, SpaceRole role = SpaceRole::Own) {
  const bool own = role == SpaceRole::Own;
  const std::string option = own ? "CHAINSIM_FAMILIES" : "CHAINSIM_HOST_SPACE_FAMILIES";
  const std::string value = own ? CHAINSIM_FAMILIES_OPTION : CHAINSIM_HOST_SPACE_FAMILIES_OPTION;
  const std::string where = own ? "" : " on its other host spaces (Serial)";
  return std::string("this chainsim has no kernels for the '") + kFamilies[f].name + "' family" + where +
         " (built with " + option + "=" + value + "): configure with -D" + option + "=all or add " + kFamilies[f].name;
}

// Whether this build compiles its kernels in that precision (CHAINSIM_PRECISIONS).
constexpr bool precision_built(Precision p) { return kBuiltPrecisions[int(p)]; }

// The one line that refuses a member in precision P in a build without its kernels.
inline std::string precision_missing(Precision p) {
  const char* name = p == Precision::Float ? "float" : "double";
  return std::string("integrator.precision = \"") + name + "\": this chainsim has no " + name +
         " kernels (built with CHAINSIM_PRECISIONS=" + CHAINSIM_PRECISIONS_OPTION +
         "): configure with -DCHAINSIM_PRECISIONS=double,float";
}

// Refuses (invalid_argument: exit 2, before any work) a scene with a member whose kernels this
// build leaves out on a space of that role (its family or its precision), naming the first such
// member and what it lacks.
inline void require_built_kernels(const Scene& scene, SpaceRole role = SpaceRole::Own) {
  for (std::size_t m = 0; m < scene.members.size(); ++m) {
    const int f = family_of(scene.members[m], scene.run.grain_masses_always);
    if (f >= 0 && !family_built(f, role))
      throw std::invalid_argument("member " + std::to_string(m) + ": " + family_missing(f, role));
    if (!precision_built(scene.members[m].precision))
      throw std::invalid_argument("member " + std::to_string(m) + ": " + precision_missing(scene.members[m].precision));
  }
}

// A member's law: its family's (the general law's where its exponent has no family of its own).
inline ForceLaw law_for(const MemberSpec& m) {
  const int f = family_of(m);
  return f >= 0 ? kFamilies[f].law : law_for_exponent(m.p);
}

// Calls fn(std::integral_constant<int, F>) for family F: the host's one dispatch on the table
// (batches launch their family's kernel, the initial state takes its contact's forces).
template <class Fn, int... F>
void with_family(int family, Fn&& fn, std::integer_sequence<int, F...>) {
  ((family == F ? (fn(std::integral_constant<int, F>{}), 0) : 0), ...);
}
template <class Fn>
void with_family(int family, Fn&& fn) {
  with_family(family, fn, std::make_integer_sequence<int, kFamilyCount>{});
}

// Calls fn(double()) or fn(float()) for precision P where this build has its kernels, nothing
// where it has not (require_built_kernels refuses such a member before any work).
template <class Fn>
void with_precision(Precision p, Fn&& fn) {
  if constexpr (precision_built(Precision::Double))
    if (p == Precision::Double) fn(double());
  if constexpr (precision_built(Precision::Float))
    if (p == Precision::Float) fn(float());
}

// The bond's parameters in the form its force takes (kernels/lattice_law.hpp).
inline std::array<double, 3> bond_parameters(const MemberSpec& m) {
  const LatticeSpec& l = m.lattice;
  switch (m.lattice.potential) {
    case Potential::Fput:
      return {l.k1, l.k2, l.k3};
    case Potential::Toda:
      return {l.a, l.b, 0};
    case Potential::Morse:
      return {2 * l.depth * l.alpha, l.alpha, 0};
    case Potential::LennardJones:
      return {12 * l.epsilon, l.spacing, 1 / l.spacing};
    default:
      return {0, 0, 0};
  }
}

// The law's name in output files (/members/law) and benchmark tables: the kernel path taken.
inline const char* law_name(ForceLaw law) {
  switch (law) {
    case ForceLaw::Linear: return "linear";
    case ForceLaw::Hertz: return "hertz";
    case ForceLaw::Quadratic: return "quadratic";
    case ForceLaw::FiveHalves: return "five_halves";
    default: return "general";
  }
}

// A member's /members/law: the contact law's path, or the lattice bond's name.
inline const char* law_name(const MemberSpec& m) {
  switch (bond_for(m)) {
    case BondKind::Fput:
      return "fput";
    case BondKind::Toda:
      return "toda";
    case BondKind::Morse:
      return "morse";
    case BondKind::LennardJones:
      return "lennard_jones";
    default:
      return law_name(law_for(m));
  }
}

}  // namespace chainsim
