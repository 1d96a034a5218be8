// Pose3: the full pose of the machine frame on a seam that is not flat
// (FORMATS.md, "Full pose"): origin at (x, y, z) in the local frame, attitude
//   R = Rz(heading) * Ry(pitch) * Rx(roll)   (right-handed, radians inside),
// so an attachment b (machine frame) sits at (x, y, z) + R b. Positive pitch
// lowers the machine's +x end, positive roll its -y (right) side. Planar is
// z = roll = pitch = 0: then R b = (R2(heading) b_xy, b_z), IC 9254's eq. 1.
//
// Because R = Rz(heading) * T with T = Ry(pitch) Rx(roll), the full model is
// the planar one applied to the tilted attachment b' = T b at height z + b'_z:
//   (x, y, z) + R b = ((x, y) + R2(heading) b'_xy, z + b'_z).
// The estimator uses this to run its planar fit on a seam whose attitude an
// inclinometer measures (TiltAttachment).
#ifndef WIREPOSE_ESTIMATOR_POSE3_H_
#define WIREPOSE_ESTIMATOR_POSE3_H_

#include <Eigen/Core>
#include <cmath>

#include "estimator/pose2.h"

namespace wirepose {

// Ry(pitch) * Rx(roll): the attitude without the heading.
inline Eigen::Matrix3d TiltRotation(double roll_rad, double pitch_rad) {
  const double cr = std::cos(roll_rad), sr = std::sin(roll_rad);
  const double cp = std::cos(pitch_rad), sp = std::sin(pitch_rad);
  Eigen::Matrix3d ry, rx;
  ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  return ry * rx;
}

// b' = Ry(pitch) Rx(roll) b, exactly b when both angles are 0.
inline Eigen::Vector3d TiltAttachment(const Eigen::Vector3d& b, double roll_rad, double pitch_rad) {
  if (roll_rad == 0.0 && pitch_rad == 0.0) return b;
  return TiltRotation(roll_rad, pitch_rad) * b;
}

struct Pose3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double heading_rad = 0.0;

  Pose3() = default;
  Pose3(double x_in, double y_in, double z_in, double roll_in, double pitch_in, double heading_in)
      : x(x_in),
        y(y_in),
        z(z_in),
        roll_rad(roll_in),
        pitch_rad(pitch_in),
        heading_rad(heading_in) {}
  explicit Pose3(const Pose2& p) : x(p.x), y(p.y), heading_rad(p.heading_rad) {}

  Pose2 Planar() const { return {x, y, heading_rad}; }
  bool IsPlanar() const { return z == 0.0 && roll_rad == 0.0 && pitch_rad == 0.0; }

  // Order of the vector and of every 6 x 6 covariance: x, y, z, roll, pitch,
  // heading (the MQTT message's, as ROS PoseWithCovariance).
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  static Pose3 FromVector(const Vector6d& v) { return {v[0], v[1], v[2], v[3], v[4], v[5]}; }
  Vector6d ToVector() const {
    Vector6d v;
    v << x, y, z, roll_rad, pitch_rad, heading_rad;
    return v;
  }

  Eigen::Matrix3d Rotation() const {
    const double c = std::cos(heading_rad), s = std::sin(heading_rad);
    Eigen::Matrix3d rz;
    rz << c, -s, 0, s, c, 0, 0, 0, 1;
    return rz * TiltRotation(roll_rad, pitch_rad);
  }
  Eigen::Vector3d TransformToLocal(const Eigen::Vector3d& b) const {
    return Eigen::Vector3d(x, y, z) + Rotation() * b;
  }
};

// Indices into Pose3::Vector6d.
enum Pose3Index {
  kPoseX = 0,
  kPoseY = 1,
  kPoseZ = 2,
  kPoseRoll = 3,
  kPosePitch = 4,
  kPoseHeading = 5
};

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_POSE3_H_
