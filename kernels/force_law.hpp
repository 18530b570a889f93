// Contact force laws f = eta * overlap^p, written so that precision survives tiny kicks.
//
// A precompressed contact (gravity on) carries its static force f_eq = eta * delta^p. The
// kernel needs only the *excess* force f(delta + Delta) - f_eq; computing it as a difference of
// two large numbers loses everything at v_i = 1e-12 (Delta / delta ~ 1e-14). Instead, with
// x = Delta / delta, the excess is f_eq * ((1 + x)^p - 1), and each law below evaluates
// (1 + x)^p - 1 without cancellation. x <= -1 means the grains separate: the excess is -1,
// i.e. the contact force is exactly zero (one-sided contact).
//
// A free contact (gravity off, no precompression) has f = eta * max(overlap, 0)^p directly.
#pragma once

#include "families.hpp"
#include "fast_math.hpp"
#include "portability.hpp"

namespace chainsim {

namespace law {

// Each law: excess(x, p) = (1 + max(x, -1))^p - 1 and power(o, p) = max(o, 0)^p.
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

struct Quadratic {  // p = 2: y^2 - 1 = x (2 + x)
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real excess(Real x, Real) {
    const Real xc = x > Real(-1) ? x : Real(-1);
    return xc * (Real(2) + xc);
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real power(Real o, Real) {
    const Real oc = o > Real(0) ? o : Real(0);
    return oc * oc;
  }
};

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

// The law of a tag as a type (kernels/families.hpp names each family's law by its tag).
template <ForceLaw L>
struct LawType;
template <>
struct LawType<ForceLaw::Linear> {
  using type = law::Linear;
};
template <>
struct LawType<ForceLaw::Hertz> {
  using type = law::Hertz;
};
template <>
struct LawType<ForceLaw::Quadratic> {
  using type = law::Quadratic;
};
template <>
struct LawType<ForceLaw::FiveHalves> {
  using type = law::FiveHalves;
};
template <>
struct LawType<ForceLaw::General> {
  using type = law::General;
};

}  // namespace chainsim
