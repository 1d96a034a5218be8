// The alarm hold on the full-pose path (options.full_pose_from_cables,
// internal/full_pose_stage.h step 4b; the hold's contract in
// internal/alarm_hold.h): on the ten-cable layout, an inconsistency no single
// cable explains (two cables off at once) is an alarm that stays an alarm
// until recovery_samples consecutive consistent samples have followed, in a
// geometry whose undetected-error bound is at most
// alarm_release_max_undetected_sigmas, each agreeing with the pre-alarm track;
// at once where the bound is at most hold_free_undetected_sigmas; never where
// it is above the release bound. Expected release samples come from that
// contract and the bounds the estimator reports on each sample.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/internal/alarm_hold.h"
#include "estimator/internal/thresholds.h"
#include "estimator/pose_estimator.h"
#include "estimator/tracker.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// The machine advancing at 0.5 ft/s on a level floor, heading 0 (ft, 5 Hz).
Pose3 Truth(int k) { return Pose3(14 + 0.1 * k, 0.0, 0.0, 0.0, 0.0, 0.0); }

struct Sample {
  PoseStatus status;
  bool held;
  double undetected;
  std::string message;
};

// 30 clean samples (the track warms up), one with T1 12 sigma high and T2 12
// sigma low (no single cable explains it), then clean ones.
std::vector<Sample> RunTwoCableFault(const PoseEstimatorOptions& extra, int n = 60) {
  const Layout layout = testing_util::TenCableLayout();
  PoseEstimatorOptions o = extra;
  o.full_pose_from_cables = true;
  PoseEstimator estimator(layout, o);
  EXPECT_TRUE(estimator.status().ok()) << estimator.status().ToString();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Sample> out;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd r;
    PredictReadings3(layout, Truth(k), &r);
    for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * g(rng);
    if (k == 30) {
      r[0] += 12 * layout.transducers[0].sigma;
      r[1] -= 12 * layout.transducers[1].sigma;
    }
    const PoseReport& rep = estimator.Update(0.2 * k, r);
    out.push_back({rep.status, rep.alarm_held, rep.undetected_error_sigmas, rep.message});
  }
  return out;
}

TEST(FullPoseHold, UnresolvedAlarmIsHeldForRecoverySamples) {
  const PoseEstimatorOptions o;
  const std::vector<Sample> s = RunTwoCableFault(o);
  for (int k = 5; k < 30; ++k) {
    ASSERT_EQ(s[k].status, PoseStatus::kOk) << k << " " << s[k].message;
    // Ten cables, six states: a finite bound, where the release counts.
    EXPECT_GT(s[k].undetected, o.hold_free_undetected_sigmas) << k;
    EXPECT_LE(s[k].undetected, o.alarm_release_max_undetected_sigmas) << k;
  }
  ASSERT_EQ(s[30].status, PoseStatus::kAlarm) << s[30].message;
  EXPECT_FALSE(s[30].held);
  EXPECT_NE(s[30].message.find("no single cable"), std::string::npos) << s[30].message;
  // Released on the recovery_samples-th consistent sample (2 s on: within the
  // coasted track's heading budget), held before it.
  for (int k = 31; k < 30 + o.recovery_samples; ++k) {
    EXPECT_EQ(s[k].status, PoseStatus::kAlarm) << k;
    EXPECT_TRUE(s[k].held) << k;
    EXPECT_NE(s[k].message.find("holding an unresolved alarm"), std::string::npos)
        << k << " " << s[k].message;
  }
  for (int k = 30 + o.recovery_samples; k < static_cast<int>(s.size()); ++k)
    EXPECT_EQ(s[k].status, PoseStatus::kOk) << k << " " << s[k].message;
}

// The bound decides: at most hold_free_undetected_sigmas releases at the first
// consistent sample; above alarm_release_max_undetected_sigmas nothing counts.
TEST(FullPoseHold, TheGeometrysBoundDecides) {
  {
    PoseEstimatorOptions o;
    o.hold_free_undetected_sigmas = 100;
    o.alarm_release_max_undetected_sigmas = 200;
    const std::vector<Sample> s = RunTwoCableFault(o);
    ASSERT_EQ(s[30].status, PoseStatus::kAlarm);
    EXPECT_EQ(s[31].status, PoseStatus::kOk) << s[31].message;
  }
  // Above the release bound nothing counts. Not through the estimator: a
  // release bound the ten cables never meet also makes every sample a
  // weak-geometry passage (full_pose_stage.h step 4a, the same option as in
  // the planar path), whose guard changes what is alarmed. The stage with the
  // full pose's input instead (states = 6, ten cables, the bound each sample
  // of RunTwoCableFault reports, 5-12): held on every sample.
  {
    PoseEstimatorOptions o;
    o.alarm_release_max_undetected_sigmas = 1.0;
    const internal::Thresholds thresholds(o, 10);
    internal::AlarmHold hold(o, thresholds);
    TrackerOptions to;  // the estimator's in feet (pose_estimator.cc TrackerOptionsFor)
    to.accel_sigma = 0.02 / 0.3048;
    to.angular_accel_sigma_rad = DegToRad(0.3);
    to.max_speed = 0.54;
    to.max_yaw_rate_rad = DegToRad(3.23);
    to.max_gap_s = 1.0;
    ConstantVelocityTracker tracker(to);
    const Eigen::Matrix3d cov = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
    for (int k = 0; k < 30; ++k) tracker.Update(0.2 * k, Truth(k).Planar(), cov);
    const std::vector<Sample> s = RunTwoCableFault(PoseEstimatorOptions());
    std::string message;
    bool held = false;
    for (int k = 30; k < static_cast<int>(s.size()); ++k) {
      internal::HoldInput in;
      in.states = 6;
      in.unresolved = k == 30;
      in.status = k == 30 ? PoseStatus::kAlarm : PoseStatus::kOk;
      in.t_m = 0.2 * k;
      in.pose = Truth(k).Planar();
      in.covariance = cov;
      in.num_used = 10;
      in.undetected_error_sigmas = s[k].undetected;
      ASSERT_TRUE(std::isfinite(s[k].undetected)) << k;
      const PoseStatus status = hold.Apply(in, tracker, &message, &held);
      if (k == 30) continue;
      EXPECT_EQ(status, PoseStatus::kAlarm) << k << " " << message;
      EXPECT_TRUE(held) << k;
    }
  }
}

}  // namespace
}  // namespace wirepose
