#include "analysis/fit.hpp"

#include <algorithm>

namespace chainsim {

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  LineFit f;
  const std::size_t n = std::min(x.size(), y.size());
  f.points = int(n);
  if (n < 2) return f;
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= double(n), my /= double(n);
  f.x_mean = mx, f.y_mean = my;
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (!(sxx > 0)) return f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  double ssr = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = y[i] - my - f.slope * (x[i] - mx);
    ssr += e * e;
  }
  f.r2 = syy > 0 ? 1 - ssr / syy : 1.0;
  if (n > 2) f.slope_error = std::sqrt(ssr / double(n - 2) / sxx);
  return f;
}

PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> lx, ly;
  for (std::size_t i = 0; i < x.size() && i < y.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i]) && x[i] > 0 && y[i] > 0) {
      lx.push_back(std::log(x[i]));
      ly.push_back(std::log(y[i]));
    }
  const LineFit line = fit_line(lx, ly);
  PowerLawFit f;
  f.points = line.points;
  if (!std::isfinite(line.slope)) return f;
  f.exponent = line.slope;
  f.prefactor = std::exp(line.intercept);
  f.r2 = line.r2;
  f.exponent_error = line.slope_error;
  return f;
}

PowerLawFit fit_depth(const std::vector<double>& q, int n_min, int n_max) {
  std::vector<double> x, y;
  for (int n = std::max(1, n_min); n <= n_max && n <= int(q.size()); ++n) {
    x.push_back(n);
    y.push_back(q[n - 1]);
  }
  return fit_power_law(x, y);
}

}  // namespace chainsim
