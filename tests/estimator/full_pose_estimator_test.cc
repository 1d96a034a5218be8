// PoseEstimator with options.full_pose_from_cables (internal/full_pose_stage.h):
// the full pose on a seam from ten cables, a 10-sigma jump on each cable
// isolated, the identifiability refusal, bad input.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/pose_estimator.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A machine advancing at 0.5 ft/s down a 5 deg gradient along +x (positive
// pitch lowers its +x end), rolling gently (ft, 5 Hz): within the seam's and
// the machine's limits (SCENARIO.md).
Pose3 Truth(int k, double scale = 1.0) {
  const double t = 0.2 * k;
  const double x = 12 + 0.5 * t;
  return Pose3(x * scale, 0.3 * std::sin(0.1 * t) * scale, -std::tan(DegToRad(5)) * x * scale,
               DegToRad(2 * std::sin(0.2 * t)), DegToRad(5), DegToRad(5 * std::sin(0.05 * t)));
}

// Every state within 5 sigma of the reported 6 x 6 covariance.
bool Within5Sigma(const PoseReport& r, const Pose3& truth) {
  Pose3::Vector6d e = r.full_pose.ToVector() - truth.ToVector();
  e[kPoseHeading] = WrapAngle(e[kPoseHeading]);
  for (int j = 0; j < 6; ++j)
    if (!(std::abs(e[j]) <= 5 * std::sqrt(r.full_covariance(j, j)))) return false;
  return true;
}

TEST(FullPoseEstimator, SeamRunTrustedAndConsistent) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  PoseEstimator estimator(layout, testing_util::FullPoseOptions());
  ASSERT_TRUE(estimator.status().ok()) << estimator.status().ToString();
  std::mt19937_64 rng(3);
  int ok = 0, within = 0;
  double nees = 0;
  const int kSamples = 200;
  for (int k = 0; k < kSamples; ++k) {
    const Pose3 truth = Truth(k);
    const PoseReport& r =
        estimator.Update(0.2 * k, testing_util::NoisyReadings3(layout, truth, &rng));
    EXPECT_EQ(r.attitude_source, AttitudeSource::kCables);
    ok += r.status == PoseStatus::kOk;
    if (r.status != PoseStatus::kOk) continue;
    EXPECT_EQ(r.num_used, 10);
    EXPECT_EQ(r.dof, 4);
    EXPECT_TRUE(std::isfinite(r.hpl) && r.hpl > 0);
    EXPECT_TRUE(std::isfinite(r.heading_pl_rad) && r.heading_pl_rad > 0);
    // The planar fields are the full pose's.
    EXPECT_EQ(r.pose.x, r.full_pose.x);
    EXPECT_EQ(r.covariance(2, 2), r.full_covariance(kPoseHeading, kPoseHeading));
    within += Within5Sigma(r, truth);
    Pose3::Vector6d e = r.full_pose.ToVector() - truth.ToVector();
    e[kPoseHeading] = WrapAngle(e[kPoseHeading]);
    nees += e.dot(r.full_covariance.ldlt().solve(e));
  }
  // False alarms at 1e-4 per sample and test: all ok in 200 samples.
  EXPECT_GE(ok, kSamples - 2);
  EXPECT_EQ(within, ok);
  // Mean NEES of a 6-dof chi-square over ~200 correlated-free rows: 6 +/- 0.35.
  EXPECT_NEAR(nees / ok, 6.0, 1.5);
}

// A jump of 10 sigma on any one cable (from sample 40 on): left out within
// two samples, the others kept, the pose still within 5 sigma.
TEST(FullPoseEstimator, TenSigmaJumpOnEachCableExcludedWithinTwoSamples) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  for (int cable = 0; cable < layout.num_transducers(); ++cable) {
    PoseEstimator estimator(layout, testing_util::FullPoseOptions());
    std::mt19937_64 rng(100 + cable);
    int first_out = -1;
    for (int k = 0; k < 60; ++k) {
      const Pose3 truth = Truth(k);
      Eigen::VectorXd r = testing_util::NoisyReadings3(layout, truth, &rng);
      if (k >= 40) r[cable] += 10 * layout.transducers[cable].sigma;
      const PoseReport& rep = estimator.Update(0.2 * k, r);
      if (k < 40) continue;
      const bool out = !rep.transducers[cable].used;
      if (out && first_out < 0) first_out = k;
      if (first_out >= 0) {
        EXPECT_FALSE(rep.transducers[cable].used) << "cable " << cable << " k " << k;
        EXPECT_EQ(rep.status, PoseStatus::kExcluded) << rep.message;
        EXPECT_EQ(rep.num_used, 9) << "cable " << cable << " k " << k << ": " << rep.message;
        EXPECT_TRUE(Within5Sigma(rep, truth)) << "cable " << cable << " k " << k;
        EXPECT_EQ(rep.excluded_ids, layout.transducers[cable].id);
      }
    }
    EXPECT_GE(first_out, 40) << "cable " << cable;
    EXPECT_LE(first_out, 41) << "cable " << cable;
  }
}

// The advance (SCENARIO.md): x from 10 ft at 0.5 ft/s, 5 Hz, heading 0, on
// the level floor or on the 5 deg gradient falling along +x (the seam_report
// jump table's case; simulator/seam.h's conventions: z = -tan 5 x, pitch
// +5 deg).
Pose3 Advance(int k, double slope_deg = 0.0) {
  const double x = 10 + 0.1 * k, t = std::tan(DegToRad(slope_deg));
  return Pose3(x, 0, -t * x, 0, std::atan(t), 0);
}

// The precondition of the two tests below, from the geometry alone: at the
// jump's x = 17 ft on the level floor T8's residual signature (whitened six-state fit of the ten
// cables, Q = I - A P A^T) is within min_signature_angle_deg (10 deg) of
// T10's, so the cables alone cannot tell a fault on T8 from one on T10
// (docs/ESTIMATOR.md, "Fault detection and the layout": |rho| 0.97-0.99; 0.988
// here, 0.967 at the same x on the gradient, an independent numpy check).
TEST(FullPoseEstimator, T8InseparableFromT10ByTheCablesAtTheAdvance) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  Eigen::VectorXd r;
  Eigen::MatrixXd A;
  PredictReadings3(layout, Advance(70), &r, &A);
  for (int i = 0; i < A.rows(); ++i) A.row(i) /= layout.transducers[i].sigma;
  const Eigen::MatrixXd Q =
      Eigen::MatrixXd::Identity(10, 10) - A * (A.transpose() * A).inverse() * A.transpose();
  const double cos_8_10 = std::abs(Q(7, 9)) / std::sqrt(Q(7, 7) * Q(9, 9));
  EXPECT_NEAR(cos_8_10, 0.988, 0.001);
  EXPECT_GT(cos_8_10, std::cos(DegToRad(PoseEstimatorOptions().min_signature_angle_deg)));
  EXPECT_LT(Q(7, 7), 0.25);  // T8's redundancy number (MDB > 9 sigma)
}

// Without a warmed-up track the cables alone cannot name T8: a 10-sigma
// jump on it is an alarm, never an isolation (of T8 or of T10).
TEST(FullPoseEstimator, JumpOnT8WithoutThePredictionIsAnAlarm) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  PoseEstimator estimator(layout, testing_util::FullPoseOptions());
  Eigen::VectorXd r;
  PredictReadings3(layout, Advance(70), &r);
  r[7] += 10 * layout.transducers[7].sigma;
  const PoseReport& rep = estimator.Update(14.0, r);
  EXPECT_EQ(rep.status, PoseStatus::kAlarm) << rep.message;
  EXPECT_EQ(rep.excluded_ids, "") << rep.message;
}

// With the warmed-up track the prediction's (x, y, heading) tells T8 from
// T10: the jump is isolated on its own sample, the right cable, and stays
// out; the pose stays within 5 sigma. (Before the prediction was used in the
// isolation this sample was an alarm: "2 cables could explain it".)
TEST(FullPoseEstimator, JumpOnT8AtTheAdvanceIsolatedWithThePrediction) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  PoseEstimator estimator(layout, testing_util::FullPoseOptions());
  for (int k = 0; k <= 90; ++k) {
    const Pose3 truth = Advance(k);
    Eigen::VectorXd r;
    PredictReadings3(layout, truth, &r);
    if (k >= 70) r[7] += 10 * layout.transducers[7].sigma;
    const PoseReport& rep = estimator.Update(0.2 * k, r);
    if (k < 70) {
      ASSERT_EQ(rep.status, PoseStatus::kOk) << "k " << k << ": " << rep.message;
      continue;
    }
    EXPECT_EQ(rep.status, PoseStatus::kExcluded) << "k " << k << ": " << rep.message;
    EXPECT_EQ(rep.excluded_ids, "T8") << "k " << k << ": " << rep.message;
    EXPECT_TRUE(Within5Sigma(rep, truth)) << "k " << k;
    if (k == 70) {
      EXPECT_EQ(rep.message,
                "isolated T8 (with the predicted pose: the cables alone do not name it)");
      EXPECT_TRUE(rep.prior_used);
    }
  }
}

// The same with white noise, 100 seeds on the level floor and 100 on the
// gradient: T8 out within two samples in every run, and no other cable ever
// isolated. (Before the prediction judged the isolation: 3 runs late, the
// samples "no single cable explains it".)
TEST(FullPoseEstimator, NoisyJumpOnT8AtTheAdvanceIsolatedWithinTwoSamples) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  int late = 0, wrong = 0;
  for (int seed = 0; seed < 200; ++seed) {
    const double slope = seed < 100 ? 0.0 : 5.0;
    PoseEstimator estimator(layout, testing_util::FullPoseOptions());
    std::mt19937_64 rng(500 + seed);
    int first_out = -1;
    for (int k = 0; k <= 80; ++k) {
      Eigen::VectorXd r = testing_util::NoisyReadings3(layout, Advance(k, slope), &rng);
      if (k >= 70) r[7] += 10 * layout.transducers[7].sigma;
      const PoseReport& rep = estimator.Update(0.2 * k, r);
      if (k < 70) continue;
      if (!rep.transducers[7].used && first_out < 0) first_out = k;
      for (int i = 0; i < 10; ++i) wrong += i != 7 && !rep.transducers[i].used;
    }
    late += first_out < 0 || first_out > 72;
  }
  EXPECT_EQ(late, 0);
  EXPECT_EQ(wrong, 0);
}

// A slow ramp on T8 (0.2 sigma per sample, from sample 40), which the
// track partly follows before the tests see it (20 seeds, both floors): the
// known gap of full_pose_stage.h, pinned. The followed part biases the
// prediction, which can rule T8 out and leave a healthy cable the only
// plausible one. Measured: a healthy cable isolated in 4 of the 20 runs (T1,
// T5 and T6, T10 twice), T8 in 7; before the prediction judged the
// isolation also 4 (T10 then T2; T1; T6; T6, T5, T2), T8 in 3. Not a test
// of the change: a pin of the gap, so that closing it shows.
TEST(FullPoseEstimator, RampOnT8FollowedByTheTrackKnownGap) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  int wrong_runs = 0, alarms = 0;
  for (int seed = 0; seed < 20; ++seed) {
    PoseEstimator estimator(layout, testing_util::FullPoseOptions());
    std::mt19937_64 rng(900 + seed);
    const double slope = seed < 10 ? 0.0 : 5.0;
    bool wrong = false;
    for (int k = 0; k <= 150; ++k) {
      Eigen::VectorXd r = testing_util::NoisyReadings3(layout, Advance(k, slope), &rng);
      if (k >= 40) r[7] += 0.2 * (k - 40) * layout.transducers[7].sigma;
      const PoseReport& rep = estimator.Update(0.2 * k, r);
      for (int i = 0; i < 10; ++i) wrong = wrong || (i != 7 && !rep.transducers[i].used);
      alarms += rep.status == PoseStatus::kAlarm;
    }
    wrong_runs += wrong;
  }
  EXPECT_LE(wrong_runs, 4);
  EXPECT_GT(alarms, 0);  // the ramp is seen
}

// ic9254_six_in.json: every attachment at 42 in, the full pose not
// determined: every row invalid, with the reason.
TEST(FullPoseEstimator, SixInLayoutRefusedWithReason) {
  const Layout layout = testing_util::ShippedLayout("ic9254_six_in.json");
  PoseEstimator estimator(layout, testing_util::FullPoseOptions());
  ASSERT_TRUE(estimator.status().ok());
  for (int k = 0; k < 10; ++k) {
    Eigen::VectorXd r;
    PredictReadings3(layout, Truth(k, 12.0), &r);
    const PoseReport& rep = estimator.Update(0.2 * k, r);
    EXPECT_EQ(rep.status, PoseStatus::kInvalid);
    EXPECT_NE(rep.message.find("full pose not identifiable"), std::string::npos) << rep.message;
    EXPECT_NE(rep.message.find("weak direction"), std::string::npos) << rep.message;
    EXPECT_TRUE(std::isnan(rep.hpl));
    EXPECT_TRUE(rep.full_covariance.isZero(0.0));
  }
}

TEST(FullPoseEstimator, BadInput) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  PoseEstimator estimator(layout, testing_util::FullPoseOptions());
  Eigen::VectorXd r;
  PredictReadings3(layout, Truth(0), &r);
  r[0] = r[3] = r[6] = r[8] = r[9] = kNaN;
  const PoseReport& a = estimator.Update(0.0, r);
  EXPECT_EQ(a.status, PoseStatus::kInvalid);
  EXPECT_EQ(a.message, "only 5 usable readings (6 needed for the full pose)");
  EXPECT_EQ(a.excluded_ids, "T1;T4;T7;T9;T10");
  EXPECT_EQ(a.attitude_source, AttitudeSource::kCables);
  // Wrong size, time going backwards, an inclinometer reading without one.
  EXPECT_EQ(estimator.Update(0.2, Eigen::VectorXd::Zero(4)).status, PoseStatus::kInvalid);
  PredictReadings3(layout, Truth(1), &r);
  EXPECT_EQ(estimator.Update(0.4, r).status, PoseStatus::kOk);
  EXPECT_EQ(estimator.Update(0.3, r).status, PoseStatus::kInvalid);
  AttitudeReading att;
  att.roll_deg = 1.0;
  const PoseReport& c = estimator.Update(0.6, r, att);
  EXPECT_EQ(c.status, PoseStatus::kInvalid);
  EXPECT_NE(c.message.find("declares no inclinometer"), std::string::npos) << c.message;
  // Not combined with an inclinometer; options checked.
  Layout with_inclinometer = layout;
  with_inclinometer.inclinometer = Inclinometer{0.1, 0.0, 0.0};
  PoseEstimator refused(with_inclinometer, testing_util::FullPoseOptions());
  EXPECT_FALSE(refused.status().ok());
  EXPECT_EQ(refused.Update(0.0, r).status, PoseStatus::kInvalid);
  PoseEstimatorOptions bad = testing_util::FullPoseOptions();
  bad.full_pose_max_angle_sigma_deg = 0.0;
  EXPECT_FALSE(ValidateOptions(bad).ok());
  bad = testing_util::FullPoseOptions();
  bad.full_pose_attitude_rate_deg_per_s = kNaN;
  EXPECT_FALSE(ValidateOptions(bad).ok());
  // The five-cable layout can never give a full pose.
  const Layout five = testing_util::ShippedLayout("ic9254_five_in.json");
  PoseEstimator five_estimator(five, testing_util::FullPoseOptions());
  Eigen::VectorXd r5;
  PredictReadings3(five, Truth(0, 12.0), &r5);
  const PoseReport& f = five_estimator.Update(0.0, r5);
  EXPECT_EQ(f.status, PoseStatus::kInvalid);
  EXPECT_EQ(f.message, "only 5 usable readings (6 needed for the full pose)");
}

}  // namespace
}  // namespace wirepose
