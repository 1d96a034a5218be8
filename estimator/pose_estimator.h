// PoseEstimator: the online (stateful) estimator a machine controller calls
// at every sample.
//
// One Update per sample of readings (one per layout transducer, layout units,
// NaN = missing) gives a PoseReport: the pose fitted to every reading that
// deserves trust, its covariance, a horizontal protection level, a status
// (FORMATS.md: ok / excluded / alarm / invalid) and, per transducer, whether it
// was used, its residual and why it was left out. Inside (docs/ESTIMATOR.md):
//   1. reading checks (missing, under/over range, rate the machine's speed
//      limits cannot explain);
//   2. a least-squares cable fit (robust_fit.h), started from the tracker's
//      prediction, the IC 9254 closed form, or a mirror-proof multi-start;
//   3. a chi-square test on the weighted residuals and a solution-separation
//      test; on failure, identification by leave-one-out fits, from the
//      snapshot with >= 5 transducers, with the predicted pose as a prior
//      otherwise (internal/consistency_tests.h, internal/exclusion.h); alarm when no single
//      transducer explains the inconsistency;
//   4. a constant-velocity Kalman tracker (tracker.h) for the prediction; the
//      reported pose is the snapshot fit carried to the row time (the
//      sampling delay), or the fused track (options.report_fused);
//   5. solution-separation protection level (protection_level.h);
//   6. a calibrated layout's uncertainty added to the covariance and the
//      protection levels, and whether the pose is outside its calibration
//      region (calibration_uncertainty.h).
// Update allocates nothing in steady state.
//
//   wirepose::PoseEstimator estimator(layout);
//   const wirepose::PoseReport& r = estimator.Update(t, readings);
//   if (r.status == wirepose::PoseStatus::kOk) Use(r.pose, r.covariance);
#ifndef WIREPOSE_ESTIMATOR_POSE_ESTIMATOR_H_
#define WIREPOSE_ESTIMATOR_POSE_ESTIMATOR_H_

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"
#include "estimator/robust_fit.h"

namespace wirepose {

enum class PoseStatus {
  kOk,        // all usable readings used and consistent
  kExcluded,  // one or more transducers isolated as faulty and left out
  kAlarm,     // the readings disagree and the fault cannot be isolated
  kInvalid,   // too few usable readings (or bad input): no pose
};
// "ok", "excluded", "alarm", "invalid" (FORMATS.md).
const char* PoseStatusName(PoseStatus s);
// Inverse of PoseStatusName; false for any other name.
bool ParsePoseStatus(const std::string& name, PoseStatus* status);

// An inclinometer sample (FORMATS.md readings columns roll_deg, pitch_deg):
// the machine's roll and pitch in degrees as the sensor reads them (the
// layout's inclinometer mounting offsets are removed by the estimator);
// NaN = missing.
struct AttitudeReading {
  double roll_deg = std::numeric_limits<double>::quiet_NaN();
  double pitch_deg = std::numeric_limits<double>::quiet_NaN();
};

// Where the attitude (z, roll, pitch) of a pose came from.
enum class AttitudeSource {
  // No inclinometer in the layout: the seam is taken as flat (IC 9254's
  // planar model; z = roll = pitch = 0), as before the full pose existed.
  kPlanar,
  // The inclinometer's roll and pitch (offsets removed), z from the floor
  // model (the anchors' floor, options.floor_height_sigma_m).
  kInclinometer,
  // The layout declares an inclinometer but this sample's reading is missing
  // or unusable (beyond +/- 45 deg, not finite): the machine taken as level,
  // options.missing_inclinometer_attitude_sigma_deg carried in the covariance.
  kLevelAssumed,
  // options.full_pose_from_cables: x, y, z, roll, pitch and heading fitted
  // to the cables alone (full_pose_fit.h), their 6 x 6 covariance the fit's.
  kCables,
};
// "planar", "inclinometer", "level_assumed", "cables".
const char* AttitudeSourceName(AttitudeSource source);

struct TransducerReport {
  bool used = false;
  // reading - predicted reading at the reported pose (layout units); NaN if
  // there is no (finite) reading.
  double residual = std::numeric_limits<double>::quiet_NaN();
  // Standardised residual: for a used transducer residual / (sigma *
  // sqrt(redundancy number)) (Baarda's w-test); for one left out, residual /
  // sqrt(sigma^2 + J P J^T). NaN when not defined.
  double normalized_residual = std::numeric_limits<double>::quiet_NaN();
  // "" when used; else "missing", "under_range", "over_range", "rate",
  // "isolated" (named faulty at this sample), "excluded" (left out and still
  // disagreeing), "recovering" (left out, consistent again and counting
  // toward readmission), or "unused" when the whole sample was rejected.
  std::string reason;
};

struct PoseReport {
  double t = 0;
  PoseStatus status = PoseStatus::kInvalid;
  Pose2 pose;  // valid unless status == kInvalid (then the last known pose)
  // Covariance of (x, y, heading_rad) from the transducers used (the snapshot
  // fit's, plus the sampling delay and jitter; the fused one with
  // options.report_fused). Zero when status == kInvalid.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  // Horizontal protection level (layout units): bounds the position error at
  // options.integrity_risk under the single-transducer-fault hypothesis; +inf
  // when the used set has no redundancy and nothing was isolated (no fault
  // could be detected), NaN when status == kInvalid.
  double hpl = std::numeric_limits<double>::quiet_NaN();
  // The same bound on the heading error (radians; solution separation on the
  // heading, protection_level.h). Inf / NaN as hpl.
  double heading_pl_rad = std::numeric_limits<double>::quiet_NaN();
  std::vector<TransducerReport> transducers;  // one per layout transducer, layout order
  std::string excluded_ids;                   // ids left out (any reason), joined by ';'
  std::string message;  // human-readable reason for alarm / invalid / excluded

  // Diagnostics.
  int num_used = 0;                                        // transducers in the reported fit
  double chi2 = std::numeric_limits<double>::quiet_NaN();  // weighted SSR of the fit
  int dof = 0;                                             // num_used - 3
  double chi2_threshold = std::numeric_limits<double>::quiet_NaN();
  bool prior_used = false;  // isolation needed the tracker's prediction
  // How far (in sigmas of x, y or heading) an undetectable single-cable bias
  // could move the fit (Inf without redundancy): the geometry's integrity.
  double undetected_error_sigmas = std::numeric_limits<double>::quiet_NaN();
  bool alarm_held = false;  // kAlarm because an unresolved alarm is still held
  // Pairs of cables whose joint fault the protection levels cannot bound
  // (the other cables do not fix the pose; options.dual_fault_max_cables).
  int unbounded_fault_pairs = 0;
  bool restarted = false;  // the tracker (re)started at this sample
  // The layout's calibration (calibration_region, calibration_covariance;
  // estimator/calibration_uncertainty.h): whether the pose lies outside the
  // region its calibration covered, and the part of `covariance` the
  // calibration's own uncertainty adds (zero without a covariance; already in
  // `covariance`, hpl and heading_pl_rad).
  bool outside_calibration_region = false;
  Eigen::Matrix3d calibration_covariance = Eigen::Matrix3d::Zero();

  // --- Full pose (FORMATS.md, pose3.h) ---
  AttitudeSource attitude_source = AttitudeSource::kPlanar;
  // x, y, heading as `pose`; z, roll, pitch the attitude the fit used.
  Pose3 full_pose;
  // Covariance of (x, y, z, roll, pitch, heading) (radians for angles): the
  // (x, y, heading) block is `covariance`; the z, roll, pitch block the
  // attitude's uncertainty (zero for kPlanar: assumed exact), with the
  // cross terms its error causes in the fit. Zero when status == kInvalid.
  Eigen::Matrix<double, 6, 6> full_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // The part of `covariance` the attitude's uncertainty adds (already in
  // `covariance`, hpl and heading_pl_rad); zero for kPlanar.
  Eigen::Matrix3d attitude_covariance = Eigen::Matrix3d::Zero();
};

struct PoseEstimatorOptions {
  // --- Fit (robust_fit.h) ---
  // Loss of the first fit of every sample (it ranks suspects and gives the
  // start of the least-squares refit the tests and covariance come from).
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_sigmas = 3.0;  // loss scale, in sigmas of each transducer
  int max_iterations = 20;         // Levenberg-Marquardt iterations per fit
  // Start of a fit without a track: the IC 9254 closed form where the layout
  // has its 2 x 2 topology (closed_form.h), else a heading scan (robust_fit.h).
  bool use_closed_form = true;
  // A pose whose position 1-sigma (sqrt(var x + var y)) exceeds max_dilution
  // times the smallest transducer sigma is refused as degenerate geometry
  // (kInvalid): e.g. the machine on the anchor line or parallel cables.
  double max_dilution = 200.0;
  // Local direction from the anchors into the machine's side (SCENARIO.md:
  // +x): picks between mirror solutions of collinear anchors.
  Eigen::Vector2d machine_side_local = Eigen::Vector2d::UnitX();

  // --- Reading checks (IC 9254: missing, under/over range, rate) ---
  // A reading below -range_tolerance_sigmas * sigma or above range +
  // range_tolerance_sigmas * sigma is out of range.
  double range_tolerance_sigmas = 5.0;
  // Machine speed limits (SCENARIO.md: 0.54 ft/s = 0.164592 m/s, 3.23 deg/s).
  // Converted to layout units with the layout's unit. The rate check bounds
  // |d reading / dt| <= (max_speed + max_yaw_rate * |attachment_xy|) / scale,
  // plus rate_tolerance_sigmas * sqrt(2) * sigma / dt for the noise.
  double max_speed_m_per_s = 0.164592;
  double max_yaw_rate_deg_per_s = 3.23;
  double rate_margin = 1.2;  // multiplies the speed bound (slack)
  double rate_tolerance_sigmas = 5.0;
  bool check_rate = true;

  // --- Consistency and isolation (internal/consistency_tests.h, internal/exclusion.h) ---
  // Probability of a false alarm per sample for the chi-square test (threshold
  // by redundancy = num_used - 3) and the solution-separation test.
  double false_alarm_probability = 1e-4;
  // With >= this many usable transducers isolate from the snapshot alone;
  // below, the tracker's prediction is added as a pseudo-measurement prior.
  int min_transducers_for_snapshot_isolation = 5;
  // Two transducers whose fault signatures in parity space are closer than
  // this angle (degrees) cannot be told apart from the snapshot.
  double min_signature_angle_deg = 10.0;
  // When no single cable explains a snapshot's inconsistency, up to this many
  // may be left out together (largest standardised residual first, while more
  // than half of the cables and at least four remain: the rest must still
  // verify itself), if the rest is then consistent and each one left out
  // disagrees with it. 1: single faults only.
  int max_exclusions_per_sample = 4;
  // Isolation with the tracker's prediction (when the snapshot cannot
  // isolate, e.g. four cables) is accepted only when the probability that it
  // leaves out a healthy cable is below this: every other cable's hypothesis
  // must disagree with the prediction beyond what the noise and a fault the
  // track may already have absorbed (as large as the tests could have missed,
  // along that cable's own pose signature) could explain
  // (docs/ESTIMATOR.md, "Sound exclusion"). This probability is counted in
  // the integrity risk of the protection levels that follow. Else kAlarm.
  // (Readings only the prediction flags, with >= 5 cables, are left out when
  // the rest confirms them and no fault a kept cable's track may have
  // absorbed explains them, at the detection thresholds: exclusion.h step 3.
  // The rest verifies itself, and its protection levels bound a fault left
  // in it; a healthy cable left out that way is not counted here.)
  double false_exclusion_probability = 5e-8;
  // Two faults at once (IC 9254's "roof fall or mechanical obstruction of
  // multiple cables"): with between 5 and this many candidate cables the
  // protection levels also bound the error under every pair of faulty cables
  // (protection_level.h, ComputeDualFault; the integrity risk is split over
  // the single and the pair hypotheses). Beyond it the pairs are too many to
  // check each sample (24 ranges: 276) and the levels assume one fault.
  // Below 5 no pair leaves a set that fixes the pose.
  int dual_fault_max_cables = 8;
  // Persistent-bias test: an EWMA (this weight per sample) of each used
  // cable's standardised residual, tested at false_alarm_probability; catches
  // slow drifts a single snapshot misses. 0 disables it.
  double bias_ewma_lambda = 0.1;
  // Fraction of each transducer's variance sigma^2 that is white (independent
  // from sample to sample). The EWMA of a static error does not average down:
  // its stationary sigma is sqrt((1 - f) + f lambda / (2 - lambda)), and the
  // test's threshold scales with it. IC 9254's error budget is static
  // (transducer non-linearity, A/D offset and gain: SCENARIO.md), so 0 by
  // default; 1 for white reading noise (a test's Gaussian noise).
  double white_error_fraction = 0.0;
  // With redundancy, a pose is reported good only if no single-cable bias
  // small enough to pass the chi-square test could move it more than this
  // many sigmas in x, y or heading (else kAlarm, "weak geometry"). Off by
  // default: on the nominal 4-cable layout the bound is ~6-9 sigma even in
  // good geometry (docs/ESTIMATOR.md), so any useful setting alarms often.
  double max_undetected_error_sigmas = std::numeric_limits<double>::infinity();
  // An alarm the estimator could not resolve (an inconsistency no single
  // cable explains) is held: the status stays kAlarm until recovery_samples
  // consecutive samples pass every test with at least four cables in a
  // geometry where an undetected single-cable bias could move the pose at most
  // this many sigmas (the bound above). A fault that hides in weak geometry
  // (a cable whose redundancy number is near 0) therefore cannot turn an
  // alarm back into ok. Infinity releases on consistency alone.
  double alarm_release_max_undetected_sigmas = 12.0;
  // No hold where the geometry bounds an undetected fault's effect within
  // this many sigmas (the 5-sigma integrity goal; e.g. 24 UWB ranges: ~2.7):
  // the first consistent sample releases.
  double hold_free_undetected_sigmas = 5.0;
  // A hold older than this (s) can no longer be released by agreement with
  // the pre-alarm track coasted to now: the coasted track no longer tells the
  // true pose from a wrong one a large fault makes consistent (a drifting
  // cable passes through readings that fit a pose 180 deg off). Such a hold
  // ends only where the readings vouch for themselves
  // (hold_free_undetected_sigmas), by an isolation, or by Reset.
  double hold_continuity_max_s = 10.0;
  // ... and only while the coasted track's own heading is within IC 9254's
  // budget (2 sigma at most this): coasted through a turn for seconds it
  // agrees with another exact solution of the readings tens of degrees off.
  double hold_track_max_heading_2sigma_deg = 3.0;
  // A transducer isolated (or out of range) is taken back after this many
  // consecutive samples consistent with the pose of the others.
  int recovery_samples = 10;

  // With only three cables left (no redundancy) another exact solution within
  // this distance and heading of the fitted one makes the branch ambiguous
  // (kAlarm): the branches of eqs. 57-60 meet at singular poses.
  double branch_ambiguity_radius_m = 1.5;
  double branch_ambiguity_heading_deg = 45.0;
  // With three cables left of a larger layout, a pose is trusted only where
  // their geometry fixes it within the paper's overall budget (IC 9254: "of
  // the order of 0.25 ft and 3 deg"): 2-sigma position (2 sqrt of the largest
  // eigenvalue of the xy covariance) and heading (2 sigma) at most these;
  // else kAlarm. Beyond it (the nominal crosscut's end) static reading errors
  // through the ill-conditioned three-cable solution move the pose many
  // sigmas, and the track follows (issue 15's campaign). Infinity: no limit.
  double three_cable_max_position_2sigma_m = 0.0762;  // 0.25 ft
  double three_cable_max_heading_2sigma_deg = 3.0;

  // --- Tracking (tracker.h) ---
  // A gap longer than this (s) between samples (or with no good pose) restarts
  // the tracker: the next fit re-acquires from scratch.
  double max_gap_s = 1.0;
  // White-acceleration process noise of the constant-velocity model: linear
  // (m/s^2) and angular (deg/s^2) 1-sigma accelerations.
  // (SCENARIO.md maneuvers peak at 0.03 ft/s^2 = 0.009 m/s^2 and 0.1 deg/s^2.)
  double accel_sigma_m_per_s2 = 0.02;
  double angular_accel_sigma_deg_per_s2 = 0.3;
  // Samples a restarted tracker needs before its prediction serves as a prior
  // for isolation (its velocity must have settled).
  int tracker_warmup_samples = 5;
  // The prior test is also applied to the sum of (snapshot chi-square +
  // innovation NIS) over the last this many consistent samples (chi-square
  // with the summed dof under the model): a ramping fault is seen sooner.
  // 1 tests each sample alone.
  int consistency_window_samples = 2;
  // Sampling time of the readings (IC 9254's sample-rate error): the readings
  // of a row stamped t were taken at t - reading_delay_s (mean), give or take
  // reading_time_jitter_s (1 sigma). The tracker fuses each snapshot at its
  // sampling time, the jitter enters the snapshot's covariance through the
  // track's velocity (v v^T jitter^2), and the reported pose is the pose at the
  // row time t: the snapshot carried forward by the track's velocity (or the
  // fused track, below). A hold of 1/rate (the pose used until the next
  // sample) is delay 1 / (2 rate), jitter 1 / (rate sqrt(12)); 0 and 0 report
  // the snapshot as it is.
  double reading_delay_s = 0.0;
  double reading_time_jitter_s = 0.0;
  // Report the tracker's fused pose (the snapshot fused with the prediction)
  // instead of the snapshot fit. Only white reading errors average down in
  // the filter, static ones pass through it: the reported covariance is
  //   f P_fused + (1 - f) P_snapshot,   f = white_error_fraction,
  // the fused one for white errors (NEES 3 when the process noise describes
  // the motion), the snapshot's for static ones. The protection level is the
  // snapshot's plus the distance between the two poses. Off by default.
  bool report_fused = false;

  // --- Seam (the full pose: FORMATS.md, docs/ESTIMATOR.md "Seam") ---
  // With an inclinometer the fit uses its roll and pitch (the attachments
  // tilted, pose3.h) and z from the floor model: the anchors' floor (z = 0,
  // SCENARIO.md), with this 1-sigma (m). Both uncertainties enter the pose's
  // covariance and protection levels through the fit's sensitivity to them
  // (a considered parameter: the four cables do not observe the attitude).
  // Default: IC 9254's rolls (5 deg slope, up to 50 ft wide) rise and fall
  // by 50 tan(5 deg) / (2 pi) = 0.70 ft, an RMS of 0.49 ft = 0.15 m.
  double floor_height_sigma_m = 0.15;
  // A surveyed height (m) of the machine frame's origin above the anchors'
  // foot at the first sample the estimator locates, with its 1-sigma (m;
  // inf, the default: not surveyed). The floor model then starts from it
  // instead of carrying the footprint's plane back to the anchors' foot, and
  // carries the footprint centre's height along the plane (the height the
  // plane follows on a roll: docs/ESTIMATOR.md, "Seam"). Used where the floor
  // model is (an inclinometer, or level_seam_attitude_sigma_deg > 0), for the
  // first location only (after PoseEstimator::Reset the floor model starts
  // again from the anchors' foot). Needs the layout's footprint (else the
  // estimator's status is an error).
  double surveyed_start_height_m = 0.0;
  double surveyed_start_height_sigma_m = std::numeric_limits<double>::infinity();
  // Where the height was surveyed (local x, y of the machine frame origin,
  // m) and how far from there the first located pose may be for the survey
  // to be used (m; inf, the default: not checked). Farther (a restart after
  // the machine moved), the survey is not used and the report says so.
  Eigen::Vector2d surveyed_start_position_m = Eigen::Vector2d::Zero();
  double surveyed_start_radius_m = std::numeric_limits<double>::infinity();
  // The attitude's 1-sigma (deg) carried when the layout's inclinometer gives
  // no usable reading (the machine taken as level): IC 9254's 5 deg seam
  // gradient as a 2-sigma bound.
  double missing_inclinometer_attitude_sigma_deg = 2.5;
  // Without an inclinometer the seam is taken as flat (planar, IC 9254);
  // a value > 0 carries that attitude 1-sigma (deg) and the floor height's in
  // the covariance and protection levels of a machine taken as level.
  double level_seam_attitude_sigma_deg = 0.0;

  // --- Full pose from the cables (docs/ESTIMATOR.md "Full pose from the
  // cables"; internal/full_pose_stage.h) ---
  // Fit all six states (x, y, z, roll, pitch, heading) to the cables alone,
  // with their covariance, tests, exclusion and protection levels in six
  // dimensions (attitude_source kCables). Needs six usable cables and a
  // geometry that determines the full pose (e.g.
  // data/layouts/ic9254_ten_3d.json; else kInvalid with the reason). Not
  // with an inclinometer or a calibration covariance in the layout (the
  // estimator refuses the combination). Off: the planar / inclinometer paths,
  // unchanged.
  bool full_pose_from_cables = false;
  // Identifiability: a pose whose roll, pitch or heading 1-sigma exceeds this
  // (deg) is refused as not determined by the geometry (kInvalid, the reason
  // naming the weak direction); the positions use max_dilution. Default:
  // IC 9254's 5 deg seam gradient as a 2-sigma bound: a fit that knows the
  // attitude no better than the seam's own range says nothing about it.
  double full_pose_max_angle_sigma_deg = 2.5;
  // 1-sigma rate (deg/s) of the roll and pitch random walk that carries the
  // attitude between samples (the prediction's attitude part): IC 9254's
  // rolls turn a 5 deg slope into -5 deg within half of a 20 ft roll, at the
  // 0.54 ft/s speed limit 10 deg / 10 ft x 0.54 ft/s = 0.54 deg/s. The height
  // walks at max_speed x tan(5 deg).
  double full_pose_attitude_rate_deg_per_s = 0.54;

  // --- Protection level (protection_level.h) ---
  // Integrity risk budget per sample (probability that the position error
  // exceeds hpl without an alarm), split over the fault-free and the
  // single-fault hypotheses.
  double integrity_risk = 1e-7;
  // Alert limits: a pose whose protection level exceeds one is reported
  // kAlarm ("protection level above the alert limit"), with its protection
  // levels kept in the report. Infinity (the default): none.
  double horizontal_alert_limit_m = std::numeric_limits<double>::infinity();
  double heading_alert_limit_deg = std::numeric_limits<double>::infinity();
};

// Ok, or InvalidArgument naming the first option out of its range
// ("estimator options: loss_scale_sigmas must be > 0"). PoseEstimator refuses
// options that fail it (every Update then returns kInvalid with the message).
Status ValidateOptions(const PoseEstimatorOptions& options);

namespace internal {
class PoseEstimatorImpl;
}

class PoseEstimator {
 public:
  // Copies the layout. An invalid layout (ValidateLayout) or options make every
  // Update return kInvalid with the reason; see status().
  explicit PoseEstimator(const Layout& layout, const PoseEstimatorOptions& options = {});
  ~PoseEstimator();
  PoseEstimator(const PoseEstimator&) = delete;
  PoseEstimator& operator=(const PoseEstimator&) = delete;
  PoseEstimator(PoseEstimator&&) noexcept;
  PoseEstimator& operator=(PoseEstimator&&) noexcept;

  // One sample: `readings` in layout units, one per layout transducer in
  // layout order, NaN = missing. A wrong size, a non-finite or decreasing t
  // gives kInvalid with a message (the state is kept). The reference stays
  // valid until the next call.
  const PoseReport& Update(double t, const Eigen::VectorXd& readings);
  // The same with the inclinometer's sample (a layout without an
  // inclinometer refuses a finite one: kInvalid with the reason). The plain
  // Update is this with both angles missing.
  const PoseReport& Update(double t, const Eigen::VectorXd& readings,
                           const AttitudeReading& attitude);
  // Forgets the track and every transducer's history.
  void Reset();

  // Ok unless the layout or options were rejected.
  const Status& status() const;
  const Layout& layout() const;
  const PoseEstimatorOptions& options() const;

 private:
  std::unique_ptr<internal::PoseEstimatorImpl> impl_;
};

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_POSE_ESTIMATOR_H_
