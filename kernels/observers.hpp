// Observers evaluated at sample times, each launched only when the scene asks for it.
#pragma once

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

template <class ExecSpace, class Real>
void probe_members(const ExecSpace& space, const ChainState<Real, typename ExecSpace::memory_space>& s,
                   int members, bool with_energy, bool with_front,
                   const Kokkos::View<MemberProbe*, typename ExecSpace::memory_space>& out) {
  ProfilingRegion region("chainsim::probe");
  using Policy = Kokkos::TeamPolicy<ExecSpace>;
  const bool on_host =
      Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible;
  Kokkos::parallel_for(
      "chainsim::probe", Policy(space, members, on_host ? 1 : 128),
      KOKKOS_LAMBDA(const typename Policy::member_type& team) {
        const int m = team.league_rank();
        const MemberConstants<Real> c = s.constants(m);
        const int window = s.window(m);
        MemberProbe result;

        int bad = 0;
        Kokkos::parallel_reduce(
            Kokkos::TeamVectorRange(team, window),
            [&](int i, int& n) {
              n += !(math::isfinite(s.r[0](m, i)) && math::isfinite(s.r[1](m, i)));
            },
            bad);
        result.non_finite = bad;

        // Overlap of contact i: delta + Delta (precompressed) or Delta (free).
        double overlap = 0;
        Kokkos::parallel_reduce(
            Kokkos::TeamVectorRange(team, window),
            [&](int i, double& hi) {
              double o = double(s.r[0](m, i)) - double(s.r[0](m, i + 1));
              if (c.precompressed) o += 1.0 / double(s.inverse_scale(c.profile, i));
              if (o > hi) hi = o;
            },
            Kokkos::Max<double>(overlap));
        result.max_overlap = overlap;

        if (with_energy) {
          const double p = c.p, dt = c.dt, mass = c.mass;
          double energy = 0;
          Kokkos::parallel_reduce(
              Kokkos::TeamVectorRange(team, window),
              [&](int i, double& e) {
                const double v = double(s.r[1](m, i)) / dt;
                const double d = double(s.r[0](m, i)) - double(s.r[0](m, i + 1));
                const double coef = s.coefficient(c.profile, i);
                double u;
                if (c.precompressed) {
                  const double delta = 1.0 / double(s.inverse_scale(c.profile, i));
                  u = coef * delta * excess_energy(d / delta, p);
                } else {
                  u = d > 0 ? coef * math::pow(d, p + 1.0) / (p + 1.0) : 0.0;
                }
                e += 0.5 * mass * v * v + u;
              },
              energy);
          result.energy = energy;
        }

        if (with_front) {
          int front = 0;
          Kokkos::parallel_reduce(
              Kokkos::TeamVectorRange(team, window),
              [&](int i, int& f) {
                if (s.peak_time(m, i) >= 0 && i + 1 > f) f = i + 1;
              },
              Kokkos::Max<int>(front));
          // Max's identity is INT_MIN: a member with no peak yet (v_i = 0) has front 0.
          result.front = front > 0 ? front : 0;
        }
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
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>(space, {0, 0}, {members, max_grains}),
      KOKKOS_LAMBDA(int m, int i) {
        velocity(m, i) = double(s.r[1](m, i)) / s.constants(m).dt;
        displacement(m, i) = double(s.r[0](m, i));
      });
}

}  // namespace chainsim
