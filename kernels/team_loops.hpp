// The loops of a team over a member's grains: a plain loop the host compiler vectorises (a team
// is one thread there), or the team's threads and vector lanes on a GPU.
#pragma once

#include <Kokkos_Core.hpp>

namespace chainsim {

// Runs f(i) for i in [begin, end) across the team. On host backends a team is one thread and
// the loop is a plain loop the compiler vectorises; on GPUs it spreads over threads and lanes.
template <class ExecSpace, class TeamMember, class F>
KOKKOS_FORCEINLINE_FUNCTION void for_each_grain(const TeamMember& team, int begin, int end, const F& f) {
  if constexpr (Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible) {
    (void)team;
#pragma GCC ivdep
    for (int i = begin; i < end; ++i) f(i);
  } else {
    Kokkos::parallel_for(Kokkos::TeamVectorRange(team, begin, end), f);
  }
}

// The sum of f(i) over [begin, end) across the team, in double. On the host eight running sums
// (one would be a chain of dependent adds, and GCC vectorises no floating-point sum unasked), on
// devices the team's reduction.
template <class ExecSpace, class TeamMember, class F>
KOKKOS_INLINE_FUNCTION double sum_over_grains(const TeamMember& team, int begin, int end, const F& f) {
  if constexpr (Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible) {
    (void)team;
    constexpr int lanes = 8;
    double part[lanes] = {};
    int i = begin;
    for (; i + lanes <= end; i += lanes)
      for (int l = 0; l < lanes; ++l) part[l] += f(i + l);
    for (int l = 0; i < end; ++i, ++l) part[l] += f(i);
    double total = 0;
    for (int l = 0; l < lanes; ++l) total += part[l];
    return total;
  } else {
    double total = 0;
    Kokkos::parallel_reduce(
        Kokkos::TeamVectorRange(team, begin, end), [&](int i, double& sum) { sum += f(i); }, total);
    return total;
  }
}

}  // namespace chainsim
