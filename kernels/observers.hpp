// Observers evaluated at sample times, each launched only when the scene asks for it.
#pragma once

#include <cfloat>

#include "chain_state.hpp"

namespace chainsim {

// Elastic energy above the static one of a precompressed contact, per unit f_eq * delta:
// ((1 + x)^q - 1 - q x) / q with q = p + 1, accurate for tiny x (series), exact for
// separation (x < -1: the contact holds no energy).
KOKKOS_INLINE_FUNCTION double excess_energy(double x, double p) {
  const double q = p + 1.0;
  if (math::fabs(x) < 1e-2) {
    double term = q * (q - 1.0) / 2.0 * x * x, sum = 0;
    for (int k = 2; k <= 14; ++k) {
      sum += term;
      term *= (q - k) / (k + 1) * x;
    }
    return sum / q;
  }
  const double y = x > -1.0 ? 1.0 + x : 0.0;
  return (math::pow(y, q) - 1.0 - q * x) / q;
}

// Energy of a lattice bond compressed by d (lattice_law.hpp's parameters k): V(r = -d).
KOKKOS_INLINE_FUNCTION double bond_energy(BondKind kind, double d, const double* k) {
  switch (kind) {
    case BondKind::Fput:
      return d * d * (k[0] / 2 - d * (k[1] / 3 - d * k[2] / 4));
    case BondKind::Toda: {  // (a / b) (e^z - 1 - z), z = b d, by its series where it cancels
      const double z = k[1] * d;
      const double excess =
          math::fabs(z) < 1e-2 ? z * z * (0.5 + z * (1.0 / 6 + z * (1.0 / 24 + z / 120))) : math::expm1(z) - z;
      return k[0] / k[1] * excess;
    }
    case BondKind::Morse: {  // D (e^(alpha d) - 1)^2, D = k0 / (2 alpha)
      const double e = math::expm1(k[1] * d);
      return k[0] / (2 * k[1]) * e * e;
    }
    case BondKind::LennardJones: {  // eps (u - 1)^2, eps = k0 / 12
      const double u1 = math::expm1(-6 * math::log1p(-d * k[2]));
      return k[0] / 12 * u1 * u1;
    }
    default:
      return 0;
  }
}

// Per member: energy above equilibrium, non-finite count, deepest grain with a leading peak.
struct MemberProbe {
  double energy = 0;
  double max_overlap = 0;  // largest overlap in the window, absolute (same units as diameter)
  int non_finite = 0;
  int front = 0;                                          // grains whose leading peak has passed (deepest index + 1)
  double striker_velocity = 0, striker_displacement = 0;  // members with a striker
  double dissipated = 0;                                  // energy the losses took so far (members with [damping])
  double work = 0;                                        // work the drive did so far (members with [drive])
};

// The quantities of a probe in one team reduction (one pass over the window, one set of
// team barriers instead of four): sums for the count, the energy and the dissipated energy,
// maxima for the overlap and the front. Kokkos' reducer interface; Kokkos 3.x also joins
// through volatile references.
struct ProbeReducer {
  using reducer = ProbeReducer;
  using value_type = MemberProbe;
  using result_view_type = Kokkos::View<value_type, Kokkos::HostSpace, Kokkos::MemoryUnmanaged>;

  value_type* result;
  KOKKOS_INLINE_FUNCTION explicit ProbeReducer(value_type& v) : result(&v) {}

  KOKKOS_INLINE_FUNCTION void join(value_type& dest, const value_type& src) const {
    dest.non_finite += src.non_finite;
    dest.energy += src.energy;
    dest.dissipated += src.dissipated;
    if (src.max_overlap > dest.max_overlap) dest.max_overlap = src.max_overlap;
    if (src.front > dest.front) dest.front = src.front;
  }
#if KOKKOS_VERSION < 40000
  KOKKOS_INLINE_FUNCTION void join(volatile value_type& dest, const volatile value_type& src) const {
    dest.non_finite += src.non_finite;
    dest.energy += src.energy;
    dest.dissipated += src.dissipated;
    if (src.max_overlap > dest.max_overlap) dest.max_overlap = src.max_overlap;
    if (src.front > dest.front) dest.front = src.front;
  }
#endif
  // The overlap starts at the lowest double (a window of separated contacts has a negative
  // largest overlap); the front at 0 grains.
  KOKKOS_INLINE_FUNCTION void init(value_type& v) const {
    v.non_finite = 0;
    v.energy = 0;
    v.dissipated = 0;
    v.max_overlap = -DBL_MAX;
    v.front = 0;
  }
  KOKKOS_INLINE_FUNCTION value_type& reference() const { return *result; }
  KOKKOS_INLINE_FUNCTION result_view_type view() const { return result_view_type(result); }
  KOKKOS_INLINE_FUNCTION bool references_scalar() const { return true; }
};

template <class ExecSpace, class Real>
void probe_members(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s, int members,
                   bool with_energy, bool with_front,
                   const Kokkos::View<MemberProbe*, typename ExecSpace::memory_space>& out) {
  ProfilingRegion region("chainsim::probe");
  using Policy = Kokkos::TeamPolicy<ExecSpace>;
  constexpr bool on_host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible;
  const Policy policy = on_host ? Policy(space, members, 1) : Policy(space, members, Kokkos::AUTO);
  Kokkos::parallel_for(
      "chainsim::probe", policy, KOKKOS_LAMBDA(const typename Policy::member_type& team) {
        const int m = team.league_rank();
        const MemberConstants<Real> c = s.constants(m);
        const int window = s.window(m);
        const double p = c.p, dt = c.dt, mass = c.mass;
        const double k[3] = {double(c.bond_k[0]), double(c.bond_k[1]), double(c.bond_k[2])};
        // Energy of a contact (bond) compressed by d beyond its static state; delta is the
        // static overlap of a precompressed contact.
        auto contact_energy = [&](double d, double force_scale, double delta) {
          if (c.bond != BondKind::None) return force_scale * bond_energy(c.bond, d, k);
          if (c.precompressed) return force_scale * delta * excess_energy(d / delta, p);
          return d > 0 ? force_scale * math::pow(d, p + 1.0) / (p + 1.0) : 0.0;
        };
        MemberProbe result;
        Kokkos::parallel_reduce(
            Kokkos::TeamVectorRange(team, window),
            [&](int i, MemberProbe& q) {
              q.non_finite += !(math::isfinite(s.r[0](m, i)) && math::isfinite(s.r[1](m, i)));
              // Overlap of contact i: delta + Delta (precompressed) or Delta (free).
              const double d = double(s.r[0](m, i)) - double(s.r[0](m, i + 1));
              const double delta = c.precompressed ? 1.0 / double(s.inverse_scale(c.profile, i)) : 0.0;
              const double o = c.precompressed ? d + delta : d;
              // A contact of force_scale 0 is none (a free bottom's last): nothing there to overlap.
              if (o > q.max_overlap && s.force_scale(c.profile, i) != Real(0)) q.max_overlap = o;
              if (with_energy) {
                const double v = double(s.r[1](m, i)) / dt;
                const double force_scale = s.force_scale(c.profile, i);
                // Written out as before the lattice bonds (not through contact_energy): GCC
                // contracts the sum into FMAs the same way, so the energies stay bitwise.
                const double u = c.bond != BondKind::None ? force_scale * bond_energy(c.bond, d, k)
                                 : c.precompressed        ? force_scale * delta * excess_energy(d / delta, p)
                                 : d > 0                  ? force_scale * math::pow(d, p + 1.0) / (p + 1.0)
                                                          : 0.0;
                const double m_i = c.grain_masses ? s.grain_mass(c.mass_row, i) : mass;
                q.energy += 0.5 * m_i * v * v + u;
                if (c.lossy) q.dissipated += s.dissipated(m, i);
              }
              if (with_front && s.peak_time(m, i) >= 0 && i + 1 > q.front) q.front = i + 1;
            },
            ProbeReducer(result));
        // The drives' work, summed over their driven grains (a wall's is one value).
        const int driven = c.drive_slots;
        double work = 0;
        if (driven > 0)
          Kokkos::parallel_reduce(
              Kokkos::TeamVectorRange(team, driven), [&](int k, double& w) { w += s.drive_work(m, k); }, work);
        Kokkos::single(Kokkos::PerTeam(team), [&]() {
          result.work = work;
          // What acts on grain 0 from above, outside the grains' sum (a ring's last bond is in it).
          const double psi0 = s.r[0](m, 0);
          if (c.top == MemberConstants<Real>::Striker) {
            const double psi = double(s.striker(m, 0)), v = double(s.striker(m, 1)) / dt;
            result.striker_displacement = psi;
            result.striker_velocity = v;
            if (with_energy) {
              const double o = psi - psi0;
              result.energy += 0.5 * c.striker_mass * v * v - c.striker_weight * psi +
                               (o > 0 ? double(c.striker_force_scale) * math::pow(o, p + 1.0) / (p + 1.0) : 0.0);
            }
          } else if (c.top == MemberConstants<Real>::Wall && with_energy) {
            const double delta = c.precompressed ? 1.0 / double(c.top_inverse_scale) : 0.0;
            // A driven wall stands at its place at this step's time (a plain one at 0).
            const double d =
                c.top_drive >= 0 ? s.drives(c.drive_first + c.top_drive).value(double(s.step(m)) * dt) - psi0 : -psi0;
            result.energy += contact_energy(d, double(c.top_force_scale), delta);
          }
          out(m) = result;
        });
      });
}

// Velocity and displacement of every grain of every member into (member, grain) Views.
template <class ExecSpace, class Real>
void snapshot_members(
    const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s, int members, int max_grains,
    const Kokkos::View<double**, Kokkos::LayoutRight, typename ExecSpace::memory_space>& velocity,
    const Kokkos::View<double**, Kokkos::LayoutRight, typename ExecSpace::memory_space>& displacement) {
  Kokkos::parallel_for(
      "chainsim::snapshot",
      // Grains fastest (Iterate::Right): adjacent threads of a warp copy adjacent grains of the
      // LayoutRight rows (the default order on CUDA is Left: a warp would read one per row).
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2, Kokkos::Iterate::Right, Kokkos::Iterate::Right>>(
          space, {0, 0}, {members, max_grains}),
      KOKKOS_LAMBDA(int m, int i) {
        velocity(m, i) = double(s.r[1](m, i)) / s.constants(m).dt;
        displacement(m, i) = double(s.r[0](m, i));
      });
}

}  // namespace chainsim
