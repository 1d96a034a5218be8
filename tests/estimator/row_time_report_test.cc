// Row-time report stage (estimator/internal/row_time_report.h): the snapshot
// at the sampling time t_m carried to the row time t, or the fused track.
//
// Every expected value is recomputed here from the formulas of the header
// (docs/ESTIMATOR.md step 9): pose + v delay; covariance + P_v (delay^2 +
// jitter^2) + v v^T jitter^2; protection levels + K (sigma_v (delay + jitter)
// + |v| jitter); without a track the speed limits as the velocity's sigma;
// fused: f P_fused + (1 - f) P and the levels plus the distance between the
// two poses. v and P_v come from the tracker's state, which a tracker fed a
// known constant velocity pins down (checked first).
#include "estimator/internal/row_time_report.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "estimator/pose2.h"
#include "estimator/statistics.h"
#include "estimator/tracker.h"

namespace wirepose {
namespace internal {
namespace {

// SCENARIO.md limits in feet.
ReadingCheckLimits Limits() {
  ReadingCheckLimits l;
  l.max_speed = 0.54;
  l.max_yaw_rate_rad_per_s = DegToRad(3.23);
  return l;
}

// A track of a machine moving at (0.4, -0.2) ft/s turning 1 deg/s, fed 5 s of
// exact poses at 5 Hz (small covariance).
ConstantVelocityTracker MovingTrack(double* t_last) {
  TrackerOptions o;
  o.accel_sigma = 0.02 / 0.3048;
  o.angular_accel_sigma_rad = DegToRad(0.3);
  o.max_speed = 0.54;
  o.max_yaw_rate_rad = DegToRad(3.23);
  ConstantVelocityTracker tr(o);
  const Eigen::Matrix3d R = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
  for (int k = 0; k <= 25; ++k) {
    const double t = 0.2 * k;
    tr.Update(t, Pose2(20 + 0.4 * t, 1 - 0.2 * t, DegToRad(170 + t)), R);
  }
  *t_last = 5.0;
  return tr;
}

const Eigen::Matrix3d kP = []() {
  Eigen::Matrix3d p;
  p << 4e-4, 1e-4, 2e-6, 1e-4, 9e-4, -3e-6, 2e-6, -3e-6, 4e-6;
  return p;
}();

TEST(RowTimeReport, WithoutDelayTheSnapshotIsReportedAsItIs) {
  double t;
  const ConstantVelocityTracker tr = MovingTrack(&t);
  PoseEstimatorOptions o;
  const Pose2 snap(22, 0, 1.0);
  const RowTimePose out = ReportAtRowTime(o, Limits(), 5.3, t, t, snap, kP, 0.7, 0.01, true, tr);
  EXPECT_EQ(out.pose.x, snap.x);
  EXPECT_EQ(out.pose.y, snap.y);
  EXPECT_EQ(out.pose.heading_rad, snap.heading_rad);
  EXPECT_EQ(out.covariance, kP);
  EXPECT_EQ(out.hpl, 0.7);
  EXPECT_EQ(out.heading_pl_rad, 0.01);
}

// The track's velocity is what it was fed (so v below is the machine's).
TEST(RowTimeReport, TheTrackHasTheMachinesVelocity) {
  double t;
  const ConstantVelocityTracker tr = MovingTrack(&t);
  EXPECT_NEAR(tr.state()[3], 0.4, 1e-6);
  EXPECT_NEAR(tr.state()[4], -0.2, 1e-6);
  EXPECT_NEAR(tr.state()[5], DegToRad(1.0), 1e-7);
}

// A 5 Hz hold: delay 0.1 s, jitter 0.2 / sqrt(12) s (IC 9254's sample rate).
TEST(RowTimeReport, TrackedSnapshotIsCarriedForwardAndItsUncertaintyGrows) {
  double t_m;
  const ConstantVelocityTracker tr = MovingTrack(&t_m);
  PoseEstimatorOptions o;
  o.reading_delay_s = 0.1;
  o.reading_time_jitter_s = 0.2 / std::sqrt(12.0);
  const double d = o.reading_delay_s, j = o.reading_time_jitter_s;
  const double K = NormalUpperQuantile(1e-7 / 2);
  const Pose2 snap(22.0, 0.0, DegToRad(179.95));  // the carry crosses +-180 deg
  const RowTimePose out =
      ReportAtRowTime(o, Limits(), K, t_m + d, t_m, snap, kP, 0.7, 0.01, true, tr);
  const Eigen::Vector3d v = tr.state().tail<3>();
  const Eigen::Matrix3d Pv = tr.covariance().bottomRightCorner<3, 3>();
  EXPECT_NEAR(out.pose.x, 22.0 + v[0] * d, 1e-12);
  EXPECT_NEAR(out.pose.y, 0.0 + v[1] * d, 1e-12);
  EXPECT_NEAR(out.pose.heading_rad, WrapAngle(DegToRad(179.95) + v[2] * d), 1e-12);
  EXPECT_LT(out.pose.heading_rad, 0.0);  // wrapped: 180.05 deg -> -179.95
  const Eigen::Matrix3d grown = kP + Pv * (d * d + j * j) + v * v.transpose() * (j * j);
  EXPECT_TRUE(out.covariance.isApprox(0.5 * (grown + grown.transpose()), 1e-14));
  const double hpl = 0.7 + K * (std::sqrt(Pv(0, 0) + Pv(1, 1)) * (d + j) + v.head<2>().norm() * j);
  const double hdg = 0.01 + K * (std::sqrt(Pv(2, 2)) * (d + j) + std::abs(v[2]) * j);
  EXPECT_NEAR(out.hpl, hpl, 1e-14);
  EXPECT_NEAR(out.heading_pl_rad, hdg, 1e-15);
  // The levels grow at least by K times the added position sigma (the added
  // covariance's largest xy eigenvalue): a level that bounds the snapshot's
  // error still bounds the carried one's.
  const Eigen::Matrix2d added = (grown - kP).topLeftCorner<2, 2>();
  EXPECT_GE(out.hpl - 0.7, K * std::sqrt(added.eigenvalues().real().maxCoeff()));
  EXPECT_GE(out.heading_pl_rad - 0.01, K * std::sqrt((grown - kP)(2, 2)));
}

// Without a track (or an untrusted sample) the velocity is unknown within the
// machine's limits: v = 0, P_v = diag(0.54^2, 0.54^2, (3.23 deg)^2). By hand
// for delay 0.1 s, jitter 0.0577 s: var x grows by 0.2916 * (0.01 + 0.003333)
// = 0.003888 ft^2, heading by 0.0031781 * 0.013333 = 4.2375e-5 rad^2; hpl by
// K * 0.54 sqrt(2) * 0.157735.
TEST(RowTimeReport, WithoutATrackTheSpeedLimitsAreTheVelocitysSigma) {
  double t_m;
  const ConstantVelocityTracker tracked = MovingTrack(&t_m);
  const ConstantVelocityTracker none;
  PoseEstimatorOptions o;
  o.reading_delay_s = 0.1;
  o.reading_time_jitter_s = 0.2 / std::sqrt(12.0);
  const double K = 5.0;
  const Pose2 snap(22, 0, 1.0);
  for (const bool trusted : {false, true}) {
    const ConstantVelocityTracker& tr = trusted ? none : tracked;  // untrusted: track ignored
    const RowTimePose out =
        ReportAtRowTime(o, Limits(), K, t_m + 0.1, t_m, snap, kP, 0.7, 0.01, trusted, tr);
    EXPECT_EQ(out.pose.x, snap.x) << trusted;
    EXPECT_EQ(out.pose.heading_rad, snap.heading_rad);
    EXPECT_NEAR(out.covariance(0, 0) - kP(0, 0), 0.003888, 1e-6);
    EXPECT_NEAR(out.covariance(1, 1) - kP(1, 1), 0.003888, 1e-6);
    EXPECT_NEAR(out.covariance(2, 2) - kP(2, 2), 4.2375e-5, 1e-8);
    EXPECT_NEAR(out.covariance(0, 1), kP(0, 1), 1e-15);
    EXPECT_NEAR(out.hpl, 0.7 + K * 0.54 * std::sqrt(2.0) * 0.157735, 1e-5);
    EXPECT_NEAR(out.heading_pl_rad, 0.01 + K * DegToRad(3.23) * 0.157735, 1e-6);
  }
  // A track that ended more than max_gap_s before t_m is no track.
  const RowTimePose stale =
      ReportAtRowTime(o, Limits(), K, t_m + 2.1, t_m + 2.0, snap, kP, 0.7, 0.01, true, tracked);
  EXPECT_EQ(stale.pose.x, snap.x);
  EXPECT_NEAR(stale.covariance(0, 0) - kP(0, 0), 0.003888, 1e-6);
}

// The fused report: the track predicted to t, covariance f P_fused + (1 - f)
// P_carried, levels plus the distance between the fused and the carried pose.
TEST(RowTimeReport, FusedReportBlendsTheCovariancesAndWidensTheLevels) {
  double t_m;
  const ConstantVelocityTracker tr = MovingTrack(&t_m);
  for (const double f : {0.0, 0.3, 1.0}) {
    PoseEstimatorOptions o;
    o.report_fused = true;
    o.white_error_fraction = f;
    const Pose2 snap(22.03, -0.04, DegToRad(175.2));
    const double t = t_m + 0.3;  // a row time after the sampling time
    const RowTimePose out =
        ReportAtRowTime(o, Limits(), 5.0, t, t_m, snap, kP, 0.7, 0.01, true, tr);
    Pose2 fused;
    Eigen::Matrix3d fused_cov;
    ASSERT_TRUE(tr.Predict(t, &fused, &fused_cov));
    EXPECT_EQ(out.pose.x, fused.x);
    EXPECT_EQ(out.pose.y, fused.y);
    EXPECT_EQ(out.pose.heading_rad, fused.heading_rad);
    const Eigen::Matrix3d expected = f * fused_cov + (1 - f) * kP;
    EXPECT_TRUE(out.covariance.isApprox(0.5 * (expected + expected.transpose()), 1e-14)) << f;
    EXPECT_NEAR(out.hpl, 0.7 + std::hypot(fused.x - snap.x, fused.y - snap.y), 1e-14);
    EXPECT_NEAR(out.heading_pl_rad,
                0.01 + std::abs(WrapAngle(fused.heading_rad - snap.heading_rad)), 1e-14);
  }
  // Not trusted: the snapshot, not the track.
  PoseEstimatorOptions o;
  o.report_fused = true;
  const Pose2 snap(22.03, -0.04, 1.0);
  const RowTimePose out =
      ReportAtRowTime(o, Limits(), 5.0, t_m + 0.3, t_m, snap, kP, 0.7, 0.01, false, tr);
  EXPECT_EQ(out.pose.x, snap.x);
  EXPECT_EQ(out.hpl, 0.7);
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
