// Time integrators on scaled derivatives r_k = (d^k psi / dt^k) dt^k / k!, one grain at a time.
// Each is a compile-time variant with the same three operations, so one kernel serves all:
//   position_predicted(r)  psi at the new step, as the force evaluation needs it
//   predict(r)             advance the stored values before the force evaluation
//   correct(r, A)          fold in the new acceleration term A = a dt^2 / 2
#pragma once

#include "portability.hpp"

namespace chainsim {

namespace method {

// The paper's "third-order" Gear predictor-corrector: 4 values, corrector for a second-order
// equation whose force does not depend on velocity (Allen & Tildesley, Gear 1971).
struct Gear4 {
  static constexpr int values = 4;
  static constexpr const char* name = "gear4";
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real position_predicted(const Real* r) {
    return r[0] + r[1] + r[2] + r[3];
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static void predict(Real* r) {
    r[0] = r[0] + r[1] + r[2] + r[3];
    r[1] = r[1] + Real(2) * r[2] + Real(3) * r[3];
    r[2] = r[2] + Real(3) * r[3];
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static void correct(Real* r, Real accel_term) {
    const Real c = accel_term - r[2];
    r[0] += Real(1.0 / 6.0) * c;
    r[1] += Real(5.0 / 6.0) * c;
    r[2] = accel_term;
    r[3] += Real(1.0 / 3.0) * c;
  }
};

// Gear 6-value, fifth order.
struct Gear6 {
  static constexpr int values = 6;
  static constexpr const char* name = "gear6";
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real position_predicted(const Real* r) {
    return r[0] + r[1] + r[2] + r[3] + r[4] + r[5];
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static void predict(Real* r) {
    r[0] = r[0] + r[1] + r[2] + r[3] + r[4] + r[5];
    r[1] = r[1] + Real(2) * r[2] + Real(3) * r[3] + Real(4) * r[4] + Real(5) * r[5];
    r[2] = r[2] + Real(3) * r[3] + Real(6) * r[4] + Real(10) * r[5];
    r[3] = r[3] + Real(4) * r[4] + Real(10) * r[5];
    r[4] = r[4] + Real(5) * r[5];
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static void correct(Real* r, Real accel_term) {
    const Real c = accel_term - r[2];
    r[0] += Real(3.0 / 16.0) * c;
    r[1] += Real(251.0 / 360.0) * c;
    r[2] = accel_term;
    r[3] += Real(11.0 / 18.0) * c;
    r[4] += Real(1.0 / 6.0) * c;
    r[5] += Real(1.0 / 60.0) * c;
  }
};

// Velocity Verlet (symplectic, second order) in the same scaled variables: r1 = v dt, r2 = a dt^2/2.
struct Verlet {
  static constexpr int values = 3;
  static constexpr const char* name = "verlet";
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static Real position_predicted(const Real* r) {
    return r[0] + r[1] + r[2];
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static void predict(Real* r) {
    r[1] += r[2];  // half kick: v(t + dt/2) dt
    r[0] += r[1];  // drift
  }
  template <class Real>
  KOKKOS_FORCEINLINE_FUNCTION static void correct(Real* r, Real accel_term) {
    r[2] = accel_term;
    r[1] += accel_term;  // second half kick
  }
};

}  // namespace method
}  // namespace chainsim
