// Pose2: the planar pose of the machine frame in the local (ground) frame.
//
// IC 9254 eqs. 1-2: a point p_machine on the machine sits in the local frame at
//   p_local = (x, y) + R(heading) * p_machine,
// with R the counter-clockwise rotation by the heading. Heading is kept in
// radians inside the libraries; files carry degrees (FORMATS.md).
#ifndef WIREPOSE_ESTIMATOR_POSE2_H_
#define WIREPOSE_ESTIMATOR_POSE2_H_

#include <cmath>

#include <Eigen/Core>

namespace wirepose {

constexpr double kPi = 3.14159265358979323846;
inline double DegToRad(double deg) { return deg * (kPi / 180.0); }
inline double RadToDeg(double rad) { return rad * (180.0 / kPi); }
// Wraps an angle to [-pi, pi).
inline double WrapAngle(double rad) {
  double a = std::fmod(rad + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double heading_rad = 0.0;

  Pose2() = default;
  Pose2(double x_in, double y_in, double heading_rad_in)
      : x(x_in), y(y_in), heading_rad(heading_rad_in) {}
  static Pose2 FromVector(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }
  Eigen::Vector3d ToVector() const { return {x, y, heading_rad}; }
  Eigen::Vector2d Translation() const { return {x, y}; }

  // Rotation local_R_machine of eq. 2.
  Eigen::Matrix2d Rotation() const {
    const double c = std::cos(heading_rad), s = std::sin(heading_rad);
    Eigen::Matrix2d r;
    r << c, -s, s, c;
    return r;
  }
  // Eq. 1: a machine-frame point expressed in the local frame.
  Eigen::Vector2d TransformToLocal(const Eigen::Vector2d& p_machine) const {
    return Translation() + Rotation() * p_machine;
  }
};

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_POSE2_H_
