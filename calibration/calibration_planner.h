// CalibrationPlanner: where to drive the machine so that a geometric
// calibration (geometric_calibration.h) identifies every requested parameter
// to a target standard deviation, and in which order.
//
// Candidate poses form a grid over a region (x, y, heading) and are kept when
// every cable can reach them (reading between 0 and the range) and, given the
// mine's layout problem (layout_opt/layout_problem.h: free space, body,
// keep-out boxes such as the conveyor boom), when the machine's body and
// keep-out boxes stand inside the free space and every cable stays in free
// space, clear of the body and the keep-out boxes (layout_opt's own
// constraint functions, LayoutEvaluator::PoseConstraints). Poses are added
// greedily: while the information is rank-deficient, the pose that most
// raises its smallest (normalised) eigenvalue; then the pose that most lowers
// the worst ratio of predicted standard deviation to target. Predictions use
// the layout's sigmas and survey priors, one reading per transducer per pose,
// independent errors, and for self-calibration the new pose's own unknowns
// eliminated. The plan stops when every target is met or at max_poses (status
// kNotIdentifiable, with the best plan and its predictions).
//
// The chosen poses are then ordered into a path: repeated poses together, the
// distinct ones in the order of the shortest drive (time at the machine's
// speed and yaw-rate limits, nearest neighbour then 2-opt), from the pose
// nearest the anchors or from options.start. The poses can be written as a
// poses CSV and driven in wirepose_simulate (--maneuver=POSES.csv) to check a
// plan before the field.
#ifndef WIREPOSE_CALIBRATION_CALIBRATION_PLANNER_H_
#define WIREPOSE_CALIBRATION_CALIBRATION_PLANNER_H_

#include <optional>
#include <vector>

#include "calibration/geometric_calibration.h"
#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "layout_opt/layout_problem.h"

namespace wirepose {

struct CalibrationPlanOptions {
  // What the calibration will solve for (time_offset is not planned: it needs
  // motion, not poses).
  CalibrationParameterSet solve;
  // True: the poses will be surveyed; false: self-calibration.
  bool surveyed_poses = true;
  // Targets: lengths in layout units, scale unitless.
  double target_length_std_dev = 0.02;
  double target_scale_std_dev = 1e-3;
  // Candidate region (local frame; heading in radians) and grid counts.
  double x_min = 10, x_max = 45, y_min = -6, y_max = 6;
  double heading_min_rad = -0.5236, heading_max_rad = 1.5708;
  int nx = 8, ny = 5, nheading = 7;
  int max_poses = 60;
  // The mine (free space) and the machine (body, keep-out boxes), in the
  // layout's units; not owned. Null: only reachability is checked.
  const LayoutProblem* problem = nullptr;
  // Machine limits for the drive time between poses (SCENARIO.md: 0.54 ft/s,
  // 3.23 deg/s).
  double max_speed_m_per_s = 0.164592;
  double max_yaw_rate_deg_per_s = 3.23;
  // Where the path starts (the machine's pose now); default: the planned pose
  // nearest the anchors' centroid.
  std::optional<Pose2> start;
};

struct CalibrationPlan {
  Status status;
  // In driving order; a pose chosen k times appears k times in a row (take
  // k readings there).
  std::vector<Pose2> poses;
  // Predicted 1-sigma of every solved coordinate at the plan (value = the
  // layout's); names as in GeometricCalibrationResult.
  std::vector<CalibratedParameter> predicted;
  int candidates_considered = 0;  // grid poses
  int candidates_feasible = 0;    // reachable, and clear of the mine's geometry
  double drive_time_s = 0.0;      // along the path, at the machine's limits
};

CalibrationPlan PlanCalibrationPoses(const Layout& layout, const CalibrationPlanOptions& options);

// Drive time between two poses at the limits: max(distance / speed,
// |heading change| / yaw rate), seconds (distance in layout units).
double DriveTimeS(const Pose2& a, const Pose2& b, LengthUnit units, double max_speed_m_per_s,
                  double max_yaw_rate_deg_per_s);

// Whether the machine can stand at `pose` in the problem's mine: body and
// keep-out boxes (plan view) inside the free space, every cable of `layout`
// in free space and clear of the body and keep-out boxes (as the layout tool
// judges them). `why` (optional) gets the first reason it cannot.
bool PoseFitsTheMine(const LayoutProblem& problem, const Layout& layout, const Pose2& pose,
                     std::string* why = nullptr);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_CALIBRATION_PLANNER_H_
