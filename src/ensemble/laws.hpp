// The host's choice of a member's kernel path: which force law specialisation an exponent takes,
// which lattice bond a member has, and the names those choices have in output files and
// benchmark tables.
#pragma once

#include <array>

#include "kernels/force_law.hpp"
#include "kernels/lattice_law.hpp"
#include "model/chain.hpp"

namespace chainsim {

// The fast path for an exponent, when there is one; exact comparisons on purpose.
inline ForceLaw law_for_exponent(double p) {
  if (p == 1.0) return ForceLaw::Linear;
  if (p == 1.5) return ForceLaw::Hertz;
  if (p == 2.0) return ForceLaw::Quadratic;
  if (p == 2.5) return ForceLaw::FiveHalves;
  return ForceLaw::General;
}

// A member's law: per-grain masses are compiled for Hertz and the general law only (a bounded
// kernel count, kernels/advance.hpp), so the other fast exponents take the general law there.
inline ForceLaw law_for(const MemberSpec& m) {
  const ForceLaw law = law_for_exponent(m.p);
  return needs_grain_masses(m) && law != ForceLaw::Hertz ? ForceLaw::General : law;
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

// Host code's dispatch on the tags (the initial state's forces): kernels' dispatch_law and
// dispatch_bond are device functions, and nvcc refuses a host lambda passed to one.
template <class F>
void with_law(ForceLaw tag, F&& f) {
  switch (tag) {
    case ForceLaw::Linear:
      f(law::Linear{});
      break;
    case ForceLaw::Hertz:
      f(law::Hertz{});
      break;
    case ForceLaw::Quadratic:
      f(law::Quadratic{});
      break;
    case ForceLaw::FiveHalves:
      f(law::FiveHalves{});
      break;
    default:
      f(law::General{});
      break;
  }
}
template <class F>
void with_bond(BondKind tag, F&& f) {
  switch (tag) {
    case BondKind::Toda:
      f(bond::Toda{});
      break;
    case BondKind::Morse:
      f(bond::Morse{});
      break;
    case BondKind::LennardJones:
      f(bond::LennardJones{});
      break;
    default:
      f(bond::Fput{});
      break;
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
