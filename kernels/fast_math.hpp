// Elementary functions that host compilers vectorise, for the general-p force law (law::General)
// and the bonds. libm's scalar calls keep the force loop scalar (8e7 grain-steps/s per core
// against 3.5e8 with these, measured in chainsim bench). A log1p / expm1 pair for the
// precompressed law, accuracy 3.5 eps (double) and 3.8 eps (float) on (1 + x)^p - 1, against 1 to
// 2 eps for libm; pow_positive for the free law, o^p with log o in a double word (an FMA's exact
// product), within 1.25 ulp over o in [1e-300, 1e3] and p in (0, 20] against libm's 0.5.
//
// log1p: u = 1 + x split as 2^k m, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(s),
// s = (m - 1) / (m + 1), plus the rounding u lost, (x - (u - 1)) / u. expm1: y = k ln2 + r,
// |r| <= ln2 / 2, Taylor series of expm1(r), 2^k (expm1(r) + 1) - 1 = 2^k expm1(r) + (2^k - 1).
//
// No selects or clamps in floating point: GCC sinks the work of a select's other arm into a
// branch, and then if-conversion refuses the branch (int <-> float conversions "could trap"
// under the default -ftrapping-math), so the loop stays scalar or computes the series once per
// arm (a clamp of expm1's input to constants: 3x slower, measured). Clamps are integer min/max,
// selects bitwise blends of the bits with all-ones / all-zeros masks. Nor a product of a
// subnormal or one that underflows: each costs a microcode assist (4x the whole function).
#pragma once

#include <cmath>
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
  static constexpr double inv_ln2 = 1.4426950408889634;
  static constexpr U inf = 0x7ff0000000000000ULL, min_normal = U(1) << mantissa;
  static constexpr I scale_limit = 1100;  // k of 2^k held above e^y's range (k / 2 stays normal)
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
  static constexpr float inv_ln2 = 1.44269504f;
  static constexpr U inf = 0x7f800000u, min_normal = U(1) << mantissa;
  static constexpr I scale_limit = 170;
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

// (e^r - 1 - r) / r^2 for |r| <= ln2 / 2: its Taylor series 1/2! + r/3! + ..., in Horner's form,
// 13 terms in double (below 2^-53 relative), FloatTerms in float (expm1 takes 6; pow_positive 7,
// for its 1.25 ulp). Each coefficient is 1 / n! rounded once in Real, n! exact in Real.
template <int N>
struct Factorial {
  static constexpr long long value = N * Factorial<N - 1>::value;
};
template <>
struct Factorial<0> {
  static constexpr long long value = 1;
};

template <class Real, int FloatTerms, int J = 0>
KOKKOS_FORCEINLINE_FUNCTION Real exp_series(Real r) {
  constexpr int terms = std::is_same<Real, double>::value ? 13 : FloatTerms;
  constexpr Real c = Real(1) / Real(Factorial<J + 2>::value);
  if constexpr (J + 1 == terms)
    return c;
  else
    return c + r * exp_series<Real, FloatTerms, J + 1>(r);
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
  const Real em = r + r * r * exp_series<Real, 6>(r);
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

// a b + c rounded once (vfmadd under -march=native, and vectorised): the exact products below.
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real fused_multiply_add(Real a, Real b, Real c) {
#if KOKKOS_VERSION >= 30700
  return Kokkos::fma(a, b, c);
#else
  return std::fma(a, b, c);
#endif
}

// log o for o > 0 finite (normal or subnormal) as an unevaluated sum hi + lo, within about 2^-61
// (float 2^-32) where hi alone would be within 2^-53 |log o|: o = 2^k m, m in [sqrt(1/2),
// sqrt(2)), log m = 2 atanh(s) = 2 s + s R(s^2), s = f / (2 + f), f = m - 1 (exact). k ln2_hi is
// exact (ln2_hi has 21 trailing zero bits; float 9) and outweighs 2 s unless k = 0, so their sum's
// rounding is caught by a fast two-sum; s's own (one division, s = f / t rounded) by its residual
// f - s (t + t_lo), t + t_lo = 2 + f exactly. The tail s R, at most 0.0034, needs no extra bits.
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION void log_double_word(Real o, Real& hi, Real& lo) {
  using B = Bits<Real>;
  using U = typename B::U;
  using I = typename B::I;
  // A subnormal o is its bits (an integer) times 2^-(bias + mantissa - 1): converted as an integer
  // it is a normal number, without the microcode assist a product of a subnormal costs.
  const U ob = to_bits(o);
  const U tiny = U(0) - U(I(ob) < I(B::min_normal));
  const U sb = (to_bits(Real(I(ob))) & tiny) | (ob & ~tiny);
  const U shifted = sb + (B::one - B::sqrt_half);
  const Real k = Real(I(shifted >> B::mantissa) - B::bias - ((B::bias + B::mantissa - 1) & I(tiny)));
  const Real m = from_bits<Real>((shifted & ((U(1) << B::mantissa) - 1)) + B::sqrt_half);
  const Real f = m - Real(1);
  const Real t = Real(2) + f, t_lo = f - (t - Real(2));
  const Real inverse = Real(1) / t, s = f * inverse;
  const Real s_lo = (fused_multiply_add(-s, t, f) - s * t_lo) * inverse;
  const Real z = s * s;
  Real R;
  // clang-format off
  if constexpr (std::is_same<Real, double>::value)
    R = z * (2. / 3 + z * (2. / 5 + z * (2. / 7 + z * (2. / 9 + z * (2. / 11 + z * (2. / 13 + z * (2. / 15 +
        z * (2. / 17 + z * (2. / 19 + z * (2. / 21))))))))));
  else
    R = z * (2.f / 3 + z * (2.f / 5 + z * (2.f / 7 + z * (2.f / 9 + z * (2.f / 11)))));
  // clang-format on
  const Real a = k * B::ln2_hi, b = Real(2) * s;
  hi = a + b;
  lo = (b - (hi - a)) + (k * B::ln2_lo + (Real(2) * s_lo + s * R));
}

// o^p for o >= 0 and 0 < p <= 20 (the general law's free contact), branch-free and vectorisable.
// exp(p log o) with p log o rounded to working precision would cost |p log o| eps / 2 (37 eps at
// p 1.37 over overlaps 1e-15 .. 1e3; 370 eps where o^p nears the subnormals). Here log o is a
// double word (log_double_word), p log o = yh + yl with yl from an exact product (an FMA), and
// e^(yh + yl) = 2^k e^r, r = (yh - k ln2_hi) + (yl - k ln2_lo), the first difference exact, e^r a
// Taylor polynomial (|r| <= ln2 / 2), 2^k applied as 2^(k/2) 2^(k - k/2) so that a subnormal
// result is rounded once and +inf comes out above the range. Accuracy over o in [1e-300, 1e3]
// (float: from its smallest subnormal), p in [0.5, 20]: tests/kernels/test_fast_math.cpp (a
// smaller p only shrinks the error p log o carries). Every o <= 0 (-0 and a NaN with the sign bit
// included) gives exactly 0, +inf gives +inf, +NaN itself.
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real pow_positive(Real o, Real p) {
  using B = Bits<Real>;
  using U = typename B::U;
  using I = typename B::I;
  Real hi, lo;
  log_double_word(o, hi, lo);
  const Real yh = p * hi, yl = fused_multiply_add(p, hi, -yh) + p * lo;
  const Real k = (yh * B::inv_ln2 + B::shift) - B::shift;  // nearest integer
  const Real r = (yh - k * B::ln2_hi) + (yl - k * B::ln2_lo);
  const Real em = r + r * r * exp_series<Real, 7>(r);  // e^r - 1
  // 2^k (1 + em) < 2^(k + 1/2): for k < -(bias + mantissa) below half the smallest subnormal,
  // exactly 0. Those lanes compute with k = 0 and are masked: an underflowing product costs a
  // microcode assist (4x the whole function, measured), and a free chain's open contacts (o = 0)
  // land there.
  const I ki = int_min(I(k), I(B::scale_limit));
  const U zero = (U(0) - U(ki < -(B::bias + B::mantissa))) | (U(0) - U(I(to_bits(o)) <= 0));
  const I kc = ki & I(~zero), k1 = kc >> 1;
  const Real s1 = from_bits<Real>(U(k1 + B::bias) << B::mantissa);
  const Real s2 = from_bits<Real>(U(kc - k1 + B::bias) << B::mantissa);
  const U e = to_bits(fused_multiply_add(s1, em, s1) * s2);
  const U ob = to_bits(o), special = U(0) - U(I(ob) >= I(B::inf));
  return from_bits<Real>(((e & ~special) | (ob & special)) & ~zero);
}

// o^p in a force loop (o <= 0 gives 0): the one above from host compilers (libm's pow would keep
// the loop scalar), the device's own on GPUs (vector-wide there already, within 2 ulp).
template <class Real>
KOKKOS_FORCEINLINE_FUNCTION Real pow_in_loop(Real o, Real p) {
#ifdef CHAINSIM_DEVICE_PASS
  return o > Real(0) ? math::pow(o, p) : Real(0);
#else
  return pow_positive(o, p);
#endif
}

}  // namespace chainsim::fast
