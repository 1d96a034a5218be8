#include "calibration/calibration_planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calibration/geometric_calibration.h"
#include "estimator/cable_model.h"
#include "layout_opt/layout_problem.h"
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

// Issue 17: the mine engineer's own mine: a 16 ft entry (|y| <= 8), a
// crosscut to the left at 30 <= x <= 50, a 30 ft machine (body 0..30 x +-5)
// with its conveyor boom. Every planned pose must fit there (body and boom
// inside the free space, cables in free space and clear of the body and
// boom: layout_opt's own tests). The same request without the mine plans
// poses that do not fit: the check has teeth.
TEST(CalibrationPlanner, PosesFitTheMine) {
  LayoutProblem problem;
  ASSERT_TRUE(LoadLayoutProblem(
                  testing_util::SourcePath("data/layout_problems/ic9254_reference.json"), &problem)
                  .ok());
  problem.free_space.clear();
  problem.free_space.push_back(Polygon2{{{-20, -8}, {90, -8}, {90, 8}, {-20, 8}}});
  problem.free_space.push_back(Polygon2{{{30, 8}, {50, 8}, {50, 45}, {30, 45}}});
  problem.body_machine.min = Eigen::Vector3d(0, -5, 0);
  problem.body_machine.max = Eigen::Vector3d(30, 5, 3.5);
  const Layout layout = testing_util::NominalLayout();
  CalibrationPlanOptions o = Options("anchors,zero_length", true, 0.02);
  const CalibrationPlan free_plan = PlanCalibrationPoses(layout, o);
  ASSERT_FALSE(free_plan.poses.empty());
  int misfits = 0;
  for (const Pose2& p : free_plan.poses) misfits += !PoseFitsTheMine(problem, layout, p);
  EXPECT_GT(misfits, 0) << "the unconstrained plan happens to fit: the test proves nothing";
  o.problem = &problem;
  const CalibrationPlan plan = PlanCalibrationPoses(layout, o);
  ASSERT_FALSE(plan.poses.empty()) << plan.status.ToString();
  EXPECT_LT(plan.candidates_feasible, plan.candidates_considered);
  for (const Pose2& p : plan.poses) {
    std::string why;
    EXPECT_TRUE(PoseFitsTheMine(problem, layout, p, &why))
        << p.x << ", " << p.y << ", " << RadToDeg(p.heading_rad) << ": " << why;
  }
  // A machine turned 90 deg in the 16 ft entry does not fit; in the crosscut's
  // mouth, heading along the entry, it does.
  std::string why;
  EXPECT_FALSE(PoseFitsTheMine(problem, layout, Pose2(15, 0, DegToRad(90)), &why));
  EXPECT_NE(why.find("body"), std::string::npos) << why;
  EXPECT_TRUE(PoseFitsTheMine(problem, layout, Pose2(15, 0, 0), &why)) << why;
  // Units must agree.
  problem.units = LengthUnit::kMeters;
  EXPECT_FALSE(PlanCalibrationPoses(layout, o).status.ok());
}

// Issue 17: the plan alternated poses 100 deg apart. Now repeats are driven
// together and the distinct poses in an order no segment reversal (2-opt)
// shortens; the reported drive time is that path's.
TEST(CalibrationPlanner, PosesFormADrivablePath) {
  const Layout layout = testing_util::NominalLayout();
  const CalibrationPlan plan =
      PlanCalibrationPoses(layout, Options("anchors,zero_length", true, 0.02));
  ASSERT_TRUE(plan.status.ok()) << plan.status.ToString();
  auto same = [](const Pose2& a, const Pose2& b) {
    return a.x == b.x && a.y == b.y && a.heading_rad == b.heading_rad;
  };
  std::vector<Pose2> distinct;
  for (size_t k = 0; k < plan.poses.size(); ++k) {
    if (k > 0 && same(plan.poses[k], plan.poses[k - 1])) continue;
    for (const Pose2& d : distinct)
      EXPECT_FALSE(same(d, plan.poses[k])) << "pose " << k << " revisited";
    distinct.push_back(plan.poses[k]);
  }
  ASSERT_GE(distinct.size(), 3u);
  auto time = [&](const std::vector<Pose2>& path) {
    double t = 0;
    for (size_t k = 1; k < path.size(); ++k)
      t += DriveTimeS(path[k - 1], path[k], layout.units, 0.164592, 3.23);
    return t;
  };
  EXPECT_NEAR(plan.drive_time_s, time(distinct), 1e-9);
  for (size_t i = 1; i + 1 < distinct.size(); ++i)
    for (size_t j = i + 1; j < distinct.size(); ++j) {
      std::vector<Pose2> trial = distinct;
      std::reverse(trial.begin() + i, trial.begin() + j + 1);
      EXPECT_GE(time(trial), time(distinct) - 1e-9) << i << ".." << j;
    }
  // The start: the planned pose nearest the anchors (x = 0).
  for (const Pose2& d : distinct)
    EXPECT_GE(d.Translation().norm(), distinct[0].Translation().norm() - 1e-9);
}

TEST(CalibrationPlanner, DriveTimeAtTheMachinesLimits) {
  // SCENARIO.md: 0.54 ft/s and 3.23 deg/s.
  EXPECT_NEAR(DriveTimeS(Pose2(0, 0, 0), Pose2(5.4, 0, 0), LengthUnit::kFeet, 0.164592, 3.23), 10.0,
              1e-9);
  EXPECT_NEAR(
      DriveTimeS(Pose2(0, 0, 0), Pose2(1, 0, DegToRad(32.3)), LengthUnit::kFeet, 0.164592, 3.23),
      10.0, 1e-9);
  // Across +-180 deg the short way.
  EXPECT_NEAR(DriveTimeS(Pose2(0, 0, DegToRad(170)), Pose2(0, 0, DegToRad(-170)), LengthUnit::kFeet,
                         0.164592, 3.23),
              20.0 / 3.23, 1e-9);
}

}  // namespace
}  // namespace wirepose
