// The morse lattice bond (lattice_law.hpp says what force(d, k) is and gives k), in a header
// of its own: a kernel family's unit includes only its bond, so an edit here recompiles only its
// families.
#pragma once

#include "../families.hpp"
#include "../fast_math.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace bond {

struct Morse {
  static constexpr BondKind kind = BondKind::Morse;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    const Real e = fast::expm1_in_loop(k[1] * d);
    return k[0] * (Real(1) + e) * e;
  }
};

}  // namespace bond

template <>
struct BondType<BondKind::Morse> {
  using type = bond::Morse;
};

}  // namespace chainsim
