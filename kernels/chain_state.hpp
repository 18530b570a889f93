// Device-side data of one batch of members: a batch shares a precision and an integrator.
// Structure of arrays: one View per scaled Gear derivative, each shaped (member, grain), grain
// contiguous. Column N_max is a fixed "grain" that never moves: it is the floor below the
// deepest grain and lets the force loop read grain i + 1 without a branch.
#pragma once

#include "families.hpp"
#include "integrators.hpp"
#include "portability.hpp"

namespace chainsim {

// One of a member's drives (model/scene.hpp's DriveSpec) as the kernel evaluates it, once per step,
// in double: a sinusoid of angular frequency omega + chirp (t - start), switched on at `start` at
// phase phase0 (both phase conventions: model/chain.hpp, drive_start_phase); a force on listed
// grains (off after `end`) or a wall's displacement (held after `end`).
struct SineDrive {
  // = DriveKind, and EveryGrain: a force on every grain (the host's choice for a Force with no
  // grain list), folded into the corrector's acceleration instead of a pass of its own.
  enum Kind : int { None = 0, Force = 1, TopWall = 2, BottomWall = 3, EveryGrain = 4 };
  int kind = None;
  // A force's grains: row `row` of the drive tables, `count` of them; its first column of the
  // member's work (one per listed grain, else one) and of its power (two per work column, a wall
  // two more: its contact's last two forces).
  int row = 0, count = 0, work = 0, power = 0;
  double amplitude = 0, omega = 0, chirp = 0, phase0 = 0, start = 0, end = 0;

  KOKKOS_INLINE_FUNCTION double phase(double t) const {
    const double tau = t - start;
    return phase0 + tau * (omega + 0.5 * chirp * tau);
  }
  // The force, or the wall's displacement (positive: towards the floor, as psi), at time t.
  KOKKOS_INLINE_FUNCTION CHAINSIM_OUT_OF_LINE double value(double t) const {
    if (!(t >= start)) return 0;
    if (t > end) return kind == Force || kind == EveryGrain ? 0.0 : amplitude * math::sin(phase(end));
    return amplitude * math::sin(phase(t));
  }
  // The force a step ending at t takes where the drive switches at t: the side before the switch.
  // The run adds the jump to the after side between the steps (ensemble/run.cpp, Batch::switch_drive).
  // A sine's start is no jump (its value is 0 there) and keeps the after side, as it always has.
  KOKKOS_INLINE_FUNCTION double step_force(double t, const double* before, const double* after) const {
    const bool switches_on = t == start && phase0 != 0;
    return t < end && !switches_on ? after[0] : before[0];
  }
  // d value / dt (a wall's velocity).
  KOKKOS_INLINE_FUNCTION CHAINSIM_OUT_OF_LINE double rate(double t) const {
    if (!(t >= start) || t > end) return 0;
    return amplitude * math::cos(phase(t)) * (omega + chirp * (t - start));
  }
  // The sinusoid's derivative of order 0, 1 or 2 at t as a one-sided limit (side < 0: from before
  // t, > 0: from after), 0 outside [start, end]: the work's quadrature needs it at the switches.
  KOKKOS_INLINE_FUNCTION double sine(double t, int side, int order) const {
    double before[3], after[3];
    sides(t, before, after);
    return side < 0 ? before[order] : after[order];
  }
  // All six of sine(t, side, order) at once, before[order] and after[order], from one sine and one
  // cosine (the kernel takes them every step).
  KOKKOS_INLINE_FUNCTION CHAINSIM_OUT_OF_LINE void sides(double t, double* before, double* after) const {
    const bool from_before = t > start && t <= end, from_after = t >= start && t < end;
    double d[3] = {0, 0, 0};
    if (from_before || from_after) {
      const double x = phase(t), w = omega + chirp * (t - start), sin_x = math::sin(x), cos_x = math::cos(x);
      d[0] = amplitude * sin_x;
      d[1] = amplitude * cos_x * w;
      d[2] = amplitude * (cos_x * chirp - sin_x * w * w);
    }
    for (int k = 0; k < 3; ++k) before[k] = from_before ? d[k] : 0.0, after[k] = from_after ? d[k] : 0.0;
  }
};

// Per-member constants the kernels read; plain data, copied to the device once.
template <class Real>
struct MemberConstants {
  int grains = 0;
  int profile = 0;  // row of the contact tables (members share equal chains)
  ForceLaw law = ForceLaw::General;
  int precompressed = 1;  // 0: gravity off, no static overlap (horizontal chain)
  Real p = 1.5;
  Real accel_scale = 0;       // dt^2 / (2 m): turns a force into r2
  Real window_threshold = 0;  // a grain with |r0| or |r1| above this wakes the window
  Real peak_threshold = 0;    // r1 a leading peak must exceed (theta * v_i * dt)
  double dt = 0;
  double mass = 1;

  // Beyond the paper's chain; the defaults are its uniform, kicked, floored chain.
  BondKind bond = BondKind::None;  // a two-sided lattice bond instead of the contact law
  Real bond_k[3] = {0, 0, 0};      // the bond's parameters (lattice_law.hpp)
  int grain_masses = 0;            // 1: accel_scale per grain, row `mass_row` of the mass tables
  int mass_row = 0;
  int periodic = 0;  // a ring: column `grains` mirrors grain 0 (the ghost)
  enum Top : int { Free = 0, Striker = 1, Wall = 2 };
  int top = Free;                                   // what acts on grain 0 from above
  Real top_force_scale = 0, top_inverse_scale = 1;  // the wall's contact, as a contact table column
  Real striker_force_scale = 0;                     // eta of the striker's contact with grain 0 (a free contact)
  Real striker_accel_scale = 0;                     // dt^2 / (2 M)
  Real striker_gravity = 0;                         // g dt^2 / 2: the striker's own weight
  double striker_mass = 0, striker_weight = 0;      // M and M g, for the energy
  // Losses ([damping]): the lossy kernel (LossyContact, DampedMasses) with per-grain masses.
  int lossy = 0;
  int damping_row = 0;                          // row of the on-site damping table
  Real contact_damping = 0, kuwabara_kono = 0;  // gamma_c, gamma_kk
  Real inverse_dt = 0;                          // 1 / dt: r1 / dt is the velocity
  // Drives, outside the vector loops (Advance::steps): entries [drive_first, drive_first + drives)
  // of the drive table (ChainState::drives), the one of them that moves each wall (-1: none), the
  // columns of work they book (drive_slots), and the listed grains of all their forces, row
  // `drive_row` of the drive tables (drive_count of them: their observers run after the terms).
  int drive_first = 0, drives = 0, top_drive = -1, bottom_drive = -1, drive_slots = 0;
  int drive_row = 0, drive_count = 0;
};

template <class Real, class MemorySpace>
struct ChainState {
  using memory_space = MemorySpace;
  using Grid = Kokkos::View<Real**, Kokkos::LayoutRight, MemorySpace>;
  using ContactTable = Kokkos::View<Real**, Kokkos::LayoutRight, MemorySpace>;  // (profile, contact)
  static constexpr int max_values = 6;

  Grid r[max_values];  // r[k](member, grain), grain N_max = floor
  Grid contact_force;  // (member, contact + 1) excess force, column 0 stays 0 (device
                       // backends only: on the host the kernel fuses it away)

  // Contact tables (profile, contact i between grains i and i+1). force_scale is what the law's
  // dimensionless shape is multiplied by, inverse_scale what the compression Delta is divided by:
  //   precompressed: excess = force_scale * law.excess(Delta * inverse_scale)
  //                  force_scale = eta delta^p (the static force), inverse_scale = 1 / delta
  //   free:          force  = force_scale * law.power(Delta), force_scale = eta
  //   lattice bond:  force  = force_scale * bond.force(Delta), force_scale = 1 (the constants are
  //                  the bond's own)
  // and force_scale = 0 where there is no contact (below a free bottom).
  ContactTable force_scale, inverse_scale;
  // The static overlap delta (1 / inverse_scale) of precompressed lossy contacts, whose dashpot
  // takes the whole overlap delta (1 + x); empty in other batches.
  ContactTable static_overlap;
  // Per-grain masses (members with grain_masses): dt^2 / (2 m_i) for the kernel and m_i for the
  // energy, (mass row, grain); empty when no member of the batch needs them.
  ContactTable accel_scale;
  Kokkos::View<double**, Kokkos::LayoutRight, MemorySpace> grain_mass;
  // The striker of each member that has one, (member, value): its scaled derivatives, as r[k].
  Grid striker;
  // Losses, where a member of the batch has them: the on-site gamma_i (damping row, grain), and
  // per (member, grain) the energy dissipated so far (double: a sum over every step) and the
  // dissipation rate at the last step (grain i's on-site drag and contact i's dashpot), from
  // which each step adds the trapezoid dt (P_old + P_new) / 2.
  ContactTable onsite_damping;
  Kokkos::View<double**, Kokkos::LayoutRight, MemorySpace> dissipated;
  Grid dissipation_rate;

  // Driving, where a member of the batch has a drive: every member's drives, one after another
  // (MemberConstants::drive_first); the driven grains (drive row, k) and a flag per grain (drive
  // row, grain: their observers run after the drives' terms), and per member the work done so far
  // on each driven grain (a drive's columns from SineDrive::work; a wall's or every grain's: one);
  // the power P and dP/dt at the last step (from SineDrive::power, 2k and 2k + 1: the work's
  // quadrature; a wall's contact force there and one step before, 2 and 3); and each driven
  // grain's psi, v dt, a dt^2/2 before the step (3k + j, k in the member's list of them).
  Kokkos::View<SineDrive*, MemorySpace> drives;
  Kokkos::View<int**, Kokkos::LayoutRight, MemorySpace> drive_grains;
  Kokkos::View<unsigned char**, Kokkos::LayoutRight, MemorySpace> drive_flags;
  Kokkos::View<double**, Kokkos::LayoutRight, MemorySpace> drive_work, drive_power;
  Grid drive_old;

  Kokkos::View<MemberConstants<Real>*, MemorySpace> constants;
  Kokkos::View<std::int64_t*, MemorySpace> step;         // steps done
  Kokkos::View<std::int64_t*, MemorySpace> step_target;  // advance until here
  Kokkos::View<int*, MemorySpace> window;                // grains integrated (active window)
  Kokkos::View<double*, MemorySpace> grain_steps;        // the window summed over every step done
                                                         // here (not in checkpoints: the host adds)

  // Leading peak per grain: value (velocity) and time, time < 0 until found.
  Kokkos::View<double**, Kokkos::LayoutRight, MemorySpace> peak_value, peak_time;
  // Pulse observer (opt-in): per contact the largest compression ratio Delta / delta (free
  // chains: the largest overlap), per grain the displacement psi where the leading pulse
  // leaves it (v turns from > 0 to <= 0 after the peak; NaN until then). Float: these feed
  // power-law fits, and the 64 bytes per grain budget holds with them.
  Kokkos::View<float**, Kokkos::LayoutRight, MemorySpace> max_compression, pulse_displacement;
};

// Every View of two states, pairwise: f(a's, b's), in declaration order. A copy between memory
// spaces walks this one list; tests/kernels/test_engine.cpp checks that it names every member
// (a View left out would be empty on the device).
template <class StateA, class StateB, class F>
void for_each_view_pair(StateA& a, StateB& b, F&& f) {
  for (int k = 0; k < StateA::max_values; ++k) f(a.r[k], b.r[k]);
  f(a.contact_force, b.contact_force);
  f(a.force_scale, b.force_scale);
  f(a.inverse_scale, b.inverse_scale);
  f(a.static_overlap, b.static_overlap);
  f(a.accel_scale, b.accel_scale);
  f(a.grain_mass, b.grain_mass);
  f(a.striker, b.striker);
  f(a.onsite_damping, b.onsite_damping);
  f(a.dissipated, b.dissipated);
  f(a.dissipation_rate, b.dissipation_rate);
  f(a.drives, b.drives);
  f(a.drive_grains, b.drive_grains);
  f(a.drive_flags, b.drive_flags);
  f(a.drive_work, b.drive_work);
  f(a.drive_power, b.drive_power);
  f(a.drive_old, b.drive_old);
  f(a.constants, b.constants);
  f(a.step, b.step);
  f(a.step_target, b.step_target);
  f(a.window, b.window);
  f(a.grain_steps, b.grain_steps);
  f(a.peak_value, b.peak_value);
  f(a.peak_time, b.peak_time);
  f(a.max_compression, b.max_compression);
  f(a.pulse_displacement, b.pulse_displacement);
}

}  // namespace chainsim
