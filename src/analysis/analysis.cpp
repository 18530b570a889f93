// Power-law analysis of a run (the computing; analysis_file.cpp writes /analysis); see analysis.hpp.
#include "analysis/analysis.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <map>
#include <ostream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "analysis/missing.hpp"
#include "io/json.hpp"

namespace chainsim {
namespace {

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  const double hi = v[h];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + h));
}

std::vector<LocalExponent> octaves(const std::vector<double>& q, int n_start, int limit) {
  std::vector<LocalExponent> out;
  for (int a = std::max(n_start, 1); 2 * a <= limit; a *= 2) {
    const PowerLawFit f = fit_depth(q, a, 2 * a);
    if (!f.ok()) continue;
    out.push_back({a, 2 * a, f.exponent, f.exponent_error});
  }
  return out;
}

DepthLaw depth_law(const std::string& name, const std::string& unit, const std::vector<double>& q,
                   int n_min, int n_max, int limit) {
  DepthLaw law;
  law.name = name;
  law.unit = unit;
  law.fit = fit_depth(q, n_min, n_max);
  law.local = octaves(q, n_min, limit);
  if (!law.local.empty()) {
    double lo = law.local.front().exponent, hi = lo;
    for (const auto& l : law.local) lo = std::min(lo, l.exponent), hi = std::max(hi, l.exponent);
    law.local_spread = hi - lo;
  }
  if (!law.fit.ok()) {
    law.verdict = "no data";
  } else if (law.local.size() < 2) {
    law.verdict = fmt::format("exponent {:.3f}; window too short to judge the drift", law.fit.exponent);
  } else {
    law.power_law = law.local_spread <= std::min(kPowerLawSpread, std::abs(law.fit.exponent) / 3);
    const auto& a = law.local.front();
    const auto& b = law.local.back();
    law.verdict = law.power_law
                      ? fmt::format("power law, exponent {:.3f} (local exponents span {:.3f})",
                                    law.fit.exponent, law.local_spread)
                      : fmt::format("not a single power law: local exponent {:.3f} at n = {}-{}, {:.3f} at n = {}-{}",
                                    a.exponent, a.n_min, a.n_max, b.exponent, b.n_min, b.n_max);
  }
  return law;
}

// The leading positive lobe of a velocity profile v[0..grains): peak index and sum over the lobe.
// The front is the deepest grain above 1% of the largest velocity; the peak the first maximum
// above it; the lobe runs up from the peak while v falls and stays positive, and down while v > 0.
bool leading_lobe(const double* v, int grains, int& peak, double& sum) {
  double vmax = 0;
  for (int i = 0; i < grains; ++i)
    if (std::isfinite(v[i])) vmax = std::max(vmax, v[i]);
  if (!(vmax > 0)) return false;
  int j = -1;
  for (int i = grains - 1; i >= 0; --i)
    if (v[i] > 1e-2 * vmax) {
      j = i;
      break;
    }
  if (j < 0) return false;
  while (j > 0 && v[j - 1] >= v[j]) --j;
  peak = j;
  int lo = j, hi = j;
  while (lo > 0 && v[lo - 1] > 0 && v[lo - 1] <= v[lo]) --lo;
  while (hi + 1 < grains && v[hi + 1] > 0) ++hi;
  sum = 0;
  for (int i = lo; i <= hi; ++i) sum += v[i];
  return true;
}

// A member's leading-peak record, per grain (index grain - 1).
struct PeakRecord {
  std::vector<double> peak, time, psi;  // psi: NaN without /pulse
  int deepest = 0;                      // the deepest grain with a leading peak
};

PeakRecord peak_record(const RunResults& r, std::size_t m, int N) {
  PeakRecord q;
  q.peak.resize(N), q.time.resize(N), q.psi.assign(N, kNaN);
  for (int i = 0; i < N; ++i) {
    q.peak[i] = r.peak_value(m, i);
    q.time[i] = r.peak_time(m, i);
    if (std::isfinite(q.peak[i])) q.deepest = i + 1;
    if (r.has_pulse) q.psi[i] = r.pulse_displacement(m, i);
  }
  return q;
}

void describe_member(const MemberTable& mt, std::size_t m, MemberAnalysis& a) {
  a.index = int(m);
  a.v_i = mt.v_i[m];
  a.p = mt.p[m];
  a.gravity = mt.gravity[m];
  a.eta = mt.eta[m];
  a.mass = mt.mass[m];
  a.grains = int(mt.grains[m]);
  a.horizontal = !(a.gravity > 0);
  a.speed_profile.assign(a.grains, kNaN);
  a.length_profile.assign(a.grains, kNaN);
}

// The fit window (see analysis.hpp) and the member's status: whether it can be fitted, and how
// its run ended when that was not well.
void choose_window(const RunResults& r, std::size_t m, const PeakRecord& q, const AnalysisOptions& o,
                   MemberAnalysis& a) {
  a.usable_depth = std::min(q.deepest, std::max(1, int(std::floor(0.95 * a.grains))));
  const int usable = a.usable_depth;
  a.n_max = std::min(o.n_max, usable);
  a.n_min = o.n_min;
  if (!o.window_set && a.n_max < 2 * a.n_min) a.n_min = std::max(2, a.n_max / 4);
  a.status = a.n_max - a.n_min >= 2 ? "ok"
                                    : fmt::format("the leading peak reaches only grain {}: window [{}, {}] too short",
                                                  usable, a.n_min, a.n_max);
  if (m < r.status_code.size() && r.status_code[m] != int(Status::Ok))  // fit what the run reached, say so
    a.status = fmt::format("run status {} ({}); {}", status_name(static_cast<Status>(r.status_code[m])),
                           m < r.status_message.size() ? r.status_message[m] : "", a.status);
}

void fit_leading_peak(const std::vector<double>& peak, MemberAnalysis& a) {
  a.peak = fit_depth(peak, a.n_min, a.n_max);
  const int mid = int(std::lround(std::sqrt(double(a.n_min) * a.n_max)));
  const PowerLawFit lower = fit_depth(peak, a.n_min, mid), upper = fit_depth(peak, mid, a.n_max);
  if (lower.ok() && upper.ok()) a.systematic = 0.5 * std::abs(upper.exponent - lower.exponent);
  a.local = octaves(peak, a.n_min, a.usable_depth);
  a.asymptote = depth_asymptote(a.local, a.p);
}

// Speed and pulse length grain by grain, then the four signal properties as laws in depth.
void signal_properties(const PeakRecord& q, MemberAnalysis& a) {
  const int usable = a.usable_depth;
  for (int n = 1; n <= usable; ++n) {
    const int h = std::max(2, n / 20);
    if (n - h < 1 || n + h > usable) continue;
    const double dt = q.time[n + h - 1] - q.time[n - h - 1];
    if (std::isfinite(dt) && dt > 0) a.speed_profile[n - 1] = 2.0 * h / dt;
  }
  for (int i = 0; i < usable; ++i) {
    const double c = a.speed_profile[i];
    if (std::isfinite(c) && std::isfinite(q.psi[i]) && q.psi[i] > 0 && q.peak[i] > 0)
      a.length_profile[i] = c * q.psi[i] / q.peak[i];
  }
  a.speed = depth_law("speed", "grains per unit time", a.speed_profile, a.n_min, a.n_max, usable);
  a.pulse_length = depth_law("pulse_length", "grains", a.length_profile, a.n_min, a.n_max, usable);
  a.displacement = depth_law("displacement", "length (diameter = 100)", q.psi, a.n_min, a.n_max, usable);
  a.peak_velocity = depth_law("peak_velocity", "velocity", q.peak, a.n_min, a.n_max, usable);
}

// Snapshots: the leading lobe's width against W(n) where the lobe sits.
void check_widths(const RunResults& r, std::size_t m, MemberAnalysis& a) {
  const std::size_t K = r.snapshot_request.size(), NM = r.max_grains();
  for (std::size_t k = 0; k < K && NM > 0; ++k) {
    if (!std::isfinite(r.snapshot_time(m, k)) || r.snapshot_velocity.size() < (m * K + k + 1) * NM) continue;
    const double* v = r.snapshot_velocity.data() + (m * K + k) * NM;
    int pk = 0;
    double sum = 0;
    if (!leading_lobe(v, a.grains, pk, sum) || pk + 1 < a.n_min || pk + 1 > a.usable_depth) continue;
    a.width_checks.push_back({r.snapshot_time(m, k), pk + 1, sum / v[pk], a.length_profile[pk]});
  }
}

// A horizontal member's solitary wave (see analysis.hpp).
SolitaryWave solitary_wave(const RunResults& r, std::size_t m, const PeakRecord& q, const MemberAnalysis& a) {
  SolitaryWave s;
  std::vector<double> tt, nn;
  double sum = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  int count = 0;
  for (int n = a.n_min; n <= a.n_max; ++n) {
    if (!std::isfinite(q.time[n - 1]) || !std::isfinite(q.peak[n - 1])) continue;
    tt.push_back(q.time[n - 1]);
    nn.push_back(n);
    sum += q.peak[n - 1];
    lo = std::min(lo, q.peak[n - 1]);
    hi = std::max(hi, q.peak[n - 1]);
    ++count;
  }
  if (count >= 3) {
    const LineFit line = fit_line(tt, nn);  // n = n0 + c t
    s.speed = line.slope;
    s.speed_error = line.slope_error;
    s.peak_velocity = sum / count;
    s.peak_ratio = s.peak_velocity / a.v_i;
    s.peak_variation = (hi - lo) / s.peak_velocity;
  }
  // psi behind the pulse: the latest snapshot whose pulse has left 40 grains behind it.
  const std::size_t K = r.snapshot_request.size(), NM = r.max_grains();
  for (std::size_t k = K; k-- > 0 && NM > 0;) {
    if (!std::isfinite(r.snapshot_time(m, k))) continue;
    const double* v = r.snapshot_velocity.data() + (m * K + k) * NM;
    const double* d = r.snapshot_displacement.data() + (m * K + k) * NM;
    int pk = 0;
    double lobe = 0;
    if (!leading_lobe(v, a.grains, pk, lobe) || pk < a.n_min + 40 || pk + 1 > a.usable_depth) continue;
    s.displacement = median(std::vector<double>(d + pk - 30, d + pk - 10));
    break;
  }
  if (!std::isfinite(s.displacement)) {
    std::vector<double> found;
    for (int n = a.n_min; n <= a.n_max; ++n) found.push_back(q.psi[n - 1]);
    s.displacement = median(found);
  }
  s.width = s.speed * s.displacement / s.peak_velocity;
  return s;
}

// Regime, paper Eq. 7 / 9, from the largest compression ratio of each contact; the crossover depth.
void classify_regime(const RunResults& r, std::size_t m, const AnalysisOptions& o, MemberAnalysis& a) {
  if (!r.has_pulse) {
    a.regime = "unknown (run with observe.pulse = true)";
    return;
  }
  auto ratio = [&](int n) { return r.max_compression(m, n - 1); };  // contact n, 1-based
  const int contacts = std::min(a.usable_depth, a.grains - 1);
  std::vector<double> top;
  for (int n = o.top_first; n <= std::min(o.top_last, contacts); ++n) top.push_back(ratio(n));
  if (top.empty()) {
    a.regime = "unknown (pulse too short)";
  } else {
    a.top_ratio = median(top);
    a.top_ratio_min = *std::min_element(top.begin(), top.end());
    a.top_ratio_max = *std::max_element(top.begin(), top.end());
    a.regime = a.top_ratio_min > 1 ? "quasisolitary" : a.top_ratio_max < 1 ? "oscillatory" : "crossover";
  }
  if (contacts >= 1 && ratio(1) < 1) {
    a.crossover_note = "ratio below 1 from contact 1 (n_c < 1)";
    a.quasisolitary_fraction = 0;
    return;
  }
  for (int n = 2; n <= contacts; ++n) {
    const double r0 = ratio(n - 1), r1 = ratio(n);
    if (!(r1 < 1)) continue;
    if (r1 > 0 && r0 > 0)
      a.crossover_depth = std::exp(std::log(n - 1.0) + std::log(r0) / (std::log(r0) - std::log(r1)) *
                                                            (std::log(double(n)) - std::log(n - 1.0)));
    else
      a.crossover_depth = n - 1 + (r0 - 1) / (r0 - r1);
    break;
  }
  if (std::isfinite(a.crossover_depth)) {
    a.quasisolitary_fraction =
        std::clamp(std::log(a.crossover_depth / a.n_min) / std::log(double(a.n_max) / a.n_min), 0.0, 1.0);
  } else if (contacts >= 1) {
    a.crossover_note = fmt::format("ratio above 1 down to contact {}", contacts);
    a.quasisolitary_fraction = 1;
  }
}

void analyze_member(const RunResults& r, std::size_t m, const AnalysisOptions& o, MemberAnalysis& a) {
  describe_member(r.members, m, a);
  describe_model(r, m, a);
  if (!r.has_peaks) {
    a.status = "no /peaks in the file (run with observe.leading_peak = true)";
    a.regime = "unknown";
    return;
  }
  if (!(a.v_i > 0)) {
    a.status = "not kicked (v_i = 0)";
    a.regime = "none";
    return;
  }
  const PeakRecord q = peak_record(r, m, a.grains);
  choose_window(r, m, q, o, a);
  fit_leading_peak(q.peak, a);
  signal_properties(q, a);
  check_widths(r, m, a);
  if (a.horizontal) {
    a.regime = "horizontal (no gravity)";
    a.solitary = solitary_wave(r, m, q, a);
    return;
  }
  classify_regime(r, m, o, a);
}

using ChainKey = std::tuple<double, double, double, double, std::string>;  // p, eta, mass, gravity, model

// ---------------------------------------------------------------------------------------------
// JSON

std::string json_fit(const PowerLawFit& f) {
  return fmt::format(R"({{"exponent": {}, "exponent_stderr": {}, "prefactor": {}, "r2": {}, "points": {}}})",
                     json::number(f.exponent), json::number(f.exponent_error), json::number(f.prefactor),
                     json::number(f.r2), f.points);
}

std::string json_local(const std::vector<LocalExponent>& local) {
  std::string s = "[";
  for (std::size_t i = 0; i < local.size(); ++i)
    s += fmt::format(R"({}{{"n_min": {}, "n_max": {}, "exponent": {}, "exponent_stderr": {}}})", i ? ", " : "",
                     local[i].n_min, local[i].n_max, json::number(local[i].exponent),
                     json::number(local[i].exponent_error));
  return s + "]";
}

std::string json_law(const DepthLaw& l) {
  return fmt::format(
      R"({{"exponent": {}, "exponent_stderr": {}, "r2": {}, "unit": {}, "power_law": {}, "local_spread": {}, )"
      R"("verdict": {}, "local_exponents": {}}})",
      json::number(l.fit.exponent), json::number(l.fit.exponent_error), json::number(l.fit.r2), json::string(l.unit),
      l.power_law ? "true" : "false", json::number(l.local_spread), json::string(l.verdict), json_local(l.local));
}

std::string json_scaling(const ChainScaling& c) {
  std::string members = "[";
  for (std::size_t i = 0; i < c.members.size(); ++i) members += (i ? ", " : "") + std::to_string(c.members[i]);
  members += "]";
  return fmt::format(
      R"({{"relation": {}, "p": {}, "eta": {}, "mass": {}, "gravity": {}, "fit": {}, "expected": {}, "members": {}}})",
      json::string(c.relation), json::number(c.p), json::number(c.eta), json::number(c.mass), json::number(c.gravity),
      json_fit(c.fit), json::number(c.expected), members);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

AnalysisOptions parse_window(const std::string& text, AnalysisOptions base) {
  const auto colon = text.find(':');
  auto bad = [&](const std::string& why) {
    return std::invalid_argument(fmt::format("--window {}: {} (expected N_MIN:N_MAX, e.g. 50:1500)", text, why));
  };
  if (colon == std::string::npos) throw bad("no ':'");
  long a = 0, b = 0;
  try {
    std::size_t used = 0;
    const std::string sa = text.substr(0, colon), sb = text.substr(colon + 1);
    a = std::stol(sa, &used);
    if (used != sa.size()) throw bad("not whole numbers");
    b = std::stol(sb, &used);
    if (used != sb.size()) throw bad("not whole numbers");
  } catch (const std::invalid_argument&) {
    throw bad("not whole numbers");
  } catch (const std::out_of_range&) {
    throw bad("out of range");
  }
  if (a < 1) throw bad("N_MIN must be >= 1");
  if (b < a + 2) throw bad("N_MAX must exceed N_MIN by at least 2");
  if (b > 1000000000) throw bad("N_MAX too large");
  base.n_min = int(a);
  base.n_max = int(b);
  base.window_set = true;
  return base;
}

Analysis analyze(const RunResults& r, const AnalysisOptions& o) {
  Analysis out;
  out.options = o;
  const std::size_t M = r.member_count();
  out.members.resize(M);
  for (std::size_t m = 0; m < M; ++m) {
    analyze_member(r, m, o, out.members[m]);
    analyze_model(r, m, out.members[m]);
  }

  // Scaling across members of one chain.
  std::map<ChainKey, std::vector<int>> chains;
  for (const auto& a : out.members) chains[{a.p, a.eta, a.mass, a.gravity, a.model.chain}].push_back(a.index);
  for (const auto& [key, idx] : chains) {
    ChainScaling c;
    std::tie(c.p, c.eta, c.mass, c.gravity, std::ignore) = key;
    std::vector<double> x, y;
    if (c.gravity > 0) {
      c.relation = "crossover_depth ~ v_i^B";
      for (int i : idx) {
        const auto& a = out.members[i];
        if (std::isfinite(a.crossover_depth) && a.crossover_depth >= 2) {  // n_c < 2: the kicked contact itself
          x.push_back(a.v_i);
          y.push_back(a.crossover_depth);
          c.members.push_back(i);
        }
      }
    } else {
      c.relation = "speed ~ v_peak^B";
      c.expected = (c.p - 1) / (c.p + 1);
      for (int i : idx) {
        const auto& s = out.members[i].solitary;
        if (std::isfinite(s.speed) && std::isfinite(s.peak_velocity) && out.members[i].model.speed_law) {
          x.push_back(s.peak_velocity);
          y.push_back(s.speed);
          c.members.push_back(i);
        }
      }
    }
    if (x.size() < 2) continue;
    c.fit = fit_power_law(x, y);
    (c.gravity > 0 ? out.crossover : out.solitary).push_back(c);
  }
  out.kick_scaling = kick_scalings(r, out);
  return out;
}

std::string analysis_json(const Analysis& an) {
  std::string s = fmt::format(
      R"({{"window_default": [20, 1500], "window_requested": [{}, {}], "top_contacts": [{}, {}], )"
      R"("power_law_spread": {}, "members": [)",
      an.options.n_min, an.options.n_max, an.options.top_first, an.options.top_last, kPowerLawSpread);
  for (std::size_t i = 0; i < an.members.size(); ++i) {
    const MemberAnalysis& a = an.members[i];
    std::string checks = "[";
    for (std::size_t k = 0; k < a.width_checks.size(); ++k) {
      const auto& w = a.width_checks[k];
      checks +=
          fmt::format(R"({}{{"time": {}, "grain": {}, "snapshot_width": {}, "profile_width": {}}})", k ? ", " : "",
                      json::number(w.time), w.grain, json::number(w.snapshot_width), json::number(w.profile_width));
    }
    checks += "]";
    std::string solitary = "null";
    if (a.horizontal)
      solitary = fmt::format(
          R"({{"speed": {}, "speed_stderr": {}, "peak_velocity": {}, "peak_ratio": {}, "peak_variation": {}, )"
          R"("displacement": {}, "width": {}}})",
          json::number(a.solitary.speed), json::number(a.solitary.speed_error), json::number(a.solitary.peak_velocity),
          json::number(a.solitary.peak_ratio), json::number(a.solitary.peak_variation),
          json::number(a.solitary.displacement), json::number(a.solitary.width));
    s += fmt::format(
        R"({}{{"index": {}, "v_i": {}, "p": {}, "gravity": {}, "eta": {}, "grains": {}, "status": {}, )"
        R"("exponent": {}, "exponent_stderr": {}, "exponent_systematic": {}, "window": [{}, {}], )"
        R"("usable_depth": {}, "points": {}, "r2": {}, "regime": {}, "top_ratio": {}, "top_ratio_range": [{}, {}], )"
        R"("crossover_depth": {}, "crossover_note": {}, "quasisolitary_fraction": {}, "local_exponents": {}, )"
        R"("properties": {{"speed": {}, "pulse_length": {}, "displacement": {}, "peak_velocity": {}}}, )"
        R"("width_checks": {}, "solitary": {}}})",
        i ? ", " : "", a.index, json::number(a.v_i), json::number(a.p), json::number(a.gravity), json::number(a.eta),
        a.grains, json::string(a.status), json::number(a.peak.exponent), json::number(a.peak.exponent_error),
        json::number(a.systematic), a.n_min, a.n_max, a.usable_depth, a.peak.points, json::number(a.peak.r2),
        json::string(a.regime), json::number(a.top_ratio), json::number(a.top_ratio_min), json::number(a.top_ratio_max),
        json::number(a.crossover_depth), json::string(a.crossover_note), json::number(a.quasisolitary_fraction),
        json_local(a.local), json_law(a.speed), json_law(a.pulse_length), json_law(a.displacement),
        json_law(a.peak_velocity), checks, solitary);
  }
  s += "], \"depth\": " + depth_json(an) + ", \"crossover_scaling\": [";
  for (std::size_t i = 0; i < an.crossover.size(); ++i) s += (i ? ", " : "") + json_scaling(an.crossover[i]);
  s += "], \"solitary_scaling\": [";
  for (std::size_t i = 0; i < an.solitary.size(); ++i) s += (i ? ", " : "") + json_scaling(an.solitary[i]);
  return s + "], \"models\": " + models_json(an) + "}";
}

namespace {

// The leading peak's exponent per member, its regime and crossover depth.
void print_peak_exponents(const Analysis& an, std::ostream& os) {
  const AnalysisOptions& o = an.options;
  os << fmt::format(
      "Leading velocity peak v_peak(n) ~ n^k, least squares in log-log over the window "
      "({}[{}, {}], clipped to the depth the peak reached);\n"
      "regime from the largest Delta_n/delta_n over contacts {}..{} (paper Eq. 7/9), n_c where it falls through 1.\n",
      o.window_set ? "" : "default ", o.n_min, o.n_max, o.top_first, o.top_last);
  os << fmt::format("{:>3} {:>7} {:>4} {:>9} {:>8} {:>7} {:>11} {:>8}  {:<24} {:>9} {:>8}\n", "#", "v_i", "p",
                    "exponent", "stderr", "drift", "window", "r2", "regime", "top ratio", "n_c");
  for (const auto& a : an.members) {
    os << fmt::format("{:>3} {:>7.4g} {:>4.3g} {:>9} {:>8} {:>7} {:>11} {:>8}  {:<24} {:>9} {:>8}\n", a.index, a.v_i,
                      a.p, fmt_or_dash(a.peak.exponent, "{:.4f}"), fmt_or_dash(a.peak.exponent_error, "{:.1e}"),
                      fmt_or_dash(a.systematic, "{:.4f}"), fmt::format("{}-{}", a.n_min, a.n_max),
                      fmt_or_dash(a.peak.r2, "{:.5f}"), a.regime, fmt_or_dash(a.top_ratio, "{:.3g}"),
                      std::isfinite(a.crossover_depth)                ? fmt::format("{:.1f}", a.crossover_depth)
                      : a.crossover_note.rfind("ratio below", 0) == 0 ? std::string("<1")
                      : a.crossover_note.rfind("ratio above", 0) == 0 ? fmt::format(">{}", a.usable_depth)
                                                                      : std::string("-"));
    if (a.status != "ok") os << "      " << a.status << "\n";
  }
  os << "(stderr: formal least-squares error; drift: half the difference between the exponents of the window's two "
        "halves)\n";
}

// Horizontal chains (gravity 0): the solitary wave over the window, and its speed across kicks.
void print_horizontal(const Analysis& an, std::ostream& os) {
  bool any_horizontal = false;
  for (const auto& a : an.members) any_horizontal |= a.horizontal;
  if (!any_horizontal) return;
  os << "\nHorizontal chains (gravity 0), the solitary wave over the window:\n";
  os << fmt::format("{:>3} {:>7} {:>4} {:>12} {:>12} {:>10} {:>10} {:>10}\n", "#", "v_i", "p", "speed", "v_peak",
                    "v_peak/v_i", "variation", "width");
  for (const auto& a : an.members) {
    if (!a.horizontal) continue;
    const auto& s = a.solitary;
    os << fmt::format("{:>3} {:>7.4g} {:>4.3g} {:>12} {:>12} {:>10} {:>10} {:>10}\n", a.index, a.v_i, a.p,
                      fmt_or_dash(s.speed, "{:.5g}"), fmt_or_dash(s.peak_velocity, "{:.5g}"),
                      fmt_or_dash(s.peak_ratio, "{:.5f}"), fmt_or_dash(s.peak_variation, "{:.1e}"),
                      fmt_or_dash(s.width, "{:.3f}"));
  }
  os << "(speed in grains per unit time; width = c psi / v_peak in grains, the equivalent rectangular width)\n";
  for (const auto& c : an.solitary)
    os << fmt::format("  p = {:.3g}: speed ~ v_peak^{:.5f}{} over {} members; (p - 1)/(p + 1) = {:.5f}\n", c.p,
                      c.fit.exponent,
                      std::isfinite(c.fit.exponent_error) ? fmt::format(" +- {:.1e}", c.fit.exponent_error) : "",
                      c.members.size(), c.expected);
}

}  // namespace

void print_analysis(const Analysis& an, std::ostream& os) {
  print_peak_exponents(an, os);
  os << "\nLocal exponents of the leading peak over octaves of depth:\n";
  for (const auto& a : an.members) {
    std::string line = fmt::format("{:>3} {:>7.4g} ", a.index, a.v_i);
    for (const auto& l : a.local) line += fmt::format(" {}-{}: {:.3f}", l.n_min, l.n_max, l.exponent);
    os << line << "\n";
  }
  print_depth_asymptotes(an, os);

  os << "\nSignal properties as power laws in depth, exponent over the window (* = not a single power law: the local\n"
        "exponents span more than " << kPowerLawSpread << " or more than a third of |exponent|):\n";
  os << fmt::format("{:>3} {:>7} {:>12} {:>14} {:>14} {:>14}   {}\n", "#", "v_i", "speed", "pulse length",
                    "displacement", "peak velocity", "pulse length at n_min..n_max [grains], speed [grains/time]");
  auto cell = [](const DepthLaw& l) {
    if (!l.fit.ok()) return std::string("-");
    return fmt::format("{:.3f}{}", l.fit.exponent, l.power_law ? " " : "*");
  };
  for (const auto& a : an.members) {
    auto at = [&](const std::vector<double>& q, int n) { return n >= 1 && n <= int(q.size()) ? q[n - 1] : kNaN; };
    os << fmt::format(
        "{:>3} {:>7.4g} {:>12} {:>14} {:>14} {:>14}   W {}..{}, c {}..{}\n", a.index, a.v_i, cell(a.speed),
        cell(a.pulse_length), cell(a.displacement), cell(a.peak_velocity),
        fmt_or_dash(at(a.length_profile, a.n_min), "{:.2f}"), fmt_or_dash(at(a.length_profile, a.n_max), "{:.2f}"),
        fmt_or_dash(at(a.speed_profile, a.n_min), "{:.1f}"), fmt_or_dash(at(a.speed_profile, a.n_max), "{:.1f}"));
  }
  bool any_check = false;
  double worst = 0;
  for (const auto& a : an.members)
    for (const auto& w : a.width_checks)
      if (std::isfinite(w.profile_width) && !a.horizontal) {
        any_check = true;
        worst = std::max(worst, std::abs(w.snapshot_width / w.profile_width - 1));
      }
  if (any_check)
    os << fmt::format("(pulse length W = c psi / v_peak agrees with the snapshots' lobe sums to within {:.1f}%)\n",
                      100 * worst);

  if (!an.crossover.empty()) {
    os << "\nCrossover depth across kicks (members with n_c >= 2):\n";
    for (const auto& c : an.crossover)
      os << fmt::format("  p = {:.3g}, eta = {:.5g}: n_c = {:.3g} * v_i^{:.3f} +- {:.3f} over {} members (r2 {:.4f})\n",
                        c.p, c.eta, c.fit.prefactor, c.fit.exponent, c.fit.exponent_error, c.members.size(), c.fit.r2);
  }
  print_kick_scalings(an, os);
  print_horizontal(an, os);
  print_models(an, os);
}

}  // namespace chainsim
