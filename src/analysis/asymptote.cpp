#include "analysis/asymptote.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>

namespace chainsim {
namespace {

constexpr double kWMin = 0.02, kWMax = 4.0;

struct Points {
  std::vector<double> n, k, weight;  // weight = 1 / sigma^2
};

// Weighted least squares of k = a + b g(n) for basis values g; returns chi2 (a, b set).
double linear_fit(const Points& p, const std::vector<double>& g, double& a, double& b) {
  double sw = 0, sg = 0, sk = 0, sgg = 0, sgk = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double w = p.weight[i];
    sw += w, sg += w * g[i], sk += w * p.k[i], sgg += w * g[i] * g[i], sgk += w * g[i] * p.k[i];
  }
  const double det = sw * sgg - sg * sg;
  if (!(std::abs(det) > 0)) return a = b = NAN, INFINITY;
  b = (sw * sgk - sg * sk) / det;
  a = (sk - b * sg) / sw;
  double chi2 = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double r = p.k[i] - a - b * g[i];
    chi2 += p.weight[i] * r * r;
  }
  return chi2;
}

// chi2 of the limit model at fixed w, k_inf and c profiled out.
double chi2_at(const Points& p, double w, double& k_inf, double& c) {
  std::vector<double> g(p.n.size());
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = std::pow(p.n[i], -w);
  return linear_fit(p, g, k_inf, c);
}

// The 3 x 3 covariance of (k_inf, c, w) from the Jacobian at the optimum; false if singular.
bool covariance(const Points& p, double c, double w, std::array<std::array<double, 3>, 3>& cov) {
  double m[3][3] = {};
  for (std::size_t i = 0; i < p.n.size(); ++i) {
    const double g = std::pow(p.n[i], -w);
    const double j[3] = {1.0, g, -c * g * std::log(p.n[i])};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m[a][b] += p.weight[i] * j[a] * j[b];
  }
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (!(std::abs(det) > 0) || !std::isfinite(det)) return false;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      const int a1 = (b + 1) % 3, a2 = (b + 2) % 3, b1 = (a + 1) % 3, b2 = (a + 2) % 3;
      cov[a][b] = (m[a1][b1] * m[a2][b2] - m[a1][b2] * m[a2][b1]) / det;  // adjugate / det
    }
  return true;
}

}  // namespace

AsymptoticFit fit_asymptote(const std::vector<double>& n, const std::vector<double>& k,
                            const std::vector<double>& error, double tolerance) {
  AsymptoticFit f;
  Points p;
  bool weighted = false;
  for (std::size_t i = 0; i < n.size() && i < k.size(); ++i) {
    if (!(n[i] > 0) || !std::isfinite(n[i]) || !std::isfinite(k[i])) continue;
    const double e = i < error.size() ? error[i] : NAN;
    const bool given = e > 0 && std::isfinite(e);
    weighted |= given;
    p.n.push_back(n[i]), p.k.push_back(k[i]), p.weight.push_back(given ? 1 / (e * e) : 1.0);
  }
  f.points = int(p.n.size());
  if (f.points < 5) {
    f.verdict = fmt::format("{} local exponents: at least 5 are needed to fit a limit and judge it", f.points);
    return f;
  }
  // chi2(w) on a log grid, then golden-section refinement around the best grid point.
  constexpr int grid = 200;
  double best_w = kWMin, best = INFINITY, ki, ci;
  for (int j = 0; j <= grid; ++j) {
    const double w = kWMin * std::pow(kWMax / kWMin, double(j) / grid);
    const double chi2 = chi2_at(p, w, ki, ci);
    if (chi2 < best) best = chi2, best_w = w;
  }
  const double step = std::pow(kWMax / kWMin, 1.0 / grid);
  double lo = std::max(kWMin, best_w / step), hi = std::min(kWMax, best_w * step);
  const double phi = 0.5 * (std::sqrt(5.0) - 1);
  for (int it = 0; it < 60; ++it) {
    const double a = hi - phi * (hi - lo), b = lo + phi * (hi - lo);
    if (chi2_at(p, a, ki, ci) < chi2_at(p, b, ki, ci)) hi = b;
    else lo = a;
  }
  f.w = 0.5 * (lo + hi);
  const double chi2 = chi2_at(p, f.w, f.k_inf, f.c);
  const int dof = f.points - 3;
  f.chi2_dof = chi2 / dof;
  double a = 0, b = 0;
  std::vector<double> logn(p.n.size());
  for (std::size_t i = 0; i < logn.size(); ++i) logn[i] = std::log(p.n[i]);
  f.drift_chi2_dof = linear_fit(p, logn, a, b) / (f.points - 2);

  std::array<std::array<double, 3>, 3> cov{};
  // Given errors: inflated when the scatter exceeds them. None: the scatter is the error.
  const double scale = weighted ? std::max(1.0, f.chi2_dof) : f.chi2_dof;
  if (covariance(p, f.c, f.w, cov)) {
    f.k_inf_error = std::sqrt(std::max(0.0, cov[0][0] * scale));
    f.w_error = std::sqrt(std::max(0.0, cov[2][2] * scale));
  }
  const double n_last = *std::max_element(p.n.begin(), p.n.end());
  f.settle_depth = std::abs(f.c) > 0 ? std::pow(std::abs(f.c) / tolerance, 1 / f.w) : 0.0;

  // The data must show the approach, not just allow it.
  const double spread = *std::max_element(p.k.begin(), p.k.end()) - *std::min_element(p.k.begin(), p.k.end());
  if (f.w <= kWMin * 1.5 || f.w >= kWMax / 1.5) {
    f.verdict = fmt::format("no limit: the best w = {:.3g} sits at the edge of [{}, {}] ({})", f.w, kWMin, kWMax,
                            f.w <= kWMin * 1.5 ? "the exponent keeps drifting" : "a step, not a power-law approach");
  } else if (f.drift_chi2_dof <= f.chi2_dof) {
    f.verdict = fmt::format(
        "no limit: a steady drift k = a + b ln n (b = {:.3g}) fits as well (chi2/dof {:.3g} against {:.3g})", b,
        f.drift_chi2_dof, f.chi2_dof);
  } else if (!(f.k_inf_error <= std::max(spread, tolerance))) {
    f.verdict = fmt::format("no limit: k_inf = {:.4f} +- {:.2g} is not pinned by the data (exponents span {:.3g})",
                            f.k_inf, f.k_inf_error, spread);
  } else {
    f.accepted = true;
    f.verdict = fmt::format("k_inf = {:.4f} +- {:.4f} (w = {:.2f} +- {:.2f}); within {} of it beyond n = {:.3g}{}",
                            f.k_inf, f.k_inf_error, f.w, f.w_error, tolerance, f.settle_depth,
                            f.settle_depth > n_last ? " (beyond the deepest octave: extrapolated)" : "");
  }
  return f;
}

}  // namespace chainsim
