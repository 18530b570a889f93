// Where a drifting exponent goes: k(n) = k_inf + c n^(-w) fitted to local exponents k(n) (one per
// octave of depth), with an honest error on k_inf, a verdict on whether the data support a limit
// at all, and the depth beyond which k(n) stays within a tolerance of it.
#pragma once

#include <cmath>
#include <string>
#include <vector>

namespace chainsim {

struct AsymptoticFit {
  double k_inf = NAN, k_inf_error = NAN;  // error: 1 sigma, scaled by sqrt(chi2/dof) when that exceeds 1
                                          // (equal weights: by sqrt(chi2/dof), the scatter's estimate)
  double c = NAN, w = NAN, w_error = NAN;
  double chi2_dof = NAN;                  // of the limit model, with the given errors (none: mean square residual)
  double drift_chi2_dof = NAN;            // of the rival model k = a + b ln n (no limit)
  double settle_depth = NAN;              // |k(n) - k_inf| <= tolerance for n beyond this
  int points = 0;
  bool accepted = false;                  // false: the data do not support a limit (see verdict)
  std::string verdict;
};

// n: the depth of each local exponent (e.g. the octave's geometric middle), k: the exponents,
// error: their 1-sigma errors (zero or NaN: equal weights, the error then estimated from the
// scatter). w is searched in [0.02, 4].
AsymptoticFit fit_asymptote(const std::vector<double>& n, const std::vector<double>& k,
                            const std::vector<double>& error, double tolerance = 0.002);

}  // namespace chainsim
