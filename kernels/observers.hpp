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

// Per member: energy above equilibrium, non-finite count, deepest grain with a leading peak.
struct MemberProbe {
  double energy = 0;
  double max_overlap = 0;  // largest overlap in the window, absolute (same units as diameter)
  int non_finite = 0;
  int front = 0;           // grains whose leading peak has passed (deepest index + 1)
};

// The four quantities of a probe in one team reduction (one pass over the window, one set of
// team barriers instead of four): sums for the count and the energy, maxima for the overlap and
// the front. Kokkos' reducer interface; Kokkos 3.x also joins through volatile references.
struct ProbeReducer {
  using reducer = ProbeReducer;
  using value_type = MemberProbe;
  using result_view_type = Kokkos::View<value_type, Kokkos::HostSpace, Kokkos::MemoryUnmanaged>;

  value_type* result;
  KOKKOS_INLINE_FUNCTION explicit ProbeReducer(value_type& v) : result(&v) {}

  KOKKOS_INLINE_FUNCTION void join(value_type& dest, const value_type& src) const {
    dest.non_finite += src.non_finite;
    dest.energy += src.energy;
    if (src.max_overlap > dest.max_overlap) dest.max_overlap = src.max_overlap;
    if (src.front > dest.front) dest.front = src.front;
  }
#if KOKKOS_VERSION < 40000
  KOKKOS_INLINE_FUNCTION void join(volatile value_type& dest, const volatile value_type& src) const {
    dest.non_finite += src.non_finite;
    dest.energy += src.energy;
    if (src.max_overlap > dest.max_overlap) dest.max_overlap = src.max_overlap;
    if (src.front > dest.front) dest.front = src.front;
  }
#endif
  // The overlap starts at the lowest double (a window of separated contacts has a negative
  // largest overlap); the front at 0 grains.
  KOKKOS_INLINE_FUNCTION void init(value_type& v) const {
    v.non_finite = 0;
    v.energy = 0;
    v.max_overlap = -DBL_MAX;
    v.front = 0;
  }
  KOKKOS_INLINE_FUNCTION value_type& reference() const { return *result; }
  KOKKOS_INLINE_FUNCTION result_view_type view() const { return result_view_type(result); }
  KOKKOS_INLINE_FUNCTION bool references_scalar() const { return true; }
};

template <class ExecSpace, class Real>
void probe_members(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s,
                   int members, bool with_energy, bool with_front,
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
        MemberProbe result;
        Kokkos::parallel_reduce(
            Kokkos::TeamVectorRange(team, window),
            [&](int i, MemberProbe& q) {
              q.non_finite += !(math::isfinite(s.r[0](m, i)) && math::isfinite(s.r[1](m, i)));
              // Overlap of contact i: delta + Delta (precompressed) or Delta (free).
              const double d = double(s.r[0](m, i)) - double(s.r[0](m, i + 1));
              const double delta = c.precompressed ? 1.0 / double(s.inverse_scale(c.profile, i)) : 0.0;
              const double o = c.precompressed ? d + delta : d;
              if (o > q.max_overlap) q.max_overlap = o;
              if (with_energy) {
                const double v = double(s.r[1](m, i)) / dt;
                const double coef = s.coefficient(c.profile, i);
                const double u = c.precompressed ? coef * delta * excess_energy(d / delta, p)
                                 : d > 0         ? coef * math::pow(d, p + 1.0) / (p + 1.0)
                                                 : 0.0;
                q.energy += 0.5 * mass * v * v + u;
              }
              if (with_front && s.peak_time(m, i) >= 0 && i + 1 > q.front) q.front = i + 1;
            },
            ProbeReducer(result));
        Kokkos::single(Kokkos::PerTeam(team), [&]() { out(m) = result; });
      });
}

// Velocity and displacement of every grain of every member into (member, grain) Views.
template <class ExecSpace, class Real>
void snapshot_members(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s,
                      int members, int max_grains,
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
