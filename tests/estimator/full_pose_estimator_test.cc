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

Layout LoadOrDie(const std::string& name) {
  Layout layout;
  const Status s = LoadLayout(testing_util::SourcePath("data/layouts/" + name), &layout);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return layout;
}

PoseEstimatorOptions FullPose() {
  PoseEstimatorOptions o;
  o.full_pose_from_cables = true;
  return o;
}

// A machine advancing at 0.5 ft/s down a 5 deg gradient along +x (positive
// pitch lowers its +x end), rolling gently (ft, 5 Hz): within the seam's and
// the machine's limits (SCENARIO.md).
Pose3 Truth(int k, double scale = 1.0) {
  const double t = 0.2 * k;
  const double x = 12 + 0.5 * t;
  return Pose3(x * scale, 0.3 * std::sin(0.1 * t) * scale, -std::tan(DegToRad(5)) * x * scale,
               DegToRad(2 * std::sin(0.2 * t)), DegToRad(5), DegToRad(5 * std::sin(0.05 * t)));
}

Eigen::VectorXd Noisy(const Layout& layout, const Pose3& truth, std::mt19937_64* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd r;
  PredictReadings3(layout, truth, &r);
  for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * g(*rng);
  return r;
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
  const Layout layout = LoadOrDie("ic9254_ten_3d.json");
  PoseEstimator estimator(layout, FullPose());
  ASSERT_TRUE(estimator.status().ok()) << estimator.status().ToString();
  std::mt19937_64 rng(3);
  int ok = 0, within = 0;
  double nees = 0;
  const int kSamples = 200;
  for (int k = 0; k < kSamples; ++k) {
    const Pose3 truth = Truth(k);
    const PoseReport& r = estimator.Update(0.2 * k, Noisy(layout, truth, &rng));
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
  const Layout layout = LoadOrDie("ic9254_ten_3d.json");
  for (int cable = 0; cable < layout.num_transducers(); ++cable) {
    PoseEstimator estimator(layout, FullPose());
    std::mt19937_64 rng(100 + cable);
    int first_out = -1;
    for (int k = 0; k < 60; ++k) {
      const Pose3 truth = Truth(k);
      Eigen::VectorXd r = Noisy(layout, truth, &rng);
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

// ic9254_six_in.json: every attachment at 42 in, the full pose not
// determined: every row invalid, with the reason.
TEST(FullPoseEstimator, SixInLayoutRefusedWithReason) {
  const Layout layout = LoadOrDie("ic9254_six_in.json");
  PoseEstimator estimator(layout, FullPose());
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
  const Layout layout = LoadOrDie("ic9254_ten_3d.json");
  PoseEstimator estimator(layout, FullPose());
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
  PoseEstimator refused(with_inclinometer, FullPose());
  EXPECT_FALSE(refused.status().ok());
  EXPECT_EQ(refused.Update(0.0, r).status, PoseStatus::kInvalid);
  PoseEstimatorOptions bad = FullPose();
  bad.full_pose_max_angle_sigma_deg = 0.0;
  EXPECT_FALSE(ValidateOptions(bad).ok());
  bad = FullPose();
  bad.full_pose_attitude_rate_deg_per_s = kNaN;
  EXPECT_FALSE(ValidateOptions(bad).ok());
  // The five-cable layout can never give a full pose.
  const Layout five = LoadOrDie("ic9254_five_in.json");
  PoseEstimator five_estimator(five, FullPose());
  Eigen::VectorXd r5;
  PredictReadings3(five, Truth(0, 12.0), &r5);
  const PoseReport& f = five_estimator.Update(0.0, r5);
  EXPECT_EQ(f.status, PoseStatus::kInvalid);
  EXPECT_EQ(f.message, "only 5 usable readings (6 needed for the full pose)");
}

}  // namespace
}  // namespace wirepose
