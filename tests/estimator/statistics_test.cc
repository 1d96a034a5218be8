// statistics.h: the distribution tails every threshold comes from.
#include "estimator/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wirepose {
namespace {

// Chi-square and normal quantiles against printed tables (e.g. NIST/SEMATECH
// e-Handbook 1.3.6.7.4 and 1.3.6.7.1).
TEST(Statistics, QuantilesMatchTables) {
  EXPECT_NEAR(ChiSquareUpperQuantile(0.05, 1), 3.841, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(1e-3, 1), 10.828, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(1e-3, 2), 13.816, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(1e-3, 3), 16.266, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(0.05, 10), 18.307, 1e-3);
  EXPECT_NEAR(ChiSquareUpperQuantile(0.01, 30), 50.892, 1e-3);
  // dof 2: P(chi2 > x) = exp(-x / 2) exactly.
  EXPECT_NEAR(ChiSquareUpperQuantile(1e-4, 2), -2 * std::log(1e-4), 1e-9);
  EXPECT_NEAR(NormalUpperQuantile(0.025), 1.959964, 1e-6);
  EXPECT_NEAR(NormalUpperQuantile(0.5), 0.0, 1e-12);
  // Q(5.199338) = 1e-7 (standard normal tail).
  EXPECT_NEAR(NormalUpperQuantile(1e-7), 5.199338, 1e-5);
  EXPECT_TRUE(std::isnan(ChiSquareUpperQuantile(0.1, 0)));
  EXPECT_TRUE(std::isnan(NormalUpperQuantile(0.0)));
}

// The survival function against closed forms: dof 2 exp(-x/2), dof 4
// exp(-x/2) (1 + x/2), dof 1 erfc(sqrt(x/2)) (Abramowitz and Stegun 26.4.4-5).
TEST(Statistics, ChiSquareSurvivalClosedForms) {
  for (double x : {0.01, 0.5, 3.0, 15.0, 40.0}) {
    EXPECT_NEAR(ChiSquareSurvival(x, 2) / std::exp(-x / 2), 1.0, 1e-12) << x;
    EXPECT_NEAR(ChiSquareSurvival(x, 4) / (std::exp(-x / 2) * (1 + x / 2)), 1.0, 1e-12) << x;
    EXPECT_NEAR(ChiSquareSurvival(x, 1) / std::erfc(std::sqrt(x / 2)), 1.0, 1e-10) << x;
  }
  EXPECT_EQ(ChiSquareSurvival(0.0, 3), 1.0);
  EXPECT_TRUE(std::isnan(ChiSquareSurvival(1.0, 0)));
  EXPECT_TRUE(std::isnan(RegularizedGammaQ(-1.0, 1.0)));
}

}  // namespace
}  // namespace wirepose
