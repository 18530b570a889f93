// Least squares, the one fitter of chainsim: a straight line, and a power law as a line in log-log.
#pragma once

#include <cmath>
#include <vector>

namespace chainsim {

// y = intercept + slope * x by ordinary least squares (sums about the means). slope_error is the
// formal standard error (independent scatter); NaN below 3 points. Nothing is fitted (slope NaN)
// below 2 points or when x does not vary.
struct LineFit {
  double slope = NAN, slope_error = NAN, intercept = NAN, r2 = NAN;
  double x_mean = NAN, y_mean = NAN;
  int points = 0;
};
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y);

// log y = log(prefactor) + exponent * log x, least squares over the points with x, y > 0 finite.
struct PowerLawFit {
  double exponent = NAN, exponent_error = NAN, prefactor = NAN, r2 = NAN;
  int points = 0;
  bool ok() const { return points >= 3 && std::isfinite(exponent); }
};
PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y);

// A fit of q(n) for grains n in [n_min, n_max] (q indexed by grain - 1).
PowerLawFit fit_depth(const std::vector<double>& q, int n_min, int n_max);

}  // namespace chainsim
