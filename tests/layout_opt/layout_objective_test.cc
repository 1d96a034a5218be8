#include "layout_opt/layout_objective.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "estimator/cable_model.h"
#include "estimator/closed_form.h"
#include "estimator/covariance_model.h"
#include "estimator/robust_fit.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SourcePath;

LayoutProblem Reference() {
  LayoutProblem p;
  Status s = LoadLayoutProblem(SourcePath("data/layout_problems/ic9254_reference.json"), &p);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return p;
}

PoseSample At(double x, double y, double heading_deg) {
  PoseSample s;
  s.pose = Pose2(x, y, DegToRad(heading_deg));
  return s;
}

// Independent of cable_model.h / covariance_model.h: the Jacobian of
// d = |(x + c bx - s by - ax, y + s bx + c by - ay, bz - az)| by hand, the
// information sum J_i^T J_i / sigma^2, its inverse, and the largest eigenvalue
// of the 2 x 2 position block in closed form.
void HandBounds(const Layout& layout, const Pose2& pose, double* position_bound,
                double* heading_bound_rad, Eigen::MatrixXd* J_out = nullptr) {
  const int m = layout.num_transducers();
  Eigen::MatrixXd J(m, 3);
  const double c = std::cos(pose.heading_rad), s = std::sin(pose.heading_rad);
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector3d a = layout.AnchorOf(i), b = layout.AttachmentOf(i);
    const double dx = pose.x + c * b.x() - s * b.y() - a.x();
    const double dy = pose.y + s * b.x() + c * b.y() - a.y();
    const double dz = b.z() - a.z();
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    J(i, 0) = dx / d;
    J(i, 1) = dy / d;
    J(i, 2) = (dx * (-s * b.x() - c * b.y()) + dy * (c * b.x() - s * b.y())) / d;
    const double sigma = layout.transducers[i].sigma;
    info += J.row(i).transpose() * J.row(i) / (sigma * sigma);
  }
  const Eigen::Matrix3d P = info.inverse();
  const double a = P(0, 0), bb = P(0, 1), cc = P(1, 1);
  const double lambda_max = 0.5 * (a + cc) + std::sqrt(0.25 * (a - cc) * (a - cc) + bb * bb);
  *position_bound = 2.0 * std::sqrt(lambda_max);
  *heading_bound_rad = 2.0 * std::sqrt(P(2, 2));
  if (J_out) *J_out = J;
}

TEST(LayoutObjective, NominalScoreEqualsIndependentComputation) {
  const LayoutProblem p = Reference();
  const LayoutEvaluator ev(p);
  const Layout nominal = InitialLayout(p);
  for (const PoseSample& s : {At(10, 0, 0), At(50, 0, 0), At(27, -2, 45), At(40, -4, 90)}) {
    double pos = 0, head = 0;
    HandBounds(nominal, s.pose, &pos, &head);
    const PoseScore score = ev.ScorePose(nominal, s);
    ASSERT_TRUE(score.ok);
    EXPECT_NEAR(score.position_bound, pos, 1e-9 * pos);
    EXPECT_NEAR(score.heading_bound_rad, head, 1e-9 * head);
    // Score = the larger bound over its target (0.10 ft, 0.5 deg).
    EXPECT_NEAR(score.score, std::max(pos / 0.10, head / DegToRad(0.5)), 1e-9);
  }
}

TEST(LayoutObjective, NominalWorstCaseMatchesIssueFigures) {
  // Issue 6: the SCENARIO.md nominal layout has bounds of about 0.26 ft and
  // 2.9 deg (worst over both maneuvers).
  const LayoutProblem p = Reference();
  const LayoutEvaluator ev(p);
  const LayoutEvaluation e = ev.Evaluate(InitialLayout(p), SamplePoses(p, 400));
  EXPECT_NEAR(e.worst_position, 0.26, 0.01);
  EXPECT_NEAR(RadToDeg(e.worst_heading_rad), 2.9, 0.1);
}

TEST(LayoutObjective, GuaranteedMetricIsTheWorstVertex) {
  const LayoutProblem p = Reference();
  const LayoutEvaluator ev(p);
  const Layout nominal = InitialLayout(p);
  const PoseSample s = At(30, -1, 30);
  const PoseScore score = ev.ScorePose(nominal, s, /*with_guaranteed=*/true);
  double pos = 0, head = 0;
  Eigen::MatrixXd J;
  HandBounds(nominal, s.pose, &pos, &head, &J);
  // Equal sigmas: J^+ is the ordinary pseudo-inverse (J^T J)^-1 J^T.
  const Eigen::MatrixXd J_pinv = (J.transpose() * J).inverse() * J.transpose();
  const double eps = p.transducer.accuracy;
  double best_pos = 0, best_head = 0;
  for (int v = 0; v < 16; ++v) {
    Eigen::Vector4d e;
    for (int i = 0; i < 4; ++i) e[i] = (v >> i & 1) ? eps : -eps;
    const Eigen::Vector3d dp = J_pinv * e;
    best_pos = std::max(best_pos, dp.head<2>().norm());
    best_head = std::max(best_head, std::abs(dp[2]));
  }
  EXPECT_NEAR(score.guaranteed_position, best_pos, 1e-9);
  EXPECT_NEAR(score.guaranteed_heading_rad, best_head, 1e-12);
  // Random errors inside the box never exceed the vertex bound.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-eps, eps);
  for (int k = 0; k < 1000; ++k) {
    Eigen::Vector4d e(u(rng), u(rng), u(rng), u(rng));
    const Eigen::Vector3d dp = J_pinv * e;
    EXPECT_LE(dp.head<2>().norm(), score.guaranteed_position + 1e-12);
    EXPECT_LE(std::abs(dp[2]), score.guaranteed_heading_rad + 1e-12);
  }
}

TEST(LayoutObjective, OneLostIsTheWorstSubset) {
  LayoutProblem p;
  ASSERT_TRUE(
      LoadLayoutProblem(SourcePath("data/layout_problems/ic9254_reference_6t.json"), &p).ok());
  const LayoutEvaluator ev(p);
  const Layout layout = InitialLayout(p);
  const PoseSample s = At(25, 0, 20);
  const PoseScore score = ev.ScorePose(layout, s);
  // By the public subset API of covariance_model.h.
  double pos = PoseCovariance(layout, s.pose).position_bound_2sigma;
  double head = PoseCovariance(layout, s.pose).heading_bound_2sigma_rad;
  for (int i = 0; i < layout.num_transducers(); ++i) {
    std::vector<bool> used(layout.num_transducers(), true);
    used[i] = false;
    const PoseCovarianceResult r = PoseCovariance(layout, s.pose, &used);
    ASSERT_TRUE(r.ok);
    pos = std::max(pos, r.position_bound_2sigma);
    head = std::max(head, r.heading_bound_2sigma_rad);
  }
  EXPECT_NEAR(score.position_bound, pos, 1e-12);
  EXPECT_NEAR(score.heading_bound_rad, head, 1e-12);
  EXPECT_GT(score.position_bound, PoseCovariance(layout, s.pose).position_bound_2sigma);
}

TEST(LayoutObjective, SampleRateErrorAndFaultOptions) {
  LayoutProblem p = Reference();
  p.objective.sample_rate_error = true;
  p.objective.fault_target = 0.5;
  const LayoutEvaluator ev(p);
  const Layout nominal = InitialLayout(p);
  PoseSample s = At(30, 0, 0);
  s.rate = Eigen::Vector3d(0.54, 0, DegToRad(3.23));  // SCENARIO.md limits
  double pos = 0, head = 0;
  HandBounds(nominal, s.pose, &pos, &head);
  const PoseScore score = ev.ScorePose(nominal, s);
  // SCENARIO.md: at full speed and 5 Hz, 0.108 ft and 0.646 deg are added.
  EXPECT_NEAR(score.position_bound, pos + 0.108, 1e-9);
  EXPECT_NEAR(RadToDeg(score.heading_bound_rad), RadToDeg(head) + 0.646, 1e-9);
  // One redundant cable: the redundancy numbers sum to m - 3 = 1, so each is
  // <= 1 and every minimal detectable fault is at least delta0 * sigma.
  EXPECT_GE(score.min_detectable_fault, 4.13 * 0.0208);
}

TEST(LayoutObjective, ConstraintsDetectPillarAndBoom) {
  const LayoutProblem p = Reference();
  const LayoutEvaluator ev(p);
  Layout layout = InitialLayout(p);
  const Pose2 advance_start(10, 0, 0);
  EXPECT_LE(ev.PoseConstraints(layout, advance_start).MaxViolation(), 0.0);
  // An attachment at the front of the body at the crosscut's end (40, -4, 90
  // deg) sits at (40, 30): the cable from A1 (0, -4) enters the pillar at
  // (16.47, 10) and leaves it at the crosscut's rib x = 30, y = 21.5.
  layout.attachments[0].xyz_machine = Eigen::Vector3d(34, 0, 3.5);
  const Pose2 crosscut_end(40, -4, DegToRad(90));
  const ConstraintValues c = ev.PoseConstraints(layout, crosscut_end);
  const double cable_in_pillar =
      (30.0 - (0.0 + 40.0 * 14.0 / 34.0)) / 40.0 * std::sqrt(40.0 * 40.0 + 34.0 * 34.0);
  // T1 = A1-M9 is the one; T3 = A2-M9 from (0, 4) crosses y = 10 at x = 8 too.
  const double t3_in_pillar = (30.0 - 40.0 * 6.0 / 26.0) / 40.0 * std::sqrt(1600.0 + 676.0);
  EXPECT_NEAR(c.free_space, cable_in_pillar + t3_in_pillar, 1e-9);

  // A low anchor behind the machine: its cable to the rear centre runs through
  // the conveyor boom; from the roof it passes above it.
  layout = InitialLayout(p);
  layout.anchors[0].xyz_local = Eigen::Vector3d(0, 0, 1.0);
  layout.attachments[0].xyz_machine = Eigen::Vector3d(0, 0, 3.5);
  EXPECT_GT(ev.PoseConstraints(layout, advance_start).keep_out, 5.0);
  // (A2's cable to the moved M9 must clear it too: both anchors on the roof.)
  layout.anchors[0].xyz_local = Eigen::Vector3d(0, 0, 6.0);
  layout.anchors[1].xyz_local = Eigen::Vector3d(0, 4, 6.0);
  EXPECT_DOUBLE_EQ(ev.PoseConstraints(layout, advance_start).keep_out, 0.0);
  EXPECT_DOUBLE_EQ(ev.PoseConstraints(layout, advance_start).body, 0.0);
}

TEST(LayoutObjective, AngleSideAndSpacingConstraints) {
  LayoutProblem p = Reference();
  const Layout nominal = InitialLayout(p);
  {
    const LayoutEvaluator ev(p);
    // Advance end (50, 0, 0): M9 at (50, 4) sees A1 and A2 8 ft apart at
    // 50 ft: atan(8 / 50) = 9.09 deg, above the 5 deg minimum.
    const ConstraintValues c = ev.PoseConstraints(nominal, Pose2(50, 0, 0));
    EXPECT_NEAR(c.angle_deg, 5.0 - RadToDeg(std::atan(8.0 / 50.0)), 1e-9);
    // Side condition: attachments at x = 50 are 50 ft on the machine side;
    // behind the anchor line (x = -10) they are not.
    EXPECT_NEAR(c.side, 1.0 - 50.0, 1e-9);
    EXPECT_NEAR(ev.PoseConstraints(nominal, Pose2(-10, 0, 0)).side, 1.0 + 10.0, 1e-9);
    // Spacing: A1-A2 8 ft, M9-M10 8 ft, minimum 2 ft.
    EXPECT_NEAR(c.spacing, 2.0 - 8.0, 1e-12);
  }
  p.constraints.min_cable_angle_deg = 10.0;
  p.constraints.min_anchor_spacing = 9.0;
  const LayoutEvaluator ev(p);
  const ConstraintValues c = ev.PoseConstraints(nominal, Pose2(50, 0, 0));
  EXPECT_NEAR(c.angle_deg, 10.0 - RadToDeg(std::atan(8.0 / 50.0)), 1e-9);
  EXPECT_NEAR(c.spacing, 1.0, 1e-12);
  EXPECT_NE(c.Describe().find("angle_deg"), std::string::npos);
}

TEST(LayoutObjective, SideConstraintAgreesWithClosedForm) {
  // The side test here and estimator/closed_form.h SideConditionHolds state the
  // same rule; they must agree on random layouts and poses.
  const LayoutProblem p = Reference();
  const LayoutEvaluator ev(p);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ux(-20, 8), uy(-10, 10), uz(0, 6), bx(0, 34),
      by(-5.5, 5.5), px(-15, 50), py(-10, 10), ph(-3.0, 3.0);
  int disagreements = 0, holds = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Layout layout = InitialLayout(p);
    for (auto& a : layout.anchors) a.xyz_local = Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
    for (auto& m : layout.attachments) m.xyz_machine = Eigen::Vector3d(bx(rng), by(rng), 3.5);
    ClosedFormTopology topo;
    ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
    const Pose2 pose(px(rng), py(rng), ph(rng));
    const bool here = ev.PoseConstraints(layout, pose).side < 0;
    const bool there = SideConditionHolds(layout, topo, pose, p.constraints.side_margin);
    disagreements += here != there;
    holds += there;
  }
  EXPECT_EQ(disagreements, 0);
  EXPECT_GT(holds, 20);  // both outcomes exercised
  EXPECT_LT(holds, 180);
}

}  // namespace
}  // namespace wirepose

namespace wirepose {
namespace {

// Issue 12: the objective over seam attitudes. A level attitude changes
// nothing; without an inclinometer the bound grows by the bias the attitude
// gives the planar fit, checked against an actual least-squares fit of the
// tilted readings (RobustFit, the estimator's solver); with an inclinometer
// the bound is the considered covariance's, between the flat bound and the
// blind one.
TEST(LayoutObjective, SeamAttitudes) {
  LayoutProblem p = Reference();
  p.objective.sample_rate_error = false;
  p.objective.one_transducer_lost = false;
  const Layout nominal = testing_util::NominalLayout();
  const PoseSample s = At(30, 1, 10);
  const double flat = LayoutEvaluator(p).ScorePose(nominal, s).position_bound;
  p.objective.seam_attitudes_deg = {Eigen::Vector2d(0, 0)};
  EXPECT_NEAR(LayoutEvaluator(p).ScorePose(nominal, s).position_bound, flat, 1e-12);
  p.objective.seam_attitudes_deg = {Eigen::Vector2d(0, 5)};
  const double blind = LayoutEvaluator(p).ScorePose(nominal, s).position_bound;
  // The planar fit of exact readings on a 5 deg pitch.
  Eigen::VectorXd r;
  PredictReadings3(nominal, Pose3(s.pose.x, s.pose.y, 0, 0, DegToRad(5), s.pose.heading_rad), &r);
  RobustFit fit(nominal);
  RobustFit::Options o;
  const RobustFit::Result res =
      fit.Solve(r, std::vector<uint8_t>(nominal.num_transducers(), 1), s.pose, o);
  ASSERT_TRUE(res.ok);
  const double bias = std::hypot(res.pose.x - s.pose.x, res.pose.y - s.pose.y);
  EXPECT_GT(bias, 0.1);
  EXPECT_NEAR(blind - flat, bias, 0.1 * bias);  // linearised: within 10 pct
  p.objective.seam_inclinometer_sigma_deg = 0.1;
  p.objective.seam_floor_height_sigma = 0.5;
  const double known = LayoutEvaluator(p).ScorePose(nominal, s).position_bound;
  EXPECT_GE(known, 0.99 * flat);
  EXPECT_LT(known, flat + 0.25 * bias);
}

TEST(LayoutProblem, SeamAttitudesAreReadAndChecked) {
  auto with = [](const std::string& objective) {
    std::ifstream in(SourcePath("data/layout_problems/ic9254_reference.json"));
    std::stringstream ss;
    ss << in.rdbuf();
    nlohmann::json j = nlohmann::json::parse(ss.str());
    j["objective"] = nlohmann::json::parse(objective);
    return j.dump();
  };
  LayoutProblem p;
  ASSERT_TRUE(ParseLayoutProblemJson(with(R"({"seam_attitudes_deg": [[5, 0], [0, -5]],
      "seam_inclinometer_sigma_deg": 0.1, "seam_floor_height_sigma": 0.5})"),
                                     "p.json", SourcePath("data/layout_problems"), &p)
                  .ok());
  ASSERT_EQ(p.objective.seam_attitudes_deg.size(), 2u);
  EXPECT_EQ(p.objective.seam_attitudes_deg[1], Eigen::Vector2d(0, -5));
  EXPECT_EQ(p.objective.seam_inclinometer_sigma_deg, 0.1);
  Status s = ParseLayoutProblemJson(with(R"({"seam_attitudes_deg": [[50, 0]]})"), "p.json",
                                    SourcePath("data/layout_problems"), &p);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("seam_attitudes_deg[0]"), std::string::npos) << s.message();
  s = ParseLayoutProblemJson(with(R"({"seam_attitudes_deg": [[5]]})"), "p.json",
                             SourcePath("data/layout_problems"), &p);
  EXPECT_FALSE(s.ok());
  s = ParseLayoutProblemJson(with(R"({"seam_inclinometer_sigma_deg": -1})"), "p.json",
                             SourcePath("data/layout_problems"), &p);
  EXPECT_FALSE(s.ok());
}

}  // namespace
}  // namespace wirepose
