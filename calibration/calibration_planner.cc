#include "calibration/calibration_planner.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "calibration/internal/calibrator.h"
#include "common/text_format.h"
#include "layout_opt/geometry.h"
#include "layout_opt/layout_objective.h"

namespace wirepose {
namespace {

constexpr double kTolerance = 1e-6;

// The plan-view edges of a machine-frame box at `pose`.
double BoxLengthOutside(const Box3& box, const Pose2& pose,
                        const std::vector<Polygon2>& free_space) {
  const Eigen::Vector2d c[4] = {{box.min.x(), box.min.y()},
                                {box.max.x(), box.min.y()},
                                {box.max.x(), box.max.y()},
                                {box.min.x(), box.max.y()}};
  double outside = 0.0;
  for (int k = 0; k < 4; ++k)
    outside += SegmentLengthOutside(pose.TransformToLocal(c[k]),
                                    pose.TransformToLocal(c[(k + 1) % 4]), free_space);
  return outside;
}

bool Fits(const LayoutProblem& problem, const LayoutEvaluator& evaluator, const Layout& layout,
          const Pose2& pose, std::string* why) {
  auto fail = [&](const std::string& reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (BoxLengthOutside(problem.body_machine, pose, problem.free_space) > kTolerance)
    return fail("the machine's body leaves the free space");
  for (size_t k = 0; k < problem.keep_out_machine.size(); ++k)
    if (BoxLengthOutside(problem.keep_out_machine[k], pose, problem.free_space) > kTolerance)
      return fail("the machine's " +
                  (k < problem.keep_out_names.size() ? problem.keep_out_names[k]
                                                     : std::string("keep-out box")) +
                  " leaves the free space");
  const ConstraintValues c = evaluator.PoseConstraints(layout, pose);
  if (c.free_space > kTolerance) return fail("a cable crosses a pillar");
  if (c.body > kTolerance) return fail("a cable runs through the machine's body");
  if (c.keep_out > kTolerance) return fail("a cable runs through a keep-out box");
  return true;
}

// Open path through `nodes` from node `start`: nearest neighbour, then 2-opt
// (segment reversals) while the total time drops.
std::vector<int> ShortestPath(const Eigen::MatrixXd& time, int start) {
  const int n = static_cast<int>(time.rows());
  std::vector<int> path = {start};
  std::vector<bool> visited(n, false);
  visited[start] = true;
  for (int step = 1; step < n; ++step) {
    int best = -1;
    for (int j = 0; j < n; ++j)
      if (!visited[j] && (best < 0 || time(path.back(), j) < time(path.back(), best))) best = j;
    visited[best] = true;
    path.push_back(best);
  }
  auto length = [&](const std::vector<int>& p) {
    double t = 0;
    for (size_t k = 1; k < p.size(); ++k) t += time(p[k - 1], p[k]);
    return t;
  };
  double current = length(path);
  for (int round = 0; round < 100; ++round) {
    bool improved = false;
    for (int i = 1; i + 1 < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        std::vector<int> trial = path;
        std::reverse(trial.begin() + i, trial.begin() + j + 1);
        const double t = length(trial);
        if (t < current - 1e-9) {
          path = trial;
          current = t;
          improved = true;
        }
      }
    if (!improved) break;
  }
  return path;
}

}  // namespace

double DriveTimeS(const Pose2& a, const Pose2& b, LengthUnit units, double max_speed_m_per_s,
                  double max_yaw_rate_deg_per_s) {
  const double distance_m = (a.Translation() - b.Translation()).norm() * MetersPerUnit(units);
  const double turn_deg = std::fabs(RadToDeg(WrapAngle(b.heading_rad - a.heading_rad)));
  return std::max(distance_m / max_speed_m_per_s, turn_deg / max_yaw_rate_deg_per_s);
}

bool PoseFitsTheMine(const LayoutProblem& problem, const Layout& layout, const Pose2& pose,
                     std::string* why) {
  const LayoutEvaluator evaluator(problem);
  return Fits(problem, evaluator, layout, pose, why);
}

CalibrationPlan PlanCalibrationPoses(const Layout& layout, const CalibrationPlanOptions& po) {
  CalibrationPlan plan;
  plan.status = ValidateLayout(layout, "layout");
  if (!plan.status.ok()) return plan;
  if (po.solve.time_offset) {
    plan.status = InvalidArgument(
        "the planner does not plan time_offset (it needs motion, not poses); drop it");
    return plan;
  }
  if (po.max_poses < 1) {
    plan.status = InvalidArgument("planner: max_poses must be >= 1");
    return plan;
  }
  if (po.nx < 1 || po.ny < 1 || po.nheading < 1 || !(po.x_max >= po.x_min) ||
      !(po.y_max >= po.y_min) || !(po.heading_max_rad >= po.heading_min_rad) ||
      !(po.target_length_std_dev > 0) || !(po.target_scale_std_dev > 0) ||
      !(po.max_speed_m_per_s > 0) || !(po.max_yaw_rate_deg_per_s > 0)) {
    plan.status = InvalidArgument("planner: empty region, grid, target or machine limits");
    return plan;
  }
  if (po.problem != nullptr && po.problem->units != layout.units) {
    plan.status = InvalidArgument(std::string("planner: the layout problem is in ") +
                                  LengthUnitName(po.problem->units) + ", the layout in " +
                                  LengthUnitName(layout.units));
    return plan;
  }
  // The calibrator's set-up needs a log: one row of zeros (never solved).
  ReadingsLog log;
  log.source = "plan";
  log.t = {0.0};
  log.readings = {Eigen::VectorXd::Zero(layout.num_transducers())};
  TruthLog truth;
  truth.t = {0.0};
  truth.poses = {Pose2()};
  GeometricCalibrationOptions go;
  go.solve = po.solve;
  internal::Calibrator calibrator(layout, log, po.surveyed_poses ? &truth : nullptr, go);
  Status s = calibrator.Setup();
  if (!s.ok()) {
    plan.status = s;
    return plan;
  }
  const int C = calibrator.num_calib_columns();
  if (C == 0) {
    plan.status = InvalidArgument("planner: nothing to solve for after fixing the gauge");
    return plan;
  }
  std::unique_ptr<LayoutEvaluator> evaluator;
  if (po.problem != nullptr) evaluator = std::make_unique<LayoutEvaluator>(*po.problem);
  auto lerp = [](double a, double b, int i, int n) {
    return n == 1 ? 0.5 * (a + b) : a + (b - a) * i / (n - 1);
  };
  std::vector<Pose2> candidates;
  std::vector<Eigen::MatrixXd> infos;
  std::string last_why;
  for (int i = 0; i < po.nx; ++i)
    for (int j = 0; j < po.ny; ++j)
      for (int h = 0; h < po.nheading; ++h) {
        const Pose2 p(lerp(po.x_min, po.x_max, i, po.nx), lerp(po.y_min, po.y_max, j, po.ny),
                      lerp(po.heading_min_rad, po.heading_max_rad, h, po.nheading));
        ++plan.candidates_considered;
        if (!calibrator.Reachable(p)) continue;
        if (evaluator && !Fits(*po.problem, *evaluator, layout, p, &last_why)) continue;
        candidates.push_back(p);
        infos.push_back(calibrator.CandidateInformation(p));
      }
  plan.candidates_feasible = static_cast<int>(candidates.size());
  if (candidates.empty()) {
    plan.status =
        InvalidArgument("planner: no pose of the region is reachable by every cable" +
                        (po.problem != nullptr ? " and clear of the mine (last: " + last_why + ")"
                                               : std::string()));
    return plan;
  }
  // Targets per column.
  Eigen::VectorXd target(C);
  for (const internal::ParamBlock& b : calibrator.blocks()) {
    if (!b.used) continue;
    for (int c = 0; c < b.tangent(); ++c)
      target[b.first_column + c] = b.kind == LayoutParameter::Kind::kScale
                                       ? po.target_scale_std_dev
                                       : po.target_length_std_dev;
  }
  const Eigen::MatrixXd prior = calibrator.PriorInformation();
  Eigen::VectorXd total = prior.diagonal();
  for (const Eigen::MatrixXd& h : infos) total += h.diagonal();
  Eigen::VectorXd d(C);
  for (int i = 0; i < C; ++i) d[i] = total[i] > 0 ? 1.0 / std::sqrt(total[i]) : 1.0;
  std::vector<int> dead;
  for (int i = 0; i < C; ++i)
    if (!(total[i] > 0)) dead.push_back(i);
  if (!dead.empty()) {
    std::string names;
    for (int c : dead) names += (names.empty() ? "" : ", ") + calibrator.ColumnName(c);
    plan.status =
        Status(StatusCode::kNotIdentifiable, "no pose of the region informs " + names +
                                                 " (planar readings do not depend on them here)");
    return plan;
  }
  Eigen::MatrixXd S = prior;
  Eigen::VectorXd sd;
  double worst = std::numeric_limits<double>::infinity();
  std::vector<int> chosen;
  for (int round = 0; round < po.max_poses; ++round) {
    int best = -1;
    bool best_full = false;
    double best_value = 0;
    for (size_t k = 0; k < candidates.size(); ++k) {
      Eigen::VectorXd sdk;
      double min_eig;
      calibrator.Predict(S + infos[k], d, &sdk, &min_eig);
      const bool full = sdk.allFinite();
      const double value = full ? (sdk.array() / target.array()).maxCoeff() : -min_eig;
      if (best < 0 || (full && !best_full) || (full == best_full && value < best_value)) {
        best = static_cast<int>(k);
        best_full = full;
        best_value = value;
      }
    }
    S += infos[best];
    chosen.push_back(best);
    if (best_full) {
      worst = best_value;
      if (worst <= 1.0) break;
    }
  }
  double min_eig;
  calibrator.Predict(S, d, &sd, &min_eig);
  for (const internal::ParamBlock& b : calibrator.blocks()) {
    if (!b.used) continue;
    for (int c = 0; c < b.tangent(); ++c) {
      CalibratedParameter p;
      p.name = calibrator.ColumnName(b.first_column + c);
      int axis = 0;
      for (int i = 0; i < b.basis.rows(); ++i)
        if (b.basis(i, c) != 0.0) axis = i;
      p.initial = p.value = b.value[axis];
      p.std_dev = sd[b.first_column + c];
      p.prior_sigma = b.prior_sigma[axis];
      plan.predicted.push_back(p);
    }
  }

  // The path: distinct poses in the order of the shortest drive, repeats
  // together.
  std::vector<int> distinct;
  std::vector<int> repeats;
  for (int k : chosen) {
    auto it = std::find(distinct.begin(), distinct.end(), k);
    if (it == distinct.end()) {
      distinct.push_back(k);
      repeats.push_back(1);
    } else {
      ++repeats[it - distinct.begin()];
    }
  }
  const int n = static_cast<int>(distinct.size());
  std::vector<Pose2> nodes;
  for (int k : distinct) nodes.push_back(candidates[k]);
  int start_node = 0;
  if (po.start) {
    nodes.push_back(*po.start);
    start_node = n;
  } else {
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (const Anchor& a : layout.anchors) centroid += a.xyz_local.head<2>();
    centroid /= static_cast<double>(layout.anchors.size());
    for (int k = 1; k < n; ++k)
      if ((nodes[k].Translation() - centroid).norm() <
          (nodes[start_node].Translation() - centroid).norm())
        start_node = k;
  }
  const int m = static_cast<int>(nodes.size());
  Eigen::MatrixXd time(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      time(i, j) = DriveTimeS(nodes[i], nodes[j], layout.units, po.max_speed_m_per_s,
                              po.max_yaw_rate_deg_per_s);
  const std::vector<int> order = ShortestPath(time, start_node);
  for (size_t k = 0; k < order.size(); ++k) {
    if (k > 0) plan.drive_time_s += time(order[k - 1], order[k]);
    if (order[k] >= n) continue;  // the start pose is not a plan pose
    for (int r = 0; r < repeats[order[k]]; ++r) plan.poses.push_back(nodes[order[k]]);
  }

  if (!(worst <= 1.0)) {
    plan.status = Status(
        StatusCode::kNotIdentifiable,
        std::to_string(plan.poses.size()) + " poses do not reach the targets" +
            (sd.allFinite()
                 ? " (worst predicted std dev " + Significant(worst, 3) + " x its target)"
                 : std::string(" (still rank-deficient)")) +
            "; widen the region, raise max_poses or add survey priors" +
            (po.problem != nullptr
                 ? " (" + std::to_string(plan.candidates_feasible) + " of " +
                       std::to_string(plan.candidates_considered) + " grid poses fit the mine)"
                 : std::string()));
  }
  return plan;
}

}  // namespace wirepose
