#include "estimator/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace wirepose {

double RegularizedGammaQ(double a, double x) {
  if (!(a > 0) || !(x >= 0)) return std::numeric_limits<double>::quiet_NaN();
  if (x == 0) return 1.0;
  const double gln = std::lgamma(a);
  if (x < a + 1.0) {
    // Series for P(a, x).
    double ap = a, sum = 1.0 / a, del = sum;
    for (int n = 0; n < 1000; ++n) {
      ap += 1.0;
      del *= x / ap;
      sum += del;
      if (std::abs(del) < std::abs(sum) * 1e-16) break;
    }
    const double p = sum * std::exp(-x + a * std::log(x) - gln);
    return std::max(0.0, 1.0 - p);
  }
  // Continued fraction for Q(a, x) (modified Lentz).
  const double fpmin = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / fpmin, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < fpmin) d = fpmin;
    c = b + an / c;
    if (std::abs(c) < fpmin) c = fpmin;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - gln) * h;
}

double ChiSquareSurvival(double x, int dof) {
  if (dof < 1) return std::numeric_limits<double>::quiet_NaN();
  if (x <= 0) return 1.0;
  return RegularizedGammaQ(0.5 * dof, 0.5 * x);
}

double ChiSquareUpperQuantile(double p, int dof) {
  if (dof < 1 || !(p > 0) || !(p < 1)) return std::numeric_limits<double>::quiet_NaN();
  double lo = 0.0, hi = std::max(1.0, 2.0 * dof);
  while (ChiSquareSurvival(hi, dof) > p) hi *= 2.0;
  for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (ChiSquareSurvival(mid, dof) > p)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double NormalUpperQuantile(double p) {
  if (!(p > 0) || !(p < 1)) return std::numeric_limits<double>::quiet_NaN();
  // P(N > k) = erfc(k / sqrt 2) / 2, decreasing in k.
  double lo = -40.0, hi = 40.0;
  for (int it = 0; it < 200 && hi - lo > 1e-13; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace wirepose
