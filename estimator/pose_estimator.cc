#include "estimator/pose_estimator.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "estimator/calibration_uncertainty.h"
#include "estimator/internal/alarm_hold.h"
#include "estimator/internal/attitude_hypothesis.h"
#include "estimator/internal/cable_fit.h"
#include "estimator/internal/consistency_tests.h"
#include "estimator/internal/exclusion.h"
#include "estimator/internal/exclusion_monitor.h"
#include "estimator/internal/full_pose_stage.h"
#include "estimator/internal/integrity_guard.h"
#include "estimator/internal/message.h"
#include "estimator/internal/row_time_report.h"
#include "estimator/internal/seam_attitude.h"
#include "estimator/internal/thresholds.h"
#include "estimator/internal/transducer_health.h"
#include "estimator/protection_level.h"
#include "estimator/reading_checks.h"
#include "estimator/tracker.h"

namespace wirepose {

const char* PoseStatusName(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "ok";
    case PoseStatus::kExcluded:
      return "excluded";
    case PoseStatus::kAlarm:
      return "alarm";
    case PoseStatus::kInvalid:
      return "invalid";
  }
  return "invalid";
}

const char* AttitudeSourceName(AttitudeSource source) {
  switch (source) {
    case AttitudeSource::kPlanar:
      return "planar";
    case AttitudeSource::kInclinometer:
      return "inclinometer";
    case AttitudeSource::kLevelAssumed:
      return "level_assumed";
    case AttitudeSource::kCables:
      return "cables";
  }
  return "planar";
}

bool ParsePoseStatus(const std::string& name, PoseStatus* status) {
  for (PoseStatus s :
       {PoseStatus::kOk, PoseStatus::kExcluded, PoseStatus::kAlarm, PoseStatus::kInvalid}) {
    if (name == PoseStatusName(s)) {
      *status = s;
      return true;
    }
  }
  return false;
}

Status ValidateOptions(const PoseEstimatorOptions& o) {
  auto bad = [](const char* what) {
    return InvalidArgument(std::string("estimator options: ") + what);
  };
  if (!(o.loss_scale_sigmas > 0)) return bad("loss_scale_sigmas must be > 0");
  if (o.max_iterations < 1) return bad("max_iterations must be >= 1");
  if (!(o.range_tolerance_sigmas >= 0)) return bad("range_tolerance_sigmas must be >= 0");
  if (!(o.max_speed_m_per_s >= 0) || !(o.max_yaw_rate_deg_per_s >= 0))
    return bad("speed limits must be >= 0");
  if (!(o.rate_margin > 0) || !(o.rate_tolerance_sigmas >= 0))
    return bad("rate_margin must be > 0 and rate_tolerance_sigmas >= 0");
  if (!(o.false_alarm_probability > 0 && o.false_alarm_probability < 0.5))
    return bad("false_alarm_probability must be in (0, 0.5)");
  if (!(o.integrity_risk > 0 && o.integrity_risk < 0.5))
    return bad("integrity_risk must be in (0, 0.5)");
  if (!(o.false_exclusion_probability > 0 && o.false_exclusion_probability < 0.5))
    return bad("false_exclusion_probability must be in (0, 0.5)");
  if (!(o.three_cable_max_position_2sigma_m > 0) || !(o.three_cable_max_heading_2sigma_deg > 0))
    return bad("three_cable_max_position_2sigma_m and _heading_2sigma_deg must be > 0");
  if (o.dual_fault_max_cables < 0 || o.dual_fault_max_cables > 12)
    return bad("dual_fault_max_cables must be in [0, 12] (0: single faults only)");
  if (o.recovery_samples < 1) return bad("recovery_samples must be >= 1");
  if (o.max_exclusions_per_sample < 1) return bad("max_exclusions_per_sample must be >= 1");
  if (!(o.horizontal_alert_limit_m > 0) || !(o.heading_alert_limit_deg > 0))
    return bad("alert limits must be > 0 (infinity: none)");
  if (o.consistency_window_samples < 1 || o.consistency_window_samples > 50)
    return bad("consistency_window_samples must be in [1, 50]");
  if (!(o.max_gap_s > 0)) return bad("max_gap_s must be > 0");
  if (!(o.hold_continuity_max_s >= 0)) return bad("hold_continuity_max_s must be >= 0");
  if (!(o.hold_track_max_heading_2sigma_deg > 0))
    return bad("hold_track_max_heading_2sigma_deg must be > 0");
  if (!(o.accel_sigma_m_per_s2 > 0) || !(o.angular_accel_sigma_deg_per_s2 > 0))
    return bad("process noise sigmas must be > 0");
  if (!(o.max_dilution > 0)) return bad("max_dilution must be > 0");
  if (!(o.white_error_fraction >= 0 && o.white_error_fraction <= 1))
    return bad("white_error_fraction must be in [0, 1]");
  if (!(o.bias_ewma_lambda >= 0 && o.bias_ewma_lambda < 1))
    return bad("bias_ewma_lambda must be in [0, 1)");
  if (!(o.alarm_release_max_undetected_sigmas > 0) || !(o.hold_free_undetected_sigmas >= 0))
    return bad("alarm_release_max_undetected_sigmas must be > 0, hold_free_undetected_sigmas >= 0");
  if (!(o.reading_delay_s >= 0) || !std::isfinite(o.reading_delay_s) ||
      !(o.reading_time_jitter_s >= 0) || !std::isfinite(o.reading_time_jitter_s))
    return bad("reading_delay_s and reading_time_jitter_s must be finite and >= 0");
  if (!(o.min_signature_angle_deg >= 0 && o.min_signature_angle_deg < 90))
    return bad("min_signature_angle_deg must be in [0, 90)");
  if (!o.machine_side_local.allFinite() || o.machine_side_local.norm() == 0)
    return bad("machine_side_local must be a finite non-zero vector");
  if (!(o.floor_height_sigma_m >= 0) || !std::isfinite(o.floor_height_sigma_m))
    return bad("floor_height_sigma_m must be finite and >= 0");
  if (!std::isfinite(o.surveyed_start_height_m) || !(o.surveyed_start_height_sigma_m >= 0))
    return bad(
        "surveyed_start_height_m must be finite and surveyed_start_height_sigma_m >= 0 (inf: "
        "not surveyed)");
  if (!o.surveyed_start_position_m.allFinite() || !(o.surveyed_start_radius_m >= 0))
    return bad(
        "surveyed_start_position_m must be finite and surveyed_start_radius_m >= 0 (inf: not "
        "checked)");
  if (!(o.missing_inclinometer_attitude_sigma_deg >= 0 &&
        o.missing_inclinometer_attitude_sigma_deg <= 45) ||
      !(o.level_seam_attitude_sigma_deg >= 0 && o.level_seam_attitude_sigma_deg <= 45))
    return bad(
        "missing_inclinometer_attitude_sigma_deg and level_seam_attitude_sigma_deg must be in [0, "
        "45]");
  if (!(o.full_pose_max_angle_sigma_deg > 0) || !(o.full_pose_attitude_rate_deg_per_s >= 0) ||
      !std::isfinite(o.full_pose_attitude_rate_deg_per_s))
    return bad(
        "full_pose_max_angle_sigma_deg must be > 0 and full_pose_attitude_rate_deg_per_s finite "
        "and >= 0");
  return Status::Ok();
}

namespace internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool Trusted(PoseStatus s) { return s == PoseStatus::kOk || s == PoseStatus::kExcluded; }

ReadingCheckLimits MotionLimits(const Layout& layout, const PoseEstimatorOptions& o) {
  const double to_units = 1.0 / MetersPerUnit(layout.units);
  ReadingCheckLimits limits;
  limits.range_tolerance_sigmas = o.range_tolerance_sigmas;
  limits.max_speed = o.max_speed_m_per_s * to_units;
  limits.max_yaw_rate_rad_per_s = DegToRad(o.max_yaw_rate_deg_per_s);
  limits.rate_margin = o.rate_margin;
  limits.rate_tolerance_sigmas = o.rate_tolerance_sigmas;
  limits.check_rate = o.check_rate;
  return limits;
}

TrackerOptions TrackerOptionsFor(const Layout& layout, const PoseEstimatorOptions& o,
                                 const ReadingCheckLimits& limits) {
  const double to_units = 1.0 / MetersPerUnit(layout.units);
  TrackerOptions to;
  to.accel_sigma = o.accel_sigma_m_per_s2 * to_units;
  to.angular_accel_sigma_rad = DegToRad(o.angular_accel_sigma_deg_per_s2);
  to.max_speed = std::max(1e-6, limits.max_speed);
  to.max_yaw_rate_rad = std::max(1e-6, limits.max_yaw_rate_rad_per_s);
  to.max_gap_s = o.max_gap_s;
  return to;
}

}  // namespace

// The stages of one estimator (docs/ESTIMATOR.md); built only for a valid
// layout and options.
struct Stages {
  // `base`: the layout as given; `layout`: the working copy the attitude
  // stage tilts (every other stage reads it).
  Stages(const Layout& base, const Layout& layout, const PoseEstimatorOptions& options)
      : n(layout.num_transducers()),
        motion(MotionLimits(layout, options)),
        thresholds(options, n),
        protection(options.false_alarm_probability, options.integrity_risk, n),
        fitter(layout, options),
        health(layout, options, motion, options.full_pose_from_cables ? 6 : 3),
        tests(layout, options, thresholds, protection),
        exclusion(layout, options, thresholds, &fitter),
        guard(layout, options, thresholds, motion),
        monitor(layout),
        hold(options, thresholds),
        tracker(TrackerOptionsFor(layout, options, motion)),
        calibration(layout),
        attitude(base, options),
        tilt(layout, options, motion.max_speed) {
    snapshot.Resize(n);
    calibration_residual_variance.setZero(n);
    just_isolated.assign(n, 0);
    min_sigma = layout.transducers[0].sigma;
    for (const Transducer& tr : layout.transducers) min_sigma = std::min(min_sigma, tr.sigma);
    alert_limit = options.horizontal_alert_limit_m / MetersPerUnit(layout.units);
    heading_alert_limit_rad = DegToRad(options.heading_alert_limit_deg);
    if (options.full_pose_from_cables) {
      full_pose.reset(new FullPoseStage(layout, options, thresholds, protection, motion, &health,
                                        &tracker, &fitter, &hold));
    }
  }

  int n;
  ReadingCheckLimits motion;  // the machine's limits in layout units
  Thresholds thresholds;
  ProtectionLevel protection;
  CableFitter fitter;
  TransducerHealth health;
  ConsistencyTests tests;
  Exclusion exclusion;
  IntegrityGuard guard;
  ExclusionMonitor monitor;
  AlarmHold hold;
  ConstantVelocityTracker tracker;
  CalibrationUncertainty calibration;             // the layout's calibration region and covariance
  Eigen::VectorXd calibration_residual_variance;  // S_ii per transducer (n)
  SeamAttitude attitude;
  AttitudeHypothesis tilt;  // an unmodelled seam tilt against an isolation
  // options.full_pose_from_cables: the six-state path instead of steps 1-12.
  std::unique_ptr<FullPoseStage> full_pose;
  CableFit snapshot;  // the least-squares fit of this sample's candidates
  std::vector<uint8_t> just_isolated;
  double min_sigma = 0.0;
  double alert_limit = 0.0;  // layout units
  double heading_alert_limit_rad = 0.0;
};

class PoseEstimatorImpl {
 public:
  PoseEstimatorImpl(const Layout& layout, const PoseEstimatorOptions& options);
  const PoseReport& Update(double t, const Eigen::VectorXd& readings,
                           const AttitudeReading& attitude);
  void Reset();

  Layout base_layout_;  // as given (PoseEstimator::layout)
  Layout layout_;       // the working copy: attachments tilted by the attitude
  PoseEstimatorOptions options_;
  Status status_;
  PoseReport report_;

 private:
  void BeginReport();
  bool AcceptInput(double t, const Eigen::VectorXd& readings);
  Prediction Predict(double t_m);
  const PoseReport& TooFewReadings(double t, int m);
  bool SnapshotUsable(double t, int m, bool started);
  void RecordIsolation(const ExclusionResult& exclusion, const std::vector<uint8_t>& candidates,
                       const std::vector<uint8_t>& used);
  int ReportTransducers(const Eigen::VectorXd& readings, const CableFit& fit,
                        const std::vector<uint8_t>& used, bool* any_left_out);
  void AddCalibrationUncertainty(double t, const std::vector<uint8_t>& used, int num_used);
  void AddConsideredProtection(const Eigen::Matrix3d& P, int num_used);
  void AddAttitudeUncertainty(const std::vector<uint8_t>& used, const Eigen::Matrix3d& P0);
  void FillFullPose();
  // Whether a seam tilt explains the snapshot's inconsistency as well as the
  // isolation (or alarm) `exclusion` made, or, on a consistent sample, fits
  // it significantly better than a level machine (attitude_hypothesis.h);
  // sets the message.
  bool TiltExplains(const ExclusionResult& exclusion, const std::vector<uint8_t>& candidates);
  void ApplyAlertLimits();
  const PoseReport& Invalid(double t, const char* what);

  std::unique_ptr<Stages> s_;
  std::string attitude_note_;  // this sample's word on its attitude (capacity reserved)
  bool has_last_t_ = false;
  double last_t_ = 0.0;
};

PoseEstimatorImpl::PoseEstimatorImpl(const Layout& layout, const PoseEstimatorOptions& options)
    : base_layout_(layout), layout_(layout), options_(options) {
  status_ = ValidateLayout(layout_, "layout");
  if (status_.ok()) status_ = ValidateOptions(options_);
  if (status_.ok() && options_.full_pose_from_cables &&
      (layout_.inclinometer.has_value() || layout_.calibration_covariance.has_value())) {
    status_ = InvalidArgument(
        "estimator options: full_pose_from_cables takes the attitude from the cables alone; the "
        "layout's inclinometer and calibration covariance are not combined with it");
  }
  if (status_.ok() && options_.full_pose_from_cables &&
      std::any_of(layout_.attachments.begin(), layout_.attachments.end(),
                  [](const Attachment& a) { return a.has_bearing_bias(); })) {
    status_ = InvalidArgument(
        "estimator options: full_pose_from_cables does not model the layout's bearing_bias "
        "(a planar term, layout.h)");
  }
  if (status_.ok() && std::isfinite(options_.surveyed_start_height_sigma_m) &&
      !layout_.footprint.has_value()) {
    // From a survey the floor model carries the footprint's centre, and its
    // height's drift on the rolls is the footprint's (seam_attitude.h).
    status_ = InvalidArgument(
        "estimator options: surveyed_start_height_m needs the layout's footprint (FORMATS.md: "
        "\"footprint\"): the height carried from a survey is the footprint centre's");
  }
  const int n = layout_.num_transducers();
  report_.transducers.resize(n);
  report_.message.reserve(512);
  attitude_note_.reserve(256);
  size_t ids = 0;
  for (const Transducer& t : layout_.transducers) ids += t.id.size() + 1;
  report_.excluded_ids.reserve(ids + 16);
  for (TransducerReport& tr : report_.transducers) tr.reason.reserve(16);
  if (!status_.ok()) return;
  s_.reset(new Stages(base_layout_, layout_, options_));
}

void PoseEstimatorImpl::Reset() {
  if (!s_) return;
  s_->tracker.Reset();
  s_->health.Reset();
  s_->tests.Reset();
  s_->guard.Reset();
  s_->monitor.Clear();
  s_->hold.Reset();
  s_->attitude.Reset();
  s_->tilt.Reset();
  if (s_->full_pose) s_->full_pose->Reset();
  has_last_t_ = false;
}

const PoseReport& PoseEstimatorImpl::Invalid(double t, const char* what) {
  report_.t = t;
  report_.status = PoseStatus::kInvalid;
  report_.covariance.setZero();
  report_.hpl = kNaN;
  report_.heading_pl_rad = kNaN;
  report_.num_used = 0;
  report_.chi2 = kNaN;
  report_.dof = 0;
  report_.chi2_threshold = kNaN;
  report_.undetected_error_sigmas = kNaN;
  report_.message.assign(what);
  FillFullPose();
  report_.full_covariance.setZero();
  report_.attitude_covariance.setZero();
  return report_;
}

void PoseEstimatorImpl::BeginReport() {
  report_.message.clear();
  report_.excluded_ids.clear();
  report_.prior_used = false;
  report_.restarted = false;
  report_.alarm_held = false;
  report_.unbounded_fault_pairs = 0;
  report_.outside_calibration_region = false;
  report_.calibration_covariance.setZero();
  report_.attitude_covariance.setZero();
  for (TransducerReport& tr : report_.transducers) {
    tr.used = false;
    tr.residual = kNaN;
    tr.normalized_residual = kNaN;
    tr.reason.assign("unused");
  }
}

// Input checks: a rejected estimator, a wrong size, a non-finite or
// decreasing t give kInvalid (the state is kept).
bool PoseEstimatorImpl::AcceptInput(double t, const Eigen::VectorXd& readings) {
  if (!status_.ok()) {
    Invalid(t, status_.message().c_str());
    return false;
  }
  if (readings.size() != s_->n) {
    Invalid(t, "");
    FormatMessage(&report_.message,
                  "readings: expected %d values (one per layout transducer), got %d", s_->n,
                  static_cast<int>(readings.size()));
    return false;
  }
  if (!std::isfinite(t)) {
    Invalid(t, "time is not finite");
    return false;
  }
  if (has_last_t_ && t < last_t_) {
    Invalid(t, "");
    FormatMessage(&report_.message, "time goes backwards: %.9g s after %.9g s", t, last_t_);
    return false;
  }
  has_last_t_ = true;
  last_t_ = t;
  report_.t = t;
  return true;
}

// The track's pose at the readings' sampling time t_m. The sampling-time
// jitter moves the snapshot along the track's velocity v: v v^T jitter^2,
// added to the prediction's covariance (it enters every test through the
// sum of the two).
Prediction PoseEstimatorImpl::Predict(double t_m) {
  Prediction p;
  p.t_m = t_m;
  p.have = s_->tracker.Predict(t_m, &p.pose, &p.covariance);
  if (p.have) {
    const Eigen::Vector3d v = s_->tracker.state().tail<3>();
    p.velocity = v;
    p.jitter =
        v * v.transpose() * (options_.reading_time_jitter_s * options_.reading_time_jitter_s);
    p.covariance += p.jitter;
  }
  p.prior = p.have && s_->tracker.num_updates() >= options_.tracker_warmup_samples;
  report_.restarted = !p.have;
  return p;
}

const PoseReport& PoseEstimatorImpl::TooFewReadings(double t, int m) {
  Invalid(t, "");
  FormatMessage(&report_.message, "only %d usable readings (3 needed)", m);
  const std::vector<uint8_t>& candidates = s_->health.candidates();
  for (int i = 0; i < s_->n; ++i) {
    if (!candidates[i]) {
      if (!report_.excluded_ids.empty()) report_.excluded_ids.push_back(';');
      report_.excluded_ids.append(layout_.transducers[i].id);
    }
  }
  return report_;
}

// The snapshot fit converged to a pose the geometry determines.
bool PoseEstimatorImpl::SnapshotUsable(double t, int m, bool started) {
  const CableFit& fit = s_->snapshot;
  if (!started) {
    Invalid(t, "degenerate geometry: the heading scan found no pose (collinear cables?)");
    return false;
  }
  if (!fit.ok) {
    Invalid(t, "");
    FormatMessage(&report_.message,
                  fit.degenerate
                      ? "degenerate geometry: the %d usable cables do not determine the pose"
                      : "the fit of %d cables did not converge",
                  m);
    return false;
  }
  // Near-singular geometry (e.g. the machine on the anchor line, cables all
  // parallel): the covariance is finite but useless.
  const double sigma_pos = std::sqrt(std::max(0.0, fit.covariance(0, 0) + fit.covariance(1, 1)));
  if (!(sigma_pos <= options_.max_dilution * s_->min_sigma)) {
    Invalid(t, "");
    FormatMessage(&report_.message,
                  "degenerate geometry: position sigma %.4g %s exceeds %.4g %s (max_dilution x "
                  "sigma)",
                  sigma_pos, LengthUnitName(layout_.units), options_.max_dilution * s_->min_sigma,
                  LengthUnitName(layout_.units));
    return false;
  }
  return true;
}

// An isolation: the cables left out now stay excluded until readmitted, the
// bias EWMAs start again, the message names them.
void PoseEstimatorImpl::RecordIsolation(const ExclusionResult& exclusion,
                                        const std::vector<uint8_t>& candidates,
                                        const std::vector<uint8_t>& used) {
  std::vector<uint8_t>& now = s_->just_isolated;
  for (int i = 0; i < s_->n; ++i) {
    now[i] = i == exclusion.isolated ||
             (exclusion.num_isolated_together > 0 && candidates[i] && !used[i]);
  }
  if (report_.status == PoseStatus::kAlarm || exclusion.isolated < 0) return;
  s_->tests.ResetBias();
  report_.message.clear();
  for (int i = 0; i < s_->n; ++i) {
    if (!now[i]) continue;
    s_->health.Exclude(i);
    report_.transducers[i].reason.assign("isolated");
    report_.message.append(report_.message.empty() ? "isolated " : ", ");
    report_.message.append(layout_.transducers[i].id);
  }
  if (report_.prior_used) report_.message.append(" (with the predicted pose)");
}

// Per transducer: used, residual at the reported pose, standardised (used)
// or predictive (left out) residual; the ids left out. Returns how many are
// used.
int PoseEstimatorImpl::ReportTransducers(const Eigen::VectorXd& readings, const CableFit& fit,
                                         const std::vector<uint8_t>& used, bool* any_left_out) {
  int num_used = 0;
  *any_left_out = false;
  for (int i = 0; i < s_->n; ++i) {
    TransducerReport& tr = report_.transducers[i];
    tr.used = used[i] != 0;
    num_used += tr.used;
    if (!tr.used) {
      *any_left_out = true;
      if (!report_.excluded_ids.empty()) report_.excluded_ids.push_back(';');
      report_.excluded_ids.append(layout_.transducers[i].id);
    }
    if (!std::isfinite(readings[i])) continue;
    tr.residual = readings[i] - fit.lin.predicted[i];
    tr.normalized_residual = tr.used ? StandardisedResidual(fit.lin, fit.covariance, i)
                                     : PredictiveResidual(fit.lin, fit.covariance, i);
  }
  return num_used;
}

// A pose whose protection level exceeds what the user can accept is not
// available for guidance (the aviation rule PL > AL).
void PoseEstimatorImpl::ApplyAlertLimits() {
  if (!Trusted(report_.status)) return;
  if (report_.hpl > s_->alert_limit || report_.heading_pl_rad > s_->heading_alert_limit_rad) {
    report_.status = PoseStatus::kAlarm;
    const char* unit = LengthUnitName(layout_.units);
    if (report_.hpl > s_->alert_limit) {
      FormatMessage(&report_.message,
                    "protection level %.4g %s above the alert limit %.4g %s (heading level %.4g "
                    "deg)",
                    report_.hpl, unit, s_->alert_limit, unit, RadToDeg(report_.heading_pl_rad));
    } else {
      FormatMessage(&report_.message,
                    "heading protection level %.4g deg above the alert limit %.4g deg (protection "
                    "level %.4g %s)",
                    RadToDeg(report_.heading_pl_rad), RadToDeg(s_->heading_alert_limit_rad),
                    report_.hpl, unit);
    }
  }
}

// One sample, as named stages (docs/ESTIMATOR.md).
const PoseReport& PoseEstimatorImpl::Update(double t, const Eigen::VectorXd& readings,
                                            const AttitudeReading& attitude) {
  BeginReport();
  if (!AcceptInput(t, readings)) return report_;
  Stages& s = *s_;
  if (s.full_pose) {
    if (!std::isnan(attitude.roll_deg) || !std::isnan(attitude.pitch_deg)) {
      return Invalid(t,
                     "attitude readings given but the layout declares no inclinometer "
                     "(FORMATS.md: \"inclinometer\")");
    }
    s.full_pose->Update(t, readings, &report_);
    ApplyAlertLimits();
    return report_;
  }
  // 1. The track's prediction at the readings' sampling time.
  const double t_m = t - options_.reading_delay_s;
  const Prediction prediction = Predict(t_m);
  s.guard.NoteTrack(prediction.have);
  // The seam's attitude: the working layout's attachments tilted by it, z
  // from the floor under the predicted pose.
  attitude_note_.clear();
  bool attitude_accepted = true;
  if (s.attitude.Select(attitude, prediction.have ? &prediction.pose : nullptr, &layout_,
                        &attitude_accepted, &attitude_note_))
    s.fitter.solver().SetAttachments(layout_);
  if (!attitude_accepted) return Invalid(t, attitude_note_.c_str());
  // 2. Transducer health: reading checks and exclusions select the candidates.
  const int m = s.health.Check(t, readings, &report_.transducers);
  if (m < 3) return TooFewReadings(t, m);
  const std::vector<uint8_t>& candidates = s.health.candidates();
  // 3. Snapshot fit of the candidates.
  Pose2 robust_pose;
  CableFitter::SnapshotResult snap =
      s.fitter.FitSnapshot(readings, candidates, m, prediction.have ? &prediction.pose : nullptr,
                           s.thresholds, &s.snapshot, &robust_pose);
  // The snapshot again from `start` (a copy: the fit overwrites
  // s.snapshot.pose) once a stage moved the attachments.
  auto refit = [&](Pose2 start) {
    s.fitter.solver().SetAttachments(layout_);
    snap = s.fitter.FitSnapshot(readings, candidates, m, &start, s.thresholds, &s.snapshot,
                                &robust_pose);
  };
  // On a seam without a prediction, the floor under the fitted pose; then
  // the floor height the cables see (seam_attitude.h); the fit again if
  // either moved the attachments.
  if (snap.started && s.snapshot.ok &&
      s.attitude.Locate(s.snapshot.pose, &layout_, &attitude_note_))
    refit(s.snapshot.pose);
  if (snap.started && s.snapshot.ok && s.attitude.modelled() &&
      s.attitude.RefineZ(s.snapshot.pose, s.snapshot.lin.A, s.snapshot.lin.e, s.snapshot.covariance,
                         candidates, &layout_)) {
    const Pose2 start = s.snapshot.pose;
    refit(start);
    // Once the floor model has a reference, the refit with that height and
    // the height's prior term must be consistent (m - 3 dof: z is one more
    // unknown, its prior one more equation); otherwise what z took was a
    // cable's fault, not the floor, and it is left to the tests.
    if (s.attitude.has_reference() && s.snapshot.ok &&
        s.thresholds.Inconsistent(s.snapshot.chi2 + s.attitude.FloorPriorChi2(),
                                  s.snapshot.m - 3)) {
      s.attitude.UndoRefineZ(&layout_);
      refit(start);
    }
  }
  if (!SnapshotUsable(t, m, snap.started)) return report_;
  // 4. Consistency tests, the snapshot's chi-square with the residual
  // covariance a calibrated layout's error adds allowed for.
  const bool calibrated = s.calibration.has_covariance();
  const double chi2_scale =
      calibrated ? 1.0 + s.calibration.ResidualVarianceMax(s.snapshot.pose, candidates,
                                                           &s.calibration_residual_variance)
                 : 1.0;
  const ConsistencyResult tests =
      s.tests.Test(readings, candidates, m, s.snapshot, prediction, s.fitter.solver(), chi2_scale,
                   calibrated ? &s.calibration_residual_variance : nullptr);
  // 5. Exclusion of what the tests detected.
  ExclusionResult exclusion = s.exclusion.Run(readings, candidates, m, s.snapshot, robust_pose,
                                              tests, prediction, &report_.message);
  report_.prior_used = exclusion.prior_used;
  // An isolation a seam tilt explains as well is not trusted where the
  // attitude is not modelled (attitude_hypothesis.h), an alarm it explains
  // says so, and a consistent sample it fits significantly better is an
  // alarm too.
  const bool tilt_explains =
      !s.attitude.modelled() && m >= 5 && TiltExplains(exclusion, candidates);
  if (tilt_explains) {
    exclusion.status = PoseStatus::kAlarm;
    exclusion.isolated = -1;
    exclusion.num_isolated_together = 0;
  }
  const std::vector<uint8_t>& used = tilt_explains ? candidates : s.exclusion.used();
  report_.status = exclusion.status;
  // 6. Integrity guard: the three-cable branch, the undetected-error bound,
  // reachability, weak-geometry passages, the exclusion monitor.
  IntegrityGuard::BranchResult branch;
  branch.fit = tilt_explains ? &s.snapshot : &s.exclusion.fit();
  if (report_.status != PoseStatus::kAlarm) {
    branch = s.guard.CheckBranch(readings, used, s.exclusion.fit(), s.fitter, prediction,
                                 &report_.message);
  }
  const CableFit& fit = *branch.fit;
  const bool branch_ambiguous = branch.ambiguous;
  if (branch_ambiguous) report_.status = PoseStatus::kAlarm;
  RecordIsolation(exclusion, candidates, used);
  bool any_left_out = false;
  const int num_used = ReportTransducers(readings, fit, used, &any_left_out);
  if (report_.status == PoseStatus::kOk && any_left_out) report_.status = PoseStatus::kExcluded;
  int weakest = -1;
  const double undetected = s.guard.UndetectedErrorSigmas(fit, used, num_used, &weakest);
  report_.undetected_error_sigmas = undetected;
  if (Trusted(report_.status) && num_used >= 4 &&
      undetected > options_.max_undetected_error_sigmas) {
    report_.status = PoseStatus::kAlarm;
    FormatMessage(&report_.message,
                  "weak geometry: an undetected fault on %s could move the pose %.3g sigma",
                  layout_.transducers[std::max(0, weakest)].id.c_str(), undetected);
  }
  if (Trusted(report_.status) && !s.guard.Reachable(t, fit, num_used, &report_.message))
    report_.status = PoseStatus::kAlarm;
  // Three cables on the verified branch whose geometry only misses the
  // budget: the pose is imprecise, not on another solution; the track coasts
  // through it (step 9) and keeps the branch for when the geometry returns.
  bool three_cable_weak = false;
  if (Trusted(report_.status) && !s.guard.ThreeCableGeometryGood(fit, num_used, &report_.message)) {
    report_.status = PoseStatus::kAlarm;
    three_cable_weak = prediction.prior;
  }
  // Through weak geometry the pose must follow the track from before it.
  IntegrityGuard::PassageResult passage;
  if (Trusted(report_.status)) {
    passage = s.guard.Passage(t_m, fit, prediction.jitter, num_used, undetected, s.tracker,
                              &report_.message);
    if (!passage.ok) report_.status = PoseStatus::kAlarm;
  }
  const bool passage_broken = !passage.ok;
  // Keep watching what was isolated with no redundancy left.
  if (Trusted(report_.status) && num_used == 3) {
    if (!s.monitor.Explained(t, readings, fit, used, s.thresholds.w, &report_.message))
      report_.status = PoseStatus::kAlarm;
    if (exclusion.isolated >= 0 && Trusted(report_.status))
      s.monitor.Start(t, readings, fit, s.just_isolated);
  } else if (Trusted(report_.status) && num_used >= 4) {
    s.monitor.Clear();
  }
  // 7. Alarm hold.
  HoldInput hold;
  hold.unresolved = (exclusion.status == PoseStatus::kAlarm && m >= 4) || passage_broken;
  // An alarm in weak geometry is held against the track from before it (the
  // current one may already follow another exact solution); one raised
  // because the pose left that track ends only where the readings vouch for
  // themselves.
  if (passage_broken || (hold.unresolved && s.guard.in_passage())) {
    hold.track_before = &s.guard.passage_track();
    hold.track_before_t_m = s.guard.passage_start_t_m();
    hold.vouch_only = passage_broken;
  }
  hold.branch_ambiguous = branch_ambiguous;
  hold.resolved = (exclusion.isolated >= 0 && report_.status != PoseStatus::kAlarm) ||
                  s.health.any_newly_failed();
  hold.status = report_.status;
  hold.t_m = t_m;
  hold.pose = fit.pose;
  hold.covariance = fit.covariance;
  hold.jitter = prediction.jitter;
  hold.num_used = num_used;
  hold.undetected_error_sigmas = undetected;
  report_.status = s.hold.Apply(hold, s.tracker, &report_.message, &report_.alarm_held);
  // 8. Protection levels of the reported fit.
  report_.num_used = num_used;
  report_.chi2 = fit.chi2;
  report_.dof = num_used - 3;
  report_.chi2_threshold = s.thresholds.Chi2(num_used - 3);
  double hpl = std::numeric_limits<double>::infinity(), heading_pl = hpl;
  if (report_.status != PoseStatus::kAlarm) {
    // Pairs of faults too, where there are enough candidates to bound them.
    const std::vector<uint8_t>& monitored = s.health.passing();
    const int c = static_cast<int>(std::count(monitored.begin(), monitored.end(), 1));
    const bool dual = c >= 5 && c <= options_.dual_fault_max_cables;
    const int hypotheses = dual ? num_used + 1 + c * (c - 1) / 2 : 0;
    const ProtectionLevelResult pl =
        s.protection.Compute(fit.lin.A, used, fit.covariance, fit.lin.e, any_left_out, hypotheses);
    hpl = pl.hpl;
    heading_pl = pl.heading_pl_rad;
    if (dual) {
      ProtectionLevel::PredictionCheck check;
      if (prediction.prior) {
        check.offset =
            Eigen::Vector3d(prediction.pose.x - fit.pose.x, prediction.pose.y - fit.pose.y,
                            WrapAngle(prediction.pose.heading_rad - fit.pose.heading_rad));
        check.covariance = prediction.covariance;
        check.detection =
            std::sqrt(s.thresholds.Chi2(std::max(1, num_used - 3))) + s.thresholds.integrity;
        check.threshold = s.thresholds.sound_exclusion;
      }
      const ProtectionLevel::DualFaultBound d =
          s.protection.ComputeDualFault(fit.lin.A, fit.lin.e, monitored, used, fit.covariance,
                                        hypotheses, prediction.prior ? &check : nullptr);
      hpl = std::max(hpl, d.hpl);
      heading_pl = std::max(heading_pl, d.heading_pl_rad);
      report_.unbounded_fault_pairs = d.unbounded_pairs;
    }
    if (passage.in_passage) {
      hpl = std::max(hpl, passage.hpl_floor);
      heading_pl = std::max(heading_pl, passage.heading_pl_floor);
    } else if (Trusted(report_.status)) {
      s.guard.NoteProtectionLevels(hpl, heading_pl);
    }
  }
  // 9. What this sample leaves for the next: readmissions, the test window,
  // the track. A held sample is not trusted: it feeds neither (a track that
  // followed it would follow the fault, and its prior then isolate a healthy
  // cable).
  const bool trusted = Trusted(report_.status);
  if (trusted) s.guard.NoteTrusted(t, fit, num_used);
  s.health.Finish(t, readings, trusted, used, s.just_isolated, report_.transducers, s.thresholds.w);
  s.tests.Finish(report_.status == PoseStatus::kOk && exclusion.isolated < 0);
  if (trusted) {
    s.tracker.Update(t_m, fit.pose,
                     fit.covariance + prediction.jitter +
                         s.guard.UndetectedShiftCovariance(fit, used, num_used));
  } else if ((branch_ambiguous && branch.on_track) || three_cable_weak ||
             (report_.alarm_held && s.hold.branch_only() && prediction.prior)) {
    // Where the branches meet (or three cables fix the pose too loosely) the
    // readings cannot correct the track: it coasts on its model, and decides
    // the branch when they separate.
    s.tracker.Coast(t_m);
  } else if (report_.status == PoseStatus::kAlarm && m == 3) {
    // No redundancy to judge: follow the cables so an alarm does not hold.
    s.tracker.Restart(t_m, s.snapshot.pose, s.snapshot.covariance);
  }
  // 10. The pose at the row time, then the alert limits.
  const RowTimePose out =
      ReportAtRowTime(options_, s.motion, s.thresholds.integrity, t, t_m, fit.pose, fit.covariance,
                      hpl, heading_pl, trusted, s.tracker);
  report_.pose = out.pose;
  report_.covariance = out.covariance;
  report_.hpl = out.hpl;
  report_.heading_pl_rad = out.heading_pl_rad;
  AddCalibrationUncertainty(t, used, num_used);
  // 12. The attitude's uncertainty (a considered parameter), the full pose.
  if (s.attitude.modelled()) {
    AddAttitudeUncertainty(used, fit.covariance);
    if (trusted) s.attitude.Follow(fit.pose);
  }
  if (!attitude_note_.empty()) {
    if (!report_.message.empty()) report_.message.append("; ");
    report_.message.append(attitude_note_);
  }
  FillFullPose();
  ApplyAlertLimits();
  return report_;
}

// 11. A calibrated layout's own uncertainty: its covariance through the fit
// of the cables used (a static error: the fused track does not average it),
// the protection levels grown by its terms, and the region check.
void PoseEstimatorImpl::AddCalibrationUncertainty(double t, const std::vector<uint8_t>& used,
                                                  int num_used) {
  Stages& s = *s_;
  report_.outside_calibration_region = s.calibration.Outside(report_.pose);
  report_.calibration_covariance.setZero();
  if (!s.calibration.has_covariance()) return;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  if (s.tracker.Tracking(t)) velocity = s.tracker.state().tail<3>();
  if (!s.calibration.PoseCovariance(report_.pose, used, &velocity, &report_.calibration_covariance))
    return;
  report_.covariance += report_.calibration_covariance;
  AddConsideredProtection(report_.calibration_covariance, num_used);
}

// A considered parameter's share P of the covariance (a static error) grows
// the protection levels by K_md(N) sqrt(lambda_max(P_xy)) and K1(N) sqrt(P_hh)
// (CalibrationProtection's terms, from the protection levels' tables).
void PoseEstimatorImpl::AddConsideredProtection(const Eigen::Matrix3d& P, int num_used) {
  if (num_used < 1) return;
  report_.hpl += s_->protection.k_md(num_used) * MaxPositionSigma(P);
  report_.heading_pl_rad += s_->protection.k_md1(num_used) * std::sqrt(std::max(0.0, P(2, 2)));
}

// The fit's sensitivity to the attitude it assumed, through the cables used:
// its covariance is added to the pose's (a static error: the fused track does
// not average it) and the protection levels grow by its terms at the
// integrity risk (K_md for the position, K1 for the heading, as
// protection_level.h splits the risk over the N + 1 hypotheses).
void PoseEstimatorImpl::AddAttitudeUncertainty(const std::vector<uint8_t>& used,
                                               const Eigen::Matrix3d& P0) {
  Eigen::Matrix3d P_att, cross;
  s_->attitude.Covariance(report_.pose, used, P0, &P_att, &cross);
  report_.attitude_covariance = P_att;
  report_.covariance += P_att;
  AddConsideredProtection(P_att, report_.num_used);
  // Cross terms into the full covariance (x, y, z, roll, pitch, heading).
  constexpr int kPlanarIndex[3] = {kPoseX, kPoseY, kPoseHeading};
  constexpr int kAttitudeIndex[3] = {kPoseZ, kPoseRoll, kPosePitch};
  Eigen::Matrix<double, 6, 6>& F = report_.full_covariance;
  F.setZero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      F(kAttitudeIndex[r], kAttitudeIndex[c]) = s_->attitude.covariance()(r, c);
      F(kPlanarIndex[r], kAttitudeIndex[c]) = cross(r, c);
      F(kAttitudeIndex[c], kPlanarIndex[r]) = cross(r, c);
    }
  }
}

bool PoseEstimatorImpl::TiltExplains(const ExclusionResult& exclusion,
                                     const std::vector<uint8_t>& candidates) {
  Stages& s = *s_;
  if (!s.snapshot.ok) return false;
  const AttitudeExplanation x = s.tilt.Test(s.snapshot, candidates, s.thresholds, report_.t);
  // Tracked unless the sample isolates a cable (the fault's step stays out).
  if (exclusion.status != PoseStatus::kExcluded || x.plausible) s.tilt.Track(x, report_.t);
  if (exclusion.status == PoseStatus::kOk) {
    if (!x.detected) return false;
    FormatMessage(&report_.message,
                  "the readings fit a machine tilted by roll %.2g deg, pitch %.2g deg better than "
                  "a level one (chi2 %.4g -> %.4g): the planar model takes the seam as level "
                  "(declare the layout's inclinometer, or full_pose_from_cables)",
                  RadToDeg(x.roll_rad), RadToDeg(x.pitch_rad), x.chi2_before, x.chi2_after);
    return true;
  }
  if (!x.plausible) return false;
  const int isolated = exclusion.isolated;
  FormatMessage(&report_.message,
                "the readings disagree as a machine tilted by roll %.2g deg, pitch %.2g deg would "
                "(chi2 %.4g -> %.4g on %d dof): the planar model takes the seam as level, so %s is "
                "not isolated (declare the layout's inclinometer, or full_pose_from_cables)",
                RadToDeg(x.roll_rad), RadToDeg(x.pitch_rad), x.chi2_before, x.chi2_after, x.dof,
                isolated >= 0 ? layout_.transducers[isolated].id.c_str() : "no cable");
  return true;
}

// full_pose and the planar block of full_covariance from the report.
void PoseEstimatorImpl::FillFullPose() {
  if (!s_) {
    report_.attitude_source = AttitudeSource::kPlanar;
    report_.full_pose = Pose3(report_.pose);
    return;
  }
  if (s_->full_pose) {  // the invalid rows of the full-pose path
    report_.attitude_source = AttitudeSource::kCables;
    report_.full_pose = Pose3(report_.pose);
    return;
  }
  const SeamAttitude& a = s_->attitude;
  report_.attitude_source = a.modelled() ? a.source() : AttitudeSource::kPlanar;
  report_.full_pose = Pose3(report_.pose);
  if (a.modelled()) {
    report_.full_pose.z = a.z();
    report_.full_pose.roll_rad = a.roll_rad();
    report_.full_pose.pitch_rad = a.pitch_rad();
  } else {
    report_.full_covariance.setZero();
  }
  constexpr int kPlanarIndex[3] = {kPoseX, kPoseY, kPoseHeading};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      report_.full_covariance(kPlanarIndex[r], kPlanarIndex[c]) = report_.covariance(r, c);
}

}  // namespace internal

PoseEstimator::PoseEstimator(const Layout& layout, const PoseEstimatorOptions& options)
    : impl_(new internal::PoseEstimatorImpl(layout, options)) {}
PoseEstimator::~PoseEstimator() = default;
PoseEstimator::PoseEstimator(PoseEstimator&&) noexcept = default;
PoseEstimator& PoseEstimator::operator=(PoseEstimator&&) noexcept = default;
const PoseReport& PoseEstimator::Update(double t, const Eigen::VectorXd& readings) {
  return impl_->Update(t, readings, AttitudeReading());
}
const PoseReport& PoseEstimator::Update(double t, const Eigen::VectorXd& readings,
                                        const AttitudeReading& attitude) {
  return impl_->Update(t, readings, attitude);
}
void PoseEstimator::Reset() { impl_->Reset(); }
const Status& PoseEstimator::status() const { return impl_->status_; }
const Layout& PoseEstimator::layout() const { return impl_->base_layout_; }
const PoseEstimatorOptions& PoseEstimator::options() const { return impl_->options_; }

}  // namespace wirepose
