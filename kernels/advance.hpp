// The time-stepping kernel: one team per member, all steps up to the member's step target
// inside one launch, no host synchronisation in between.
//
// Each step computes the contact forces from the predicted positions, then predicts, accelerates
// and corrects every active grain and runs the observers. On host backends the two are fused over
// tiles of grains that stay in L1; on GPUs they are two team-wide passes through a force array.
// Grains below the active window are exactly at rest (the displacement formulation keeps an
// undisturbed grain at bitwise zero force), so they are simply not visited; the window grows
// when the grain `margin` above its end stirs beyond `window_threshold`.
#pragma once

#include <stdexcept>

#include "contacts.hpp"
#include "launch.hpp"
#include "step_maximum.hpp"
#include "team_loops.hpp"

namespace chainsim {

// Family F's kernel (kernels/families.hpp): its one contact and masses variant, for every member.
// Leading peaks are always watched; the pulse (Watch::Pulse) is a flag of the launch, not a
// second kernel: it was a third of every family unit's compile time, and its work sits in one
// store of the contact pass and in the detectors, which the flag skips.
template <class ExecSpace, class Real, class Method, int FamilyIndex>
struct Advance {
  static_assert(family_takes<FamilyIndex, Method>, "this method cannot step this family");
  using Contact = typename Family<FamilyIndex>::Contact;
  using Masses = typename Family<FamilyIndex>::Masses;
  using State = ChainState<Real, typename ExecSpace::memory_space>;
  using Policy = Kokkos::TeamPolicy<ExecSpace, Kokkos::Schedule<Kokkos::Dynamic>>;
  using TeamMember = typename Policy::member_type;
  static constexpr int NV = Method::values;
  static constexpr bool on_host =
      Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible;

  using ScratchRows = Kokkos::View<Real**, Kokkos::LayoutRight, typename ExecSpace::scratch_memory_space,
                                   Kokkos::MemoryTraits<Kokkos::Unmanaged>>;

  State s;
  int margin;
  bool active_window;
  bool fused;
  bool pulse;            // the pulse observer: each contact's maximum compression, each grain's pulse end
  int scratch_cols = 0;  // > 0: state rows live in team scratch for the launch (see advance())

  Advance(const State& state, const AdvanceOptions& o)
      : s(state),
        margin(o.window_margin),
        active_window(o.active_window),
        fused(o.fused_on(on_host)),
        pulse(o.watch == Watch::Pulse) {}

  // Rows in scratch: the method's values, plus the force array for the two-pass step.
  KOKKOS_INLINE_FUNCTION int scratch_rows() const { return NV + (fused ? 0 : 1); }
  std::size_t scratch_bytes(int cols) const { return ScratchRows::shmem_size(scratch_rows(), cols); }

  KOKKOS_INLINE_FUNCTION void operator()(const TeamMember& team) const {
    const int m = team.league_rank();
    const std::int64_t first = s.step(m), last = s.step_target(m);
    if (first >= last) return;
    const MemberConstants<Real> c = s.constants(m);
    int window = active_window ? s.window(m) : c.grains;

    // The rows the steps work on: the member's rows of the global state, or copies in team
    // scratch (fast on-chip memory on GPUs) taken here and written back after the last step.
    // Grain c.grains is the floor (never moves), so it is copied in but not out.
    Real* rows[NV];
    Real* force = nullptr;
    ScratchRows local;
    if (scratch_cols > 0) {
      local = ScratchRows(team.team_scratch(0), scratch_rows(), scratch_cols);
      for_each_grain<ExecSpace>(team, 0, c.grains + 1, [&](int i) {
        for (int k = 0; k < NV; ++k) local(k, i) = s.r[k](m, i);
        // The force row is rebuilt every step; only column 0 (no contact above the top) is read
        // before it is written, and it must be 0. int(): View takes indices by reference.
        if (!fused) local(int(NV), i) = Real(0);
      });
      team.team_barrier();
      for (int k = 0; k < NV; ++k) rows[k] = &local(k, 0);
      if (!fused) force = &local(int(NV), 0);
    } else {
      for (int k = 0; k < NV; ++k) rows[k] = &s.r[k](m, 0);
      if (!fused) force = &s.contact_force(m, 0);
    }

    // The striker (one body, not a grain of the rows): every thread of the team keeps the same
    // copy and advances it identically, so it needs no barrier; one writes it back.
    Real striker[NV] = {};
    if (c.top == MemberConstants<Real>::Striker)
      for (int k = 0; k < NV; ++k) striker[k] = s.striker(m, k);
    if (c.periodic) refresh_ghost(team, c, rows);

    double grain_steps = 0;
    window = steps(team, m, c, rows, force, striker, first, last, window, grain_steps);

    if (scratch_cols > 0) {
      team.team_barrier();
      // A ring's ghost column goes back too, and a moving floor: the probe reads them between launches.
      const int floor_moves = c.bottom_drive >= 0;
      for_each_grain<ExecSpace>(team, 0, c.grains + (c.periodic | floor_moves), [&](int i) {
        for (int k = 0; k < NV; ++k) s.r[k](m, i) = local(k, i);
      });
    }
    Kokkos::single(Kokkos::PerTeam(team), [&]() {
      s.step(m) = last;
      s.window(m) = window;
      s.grain_steps(m) += grain_steps;
      if (c.top == MemberConstants<Real>::Striker)
        for (int k = 0; k < NV; ++k) s.striker(m, k) = striker[k];
    });
  }

  // A ring's ghost column (the floor's place) mirrors grain 0, so the bond from the last grain
  // reads grain 0 as the floor's is read: no branch in the force loop.
  KOKKOS_INLINE_FUNCTION void refresh_ghost(const TeamMember& team, const MemberConstants<Real>& c,
                                            Real* const* rows) const {
    team.team_barrier();
    Kokkos::single(Kokkos::PerTeam(team), [&]() {
      for (int k = 0; k < NV; ++k) rows[k][c.grains] = rows[k][0];
    });
    team.team_barrier();
  }

  // One member's rows and tables as plain pointers (the hot loops index plain arrays), and the
  // constants of its steps, taken once per launch. A table its family or its scene lacks is null.
  struct MemberView {
    Real* row[NV];  // the method's scaled values per grain: psi, v dt, a dt^2 / 2, ...
    const Real* force_scale;
    const Real* inv_scale;
    const Real* accel_row;  // per-grain masses: each grain's accel_scale
    double* peak_value;
    double* peak_time;
    float* max_compression;
    float* pulse_displacement;
    // Losses: the on-site gammas, the dissipated energy and the last step's dissipation rate, and
    // a precompressed contact's static overlap (its dashpot's overlap is delta0 (1 + x)).
    const Real* onsite;
    double* dissipated;
    Real* dissipation_rate;
    const Real* delta0;
    // Drives: the member's entries of the drive table; the listed driven grains of all its forces,
    // their flags and state before the step; the work and the power.
    const SineDrive* drives;
    const int* drive_list;
    const unsigned char* drive_flag;
    Real* drive_old;
    double* drive_work;
    double* drive_power;  // per driven grain (a wall: one) P and dP/dt at the last step, then a wall's forces
    KOKKOS_FORCEINLINE_FUNCTION double* power(const SineDrive& d, int k) const {  // P, dP/dt
      return drive_power + d.power + 2 * k;
    }
    KOKKOS_FORCEINLINE_FUNCTION double* wall_forces(const SineDrive& d) const {  // f(t), f(t - dt)
      return drive_power + d.power + 2;
    }
    bool pulse;  // max_compression and pulse_displacement are kept (null otherwise)
    Real p, accel_scale, peak_threshold, inverse_dt, gamma_c, gamma_kk;
    Real bond_k[3];
    double dt, half_dt;
    // The drive's work by the corrected trapezoid: h^2 / 12, and v and a from the scaled rows.
    double h2_12, v_per_row, a_per_row;

    KOKKOS_FORCEINLINE_FUNCTION Real static_overlap(int i) const {
      if constexpr (Contact::lossy && Contact::precompressed) return delta0[i];
      (void)i;
      return Real(0);
    }
    // Grain i's leading peak (and, watching the pulse, its end) is recorded: its detectors would
    // never fire again.
    KOKKOS_INLINE_FUNCTION bool done_observing(int i) const {
      return peak_time[i] >= 0 && (!pulse || pulse_displacement[i] == pulse_displacement[i]);
    }
  };

  KOKKOS_INLINE_FUNCTION MemberView member_view(int m, const MemberConstants<Real>& c, Real* const* rows) const {
    MemberView member{};
    for (int k = 0; k < NV; ++k) member.row[k] = rows[k];
    member.force_scale = &s.force_scale(c.profile, 0);
    member.inv_scale = &s.inverse_scale(c.profile, 0);
    if constexpr (Masses::per_grain) member.accel_row = &s.accel_scale(c.mass_row, 0);
    member.peak_value = &s.peak_value(m, 0), member.peak_time = &s.peak_time(m, 0);
    member.pulse = pulse;
    if (pulse) {
      member.max_compression = &s.max_compression(m, 0);
      member.pulse_displacement = &s.pulse_displacement(m, 0);
    }
    if constexpr (Masses::damped) {
      member.onsite = &s.onsite_damping(c.damping_row, 0);
      member.dissipated = &s.dissipated(m, 0);
      member.dissipation_rate = &s.dissipation_rate(m, 0);
    }
    if constexpr (Contact::lossy && Contact::precompressed) member.delta0 = &s.static_overlap(c.profile, 0);
    if (c.drive_count > 0) {
      member.drive_list = &s.drive_grains(c.drive_row, 0);
      member.drive_flag = &s.drive_flags(c.drive_row, 0);
      member.drive_old = &s.drive_old(m, 0);
    }
    if (c.drives > 0) {
      member.drives = &s.drives(c.drive_first);
      member.drive_work = &s.drive_work(m, 0), member.drive_power = &s.drive_power(m, 0);
    }
    member.p = c.p, member.accel_scale = c.accel_scale, member.peak_threshold = c.peak_threshold;
    member.inverse_dt = c.inverse_dt, member.gamma_c = c.contact_damping, member.gamma_kk = c.kuwabara_kono;
    for (int k = 0; k < 3; ++k) member.bond_k[k] = c.bond_k[k];
    member.dt = c.dt, member.half_dt = 0.5 * c.dt;
    member.h2_12 = c.dt * c.dt / 12, member.v_per_row = 1 / c.dt, member.a_per_row = 2 / (c.dt * c.dt);
    return member;
  }

  // fn(std::true_type()) or fn(std::false_type()) as the pulse is watched: the flag as a constant of
  // the loops fn runs (a vector loop that branched on it would not vectorise, nor round alike).
  template <class Fn>
  KOKKOS_FORCEINLINE_FUNCTION static void with_pulse_constant(bool pulse, Fn&& fn) {
    if (pulse)
      fn(std::true_type());
    else
      fn(std::false_type());
  }

  // Excess force of contact i (grains i, i + 1) from the predicted positions; grain i + 1 is
  // re-predicted on the fly, which keeps the loop free of loop-carried dependencies. A lossy
  // contact books the step's dissipation too: its dashpot's and grain i's drag. `pulse`: whether
  // its maximum compression is kept, a bool, or a constant (std::true_type, std::false_type)
  // where a vector loop must not branch on it (the host's fused tiles).
  struct ContactForce {
    const MemberView& member;
    template <class Pulse>
    KOKKOS_FORCEINLINE_FUNCTION Real operator()(int i, Pulse pulse) const {
      Real here[NV], below[NV];
      for (int k = 0; k < NV; ++k) here[k] = member.row[k][i], below[k] = member.row[k][i + 1];
      const Real delta = Method::position_predicted(here) - Method::position_predicted(below);
      if constexpr (Contact::lossy) {
        const Real x = Contact::lossy_compression(delta, member.inv_scale[i]);
        if (pulse)
          member.max_compression[i] = float(x) > member.max_compression[i] ? float(x) : member.max_compression[i];
        const Real v_here = Method::velocity_predicted(here);
        const Real rate = v_here - Method::velocity_predicted(below);
        Real power;
        const Real f = Contact::lossy_force(x, rate, member.force_scale[i], member.static_overlap(i), member.p,
                                            member.gamma_c, member.gamma_kk, member.inverse_dt, power, member.bond_k);
        // The dissipation rate at the new step, at the predicted velocity (the corrector's), and
        // its trapezoid: one update a step.
        const Real v = v_here * member.inverse_dt, rate_now = power + member.onsite[i] * v * v;
        member.dissipated[i] += member.half_dt * (double(member.dissipation_rate[i]) + double(rate_now));
        member.dissipation_rate[i] = rate_now;
        return f;
      } else {
        const Real x = Contact::compression(delta, member.inv_scale[i]);
        if (pulse)  // an unconditional store where it is kept: the loop stays vectorisable
          member.max_compression[i] = float(x) > member.max_compression[i] ? float(x) : member.max_compression[i];
        return Contact::force(x, member.force_scale[i], member.p, member.bond_k);
      }
    }
  };

  // m psi'' = f_{i-1} - f_i (f_above - f_below) plus a force on every grain, then the corrector.
  // It hands back the grain's state before the step for the observers.
  struct Corrector {
    const MemberView& member;
    Real f_every;  // -0 where no force acts on every grain: x + -0 is x, bitwise
    KOKKOS_FORCEINLINE_FUNCTION void operator()(int i, Real f_above, Real f_below, Real& psi_old, Real& v_old,
                                                Real& a_old) const {
      Real r[NV];
      for (int k = 0; k < NV; ++k) r[k] = member.row[k][i];
      psi_old = r[0], v_old = r[1], a_old = r[2];
      Method::predict(r);
      if constexpr (Masses::damped) {  // the on-site drag at the predicted velocity (its work: ContactForce)
        const Real drag = member.onsite[i] * (r[1] * member.inverse_dt);
        Method::template correct<true>(r, (f_above - f_below - drag + f_every) * member.accel_row[i]);
      } else if constexpr (Masses::per_grain) {
        Method::correct(r, (f_above - f_below + f_every) * member.accel_row[i]);
      } else {
        Method::correct(r, (f_above - f_below + f_every) * member.accel_scale);
      }
      for (int k = 0; k < NV; ++k) member.row[k][i] = r[k];
    }
  };

  // The detectors, from each grain's state before (psi_old, v_old, a_old) and after the step. A
  // driven grain is observed after its drive's term (after_drive), not in the passes; its flag is
  // read last, only where a detector fires (a load and a branch per observed grain cost float's
  // scalar detector loop 8%, measured).
  struct Observer {
    const MemberView& member;
    double step_start;
    KOKKOS_INLINE_FUNCTION void operator()(int i, Real psi_old, Real v_old, Real a_old,
                                           bool after_drive = false) const {
      const Real psi = member.row[0][i], v = member.row[1][i], a = member.row[2][i];
      auto mine = [&]() { return after_drive || member.drive_flag == nullptr || !member.drive_flag[i]; };
      // Leading peak: the first maximum of v (a turns from > 0 to <= 0) above the threshold,
      // placed inside the step on the cubic through v and a at both ends.
      if (member.peak_time[i] < 0 && a_old > Real(0) && a <= Real(0) && v > member.peak_threshold && mine()) {
        double frac;
        member.peak_value[i] = step_maximum(double(v_old), double(a_old), double(v), double(a), frac) / member.dt;
        member.peak_time[i] = (step_start + frac) * member.dt;
      }
      if (member.pulse) {
        // The pulse has passed when v turns negative after the peak: psi is at its maximum.
        if (member.peak_time[i] >= 0 && member.pulse_displacement[i] != member.pulse_displacement[i] &&
            v_old > Real(0) && v <= Real(0) && mine()) {
          const Real frac = v_old / (v_old - v);
          member.pulse_displacement[i] = float(psi_old + frac * (psi - psi_old));  // psi is flat here
        }
      }
      (void)psi, (void)v, (void)a, (void)psi_old, (void)v_old, (void)a_old;
    }
  };

  // All steps of one member's launch. Each step: the drive's place and force at the step's end,
  // the contact and corrector passes (fused on the host) with the observers, then the drive's
  // term and work, the active window, the striker and the ring's ghost column.
  KOKKOS_INLINE_FUNCTION int steps(const TeamMember& team, int m, const MemberConstants<Real>& c, Real* const* rows,
                                   Real* force, Real* striker, std::int64_t first, std::int64_t last, int window,
                                   double& grain_steps) const {
    const MemberView member = member_view(m, c, rows);
    const bool driven = c.drives > 0;
    if (first == 0 && driven) start_drives(team, member, c);
    if constexpr (Contact::lossy)
      if (first == 0) start_losses(team, member, window);
    // Something acts on grain 0 from above (a striker, a wall, the ring's last bond): computed
    // once per step, outside the vector loops.
    const bool top_acts = c.top != MemberConstants<Real>::Free || c.periodic;

    // Grains [0, settled) are done observing. Masking them out of the host's "anything turned?"
    // test keeps the oscillating tail behind the front from sending every tile through the
    // scalar detectors (float with peaks: 0.45x to 1.0x the plain loop; chainsim bench).
    int settled = 0;
    if constexpr (on_host)
      while (settled < window && member.done_observing(settled)) ++settled;

    for (std::int64_t step = first; step < last; ++step) {
      grain_steps += window;  // the grains this step integrates, exactly
      const double t_next = double(step + 1) * member.dt;
      if (c.bottom_drive >= 0) place_floor(team, member, c, member.drives[c.bottom_drive], t_next, true);
      if (c.drive_count > 0) keep_driven_state(team, member, c);
      // The drives at t_next: a force on every grain, the side before a switch at t_next
      // (step_force), in the corrector's acceleration; the top wall's place.
      const Real f_every = driven ? every_grain_force(member, c, t_next) : Real(-0.0);
      const Real top_wall = c.top_drive >= 0 ? Real(member.drives[c.top_drive].value(t_next)) : Real(0);
      const Real f_top = top_acts ? top_force(c, member, striker, top_wall) : Real(0);

      const ContactForce contact{member};
      const Corrector corrector{member, f_every};
      const Observer observe{member, double(step)};
      // Compiled for host spaces only: the fused step's tile arrays would sit in a GPU thread's
      // local memory (and its branches in every device kernel's code).
      if constexpr (on_host) {
        if (fused)
          fused_tiles(contact, corrector, observe, member, window, settled, f_top);
        else
          two_passes(team, contact, corrector, observe, force, window, top_acts, f_top);
      } else {
        two_passes(team, contact, corrector, observe, force, window, top_acts, f_top);
      }
      team.team_barrier();
      if (driven) {
        drive_step(team, member, c, observe, step, t_next);
        team.team_barrier();
      }
      window = grown_window(c, member.row, window);
      if (c.top == MemberConstants<Real>::Striker) {  // M psi_s'' = M g - f_top
        Method::predict(striker);
        Method::correct(striker, c.striker_gravity - f_top * c.striker_accel_scale);
      }
      if (c.periodic) refresh_ghost(team, c, member.row);
    }
    return window;
  }

  // The losses' rate at t = 0, from the initial state itself (a moving floor placed): the first
  // step's trapezoid needs it.
  KOKKOS_INLINE_FUNCTION void start_losses(const TeamMember& team, const MemberView& member, int window) const {
    for_each_grain<ExecSpace>(team, 0, window, [&](int i) {
      const Real x = Contact::lossy_compression(member.row[0][i] - member.row[0][i + 1], member.inv_scale[i]);
      Real power;
      Contact::lossy_force(x, member.row[1][i] - member.row[1][i + 1], member.force_scale[i], member.static_overlap(i),
                           member.p, member.gamma_c, member.gamma_kk, member.inverse_dt, power, member.bond_k);
      const Real v = member.row[1][i] * member.inverse_dt;
      member.dissipation_rate[i] = power + member.onsite[i] * v * v;
    });
    team.team_barrier();
  }

  // [drive], outside the vector loops: a driven grain's force term is added after the corrector
  // (correct_more), its observers run after that; a moving wall's place enters its contact. The
  // work over a step is the corrected trapezoid of the power (Hermite's two-point rule, fourth
  // order), h (P0 + P1) / 2 + h^2 (P0' - P1') / 12, with P and P' one-sided where it switches.

  // P and P' at t = 0, from the state after it: the first step's trapezoid starts from them.
  KOKKOS_INLINE_FUNCTION void start_drives(const TeamMember& team, const MemberView& member,
                                           const MemberConstants<Real>& c) const {
    const double dt = member.dt;
    if (c.bottom_drive >= 0) place_floor(team, member, c, member.drives[c.bottom_drive], 0.0, false);
    for (int e = 0; e < c.drives; ++e) {
      const SineDrive& drive = member.drives[e];
      if (drive.kind == SineDrive::EveryGrain) {  // P = F sum v, P' = F' sum v + F sum a
        const double F = drive.sine(0.0, 1, 0), dF = drive.sine(0.0, 1, 1);
        const double v =
            sum_over_grains<ExecSpace>(team, 0, c.grains, [&](int i) { return double(member.row[1][i]); }) / dt;
        const double a =
            sum_over_grains<ExecSpace>(team, 0, c.grains, [&](int i) { return double(member.row[2][i]); }) *
            (2 / (dt * dt));
        Kokkos::single(Kokkos::PerTeam(team), [&]() {
          double* P = member.power(drive, 0);
          P[0] = F * v;
          P[1] = dF * v + F * a;
        });
      } else if (drive.kind == SineDrive::Force) {
        const double F = drive.sine(0.0, 1, 0), dF = drive.sine(0.0, 1, 1);
        const int* list = &s.drive_grains(drive.row, 0);
        for_each_grain<ExecSpace>(team, 0, drive.count, [&](int k) {
          const int i = list[k];
          const double v = double(member.row[1][i]) / dt, a = 2 * double(member.row[2][i]) / (dt * dt);
          double* P = member.power(drive, k);
          P[0] = F * v;
          P[1] = dF * v + F * a;
        });
      } else {
        Kokkos::single(Kokkos::PerTeam(team), [&]() {
          const double f = wall_force(member, c, drive, drive.value(0.0), drive.rate(0.0) * dt);
          const double wall_sign = drive.kind == SineDrive::TopWall ? 1.0 : -1.0;
          double* P = member.power(drive, 0);
          P[0] = wall_sign * f * drive.sine(0.0, 1, 1);
          P[1] = wall_sign * f * drive.sine(0.0, 1, 2);  // df/dt taken as 0 here: corrected at step 2
          member.wall_forces(drive)[0] = member.wall_forces(drive)[1] = f;
        });
      }
    }
    team.team_barrier();
  }

  // The force on every grain at t: the sum of the drives on every grain, each the side before a
  // switch at t (-0 where there is none, which the corrector adds bitwise as nothing).
  KOKKOS_INLINE_FUNCTION Real every_grain_force(const MemberView& member, const MemberConstants<Real>& c,
                                                double t) const {
    double F = -0.0;
    bool any = false;
    for (int e = 0; e < c.drives; ++e) {
      const SineDrive& drive = member.drives[e];
      if (drive.kind != SineDrive::EveryGrain) continue;
      double before[3], after[3];
      drive.sides(t, before, after);
      F += drive.step_force(t, before, after);
      any = true;
    }
    return any ? Real(F) : Real(-0.0);
  }

  // The force of a driven wall's contact (>= 0: compressed) from the member's present rows, the
  // wall at X moving at V dt. Its power is f V on the top grain, -f V on the bottom one.
  KOKKOS_INLINE_FUNCTION double wall_force(const MemberView& member, const MemberConstants<Real>& c,
                                           const SineDrive& wall, double X, double V_dt) const {
    if (wall.kind == SineDrive::TopWall)
      return Contact::force(Contact::compression(Real(X) - member.row[0][0], c.top_inverse_scale), c.top_force_scale,
                            member.p, member.bond_k);
    const int last = c.grains - 1;
    const Real delta = member.row[0][last] - Real(X);
    if constexpr (Contact::lossy) {
      Real power;
      return Contact::lossy_force(Contact::lossy_compression(delta, member.inv_scale[last]),
                                  member.row[1][last] - Real(V_dt), member.force_scale[last],
                                  member.static_overlap(last), member.p, member.gamma_c, member.gamma_kk,
                                  member.inverse_dt, power, member.bond_k);
    } else {
      return Contact::force(Contact::compression(delta, member.inv_scale[last]), member.force_scale[last], member.p,
                            member.bond_k);
    }
  }

  // A moving floor's column: its place and velocity at t (after a step, and for the probe), or
  // the values whose prediction is its place and velocity at t (before the step).
  KOKKOS_INLINE_FUNCTION void place_floor(const TeamMember& team, const MemberView& member,
                                          const MemberConstants<Real>& c, const SineDrive& floor, double t,
                                          bool for_prediction) const {
    Kokkos::single(Kokkos::PerTeam(team), [&]() {
      const Real V = Real(floor.rate(t) * member.dt), X = Real(floor.value(t));
      member.row[0][c.grains] = for_prediction ? X - V : X;
      member.row[1][c.grains] = V;
      for (int k = 2; k < NV; ++k) member.row[k][c.grains] = Real(0);
    });
    team.team_barrier();
  }

  // The driven grains' state before the step, for their observers (they run after the drive's term).
  KOKKOS_INLINE_FUNCTION void keep_driven_state(const TeamMember& team, const MemberView& member,
                                                const MemberConstants<Real>& c) const {
    for_each_grain<ExecSpace>(team, 0, c.drive_count, [&](int k) {
      for (int j = 0; j < 3; ++j) member.drive_old[3 * k + j] = member.row[j][member.drive_list[k]];
    });
    team.team_barrier();
  }

  // The drives' step after the passes: every force's term, then the works (a force's, every
  // grain's, a wall's at its new place: each from the state with every term in it), then the
  // driven grains' observers. A lone drive's force books its work in its term's pass.
  KOKKOS_INLINE_FUNCTION void drive_step(const TeamMember& team, const MemberView& member,
                                         const MemberConstants<Real>& c, const Observer& observe, std::int64_t step,
                                         double t_next) const {
    const bool alone = c.drives == 1;
    for (int e = 0; e < c.drives; ++e)
      if (member.drives[e].kind == SineDrive::Force) {
        force_term(team, member, member.drives[e], t_next, alone);
        if (!alone) team.team_barrier();
      }
    for (int e = 0; e < c.drives; ++e) {
      const SineDrive& drive = member.drives[e];
      if (drive.kind == SineDrive::EveryGrain)
        every_grain_work(team, member, c, drive, t_next);
      else if (drive.kind == SineDrive::Force && !alone)
        force_work(team, member, drive, t_next);
      else if (drive.kind != SineDrive::Force)
        wall_work(team, member, c, drive, step, t_next);
    }
    if (c.drive_count > 0) {
      team.team_barrier();
      for_each_grain<ExecSpace>(team, 0, c.drive_count, [&](int k) {
        observe(member.drive_list[k], member.drive_old[3 * k], member.drive_old[3 * k + 1], member.drive_old[3 * k + 2],
                true);
      });
    }
  }

  // A force on every grain (in the corrector already): its work from the sums over the grains (F
  // is every grain's), P = F sum v, P' = F' sum v + F sum a, one-sided at the switches.
  KOKKOS_INLINE_FUNCTION void every_grain_work(const TeamMember& team, const MemberView& member,
                                               const MemberConstants<Real>& c, const SineDrive& drive,
                                               double t_next) const {
    double before[3], after[3];
    drive.sides(t_next, before, after);
    const double v = sum_over_grains<ExecSpace>(team, 0, c.grains, [&](int i) { return double(member.row[1][i]); }) *
                     member.v_per_row;
    const double a = sum_over_grains<ExecSpace>(team, 0, c.grains, [&](int i) { return double(member.row[2][i]); }) *
                     member.a_per_row;
    Kokkos::single(Kokkos::PerTeam(team), [&]() {
      double* P = member.power(drive, 0);
      member.drive_work[drive.work] +=
          member.half_dt * (P[0] + before[0] * v) + member.h2_12 * (P[1] - (before[1] * v + before[0] * a));
      P[0] = after[0] * v;
      P[1] = after[1] * v + after[0] * a;
    });
  }

  // A force's work over the step on its driven grain k at its new v and a (scaled rows r1, r2):
  // P = F v, P' = F' v + F a, the sides of t_next one-sided at a switch there.
  KOKKOS_FORCEINLINE_FUNCTION void book_force_work(const MemberView& member, const SineDrive& drive, int k, Real r1,
                                                   Real r2, const double* before, const double* after) const {
    const double v = double(r1) * member.v_per_row, a = double(r2) * member.a_per_row;
    double* P = member.power(drive, k);
    member.drive_work[drive.work + k] +=
        member.half_dt * (P[0] + before[0] * v) + member.h2_12 * (P[1] - (before[1] * v + before[0] * a));
    P[0] = after[0] * v;
    P[1] = after[1] * v + after[0] * a;
  }

  // A force on its listed grains: its term on each (after the corrector; F at t_next is the side
  // before a switch there, step_force), and where it is the member's only drive its work too.
  KOKKOS_INLINE_FUNCTION void force_term(const TeamMember& team, const MemberView& member, const SineDrive& drive,
                                         double t_next, bool with_work) const {
    double before[3], after[3];
    drive.sides(t_next, before, after);
    const double F = drive.step_force(t_next, before, after);
    const int* list = &s.drive_grains(drive.row, 0);
    // A local (the work's stores could alias member's field): the uniform chain's term per value is
    // then one product outside the loop, rounded on its own, as the lone [drive] always took it.
    const Real uniform_scale = member.accel_scale;
    for_each_grain<ExecSpace>(team, 0, drive.count, [&](int k) {
      const int i = list[k];
      Real r[NV];
      for (int j = 0; j < NV; ++j) r[j] = member.row[j][i];
      const Real scale = Masses::per_grain ? member.accel_row[i] : uniform_scale;
      Method::template correct_more<Masses::damped>(r, Real(F) * scale);
      for (int j = 0; j < NV; ++j) member.row[j][i] = r[j];
      if (with_work) book_force_work(member, drive, k, r[1], r[2], before, after);
    });
  }

  // A force's work where the member has more drives: after every term (a grain two forces drive
  // takes both before either books its power).
  KOKKOS_INLINE_FUNCTION void force_work(const TeamMember& team, const MemberView& member, const SineDrive& drive,
                                         double t_next) const {
    double before[3], after[3];
    drive.sides(t_next, before, after);
    const int* list = &s.drive_grains(drive.row, 0);
    for_each_grain<ExecSpace>(team, 0, drive.count, [&](int k) {
      const int i = list[k];
      book_force_work(member, drive, k, member.row[1][i], member.row[2][i], before, after);
    });
  }

  // A moving wall: its power at its new place, P = +-f V, P' = +-(f' V + f V'), f' from the
  // contact force's last three values (it is continuous where the wall's velocity jumps).
  KOKKOS_INLINE_FUNCTION void wall_work(const TeamMember& team, const MemberView& member,
                                        const MemberConstants<Real>& c, const SineDrive& drive, std::int64_t step,
                                        double t_next) const {
    if (drive.kind == SineDrive::BottomWall) place_floor(team, member, c, drive, t_next, false);
    double before[3], after[3];
    drive.sides(t_next, before, after);
    Kokkos::single(Kokkos::PerTeam(team), [&]() {
      const double dt = member.dt, wall_sign = drive.kind == SineDrive::TopWall ? 1.0 : -1.0;
      double& work = member.drive_work[drive.work];
      double* P = member.power(drive, 0);
      double* forces = member.wall_forces(drive);  // the contact's force at the last step and the one before
      const double f = wall_force(member, c, drive, drive.value(t_next), drive.rate(t_next) * dt);
      const double f1 = forces[0], f2 = forces[1];
      const double df = step == 0 ? (f - f1) / dt : (3 * f - 4 * f1 + f2) / (2 * dt);
      const double V_before = before[1], A_before = before[2], V_after = after[1], A_after = after[2];
      work += member.half_dt * (P[0] + wall_sign * f * V_before) +
              member.h2_12 * (P[1] - wall_sign * (df * V_before + f * A_before));
      if (step == 1)  // P'(0) now that f(0), f(h), f(2h) are known: the one-sided difference
        work += member.h2_12 * wall_sign * (-3 * f2 + 4 * f1 - f) / (2 * dt) * drive.sine(0.0, 1, 1);
      P[0] = wall_sign * f * V_after;
      P[1] = wall_sign * (df * V_after + f * A_after);
      forces[1] = f1;
      forces[0] = f;
    });
  }
  // The force on grain 0 from above, from the predicted positions: the striker's contact (a free
  // one-sided contact, the member's law), a wall's contact at psi = 0 (the contact law, or the
  // lattice bond), or the ring's bond from the last grain to grain 0 (through the ghost column).
  KOKKOS_FORCEINLINE_FUNCTION Real top_force(const MemberConstants<Real>& c, const MemberView& member,
                                             const Real* striker, Real top_wall) const {
    Real here[NV];
    for (int k = 0; k < NV; ++k) here[k] = member.row[k][0];
    if (c.periodic) {  // the contact pass computes this bond again (and observes it): the same value
      const int last = c.grains - 1;
      Real above[NV];
      for (int k = 0; k < NV; ++k) above[k] = member.row[k][last];
      const Real delta = Method::position_predicted(above) - Method::position_predicted(here);
      return Contact::force(Contact::compression(delta, member.inv_scale[last]), member.force_scale[last], member.p,
                            member.bond_k);
    }
    const Real delta = -Method::position_predicted(here);  // the wall (or the striker's touch) at 0
    if (c.top == MemberConstants<Real>::Striker)
      return c.striker_force_scale * Contact::striker_law::power(Method::position_predicted(striker) + delta, member.p);
    // A driven wall at top_wall; a plain one at 0, where delta is used as it is (no + 0: bitwise).
    const Real wall_delta = c.top_drive >= 0 ? top_wall + delta : delta;
    return Contact::force(Contact::compression(wall_delta, c.top_inverse_scale), c.top_force_scale, member.p,
                          member.bond_k);
  }

  // Host (a team is one thread): forces and corrector fused over tiles of grains that stay in L1,
  // with no per-grain force array in memory. A tile's forces read the old state of grains
  // [t0, t1], and grain t1 is corrected only in the next tile, after its forces. The detectors'
  // branches would keep the corrector loop from vectorising, so it runs with a branch-free
  // "anything turned?" test, and the detectors (scalar, as written) visit only the tiles where
  // something did; tiles wholly behind `settled` skip the test and the saving of old values
  // altogether. Bitwise the same as two_passes (tested: run.fused_host_kernel = false runs those
  // on the host).
  KOKKOS_FORCEINLINE_FUNCTION void fused_tiles(const ContactForce& contact, const Corrector& corrector,
                                               const Observer& observe, const MemberView& member, int window,
                                               int& settled, Real f_top) const {
    constexpr int tile = 256;  // f_top: force on the tile's first grain from above
    for (int t0 = 0; t0 < window; t0 += tile) {
      const int t1 = t0 + tile < window ? t0 + tile : window;
      Real f[tile + 1];  // f[j]: contact above grain t0 + j
      f[0] = f_top;
      with_pulse_constant(member.pulse, [&](auto pulse) {  // two loops, no branch in either
#pragma GCC ivdep
        for (int i = t0; i < t1; ++i) f[i - t0 + 1] = contact(i, pulse);
      });
      f_top = f[t1 - t0];
      if (t1 <= settled) {  // nothing left to observe here: corrector only
#pragma GCC ivdep
        for (int i = t0; i < t1; ++i) {
          Real psi_old, v_old, a_old;
          corrector(i, f[i - t0], f[i - t0 + 1], psi_old, v_old, a_old);
        }
        continue;
      }
      Real psi_old[tile], v_old[tile], a_old[tile];
      int turned = 0;
      const int pulse = member.pulse;  // 0 or 1: the pulse end's test, branch-free
#pragma GCC ivdep
      for (int i = t0; i < t1; ++i) {
        const int j = i - t0;
        corrector(i, f[j], f[j + 1], psi_old[j], v_old[j], a_old[j]);
        int t = int(a_old[j] > Real(0)) & int(member.row[2][i] <= Real(0));
        t |= pulse & int(v_old[j] > Real(0)) & int(member.row[1][i] <= Real(0));
        turned |= t & int(i >= settled);
      }
      if (turned) {
        for (int i = t0 > settled ? t0 : settled; i < t1; ++i)
          observe(i, psi_old[i - t0], v_old[i - t0], a_old[i - t0]);
        while (settled < window && member.done_observing(settled)) ++settled;
      }
    }
  }

  // Device: two team-wide passes through the per-grain force array (column 0 stays 0); on the
  // host the straightforward reference of the fused step.
  KOKKOS_FORCEINLINE_FUNCTION void two_passes(const TeamMember& team, const ContactForce& contact,
                                              const Corrector& corrector, const Observer& observe, Real* force,
                                              int window, bool top_acts, Real f_top) const {
    // Column 0 is the force from above on grain 0: 0 unless something acts there.
    if (top_acts) Kokkos::single(Kokkos::PerTeam(team), [&]() { force[0] = f_top; });
    auto forces = [&](auto pulse) {
      for_each_grain<ExecSpace>(team, 0, window,
                                [&](int i) CHAINSIM_INLINE_LAMBDA { force[i + 1] = contact(i, pulse); });
    };
    // On a device a uniform branch; on the host a constant, which keeps the loops the fused
    // step's (and their rounding: g++ contracts a lossy contact's sums differently around a branch).
    if constexpr (on_host)
      with_pulse_constant(contact.member.pulse, forces);
    else
      forces(contact.member.pulse);
    team.team_barrier();
    for_each_grain<ExecSpace>(team, 0, window, [&](int i) {
      Real psi_old, v_old, a_old;
      corrector(i, force[i], force[i + 1], psi_old, v_old, a_old);
      observe(i, psi_old, v_old, a_old);
    });
  }

  // The window grows while the grain `margin` above its end has stirred beyond the threshold.
  // Every thread reads the same values, so the window stays uniform across the team.
  KOKKOS_INLINE_FUNCTION int grown_window(const MemberConstants<Real>& c, const Real* const* row, int window) const {
    while (window < c.grains) {
      const int probe = window > margin ? window - margin : 0;
      const Real d = math::fabs(row[0][probe]), v = math::fabs(row[1][probe]);
      if (d > c.window_threshold || v > c.window_threshold)
        ++window;
      else
        break;
    }
    return window;
  }
};

// Launch helper: the execution space comes first, as in Kokkos' own algorithms. Leading peaks are
// watched where nothing is (Watch::Nothing): a kernel without observers was not faster on the
// host (docs/bench.json), and the batch keeps their arrays for it. The pulse is the launch's flag.
template <class ExecSpace, class Real, class Method, int F>
void advance_family(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& state,
                    int members, const AdvanceOptions& options) {
  static_assert(Kokkos::SpaceAccessibility<ExecSpace, typename ExecSpace::memory_space>::accessible);
  if constexpr (!family_takes<F, Method>) {  // compiled for every method; the batches never call this
    (void)space, (void)state, (void)members, (void)options;
    throw std::invalid_argument(std::string(Method::name) + " cannot step the " + Family<F>::name + " family");
  } else {
    if (members == 0) return;
    ProfilingRegion region("chainsim::advance");
    constexpr bool on_host =
        Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible;
    using Functor = Advance<ExecSpace, Real, Method, F>;
    Functor functor(state, options);
    // A team per member: one thread on the host, the size Kokkos recommends for this functor
    // (its registers and scratch) on a device.
    using Policy = typename Functor::Policy;
    Policy policy = on_host ? Policy(space, members, 1) : Policy(space, members, Kokkos::AUTO);
    // Team scratch where the widest member fits the level-0 limit (Kokkos 3.4 on CUDA: 40 KB,
    // e.g. gear4 double up to ~1000 grains, float ~2000); otherwise global memory, where the
    // (member, grain) layout keeps a team's loads coalesced and a GPU's L2 holds the rows.
    const int cols = int(state.r[0].extent(1));
    const bool wanted = options.scratch == AdvanceOptions::Scratch::On ||
                        (options.scratch == AdvanceOptions::Scratch::Auto && !on_host);
    if (wanted && functor.scratch_bytes(cols) <= std::size_t(Policy::scratch_size_max(0))) {
      functor.scratch_cols = cols;
      policy.set_scratch_size(0, Kokkos::PerTeam(functor.scratch_bytes(cols)));
    }
    Kokkos::parallel_for(std::string("chainsim::advance::") + Method::name + "::" + Family<F>::name, policy, functor);
  }
}

// The explicit instantiation of one family's kernels (the generated units, cmake/family_kernels.cpp.in).
#define CHAINSIM_ADVANCE_FAMILY(Space, Real, Method, F)                                                            \
  template void advance_family<Space, Real, Method, F>(const Space&, const ChainState<Real, Space::memory_space>&, \
                                                       int, const AdvanceOptions&);

}  // namespace chainsim
