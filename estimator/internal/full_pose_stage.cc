#include "estimator/internal/full_pose_stage.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/internal/integrity_guard.h"
#include "estimator/internal/message.h"
#include "estimator/internal/row_time_report.h"

namespace wirepose {
namespace internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kPlanarIndex[3] = {kPoseX, kPoseY, kPoseHeading};
constexpr int kAttitudeIndex[3] = {kPoseZ, kPoseRoll, kPosePitch};

// IC 9254's seam: "gradient does not typically exceed 5 deg over an
// occasional roll between 20 to 50 ft wide" (SCENARIO.md).
constexpr double kSeamGradientDeg = 5.0;

Eigen::Matrix3d PlanarBlock(const Matrix6d& P) {
  Eigen::Matrix3d B;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) B(r, c) = P(kPlanarIndex[r], kPlanarIndex[c]);
  return B;
}

// B (x, y, heading) in the six states' order, zero elsewhere.
Matrix6d FromPlanarBlock(const Eigen::Matrix3d& B) {
  Matrix6d P = Matrix6d::Zero();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) P(kPlanarIndex[r], kPlanarIndex[c]) = B(r, c);
  return P;
}

// sqrt of the largest eigenvalue of the xy block (closed form of a 2 x 2).
double MaxXySigma(const Matrix6d& P) {
  const double a = P(0, 0), b = P(0, 1), d = P(1, 1);
  const double lambda = 0.5 * (a + d) + std::sqrt(0.25 * (a - d) * (a - d) + b * b);
  return std::sqrt(std::max(0.0, lambda));
}

bool Trusted(PoseStatus s) { return s == PoseStatus::kOk || s == PoseStatus::kExcluded; }

}  // namespace

FullPoseStage::FullPoseStage(const Layout& layout, const PoseEstimatorOptions& options,
                             const Thresholds& thresholds, const ProtectionLevel& protection,
                             const ReadingCheckLimits& motion, TransducerHealth* health,
                             ConstantVelocityTracker* tracker, CableFitter* fitter, AlarmHold* hold)
    : layout_(layout),
      options_(options),
      thresholds_(thresholds),
      protection_(protection),
      motion_(motion),
      health_(health),
      tracker_(tracker),
      fitter_(fitter),
      hold_(hold),
      n_(layout.num_transducers()) {
  min_sigma_ = layout.transducers[0].sigma;
  for (const Transducer& tr : layout.transducers) min_sigma_ = std::min(min_sigma_, tr.sigma);
  fit_options_.max_iterations = std::max(options.max_iterations, 1) + 10;
  fit_options_.max_position_sigma = options.max_dilution * min_sigma_;
  fit_options_.max_angle_sigma_rad = DegToRad(options.full_pose_max_angle_sigma_deg);
  // The seam's rates at the machine's speed limit: the height changes at
  // most speed x tan(gradient); the attitude by the option's rate.
  z_rate_ = motion.max_speed * std::tan(DegToRad(kSeamGradientDeg));
  angle_rate_ = DegToRad(options.full_pose_attitude_rate_deg_per_s);
  // The planar guard's quantiles: radial for the position (chi-square 2
  // tail, protection_level.h), one-dimensional for the heading.
  k_position_ = std::sqrt(-2.0 * std::log(options.integrity_risk));
  k_heading_ = thresholds.integrity;
  // What the machine can move in 5 s (the planar guard's cap).
  constexpr double kShiftCapS = 5.0;
  const double cap[6] = {motion.max_speed, motion.max_speed, z_rate_,
                         angle_rate_,      angle_rate_,      motion.max_yaw_rate_rad_per_s};
  for (int k = 0; k < 6; ++k) shift_cap_[k] = cap[k] * kShiftCapS;
  used_.assign(n_, 0);
  trial_.assign(n_, 0);
  just_isolated_.assign(n_, 0);
  snapshot_.Resize(n_);
  // The fits are copied and swapped per sample: room for any reason text
  // up front, so that no update allocates (docs/PERFORMANCE.md).
  for (FullPoseFit* f : {&fit_, &loo_, &best_, &best_prior_}) f->reason.reserve(256);
}

void FullPoseStage::Reset() {
  has_attitude_ = false;
  has_last_ = false;
  passage_.in = false;
}

void FullPoseStage::Compose(const Pose2& planar, const Eigen::Matrix3d& planar_P,
                            const Eigen::Vector3d& attitude, const Eigen::Matrix3d& attitude_P,
                            double attitude_t, double t_m, Pose3* pose,
                            Matrix6d* covariance) const {
  const double dt = std::max(0.0, t_m - attitude_t);
  *pose = Pose3(planar);
  pose->z = attitude[0];
  pose->roll_rad = attitude[1];
  pose->pitch_rad = attitude[2];
  covariance->setZero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      (*covariance)(kPlanarIndex[r], kPlanarIndex[c]) = planar_P(r, c);
      (*covariance)(kAttitudeIndex[r], kAttitudeIndex[c]) = attitude_P(r, c);
    }
  }
  const double walk[3] = {z_rate_ * dt, angle_rate_ * dt, angle_rate_ * dt};
  for (int k = 0; k < 3; ++k)
    (*covariance)(kAttitudeIndex[k], kAttitudeIndex[k]) += walk[k] * walk[k];
}

FullPoseStage::Prediction6 FullPoseStage::Predict(double t_m) const {
  Prediction6 p;
  Pose2 planar;
  Eigen::Matrix3d Pp;
  if (!has_attitude_ || !tracker_->Predict(t_m, &planar, &Pp)) return p;
  p.have = true;
  p.prior = tracker_->num_updates() >= options_.tracker_warmup_samples;
  // The sampling-time jitter moves the fit along the track's velocity
  // (the planar path's term; it enters every test through the sum of the
  // prediction's covariance and the fit's).
  const Eigen::Vector3d v = tracker_->state().tail<3>();
  p.jitter = v * v.transpose() * (options_.reading_time_jitter_s * options_.reading_time_jitter_s);
  Compose(planar, Pp + p.jitter, attitude_, attitude_P_, attitude_t_, t_m, &p.pose, &p.covariance);
  return p;
}

double FullPoseStage::PredictionNis(const Prediction6& p, const Pose3& pose,
                                    const Matrix6d& P) const {
  Pose3::Vector6d d = pose.ToVector() - p.pose.ToVector();
  d[kPoseHeading] = WrapAngle(d[kPoseHeading]);
  const Matrix6d S = P + p.covariance;
  return d.dot(S.ldlt().solve(d));
}

void FullPoseStage::Invalid(const char* what, PoseReport* report) {
  report->status = PoseStatus::kInvalid;
  report->covariance.setZero();
  report->full_covariance.setZero();
  report->hpl = kNaN;
  report->heading_pl_rad = kNaN;
  report->num_used = 0;
  report->chi2 = kNaN;
  report->dof = 0;
  report->chi2_threshold = kNaN;
  report->undetected_error_sigmas = kNaN;
  report->attitude_source = AttitudeSource::kCables;
  report->full_pose = has_last_ ? last_pose_ : Pose3(report->pose);
  report->message.assign(what);
  report->excluded_ids.clear();
  const std::vector<uint8_t>& candidates = health_->candidates();
  for (int i = 0; i < n_; ++i) {
    if (candidates.size() == static_cast<size_t>(n_) && candidates[i]) continue;
    if (!report->excluded_ids.empty()) report->excluded_ids.push_back(';');
    report->excluded_ids.append(layout_.transducers[i].id);
  }
}

int FullPoseStage::Inseparable(int j, const Matrix6d& P) const {
  const std::vector<uint8_t>& candidates = health_->candidates();
  const Pose3::Vector6d aj = fit_.A.row(j).transpose();
  const Pose3::Vector6d Paj = P * aj;
  const double mjj = 1.0 - aj.dot(Paj);
  for (int k = 0; k < n_; ++k) {
    if (!candidates[k] || k == j) continue;
    const Pose3::Vector6d ak = fit_.A.row(k).transpose();
    const double mkk = 1.0 - ak.dot(P * ak);
    // A vanishing signature (not detectable) is inseparable from any.
    if (!(mjj > 1e-12) || !(mkk > 1e-12)) return k;
    if (std::abs(ak.dot(Paj)) / std::sqrt(mjj * mkk) > thresholds_.cos_min_angle) return k;
  }
  return -1;
}

int FullPoseStage::Isolate(const Eigen::VectorXd& readings, const Prediction6& prediction, int m,
                           bool* with_prediction, std::string* message) {
  const std::vector<uint8_t>& candidates = health_->candidates();
  *with_prediction = false;
  const bool prior = prediction.prior;
  const int rest_dof = m - 7;
  const double nis_limit = thresholds_.Chi2(6);
  // The prediction as a prior on the six states (the planar track's x, y,
  // heading and the attitude random walk's z, roll, pitch).
  Matrix6d prior_information = Matrix6d::Zero();
  if (prior) prior_information = prediction.covariance.ldlt().solve(Matrix6d::Identity());
  int snapshot_count = 0, snapshot_cable = -1, plausible_count = 0, plausible_cable = -1;
  double best_stat = kInf;
  int best_stat_cable = -1;
  for (int j = 0; j < n_; ++j) {
    if (!candidates[j]) continue;
    trial_ = candidates;
    trial_[j] = 0;
    FitFullPose(layout_, readings, trial_, fit_.pose, fit_options_, &loo_);
    if (!loo_.identifiable) continue;
    if (rest_dof >= 1 && thresholds_.Inconsistent(loo_.chi2, rest_dof)) continue;
    const Eigen::Matrix<double, 1, 6> a = loo_.A.row(j);
    // a. The snapshot's hypothesis (the prediction, when warmed up, must agree).
    if (rest_dof >= 1 &&
        !(prior && PredictionNis(prediction, loo_.pose, loo_.covariance) > nis_limit)) {
      const double predictive = loo_.e[j] / std::sqrt(1.0 + a.dot(loo_.covariance * a.transpose()));
      if (std::abs(predictive) > thresholds_.w) {
        ++snapshot_count;
        snapshot_cable = j;
        best_ = loo_;
      }
    }
    // b. Plausible with the prediction: the rest's chi-square plus its pose
    // against the prediction in all six states (to first order the
    // chi-square of the rest fitted with the prediction as a prior, m - 1
    // dof) within its quantile at the false-alarm probability (the test the
    // snapshot's rest passes, with the prior's rows added).
    if (!prior) continue;
    const double stat = loo_.chi2 + PredictionNis(prediction, loo_.pose, loo_.covariance);
    if (stat < best_stat) {
      best_stat = stat;
      best_stat_cable = j;
    }
    if (!(stat <= thresholds_.Chi2(m - 1))) continue;
    ++plausible_count;
    plausible_cable = j;
    best_prior_ = loo_;
  }
  int close = -1;
  // a. The snapshot, when it names one separable cable (and, when warmed up,
  // that cable's rest agrees best with the prediction: a fault the track has
  // partly followed can leave a healthy cable the snapshot's only
  // hypothesis).
  if (snapshot_count == 1) {
    close = Inseparable(snapshot_cable, fit_.covariance);
    if (close < 0 && (!prior || best_stat_cable == snapshot_cable)) return snapshot_cable;
  }
  const int count = prior ? plausible_count : snapshot_count;
  const int cable = prior ? plausible_cable : snapshot_cable;
  if (prior && plausible_count == 1) {
    // b. The one plausible cable must disagree with the rest + prior (one
    // Gauss-Newton step of the prior from the rest's fit) and be separable
    // in the parity space of cables + prior.
    const FullPoseFit& f = best_prior_;
    const Matrix6d info = f.information + prior_information;
    const Eigen::LDLT<Matrix6d> ldlt(info);
    const Matrix6d P_aug = ldlt.solve(Matrix6d::Identity());
    Pose3::Vector6d dp = prediction.pose.ToVector() - f.pose.ToVector();
    dp[kPoseHeading] = WrapAngle(dp[kPoseHeading]);
    const Pose3::Vector6d dx = P_aug * (prior_information * dp);
    const Eigen::Matrix<double, 1, 6> a = f.A.row(cable);
    const double predictive =
        (f.e[cable] - a.dot(dx)) / std::sqrt(1.0 + a.dot(P_aug * a.transpose()));
    if (std::abs(predictive) > thresholds_.w) {
      const Matrix6d P_full =
          (fit_.information + prior_information).ldlt().solve(Matrix6d::Identity());
      close = Inseparable(cable, P_full);
      if (close < 0) {
        *with_prediction = true;
        return cable;
      }
    } else {
      FormatMessage(message,
                    "the readings disagree (chi2 %.4g on %d dof) and only %s could explain it "
                    "but it agrees with the others and the predicted pose (w %.3g)",
                    fit_.chi2, m - 6, layout_.transducers[cable].id.c_str(), predictive);
      return -1;
    }
  }
  if (count == 1 && close >= 0) {
    FormatMessage(message,
                  "the readings disagree (chi2 %.4g on %d dof) and only %s explains it but its "
                  "signature is within %.3g deg of %s's%s",
                  fit_.chi2, m - 6, layout_.transducers[cable].id.c_str(),
                  options_.min_signature_angle_deg, layout_.transducers[close].id.c_str(),
                  prior ? " with the predicted pose" : "");
  } else {
    FormatMessage(message,
                  count == 0 ? "the readings disagree (chi2 %.4g on %d dof) and no single cable "
                               "explains it"
                             : "the readings disagree (chi2 %.4g on %d dof) and %d cables could "
                               "explain it",
                  fit_.chi2, m - 6, count);
  }
  return -1;
}

bool FullPoseStage::ProtectionLevels(bool fault_excluded, double* hpl, double* heading_pl) const {
  const int N = fit_.m;
  const Matrix6d& P0 = fit_.covariance;
  const double k_md = protection_.k_md(N), k1 = protection_.k_md1(N), k_fa = protection_.k_fa(N);
  *hpl = k_md * MaxXySigma(P0);
  *heading_pl = k1 * std::sqrt(std::max(0.0, P0(kPoseHeading, kPoseHeading)));
  if (N <= 6) {
    if (!fault_excluded) *hpl = *heading_pl = kInf;
    return true;
  }
  bool flagged = false;
  for (int i = 0; i < n_; ++i) {
    if (!used_[i]) continue;
    // Without cable i (Sherman-Morrison): P_i = P0 + P0 a a^T P0 / r_i with
    // the redundancy number r_i = 1 - a^T P0 a; near 0 the fit without i is
    // undetermined and a fault on i undetectable.
    const Pose3::Vector6d a = fit_.A.row(i).transpose();
    const Pose3::Vector6d Pa = P0 * a;
    const double r = 1.0 - a.dot(Pa);
    if (!(r > 1e-9)) {
      *hpl = *heading_pl = kInf;
      return !flagged;
    }
    const Matrix6d dP = Pa * Pa.transpose() / r;
    const Matrix6d P_i = P0 + dP;
    // Linearised about the fit: the fit without i moves by -P_i a_i e_i.
    const Pose3::Vector6d delta = -(P_i * a) * fit_.e[i];
    const double ss_xy = MaxXySigma(dP);
    const double ss_h = std::sqrt(std::max(0.0, dP(kPoseHeading, kPoseHeading)));
    if (delta.head<2>().norm() > k_fa * ss_xy || std::abs(delta[kPoseHeading]) > k_fa * ss_h)
      flagged = true;
    *hpl = std::max(*hpl, k_fa * ss_xy + k_md * MaxXySigma(P_i));
    *heading_pl = std::max(
        *heading_pl, k_fa * ss_h + k1 * std::sqrt(std::max(0.0, P_i(kPoseHeading, kPoseHeading))));
  }
  return !flagged;
}

double FullPoseStage::UndetectedErrorSigmas(int num_used) const {
  if (num_used <= 6) return kInf;
  int worst = -1;
  return UndetectedErrorBound<6>(fit_.A, fit_.covariance, used_, thresholds_.Chi2(num_used - 6),
                                 &worst);
}

bool FullPoseStage::CoastPassageTrack(double t_m, Pose3* pose, Matrix6d* covariance) const {
  Pose2 planar;
  Eigen::Matrix3d Pp;
  if (!passage_has_attitude_ || !passage_track_.Extrapolate(t_m, &planar, &Pp)) return false;
  Compose(planar, Pp, passage_attitude_, passage_attitude_P_, passage_attitude_t_, t_m, pose,
          covariance);
  return true;
}

FullPoseStage::PassageResult FullPoseStage::Passage(double t_m, int num_used, double undetected,
                                                    const Eigen::Matrix3d& jitter,
                                                    std::string* message) {
  PassageResult r;
  if (num_used <= 6) {  // no redundancy: the levels are unbounded anyway
    passage_.in = false;
    return r;
  }
  const bool weak = !(undetected <= options_.alarm_release_max_undetected_sigmas);
  bool checked = false;
  if (passage_.Step(t_m, weak, &checked)) {
    // The track and the attitude as they were (before this sample's update).
    passage_track_ = *tracker_;
    passage_has_attitude_ = has_attitude_;
    passage_attitude_t_ = attitude_t_;
    passage_attitude_ = attitude_;
    passage_attitude_P_ = attitude_P_;
  }
  if (!checked) return r;
  r.in_passage = true;
  Pose3 coasted;
  Matrix6d coasted_cov;
  if (!CoastPassageTrack(t_m, &coasted, &coasted_cov)) return r;  // no track to follow
  Pose3::Vector6d nu = fit_.pose.ToVector() - coasted.ToVector();
  nu[kPoseHeading] = WrapAngle(nu[kPoseHeading]);
  const Matrix6d S = coasted_cov + fit_.covariance + FromPlanarBlock(jitter);
  if (!(nu.dot(S.ldlt().solve(nu)) <= thresholds_.Chi2(6))) {
    r.ok = false;
    passage_.Left(t_m, options_.alarm_release_max_undetected_sigmas, message);
    return r;
  }
  r.hpl_floor = passage_.HplFloor(nu.head<2>().norm(), k_position_ * MaxXySigma(coasted_cov));
  r.heading_pl_floor = passage_.HeadingPlFloor(
      std::abs(nu[kPoseHeading]),
      k_heading_ * std::sqrt(std::max(0.0, coasted_cov(kPoseHeading, kPoseHeading))));
  return r;
}

void FullPoseStage::Update(double t, const Eigen::VectorXd& readings, PoseReport* report) {
  report->attitude_source = AttitudeSource::kCables;
  const double t_m = t - options_.reading_delay_s;
  // 1. Prediction and the health stage.
  const Prediction6 prediction = Predict(t_m);
  report->restarted = !prediction.have;
  const int m = health_->Check(t, readings, &report->transducers);
  const std::vector<uint8_t>& candidates = health_->candidates();
  if (m < 6) {
    Invalid("", report);
    FormatMessage(&report->message, "only %d usable readings (6 needed for the full pose)", m);
    return;
  }
  // 2. The six-state fit, from the prediction, the last pose or the planar fit.
  bool fitted = false;
  for (int attempt = 0; attempt < 2 && !fitted; ++attempt) {
    Pose3 start;
    if (attempt == 0 && prediction.have) {
      start = prediction.pose;
    } else if (attempt == 0 && has_last_ && t_m - last_t_ <= options_.max_gap_s) {
      start = last_pose_;
    } else {
      Pose2 robust_pose;
      const CableFitter::SnapshotResult s = fitter_->FitSnapshot(
          readings, candidates, m, nullptr, thresholds_, &snapshot_, &robust_pose);
      if (!s.started) break;
      start = Pose3(snapshot_.ok ? snapshot_.pose : robust_pose);
      attempt = 1;
    }
    FitFullPose(layout_, readings, candidates, start, fit_options_, &fit_);
    fitted = fit_.converged;
  }
  if (!fitted) {
    Invalid(fit_.reason.empty() ? "the full-pose fit found no start" : fit_.reason.c_str(), report);
    return;
  }
  if (!fit_.identifiable) {
    Invalid(fit_.reason.c_str(), report);
    return;
  }
  // The geometry must also determine the pose at the fitted position with
  // the machine level: the seam keeps the true attitude within 5 deg of it
  // (IC 9254), and a fit the geometry determines only at a tilt the seam
  // does not have is a wrong solution along a direction it does not see
  // (e.g. a 10 deg roll on ic9254_six_in.json).
  const Pose3 level(fit_.pose.x, fit_.pose.y, fit_.pose.z, 0.0, 0.0, fit_.pose.heading_rad);
  FullPoseInformation(layout_, level, candidates, &loo_, &level_information_);
  if (!FullPoseIdentifiable(layout_, level_information_, fit_options_, nullptr, &loo_.reason)) {
    loo_.reason.append(" (at the fitted position with the machine level)");
    Invalid(loo_.reason.c_str(), report);
    return;
  }
  // 3. Consistency: chi-square on m - 6 dof, the prediction on 6.
  report->message.clear();
  const double nis_limit = thresholds_.Chi2(6);
  bool inconsistent = thresholds_.Inconsistent(fit_.chi2, m - 6);
  if (prediction.prior) {
    const double nis = PredictionNis(prediction, fit_.pose, fit_.covariance);
    // Alone (6 dof) and with the fit's residuals (m dof): a fault that shows
    // a little in both is seen by the sum (the planar path's test).
    if (nis > nis_limit || !(fit_.chi2 + nis <= thresholds_.Chi2(m))) inconsistent = true;
  }
  used_ = candidates;
  std::fill(just_isolated_.begin(), just_isolated_.end(), 0);
  PoseStatus status = PoseStatus::kOk;
  bool isolated_now = false;
  // 4. Exclusion: one cable, when exactly one hypothesis explains it.
  if (inconsistent) {
    bool with_prediction = false;
    const int isolated = Isolate(readings, prediction, m, &with_prediction, &report->message);
    if (isolated >= 0) {
      std::swap(fit_, with_prediction ? best_prior_ : best_);
      used_[isolated] = 0;
      just_isolated_[isolated] = 1;
      health_->Exclude(isolated);
      status = PoseStatus::kExcluded;
      isolated_now = true;
      report->prior_used = prediction.prior;
      FormatMessage(&report->message, "isolated %s%s", layout_.transducers[isolated].id.c_str(),
                    with_prediction ? " (with the predicted pose: the cables alone do not name it)"
                    : prediction.prior ? " (with the predicted pose)"
                                       : "");
    } else {
      status = PoseStatus::kAlarm;
    }
  }
  // Per transducer: used, residual at the fit, standardised / predictive.
  int num_used = 0;
  bool any_left_out = false;
  report->excluded_ids.clear();
  for (int i = 0; i < n_; ++i) {
    TransducerReport& tr = report->transducers[i];
    tr.used = used_[i] != 0;
    num_used += tr.used;
    if (!tr.used) {
      any_left_out = true;
      if (!report->excluded_ids.empty()) report->excluded_ids.push_back(';');
      report->excluded_ids.append(layout_.transducers[i].id);
      if (just_isolated_[i]) tr.reason.assign("isolated");
    }
    if (!std::isfinite(readings[i])) continue;
    tr.residual = readings[i] - fit_.predicted[i];
    const Eigen::Matrix<double, 1, 6> a = fit_.A.row(i);
    const double q = a.dot(fit_.covariance * a.transpose());
    tr.normalized_residual =
        tr.used ? fit_.e[i] / std::sqrt(std::max(1e-12, 1.0 - q)) : fit_.e[i] / std::sqrt(1.0 + q);
  }
  if (status == PoseStatus::kOk && any_left_out) status = PoseStatus::kExcluded;
  // 4a. Through weak geometry the pose must follow the track from before it.
  const double undetected = UndetectedErrorSigmas(num_used);
  const bool exclusion_alarm = status == PoseStatus::kAlarm;
  PassageResult passage;
  if (Trusted(status)) {
    passage = Passage(t_m, num_used, undetected, prediction.jitter, &report->message);
    if (!passage.ok) status = PoseStatus::kAlarm;
  }
  const bool passage_broken = !passage.ok;
  // 4b. The alarm hold, on the (x, y, heading) block.
  HoldInput hold;
  hold.states = 6;
  hold.unresolved = (exclusion_alarm && m >= 7) || passage_broken;
  // An alarm in weak geometry is held against the track from before it; one
  // raised because the pose left that track ends only where the readings
  // vouch for themselves (as in the planar path).
  if (passage_broken || (hold.unresolved && passage_.in)) {
    hold.track_before = &passage_track_;
    hold.track_before_t_m = passage_.start_t_m;
    hold.vouch_only = passage_broken;
  }
  hold.resolved = (isolated_now && status != PoseStatus::kAlarm) || health_->any_newly_failed();
  hold.status = status;
  hold.t_m = t_m;
  hold.pose = fit_.pose.Planar();
  hold.covariance = PlanarBlock(fit_.covariance);
  hold.jitter = prediction.jitter;
  hold.num_used = num_used;
  hold.undetected_error_sigmas = undetected;
  status = hold_->Apply(hold, *tracker_, &report->message, &report->alarm_held);
  // 5. Protection levels.
  double hpl = kInf, heading_pl = kInf;
  if (status != PoseStatus::kAlarm && !ProtectionLevels(any_left_out, &hpl, &heading_pl)) {
    status = PoseStatus::kAlarm;
    report->message.assign(
        "solution separation: a cable's fault hypothesis moves the pose "
        "beyond its threshold");
  }
  if (status != PoseStatus::kAlarm) {
    if (passage.in_passage) {
      hpl = std::max(hpl, passage.hpl_floor);
      heading_pl = std::max(heading_pl, passage.heading_pl_floor);
    } else {
      passage_.NoteLevels(hpl, heading_pl);
    }
  }
  report->status = status;
  report->num_used = num_used;
  report->chi2 = fit_.chi2;
  report->dof = num_used - 6;
  report->chi2_threshold = thresholds_.Chi2(num_used - 6);
  report->undetected_error_sigmas = undetected;
  // 6. What this sample leaves for the next (a held sample is not trusted).
  const bool trusted = Trusted(status);
  const Eigen::Matrix3d P_planar = PlanarBlock(fit_.covariance);
  if (trusted) {
    // The track is told the shifts an undetected fault could cause (zero
    // outside weak geometry), so that it keeps the weak direction from its
    // dynamics rather than from a fit a fault could steer (as in the planar
    // path).
    // Outside weak geometry no cable's own bound exceeds the release bound
    // (undetected is their maximum): the shift covariance is zero, skipped.
    Matrix6d told = fit_.covariance;
    if (num_used > 6 && !(undetected <= options_.alarm_release_max_undetected_sigmas)) {
      told += UndetectedShiftCovarianceOf<6>(
          fit_.A, fit_.covariance, used_, thresholds_.Chi2(num_used - 6),
          options_.alarm_release_max_undetected_sigmas, thresholds_.integrity, shift_cap_);
    }
    // The sampling jitter as in the planar path: the fit is at t_m only to
    // within it.
    const Pose2 planar = fit_.pose.Planar();
    tracker_->Update(t_m, planar, PlanarBlock(told) + prediction.jitter);
    const Eigen::Vector3d z(fit_.pose.z, fit_.pose.roll_rad, fit_.pose.pitch_rad);
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = told(kAttitudeIndex[r], kAttitudeIndex[c]);
    if (prediction.have) {
      Eigen::Matrix3d Pa;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          Pa(r, c) = prediction.covariance(kAttitudeIndex[r], kAttitudeIndex[c]);
      const Eigen::Matrix3d K = Pa * (Pa + R).inverse();
      attitude_ = attitude_ + K * (z - attitude_);
      attitude_P_ = (Eigen::Matrix3d::Identity() - K) * Pa;
    } else {
      attitude_ = z;
      attitude_P_ = R;
    }
    attitude_t_ = t_m;
    has_attitude_ = true;
    has_last_ = true;
    last_t_ = t_m;
    last_pose_ = fit_.pose;
  }
  health_->Finish(t, readings, trusted, used_, just_isolated_, report->transducers, thresholds_.w);
  // 7. The report at the row time.
  const RowTimePose out =
      ReportAtRowTime(options_, motion_, thresholds_.integrity, t, t_m, fit_.pose.Planar(),
                      P_planar, hpl, heading_pl, trusted, *tracker_);
  report->pose = out.pose;
  report->covariance = out.covariance;
  report->hpl = out.hpl;
  report->heading_pl_rad = out.heading_pl_rad;
  report->full_pose = fit_.pose;
  report->full_pose.x = out.pose.x;
  report->full_pose.y = out.pose.y;
  report->full_pose.heading_rad = out.pose.heading_rad;
  report->full_covariance = fit_.covariance;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      report->full_covariance(kPlanarIndex[r], kPlanarIndex[c]) = out.covariance(r, c);
}

}  // namespace internal
}  // namespace wirepose
