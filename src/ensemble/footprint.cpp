#include "ensemble/footprint.hpp"

#include <algorithm>

namespace chainsim {

// How many scaled derivatives r_k a method keeps per grain (its state), by scene name: the
// integrators' `values` (kernels/integrators.hpp, checked against them in test_kernels.cpp),
// written out so that this host-only unit includes no Kokkos header.
int state_values(Method method) {
  if (method == Method::Gear6) return 6;
  if (method == Method::Verlet) return 3;
  return 4;
}

// At the final write: the device state and observers, the host's result tables, the file built in memory
// (at most the tables' size: HDF5's core driver), and a checkpoint's copy of the state.
double estimated_bytes(const Scene& scene) {
  const double M = double(scene.members.size());
  const double K = double(scene.observe.snapshots.size());
  const double S = double(sample_times(scene).size() + 1);
  const ObserveSpec& o = scene.observe;
  double n_max = 0, device = 0;
  for (const auto& m : scene.members) {
    n_max = std::max(n_max, double(m.grains));
    const double real = m.precision == Precision::Float ? 4 : 8;
    const double state = (m.grains + 1) * real * (state_values(m.method) + 1);
    // the leading peaks' arrays whatever is watched (the kernel watches them always)
    device += 2 * state + (m.grains + 1) * (16 + 8 * o.pulse) + m.grains * K * 2 * 8;
  }
  const double per_grain = 2 * o.leading_peak + 2 * o.pulse + (2 + o.snapshot_acceleration) * K;  // M x N_max
  const double per_sample = 3 * o.energy + 3 * o.front;                  // tables M x S
  double tables = 8 * M * (n_max * per_grain + S * per_sample + K + 64);
  if (o.series.any()) {  // M x T stops x G grains, five quantities and the times: at most
    double T = S;
    for (const auto& m : scene.members)
      T = std::max(T, S + (o.series.every_steps > 0 ? double(m.steps / o.series.every_steps) : 0.0));
    tables += 8 * M * T * (5 * double(o.series.grains.size()) + 1);
  }
  return device + 2 * tables + 2 * n_max * 8 * 4 * o.leading_peak;  // + the gathers' copies
}

}  // namespace chainsim
