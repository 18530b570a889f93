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
    const Real u1 = math::expm1(Real(-6) * math::log1p(-d * k[2]));  // (s / x)^6 - 1
    return k[0] * k[2] / (Real(1) - d * k[2]) * (Real(1) + u1) * u1;
  }
};

}  // namespace bond

template <>
struct BondType<BondKind::LennardJones> {
  using type = bond::LennardJones;
};

}  // namespace chainsim
