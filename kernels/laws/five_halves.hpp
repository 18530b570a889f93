// The five_halves contact law (force_law.hpp says what excess and power are), in a header of its
// own: a kernel family's unit includes only its law, so an edit here recompiles only its families.
#pragma once

#include "../families.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace law {

struct FiveHalves {  // p = 5/2: y^2 s - 1 = x (2 + x) s + x / (1 + s)
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real excess(Real x, Real) {
    const Real xc = x > Real(-1) ? x : Real(-1);
    const Real s = math::sqrt(Real(1) + xc);
    return xc * ((Real(2) + xc) * s + Real(1) / (Real(1) + s));
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real power(Real o, Real) {
    const Real oc = o > Real(0) ? o : Real(0);
    return oc * oc * math::sqrt(oc);
  }
};

}  // namespace law

template <>
struct LawType<ForceLaw::FiveHalves> {
  using type = law::FiveHalves;
};

}  // namespace chainsim
