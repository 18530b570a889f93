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
  // Free contacts: o^p, 0 for o <= 0. On the host fast::pow_positive (libm's pow kept the loop
  // scalar): exp(p log o) with log o carried in a double word, so that p log o keeps its bits
  // (rounded to working precision it would cost |p log o| eps / 2, 37 eps over overlaps 1e-15 ..
  // 1e3 at p 1.37): within 1.25 ulp against libm's 0.5, over overlaps 1e-300 .. 1e3 and p 0.5 .. 20
  // (tests/kernels/test_fast_math.cpp). GPUs keep their own pow (fast::pow_in_loop).
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real power(Real o, Real p) {
    return fast::pow_in_loop(o, p);
  }
};

}  // namespace law

template <>
struct LawType<ForceLaw::General> {
  using type = law::General;
};

}  // namespace chainsim
