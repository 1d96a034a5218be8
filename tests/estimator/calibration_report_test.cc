// The estimator's report stage with a calibrated layout: the calibration's
// covariance (estimator/calibration_uncertainty.h) added to each pose's
// covariance and protection levels, and the calibration-region flag.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/calibration_uncertainty.h"
#include "estimator/pose_estimator.h"
#include "estimator/protection_level.h"
#include "tests/allocation_counter.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

Layout Calibrated() {
  Layout l = testing_util::NominalLayout();
  CalibrationCovariance c;
  c.parameters = {"anchors[A1].x",
                  "anchors[A1].y",
                  "anchors[A2].y",
                  "transducers[T1].zero_length",
                  "transducers[T3].zero_length",
                  "transducers[T4].scale"};
  c.matrix = Eigen::MatrixXd::Identity(6, 6) * 0.02 * 0.02;
  c.matrix(5, 5) = 1e-4 * 1e-4;
  c.matrix(0, 3) = c.matrix(3, 0) = 0.5 * 0.02 * 0.02;
  l.calibration_covariance = c;
  CalibrationRegion r;
  r.hull = {{10, -2}, {20, -2}, {20, 2}, {10, 2}};
  r.heading_from_deg = -10;
  r.heading_to_deg = 10;
  l.calibration_region = r;
  return l;
}

// The same readings through the nominal layout and through the calibrated
// one (same numbers, plus covariance and region): every decision and pose is
// the same; the covariance grows by exactly P_cal of the cables used, the
// protection levels by CalibrationProtection's terms.
TEST(CalibrationReport, CovarianceAndLevelsGrowByTheCalibrationsShare) {
  const Layout plain = testing_util::NominalLayout();
  const Layout calibrated = Calibrated();
  PoseEstimator a(plain), b(calibrated);
  ASSERT_TRUE(b.status().ok()) << b.status().message();
  CalibrationUncertainty cal(calibrated);
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0, 1);
  int checked = 0, outside = 0;
  for (int k = 0; k < 200; ++k) {
    const double t = 0.2 * k;
    // Along the advance and into a turn: inside the region first, then out.
    const Pose2 truth(12 + 0.1 * k, 0.01 * k, DegToRad(0.2 * k));
    Eigen::VectorXd z;
    PredictReadings(plain, truth, &z);
    for (int i = 0; i < z.size(); ++i) z[i] += 0.0208 * n01(rng);
    const PoseReport ra = a.Update(t, z);
    const PoseReport& rb = b.Update(t, z);
    ASSERT_EQ(ra.status, rb.status) << t;
    if (rb.status == PoseStatus::kInvalid) continue;
    EXPECT_EQ(ra.pose.x, rb.pose.x);
    EXPECT_EQ(ra.pose.heading_rad, rb.pose.heading_rad);
    std::vector<uint8_t> used(4);
    for (int i = 0; i < 4; ++i) used[i] = rb.transducers[i].used;
    Eigen::Matrix3d P;
    ASSERT_TRUE(cal.PoseCovariance(rb.pose, used, nullptr, &P));  // no time offset: no velocity
    EXPECT_LT((rb.calibration_covariance - P).norm(), 1e-15 + 1e-12 * P.norm()) << t;
    EXPECT_LT((rb.covariance - (ra.covariance + P)).norm(), 1e-15 + 1e-12 * P.norm()) << t;
    EXPECT_GT(P(0, 0), 0.0);
    const CalibrationProtectionTerms terms = CalibrationProtection(P, rb.num_used, 1e-7);
    if (std::isfinite(ra.hpl)) {
      EXPECT_NEAR(rb.hpl, ra.hpl + terms.position, 1e-12) << t;
      EXPECT_NEAR(rb.heading_pl_rad, ra.heading_pl_rad + terms.heading_rad, 1e-12) << t;
    }
    EXPECT_EQ(rb.outside_calibration_region,
              OutsideCalibrationRegion(*calibrated.calibration_region, rb.pose));
    EXPECT_FALSE(ra.outside_calibration_region);
    EXPECT_EQ(ra.calibration_covariance.norm(), 0.0);
    outside += rb.outside_calibration_region;
    ++checked;
  }
  EXPECT_GT(checked, 150);
  EXPECT_GT(outside, 20);            // x > 20 or heading > 10 deg late in the run
  EXPECT_LT(outside, checked - 20);  // and inside early on
  // An invalid sample carries none of it.
  const PoseReport& invalid = b.Update(100.0, Eigen::VectorXd::Constant(4, std::nan("")));
  EXPECT_EQ(invalid.status, PoseStatus::kInvalid);
  EXPECT_FALSE(invalid.outside_calibration_region);
  EXPECT_EQ(invalid.calibration_covariance.norm(), 0.0);
}

// The snapshot's chi-square test allows for the residuals the calibration's
// error leaves (CalibrationUncertainty::ResidualVarianceMax; docs/
// CALIBRATION.md): installations whose true numbers differ from the
// calibrated ones by draws from the calibration's covariance, white reading
// noise, one snapshot each at the false-alarm probability 1 pct. With the
// covariance in the layout the test's false alarms stay within that
// probability (four cables, one dof: the allowance is exact); the same
// layout without it, whose test knows only the readings' noise, alarms far
// more often on the same readings.
TEST(CalibrationReport, ChiSquareTestAllowsForTheCalibrationsResiduals) {
  const Layout calibrated = Calibrated();
  Layout plain = calibrated;
  plain.calibration_covariance.reset();
  plain.calibration_region.reset();
  std::vector<LayoutParameter> params;
  for (const std::string& name : calibrated.calibration_covariance->parameters) {
    LayoutParameter q;
    ASSERT_TRUE(ParseLayoutParameterName(calibrated, name, &q)) << name;
    params.push_back(q);
  }
  // Five times the stated covariance (1 pct of the draws would otherwise
  // leave too little to count); the test is told the same.
  Layout told = calibrated;
  told.calibration_covariance->matrix *= 25.0;
  const Eigen::MatrixXd L = told.calibration_covariance->matrix.llt().matrixL();
  PoseEstimatorOptions options;
  options.false_alarm_probability = 0.01;
  options.check_rate = false;
  std::mt19937 rng(29);
  std::normal_distribution<double> n01(0, 1);
  constexpr int kDraws = 2000;
  int alarms_told = 0, alarms_plain = 0;
  for (int k = 0; k < kDraws; ++k) {
    const Pose2 truth(30 + 10 * n01(rng) * 0.2, 3 * n01(rng) * 0.2,
                      DegToRad(40 + 20 * n01(rng) * 0.2));
    Eigen::VectorXd z(params.size());
    for (int j = 0; j < z.size(); ++j) z[j] = n01(rng);
    const Eigen::VectorXd error = L * z;  // calibrated - true
    Layout installed = plain;
    for (size_t j = 0; j < params.size(); ++j)
      SetLayoutParameter(params[j], GetLayoutParameter(plain, params[j]) - error[j], &installed);
    Eigen::VectorXd readings;
    PredictReadings(installed, truth, &readings);
    for (int i = 0; i < readings.size(); ++i)
      readings[i] += installed.transducers[i].sigma * n01(rng);
    PoseEstimator a(told, options), b(plain, options);
    if (a.Update(0.0, readings).status == PoseStatus::kAlarm) ++alarms_told;
    if (b.Update(0.0, readings).status == PoseStatus::kAlarm) ++alarms_plain;
  }
  // Binomial(2000, 0.01): mean 20, sd 4.4; the allowance is exact for one
  // dof, so at most mean + 3 sd (seen: 15, and 967 without the covariance;
  // before the allowance both alarmed on about half the draws).
  EXPECT_LE(alarms_told, 34) << "plain " << alarms_plain;
  EXPECT_GT(alarms_plain, 3 * 34) << "told " << alarms_told;
}

// With a calibrated layout an update allocates nothing once warmed up: the
// calibration's covariance, protection terms and residual allowance use
// buffers sized at construction.
TEST(CalibrationReport, UpdatesAllocateNothing) {
  const Layout calibrated = Calibrated();
  PoseEstimator estimator(calibrated);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01(0, 1);
  Eigen::VectorXd z;
  long during = 0;
  for (int k = 0; k < 300; ++k) {
    const Pose2 truth(12 + 0.1 * k, 0.01 * k, DegToRad(0.2 * k));
    PredictReadings(calibrated, truth, &z);
    for (int i = 0; i < z.size(); ++i) z[i] += 0.0208 * n01(rng);
    const long before = g_allocations.load();
    const PoseReport& r = estimator.Update(0.2 * k, z);
    if (k >= 50) during += g_allocations.load() - before;
    ASSERT_NE(r.status, PoseStatus::kInvalid) << r.message;
  }
  EXPECT_EQ(during, 0);
}

}  // namespace
}  // namespace wirepose
