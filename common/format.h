// Numbers as text in printf's two forms, in one place instead of a small
// snprintf helper in every file that reports a value. Header-only, so a
// layer can use it without linking vcanoid_common (the firmware core formats
// no text and does not include it).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdio>
#include <string>

namespace vcanoid::common {

// printf's %.*g: `digits` (1 to 17) significant digits, trailing zeros
// dropped, an exponent for very large or small values:
//   format_g(0.25) == "0.25", format_g(3.14159, 4) == "3.142",
//   format_g(1e-7) == "1e-07", format_g(2.0) == "2".
inline std::string format_g(double v, int digits = 6) {
  // Clamped, not asserted: assert() compiles the source path into every
  // installed binary (install_test refuses that).
  digits = std::clamp(digits, 1, 17);
  char buf[32];  // the longest: "-1.2345678901234567e-308"
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// printf's %.*f: `decimals` digits after the point and as many before it as
// the value needs: format_f(1.5, 6) == "1.500000".
inline std::string format_f(double v, int decimals) {
  std::string s(static_cast<size_t>(std::snprintf(nullptr, 0, "%.*f", decimals, v)), '\0');
  std::snprintf(s.data(), s.size() + 1, "%.*f", decimals, v);
  return s;
}

}  // namespace vcanoid::common
