#include "model/chain.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <memory>
#include <tuple>

namespace chainsim {

namespace {
// a b / (a + b); where a b leaves the normal doubles (a striker of radius 1e300, a grain of 1e-200)
// a form that cannot overflow (a / (1 + a / b) for a < b tends to a).
double reduced_radius(double a, double b) {
  const double ab = a * b;
  if (ab >= DBL_MIN && ab <= DBL_MAX) return ab / (a + b);
  return a < b ? a / (1 + a / b) : b / (1 + b / a);
}

// "grain 1", "grains 1, 5" (1-based) for a few; "12 grains" for more.
std::string grain_list_text(const std::vector<int>& grains) {
  if (grains.size() > 4) return fmt::format("{} grains", grains.size());
  std::string listed;
  for (const int g : grains) listed += fmt::format("{}{}", listed.empty() ? "" : ", ", g + 1);
  return (grains.size() == 1 ? "grain " : "grains ") + listed;
}
}  // namespace

double contact_eta(const MemberSpec& m, int contact) {
  if (!m.profile) return m.eta;
  const double r_ref = m.diameter / 2;
  const double above = m.radius_of(contact);
  const double below = contact + 1 < m.grains      ? m.radius_of(contact + 1)
                       : m.bottom == End::Periodic ? m.radius_of(0)  // a ring closes on grain 0
                                                   : above;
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
  if (m.lattice.potential != Potential::PowerLaw || m.damping.any()) return true;  // (the lossy kernel's rows)
  if (!m.profile) return false;
  for (double x : m.profile->mass)
    if (x != m.profile->mass[0]) return true;
  return m.profile->mass[0] != m.mass;
}

namespace {

ChainStatics find_statics(const MemberSpec& m) {
  ChainStatics c;
  c.lightest = c.heaviest = m.mass;
  if (m.profile) {
    c.lightest = *std::min_element(m.profile->mass.begin(), m.profile->mass.end());
    c.heaviest = *std::max_element(m.profile->mass.begin(), m.profile->mass.end());
  }
  if (m.initial)
    for (double v : m.initial->velocity) c.fastest = std::max(c.fastest, std::abs(v));
  if (m.lattice.potential != Potential::PowerLaw) return c;
  const std::vector<double> overlaps = static_overlaps(m);
  const int contacts = m.bottom == End::Free ? m.grains - 1 : m.grains;
  for (int i = 0; i < contacts; ++i) {
    const double eta = contact_eta(m, i);
    c.eta_max = std::max(c.eta_max, eta);
    if (overlaps[i] > 0) c.k_linear = std::max(c.k_linear, m.p * eta * std::pow(overlaps[i], m.p - 1));
    const double reach = m.radius_of(i) + m.radius_of(i + 1 < m.grains ? i + 1 : i);
    if (c.overlapping < 0 && !(overlaps[i] < reach)) c.overlapping = i;
  }
  c.top = overlaps[0];
  return c;
}

}  // namespace

ChainStatics statics_of(const MemberSpec& m) {
  struct Entry {
    std::weak_ptr<const GrainProfile> profile;  // weak: a profile freed and another made at its address never matches
    std::weak_ptr<const InitialState> initial;
    std::tuple<int, double, double, double, double, double, double, End, Potential> chain;
    ChainStatics statics;
  };
  thread_local std::vector<Entry> cache;
  const auto chain = std::make_tuple(m.grains, m.diameter, m.mass, m.eta, m.p, m.gravity, m.precompression, m.bottom,
                                     m.lattice.potential);
  for (const Entry& e : cache)
    if (e.chain == chain && e.profile.lock() == m.profile && e.initial.lock() == m.initial) return e.statics;
  if (cache.size() >= 8) cache.clear();
  cache.push_back({m.profile, m.initial, chain, find_statics(m)});
  return cache.back().statics;
}

double striker_overlap(const MemberSpec& m) {
  const double big = m.striker.mass, small = m.mass_of(0), mu = big * small / (big + small), v = m.striker.velocity;
  const double eta = striker_eta(m), p = m.p;
  const double collision = std::pow((p + 1) * mu * v * v / (2 * eta), 1 / (p + 1));
  return std::max(collision, m.gravity > 0 ? std::pow(big * m.gravity / eta, 1 / p) : 0.0);
}

double drive_omega_max(const DriveSpec& d, double t_end) {
  const double until = std::max(0.0, std::min(d.end, t_end > 0 ? t_end : d.end) - d.start);
  const double f0 = drive_start_frequency(d);
  return 2 * M_PI * std::max(std::fabs(f0), std::isfinite(until) ? std::fabs(f0 + d.ramp * until) : 0.0);
}

double drive_start_phase(const DriveSpec& d) {
  double phase = d.cosine ? M_PI / 2 : 0.0;
  if (d.absolute_phase) {
    const double cycles = d.start / d.period + d.ramp * d.start * d.start / 2;
    phase += 2 * M_PI * (cycles - std::floor(cycles));
  }
  return phase;
}

double drive_start_frequency(const DriveSpec& d) {
  return d.absolute_phase && d.ramp != 0 ? 1 / d.period + d.ramp * d.start : 1 / d.period;
}

std::vector<double> drive_switches(const DriveSpec& d, double t_end) {
  std::vector<double> at;
  if (!d.any()) return at;
  if (drive_start_phase(d) != 0 && d.start > 0 && d.start < t_end) at.push_back(d.start);
  if (d.end < t_end) at.push_back(d.end);
  return at;
}

std::vector<double> drive_switches(const MemberSpec& m, double t_end) {
  std::vector<double> at;
  for (const DriveSpec& d : m.drives)
    for (const double t : drive_switches(d, t_end)) at.push_back(t);
  std::sort(at.begin(), at.end());
  at.erase(std::unique(at.begin(), at.end()), at.end());
  return at;
}

namespace {

// One drive for the model line: what it drives, its sinusoid and its window as run.
std::string drive_summary(const DriveSpec& d, double dt) {
  const std::string target = d.kind == DriveKind::Force
                                 ? (d.grains ? "force on " + grain_list_text(*d.grains) : "force on every grain")
                             : d.kind == DriveKind::TopWall ? "top wall"
                                                            : "bottom wall";
  // A switch on a step but for round-off shows the time as the scene gave it; one moved, both.
  auto when = [&](double run, double given, const char* key) {
    if (std::isnan(given)) return fmt::format("{}", run);
    if (std::abs(run - given) <= 1e-9 * dt) return fmt::format("{}", given);
    return fmt::format("{} (drive.{} = {} moved onto a step)", run, key, given);
  };
  std::string window = " from t = " + when(d.start, d.start_given, "start");
  if (std::isfinite(d.end)) window += " to " + when(d.end, d.end_given, "end");
  return fmt::format("drive: {}: {} {}(2 pi t / {}){}{}{}", target, d.amplitude, d.cosine ? "cos" : "sin", d.period,
                     d.ramp != 0 ? fmt::format(", frequency ramp {}", d.ramp) : "",
                     d.absolute_phase ? ", absolute phase (t from 0)" : "", window);
}

}  // namespace

std::string model_summary(const MemberSpec& m) {
  std::vector<std::string> parts;
  const LatticeSpec& l = m.lattice;
  switch (l.potential) {
    case Potential::Fput:
      parts.push_back(fmt::format("fput k1 = {} k2 = {} k3 = {}", l.k1, l.k2, l.k3));
      break;
    case Potential::Toda:
      parts.push_back(fmt::format("toda a = {} b = {}", l.a, l.b));
      break;
    case Potential::Morse:
      parts.push_back(fmt::format("morse depth = {} alpha = {}", l.depth, l.alpha));
      break;
    case Potential::LennardJones:
      parts.push_back(fmt::format("lennard_jones epsilon = {} spacing = {}", l.epsilon, l.spacing));
      break;
    default:
      break;
  }
  if (m.profile) parts.push_back("grains: " + m.profile->summary);
  const char* end_names[] = {"free", "wall", "periodic"};
  if (m.top != End::Free || m.bottom != End::Wall || l.potential != Potential::PowerLaw)  // a lattice's always
    parts.push_back(fmt::format("top {}, bottom {}", end_names[int(m.top)], end_names[int(m.bottom)]));
  if (m.precompression > 0) parts.push_back(fmt::format("precompression F0 = {}", m.precompression));
  if (m.striker.present)
    parts.push_back(fmt::format("striker M = {} v = {} R = {}", m.striker.mass, m.striker.velocity, m.striker.radius));
  if (m.initial) parts.push_back("initial: " + m.initial->summary);
  if (m.damping.any()) {
    const DampingSpec& d = m.damping;
    std::string losses;
    if (d.onsite > 0 && d.onsite_values)
      losses += fmt::format(" onsite per grain (largest {})", d.onsite);
    else if (d.onsite > 0)
      losses += fmt::format(" onsite {}{}", d.onsite,
                            d.onsite_grains ? fmt::format(" ({} grains)", d.onsite_grains->size()) : "");
    if (d.contact > 0) losses += fmt::format(" contact {}", d.contact);
    if (d.kuwabara_kono > 0) losses += fmt::format(" kuwabara_kono {}", d.kuwabara_kono);
    parts.push_back("damping" + losses);
  }
  for (const DriveSpec& d : m.drives) parts.push_back(drive_summary(d, m.dt));
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : "; ") + p;
  return out;
}

double bond_energy(const LatticeSpec& l, double r) {
  switch (l.potential) {
    case Potential::Fput:
      return r * r * (l.k1 / 2 + r * (l.k2 / 3 + r * l.k3 / 4));
    case Potential::Toda:
      return l.a / l.b * (std::expm1(-l.b * r) + l.b * r);
    case Potential::Morse: {
      const double e = -std::expm1(-l.alpha * r);  // 1 - exp(-alpha r)
      return l.depth * e * e;
    }
    case Potential::LennardJones: {
      const double x6 = std::pow(l.spacing / (l.spacing + r), 6);
      return l.epsilon * (x6 * x6 - 2 * x6 + 1);
    }
    default:
      return 0;
  }
}

double bond_stiffness(const LatticeSpec& l, double r) {
  switch (l.potential) {
    case Potential::Fput:
      return l.k1 + r * (2 * l.k2 + 3 * l.k3 * r);
    case Potential::Toda:
      return l.a * l.b * std::exp(-l.b * r);
    case Potential::Morse: {
      const double e = std::exp(-l.alpha * r);
      return 2 * l.depth * l.alpha * l.alpha * e * (2 * e - 1);
    }
    case Potential::LennardJones: {
      const double d = l.spacing + r, x6 = std::pow(l.spacing / d, 6);
      return l.epsilon * (156 * x6 * x6 - 84 * x6) / (d * d);
    }
    default:
      return 0;
  }
}

}  // namespace chainsim
