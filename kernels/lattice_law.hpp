// Two-sided lattice bonds between neighbours (Toda, FPUT, Morse, Lennard-Jones), beside the
// one-sided contact laws of force_law.hpp. Each gives the compressive force f(delta) = -V'(r) at
// r = -delta, delta the bond's compression (psi_i - psi_i+1, psi positive towards the bottom),
// so a bond at rest (delta = 0) has f = 0 exactly: undisturbed grains stay at bitwise zero force,
// as the active window needs. k[] holds the parameters in the form the force uses (made on the
// host, ensemble/laws.hpp):
//   fput  V = k1 r^2/2 + k2 r^3/3 + k3 r^4/4     f = k1 d - k2 d^2 + k3 d^3       k = {k1, k2, k3}
//   toda  V = (a/b)(exp(-b r) - 1 + b r)         f = a expm1(b d)                  k = {a, b}
//   morse V = D (1 - exp(-alpha r))^2            f = 2 D alpha e^(alpha d) expm1(alpha d)  k = {2 D alpha, alpha}
//   lj    V = eps ((s/x)^12 - 2 (s/x)^6 + 1)     f = (12 eps / x) u (u - 1), u = (s/x)^6, x = s - d
//                                                k = {12 eps, s, 1/s}
// expm1 and log1p keep the force accurate for tiny compressions (a kick of 1e-12).
#pragma once

#include "families.hpp"
#include "portability.hpp"

namespace chainsim {

namespace bond {

struct Fput {
  static constexpr BondKind kind = BondKind::Fput;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    return d * (k[0] + d * (k[2] * d - k[1]));
  }
};

struct Toda {
  static constexpr BondKind kind = BondKind::Toda;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    return k[0] * math::expm1(k[1] * d);
  }
};

struct Morse {
  static constexpr BondKind kind = BondKind::Morse;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    const Real e = math::expm1(k[1] * d);
    return k[0] * (Real(1) + e) * e;
  }
};

struct LennardJones {
  static constexpr BondKind kind = BondKind::LennardJones;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real d, const Real* k) {
    const Real u1 = math::expm1(Real(-6) * math::log1p(-d * k[2]));  // (s / x)^6 - 1
    return k[0] * k[2] / (Real(1) - d * k[2]) * (Real(1) + u1) * u1;
  }
};

}  // namespace bond

// The bond of a tag as a type (kernels/families.hpp); None has none.
template <BondKind B>
struct BondType;
template <>
struct BondType<BondKind::Fput> {
  using type = bond::Fput;
};
template <>
struct BondType<BondKind::Toda> {
  using type = bond::Toda;
};
template <>
struct BondType<BondKind::Morse> {
  using type = bond::Morse;
};
template <>
struct BondType<BondKind::LennardJones> {
  using type = bond::LennardJones;
};

}  // namespace chainsim
