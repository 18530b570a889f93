// The two JSON value spellings chainsim writes (`analyze --json`, the bench's JSON): the output is
// small and flat, so it is formatted directly rather than through a JSON library.
#pragma once

#include <cmath>
#include <string>

#include <fmt/format.h>

namespace chainsim::json {

// A number with `digits` significant digits; NaN and infinities (no value) are null.
inline std::string number(double x, int digits = 10) {
  return std::isfinite(x) ? fmt::format("{:.{}g}", x, digits) : "null";
}

// A quoted string with quotes, backslashes and control characters escaped.
inline std::string string(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20) out += fmt::format("\\u{:04x}", int(ch));
        else out += ch;
    }
  }
  return out + "\"";
}

}  // namespace chainsim::json
