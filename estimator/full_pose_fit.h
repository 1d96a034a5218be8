// FullPoseFit: the full pose (x, y, z, roll, pitch, heading; pose3.h,
// FORMATS.md "Full pose") from the cable readings alone, with its covariance,
// and the check that the geometry determines it.
//
// Weighted least squares over the six states: with the 3-D cable model
// reading_i = (|q_i - a_i| - zero_length_i) / scale_i, q_i = (x, y, z) + R b_i
// (cable_model.h PredictReadings3, analytic Jacobian J, n x 6), whitened rows
// A_i = J_i / sigma_i and residuals e_i = (reading_i - predicted_i) / sigma_i,
// Levenberg-Marquardt steps (A^T A + mu diag(A^T A)) dx = A^T e until the step
// is below 1e-10 of the state (relative for the position, radians for
// the angles) or chi2 decreases by less than 1e-12 (1 + chi2). At the solution the
// information is I = A^T A over the cables used, the covariance P = I^-1 (the
// Cramer-Rao bound for white Gaussian reading errors) and chi2 = |e|^2 with
// m - 6 degrees of freedom.
//
// Identifiability: the pose is determined when every state's 1-sigma from P
// is within its limit (positions: max_position_sigma, layout units; angles:
// max_angle_sigma_rad). Otherwise `identifiable` is false and `reason` names
// the state beyond its limit and the weak direction: the eigenvector of the
// information's smallest eigenvalue, in states scaled to length (angles times
// the attachments' largest distance from the machine-frame origin), e.g.
// "roll sigma 57 deg > 2.5: weak direction 0.99 roll + 0.12 y" (a roll that
// moves every attachment like a sideways shift, as on a layout with every
// attachment at one height).
//
//   FullPoseFit fit;
//   FitFullPose(layout, readings, used, start, FullPoseFitOptions(), &fit);
//   if (fit.converged && fit.identifiable) Use(fit.pose, fit.covariance);
#ifndef WIREPOSE_ESTIMATOR_FULL_POSE_FIT_H_
#define WIREPOSE_ESTIMATOR_FULL_POSE_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "estimator/layout.h"
#include "estimator/pose3.h"

namespace wirepose {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct FullPoseFitOptions {
  int max_iterations = 30;  // Levenberg-Marquardt iterations
  // Identifiability limits on each state's 1-sigma (see above); infinity
  // checks only that the information has full rank.
  double max_position_sigma = std::numeric_limits<double>::infinity();  // layout units
  double max_angle_sigma_rad = std::numeric_limits<double>::infinity();
};

struct FullPoseFit {
  bool converged = false;     // finite, the steps converged, full rank information
  bool identifiable = false;  // converged and within the limits
  std::string reason;         // why not converged / not identifiable ("" otherwise)
  Pose3 pose;
  Matrix6d covariance = Matrix6d::Zero();   // P = I^-1 (x, y, z, roll, pitch, heading; rad)
  Matrix6d information = Matrix6d::Zero();  // I = A^T A of the cables used
  double chi2 = std::numeric_limits<double>::quiet_NaN();
  int m = 0;  // cables used
  // At `pose`, every cable (used or not): whitened Jacobian rows (n x 6),
  // whitened residuals (NaN without a finite reading) and predicted readings.
  Eigen::MatrixXd A;
  Eigen::VectorXd e;
  Eigen::VectorXd predicted;
  // Scratch of the fit's trial steps (kept so that a fit allocates nothing
  // once the buffers have the layout's size).
  Eigen::MatrixXd trial_A;
  Eigen::VectorXd trial_e, trial_predicted;
};

// Fits the cables with used[i] != 0 (finite readings, layout units) from
// `start`. Needs at least six cables (else not converged, with the reason).
// Allocates only when out's buffers are smaller than the layout.
void FitFullPose(const Layout& layout, const Eigen::VectorXd& readings,
                 const std::vector<uint8_t>& used, const Pose3& start,
                 const FullPoseFitOptions& options, FullPoseFit* out);

// The identifiability test above on an information matrix (e.g. a layout's
// at a true pose, for a design check): true when within the limits, else
// false with *reason (may be null). *covariance (may be null) gets I^-1
// (zero when singular); *full_rank (may be null) whether the information
// has full rank (smallest eigenvalue above 1e-12 times the largest, in the
// scaled states).
bool FullPoseIdentifiable(const Layout& layout, const Matrix6d& information,
                          const FullPoseFitOptions& options, Matrix6d* covariance,
                          std::string* reason, bool* full_rank = nullptr);

// The information A^T A of the cables with used[i] != 0 at `pose` (the
// Cramer-Rao bound's inverse for white reading errors of the layout sigmas).
Matrix6d FullPoseInformation(const Layout& layout, const Pose3& pose,
                             const std::vector<uint8_t>& used);
// The same into *information, with `scratch`'s trial buffers (no allocation
// once they have the layout's size).
struct FullPoseFit;
void FullPoseInformation(const Layout& layout, const Pose3& pose, const std::vector<uint8_t>& used,
                         FullPoseFit* scratch, Matrix6d* information);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_FULL_POSE_FIT_H_
