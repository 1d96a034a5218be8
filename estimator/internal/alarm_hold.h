// Alarm hold stage: an alarm nobody resolved stays an alarm until the
// readings can vouch for themselves again.
//
// Held: an inconsistency no cable explains (>= 4 cables), or a branch
// ambiguity. A new reading-check failure or an isolation resolves the hold.
// Otherwise it is released after recovery_samples consecutive trusted
// samples with >= 4 cables in a geometry whose undetected-error bound is at
// most alarm_release_max_undetected_sigmas (for a branch ambiguity: three
// cables and no other root near), each agreeing (NIS, 3 dof) with the track
// as it was when the hold began, coasted on its model to now: a large fault
// can bring four readings back to consistency at a wrong pose, which only the
// machine's dynamics can tell. The coasted track vouches for at most
// hold_continuity_max_s and, if it had warmed up (tracker_warmup_samples)
// when the hold began, only while its own 2-sigma heading is within
// hold_track_max_heading_2sigma_deg (IC 9254's 3 deg: coasted through a turn
// for seconds it accepts another exact solution tens of degrees off); past
// that horizon it vouches for nothing, as past the time. A track younger than
// the warm-up (or none) judges by reachability alone, as at start-up. Where
// the bound is below hold_free_undetected_sigmas one such sample releases at
// once (past the horizon: one such sample, track or not). State kept:
// whether a hold is on, its kind, the pre-alarm track and the count.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_ALARM_HOLD_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_ALARM_HOLD_H_

#include <Eigen/Core>
#include <string>

#include "estimator/internal/thresholds.h"
#include "estimator/pose_estimator.h"
#include "estimator/tracker.h"

namespace wirepose {
namespace internal {

struct HoldInput {
  bool unresolved = false;              // an alarm no cable explains, >= 4 cables
  bool branch_ambiguous = false;        // a three-cable branch ambiguity
  bool resolved = false;                // an isolation or a new reading-check failure now
  PoseStatus status = PoseStatus::kOk;  // the status so far
  double t_m = 0.0;                     // sampling time
  Pose2 pose;                           // the fit's pose at t_m
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // its covariance
  Eigen::Matrix3d jitter = Eigen::Matrix3d::Zero();      // the sampling jitter's term
  int num_used = 0;
  // The states the fit estimates: 3 (x, y, heading), 6 for the full pose
  // (options.full_pose_from_cables); "four cables" below means states + 1
  // (redundant), "three" states (none); the pose, covariance and agreement
  // are always the (x, y, heading) block's.
  int states = 3;
  double undetected_error_sigmas = 0.0;
  // When set, the hold starts from this track (and its time) instead of the
  // current one: the track before a weak-geometry passage.
  const ConstantVelocityTracker* track_before = nullptr;
  double track_before_t_m = 0.0;
  // The alarm is evidence that the pose left the track in weak geometry: no
  // release by continuity at all (only where the readings vouch for
  // themselves, hold_free_undetected_sigmas, or by an isolation).
  bool vouch_only = false;
};

class AlarmHold {
 public:
  AlarmHold(const PoseEstimatorOptions& options, const Thresholds& thresholds);

  // Applies the hold to this sample: returns the status to report (kAlarm
  // while held, with *message and *held set). `tracker` is the track before
  // this sample's update (copied when a hold begins).
  PoseStatus Apply(const HoldInput& in, const ConstantVelocityTracker& tracker,
                   std::string* message, bool* held);

  bool holding() const { return holding_; }
  // Held only for branch ambiguities (three cables, no fault suspected).
  bool branch_only() const { return holding_ && branch_only_; }
  void Reset();

 private:
  const PoseEstimatorOptions& options_;
  const Thresholds& thresholds_;
  bool holding_ = false;
  bool branch_only_ = false;       // held only for branch ambiguities
  bool vouch_only_ = false;        // released only where the readings vouch
  ConstantVelocityTracker track_;  // the track when the hold began
  double start_t_m_ = 0.0;         // sampling time at which it began
  int count_ = 0;                  // consecutive samples that passed
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_ALARM_HOLD_H_
