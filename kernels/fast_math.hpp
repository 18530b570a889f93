// A log1p / expm1 pair that host compilers vectorise, for the general-p force law
// (law::General). libm's scalar calls keep the force loop scalar (8e7 grain-steps/s per core
// against 3.5e8 with these, measured in chainsim bench); accuracy 3.5 eps (double) and 3.8 eps
// (float) on (1 + x)^p - 1, against 1 to 2 eps for libm.
//
// log1p: u = 1 + x split as 2^k m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(s),
// s = (m - 1) / (m + 1), plus the rounding u lost, (x - (u - 1)) / u. expm1: y = k ln2 + r,
// |r| <= ln2 / 2, Taylor series of expm1(r), 2^k (expm1(r) + 1) - 1 = 2^k expm1(r) + (2^k - 1).
//
// No selects or clamps in floating point: GCC sinks the work of a select's other arm into a
// branch, and then if-conversion refuses the branch (int <-> float conversions "could trap"
// under the default -ftrapping-math), so the loop stays scalar or computes the series once per
// arm (a clamp of expm1's input to constants: 3x slower, measured). Clamps are integer min/max.
#pragma once

#include <cstdint>
#include <type_traits>

#include "portability.hpp"

namespace chainsim::fast {

template <class Real> struct Bits;
template <> struct Bits<double> {
  using U = std::uint64_t;
  using I = std::int64_t;
  static constexpr int mantissa = 52;
  static constexpr U sqrt_half = 0x3fe6a09e667f3bcdULL, one = 0x3ff0000000000000ULL;
  static constexpr I bias = 1023;
  static constexpr double ln2_hi = 6.93147180369123816490e-01, ln2_lo = 1.90821492927058770002e-10;
  static constexpr double shift = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer
  static constexpr double exp_limit = 800;             // e^-800 is lost beside -1
};
template <> struct Bits<float> {
  using U = std::uint32_t;
  using I = std::int32_t;
  static constexpr int mantissa = 23;
  static constexpr U sqrt_half = 0x3f3504f3u, one = 0x3f800000u;
  static constexpr I bias = 127;
  static constexpr float ln2_hi = 0.693145751953125f, ln2_lo = 1.428606765330187045e-06f;
  static constexpr float shift = 12582912.0f;  // 1.5 * 2^23
  static constexpr float exp_limit = 110;
};

// Bit casts that compile on every backend (std::bit_cast is C++20).
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION typename Bits<Real>::U to_bits(Real r) {
  typename Bits<Real>::U u;
  __builtin_memcpy(&u, &r, sizeof r);
  return u;
}
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real from_bits(typename Bits<Real>::U u) {
  Real r;
  __builtin_memcpy(&r, &u, sizeof r);
  return r;
}

template <class T>
KOKKOS_FORCEINLINE_FUNCTION T int_min(T a, T b) { return a < b ? a : b; }
template <class T>
KOKKOS_FORCEINLINE_FUNCTION T int_max(T a, T b) { return a > b ? a : b; }

template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real log1p(Real x) {  // x >= -1, finite; x = -1 gives about -709 (float: -87)
  using B = Bits<Real>;
  using U = typename B::U;
  // u = 1 + x, at least the smallest normal number (an integer max: u >= 0 orders as its bits)
  const Real u = from_bits<Real>(int_max(to_bits(Real(1) + x), U(1) << B::mantissa));
  const Real lost = (x - (u - Real(1))) / u;
  const U shifted = to_bits(u) + (B::one - B::sqrt_half);
  const Real k = Real(typename B::I(shifted >> B::mantissa) - B::bias);
  const Real m = from_bits<Real>((shifted & ((U(1) << B::mantissa) - 1)) + B::sqrt_half);
  const Real f = m - Real(1);
  const Real s = f / (Real(2) + f), z = s * s;
  Real R;
  if constexpr (std::is_same<Real, double>::value)
    R = z * (2. / 3 + z * (2. / 5 + z * (2. / 7 + z * (2. / 9 + z * (2. / 11 + z * (2. / 13 + z * (2. / 15 +
        z * (2. / 17 + z * (2. / 19 + z * (2. / 21))))))))));
  else
    R = z * (2.f / 3 + z * (2.f / 5 + z * (2.f / 7 + z * (2.f / 9))));
  return k * B::ln2_hi + ((Real(2) * s + s * R) + (lost + k * B::ln2_lo));
}

// Guarded, over the whole range: e^y below the smallest normal number leaves exactly -1, above
// the largest +inf (k held to the exponents of normal numbers, r taken from it, grows em
// instead); a NaN stays NaN, or (sign bit set) gives -1, the state it came from being NaN already.
// Unguarded (excess_power, 17% faster: the clamp and a conversion less): the same within the
// range and below it down to y = -1e21, finite garbage above e^y = 1e308.
template <class Real, bool Guarded = true>
KOKKOS_FORCEINLINE_FUNCTION Real expm1(Real y) {
  using B = Bits<Real>;
  using U = typename B::U;
  using I = typename B::I;
  // y >= -exp_limit, where the series below stays finite: negative floats order as their
  // magnitudes in the bits (unsigned), positive ones below every negative one.
  const Real yc = Guarded ? from_bits<Real>(int_min(to_bits(y), to_bits(Real(-B::exp_limit)))) : y;
  const Real k_near = (yc * Real(1.4426950408889634) + B::shift) - B::shift;  // nearest integer
  const I ki = int_min(int_max(I(k_near), I(1 - B::bias)), I(B::bias));       // 2^k stays a normal number
  const Real k = Guarded ? Real(ki) : k_near;
  const Real r = (yc - k * B::ln2_hi) - k * B::ln2_lo;
  Real q;
  if constexpr (std::is_same<Real, double>::value)
    q = 1. / 2 + r * (1. / 6 + r * (1. / 24 + r * (1. / 120 + r * (1. / 720 + r * (1. / 5040 + r * (1. / 40320 +
        r * (1. / 362880 + r * (1. / 3628800 + r * (1. / 39916800 + r * (1. / 479001600 + r * (1. / 6227020800 +
        r * (1. / 87178291200))))))))))));
  else
    q = 1.f / 2 + r * (1.f / 6 + r * (1.f / 24 + r * (1.f / 120 + r * (1.f / 720 + r * (1.f / 5040)))));
  const Real em = r + r * r * q;
  const Real two_k = from_bits<Real>(U(ki + B::bias) << B::mantissa);
  return two_k * em + (two_k - Real(1));
}

// expm1 in a force loop: the one above from host compilers (libm's call would keep the loop
// scalar), the device's own on GPUs (vector-wide there already, and within 1 ulp).
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real expm1_in_loop(Real y) {
#ifdef CHAINSIM_DEVICE_PASS
  return math::expm1(y);
#else
  return expm1(y);
#endif
}

// (1 + x)^p - 1 for p > 0, exactly -1 for x <= -1 (a separated contact), branch-free.
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real excess_power(Real x, Real p) {
  using U = typename Bits<Real>::U;
  // Negative floats order like their magnitudes in the bits: x <= -1 (and -inf) exactly when
  // bits(x) >= bits(-1) as unsigned. The min maps them to -1; the blend makes the result exactly
  // -1 there whatever p (expm1(p * -709) alone rounds to -1 only for p >= 0.09).
  const U minus_one = to_bits(Real(-1)), xb = to_bits(x);
  const U separated = U(0) - U(xb >= minus_one);  // all ones or zero
  const Real e = expm1<Real, false>(p * log1p(from_bits<Real>(int_min(xb, minus_one))));
  return from_bits<Real>((to_bits(e) & ~separated) | (minus_one & separated));
}

}  // namespace chainsim::fast
