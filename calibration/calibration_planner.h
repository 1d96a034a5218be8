// CalibrationPlanner: where to drive the machine so that a geometric
// calibration (geometric_calibration.h) identifies every requested parameter
// to a target standard deviation.
//
// Candidate poses form a grid over a region (x, y, heading) and are kept when
// every cable can reach them (reading between 0 and the range). Poses are
// added greedily: while the information is rank-deficient, the pose that most
// raises its smallest (normalised) eigenvalue; then the pose that most lowers
// the worst ratio of predicted standard deviation to target. Predictions use
// the layout's sigmas, one reading per transducer per pose, independent
// errors, and for self-calibration the new pose's own unknowns eliminated.
// The plan stops when every target is met or at max_poses (status
// kNotIdentifiable, with the best plan and its predictions).
//
// Implemented in geometric_calibration.cc, beside the calibration's Jacobians.
// The poses can be written as a poses CSV and driven in wirepose_simulate
// (--maneuver=POSES.csv) to check a plan before the field.
#ifndef WIREPOSE_CALIBRATION_CALIBRATION_PLANNER_H_
#define WIREPOSE_CALIBRATION_CALIBRATION_PLANNER_H_

#include <vector>

#include "calibration/geometric_calibration.h"
#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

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
};

struct CalibrationPlan {
  Status status;
  std::vector<Pose2> poses;  // in the order chosen
  // Predicted 1-sigma of every solved coordinate at the plan (value = the
  // layout's); names as in GeometricCalibrationResult.
  std::vector<CalibratedParameter> predicted;
};

CalibrationPlan PlanCalibrationPoses(const Layout& layout, const CalibrationPlanOptions& options);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_CALIBRATION_PLANNER_H_
