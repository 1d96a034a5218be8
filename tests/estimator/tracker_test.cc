#include "estimator/tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "simulator/maneuver.h"

namespace wirepose {
namespace {

// The prediction's covariance must be honest (it is the prior of isolation):
// fed pose measurements with known Gaussian noise along the SCENARIO.md
// crosscut (accelerations far below the model's white-acceleration sigma),
// the one-step prediction NEES averages at most 3 (a conservative process
// noise may make it smaller; sampling sd sqrt(6 / n)).
TEST(Tracker, PredictionCovarianceIsConservative) {
  Maneuver crosscut;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &crosscut));
  TrackerOptions o;
  o.accel_sigma = 0.02 / 0.3048;  // the estimator's default, ft/s^2
  o.angular_accel_sigma_rad = 0.3 * 3.14159265358979 / 180.0;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  const Eigen::Matrix3d R = Eigen::Vector3d(0.02 * 0.02, 0.05 * 0.05, 0.004 * 0.004).asDiagonal();
  double nees = 0;
  int count = 0;
  for (int rep = 0; rep < 5; ++rep) {
    ConstantVelocityTracker tracker(o);
    int k = 0;
    for (double t : crosscut.SampleTimes(5.0)) {
      const Pose2 truth = crosscut.PoseAt(t);
      Pose2 pred;
      Eigen::Matrix3d P;
      if (k++ > 10 && tracker.Predict(t, &pred, &P)) {
        const Eigen::Vector3d e(pred.x - truth.x, pred.y - truth.y,
                                WrapAngle(pred.heading_rad - truth.heading_rad));
        nees += e.dot(P.ldlt().solve(e));
        ++count;
      }
      const Pose2 meas(truth.x + 0.02 * n(rng), truth.y + 0.05 * n(rng),
                       truth.heading_rad + 0.004 * n(rng));
      tracker.Update(t, meas, R);
    }
  }
  ASSERT_GT(count, 1500);
  EXPECT_LT(nees / count, 3.0 + 3 * std::sqrt(6.0 / count));
  EXPECT_GT(nees / count, 0.3);  // not absurdly loose either
}

// A gap longer than max_gap_s ends the track.
TEST(Tracker, GapEndsTheTrack) {
  ConstantVelocityTracker tracker;
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 1e-4;
  EXPECT_TRUE(tracker.Update(0, Pose2(10, 0, 0), R));
  EXPECT_FALSE(tracker.Update(0.2, Pose2(10.1, 0, 0), R));
  Pose2 p;
  Eigen::Matrix3d P;
  EXPECT_TRUE(tracker.Predict(0.4, &p, &P));
  EXPECT_FALSE(tracker.Predict(5.0, &p, &P));
  // Extrapolate coasts past the gap: the constant-velocity pose, its
  // position variance grown by at least the white acceleration's
  // sigma_a^2 dt^4 / 4 (Bar-Shalom et al. sec. 6.3.2) over the 4.8 s.
  Pose2 coasted;
  Eigen::Matrix3d C;
  ASSERT_TRUE(tracker.Extrapolate(5.0, &coasted, &C));
  const Eigen::Vector3d v = tracker.state().tail<3>();
  EXPECT_NEAR(coasted.x, tracker.state()[0] + v[0] * 4.8, 1e-12);
  const TrackerOptions defaults;
  EXPECT_GT(C(0, 0), defaults.accel_sigma * defaults.accel_sigma * std::pow(4.8, 4) / 4.0);
  EXPECT_FALSE(tracker.Extrapolate(0.1, &coasted, &C));  // before the last update
  EXPECT_TRUE(tracker.Update(5.0, Pose2(20, 0, 0), R));
  EXPECT_EQ(tracker.num_updates(), 1);
  ConstantVelocityTracker empty;
  EXPECT_FALSE(empty.Extrapolate(1.0, &coasted, &C));
}

// Constant velocity is predicted exactly once the velocity has settled.
TEST(Tracker, ConstantVelocityIsPredicted) {
  ConstantVelocityTracker tracker;
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity() * 1e-10;
  for (int k = 0; k < 50; ++k)
    tracker.Update(0.2 * k, Pose2(10 + 0.1 * k, -0.02 * k, 0.001 * k), R);
  Pose2 p;
  Eigen::Matrix3d P;
  ASSERT_TRUE(tracker.Predict(0.2 * 50, &p, &P));
  EXPECT_NEAR(p.x, 15.0, 1e-4);
  EXPECT_NEAR(p.y, -1.0, 1e-4);
  EXPECT_NEAR(p.heading_rad, 0.05, 1e-5);
}

}  // namespace
}  // namespace wirepose
