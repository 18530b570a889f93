// The lennard_jones lattice bond (lattice_law.hpp says what force(d, k) is and gives k), in a header
// of its own: a kernel family's unit includes only its bond, so an edit here recompiles only its
// families.
#pragma once

#include "../families.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace bond {

struct LennardJones {
  static constexpr BondKind kind = BondKind::LennardJones;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    // y = s / x = 1 / (1 - d / s); u = y^6 and u - 1 = (1 + e)^6 - 1 from e = y - 1 = (d / s) y,
    // exact to rounding at every compression (no cancellation), in one division and no exp/log.
    const Real y = Real(1) / (Real(1) - d * k[2]), e = d * k[2] * y;
    const Real u_minus_1 = e * (Real(6) + e * (Real(15) + e * (Real(20) + e * (Real(15) + e * (Real(6) + e)))));
    const Real y2 = y * y, u = y2 * y2 * y2;
    return k[0] * k[2] * y * u * u_minus_1;
  }
};

}  // namespace bond

template <>
struct BondType<BondKind::LennardJones> {
  using type = bond::LennardJones;
};

}  // namespace chainsim
