#include "estimator/internal/alarm_hold.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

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
      // The track as it was before the alarm.
      track_ = in.track_before != nullptr ? *in.track_before : tracker;
      start_t_m_ = in.track_before != nullptr ? in.track_before_t_m : in.t_m;
      vouch_only_ = false;
    }
    vouch_only_ = vouch_only_ || in.vouch_only;
    branch_only_ = branch_only_ && in.branch_ambiguous;
    holding_ = true;
    count_ = 0;
    return status;
  }
  if (!holding_) return status;
  const bool trusted = status == PoseStatus::kOk || status == PoseStatus::kExcluded;
  // Agreement with the pre-alarm track coasted to now, while it can vouch:
  // for hold_continuity_max_s, and a warmed-up track only while its own
  // heading would be within IC 9254's budget (coasted through a turn for
  // seconds it agrees with another exact solution tens of degrees off).
  bool within_horizon = !vouch_only_ && in.t_m - start_t_m_ <= options_.hold_continuity_max_s;
  Pose2 coasted;
  Eigen::Matrix3d coasted_cov;
  const bool coasts = within_horizon && track_.Extrapolate(in.t_m, &coasted, &coasted_cov);
  const double coasted_heading_2sigma =
      coasts ? 2.0 * std::sqrt(std::max(0.0, coasted_cov(2, 2))) : 0.0;
  // (track_ is the track as the hold began: never updated while holding.)
  const bool heading_budget = track_.num_updates() >= options_.tracker_warmup_samples;
  const bool beyond_budget =
      coasts && heading_budget &&
      coasted_heading_2sigma > DegToRad(options_.hold_track_max_heading_2sigma_deg);
  if (beyond_budget) within_horizon = false;
  bool track_agrees = within_horizon;
  if (trusted && within_horizon && coasts) {
    const Eigen::Vector3d nu(in.pose.x - coasted.x, in.pose.y - coasted.y,
                             WrapAngle(in.pose.heading_rad - coasted.heading_rad));
    const Eigen::Matrix3d S = coasted_cov + in.covariance + in.jitter;
    track_agrees = nu.dot(S.ldlt().solve(nu)) <= thresholds_.Chi2(3);
  }
  const bool vouches =
      in.num_used > in.states && in.undetected_error_sigmas <= options_.hold_free_undetected_sigmas;
  // An isolation or a new reading-check failure names the fault: the hold
  // ends, if the pose it gives is one the pre-alarm track (or the geometry)
  // vouches for. Several faults can make a wrong set consistent at a wrong
  // pose after a long alarm.
  if (in.resolved && (!trusted || track_agrees || vouches)) {
    holding_ = false;
    return status;
  }
  if (!trusted) {
    count_ = 0;
    return status;
  }
  if (track_agrees &&
      ((in.num_used > in.states &&
        in.undetected_error_sigmas <= options_.alarm_release_max_undetected_sigmas) ||
       (in.num_used == in.states && branch_only_))) {
    ++count_;
  } else {
    count_ = 0;
  }
  // Where no undetected fault could move the pose further than the integrity
  // goal, the readings vouch for themselves: no wait (and, past the horizon,
  // no track needed).
  const bool strong = (track_agrees || !within_horizon) && vouches;
  if (count_ >= options_.recovery_samples || strong) {
    holding_ = false;
    return status;
  }
  *held = true;
  if (vouch_only_) {
    FormatMessage(message,
                  "holding the alarm raised when the pose left its track in weak geometry: "
                  "released where the geometry bounds an undetected fault within %.3g sigma "
                  "(now %.3g) or by an isolation",
                  options_.hold_free_undetected_sigmas, in.undetected_error_sigmas);
    return PoseStatus::kAlarm;
  }
  if (beyond_budget) {
    FormatMessage(message,
                  "holding an unresolved alarm for %.1f s: the pre-alarm track coasted to now "
                  "knows the heading to %.3g deg (2 sigma; it vouches within %.3g); released "
                  "where the geometry bounds an undetected fault within %.3g sigma (now %.3g) "
                  "or by an isolation",
                  in.t_m - start_t_m_, RadToDeg(coasted_heading_2sigma),
                  options_.hold_track_max_heading_2sigma_deg, options_.hold_free_undetected_sigmas,
                  in.undetected_error_sigmas);
    return PoseStatus::kAlarm;
  }
  if (!within_horizon) {
    FormatMessage(message,
                  "holding an unresolved alarm for %.1f s: longer than the pre-alarm track can "
                  "vouch for a pose (%.3g s); released where the geometry bounds an undetected "
                  "fault within %.3g sigma (now %.3g) or by an isolation",
                  in.t_m - start_t_m_, options_.hold_continuity_max_s,
                  options_.hold_free_undetected_sigmas, in.undetected_error_sigmas);
    return PoseStatus::kAlarm;
  }
  FormatMessage(message,
                "holding an unresolved alarm: %d of %d consistent samples in a geometry that "
                "bounds an undetected fault (now %.3g sigma, release at %.3g)",
                count_, options_.recovery_samples, in.undetected_error_sigmas,
                options_.alarm_release_max_undetected_sigmas);
  return PoseStatus::kAlarm;
}

}  // namespace internal
}  // namespace wirepose
