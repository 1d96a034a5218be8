// Full-pose stage: the estimator's per-sample path when
// options.full_pose_from_cables is set (docs/ESTIMATOR.md, "Full pose from
// the cables"): x, y, z, roll, pitch and heading from the cables alone, no
// inclinometer, no floor model.
//
//   1. reading checks and exclusions (the transducer health stage, shared);
//   2. the six-state fit (full_pose_fit.h) of the candidates, started from
//      the prediction, else the last pose, else the planar snapshot fit
//      (z = roll = pitch = 0); refused (kInvalid, the reason naming the weak
//      direction) where the geometry does not determine the full pose:
//      each position 1-sigma within max_dilution x the smallest transducer
//      sigma (the planar rule), each angle's within
//      full_pose_max_angle_sigma_deg, both at the fitted pose and at the
//      fitted position with the machine level (the seam's attitude is
//      within 5 deg of level, IC 9254: a fit determined only at a tilt the
//      seam does not have is a wrong solution);
//   3. consistency: chi-square of the fit on m - 6 dof, and, once the track
//      has warmed up, the fit against the prediction (chi-square, 6 dof) and
//      the sum of both (m dof, as the planar path's chi2 + NIS test);
//   4. exclusion of one cable per sample (kExcluded, excluded until
//      readmitted as in the planar path; otherwise kAlarm). For each
//      candidate j the leave-one-out fit x_j (covariance P_j) of the rest;
//      the rest must pass its own chi-square (m - 7 dof, when >= 1).
//      a. the snapshot: j is a hypothesis when the rest has redundancy,
//         agrees with the prediction (6 dof, when warmed up) and the cable
//         left out disagrees (predictive residual beyond the w threshold).
//         Exactly one hypothesis whose residual signature is more than
//         min_signature_angle_deg from every other cable's in the cables'
//         parity space (SignatureCosine's rule) is isolated: without a
//         warmed-up track on that alone; with one only when its rest also
//         has the smallest statistic of b;
//      b. the cables + the prediction (warmed up): the prediction (planar
//         track on x, y, heading; the attitude random walk on z, roll,
//         pitch; its 6 x 6 covariance P_p) as a prior on the six states.
//         j is plausible when chi2_j + (x_j - x_p)^T (P_j + P_p)^-1
//         (x_j - x_p), to first order the chi-square of the rest fitted
//         with the prior (m - 1 dof), is within its quantile at the
//         false-alarm probability. Exactly one plausible cable is isolated
//         when it also disagrees with the rest + prior (predictive residual
//         beyond w) and its signature in the parity space of cables + prior
//         (m + 6 rows) is more than min_signature_angle_deg from every
//         other cable's; none, several, agreeing or not separable: kAlarm,
//         the message says which.
//      Not covered (docs/ESTIMATOR.md): a fault the track has already
//      partly followed (a slow ramp) biases the prediction, which can then
//      rule out the faulty cable and leave a healthy one the only plausible
//      one. exclusion.h's step 4 allows for that with a shift along the
//      cable's pose signature; with it here a 10-sigma jump on T9 or T10 of
//      ic9254_ten_3d.json on the rolls was excluded within two samples in 8
//      of 20 runs (seam_report), so it is not used;
//   4a. the weak-geometry passage (integrity_guard.h's WeakPassage, the
//      planar guard's rule in six states): with >= 7 cables, where the
//      undetected-error bound exceeds alarm_release_max_undetected_sigmas
//      the track and the attitude as they were before the passage are kept;
//      through it and on leaving it the fit must agree with them coasted to
//      now (chi-square, 6 dof, at the false-alarm probability), else kAlarm
//      (held, released only where the readings vouch for themselves); the
//      protection levels are at least the coasted track's bound (the
//      integrity quantiles on its xy block and heading) plus the distance to
//      it plus the levels of the last trusted sample before the passage;
//      the tracker and the attitude are told the undetected-shift covariance
//      (UndetectedShiftCovarianceOf<6>, capped at 5 s of the machine's and
//      the seam's rates; zero outside weak geometry);
//   4b. the alarm hold (alarm_hold.h) as in the planar path, on the fit's
//      (x, y, heading) block: an alarm no single cable explains (>= 7
//      cables) is held until recovery_samples consistent samples with >= 7
//      cables agree with the pre-alarm track coasted to now (within its
//      horizons), or one whose geometry bounds an undetected fault within
//      hold_free_undetected_sigmas (the bound over the six states, reported
//      as undetected_error_sigmas), or an isolation the track or geometry
//      vouches for; held samples feed neither the track nor the attitude; an
//      alarm in a passage is held against the pre-passage track;
//   5. protection levels by solution separation in six dimensions over the
//      cables used (protection_level.h's formulas and K factors with the
//      6 x 6 covariances: hpl on the xy block, heading_pl_rad on the
//      heading); a flagged separation is kAlarm; no redundancy: +inf unless a
//      fault was already excluded (then K_md sigma_0);
//   6. the prediction: the planar constant-velocity tracker (tracker.h) on
//      the fit's (x, y, heading) block, and a random walk on (z, roll,
//      pitch) whose rates are bounded by the seam (IC 9254: 5 deg over
//      rolls 20 ft wide, at the machine's speed limit); as in the planar
//      path, the sampling-time jitter's v v^T reading_time_jitter_s^2 (v the
//      track's velocity) is added to the prediction's (x, y, heading) block
//      (so every test against it, the isolation's prior, the passage and the
//      hold see it) and to the covariance the tracker is told;
//   7. the report: pose and covariance (x, y, heading) at the row time
//      (row_time_report.h), full_pose, full_covariance (6 x 6, Pose3's
//      order), attitude_source kCables.
// Not in this path (docs/ESTIMATOR.md): the integrity guard's
// branch and reachability checks (three cables: no full pose below six), two
// faults at once, the calibration covariance
// (the estimator refuses a layout that has one with this option), the
// windowed and bias tests.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_FULL_POSE_STAGE_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_FULL_POSE_STAGE_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "estimator/full_pose_fit.h"
#include "estimator/internal/alarm_hold.h"
#include "estimator/internal/cable_fit.h"
#include "estimator/internal/integrity_guard.h"
#include "estimator/internal/thresholds.h"
#include "estimator/internal/transducer_health.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/protection_level.h"
#include "estimator/reading_checks.h"
#include "estimator/tracker.h"

namespace wirepose {
namespace internal {

class FullPoseStage {
 public:
  // Every reference must outlive the stage (the estimator's own stages).
  FullPoseStage(const Layout& layout, const PoseEstimatorOptions& options,
                const Thresholds& thresholds, const ProtectionLevel& protection,
                const ReadingCheckLimits& motion, TransducerHealth* health,
                ConstantVelocityTracker* tracker, CableFitter* fitter, AlarmHold* hold);

  // One sample (its input already accepted: size, time); fills every field
  // of *report that the sample defines (the caller has reset the rest).
  void Update(double t, const Eigen::VectorXd& readings, PoseReport* report);
  void Reset();

 private:
  struct Prediction6 {
    bool have = false;   // a track at t_m
    bool prior = false;  // warmed up: usable for tests and isolation
    Pose3 pose;
    // Includes `jitter` on the (x, y, heading) block.
    Matrix6d covariance = Matrix6d::Zero();
    // The sampling-time jitter along the track's velocity v (x, y, heading):
    // v v^T reading_time_jitter_s^2, as in the planar path; zero without a
    // track.
    Eigen::Matrix3d jitter = Eigen::Matrix3d::Zero();
  };
  Prediction6 Predict(double t_m) const;
  // Chi-square of `pose` (covariance P) against the prediction (6 dof).
  double PredictionNis(const Prediction6& p, const Pose3& pose, const Matrix6d& P) const;
  void Invalid(const char* what, PoseReport* report);
  // Step 4: the cable to isolate, or -1 with *message set (kAlarm).
  // *with_prediction: step b decided.
  int Isolate(const Eigen::VectorXd& readings, const Prediction6& prediction, int m,
              bool* with_prediction, std::string* message);
  // The first candidate other than j whose residual signature is within
  // min_signature_angle_deg of j's in the parity space of the fit with
  // information fit_.information + prior_information (covariance P), or -1.
  int Inseparable(int j, const Matrix6d& P) const;
  // Protection levels of fit_ over used_; false when a separation is flagged.
  bool ProtectionLevels(bool fault_excluded, double* hpl, double* heading_pl) const;
  // The undetected-error bound (integrity_guard.h's UndetectedErrorBound)
  // of the fit over the cables used, in six states, on num_used - 6 dof;
  // +inf without redundancy.
  double UndetectedErrorSigmas(int num_used) const;
  // Step 4a: the weak-geometry passage (integrity_guard.h's WeakPassage) of
  // fit_ over num_used cables. ok false (and *message) when the pose leaves
  // the coasted pre-passage track.
  struct PassageResult {
    bool ok = true;
    bool in_passage = false;
    double hpl_floor = 0.0, heading_pl_floor = 0.0;
  };
  // `jitter`: the prediction's sampling-jitter term (x, y, heading).
  PassageResult Passage(double t_m, int num_used, double undetected, const Eigen::Matrix3d& jitter,
                        std::string* message);
  // The pre-passage track (planar track + attitude) coasted to t_m; false
  // without one.
  bool CoastPassageTrack(double t_m, Pose3* pose, Matrix6d* covariance) const;
  // The pose of a planar track and the attitude (z, roll, pitch) random walk
  // last updated at attitude_t, at t_m: the six-state prediction.
  void Compose(const Pose2& planar, const Eigen::Matrix3d& planar_P,
               const Eigen::Vector3d& attitude, const Eigen::Matrix3d& attitude_P,
               double attitude_t, double t_m, Pose3* pose, Matrix6d* covariance) const;

  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  const Thresholds& thresholds_;
  const ProtectionLevel& protection_;
  const ReadingCheckLimits& motion_;
  TransducerHealth* health_;
  ConstantVelocityTracker* tracker_;
  CableFitter* fitter_;
  AlarmHold* hold_;
  int n_ = 0;
  double min_sigma_ = 0.0;
  FullPoseFitOptions fit_options_;
  double z_rate_ = 0.0;      // layout units / s (1-sigma of the random walk per s)
  double angle_rate_ = 0.0;  // rad / s
  // The attitude (z, roll, pitch) track.
  bool has_attitude_ = false;
  double attitude_t_ = 0.0;
  Eigen::Vector3d attitude_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d attitude_P_ = Eigen::Matrix3d::Zero();
  // The weak-geometry passage: its state, and the track and attitude as
  // they were when it began.
  WeakPassage passage_;
  ConstantVelocityTracker passage_track_;
  bool passage_has_attitude_ = false;
  double passage_attitude_t_ = 0.0;
  Eigen::Vector3d passage_attitude_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d passage_attitude_P_ = Eigen::Matrix3d::Zero();
  double k_position_ = 0.0, k_heading_ = 0.0;  // integrity quantiles (as the planar guard's)
  double shift_cap_[6] = {0, 0, 0, 0, 0, 0};   // the undetected-shift caps per state
  bool has_last_ = false;                      // the last trusted pose (start without a track)
  double last_t_ = 0.0;
  Pose3 last_pose_;
  // Buffers reused every sample.
  FullPoseFit fit_, loo_, best_, best_prior_;
  Matrix6d level_information_ = Matrix6d::Zero();
  CableFit snapshot_;
  std::vector<uint8_t> used_, trial_, just_isolated_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_FULL_POSE_STAGE_H_
