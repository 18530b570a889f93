// The contact variants and the masses of the advance kernel (kernels/advance.hpp), as
// compile-time types, and each kernel family of kernels/families.hpp as one contact and one
// masses type (Family<F>). The laws and bonds are not included: a family's unit includes its own
// (kernels/laws/, kernels/bonds/), host code all of them (force_law.hpp, lattice_law.hpp).
#pragma once

#include <type_traits>

#include "families.hpp"
#include "portability.hpp"

namespace chainsim {

namespace law {
struct General;  // a bond's striker contact (laws/general.hpp, which a bond family's unit includes)
}  // namespace law

// The force of a contact from its predicted compression delta, as a compile-time variant:
//   compression(delta, inverse_scale)  the law's argument x: delta / delta0 precompressed, else
//                                      delta itself (the pulse observer records it)
//   force(x, force_scale, p, k)        the force, scaled by the contact table's force_scale
// A one-sided power law, precompressed (the excess over the static force) or free.
template <class Law, bool Precompressed>
struct PowerLawContact {
  static constexpr bool precompressed = Precompressed, power_law = true, lossy = false;
  using striker_law = Law;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real compression(Real delta, Real inverse_scale) {
    return Precompressed ? delta * inverse_scale : delta;
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real x, Real force_scale, Real p, const Real*) {
    if constexpr (Precompressed)
      return force_scale * Law::excess(x, p);
    else
      return force_scale * Law::power(x, p);
  }
};

// A two-sided lattice bond (lattice_law.hpp); force_scale is 1, or 0 for the bond to a free end.
template <class Bond>
struct BondContact {
  static constexpr bool precompressed = false, power_law = false, lossy = false;
  using striker_law = law::General;  // a striker's contact (the scene offers none on lattice chains)
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real compression(Real delta, Real) {
    return delta;
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real x, Real force_scale, Real, const Real* k) {
    return force_scale * Bond::force(x, k);
  }
};

// A one-sided power-law contact with losses ([damping]): a dashpot gamma_c and the
// Kuwabara-Kono term gamma_kk overlap^(1/2), both times d(overlap)/dt, on the elastic force;
// elastic + dissipative never pulls (clamped where the sum would). Precompressed (the excess over
// the static force, x the compression over the static overlap delta0) or free (x the overlap), as
// PowerLawContact. force() and compression() serve the striker's contact, which stays elastic.
template <class Law, bool Precompressed>
struct LossyContact {
  static constexpr bool precompressed = Precompressed, power_law = true, lossy = true;
  using striker_law = Law;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real compression(Real delta, Real) {
    return delta;
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real force(Real x, Real force_scale, Real p, const Real*) {
    return force_scale * Law::power(x, p);
  }
  // The compression x: Delta / delta0 precompressed, else the overlap.
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real lossy_compression(Real delta, Real inv_scale) {
    return Precompressed ? delta * inv_scale : delta;
  }
  // The force the kernel takes (the excess over the static one where precompressed) from the
  // compression x and its rate (the overlap's d/dt times dt), delta0 the contact's static
  // overlap (precompressed: the overlap is delta0 (1 + x)); `power`: the rate of dissipation,
  // (f - f_elastic) d(overlap)/dt >= 0.
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real lossy_force(Real x, Real rate, Real force_scale, Real delta0, Real p,
                                                      Real gamma_c, Real gamma_kk, Real inverse_dt, Real& power,
                                                      const Real*) {
    const Real elastic = Precompressed ? force_scale * Law::excess(x, p) : force_scale * Law::power(x, p);
    const Real static_force = Precompressed ? force_scale : Real(0);
    const Real overlap = Precompressed ? (x + Real(1)) * delta0 : x;
    const Real speed = rate * inverse_dt;
    // force_scale 0: no contact (the free bottom's); at rest the speed is 0 and so is the dashpot. A
    // contact just touching and closing pushes already (a kick into a free chain, at t = 0). The
    // square root of the clamped overlap is the free Hertz law's own (one sqrt for both).
    const bool touching = (force_scale != Real(0)) & ((overlap > Real(0)) | ((overlap == Real(0)) & (speed > Real(0))));
    const Real overlap_c = overlap > Real(0) ? overlap : Real(0);
    const Real dashpot = touching ? (gamma_c + gamma_kk * math::sqrt(overlap_c)) * speed : Real(0);
    Real f = elastic + dashpot;
    if (static_force + f < Real(0)) f = -static_force;
    power = (f - elastic) * speed;
    return f;
  }
};

// A lattice bond with a dashpot ([damping] contact): gamma_c times the bond's rate of
// compression on the elastic force, two-sided as the bond is (no clamp); force_scale 0 (the bond to a
// free end) takes both away. BondContact's elastic force and compression, and the
// lossy interface of LossyContact; gamma_kk is the Hertz contact's (the scene refuses it here).
template <class Bond>
struct LossyBond : BondContact<Bond> {
  static constexpr bool lossy = true;
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real lossy_compression(Real delta, Real) {
    return delta;
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real lossy_force(Real x, Real rate, Real force_scale, Real, Real, Real gamma_c,
                                                      Real, Real inverse_dt, Real& power, const Real* k) {
    const Real speed = rate * inverse_dt, dashpot = force_scale * gamma_c * speed;
    power = dashpot * speed;
    return force_scale * Bond::force(x, k) + dashpot;
  }
};

// Grain masses as the corrector sees them: one per member (the paper's chain), or one per grain
// (a row of the batch's accel_scale table: profiles, lattice chains), or one per grain with the
// on-site drag -gamma_i v (the lossy kernel's).
struct UniformMass {
  static constexpr bool per_grain = false, damped = false;
};
struct GrainMasses {
  static constexpr bool per_grain = true, damped = false;
};
struct DampedMasses {
  static constexpr bool per_grain = true, damped = true;
};

// Whether a method steps family F: losses need a method for velocity-dependent forces.
template <int F, class Method>
inline constexpr bool family_takes = !kFamilies[F].lossy || Method::velocity_forces;

template <int F, bool Bond = kFamilies[F].bond != BondKind::None>
struct ContactOf {  // a lattice bond
  using Bond_ = typename BondType<kFamilies[F].bond>::type;
  using type = std::conditional_t<kFamilies[F].lossy, LossyBond<Bond_>, BondContact<Bond_>>;
};
template <int F>
struct ContactOf<F, false> {  // a one-sided power-law contact
  using Law = typename LawType<kFamilies[F].law>::type;
  using type = std::conditional_t<kFamilies[F].lossy, LossyContact<Law, kFamilies[F].precompressed == 1>,
                                  PowerLawContact<Law, kFamilies[F].precompressed == 1>>;
};

// Family F as the kernel takes it: its contact and masses types.
template <int F>
struct Family {
  static_assert(F >= 0 && F < kFamilyCount, "no such kernel family");
  static constexpr const char* name = kFamilies[F].name;
  using Contact = typename ContactOf<F>::type;
  using Masses = std::conditional_t<kFamilies[F].lossy, DampedMasses,
                                    std::conditional_t<kFamilies[F].grain_masses, GrainMasses, UniformMass>>;
};

}  // namespace chainsim
