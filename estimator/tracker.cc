#include "estimator/tracker.h"

#include <Eigen/Dense>

namespace wirepose {

ConstantVelocityTracker::ConstantVelocityTracker(const TrackerOptions& options)
    : options_(options) {}

void ConstantVelocityTracker::Reset() {
  initialized_ = false;
  num_updates_ = 0;
}

bool ConstantVelocityTracker::Tracking(double t) const {
  return initialized_ && t >= last_t_ && t - last_t_ <= options_.max_gap_s;
}

void ConstantVelocityTracker::PredictState(double dt, Vector6d* x, Matrix6d* P) const {
  Matrix6d F = Matrix6d::Identity();
  for (int k = 0; k < 3; ++k) F(k, k + 3) = dt;
  *x = F * x_;
  Matrix6d Q = Matrix6d::Zero();
  const double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt;
  for (int k = 0; k < 3; ++k) {
    const double s = k < 2 ? options_.accel_sigma : options_.angular_accel_sigma_rad;
    const double q = s * s;
    Q(k, k) = q * dt4 / 4.0;
    Q(k, k + 3) = Q(k + 3, k) = q * dt3 / 2.0;
    Q(k + 3, k + 3) = q * dt2;
  }
  *P = F * P_ * F.transpose() + Q;
}

bool ConstantVelocityTracker::Predict(double t, Pose2* pose, Eigen::Matrix3d* covariance) const {
  if (!Tracking(t)) return false;
  return Extrapolate(t, pose, covariance);
}

bool ConstantVelocityTracker::Extrapolate(double t, Pose2* pose,
                                          Eigen::Matrix3d* covariance) const {
  if (!initialized_ || !(t >= last_t_)) return false;
  Vector6d x;
  Matrix6d P;
  PredictState(t - last_t_, &x, &P);
  *pose = Pose2(x[0], x[1], WrapAngle(x[2]));
  *covariance = P.topLeftCorner<3, 3>();
  return true;
}

bool ConstantVelocityTracker::Coast(double t) {
  if (!initialized_ || !(t >= last_t_)) return false;
  Vector6d x;
  Matrix6d P;
  PredictState(t - last_t_, &x, &P);
  x_ = x;
  P_ = P;
  last_t_ = t;
  return true;
}

void ConstantVelocityTracker::Restart(double t, const Pose2& pose, const Eigen::Matrix3d& R) {
  x_.setZero();
  x_.head<3>() = pose.ToVector();
  P_.setZero();
  P_.topLeftCorner<3, 3>() = R;
  P_(3, 3) = P_(4, 4) = options_.max_speed * options_.max_speed;
  P_(5, 5) = options_.max_yaw_rate_rad * options_.max_yaw_rate_rad;
  last_t_ = t;
  initialized_ = true;
  num_updates_ = 1;
}

bool ConstantVelocityTracker::Update(double t, const Pose2& pose, const Eigen::Matrix3d& R) {
  if (!Tracking(t)) {
    Restart(t, pose, R);
    return true;
  }
  Vector6d x;
  Matrix6d P;
  PredictState(t - last_t_, &x, &P);
  // Keep the state's heading continuous; the innovation is wrapped.
  Eigen::Vector3d nu(pose.x - x[0], pose.y - x[1], WrapAngle(pose.heading_rad - x[2]));
  const Eigen::Matrix3d S = P.topLeftCorner<3, 3>() + R;
  const Eigen::Matrix<double, 6, 3> PHt = P.leftCols<3>();
  const Eigen::Matrix<double, 6, 3> K = PHt * S.inverse();
  x_ = x + K * nu;
  // Joseph form keeps P symmetric and positive.
  Matrix6d IKH = Matrix6d::Identity();
  IKH.leftCols<3>() -= K;
  P_ = IKH * P * IKH.transpose() + K * R * K.transpose();
  last_t_ = t;
  ++num_updates_;
  return false;
}

}  // namespace wirepose
