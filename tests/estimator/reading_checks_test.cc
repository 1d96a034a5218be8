// reading_checks.h: IC 9254's per-transducer checks before any fit.
#include "estimator/reading_checks.h"

#include <gtest/gtest.h>

#include <cmath>

#include "estimator/pose2.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

TEST(ReadingChecks, ReadingChecks) {
  const Layout layout = testing_util::NominalLayout();
  ReadingCheckLimits limits;
  ReadingChecker checker(layout, limits);
  EXPECT_EQ(checker.Check(0, std::nan(""), 10, 0.2), ReadingCheck::kMissing);
  EXPECT_EQ(checker.Check(0, INFINITY, 10, 0.2), ReadingCheck::kMissing);
  EXPECT_EQ(checker.Check(0, -0.2, -0.2, 0.2), ReadingCheck::kUnderRange);  // < -5 sigma
  EXPECT_EQ(checker.Check(0, 62.5 + 0.2, 62.5, 0.2), ReadingCheck::kOverRange);
  EXPECT_EQ(checker.Check(0, -0.05, std::nan(""), 0), ReadingCheck::kPass);  // within tolerance
  // Rate: M9 is at |b_xy| = 4 ft: bound (0.54 + 0.05637 * 4) ft/s = 0.7655 ft/s
  // (SCENARIO.md limits), times margin 1.2, plus 5 sqrt(2) sigma of noise.
  EXPECT_NEAR(checker.MaxRate(0), 0.54 + DegToRad(3.23) * 4.0, 1e-12);
  const double bound = 1.2 * checker.MaxRate(0) * 0.2 + 5 * std::sqrt(2.0) * 0.0208;
  EXPECT_EQ(checker.Check(0, 10 + 0.99 * bound, 10, 0.2), ReadingCheck::kPass);
  EXPECT_EQ(checker.Check(0, 10 - 1.01 * bound, 10, 0.2), ReadingCheck::kRate);
  EXPECT_EQ(checker.Check(0, 10 - 1.01 * bound, 10, 0.0), ReadingCheck::kPass);  // no history
}

// The range limits sit exactly at range_tolerance_sigmas sigma outside
// [0, range]; a transducer's scale divides its rate bound (reading =
// (distance - zero_length) / scale); check_rate = false disables the rate.
TEST(ReadingChecks, LimitsFollowToleranceScaleAndSwitch) {
  Layout layout = testing_util::NominalLayout();
  layout.transducers[1].scale = 2.0;
  ReadingCheckLimits limits;
  limits.range_tolerance_sigmas = 3.0;
  const ReadingChecker checker(layout, limits);
  const double tol = 3.0 * 0.0208;
  EXPECT_EQ(checker.Check(0, -tol, std::nan(""), 0), ReadingCheck::kPass);
  EXPECT_EQ(checker.Check(0, std::nextafter(-tol, -1.0), std::nan(""), 0),
            ReadingCheck::kUnderRange);
  EXPECT_EQ(checker.Check(0, 62.5 + tol, std::nan(""), 0), ReadingCheck::kPass);
  EXPECT_EQ(checker.Check(0, std::nextafter(62.5 + tol, 1e9), std::nan(""), 0),
            ReadingCheck::kOverRange);
  // M10 is at |b_xy| = 4 ft too: half the bound for scale 2.
  EXPECT_NEAR(checker.MaxRate(1), 0.5 * (0.54 + DegToRad(3.23) * 4.0), 1e-12);
  EXPECT_NEAR(checker.MaxRate(1), 0.5 * checker.MaxRate(0), 1e-15);
  limits.check_rate = false;
  const ReadingChecker no_rate(layout, limits);
  EXPECT_EQ(no_rate.Check(0, 30.0, 10.0, 0.2), ReadingCheck::kPass);
  EXPECT_EQ(checker.Check(0, 30.0, 10.0, 0.2), ReadingCheck::kRate);
  EXPECT_STREQ(ReadingCheckReason(ReadingCheck::kRate), "rate");
  EXPECT_STREQ(ReadingCheckReason(ReadingCheck::kPass), "");
  EXPECT_STREQ(ReadingCheckReason(ReadingCheck::kMissing), "missing");
  EXPECT_STREQ(ReadingCheckReason(ReadingCheck::kUnderRange), "under_range");
  EXPECT_STREQ(ReadingCheckReason(ReadingCheck::kOverRange), "over_range");
}

}  // namespace
}  // namespace wirepose
