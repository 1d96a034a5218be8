#include "estimator/protection_level.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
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
// the horizontal position error is below hpl and the heading error below
// heading_pl_rad.
TEST(ProtectionLevel, BoundsUndetectedSingleFaults) {
  const Layout layout = testing_util::FiveCableLayout();
  std::mt19937 rng(61);
  std::uniform_real_distribution<double> bias(-1.0, 1.0);
  int ok = 0, exceeded = 0, heading_exceeded = 0;
  double worst_ratio = 0.0, worst_heading_ratio = 0.0;
  for (int trial = 0; trial < 4000; ++trial) {
    const Pose2 truth(15 + 20 * (trial % 100) / 100.0, -1 + 0.02 * (trial % 100), 0.1);
    PoseEstimator estimator(layout);  // cold: snapshot only
    Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
    r[trial % 5] += 0.3 * bias(rng);  // up to 14 sigma
    const PoseReport& rep = estimator.Update(0, r);
    if (rep.status != PoseStatus::kOk) continue;
    ++ok;
    ASSERT_TRUE(std::isfinite(rep.hpl));
    ASSERT_TRUE(std::isfinite(rep.heading_pl_rad));
    const double pos = std::hypot(rep.pose.x - truth.x, rep.pose.y - truth.y);
    const double head = std::abs(WrapAngle(rep.pose.heading_rad - truth.heading_rad));
    if (pos > rep.hpl) ++exceeded;
    if (head > rep.heading_pl_rad) ++heading_exceeded;
    worst_ratio = std::max(worst_ratio, pos / rep.hpl);
    worst_heading_ratio = std::max(worst_heading_ratio, head / rep.heading_pl_rad);
    // The heading bound is at least the fault-free one, K1 sigma_h.
    EXPECT_GE(rep.heading_pl_rad, 5.0 * std::sqrt(rep.covariance(2, 2)));
  }
  std::printf("%d undetected: worst error / hpl %.3f, heading error / heading pl %.3f\n", ok,
              worst_ratio, worst_heading_ratio);
  EXPECT_GT(ok, 1000);
  EXPECT_EQ(exceeded, 0);
  EXPECT_EQ(heading_exceeded, 0);
}

// Alert limits turn a pose whose protection level is too large into an alarm.
TEST(ProtectionLevel, AlertLimits) {
  const Layout layout = testing_util::FiveCableLayout();
  const Pose2 truth(25, 0, 0.1);
  std::mt19937 rng(3);
  const Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
  PoseEstimator free_estimator(layout);
  const PoseReport& a = free_estimator.Update(0, r);
  ASSERT_EQ(a.status, PoseStatus::kOk);
  const double hpl_m = a.hpl * 0.3048;  // ft -> m
  PoseEstimatorOptions tight;
  tight.horizontal_alert_limit_m = 0.5 * hpl_m;
  PoseEstimator e1(layout, tight);
  EXPECT_EQ(e1.Update(0, r).status, PoseStatus::kAlarm);
  PoseEstimatorOptions loose;
  loose.horizontal_alert_limit_m = 2.0 * hpl_m;
  loose.heading_alert_limit_deg = 2.0 * RadToDeg(a.heading_pl_rad);
  PoseEstimator e2(layout, loose);
  EXPECT_EQ(e2.Update(0, r).status, PoseStatus::kOk);
  PoseEstimatorOptions tight_heading;
  tight_heading.heading_alert_limit_deg = 0.5 * RadToDeg(a.heading_pl_rad);
  PoseEstimator e3(layout, tight_heading);
  const PoseReport& c = e3.Update(0, r);
  EXPECT_EQ(c.status, PoseStatus::kAlarm);
  EXPECT_NE(c.message.find("alert limit"), std::string::npos);
}

}  // namespace
}  // namespace wirepose
