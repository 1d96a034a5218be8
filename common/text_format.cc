#include "common/text_format.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace wirepose {

std::string Fmt(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
}

std::string FixedOrNa(double v, int decimals) {
  if (std::isnan(v)) return "n/a";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

std::string ShortestRoundTrip(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buffer[64];
  int digits = 1;
  for (; digits <= 17; ++digits) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", digits, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  // %g writes 100 as "1e+02": the same digits in fixed notation are shorter
  // for positive exponents below 17 ("100", "1500").
  const char* e = std::strchr(buffer, 'e');
  if (e != nullptr) {
    const int exponent = std::atoi(e + 1);
    if (exponent >= 0 && exponent < 17) {
      char fixed[64];
      std::snprintf(fixed, sizeof(fixed), "%.*f", std::max(0, digits - 1 - exponent), v);
      if (std::strlen(fixed) <= std::strlen(buffer) && std::strtod(fixed, nullptr) == v)
        return fixed;
    }
  }
  return buffer;
}

std::string Significant(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", digits, v);
  return buffer;
}

}  // namespace wirepose
