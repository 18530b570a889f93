// Per-grain time series (observe.series) and the acceleration profile of snapshots: what each
// chosen grain holds at a sample stop, from the state the step left (no pass of the step's own).
#pragma once

#include "observers.hpp"

namespace chainsim {

// The quantities of a chosen grain, the last index of grain_series_members' output, in this order.
enum SeriesQuantity : int {
  kSeriesDisplacement = 0,  // psi
  kSeriesVelocity,          // r1 / dt, as a snapshot's
  kSeriesAcceleration,      // 2 r2 / dt^2: the integrator's, the force at the step's predicted positions
  kSeriesKinetic,           // m v^2 / 2
  kSeriesPotential,         // the contact below the grain (grain 1: and the one above it)
  kSeriesQuantities
};

// Energy of contact (bond) i of member m, between grains i and i + 1 (the last grain's: the
// floor's, or a ring's closing bond): probe_members' terms, so the grains' sum is its energy.
template <class Real, class MemorySpace>
KOKKOS_INLINE_FUNCTION double contact_energy_of(const ChainState<Real, MemorySpace>& s, const MemberConstants<Real>& c,
                                                int m, int i) {
  const double p = c.p;
  const double k[3] = {double(c.bond_k[0]), double(c.bond_k[1]), double(c.bond_k[2])};
  const double d = double(s.r[0](m, i)) - double(s.r[0](m, i + 1));
  const double delta = c.precompressed ? 1.0 / double(s.inverse_scale(c.profile, i)) : 0.0;
  const double scale = s.force_scale(c.profile, i);
  return c.bond != BondKind::None ? scale * bond_energy(c.bond, d, k)
         : c.precompressed        ? scale * delta * excess_energy(d / delta, p)
         : d > 0                  ? scale * math::pow(d, p + 1.0) / (p + 1.0)
                                  : 0.0;
}

// Energy of what acts on grain 0 from above: a wall's contact (a driven wall at this step's place)
// or a striker's contact, as probe_members counts them (the striker's own motion is no grain's).
template <class Real, class MemorySpace>
KOKKOS_INLINE_FUNCTION double top_energy_of(const ChainState<Real, MemorySpace>& s, const MemberConstants<Real>& c,
                                            int m) {
  const double p = c.p, psi0 = s.r[0](m, 0);
  if (c.top == MemberConstants<Real>::Striker) {
    const double o = double(s.striker(m, 0)) - psi0;
    return o > 0 ? double(c.striker_force_scale) * math::pow(o, p + 1.0) / (p + 1.0) : 0.0;
  }
  if (c.top != MemberConstants<Real>::Wall) return 0;
  const double scale = c.top_force_scale, delta = c.precompressed ? 1.0 / double(c.top_inverse_scale) : 0.0;
  const double d =
      c.top_drive >= 0 ? s.drives(c.drive_first + c.top_drive).value(double(s.step(m)) * c.dt) - psi0 : -psi0;
  const double k[3] = {double(c.bond_k[0]), double(c.bond_k[1]), double(c.bond_k[2])};
  if (c.bond != BondKind::None) return scale * bond_energy(c.bond, d, k);
  if (c.precompressed) return scale * delta * excess_energy(d / delta, p);
  return d > 0 ? scale * math::pow(d, p + 1.0) / (p + 1.0) : 0.0;
}

// The quantities of the chosen grains (0-based) of every member: out(member, g, quantity).
template <class ExecSpace, class Real>
void grain_series_members(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s,
                          int members, const Kokkos::View<int*, typename ExecSpace::memory_space>& grains,
                          const Kokkos::View<double***, Kokkos::LayoutRight, typename ExecSpace::memory_space>& out) {
  ProfilingRegion region("chainsim::series");
  const int chosen = int(grains.extent(0));
  Kokkos::parallel_for(
      "chainsim::series",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2, Kokkos::Iterate::Right, Kokkos::Iterate::Right>>(
          space, {0, 0}, {members, chosen}),
      KOKKOS_LAMBDA(int m, int g) {
        const MemberConstants<Real> c = s.constants(m);
        const int i = grains(g);
        const double dt = c.dt, v = double(s.r[1](m, i)) / dt;
        const double mass = c.grain_masses ? s.grain_mass(c.mass_row, i) : c.mass;
        const double u = contact_energy_of(s, c, m, i);
        out(m, g, kSeriesDisplacement) = double(s.r[0](m, i));
        out(m, g, kSeriesVelocity) = v;
        out(m, g, kSeriesAcceleration) = 2.0 * double(s.r[2](m, i)) / (dt * dt);
        out(m, g, kSeriesKinetic) = 0.5 * mass * v * v;
        out(m, g, kSeriesPotential) = i == 0 ? u + top_energy_of(s, c, m) : u;
      });
}

// The acceleration 2 r2 / dt^2 of every grain of every member (snapshot_acceleration).
template <class ExecSpace, class Real>
void snapshot_acceleration_members(
    const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s, int members, int max_grains,
    const Kokkos::View<double**, Kokkos::LayoutRight, typename ExecSpace::memory_space>& acceleration) {
  Kokkos::parallel_for(
      "chainsim::snapshot::acceleration",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2, Kokkos::Iterate::Right, Kokkos::Iterate::Right>>(
          space, {0, 0}, {members, max_grains}),
      KOKKOS_LAMBDA(int m, int i) {
        const double dt = s.constants(m).dt;
        acceleration(m, i) = 2.0 * double(s.r[2](m, i)) / (dt * dt);
      });
}

}  // namespace chainsim
