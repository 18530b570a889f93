// The general contact law (force_law.hpp says what excess and power are), in a header of its
// own: a kernel family's unit includes only its law, so an edit here recompiles only its families.
#pragma once

#include "../families.hpp"
#include "../fast_math.hpp"
#include "../portability.hpp"

namespace chainsim {

namespace law {

struct General {  // any p > 0: expm1(p log1p(x))
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real excess(Real x, Real p) {
#ifdef CHAINSIM_DEVICE_PASS
    const Real xc = x > Real(-1) ? x : Real(-1);
    return math::expm1(p * math::log1p(xc));  // log1p(-1) = -inf gives exactly -1
#else
    return fast::excess_power(x, p);  // libm's calls would keep the host loop scalar
#endif
  }
  // Free contacts keep libm's pow: exp(p log o) vectorises too, but rounding p log o costs
  // |p log o| eps / 2 (37 eps over overlaps 1e-15 .. 1e3 at p 1.37, measured), pow 0.5 eps.
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real power(Real o, Real p) {
    return o > Real(0) ? math::pow(o, p) : Real(0);
  }
};

}  // namespace law

template <>
struct LawType<ForceLaw::General> {
  using type = law::General;
};

}  // namespace chainsim
