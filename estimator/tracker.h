// Tracker: a constant-velocity Kalman filter on the planar pose.
//
// State (x, y, heading_rad, vx, vy, omega) in the local frame, with
// white-acceleration process noise (the discrete model of Bar-Shalom, Li and
// Kirubarajan, "Estimation with applications to tracking", sec. 6.3.2: per axis
// Q = sigma_a^2 [dt^4/4, dt^3/2; dt^3/2, dt^2]). It fuses the snapshot poses
// the cable fit gives (with their covariances) and predicts the pose at the
// next sample time: the estimator's initial value, and the prior that lets it
// isolate a faulty cable when a snapshot cannot. A gap longer than max_gap_s
// ends the track: the next update starts a new one. The velocity starts with
// the machine's speed limits as its 1-sigma.
#ifndef WIREPOSE_ESTIMATOR_TRACKER_H_
#define WIREPOSE_ESTIMATOR_TRACKER_H_

#include <Eigen/Core>

#include "estimator/pose2.h"

namespace wirepose {

struct TrackerOptions {
  double accel_sigma = 0.164;               // linear acceleration 1-sigma (layout units / s^2)
  double angular_accel_sigma_rad = 0.0175;  // angular acceleration 1-sigma (rad / s^2)
  double max_speed = 0.54;                  // initial velocity 1-sigma (layout units / s)
  double max_yaw_rate_rad = 0.0564;         // initial yaw-rate 1-sigma (rad / s)
  double max_gap_s = 1.0;                   // a longer gap ends the track
};

class ConstantVelocityTracker {
 public:
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;

  explicit ConstantVelocityTracker(const TrackerOptions& options = {});

  void Reset();
  // True when a track exists and `t` is within max_gap_s of its last update.
  bool Tracking(double t) const;
  // Updates since the track (re)started (1 after the first).
  int num_updates() const { return num_updates_; }
  double last_time() const { return last_t_; }

  // The pose and its covariance predicted at t (false when not Tracking(t)).
  bool Predict(double t, Pose2* pose, Eigen::Matrix3d* covariance) const;
  // The same beyond max_gap_s (the track coasted on its model, its covariance
  // growing with the process noise): false only without a track or for t
  // before its last update.
  bool Extrapolate(double t, Pose2* pose, Eigen::Matrix3d* covariance) const;
  // Fuses a measured pose with covariance R at t; starts a new track when not
  // Tracking(t). Returns true when it (re)started.
  bool Update(double t, const Pose2& pose, const Eigen::Matrix3d& R);
  // Starts a new track at this pose.
  void Restart(double t, const Pose2& pose, const Eigen::Matrix3d& R);
  // Advances the track to t on its model alone (no measurement; its
  // covariance grows with the process noise): the track goes on through
  // samples that may not correct it. False without a track or for t before
  // its last update.
  bool Coast(double t);

  const Vector6d& state() const { return x_; }
  const Matrix6d& covariance() const { return P_; }

 private:
  void PredictState(double dt, Vector6d* x, Matrix6d* P) const;

  TrackerOptions options_;
  bool initialized_ = false;
  int num_updates_ = 0;
  double last_t_ = 0.0;
  Vector6d x_ = Vector6d::Zero();
  Matrix6d P_ = Matrix6d::Identity();
};

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_TRACKER_H_
