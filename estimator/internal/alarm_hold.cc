#include "estimator/internal/alarm_hold.h"

#include <Eigen/Dense>

#include "estimator/internal/message.h"

namespace wirepose {
namespace internal {

AlarmHold::AlarmHold(const PoseEstimatorOptions& options, const Thresholds& thresholds)
    : options_(options), thresholds_(thresholds) {}

void AlarmHold::Reset() {
  holding_ = false;
  count_ = 0;
  track_.Reset();
}

PoseStatus AlarmHold::Apply(const HoldInput& in, const ConstantVelocityTracker& tracker,
                            std::string* message, bool* held) {
  *held = false;
  PoseStatus status = in.status;
  if (in.unresolved || in.branch_ambiguous) {
    if (!holding_) {
      branch_only_ = in.branch_ambiguous;
      track_ = tracker;  // the track as it was before the alarm
    }
    branch_only_ = branch_only_ && in.branch_ambiguous;
    holding_ = true;
    count_ = 0;
    return status;
  }
  if (!holding_) return status;
  if (in.resolved) {
    holding_ = false;
    return status;
  }
  if (status != PoseStatus::kOk && status != PoseStatus::kExcluded) {
    count_ = 0;
    return status;
  }
  bool track_agrees = true;
  Pose2 coasted;
  Eigen::Matrix3d coasted_cov;
  if (track_.Extrapolate(in.t_m, &coasted, &coasted_cov)) {
    const Eigen::Vector3d nu(in.pose.x - coasted.x, in.pose.y - coasted.y,
                             WrapAngle(in.pose.heading_rad - coasted.heading_rad));
    const Eigen::Matrix3d S = coasted_cov + in.covariance + in.jitter;
    track_agrees = nu.dot(S.ldlt().solve(nu)) <= thresholds_.Chi2(3);
  }
  if (track_agrees && ((in.num_used >= 4 && in.undetected_error_sigmas <=
                                                options_.alarm_release_max_undetected_sigmas) ||
                       (in.num_used == 3 && branch_only_))) {
    ++count_;
  } else {
    count_ = 0;
  }
  // Where no undetected fault could move the pose further than the integrity
  // goal, the readings vouch for themselves: no wait.
  const bool strong = track_agrees && in.num_used >= 4 &&
                      in.undetected_error_sigmas <= options_.hold_free_undetected_sigmas;
  if (count_ >= options_.recovery_samples || strong) {
    holding_ = false;
    return status;
  }
  *held = true;
  FormatMessage(message,
                "holding an unresolved alarm: %d of %d consistent samples in a geometry that "
                "bounds an undetected fault (now %.3g sigma, release at %.3g)",
                count_, options_.recovery_samples, in.undetected_error_sigmas,
                options_.alarm_release_max_undetected_sigmas);
  return PoseStatus::kAlarm;
}

}  // namespace internal
}  // namespace wirepose
