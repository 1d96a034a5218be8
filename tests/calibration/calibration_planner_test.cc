#include "calibration/calibration_planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calibration/geometric_calibration.h"
#include "estimator/cable_model.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

CalibrationPlanOptions Options(const std::string& solve, bool surveyed, double target) {
  CalibrationPlanOptions o;
  EXPECT_TRUE(ParseCalibrationParameterSet(solve, &o.solve).ok());
  o.surveyed_poses = surveyed;
  o.target_length_std_dev = target;
  return o;
}

// The property a plan promises, checked by an independent route: simulate a
// survey at the planned poses (cable_model.h + Gaussian noise of each sigma),
// calibrate, and compare the calibration's own standard deviations (which
// include the fitted variance factor) with the predictions.
void CheckPlanBySimulation(const Layout& layout, const CalibrationPlan& plan, bool surveyed,
                           const std::string& solve, double target) {
  std::mt19937 rng(41);
  std::normal_distribution<double> n01(0, 1);
  ReadingsLog log;
  log.source = "planned survey";
  TruthLog truth;
  for (size_t k = 0; k < plan.poses.size(); ++k) {
    Eigen::VectorXd r;
    PredictReadings(layout, plan.poses[k], &r);
    for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * n01(rng);
    log.t.push_back(k);
    log.readings.push_back(r);
    truth.t.push_back(k);
    truth.poses.push_back(plan.poses[k]);
  }
  GeometricCalibrationOptions o;
  ASSERT_TRUE(ParseCalibrationParameterSet(solve, &o.solve).ok());
  o.scale_covariance_by_fit = false;  // compare like with like
  const GeometricCalibrationResult r =
      CalibrateGeometry(layout, log, surveyed ? &truth : nullptr, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  for (const CalibratedParameter& p : r.parameters) {
    EXPECT_LE(p.std_dev, 1.05 * target) << p.name;
    EXPECT_LE(std::fabs(p.value - p.initial), 3 * p.std_dev) << p.name;  // truth = layout
  }
}

TEST(CalibrationPlanner, SurveyedAnchorsAndZeroLengthsReachTheTarget) {
  const Layout layout = testing_util::NominalLayout();
  const CalibrationPlan plan =
      PlanCalibrationPoses(layout, Options("anchors,zero_length", true, 0.02));
  ASSERT_TRUE(plan.status.ok()) << plan.status.ToString();
  EXPECT_GE(plan.poses.size(), 2u);  // 8 unknowns, 4 readings a pose
  ASSERT_EQ(plan.predicted.size(), 8u);
  for (const CalibratedParameter& p : plan.predicted) EXPECT_LE(p.std_dev, 0.02) << p.name;
  CheckPlanBySimulation(layout, plan, true, "anchors,zero_length", 0.02);
}

TEST(CalibrationPlanner, SelfCalibrationOfAnchorsAndAttachments) {
  const Layout layout = testing_util::NominalLayout();
  const CalibrationPlan plan =
      PlanCalibrationPoses(layout, Options("anchors,attachments", false, 0.05));
  ASSERT_TRUE(plan.status.ok()) << plan.status.ToString();
  ASSERT_EQ(plan.predicted.size(),
            2u);  // A2 and M10 along their gauge bearings
  for (const CalibratedParameter& p : plan.predicted) EXPECT_LE(p.std_dev, 0.05) << p.name;
  CheckPlanBySimulation(layout, plan, false, "anchors,attachments", 0.05);
}

TEST(CalibrationPlanner, RefusesWhatNoPoseInforms) {
  Layout flat = testing_util::NominalLayout();
  for (Anchor& a : flat.anchors) a.xyz_local.z() = 0;
  for (Attachment& b : flat.attachments) b.xyz_machine.z() = 0;
  const CalibrationPlan plan = PlanCalibrationPoses(flat, Options("anchors_z", true, 0.02));
  EXPECT_EQ(plan.status.code(), StatusCode::kNotIdentifiable);
  EXPECT_NE(plan.status.message().find("A1.z"), std::string::npos) << plan.status.message();
}

TEST(CalibrationPlanner, ReportsUnreachableTargets) {
  CalibrationPlanOptions o = Options("anchors,attachments,zero_length", false, 1e-4);
  o.max_poses = 5;
  const CalibrationPlan plan = PlanCalibrationPoses(testing_util::NominalLayout(), o);
  EXPECT_EQ(plan.status.code(), StatusCode::kNotIdentifiable);
  EXPECT_EQ(plan.poses.size(), 5u);
  o.solve.time_offset = true;
  EXPECT_FALSE(PlanCalibrationPoses(testing_util::NominalLayout(), o).status.ok());
}

}  // namespace
}  // namespace wirepose
