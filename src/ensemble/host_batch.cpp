// The host set-up of every batch, compiled once per precision: nothing in it depends on the
// execution space or the method, so the (space, method) batch templates share it.
#include "ensemble/host_batch.hpp"

namespace chainsim {

template <class Real>
ChainState<Real, Kokkos::HostSpace> host_batch_state(const std::vector<MemberSpec>& all,
                                                     const std::vector<int>& members, const BatchOptions& options,
                                                     int family, int values, bool fused) {
  return HostBatch<Real>(all, members, options, family, values, fused).state_;
}

template <class Real>
std::array<std::vector<double>, 6> drive_switch_jump(const MemberSpec& s, const BatchOptions& options, int family,
                                                     int values, const std::vector<double>& psi,
                                                     const std::vector<double>& velocity, double t) {
  return HostBatch<Real>({s}, {0}, options, family, values, false).switch_jump(s, 0, psi, velocity, t);
}

template std::array<std::vector<double>, 6> drive_switch_jump<double>(const MemberSpec&, const BatchOptions&, int, int,
                                                                      const std::vector<double>&,
                                                                      const std::vector<double>&, double);
template std::array<std::vector<double>, 6> drive_switch_jump<float>(const MemberSpec&, const BatchOptions&, int, int,
                                                                     const std::vector<double>&,
                                                                     const std::vector<double>&, double);

template ChainState<double, Kokkos::HostSpace> host_batch_state<double>(const std::vector<MemberSpec>&,
                                                                        const std::vector<int>&, const BatchOptions&,
                                                                        int, int, bool);
template ChainState<float, Kokkos::HostSpace> host_batch_state<float>(const std::vector<MemberSpec>&,
                                                                      const std::vector<int>&, const BatchOptions&, int,
                                                                      int, bool);

}  // namespace chainsim
