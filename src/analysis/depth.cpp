// The asymptotic exponent of each member and the properties at fixed depths against the kick; see depth.hpp.
#include "analysis/depth.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <map>
#include <ostream>
#include <tuple>

#include "analysis/analysis.hpp"
#include "analysis/missing.hpp"
#include "io/json.hpp"

namespace chainsim {
namespace {

// How far beyond the deepest octave a limit may lie: one decade of extrapolation, no more.
constexpr double kReach = 10;

// The four properties of analysis.hpp at grain n of member m (NaN where not measured).
double property_at(const RunResults& r, const MemberAnalysis& a, const std::string& property, int n) {
  if (n < 1 || n > a.usable_depth) return kNaN;
  const auto m = std::size_t(a.index);
  const auto i = std::size_t(n - 1);
  if (property == "speed") return i < a.speed_profile.size() ? a.speed_profile[i] : kNaN;
  if (property == "pulse_length") return i < a.length_profile.size() ? a.length_profile[i] : kNaN;
  if (property == "displacement") return r.has_pulse ? r.pulse_displacement(m, i) : kNaN;
  return r.peak_value(m, i);
}

// Where member a is at depth n: the crossover depth with a factor 2 either side.
std::string regime_at(const MemberAnalysis& a, int n) {
  double nc = a.crossover_depth;
  if (!std::isfinite(nc) && a.crossover_note.rfind("ratio above", 0) == 0) nc = INFINITY;  // beyond the usable depth
  if (!std::isfinite(nc) && a.crossover_note.rfind("ratio below", 0) == 0) nc = 0;
  if (std::isnan(nc)) return "";
  if (nc >= 2.0 * n) return "quasisolitary";
  if (nc <= 0.5 * n) return "oscillatory";
  return "";
}

// Horizontal solitary wave (quasisolitary) or linear response (oscillatory); see depth.hpp.
double expected_exponent(const std::string& property, const std::string& regime, double p) {
  const bool solitary = regime == "quasisolitary";
  if (property == "speed") return solitary ? (p - 1) / (p + 1) : 0.0;
  if (property == "pulse_length") return 0.0;
  if (property == "displacement") return solitary ? 2 / (p + 1) : 1.0;
  if (property == "speed_vs_peak") return (p - 1) / (p + 1);
  return 1.0;  // peak velocity
}

// y = A x^B over the points, with the slopes between neighbours (sorted by x) for the verdict.
KickLaw power_law_across(std::vector<double> x, std::vector<double> y, std::vector<int> members) {
  KickLaw law;
  std::vector<std::size_t> order(x.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return x[a] < x[b]; });
  std::vector<double> xs, ys;
  for (std::size_t i : order) xs.push_back(x[i]), ys.push_back(y[i]), law.members.push_back(members[i]);
  law.fit = fit_power_law(xs, ys);
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 1; i < xs.size(); ++i) {
    if (!(xs[i] > xs[i - 1]) || !(ys[i] > 0) || !(ys[i - 1] > 0)) continue;
    const double slope = std::log(ys[i] / ys[i - 1]) / std::log(xs[i] / xs[i - 1]);
    lo = std::min(lo, slope), hi = std::max(hi, slope);
    law.last_slope = slope;
  }
  if (hi >= lo) law.local_spread = hi - lo;
  law.power_law = law.fit.ok() && law.local_spread <= kPowerLawSpread;
  return law;
}

// The laws of one chain at one depth: each property in each regime, and the speed against the peak.
void laws_at_depth(const RunResults& r, const Analysis& an, const std::vector<int>& idx, int n, KickScaling& out) {
  for (const char* regime : {"quasisolitary", "oscillatory"}) {
    for (const char* property : {"speed", "pulse_length", "displacement", "peak_velocity", "speed_vs_peak"}) {
      const std::string prop = property;
      if (prop == "speed_vs_peak" && std::string(regime) != "quasisolitary") continue;
      std::vector<double> x, y;
      std::vector<int> members;
      for (int i : idx) {
        const MemberAnalysis& a = an.members[std::size_t(i)];
        if (a.status.rfind("ok", 0) != 0 || regime_at(a, n) != regime) continue;
        const double v = property_at(r, a, prop == "speed_vs_peak" ? "speed" : prop, n);
        const double along = prop == "speed_vs_peak" ? property_at(r, a, "peak_velocity", n) : a.v_i;
        if (!(v > 0) || !(along > 0) || !std::isfinite(v) || !std::isfinite(along)) continue;
        x.push_back(along), y.push_back(v), members.push_back(i);
      }
      if (x.size() < 3) continue;
      KickLaw law = power_law_across(x, y, members);
      law.property = prop;
      law.regime = regime;
      law.depth = n;
      law.expected = expected_exponent(prop, regime, out.p);
      out.laws.push_back(std::move(law));
    }
  }
}

// A limit model is monotonic: the n_min of the octave where the local exponents, from `first` on,
// turn (a step of more than 2e-4 against the direction so far; smaller ones are a flat series' scatter), or 0.
int turning_octave(const std::vector<LocalExponent>& local, std::size_t first) {
  constexpr double kNoise = 2e-4;
  int sign = 0;
  for (std::size_t j = first + 1; j < local.size(); ++j) {
    const double step = local[j].exponent - local[j - 1].exponent;
    if (std::abs(step) <= kNoise) continue;
    const int s = step > 0 ? 1 : -1;
    if (sign != 0 && s != sign) return local[j - 1].n_min;
    sign = s;
  }
  return 0;
}

}  // namespace

DepthAsymptote depth_asymptote(const std::vector<LocalExponent>& local, double p) {
  DepthAsymptote d;
  d.wkb = wkb_exponent(p);
  const std::vector<double> equal_weights;
  auto fit_from = [&](std::size_t first) {  // octaves first .. last
    std::vector<double> n, k;
    for (std::size_t j = first; j < local.size(); ++j) {
      n.push_back(std::sqrt(double(local[j].n_min) * local[j].n_max));
      k.push_back(local[j].exponent);
    }
    return fit_asymptote(n, k, equal_weights, kSettleTolerance);
  };
  const std::size_t L = local.size(), first = L > kAsymptoteOctaves ? L - kAsymptoteOctaves : 0;
  d.fit = fit_from(first);
  d.verdict = d.fit.verdict;
  if (L == 0 || !std::isfinite(d.fit.k_inf)) return d;
  d.first_octave = local[first].n_min;
  // Started deeper (fewer points, but five at least): how far k_inf moves.
  double shift = 0;
  for (std::size_t j = first + 1; j <= first + 2 && L - j >= 5; ++j) {
    const AsymptoticFit higher = fit_from(j);
    shift = std::max(shift, std::isfinite(higher.k_inf) ? std::abs(higher.k_inf - d.fit.k_inf) : INFINITY);
  }
  d.systematic = L - first > 5 ? shift : kNaN;
  d.error = std::hypot(d.fit.k_inf_error, std::isfinite(d.systematic) ? d.systematic : 0.0);
  d.accepted = d.fit.accepted;
  const int turn = turning_octave(local, first);
  const double deepest = local.back().n_max;
  if (turn > 0) {
    d.accepted = false;
    d.verdict = fmt::format("no limit: k(n) turns back at the octave from n = {} (not a monotonic approach)", turn);
  } else if (d.accepted && d.systematic > std::max(kSettleTolerance, 3 * d.fit.k_inf_error)) {
    d.accepted = false;
    d.verdict =
        fmt::format("no stable limit: k_inf = {:.4f} moves by {:.2g} when the fit starts an octave or two deeper",
                    d.fit.k_inf, d.systematic);
  } else if (d.accepted && !(d.fit.settle_depth <= kReach * deepest)) {
    d.accepted = false;
    d.verdict = fmt::format(
        "no limit within reach: k(n) would come within {} of k_inf = {:.4f} only beyond n = {:.2g}, "
        "more than {}x the deepest octave",
        kSettleTolerance, d.fit.k_inf, d.fit.settle_depth, kReach);
  }
  // The data's settle depth: the last octave outside the tolerance ends where it starts.
  for (std::size_t j = L; j-- > 0;) {
    if (std::abs(local[j].exponent - d.fit.k_inf) > kSettleTolerance) break;
    d.settled_from = local[j].n_min;
  }
  return d;
}

std::vector<KickScaling> kick_scalings(const RunResults& r, const Analysis& an) {
  std::map<std::tuple<double, double, double, double>, std::vector<int>> chains;
  for (const auto& a : an.members)
    if (a.gravity > 0) chains[{a.p, a.eta, a.mass, a.gravity}].push_back(a.index);
  std::vector<KickScaling> out;
  for (const auto& [key, idx] : chains) {
    if (idx.size() < 3) continue;
    KickScaling s;
    std::tie(s.p, s.eta, s.mass, s.gravity) = key;
    for (int n : kFixedDepths) laws_at_depth(r, an, idx, n, s);
    if (!s.laws.empty()) out.push_back(std::move(s));
  }
  return out;
}

std::string depth_json(const Analysis& an) {
  std::string s = fmt::format(R"({{"settle_tolerance": {}, "asymptotes": [)", kSettleTolerance);
  for (std::size_t i = 0; i < an.members.size(); ++i) {
    const MemberAnalysis& a = an.members[i];
    const DepthAsymptote& d = a.asymptote;
    const AsymptoticFit& f = d.fit;
    s += fmt::format(
        R"({}{{"index": {}, "v_i": {}, "p": {}, "k_inf": {}, "k_inf_error": {}, "k_inf_stat": {}, )"
        R"("k_inf_systematic": {}, "c": {}, "w": {}, "w_error": {}, "chi2_dof": {}, "drift_chi2_dof": {}, )"
        R"("first_octave": {}, "points": {}, "settle_depth": {}, "settled_from": {}, "accepted": {}, "verdict": {}, )"
        R"("wkb": {}}})",
        i ? ", " : "", a.index, json::number(a.v_i), json::number(a.p), json::number(f.k_inf), json::number(d.error),
        json::number(f.k_inf_error), json::number(d.systematic), json::number(f.c), json::number(f.w),
        json::number(f.w_error), json::number(f.chi2_dof), json::number(f.drift_chi2_dof), d.first_octave, f.points,
        json::number(f.settle_depth), json::number(d.settled_from), d.accepted ? "true" : "false",
        json::string(d.verdict), json::number(d.wkb));
  }
  s += "], \"kick_scaling\": [";
  bool first = true;
  for (const auto& c : an.kick_scaling)
    for (const auto& l : c.laws) {
      s += fmt::format(
          R"({}{{"p": {}, "eta": {}, "depth": {}, "property": {}, "regime": {}, "exponent": {}, )"
          R"("exponent_stderr": {}, "prefactor": {}, "r2": {}, "local_spread": {}, "last_slope": {}, )"
          R"("power_law": {}, "expected": {}, "members": {}}})",
          first ? "" : ", ", json::number(c.p), json::number(c.eta), l.depth, json::string(l.property),
          json::string(l.regime), json::number(l.fit.exponent), json::number(l.fit.exponent_error),
          json::number(l.fit.prefactor), json::number(l.fit.r2), json::number(l.local_spread),
          json::number(l.last_slope), l.power_law ? "true" : "false", json::number(l.expected), l.members.size());
      first = false;
    }
  return s + "]}";
}

void print_depth_asymptotes(const Analysis& an, std::ostream& os) {
  os << fmt::format(
      "\nAsymptotic exponent: k(n) = k_inf + c n^-w fitted to the deepest {} local exponents (each at its "
      "octave's middle, equal weights),\nerror: the fit's and the shift when it starts 1-2 octaves deeper "
      "(syst); settled: |k - k_inf| <= {} beyond n\n(model: |c| n^-w; data: every deeper octave); "
      "WKB: -1/3 + (1 - 1/p)/4\n",
      kAsymptoteOctaves, kSettleTolerance);
  os << fmt::format("{:>3} {:>7} {:>4} {:>9} {:>7} {:>7} {:>6} {:>6} {:>9} {:>9} {:>8} {:>8}  {}\n", "#", "v_i", "p",
                    "k_inf", "+-", "syst", "w", "from", "rms", "drift rms", "settle n", "data", "verdict (WKB)");
  for (const auto& a : an.members) {
    const DepthAsymptote& d = a.asymptote;
    const AsymptoticFit& f = d.fit;
    if (f.points == 0) continue;
    os << fmt::format("{:>3} {:>7.4g} {:>4.3g} {:>9} {:>7} {:>7} {:>6} {:>6} {:>9} {:>9} {:>8} {:>8}  {} ({:.4f})\n",
                      a.index, a.v_i, a.p, fmt_or_dash(f.k_inf, "{:.4f}"), fmt_or_dash(d.error, "{:.1e}"),
                      fmt_or_dash(d.systematic, "{:.1e}"), fmt_or_dash(f.w, "{:.2f}"), d.first_octave,
                      fmt_or_dash(std::sqrt(f.chi2_dof), "{:.1e}"), fmt_or_dash(std::sqrt(f.drift_chi2_dof), "{:.1e}"),
                      fmt_or_dash(f.settle_depth, "{:.3g}"), fmt_or_dash(d.settled_from, "{:.0f}"),
                      d.accepted ? "accepted" : d.verdict, d.wkb);
  }
  os << "(rms: the limit model's residual; drift rms: that of k = a + b ln n; from: the fit's first octave)\n";
}

void print_kick_scalings(const Analysis& an, std::ostream& os) {
  if (an.kick_scaling.empty()) return;
  os << "\nProperties at fixed depths against the kick, q(n) = A v_i^B across the members of one chain, by regime at\n"
        "that depth (quasisolitary: n_c >= 2n; oscillatory: n_c <= n/2); speed_vs_peak: speed ~ v_peak(n)^B\n"
        "(Nesterenko's long wave: (p-1)/(p+1)); last pair: the slope between the two strongest kicks;\n"
        "* = slopes between neighbouring kicks span more than "
     << kPowerLawSpread << ":\n";
  for (const auto& c : an.kick_scaling) {
    os << fmt::format("  p = {:.3g}, eta = {:.5g}\n", c.p, c.eta);
    os << fmt::format("  {:>5} {:<14} {:<14} {:>8} {:>8} {:>7} {:>9} {:>9} {:>7}\n", "n", "regime", "property", "B",
                      "stderr", "spread", "last pair", "expected", "members");
    for (const auto& l : c.laws)
      os << fmt::format("  {:>5} {:<14} {:<14} {:>7}{} {:>8} {:>7} {:>9} {:>9.3f} {:>7}\n", l.depth, l.regime,
                        l.property, fmt_or_dash(l.fit.exponent, "{:.3f}"), l.power_law ? " " : "*",
                        fmt_or_dash(l.fit.exponent_error, "{:.1e}"), fmt_or_dash(l.local_spread, "{:.3f}"),
                        fmt_or_dash(l.last_slope, "{:.3f}"), l.expected, l.members.size());
  }
}

}  // namespace chainsim
