#include "model/chain.hpp"

#include <cmath>

namespace chainsim {

namespace {
double reduced_radius(double a, double b) { return a * b / (a + b); }
}  // namespace

double contact_eta(const MemberSpec& m, int contact) {
  if (!m.profile) return m.eta;
  const double r_ref = m.diameter / 2;
  const double above = m.radius_of(contact);
  const double below = contact + 1 < m.grains ? m.radius_of(contact + 1) : above;
  const double ratio = reduced_radius(above, below) / reduced_radius(r_ref, r_ref);
  return ratio == 1 ? m.eta : m.eta * std::sqrt(ratio);
}

double striker_eta(const MemberSpec& m) {
  const double r_ref = m.diameter / 2;
  const double ratio = reduced_radius(m.striker.radius, m.radius_of(0)) / reduced_radius(r_ref, r_ref);
  return ratio == 1 ? m.eta : m.eta * std::sqrt(ratio);
}

std::vector<double> static_forces(const MemberSpec& m) {
  std::vector<double> f(m.grains, m.precompression);
  if (!(m.gravity > 0)) return f;
  const bool equal = !m.profile || !needs_grain_masses(m);
  double above = 0;
  for (int i = 0; i < m.grains; ++i) {
    if (equal) {
      f[i] = m.mass * m.gravity * (i + 1);  // exactly the uniform chain's
    } else {
      above += m.profile->mass[i];
      f[i] = above * m.gravity;
    }
  }
  return f;
}

std::vector<double> static_overlaps(const MemberSpec& m) {
  std::vector<double> o = static_forces(m);
  for (int i = 0; i < m.grains; ++i) o[i] = o[i] > 0 ? std::pow(o[i] / contact_eta(m, i), 1.0 / m.p) : 0.0;
  return o;
}

bool needs_grain_masses(const MemberSpec& m) {
  if (m.lattice.potential != Potential::PowerLaw) return true;
  if (!m.profile) return false;
  for (double x : m.profile->mass)
    if (x != m.profile->mass[0]) return true;
  return m.profile->mass[0] != m.mass;
}

double bond_energy(const LatticeSpec& l, double r) {
  switch (l.potential) {
    case Potential::Fput: return r * r * (l.k1 / 2 + r * (l.k2 / 3 + r * l.k3 / 4));
    case Potential::Toda: return l.a / l.b * (std::expm1(-l.b * r) + l.b * r);
    case Potential::Morse: {
      const double e = -std::expm1(-l.alpha * r);  // 1 - exp(-alpha r)
      return l.depth * e * e;
    }
    case Potential::LennardJones: {
      const double x6 = std::pow(l.spacing / (l.spacing + r), 6);
      return l.epsilon * (x6 * x6 - 2 * x6 + 1);
    }
    default: return 0;
  }
}

double bond_stiffness(const LatticeSpec& l, double r) {
  switch (l.potential) {
    case Potential::Fput: return l.k1 + r * (2 * l.k2 + 3 * l.k3 * r);
    case Potential::Toda: return l.a * l.b * std::exp(-l.b * r);
    case Potential::Morse: {
      const double e = std::exp(-l.alpha * r);
      return 2 * l.depth * l.alpha * l.alpha * e * (2 * e - 1);
    }
    case Potential::LennardJones: {
      const double d = l.spacing + r, x6 = std::pow(l.spacing / d, 6);
      return l.epsilon * (156 * x6 * x6 - 84 * x6) / (d * d);
    }
    default: return 0;
  }
}

}  // namespace chainsim
