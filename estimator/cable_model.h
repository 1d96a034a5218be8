// Cable model: the distance from an anchor (local frame) to an attachment
// (machine frame) for a planar machine pose, and its Jacobian.
//
// With the attachment at p = (x, y) + R(heading) * b_xy and height b_z (eq. 1),
// the cable runs in 3-D from the anchor a:
//   d = |(p - a_xy, b_z - a_z)|,
// so a height difference only shortens the horizontal part. A transducer reads
//   reading = (d - zero_length) / scale     (FORMATS.md; scale is 1 by default).
// The templated CableDistance serves Ceres automatic differentiation (e.g. for
// calibration, where anchors and attachments are unknowns); the double version
// carries the analytic Jacobian J_distance_pose = [dd/dx, dd/dy, dd/dheading].
#ifndef WIREPOSE_ESTIMATOR_CABLE_MODEL_H_
#define WIREPOSE_ESTIMATOR_CABLE_MODEL_H_

#include <Eigen/Core>
#include <cmath>

#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"

namespace wirepose {

// pose = {x, y, heading_rad}; anchor_local, attachment_machine = {x, y, z}.
template <typename T>
T CableDistance(const T* pose, const T* anchor_local, const T* attachment_machine) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T c = cos(pose[2]), s = sin(pose[2]);
  const T dx = pose[0] + c * attachment_machine[0] - s * attachment_machine[1] - anchor_local[0];
  const T dy = pose[1] + s * attachment_machine[0] + c * attachment_machine[1] - anchor_local[1];
  const T dz = attachment_machine[2] - anchor_local[2];
  return sqrt(dx * dx + dy * dy + dz * dz);
}

// --- Bearing bias (layout.h, Attachment::bearing_bias) ---
// What a cable reads on top of its distance for the direction of its anchor:
//   B = c2 cos(2 psi) + s2 sin(2 psi),  psi = atan2(v) - heading,
// v the horizontal vector from the attachment (local position) to the anchor.
// It is part of the modelled distance wherever a layout's transducers are
// predicted (PredictDistances, the estimator's fit, the calibration); the
// closed form (an initial pose and the branch checks) leaves it out. 0 at
// v = 0.
template <typename T>
T BearingBias(const T* pose, const T* anchor_local, const T* attachment_machine, const T* bias) {
  using std::cos;
  using std::sin;
  const T c = cos(pose[2]), s = sin(pose[2]);
  const T vx = anchor_local[0] - (pose[0] + c * attachment_machine[0] - s * attachment_machine[1]);
  const T vy = anchor_local[1] - (pose[1] + s * attachment_machine[0] + c * attachment_machine[1]);
  // v in the machine frame: m = R(heading)^T v.
  const T mx = c * vx + s * vy, my = c * vy - s * vx;
  const T r2 = mx * mx + my * my;
  if (!(r2 > T(0))) return T(0);
  return (bias[0] * (mx * mx - my * my) + bias[1] * (T(2) * mx * my)) / r2;
}

// The same for a cable whose horizontal attachment-to-anchor vector is
// (vx, vy), at heading cos c, sin s, with dq = (dqx, dqy) the derivative of
// the attachment's local position along the heading. Returns B; J (3 values,
// may be null) gets dB/d(x, y, heading) added, H (6 values, may be null,
// needs J) the second derivatives xx, xy, xh, yy, yh, hh added.
double AddBearingBias(const Eigen::Vector2d& bias, double vx, double vy, double c, double s,
                      double dqx, double dqy, double* J, double* H = nullptr);

// Distance and (optionally) its analytic Jacobian with respect to
// (x, y, heading_rad). At d == 0 the Jacobian is set to zero. The bare
// geometry: no bearing bias (PredictDistances adds it).
double CableDistance(const Eigen::Vector3d& anchor_local, const Eigen::Vector3d& attachment_machine,
                     const Pose2& local_T_machine, Eigen::RowVector3d* J_distance_pose = nullptr);

// Transducer `transducer`'s modelled distance: CableDistance plus its
// attachment's bearing bias, and (optionally) the Jacobian of both.
double CableDistance(const Layout& layout, int transducer, const Pose2& local_T_machine,
                     Eigen::RowVector3d* J_distance_pose = nullptr);

// Local-frame position of an attachment (x, y; z is the attachment's height).
Eigen::Vector3d AttachmentInLocal(const Eigen::Vector3d& attachment_machine,
                                  const Pose2& local_T_machine);

// Distances for every transducer of the layout, each with its attachment's
// bearing bias; J (num_transducers x 3) when not null. Both outputs are
// resized as needed.
void PredictDistances(const Layout& layout, const Pose2& local_T_machine,
                      Eigen::VectorXd* distances, Eigen::MatrixXd* J = nullptr);

// Readings (layout units) every transducer would show at this pose:
//   reading_i = (d_i - zero_length_i) / scale_i; J is d reading / d pose.
void PredictReadings(const Layout& layout, const Pose2& local_T_machine, Eigen::VectorXd* readings,
                     Eigen::MatrixXd* J = nullptr);

// --- Full pose (pose3.h) ---
// Distance from an anchor to an attachment at the full pose, and (optionally)
// its analytic Jacobian with respect to (x, y, z, roll, pitch, heading):
// d = |q - a|, q = (x, y, z) + R b, dd/dpose = u^T dq/dpose with u = (q - a) / d,
// dq/dangle = dR/dangle b. At d == 0 the Jacobian is zero.
double CableDistance3(const Eigen::Vector3d& anchor_local,
                      const Eigen::Vector3d& attachment_machine, const Pose3& local_T_machine,
                      Eigen::Matrix<double, 1, 6>* J_distance_pose = nullptr);
// Distances and readings for every transducer at the full pose; J is
// num_transducers x 6 in Pose3's order; the bearing bias is taken at the
// tilted attachment's horizontal position and the heading. A planar Pose3
// gives the planar functions' distances bit for bit (the tilted attachment of pose3.h is b
// itself and z adds an exact 0), and their Jacobian in columns x, y, heading.
void PredictDistances3(const Layout& layout, const Pose3& local_T_machine,
                       Eigen::VectorXd* distances, Eigen::MatrixXd* J = nullptr);
void PredictReadings3(const Layout& layout, const Pose3& local_T_machine, Eigen::VectorXd* readings,
                      Eigen::MatrixXd* J = nullptr);

// distance = zero_length + scale * reading.
inline double ReadingToDistance(const Transducer& t, double reading) {
  return t.zero_length + t.scale * reading;
}

// Horizontal projection of a cable of 3-D length d with height difference dz:
// sqrt(d^2 - dz^2); returns NaN when |dz| > d (no such cable).
inline double HorizontalLength(double d, double dz) {
  const double h2 = d * d - dz * dz;
  if (h2 < 0) return std::nan("");
  return std::sqrt(h2);
}

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_CABLE_MODEL_H_
