// The chain models in `chainsim analyze`: what each member is, the laws that skip it, a striker's
// restitution, the far end, Toda's soliton; see model_analysis.hpp.
#include "analysis/model_analysis.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <ostream>

#include "analysis/analysis.hpp"
#include "analysis/fit.hpp"
#include "analysis/missing.hpp"
#include "io/json.hpp"

namespace chainsim {
namespace {

std::vector<std::string> split_parts(const std::string& summary) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (start < summary.size()) {
    const std::size_t end = summary.find("; ", start);
    parts.push_back(summary.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 2;
  }
  return parts;
}

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// The number after " KEY = " in a summary part (model_summary writes "{}" of a double, which
// reads back exactly); NaN without it.
double value_after(const std::string& part, const std::string& key) {
  const std::string tag = " " + key + " = ";
  const std::size_t at = part.find(tag);
  if (at == std::string::npos) return kNaN;
  const char* begin = part.c_str() + at + tag.size();
  char* end = nullptr;
  const double x = std::strtod(begin, &end);
  return end == begin ? kNaN : x;
}

// The part's word after `key ` up to a comma or the end ("top wall, bottom free").
std::string word_after(const std::string& part, const std::string& key) {
  const std::size_t at = part.find(key + " ");
  if (at == std::string::npos) return "";
  const std::size_t from = at + key.size() + 1, to = part.find_first_of(", ", from);
  return part.substr(from, to == std::string::npos ? std::string::npos : to - from);
}

double mass_of(const RunResults& r, std::size_t m, int grain) {
  if (r.has_grains && grain < int(r.grain_mass.cols) && std::isfinite(r.grain_mass(m, grain)))
    return r.grain_mass(m, grain);
  return r.members.mass[m];
}

double radius_of(const RunResults& r, std::size_t m, int grain) {
  if (r.has_grains && grain < int(r.grain_radius.cols) && std::isfinite(r.grain_radius(m, grain)))
    return r.grain_radius(m, grain);
  return r.members.diameter[m] / 2;
}

// The force a lattice bond pushes with when compressed by d: -V'(r) at r = -d (scene.hpp's
// conventions, as model/chain.cpp's bond_energy).
double bond_force(const ModelSpec& s, double d) {
  const double* k = s.bond;
  if (s.potential == "fput") return d * (k[0] - d * (k[1] - d * k[2]));
  if (s.potential == "toda") return k[0] * std::expm1(k[1] * d);
  if (s.potential == "morse") {
    const double e = std::exp(k[1] * d);
    return 2 * k[0] * k[1] * e * (e - 1);
  }
  if (s.potential == "lennard_jones") {
    const double x = k[1] - d, u = std::pow(k[1] / x, 6);
    return 12 * k[0] / x * (u * u - u);
  }
  return kNaN;
}

// The laws of analysis.cpp that mean nothing for this member, and why.
void skip_laws(MemberModel& model) {
  const ModelSpec& s = model.spec;
  if (s.lattice()) {
    model.speed_law = false;
    model.skipped.push_back(
        {"speed ~ v_peak^((p-1)/(p+1))", "the amplitude scaling of a one-sided power-law contact; a " + s.potential +
                                             " bond has length and energy scales of its own"});
    model.skipped.push_back({"regime and crossover depth (paper Eq. 7/9)",
                             "Delta/delta of one-sided contacts under gravity; a lattice chain has no gravity and "
                             "/pulse/max_compression holds bond compressions"});
  } else if (s.drive) {
    model.speed_law = false;
    model.skipped.push_back({"speed ~ v_peak^((p-1)/(p+1))",
                             "the drive feeds energy in at its own frequency: no single pulse, no amplitude scaling"});
  } else if (s.damping) {
    model.speed_law = false;
    model.skipped.push_back({"speed ~ v_peak^((p-1)/(p+1))",
                             "the losses' rate is a time scale of its own: the pulse decays, no amplitude scaling"});
  } else if (s.precompression > 0) {
    model.speed_law = false;
    model.skipped.push_back({"speed ~ v_peak^((p-1)/(p+1))",
                             "the precompression F0 sets a force scale: the speed depends on v_peak against the "
                             "sound speed of the compressed chain, not on v_peak alone"});
  }
}

// The chain beyond (p, eta, mass, gravity): the summary without what drives it (a striker's
// speed), so the members of a sweep over the drive share one chain.
std::string chain_of(const std::string& summary) {
  std::string out;
  for (const std::string& part : split_parts(summary)) {
    std::string kept = part;
    if (starts_with(part, "striker ")) {
      const std::size_t v = part.find(" v = "), r = part.find(" R = ");
      if (v != std::string::npos && r != std::string::npos) kept = part.substr(0, v) + part.substr(r);
    }
    out += (out.empty() ? "" : "; ") + kept;
  }
  return out;
}

StrikerImpact striker_impact(const RunResults& r, std::size_t m) {
  StrikerImpact s;
  s.mass = r.striker_mass[m];
  s.speed = r.striker_speed[m];
  const double g = r.members.gravity[m], v0 = s.speed, M = s.mass;
  const bool single = m < r.members.precision.size() && r.members.precision[m] == "float";
  const double tolerance = (single ? 1e-5 : 1e-9) * std::abs(v0);
  const std::size_t S = r.striker_time.cols;
  const double* t = r.striker_time.row(m);
  const double* v = r.striker_velocity.row(m);
  const double* psi = r.striker_displacement.row(m);
  std::size_t samples = 0;  // the record up to the first missing sample (a stopped member)
  while (samples < S && std::isfinite(t[samples]) && std::isfinite(v[samples])) ++samples;
  if (samples >= 1) s.final_ratio = v[samples - 1] / v0;
  auto free_over = [&](std::size_t i) { return std::abs(v[i + 1] - v[i] - g * (t[i + 1] - t[i])) <= tolerance; };
  std::size_t first_free = 0;
  bool in_contact = false;
  for (std::size_t i = 0; i + 1 < samples; ++i) {
    const bool free = free_over(i);
    if (!free && !in_contact) ++s.contacts;
    if (free && in_contact && first_free == 0) first_free = i;
    in_contact = !free;
  }
  if (first_free == 0) {
    s.note = samples < 3 ? "too few /striker samples" : "still touching the chain at the end of the record";
    return s;
  }
  const std::size_t i = first_free;
  s.separated_after = t[i - 1];
  s.separated_by = t[i];
  s.separation_time = 0.5 * (t[i - 1] + t[i]);
  s.restitution = (v[i] - g * (t[i] - s.separation_time)) / v0;
  s.handed_energy = 0.5 * M * v0 * v0 - (0.5 * M * v[i] * v[i] - M * g * psi[i]);
  s.handed_fraction = s.handed_energy / (0.5 * M * v0 * v0);
  return s;
}

// The input energy: E(0) above equilibrium as the energy observer booked it, else the drive's.
double input_energy(const RunResults& r, std::size_t m, const MemberModel& model) {
  if (r.has_energy && r.energy_total.cols > 0 && std::isfinite(r.energy_total(m, 0)) && r.energy_total(m, 0) > 0)
    return r.energy_total(m, 0);
  if (model.has_striker) return 0.5 * model.striker.mass * model.striker.speed * model.striker.speed;
  const double v = r.members.v_i[m];
  return v > 0 ? 0.5 * mass_of(r, m, 0) * v * v : kNaN;
}

// The largest force on the bottom wall over the run (see model_analysis.hpp).
void wall_force(const RunResults& r, std::size_t m, const ModelSpec& spec, FarEnd& f) {
  const int N = int(r.members.grains[m]);
  if (!r.has_pulse) {
    f.note = "peak force: run with observe.pulse = true (the per-step largest compression of the last contact)";
    return;
  }
  const double x = r.max_compression(m, N - 1), p = r.members.p[m], g = r.members.gravity[m];
  if (!std::isfinite(x)) {
    f.note = "no compression recorded at the bottom contact (a stopped member)";
    return;
  }
  if (spec.lattice()) {
    f.static_force = 0;
    f.peak_force = bond_force(spec, x);
    return;
  }
  if (g > 0 || spec.precompression > 0) {
    double weight = 0;
    for (int i = 0; i < N; ++i) weight += mass_of(r, m, i);
    f.static_force = g > 0 ? g * weight : spec.precompression;
    f.peak_force = f.static_force * std::pow(1 + x, p);
    return;
  }
  const double ratio = radius_of(r, m, N - 1) / (r.members.diameter[m] / 2);
  const double eta_floor = ratio == 1 ? r.members.eta[m] : r.members.eta[m] * std::sqrt(ratio);
  f.static_force = 0;
  f.peak_force = x > 0 ? eta_floor * std::pow(x, p) : 0.0;
}

FarEnd far_end(const RunResults& r, std::size_t m, const MemberModel& model) {
  FarEnd f;
  f.boundary = model.spec.bottom;
  f.last_grains = kFarEndGrains;
  const int N = int(r.members.grains[m]);
  if (model.spec.bottom == "periodic") {
    f.note = "a ring has no far end";
    return f;
  }
  f.input_energy = input_energy(r, m, model);
  if (r.has_peaks) {
    f.arrival_time = r.peak_time(m, N - 1);
    double largest = kNaN;
    for (int i = std::max(0, N - kFarEndGrains); i < N; ++i) {
      const double vp = r.peak_value(m, i);
      if (std::isfinite(vp)) largest = std::fmax(largest, 0.5 * mass_of(r, m, i) * vp * vp);
    }
    f.transmitted_energy = largest;
    f.transmitted_fraction = largest / f.input_energy;
    if (!std::isfinite(largest)) f.note = fmt::format("no leading peak in the last {} grains", kFarEndGrains);
  } else {
    f.note = "transmitted energy and arrival: run with observe.leading_peak = true";
  }
  if (model.spec.bottom == "wall") {
    std::string why;
    std::swap(why, f.note);
    wall_force(r, m, model.spec, f);
    if (!why.empty()) f.note = why + (f.note.empty() ? "" : "; " + f.note);
  }
  return f;
}

// Over the deepest quarter of the window, where the leading soliton has left the kick's tail
// furthest behind: its mean peak and its speed (a line through the peak times).
TodaSolitonCheck toda_check(const RunResults& r, std::size_t m, const MemberAnalysis& a, const MemberModel& model) {
  TodaSolitonCheck c;
  const double ta = model.spec.bond[0], tb = model.spec.bond[1];
  if (!a.horizontal || model.spec.profile) {
    c.note = "defined for a horizontal chain of equal grains";
    return c;
  }
  std::vector<double> depth, time;
  double sum = 0;
  if (r.has_peaks && a.n_max - a.n_min >= 8)
    for (int n = a.n_max - (a.n_max - a.n_min) / 4; n <= a.n_max; ++n) {
      const double vp = r.peak_value(m, n - 1), tp = r.peak_time(m, n - 1);
      if (!std::isfinite(vp) || !std::isfinite(tp)) continue;
      depth.push_back(n), time.push_back(tp), sum += vp;
    }
  if (depth.size() < 3) {
    c.note = "no leading pulse measured over the window";
    return c;
  }
  c.grains[0] = int(depth.front()), c.grains[1] = int(depth.back());
  c.peak_velocity = sum / double(depth.size());
  c.measured_speed = fit_line(time, depth).slope;
  c.kappa = toda_kappa(c.peak_velocity, ta, tb, a.mass);
  c.exact_speed = toda_speed(c.kappa, ta, tb, a.mass);
  c.relative_error = c.measured_speed / c.exact_speed - 1;
  return c;
}

// A member's last finite sample of a series and its time (NaN, NaN where it has none).
void last_sample(const Table& time, const Table& value, std::size_t m, double& t, double& v) {
  for (std::size_t i = value.cols; i-- > 0;)
    if (std::isfinite(value(m, i))) {
      t = time(m, i), v = value(m, i);
      return;
    }
}

// max |/energy/drift| over the samples: the balance where losses or a drive exist (NaN without /energy).
double worst_balance(const RunResults& r, std::size_t m) {
  double worst = NAN;
  if (r.has_energy)
    for (std::size_t i = 0; i < r.energy_drift.cols; ++i) worst = std::fmax(worst, std::abs(r.energy_drift(m, i)));
  return worst;
}

Losses losses_of(const RunResults& r, std::size_t m, double input) {
  Losses l;
  last_sample(r.losses_time, r.dissipated, m, l.time, l.dissipated);
  l.fraction = l.dissipated / input;
  l.worst_balance = worst_balance(r, m);
  return l;
}

DriveWork drive_work_of(const RunResults& r, std::size_t m) {
  DriveWork d;
  last_sample(r.drive_time, r.drive_work, m, d.time, d.work);
  d.worst_balance = worst_balance(r, m);
  return d;
}

std::string json_skipped(const std::vector<SkippedLaw>& list) {
  std::string s = "[";
  for (std::size_t i = 0; i < list.size(); ++i)
    s += fmt::format(R"({}{{"law": {}, "reason": {}}})", i ? ", " : "", json::string(list[i].law),
                     json::string(list[i].reason));
  return s + "]";
}

std::string json_member(const MemberAnalysis& a) {
  const MemberModel& mm = a.model;
  const ModelSpec& s = mm.spec;
  std::string striker = "null", soliton = "null";
  if (mm.has_striker) {
    const StrikerImpact& i = mm.striker;
    striker = fmt::format(
        R"({{"mass": {}, "speed": {}, "restitution": {}, "separated_after": {}, "separated_by": {}, )"
        R"("separation_time": {}, "handed_energy": {}, "handed_fraction": {}, "final_ratio": {}, "contacts": {}, )"
        R"("note": {}}})",
        json::number(i.mass), json::number(i.speed), json::number(i.restitution), json::number(i.separated_after),
        json::number(i.separated_by), json::number(i.separation_time), json::number(i.handed_energy),
        json::number(i.handed_fraction), json::number(i.final_ratio), i.contacts, json::string(i.note));
  }
  if (mm.toda) {
    const TodaSolitonCheck& c = mm.soliton;
    soliton = fmt::format(
        R"({{"grains": [{}, {}], "peak_velocity": {}, "kappa": {}, "exact_speed": {}, "measured_speed": {}, )"
        R"("relative_error": {}, "note": {}}})",
        c.grains[0], c.grains[1], json::number(c.peak_velocity), json::number(c.kappa), json::number(c.exact_speed),
        json::number(c.measured_speed), json::number(c.relative_error), json::string(c.note));
  }
  std::string loss_json = "null";
  if (mm.has_losses)
    loss_json = fmt::format(R"({{"time": {}, "dissipated": {}, "fraction": {}, "worst_balance": {}}})",
                            json::number(mm.losses.time), json::number(mm.losses.dissipated),
                            json::number(mm.losses.fraction), json::number(mm.losses.worst_balance));
  std::string drive_json = "null";
  if (mm.has_drive)
    drive_json = fmt::format(R"({{"time": {}, "work": {}, "worst_balance": {}}})", json::number(mm.drive.time),
                             json::number(mm.drive.work), json::number(mm.drive.worst_balance));
  const FarEnd& f = mm.far_end;
  const std::string far = fmt::format(
      R"({{"boundary": {}, "arrival_time": {}, "peak_force": {}, "static_force": {}, "input_energy": {}, )"
      R"("transmitted_energy": {}, "transmitted_fraction": {}, "last_grains": {}, "note": {}}})",
      json::string(f.boundary), json::number(f.arrival_time), json::number(f.peak_force), json::number(f.static_force),
      json::number(f.input_energy), json::number(f.transmitted_energy), json::number(f.transmitted_fraction),
      f.last_grains, json::string(f.note));
  return fmt::format(
      R"({{"index": {}, "summary": {}, "potential": {}, "top": {}, "bottom": {}, "precompression": {}, )"
      R"("speed_law": {}, "skipped": {}, "striker": {}, "far_end": {}, "toda_soliton": {}, "losses": {}, )"
      R"("drive": {}}})",
      a.index, json::string(mm.summary), json::string(s.potential), json::string(s.top), json::string(s.bottom),
      json::number(s.precompression), mm.speed_law ? "true" : "false", json_skipped(mm.skipped), striker, far, soliton,
      loss_json, drive_json);
}

std::string cell(double x, const char* spec) { return std::isfinite(x) ? fmt::format(spec, x) : std::string("-"); }

}  // namespace

ModelSpec parse_model(const std::string& law, const std::string& summary) {
  ModelSpec s;
  if (law == "fput" || law == "toda" || law == "morse" || law == "lennard_jones") s.potential = law;
  for (const std::string& part : split_parts(summary)) {
    if (starts_with(part, "fput ")) {
      s.bond[0] = value_after(part, "k1"), s.bond[1] = value_after(part, "k2"), s.bond[2] = value_after(part, "k3");
    } else if (starts_with(part, "toda ")) {
      s.bond[0] = value_after(part, "a"), s.bond[1] = value_after(part, "b");
    } else if (starts_with(part, "morse ")) {
      s.bond[0] = value_after(part, "depth"), s.bond[1] = value_after(part, "alpha");
    } else if (starts_with(part, "lennard_jones ")) {
      s.bond[0] = value_after(part, "epsilon"), s.bond[1] = value_after(part, "spacing");
    } else if (starts_with(part, "top ")) {
      s.top = word_after(part, "top"), s.bottom = word_after(part, "bottom");
    } else if (starts_with(part, "precompression ")) {
      s.precompression = value_after(part, "F0");
    } else if (starts_with(part, "striker ")) {
      s.striker = true;
      s.striker_mass = value_after(part, "M"), s.striker_speed = value_after(part, "v"),
      s.striker_radius = value_after(part, "R");
    } else if (starts_with(part, "grains: ")) {
      s.profile = true;
    } else if (starts_with(part, "initial: ")) {
      s.initial = true;
    } else if (starts_with(part, "damping")) {
      s.damping = true;
    } else if (starts_with(part, "drive: ")) {
      s.drive = true;
    }
  }
  return s;
}

double toda_speed(double kappa, double a, double b, double mass) {
  return std::sqrt(a * b / mass) * std::sinh(kappa) / kappa;
}

double toda_kappa(double v_max, double a, double b, double mass) {
  auto peak = [&](double k) { return 2 / b * std::sqrt(a * b / mass) * std::sinh(k) * std::tanh(k / 2); };
  double lo = 0, hi = 1;
  while (peak(hi) < v_max && hi < 700) hi *= 2;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {  // peak(k) grows with k: bisection
    const double mid = 0.5 * (lo + hi);
    (peak(mid) < v_max ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

void describe_model(const RunResults& r, std::size_t m, MemberAnalysis& a) {
  MemberModel& mm = a.model;
  mm.summary = r.has_model && m < r.model_summary.size() ? r.model_summary[m] : "";
  mm.spec = parse_model(m < r.members.law.size() ? r.members.law[m] : "", mm.summary);
  mm.chain = chain_of(mm.summary);
  skip_laws(mm);
  mm.has_striker = r.has_striker && m < r.striker_speed.size() && std::isfinite(r.striker_speed[m]);
  if (mm.has_striker && !(a.v_i > 0)) a.v_i = r.striker_speed[m];  // the drive of a struck chain
  if (mm.spec.initial && !(a.v_i > 0) && r.has_peaks) {            // launched by [initial] alone
    double largest = kNaN;
    for (std::size_t i = 0; i < r.peak_value.cols; ++i) largest = std::fmax(largest, r.peak_value(m, i));
    if (largest > 0) a.v_i = largest;
  }
}

void analyze_model(const RunResults& r, std::size_t m, MemberAnalysis& a) {
  MemberModel& mm = a.model;
  if (mm.has_striker) mm.striker = striker_impact(r, m);
  mm.far_end = far_end(r, m, mm);
  mm.has_losses = r.has_losses && m < r.dissipated.rows && r.dissipated.cols > 0 && std::isfinite(r.dissipated(m, 0));
  if (mm.has_losses) mm.losses = losses_of(r, m, mm.far_end.input_energy);
  mm.has_drive = r.has_drive && m < r.drive_work.rows && r.drive_work.cols > 0 && std::isfinite(r.drive_work(m, 0));
  if (mm.has_drive) mm.drive = drive_work_of(r, m);
  mm.toda = mm.spec.potential == "toda";
  if (mm.toda) mm.soliton = toda_check(r, m, a, mm);
}

std::string models_json(const Analysis& an) {
  std::string s = "[";
  for (std::size_t i = 0; i < an.members.size(); ++i) s += (i ? ", " : "") + json_member(an.members[i]);
  return s + "]";
}

namespace {

// The striker at its first separation from the chain, per member with a striker.
void print_striker_impacts(const Analysis& an, std::ostream& os) {
  os << "\nStriker at its first separation from the chain (restitution v_after / v_before, < 0: it bounced back):\n";
  os << fmt::format("{:>3} {:>8} {:>8} {:>12} {:>18} {:>12} {:>9} {:>9} {:>10}\n", "#", "M", "v", "restitution",
                    "separated in", "E handed", "fraction", "contacts", "v_end / v");
  for (const auto& a : an.members) {
    if (!a.model.has_striker) continue;
    const StrikerImpact& s = a.model.striker;
    os << fmt::format("{:>3} {:>8.4g} {:>8.4g} {:>12} {:>18} {:>12} {:>9} {:>9} {:>10}\n", a.index, s.mass, s.speed,
                      cell(s.restitution, "{:+.5f}"),
                      std::isfinite(s.separated_by) ? fmt::format("({:.4g}, {:.4g}]", s.separated_after, s.separated_by)
                                                    : std::string("-"),
                      cell(s.handed_energy, "{:.5g}"), cell(s.handed_fraction, "{:.5f}"), s.contacts,
                      cell(s.final_ratio, "{:+.4f}"));
    if (!s.note.empty()) os << "      " << s.note << "\n";
  }
}

// The Toda members' leading peak against the exact soliton of its amplitude.
void print_toda_solitons(const Analysis& an, std::ostream& os) {
  os << "\nToda members: the exact soliton of the measured leading peak, c = sqrt(ab/m) sinh(kappa) / kappa:\n";
  for (const auto& a : an.members) {
    if (!a.model.toda) continue;
    const TodaSolitonCheck& c = a.model.soliton;
    if (!c.note.empty()) {
      os << fmt::format("{:>3} {}\n", a.index, c.note);
      continue;
    }
    os << fmt::format(
        "{:>3} grains {}-{}: v_peak {:.6g}, kappa {:.6g}, exact speed {:.6g}, measured {:.6g} (relative {:+.2e})\n",
        a.index, c.grains[0], c.grains[1], c.peak_velocity, c.kappa, c.exact_speed, c.measured_speed, c.relative_error);
  }
}

}  // namespace

void print_models(const Analysis& an, std::ostream& os) {
  bool beyond = false;
  for (const auto& a : an.members) beyond |= !a.model.summary.empty();
  if (!beyond) return;
  os << "\nChain models (what each member is; the laws above that do not apply to it):\n";
  for (const auto& a : an.members) {
    const MemberModel& mm = a.model;
    os << fmt::format("{:>3} {}\n", a.index, mm.summary.empty() ? "no model beyond the paper's chain" : mm.summary);
    for (const auto& k : mm.skipped) os << fmt::format("      skipped: {}: {}\n", k.law, k.reason);
  }
  os << fmt::format(
      "\nFar end (bottom): peak force on the wall (from /pulse), the bottom grain's leading-peak time, and the\n"
      "largest m_n v_peak(n)^2 / 2 over the last {} grains against the energy put in:\n",
      kFarEndGrains);
  os << fmt::format("{:>3} {:>8} {:>12} {:>12} {:>10} {:>12} {:>12} {:>10}\n", "#", "bottom", "peak force", "at rest",
                    "arrival", "E_far", "E_in", "E_far/E_in");
  for (const auto& a : an.members) {
    const FarEnd& f = a.model.far_end;
    os << fmt::format("{:>3} {:>8} {:>12} {:>12} {:>10} {:>12} {:>12} {:>10}\n", a.index, f.boundary,
                      cell(f.peak_force, "{:.5g}"), cell(f.static_force, "{:.5g}"), cell(f.arrival_time, "{:.4g}"),
                      cell(f.transmitted_energy, "{:.4g}"), cell(f.input_energy, "{:.4g}"),
                      cell(f.transmitted_fraction, "{:.4f}"));
    if (!f.note.empty()) os << "      " << f.note << "\n";
  }
  bool any_striker = false, any_toda = false, any_losses = false, any_drive = false;
  for (const auto& a : an.members)
    any_striker |= a.model.has_striker, any_toda |= a.model.toda, any_losses |= a.model.has_losses,
        any_drive |= a.model.has_drive;
  if (any_drive) {
    os << "\nDrive ([drive]): its work by the end of the record, and the balance (E + D - W - E(0)) / max(E(0), E + "
          "D):\n";
    os << fmt::format("{:>3} {:>10} {:>12} {:>12}\n", "#", "t", "work", "worst balance");
    for (const auto& a : an.members) {
      if (!a.model.has_drive) continue;
      const DriveWork& d = a.model.drive;
      os << fmt::format("{:>3} {:>10} {:>12} {:>12}\n", a.index, cell(d.time, "{:.4g}"), cell(d.work, "{:.5g}"),
                        cell(d.worst_balance, "{:.1e}"));
    }
  }
  if (any_losses) {
    os << "\nLosses ([damping]): energy dissipated by the end of the record, and the balance (E + D - E(0)) / E(0):\n";
    os << fmt::format("{:>3} {:>10} {:>12} {:>10} {:>12}\n", "#", "t", "dissipated", "of E_in", "worst balance");
    for (const auto& a : an.members) {
      if (!a.model.has_losses) continue;
      const Losses& l = a.model.losses;
      os << fmt::format("{:>3} {:>10} {:>12} {:>10} {:>12}\n", a.index, cell(l.time, "{:.4g}"),
                        cell(l.dissipated, "{:.5g}"), cell(l.fraction, "{:.4f}"), cell(l.worst_balance, "{:.1e}"));
    }
  }
  if (any_striker) print_striker_impacts(an, os);
  if (any_toda) print_toda_solitons(an, os);
}

}  // namespace chainsim
