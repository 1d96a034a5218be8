#include "estimator/protection_level.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "estimator/pose_estimator.h"
#include "tests/estimator/estimator_test_util.h"

namespace wirepose {
namespace {

// K factors: K_fa = Q^-1(p_fa / 2N) (two-sided normal), K_md from the
// chi-square(2) tail exp(-k^2 / 2) = p_ir / (N + 1).
TEST(ProtectionLevel, Factors) {
  ProtectionLevel pl(1e-4, 1e-7, 8);
  // Q(k) = erfc(k / sqrt 2) / 2 = 1e-4 / 8 (independent evaluation).
  EXPECT_NEAR(0.5 * std::erfc(pl.k_fa(4) / std::sqrt(2.0)), 1.25e-5, 1e-12);
  EXPECT_NEAR(pl.k_fa(4), 4.2148, 1e-3);
  EXPECT_NEAR(pl.k_md(4), std::sqrt(-2 * std::log(1e-7 / 5)), 1e-12);
}

// The protection level's promise, under single faults of every size on the
// five-cable layout: whenever the estimator reports ok (fault not detected),
// the horizontal position error is below hpl.
TEST(ProtectionLevel, BoundsUndetectedSingleFaults) {
  const Layout layout = testing_util::FiveCableLayout();
  std::mt19937 rng(61);
  std::uniform_real_distribution<double> bias(-1.0, 1.0);
  int ok = 0, exceeded = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const Pose2 truth(15 + 20 * (trial % 100) / 100.0, -1 + 0.02 * (trial % 100), 0.1);
    PoseEstimator estimator(layout);  // cold: snapshot only
    Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
    r[trial % 5] += 0.3 * bias(rng);  // up to 14 sigma
    const PoseReport& rep = estimator.Update(0, r);
    if (rep.status != PoseStatus::kOk) continue;
    ++ok;
    ASSERT_TRUE(std::isfinite(rep.hpl));
    if (std::hypot(rep.pose.x - truth.x, rep.pose.y - truth.y) > rep.hpl) ++exceeded;
  }
  EXPECT_GT(ok, 1000);
  EXPECT_EQ(exceeded, 0);
}

}  // namespace
}  // namespace wirepose
