// Covariance model: how well a set of cables pins down a pose.
//
// Linearising the readings about a pose, with J = d reading / d pose
// (cable_model.h) and independent Gaussian length errors of standard deviation
// sigma_i, the weighted least-squares estimate has information
//   I = J^T W J,  W = diag(1 / sigma_i^2),
// and covariance P = I^-1 (the Cramer-Rao bound, reached by the fit). The
// estimator reports P for the transducers it used; the layout design tool
// minimises its worst case over a maneuver; the error analysis compares it with
// Monte Carlo. One piece of code serves all three.
#ifndef WIREPOSE_ESTIMATOR_COVARIANCE_MODEL_H_
#define WIREPOSE_ESTIMATOR_COVARIANCE_MODEL_H_

#include <vector>

#include <Eigen/Core>

#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

struct PoseCovarianceResult {
  bool ok = false;                 // false when I is singular (rank < 3)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();   // (x, y, heading_rad)
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  double condition_number = 0.0;   // of I (inf when singular)
  // 2 * sqrt(largest eigenvalue of the 2x2 position block) (layout units), and
  // 2 * sigma_heading (radians): the layout design tool's bounds.
  double position_bound_2sigma = 0.0;
  double heading_bound_2sigma_rad = 0.0;
};

// `used` (optional, one flag per transducer) selects the cables; sigma comes
// from the layout, scaled by `sigma_scale`.
PoseCovarianceResult PoseCovariance(const Layout& layout, const Pose2& pose,
                                    const std::vector<bool>* used = nullptr,
                                    double sigma_scale = 1.0);

// The same from a Jacobian (rows: readings) and per-row sigmas.
PoseCovarianceResult PoseCovarianceFromJacobian(const Eigen::MatrixXd& J,
                                                const Eigen::VectorXd& sigma);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_COVARIANCE_MODEL_H_
