// The linear contact law (force_law.hpp says what excess and power are), in a header of its
// own: a kernel family's unit includes only its law, so an edit here recompiles only its families.
#pragma once

#include "../families.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace law {

struct Linear {
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real excess(Real x, Real) {
    return x > Real(-1) ? x : Real(-1);
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real power(Real o, Real) {
    return o > Real(0) ? o : Real(0);
  }
};

}  // namespace law

template <>
struct LawType<ForceLaw::Linear> {
  using type = law::Linear;
};

}  // namespace chainsim
