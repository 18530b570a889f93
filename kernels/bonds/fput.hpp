// The fput lattice bond (lattice_law.hpp says what force(d, k) is and gives k), in a header
// of its own: a kernel family's unit includes only its bond, so an edit here recompiles only its
// families.
#pragma once

#include "../families.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace bond {

struct Fput {
  static constexpr BondKind kind = BondKind::Fput;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    return d * (k[0] + d * (k[2] * d - k[1]));
  }
};

}  // namespace bond

template <>
struct BondType<BondKind::Fput> {
  using type = bond::Fput;
};

}  // namespace chainsim
