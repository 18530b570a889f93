// Device-side data of one batch of members: a batch shares a precision and an integrator.
// Structure of arrays: one View per scaled Gear derivative, each shaped (member, grain), grain
// contiguous. Column N_max is a fixed "grain" that never moves: it is the floor below the
// deepest grain and lets the force loop read grain i + 1 without a branch.
#pragma once

#include "force_law.hpp"
#include "integrators.hpp"

namespace chainsim {

// Per-member constants the kernels read; plain data, copied to the device once.
template <class Real>
struct MemberConstants {
  int grains = 0;
  int profile = 0;               // row of the contact tables (members share equal chains)
  ForceLaw law = ForceLaw::General;
  int precompressed = 1;         // 0: gravity off, no static overlap (horizontal chain)
  Real p = 1.5;
  Real accel_scale = 0;          // dt^2 / (2 m): turns a force into r2
  Real window_threshold = 0;     // a grain with |r0| or |r1| above this wakes the window
  Real peak_threshold = 0;       // r1 a leading peak must exceed (theta * v_i * dt)
  double dt = 0;
  double mass = 1;
};

template <class Real, class MemorySpace>
struct ChainState {
  using memory_space = MemorySpace;
  using Grid = Kokkos::View<Real**, Kokkos::LayoutRight, MemorySpace>;
  using ContactTable = Kokkos::View<Real**, Kokkos::LayoutRight, MemorySpace>;  // (profile, contact)
  static constexpr int max_values = 6;

  Grid r[max_values];            // r[k](member, grain), grain N_max = floor
  Grid contact_force;            // (member, contact + 1) excess force, column 0 stays 0 (device
                                 // backends only: on the host the kernel fuses it away)

  // Contact tables (profile, contact i between grains i and i+1):
  //   precompressed: excess = coefficient * law.excess(Delta * inverse_scale)
  //                  coefficient = eta delta^p (static force), inverse_scale = 1 / delta
  //   free:          force  = coefficient * law.power(Delta), coefficient = eta
  ContactTable coefficient, inverse_scale;

  Kokkos::View<MemberConstants<Real>*, MemorySpace> constants;
  Kokkos::View<std::int64_t*, MemorySpace> step;         // steps done
  Kokkos::View<std::int64_t*, MemorySpace> step_target;  // advance until here
  Kokkos::View<int*, MemorySpace> window;                // grains integrated (active window)

  // Leading peak per grain: value (velocity) and time, time < 0 until found.
  Kokkos::View<double**, Kokkos::LayoutRight, MemorySpace> peak_value, peak_time;
  // Pulse observer (opt-in): per contact the largest compression ratio Delta / delta (free
  // chains: the largest overlap), per grain the displacement psi where the leading pulse
  // leaves it (v turns from > 0 to <= 0 after the peak; NaN until then). Float: these feed
  // power-law fits, and the 64 bytes per grain budget holds with them.
  Kokkos::View<float**, Kokkos::LayoutRight, MemorySpace> max_compression, pulse_displacement;
};

}  // namespace chainsim
