// Thresholds stage (estimator/internal/thresholds.h): every decision limit
// against printed tables and closed forms computed here, independently of
// statistics.cc's incomplete gamma and bisection.
#include "estimator/internal/thresholds.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "estimator/pose2.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace internal {
namespace {

// Q(k) = P(N(0, 1) > k).
double NormalTail(double k) { return 0.5 * std::erfc(k / std::sqrt(2.0)); }

// P(chi2_dof > x) in closed form for integer dof (Abramowitz and Stegun
// 26.4.4 / 26.4.5): even dof 2m: exp(-x/2) sum_{j<m} (x/2)^j / j!; odd dof
// 2m+1: 2 Q(sqrt x) + sqrt(2/pi) exp(-x/2) sum_{j=1..m} x^(j-1/2) / (1 3 .. (2j-1)).
double ChiSquareTailClosedForm(double x, int dof) {
  if (dof % 2 == 0) {
    double term = 1.0, sum = 1.0;
    for (int j = 1; j < dof / 2; ++j) {
      term *= 0.5 * x / j;
      sum += term;
    }
    return std::exp(-0.5 * x) * sum;
  }
  double term = std::sqrt(x), sum = 0.0;  // x^(1/2) / 1
  for (int j = 1; j <= dof / 2; ++j) {
    sum += term;
    term *= x / (2 * j + 1);
  }
  return 2.0 * NormalTail(std::sqrt(x)) + std::sqrt(2.0 / kPi) * std::exp(-0.5 * x) * sum;
}

// NIST/SEMATECH e-Handbook of Statistical Methods, 1.3.6.7.4 "Critical values
// of the chi-square distribution", upper tail, column 0.001, dof 1 .. 14.
constexpr double kChi2Table001[] = {10.828, 13.816, 16.266, 18.467, 20.515, 22.458, 24.322,
                                    26.124, 27.877, 29.588, 31.264, 32.909, 34.528, 36.123};

TEST(Thresholds, ChiSquareMatchesThePrintedTable) {
  PoseEstimatorOptions o;
  o.false_alarm_probability = 1e-3;
  o.consistency_window_samples = 2;
  const int n = 4;
  const Thresholds thr(o, n);
  // The snapshot / prior tests: dof 1 .. n + 3.
  for (int dof = 1; dof <= n + 3; ++dof)
    EXPECT_NEAR(thr.Chi2(dof), kChi2Table001[dof - 1], 1e-3) << dof;
  // The window: summed dof up to window * (n + 3) = 14.
  EXPECT_EQ(thr.max_window_dof(), 14);
  for (int dof = 1; dof <= 14; ++dof)
    EXPECT_NEAR(thr.WindowChi2(dof), kChi2Table001[dof - 1], 1e-3) << dof;
  // Outside the tabulated range: NaN, never a number from another dof.
  EXPECT_TRUE(std::isnan(thr.Chi2(0)));
  EXPECT_TRUE(std::isnan(thr.Chi2(-1)));
  EXPECT_TRUE(std::isnan(thr.Chi2(n + 4)));
  EXPECT_TRUE(std::isnan(thr.WindowChi2(0)));
  EXPECT_TRUE(std::isnan(thr.WindowChi2(15)));
}

// At the default p_fa (1e-4, beyond the printed tables) every quantile has
// the closed-form tail p_fa.
TEST(Thresholds, ChiSquareHasTheClosedFormTailAtTheDefaultFalseAlarmRate) {
  const PoseEstimatorOptions o;
  ASSERT_EQ(o.false_alarm_probability, 1e-4);
  for (int n : {4, 5, 24}) {
    const Thresholds thr(o, n);
    for (int dof = 1; dof <= n + 3; ++dof) {
      EXPECT_NEAR(ChiSquareTailClosedForm(thr.Chi2(dof), dof) / 1e-4, 1.0, 1e-8) << dof;
    }
    EXPECT_EQ(thr.max_window_dof(), o.consistency_window_samples * (n + 3));
    for (int dof = 1; dof <= thr.max_window_dof(); dof += (n > 5 ? 7 : 1))
      EXPECT_NEAR(ChiSquareTailClosedForm(thr.WindowChi2(dof), dof) / 1e-4, 1.0, 1e-8) << dof;
  }
  // Two values by hand: dof 1 is the square of the two-sided normal quantile,
  // dof 2 is -2 ln p.
  const Thresholds thr(o, 4);
  EXPECT_NEAR(thr.Chi2(2), -2.0 * std::log(1e-4), 1e-9);
  EXPECT_NEAR(thr.Chi2(1), thr.w * thr.w, 1e-9);
}

TEST(Thresholds, WindowOfOneSampleCoversOneSampleOfDof) {
  PoseEstimatorOptions o;
  o.consistency_window_samples = 1;
  const Thresholds thr(o, 5);
  EXPECT_EQ(thr.max_window_dof(), 8);
  EXPECT_DOUBLE_EQ(thr.WindowChi2(8), thr.Chi2(8));
  EXPECT_TRUE(std::isnan(thr.WindowChi2(9)));
}

// Normal quantiles: printed values (two-sided 1e-3 -> 3.291, 1e-4 -> 3.891:
// NIST/SEMATECH 1.3.6.7.1; Q(5.3267) = 5e-8) and the defining tail to 1e-9.
TEST(Thresholds, NormalQuantiles) {
  PoseEstimatorOptions o;
  o.false_alarm_probability = 1e-3;
  o.integrity_risk = 1e-7;
  const int n = 4;
  const Thresholds thr(o, n);
  EXPECT_NEAR(thr.w, 3.2905, 1e-4);  // two-sided: Q(w) = p_fa / 2
  EXPECT_NEAR(NormalTail(thr.w) / (1e-3 / 2), 1.0, 1e-9);
  EXPECT_NEAR(NormalTail(thr.innovation) / (1e-3 / (2 * n)), 1.0, 1e-9);  // Bonferroni over n
  EXPECT_NEAR(thr.innovation, 3.6623, 1e-4);
  EXPECT_NEAR(thr.integrity, 5.3267, 1e-4);
  EXPECT_NEAR(NormalTail(thr.integrity) / (1e-7 / 2), 1.0, 1e-9);
  const Thresholds def(PoseEstimatorOptions(), n);
  EXPECT_NEAR(def.w, 3.8906, 1e-4);
}

TEST(Thresholds, SignatureAngle) {
  PoseEstimatorOptions o;
  EXPECT_NEAR(Thresholds(o, 5).cos_min_angle, 0.98480775, 1e-8);  // cos 10 deg
  o.min_signature_angle_deg = 60.0;
  EXPECT_NEAR(Thresholds(o, 5).cos_min_angle, 0.5, 1e-15);
  o.min_signature_angle_deg = 0.0;
  EXPECT_EQ(Thresholds(o, 5).cos_min_angle, 1.0);
}

// The persistent-bias limit: the per-cable quantile (Bonferroni over n) times
// the stationary sigma of an EWMA of a unit error whose fraction f is white.
// That sigma is computed here from its series: the static part passes through
// (lambda sum (1 - lambda)^k = 1), the white part has variance
// lambda^2 sum (1 - lambda)^(2k).
TEST(Thresholds, PersistentBiasLimitIsTheStationarySigmaOfTheEwma) {
  for (double lambda : {0.1, 0.3}) {
    double white_var = 0.0, static_gain = 0.0;
    for (int k = 0; k < 5000; ++k) {
      white_var += lambda * lambda * std::pow(1.0 - lambda, 2 * k);
      static_gain += lambda * std::pow(1.0 - lambda, k);
    }
    ASSERT_NEAR(static_gain, 1.0, 1e-12);
    for (double f : {0.0, 0.5, 1.0}) {
      PoseEstimatorOptions o;
      o.bias_ewma_lambda = lambda;
      o.white_error_fraction = f;
      const int n = 5;
      const Thresholds thr(o, n);
      const double sigma = std::sqrt((1.0 - f) * static_gain * static_gain + f * white_var);
      EXPECT_NEAR(thr.ewma, thr.innovation * sigma, 1e-12) << lambda << " " << f;
    }
  }
  // lambda 0.1, white: sqrt(0.1 / 1.9) = 0.2294 of the static limit.
  PoseEstimatorOptions o;
  o.white_error_fraction = 1.0;
  const Thresholds white(o, 4);
  const Thresholds stat(PoseEstimatorOptions(), 4);
  EXPECT_NEAR(white.ewma / stat.ewma, 0.229416, 1e-6);
}

TEST(Thresholds, InconsistentAtTheBoundary) {
  const Thresholds thr(PoseEstimatorOptions(), 4);
  const double t = thr.Chi2(1);
  EXPECT_FALSE(thr.Inconsistent(t, 1));  // <= passes
  EXPECT_TRUE(thr.Inconsistent(std::nextafter(t, 1e9), 1));
  EXPECT_FALSE(thr.Inconsistent(0.0, 1));
  // No redundancy: nothing to test.
  EXPECT_FALSE(thr.Inconsistent(1e9, 0));
  EXPECT_FALSE(thr.Inconsistent(std::numeric_limits<double>::quiet_NaN(), 0));
  // A NaN statistic with redundancy is not consistent.
  EXPECT_TRUE(thr.Inconsistent(std::numeric_limits<double>::quiet_NaN(), 1));
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
