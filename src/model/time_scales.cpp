// The time scales of a member's chain (the fastest linear mode, the signal's collision, losses and
// drive) and the time step dt = "auto" takes from them (model/scene.hpp declares them).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "model/chain.hpp"
#include "model/scene.hpp"

namespace chainsim {
namespace {

// The energy the signal can put into one contact, the kick's m_1 v_i^2 / 2 or, for a striker,
// that of the top grain leaving an elastic two-body collision at 2 M v / (M + m_1) (for M = m_1
// the kick's); an initial state's fastest grain against a neighbour moving oppositely.
double signal_energy(const MemberSpec& m, const ChainStatics& c) {
  const double m1 = m.mass_of(0);
  double v1 = m.v_i;
  if (m.striker.present) v1 = 2 * m.striker.mass * m.striker.velocity / (m.striker.mass + m1);
  // reduced mass m / 2 at relative speed 2 v for the initial state
  return std::max(0.5 * m1 * v1 * v1, c.heaviest * c.fastest * c.fastest);
}

// The compression r > 0 at which a lattice bond holds energy e, V(-r) = e; where V stops
// growing before (FPUT with k2 > 0, k3 = 0: the bond breaks) the top of its barrier.
double bond_compression(const LatticeSpec& l, double e) {
  double lo = 0, hi;
  if (l.potential == Potential::LennardJones) {
    hi = l.spacing;  // V -> infinity as the spacing closes
  } else {
    hi = std::sqrt(2 * e / bond_stiffness(l, 0));  // the harmonic estimate
    for (int k = 0; k < 200 && bond_energy(l, -hi) < e; ++k) {
      if (bond_energy(l, -2 * hi) <= bond_energy(l, -hi)) return hi;
      hi *= 2;
    }
  }
  for (int k = 0; k < 200 && hi - lo > 1e-15 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (bond_energy(l, -mid) < e ? lo : hi) = mid;
  }
  return hi;
}

// The fastest decay the explicit step must resolve: gamma / m of the lightest grain on its own and
// 4 gamma_c / m for a dashpot between two (its relative motion; a contact's or a bond's), the
// Kuwabara-Kono one at `overlap`.
double fastest_decay(const MemberSpec& m, double lightest, double overlap) {
  const DampingSpec& d = m.damping;
  if (!d.onsite_values) return (d.onsite + 4 * (d.contact + d.kuwabara_kono * std::sqrt(overlap))) / lightest;
  double onsite = 0;  // gamma_i / m_i of the fastest grain
  for (std::size_t i = 0; i < d.onsite_values->size(); ++i)
    onsite = std::max(onsite, (*d.onsite_values)[i] / m.mass_of(int(i)));
  return onsite + 4 * (d.contact + d.kuwabara_kono * std::sqrt(overlap)) / lightest;
}

// time_scales beyond the paper's chain: per-grain masses (the lightest grain against the
// stiffest contact), precompression, a striker, lattice bonds.
TimeScales model_time_scales(const MemberSpec& m) {
  const ChainStatics c = statics_of(m);
  const double e = signal_energy(m, c), lightest = c.lightest;
  TimeScales t;
  if (m.lattice.potential != Potential::PowerLaw) {
    const double k0 = bond_stiffness(m.lattice, 0);
    t.linear = 2 * std::sqrt(k0 / lightest);
    if (e > 0) {
      const double r = bond_compression(m.lattice, e);
      const double k = std::max(bond_stiffness(m.lattice, -r), bond_stiffness(m.lattice, r));
      if (k > k0) t.kick = 2 * std::sqrt(k / lightest);  // a kick only stiffer than the linear chain counts
    }
    if (m.damping.any()) t.linear = std::max(t.linear, fastest_decay(m, lightest, 0.0));
    return t;
  }
  const double p = m.p;
  if (c.k_linear > 0) t.linear = 2 * std::sqrt(c.k_linear / lightest);
  // All of the signal's energy in the stiffest contact, e = eta o^(p+1) / (p+1); a scale of its
  // own where it is nonlinear, beyond the top's static overlap (as for the paper's chain).
  const double o = std::pow((p + 1) * e / c.eta_max, 1 / (p + 1));
  if (e > 0 && o > c.top) t.kick = 2 * std::sqrt(p * c.eta_max * std::pow(o, p - 1) / lightest);
  if (m.striker.present) {
    const double big = m.striker.mass, small = m.mass_of(0), mu = big * small / (big + small), v = m.striker.velocity;
    const double eta = striker_eta(m), os = std::pow((p + 1) * mu * v * v / (2 * eta), 1 / (p + 1));
    t.kick = std::max(t.kick, 2 * std::sqrt(p * eta * std::pow(os, p - 1) / std::min(big, small)));
  }
  if (m.damping.any()) {
    // The Kuwabara-Kono decay at the largest overlap: the kick's, or the deepest static one.
    const double deepest = m.gravity > 0 ? std::pow(m.grains * m.mass * m.gravity / m.eta, 1 / p) : 0.0;
    t.linear = std::max(t.linear, fastest_decay(m, lightest, std::max(e > 0 ? o : 0.0, deepest)));
  }
  return t;
}

}  // namespace

TimeScales time_scales(const MemberSpec& m) {
  if (m.profile || m.lattice.potential != Potential::PowerLaw || m.striker.present || m.precompression > 0 ||
      m.initial || m.damping.any() || m.driven()) {
    TimeScales t = model_time_scales(m);
    for (const DriveSpec& d : m.drives)
      t.linear = std::max(t.linear, d.omega_max);  // the drives' own periods, resolved as a mode's
    return t;
  }
  const double p = m.p, eta = m.eta, mass = m.mass;
  auto omega = [&](double overlap) {
    return overlap > 0 ? 2 * std::sqrt(p * eta * std::pow(overlap, p - 1) / mass) : 0.0;
  };
  TimeScales t;
  // Linear waves: the stiffest static contact (the deepest for p >= 1, the top one for p < 1).
  if (m.gravity > 0) t.linear = omega(std::pow(mass * m.gravity * (p >= 1 ? m.grains : 1) / eta, 1 / p));
  // The kick: a two-grain collision, m v^2 / 2 = eta o^(p+1) / (p+1); it only sets a scale of
  // its own when it is nonlinear, o beyond the top's static overlap (paper Eq. 9 against Eq. 7).
  const double o = std::pow((p + 1) * mass * m.v_i * m.v_i / (2 * eta), 1 / (p + 1));
  const double top = m.gravity > 0 ? std::pow(mass * m.gravity / eta, 1 / p) : 0.0;
  if (m.v_i > 0 && o > top) t.kick = omega(o);
  return t;
}

double auto_time_step(const MemberSpec& m) {
  const TimeScales t = time_scales(m);
  if (!(t.linear > 0 || t.kick > 0) || !std::isfinite(t.linear + t.kick))
    throw SceneError("integrator.dt = \"auto\": needs a time scale: a kick (v_i > 0) or gravity");
  // Peak error ~ c (omega dt)^q, measured per method on the weak-kick (linear) and the v_i = 1e3
  // (kick) cases; C = 0.8 c^(-1/q) (verlet's linear 0.6: a strong pulse
  // in a precompressed chain, v_i = 6, needs it). gear6 loses its fifth order when contacts open (v_i >~ 1).
  struct Fit {
    double C, q;
  };
  Fit linear{0.8 * 5.1, 4}, kick{0.8 * 1.5, 4};
  if (m.method == Method::Gear6) linear = {0.8 * 7.8, 5}, kick = {0.8 * 0.43, 4};
  if (m.method == Method::Verlet) linear = {0.6 * 5.4, 2}, kick = {0.8 * 18, 2};
  auto step = [&](double omega, Fit f) {
    return omega > 0 ? std::min(0.5, f.C * std::pow(m.accuracy, 1 / f.q)) / omega : HUGE_VAL;
  };
  return std::min(step(t.linear, linear), step(t.kick, kick));
}

double energy_time_step(const MemberSpec& m, double t_end, double max_energy_drift) {
  // Measured on a 2-grain chain (p 1.01, v_i 1e-6: both modes fully excited, the worst case)
  // at dt 2e-3 .. 2.5e-4: |drift| grows linearly in time at c omega (omega dt)^5, gear4 c =
  // 6.5e-3, gear6 1.4e-3. Long chains excite the top mode far less (paper-fig2 at the accuracy
  // step drifted 1.6e-4 where this predicts 1e-1), so the bound costs them steps it need not.
  if (m.method == Method::Verlet) return HUGE_VAL;  // symplectic: bounded energy error, no drift
  const double omega = time_scales(m).linear;
  if (!(omega > 0) || !(t_end > 0)) return HUGE_VAL;
  const double c = m.method == Method::Gear6 ? 1.4e-3 : 6.5e-3;
  return std::pow(0.25 * max_energy_drift / (c * omega * t_end), 0.2) / omega;
}

}  // namespace chainsim
