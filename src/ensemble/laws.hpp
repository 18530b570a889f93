// The host's choice of a member's kernel path: which force law specialisation an exponent takes,
// and the name that choice has in output files and benchmark tables.
#pragma once

#include "kernels/force_law.hpp"

namespace chainsim {

// The fast path for an exponent, when there is one; exact comparisons on purpose.
inline ForceLaw law_for_exponent(double p) {
  if (p == 1.0) return ForceLaw::Linear;
  if (p == 1.5) return ForceLaw::Hertz;
  if (p == 2.0) return ForceLaw::Quadratic;
  if (p == 2.5) return ForceLaw::FiveHalves;
  return ForceLaw::General;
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

}  // namespace chainsim
