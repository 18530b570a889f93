// A value the analysis did not measure: NaN in its tables and files, "-" in its text.
#pragma once

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <string>

namespace chainsim {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// x in fmt's spec, or "-" where it is not finite.
inline std::string fmt_or_dash(double x, const char* spec) {
  return std::isfinite(x) ? fmt::format(spec, x) : std::string("-");
}

}  // namespace chainsim
