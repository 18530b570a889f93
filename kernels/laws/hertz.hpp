// The hertz contact law (force_law.hpp says what excess and power are), in a header of its
// own: a kernel family's unit includes only its law, so an edit here recompiles only its families.
#pragma once

#include "../families.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace law {

struct Hertz {  // p = 3/2: y s - 1 = x (1 + y / (1 + s)), s = sqrt(y), y = 1 + x
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real excess(Real x, Real) {
    const Real xc = x > Real(-1) ? x : Real(-1);
    const Real y = Real(1) + xc;
    const Real s = math::sqrt(y);
    return xc * (Real(1) + y / (Real(1) + s));
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real power(Real o, Real) {
    const Real oc = o > Real(0) ? o : Real(0);
    return oc * math::sqrt(oc);
  }
};

}  // namespace law

template <>
struct LawType<ForceLaw::Hertz> {
  using type = law::Hertz;
};

}  // namespace chainsim
