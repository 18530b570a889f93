// Where inside a step a grain's velocity peaks: the leading-peak detector's interpolation.
#pragma once

#include "portability.hpp"

namespace chainsim {

// The maximum of v inside a step, from the scaled values at its ends (V = v dt, A = a dt^2 / 2
// with a(0) > 0 >= a(1)): the cubic Hermite V(s) through V and dV/ds = 2A, s in [0, 1], places it
// to O(dt^4), so the peak does not jitter with dt. Returns V at the maximum; frac = s there.
KOKKOS_INLINE_FUNCTION double step_maximum(double v0, double a0, double v1, double a1, double& frac) {
  const double d0 = 2 * a0, d1 = 2 * a1;  // dV/ds at both ends
  // V'(s) = alpha s^2 + beta s + gamma
  const double alpha = 6 * v0 + 3 * d0 - 6 * v1 + 3 * d1, beta = -6 * v0 - 4 * d0 + 6 * v1 - 2 * d1, gamma = d0;
  double s = d0 / (d0 - d1);  // linear a: the fallback
  const double disc = beta * beta - 4 * alpha * gamma;
  if (alpha != 0 && disc >= 0) {
    const double q = -0.5 * (beta + (beta >= 0 ? math::sqrt(disc) : -math::sqrt(disc)));
    const double r1 = q / alpha, r2 = q != 0 ? gamma / q : -1;
    if (r1 >= 0 && r1 <= 1)
      s = r1;
    else if (r2 >= 0 && r2 <= 1)
      s = r2;
  } else if (alpha == 0 && beta != 0) {
    const double r = -gamma / beta;
    if (r >= 0 && r <= 1) s = r;
  }
  frac = s;
  const double s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * v0 + (s3 - 2 * s2 + s) * d0 + (-2 * s3 + 3 * s2) * v1 + (s3 - s2) * d1;
}

}  // namespace chainsim
