#include "estimator/pose_estimator.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <utility>

#include "estimator/closed_form.h"
#include "estimator/fault_detection.h"
#include "estimator/protection_level.h"
#include "estimator/robust_fit.h"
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

namespace internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

Status CheckOptions(const PoseEstimatorOptions& o) {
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
  if (o.recovery_samples < 1) return bad("recovery_samples must be >= 1");
  if (o.max_exclusions_per_sample < 1) return bad("max_exclusions_per_sample must be >= 1");
  if (!(o.horizontal_alert_limit_m > 0) || !(o.heading_alert_limit_deg > 0))
    return bad("alert limits must be > 0 (infinity: none)");
  if (o.consistency_window_samples < 1 || o.consistency_window_samples > 50)
    return bad("consistency_window_samples must be in [1, 50]");
  if (!(o.max_gap_s > 0)) return bad("max_gap_s must be > 0");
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
  return Status::Ok();
}

// Inverse of a symmetric positive 3x3 information matrix; false when it is
// singular to working precision (degenerate geometry).
bool InvertInformation(const Eigen::Matrix3d& info, Eigen::Matrix3d* cov) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(info);
  const Eigen::Vector3d ev = es.eigenvalues();
  const double max_ev = ev.maxCoeff();
  if (!std::isfinite(max_ev) || !(ev.minCoeff() > 1e-12 * std::max(1.0, max_ev))) return false;
  *cov = es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  return cov->allFinite();
}

}  // namespace

class PoseEstimatorImpl {
 public:
  PoseEstimatorImpl(const Layout& layout, const PoseEstimatorOptions& options);
  const PoseReport& Update(double t, const Eigen::VectorXd& readings);
  void Reset();

  Layout layout_;
  PoseEstimatorOptions options_;
  Status status_;
  PoseReport report_;

 private:
  // The least-squares fit of the set `used`, its covariance and residuals.
  struct Fit {
    bool ok = false;  // converged, finite, full rank
    bool degenerate = false;
    Pose2 pose;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    double chi2 = kNaN;
    int m = 0;
  };
  // LS refit of `used` from `start`; fills A_ (whitened Jacobian rows of every
  // finite reading), e_ (whitened residuals) at the solution.
  Fit FitSet(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used, const Pose2& start,
             const RobustFit::Prior* prior = nullptr);
  void Linearize(const Eigen::VectorXd& readings, const Pose2& pose);
  // From the rows A_, e_ of the last Linearize, for a fit of covariance P:
  // cable i's standardised residual (Baarda's w, e_i / sqrt(1 - a_i^T P a_i);
  // NaN where its redundancy number is ~0) if it was in the fit, and its
  // predictive residual e_i / sqrt(1 + a_i^T P a_i) if it was left out.
  double StandardisedResidual(int i, const Eigen::Matrix3d& P) const {
    const Eigen::Vector3d a = A_.row(i).transpose();
    const double redundancy = 1.0 - a.dot(P * a);
    return redundancy > 1e-9 ? e_[i] / std::sqrt(redundancy) : kNaN;
  }
  double PredictiveResidual(int i, const Eigen::Matrix3d& P) const {
    const Eigen::Vector3d a = A_.row(i).transpose();
    return e_[i] / std::sqrt(1.0 + a.dot(P * a));
  }
  bool Initial(const Eigen::VectorXd& readings, bool have_pred, const Pose2& pred, Pose2* start,
               bool* global);
  double Threshold(int dof) const {
    return dof >= 1 && dof < static_cast<int>(chi2_threshold_.size()) ? chi2_threshold_[dof] : kNaN;
  }
  void Message(const char* fmt, ...) __attribute__((format(printf, 2, 3)));
  const PoseReport& Invalid(double t, const char* what);

  int n_ = 0;
  std::unique_ptr<RobustFit> fit_;
  std::unique_ptr<ReadingChecker> checker_;
  std::unique_ptr<ProtectionLevel> protection_;
  ConstantVelocityTracker tracker_;
  bool has_topology_ = false;
  ClosedFormTopology topology_;
  std::vector<double> chi2_threshold_;  // by dof
  double w_threshold_ = 0.0;            // two-sided normal quantile for one residual
  double cos_min_angle_ = 1.0;
  double min_sigma_ = 0.0;  // smallest transducer sigma

  // Per-transducer history.
  std::vector<double> last_good_reading_, last_good_t_;
  std::vector<uint8_t> quarantined_;
  std::vector<uint8_t> newly_failed_;  // a reading check put it in quarantine now
  std::vector<int> consistent_count_;
  std::vector<ReadingCheck> check_;
  // Exponentially weighted mean of each used transducer's standardised
  // residual: a persistent bias too small for one snapshot (slow drift).
  std::vector<double> ewma_;
  // The last pose that redundancy verified (>= 4 cables, every test passed):
  // the reachability guard for poses without redundancy starts from it.
  bool have_verified_ = false;
  // The machine's limits in layout units (built once, shared with the reading
  // checker).
  ReadingCheckLimits motion_limits_;
  Pose2 verified_pose_;
  double verified_t_ = 0.0;
  double ewma_threshold_ = 0.0;
  int multi_isolated_ = 0;  // cables left out together at this sample (0: one or none)
  // An unresolved alarm being held (options.alarm_release_max_undetected_sigmas)
  // and the consecutive samples that have passed every test since.
  bool alarm_latched_ = false;
  bool latch_branch_ = false;            // held only for a branch ambiguity
  ConstantVelocityTracker latch_track_;  // the track when the hold began
  int latch_count_ = 0;
  // The windowed consistency test: this sample's chi2 + NIS and dof, and the
  // last (window - 1) consistent samples' in a ring.
  double window_stat_ = kNaN;
  int window_dof_ = 0;
  std::vector<double> ring_stat_;
  std::vector<int> ring_dof_;
  int ring_next_ = 0, window_count_ = 0;
  double window_sum_ = 0.0;
  int window_sum_dof_ = 0;
  std::vector<double> window_threshold_;  // by dof
  void ClearWindow() {
    window_count_ = 0;
    window_sum_ = 0.0;
    window_sum_dof_ = 0;
    ring_next_ = 0;
  }
  void PushWindow() {
    if (ring_stat_.empty() || !std::isfinite(window_stat_)) return;
    if (window_count_ == static_cast<int>(ring_stat_.size())) {
      window_sum_ -= ring_stat_[ring_next_];
      window_sum_dof_ -= ring_dof_[ring_next_];
    } else {
      ++window_count_;
    }
    ring_stat_[ring_next_] = window_stat_;
    ring_dof_[ring_next_] = window_dof_;
    window_sum_ += window_stat_;
    window_sum_dof_ += window_dof_;
    ring_next_ = (ring_next_ + 1) % static_cast<int>(ring_stat_.size());
  }
  double integrity_quantile_ = 0.0;  // two-sided normal quantile at integrity_risk
  double alert_limit_ = 0.0;         // layout units
  double heading_alert_limit_rad_ = 0.0;
  double innovation_threshold_ = 0.0;  // per-cable innovation, Bonferroni over cables

  // Work buffers (sized once).
  std::vector<uint8_t> usable_, set_, sub_, final_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd e_, pred_reading_;
  Eigen::VectorXd last_readings_;
  std::array<RobustFit::Result, RobustFit::kMaxSolutions> roots_;

  bool has_last_t_ = false;
  double last_t_ = 0.0;
};

PoseEstimatorImpl::PoseEstimatorImpl(const Layout& layout, const PoseEstimatorOptions& options)
    : layout_(layout), options_(options) {
  status_ = ValidateLayout(layout_, "layout");
  if (status_.ok()) status_ = CheckOptions(options_);
  n_ = layout_.num_transducers();
  report_.transducers.resize(n_);
  report_.message.reserve(512);
  size_t ids = 0;
  for (const Transducer& t : layout_.transducers) ids += t.id.size() + 1;
  report_.excluded_ids.reserve(ids + 16);
  for (TransducerReport& tr : report_.transducers) tr.reason.reserve(16);
  if (!status_.ok()) return;

  fit_.reset(new RobustFit(layout_));
  const double to_units = 1.0 / MetersPerUnit(layout_.units);
  ReadingCheckLimits limits;
  limits.range_tolerance_sigmas = options_.range_tolerance_sigmas;
  limits.max_speed = options_.max_speed_m_per_s * to_units;
  limits.max_yaw_rate_rad_per_s = DegToRad(options_.max_yaw_rate_deg_per_s);
  limits.rate_margin = options_.rate_margin;
  limits.rate_tolerance_sigmas = options_.rate_tolerance_sigmas;
  limits.check_rate = options_.check_rate;
  checker_.reset(new ReadingChecker(layout_, limits));
  motion_limits_ = limits;
  protection_.reset(
      new ProtectionLevel(options_.false_alarm_probability, options_.integrity_risk, n_));
  TrackerOptions to;
  to.accel_sigma = options_.accel_sigma_m_per_s2 * to_units;
  to.angular_accel_sigma_rad = DegToRad(options_.angular_accel_sigma_deg_per_s2);
  to.max_speed = std::max(1e-6, limits.max_speed);
  to.max_yaw_rate_rad = std::max(1e-6, limits.max_yaw_rate_rad_per_s);
  to.max_gap_s = options_.max_gap_s;
  tracker_ = ConstantVelocityTracker(to);
  has_topology_ = options_.use_closed_form && FindClosedFormTopology(layout_, &topology_).ok();
  if (has_topology_) {
    // Anchor line normal into the machine side, as the option says.
    const Eigen::Vector2d a1 = layout_.anchors[topology_.anchor1].xyz_local.head<2>();
    const Eigen::Vector2d a2 = layout_.anchors[topology_.anchor2].xyz_local.head<2>();
    Eigen::Vector2d nrm(-(a2 - a1)[1], (a2 - a1)[0]);
    if (nrm.norm() > 0) {
      nrm.normalize();
      if (nrm.dot(options_.machine_side_local) < 0) nrm = -nrm;
      topology_.machine_side_normal = nrm;
    }
  }
  chi2_threshold_.assign(n_ + 4, kNaN);
  for (int dof = 1; dof < n_ + 4; ++dof)
    chi2_threshold_[dof] = ChiSquareUpperQuantile(options_.false_alarm_probability, dof);
  w_threshold_ = NormalUpperQuantile(options_.false_alarm_probability / 2.0);
  integrity_quantile_ = NormalUpperQuantile(options_.integrity_risk / 2.0);
  alert_limit_ = options_.horizontal_alert_limit_m / MetersPerUnit(layout_.units);
  heading_alert_limit_rad_ = DegToRad(options_.heading_alert_limit_deg);
  innovation_threshold_ = NormalUpperQuantile(options_.false_alarm_probability / (2.0 * n_));
  ring_stat_.assign(options_.consistency_window_samples - 1, 0.0);
  ring_dof_.assign(options_.consistency_window_samples - 1, 0);
  window_threshold_.assign(options_.consistency_window_samples * (n_ + 3) + 1, kNaN);
  for (size_t dof = 1; dof < window_threshold_.size(); ++dof)
    window_threshold_[dof] =
        ChiSquareUpperQuantile(options_.false_alarm_probability, static_cast<int>(dof));
  cos_min_angle_ = std::cos(DegToRad(options_.min_signature_angle_deg));
  min_sigma_ = layout_.transducers[0].sigma;
  for (const Transducer& tr : layout_.transducers) min_sigma_ = std::min(min_sigma_, tr.sigma);

  last_good_reading_.assign(n_, kNaN);
  last_good_t_.assign(n_, kNaN);
  quarantined_.assign(n_, 0);
  newly_failed_.assign(n_, 0);
  consistent_count_.assign(n_, 0);
  check_.assign(n_, ReadingCheck::kPass);
  ewma_.assign(n_, 0.0);
  {
    // Stationary sigma of an EWMA of a unit-variance error whose fraction f is
    // white and the rest static: sqrt((1 - f) + f lambda / (2 - lambda)).
    const double l = options_.bias_ewma_lambda;
    const double f = options_.white_error_fraction;
    ewma_threshold_ = NormalUpperQuantile(options_.false_alarm_probability / (2.0 * n_)) *
                      std::sqrt((1.0 - f) + f * l / (2.0 - l));
  }
  usable_.assign(n_, 0);
  set_.assign(n_, 0);
  sub_.assign(n_, 0);
  final_.assign(n_, 0);
  A_.setZero(n_, 3);
  e_.setZero(n_);
  pred_reading_.setZero(n_);
  last_readings_.setZero(n_);
}

void PoseEstimatorImpl::Reset() {
  tracker_.Reset();
  std::fill(last_good_reading_.begin(), last_good_reading_.end(), kNaN);
  std::fill(last_good_t_.begin(), last_good_t_.end(), kNaN);
  std::fill(quarantined_.begin(), quarantined_.end(), 0);
  std::fill(consistent_count_.begin(), consistent_count_.end(), 0);
  std::fill(ewma_.begin(), ewma_.end(), 0.0);
  has_last_t_ = false;
  have_verified_ = false;
  alarm_latched_ = false;
  latch_count_ = 0;
  latch_track_.Reset();
  ClearWindow();
}

void PoseEstimatorImpl::Message(const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  report_.message.assign(buf);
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
  return report_;
}

void PoseEstimatorImpl::Linearize(const Eigen::VectorXd& readings, const Pose2& pose) {
  Eigen::RowVector3d J;
  for (int i = 0; i < n_; ++i) {
    const double sigma = layout_.transducers[i].sigma;
    pred_reading_[i] = fit_->PredictReading(i, pose, &J);
    A_.row(i) = J / sigma;
    e_[i] = std::isfinite(readings[i]) ? (readings[i] - pred_reading_[i]) / sigma : kNaN;
  }
}

PoseEstimatorImpl::Fit PoseEstimatorImpl::FitSet(const Eigen::VectorXd& readings,
                                                 const std::vector<uint8_t>& used,
                                                 const Pose2& start,
                                                 const RobustFit::Prior* prior) {
  Fit f;
  for (int i = 0; i < n_; ++i) f.m += used[i] ? 1 : 0;
  RobustFit::Options o;
  o.loss = RobustLoss::kNone;
  o.max_iterations = options_.max_iterations;
  const RobustFit::Result r = fit_->Solve(readings, used, start, o, prior);
  if (!r.ok) return f;
  f.pose = r.pose;
  f.chi2 = r.chi2;
  Linearize(readings, f.pose);
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n_; ++i) {
    if (!used[i]) continue;
    const Eigen::Vector3d a = A_.row(i).transpose();
    info += a * a.transpose();
  }
  if (prior != nullptr) info += prior->sqrt_information.transpose() * prior->sqrt_information;
  if (!InvertInformation(info, &f.covariance)) {
    f.degenerate = true;
    return f;
  }
  f.ok = true;
  return f;
}

bool PoseEstimatorImpl::Initial(const Eigen::VectorXd& readings, bool have_pred, const Pose2& pred,
                                Pose2* start, bool* global) {
  *global = false;
  if (have_pred) {
    *start = pred;
    return true;
  }
  if (has_topology_) {
    bool all = true;
    for (int k = 0; k < 4; ++k) all = all && set_[topology_.transducer[k]];
    if (all) {
      const ClosedFormSolution cf = SolveFourTransducer(layout_, topology_, readings);
      if (cf.ok() && std::isfinite(cf.pose.x) && std::isfinite(cf.pose.y) &&
          std::isfinite(cf.pose.heading_rad)) {
        *start = cf.pose;
        return true;
      }
    }
  }
  RobustFit::Options o;
  o.max_iterations = options_.max_iterations;
  const RobustFit::Result g = fit_->SolveGlobal(readings, set_, o, options_.machine_side_local);
  if (!g.ok) return false;
  *start = g.pose;
  *global = true;
  return true;
}

const PoseReport& PoseEstimatorImpl::Update(double t, const Eigen::VectorXd& readings) {
  report_.message.clear();
  report_.excluded_ids.clear();
  report_.prior_used = false;
  report_.restarted = false;
  report_.alarm_held = false;
  for (TransducerReport& tr : report_.transducers) {
    tr.used = false;
    tr.residual = kNaN;
    tr.normalized_residual = kNaN;
    tr.reason.assign("unused");
  }
  if (!status_.ok()) return Invalid(t, status_.message().c_str());
  if (readings.size() != n_) {
    report_.t = t;
    Invalid(t, "");
    Message("readings: expected %d values (one per layout transducer), got %d", n_,
            static_cast<int>(readings.size()));
    return report_;
  }
  if (!std::isfinite(t)) return Invalid(t, "time is not finite");
  if (has_last_t_ && t < last_t_) {
    Invalid(t, "");
    Message("time goes backwards: %.9g after %.9g", t, last_t_);
    return report_;
  }
  has_last_t_ = true;
  last_t_ = t;
  report_.t = t;

  // 1. Prediction at the readings' sampling time t_m. The sampling-time
  // jitter moves the snapshot along the track's velocity v: v v^T jitter^2,
  // added to the prediction's covariance (it enters every test through the
  // sum of the two).
  const double t_m = t - options_.reading_delay_s;
  Pose2 pred;
  Eigen::Matrix3d P_pred;
  const bool have_pred = tracker_.Predict(t_m, &pred, &P_pred);
  Eigen::Matrix3d Q_jitter = Eigen::Matrix3d::Zero();
  if (have_pred) {
    const Eigen::Vector3d v = tracker_.state().tail<3>();
    Q_jitter =
        v * v.transpose() * (options_.reading_time_jitter_s * options_.reading_time_jitter_s);
    P_pred += Q_jitter;
  }
  const bool have_prior = have_pred && tracker_.num_updates() >= options_.tracker_warmup_samples;
  window_stat_ = kNaN;
  report_.restarted = !have_pred;

  // 2. Reading checks.
  int m = 0;
  for (int i = 0; i < n_; ++i) {
    const double dt = t - last_good_t_[i];
    const bool recent = std::isfinite(dt) && dt <= options_.max_gap_s && dt > 0;
    check_[i] =
        checker_->Check(i, readings[i], recent ? last_good_reading_[i] : kNaN, recent ? dt : 0.0);
    usable_[i] = check_[i] == ReadingCheck::kPass;
    newly_failed_[i] = 0;
    if (check_[i] == ReadingCheck::kUnderRange || check_[i] == ReadingCheck::kOverRange ||
        check_[i] == ReadingCheck::kRate) {
      newly_failed_[i] = !quarantined_[i];
      quarantined_[i] = 1;
      consistent_count_[i] = 0;
    }
    set_[i] = usable_[i] && !quarantined_[i];
    m += set_[i];
  }
  if (m < 3) {
    // Quarantine must not starve the fit: release recovering transducers.
    for (int i = 0; i < n_; ++i) {
      if (usable_[i] && quarantined_[i] && check_[i] == ReadingCheck::kPass) {
        quarantined_[i] = 0;
        consistent_count_[i] = 0;
        set_[i] = 1;
        ++m;
      }
    }
  }
  for (int i = 0; i < n_; ++i) {
    TransducerReport& tr = report_.transducers[i];
    if (check_[i] != ReadingCheck::kPass) {
      tr.reason.assign(ReadingCheckReason(check_[i]));
    } else if (!set_[i]) {
      tr.reason.assign("recovering");
    } else {
      tr.reason.clear();
    }
  }
  if (m < 3) {
    Invalid(t, "");
    Message("only %d usable readings (3 needed)", m);
    for (int i = 0; i < n_; ++i) {
      if (!set_[i]) {
        if (!report_.excluded_ids.empty()) report_.excluded_ids.push_back(';');
        report_.excluded_ids.append(layout_.transducers[i].id);
      }
    }
    return report_;
  }

  // 3. Fit of the candidate set: robust from the best start, then least squares.
  Pose2 start;
  bool global = false;
  if (!Initial(readings, have_pred, pred, &start, &global)) {
    Invalid(t, "degenerate geometry: the heading scan found no pose (collinear cables?)");
    return report_;
  }
  Pose2 robust_pose = start;
  if (options_.loss != RobustLoss::kNone) {
    RobustFit::Options o;
    o.loss = options_.loss;
    o.loss_scale_sigmas = options_.loss_scale_sigmas;
    o.max_iterations = options_.max_iterations;
    const RobustFit::Result r = fit_->Solve(readings, set_, start, o);
    if (r.ok) robust_pose = r.pose;
  }
  Fit all = FitSet(readings, set_, robust_pose);
  const int dof = m - 3;
  auto inconsistent = [&](const Fit& f, int dof_f) {
    return dof_f >= 1 && !(f.chi2 <= Threshold(dof_f));
  };
  if (!global && (!all.ok || inconsistent(all, dof))) {
    // Not trapped in a local minimum from a bad start? Compare with a global fit.
    RobustFit::Options o;
    o.max_iterations = options_.max_iterations;
    const RobustFit::Result g = fit_->SolveGlobal(readings, set_, o, options_.machine_side_local);
    if (g.ok && (!all.ok || g.chi2 < all.chi2 - 1e-9 * (1.0 + all.chi2))) {
      const Fit fg = FitSet(readings, set_, g.pose);
      if (fg.ok || !all.ok) {
        all = fg;
        robust_pose = g.pose;
      }
    }
    if (all.ok) Linearize(readings, all.pose);
  }
  if (!all.ok) {
    Invalid(t, "");
    Message(all.degenerate ? "degenerate geometry: the %d usable cables do not determine the pose"
                           : "the fit of %d cables did not converge",
            m);
    return report_;
  }

  {
    // Near-singular geometry (e.g. the machine on the anchor line, cables all
    // parallel): the covariance is finite but useless.
    const double sigma_pos = std::sqrt(std::max(0.0, all.covariance(0, 0) + all.covariance(1, 1)));
    if (!(sigma_pos <= options_.max_dilution * min_sigma_)) {
      Invalid(t, "");
      Message("degenerate geometry: position sigma %.4g exceeds %.4g (max_dilution x sigma)",
              sigma_pos, options_.max_dilution * min_sigma_);
      return report_;
    }
  }

  // 4. Consistency: chi-square on the weighted residuals and solution separation.
  ProtectionLevelResult pl0 = protection_->Compute(A_, set_, all.covariance, e_, false);
  const bool snapshot_inconsistent = inconsistent(all, dof) || (dof >= 1 && pl0.separation_alarm);

  Fit final_fit = all;
  std::copy(set_.begin(), set_.end(), final_.begin());
  PoseStatus status = PoseStatus::kOk;
  int isolated = -1;
  multi_isolated_ = 0;
  bool prior_disagrees = false;
  if (have_prior) {
    // Innovation test of the snapshot against the prediction (3 dof).
    const Eigen::Vector3d nu(all.pose.x - pred.x, all.pose.y - pred.y,
                             WrapAngle(all.pose.heading_rad - pred.heading_rad));
    const Eigen::Matrix3d S = all.covariance + P_pred;
    const double nis = nu.dot(S.ldlt().solve(nu));
    // Alone (3 dof) and together with the snapshot's residuals (dof + 3): a
    // fault that shows a little in both is seen by the sum.
    prior_disagrees =
        !(nis <= Threshold(3)) || (dof >= 1 && !(all.chi2 + nis <= Threshold(dof + 3)));
    // Over a window of samples: under the model a Kalman filter's innovations
    // are white and the snapshots' residuals independent, so the sum over the
    // last W samples is chi-square with the summed dof. A fault that ramps up
    // (a stuck drum on a moving machine) crosses it a sample or more before
    // any single-sample test.
    // Cable by cable: each reading against its prediction from the predicted
    // pose, var = sigma^2 + J P_pred J^T. One cable's fault shows here at full
    // size (1 dof) while the pose-level tests see only its projection: a
    // stuck drum on the advancing machine is off by 5 sigma a sample.
    for (int i = 0; i < n_; ++i) {
      if (!set_[i]) continue;
      Eigen::RowVector3d J;
      const double predicted = fit_->PredictReading(i, pred, &J);
      const double sigma = layout_.transducers[i].sigma;
      const double var = sigma * sigma + J * P_pred * J.transpose();
      if (!(std::abs(readings[i] - predicted) <= innovation_threshold_ * std::sqrt(var)))
        prior_disagrees = true;
    }
    window_stat_ = all.chi2 + nis;
    window_dof_ = dof + 3;
    if (window_count_ > 0 &&
        window_dof_ + window_sum_dof_ < static_cast<int>(window_threshold_.size())) {
      const double sum = window_stat_ + window_sum_;
      if (!(sum <= window_threshold_[window_dof_ + window_sum_dof_])) prior_disagrees = true;
    }
  }
  // A consistent snapshot that jumps away from a settled prediction is a
  // fault the snapshot cannot see (a cable with a small redundancy number) or
  // a motion the model did not expect: it is never reported ok silently.
  // Persistent-bias test: update each used cable's EWMA of its standardised
  // residual (Baarda's w) in this fit; a mean the noise cannot explain is a
  // slow fault one snapshot misses.
  int bias_suspect = -1;
  bool bias_ambiguous = false;
  if (dof >= 1 && options_.bias_ewma_lambda > 0) {
    double best = 0.0, second = 0.0;
    for (int i = 0; i < n_; ++i) {
      if (!set_[i]) {
        ewma_[i] = 0.0;
        continue;
      }
      const double w_i = StandardisedResidual(i, all.covariance);
      const double w = std::isfinite(w_i) ? w_i : 0.0;
      ewma_[i] = (1.0 - options_.bias_ewma_lambda) * ewma_[i] + options_.bias_ewma_lambda * w;
      const double mag = std::abs(ewma_[i]);
      if (mag > best) {
        second = best;
        best = mag;
        bias_suspect = i;
      } else if (mag > second) {
        second = mag;
      }
    }
    if (!(best > ewma_threshold_)) {
      bias_suspect = -1;
    } else {
      // With one redundancy all |w_i| are equal: not isolable.
      bias_ambiguous = m < 5 || second > 0.9 * best;
    }
  }
  const bool detected = snapshot_inconsistent || prior_disagrees || bias_suspect >= 0;

  RobustFit::Prior prior;
  if (have_prior) {
    prior.pose = pred;
    Eigen::Matrix3d info = P_pred.inverse();
    info = 0.5 * (info + info.transpose());
    Eigen::LLT<Eigen::Matrix3d> llt(info);
    prior.sqrt_information = llt.matrixU();
  }

  if (detected) {
    // 5. Identification by leave-one-out fits.
    int passing = 0, candidate = -1;
    if (snapshot_inconsistent &&
        m >= std::max(4, options_.min_transducers_for_snapshot_isolation)) {
      for (int i = 0; i < n_; ++i) {
        if (!set_[i]) continue;
        std::copy(set_.begin(), set_.end(), sub_.begin());
        sub_[i] = 0;
        const Fit f = FitSet(readings, sub_, robust_pose);
        if (f.ok && !inconsistent(f, dof - 1)) {
          ++passing;
          candidate = i;
        }
      }
      if (passing == 1) {
        // Separable from every other suspect in parity space?
        Linearize(readings, all.pose);
        for (int j = 0; j < n_; ++j) {
          if (!set_[j] || j == candidate) continue;
          if (SignatureCosine(A_, set_, all.covariance, candidate, j) > cos_min_angle_) {
            passing = 0;
            break;
          }
        }
      }
    }
    if (passing != 1 && !snapshot_inconsistent && !prior_disagrees && bias_suspect >= 0 &&
        !bias_ambiguous) {
      passing = 1;
      candidate = bias_suspect;
    }
    if (passing != 1 && have_prior && (snapshot_inconsistent || prior_disagrees)) {
      // The prediction as three pseudo-measurements.
      passing = 0;
      candidate = -1;
      for (int i = 0; i < n_; ++i) {
        if (!set_[i]) continue;
        std::copy(set_.begin(), set_.end(), sub_.begin());
        sub_[i] = 0;
        const Fit f = FitSet(readings, sub_, robust_pose, &prior);
        if (f.ok && f.chi2 <= Threshold(m - 1)) {
          ++passing;
          candidate = i;
        }
      }
      report_.prior_used = true;
    }
    if (passing == 1) {
      std::copy(set_.begin(), set_.end(), final_.begin());
      final_[candidate] = 0;
      final_fit = FitSet(readings, final_, robust_pose);
      if (final_fit.ok && !inconsistent(final_fit, m - 4)) {
        isolated = candidate;
        status = PoseStatus::kExcluded;
      } else {
        final_fit = all;
        std::copy(set_.begin(), set_.end(), final_.begin());
      }
    }
    if (isolated < 0 && snapshot_inconsistent && options_.max_exclusions_per_sample >= 2 &&
        m >= std::max(6, options_.min_transducers_for_snapshot_isolation + 1)) {
      // Several faults at once (e.g. multipath on several ranges): no single
      // cable explains the inconsistency. Leave out the largest standardised
      // residual (Baarda's w) and refit, while more than half of the cables
      // and at least min_transducers_for_snapshot_isolation remain, until the
      // rest is consistent and every cable left out is inconsistent with it.
      const int keep = std::max(options_.min_transducers_for_snapshot_isolation, m / 2 + 1);
      std::copy(set_.begin(), set_.end(), sub_.begin());
      Fit f = all;
      Linearize(readings, all.pose);
      int left = m, removed = 0;
      bool consistent = false;
      while (left > keep && removed < options_.max_exclusions_per_sample) {
        int worst = -1;
        double worst_w = 0.0;
        for (int i = 0; i < n_; ++i) {
          if (!sub_[i]) continue;
          const double w = std::abs(StandardisedResidual(i, f.covariance));
          if (w > worst_w) {
            worst_w = w;
            worst = i;
          }
        }
        if (worst < 0) break;
        sub_[worst] = 0;
        --left;
        ++removed;
        f = FitSet(readings, sub_, f.pose);  // linearises A_, e_ at the new fit
        if (!f.ok) break;
        if (!inconsistent(f, left - 3)) {
          consistent = true;
          break;
        }
      }
      if (consistent) {
        // Each one left out must disagree with the others' pose on its own.
        for (int i = 0; i < n_ && consistent; ++i) {
          if (!set_[i] || sub_[i]) continue;
          consistent = !(std::abs(PredictiveResidual(i, f.covariance)) <= w_threshold_);
        }
      }
      if (consistent) {
        std::copy(sub_.begin(), sub_.end(), final_.begin());
        final_fit = f;
        for (int i = 0; i < n_; ++i) {
          if (set_[i] && !final_[i] && isolated < 0) isolated = i;
        }
        multi_isolated_ = removed;
        report_.prior_used = false;  // the snapshot decided
        status = PoseStatus::kExcluded;
      }
    }
    if (isolated < 0) {
      status = PoseStatus::kAlarm;
      if (bias_suspect >= 0 && !snapshot_inconsistent && !prior_disagrees) {
        Message("persistent residual bias on %s (mean w %.3g, threshold %.3g)%s",
                layout_.transducers[bias_suspect].id.c_str(), ewma_[bias_suspect], ewma_threshold_,
                bias_ambiguous ? ": not isolable" : "");
      } else if (snapshot_inconsistent) {
        Message("readings inconsistent (chi2 %.4g, threshold %.4g, %d dof)%s: fault not isolable",
                all.chi2, Threshold(dof), dof,
                pl0.separation_alarm ? ", solution separation exceeded" : "");
      } else {
        Message("the pose disagrees with the prediction and no single cable explains it");
      }
    }
  }

  // 5b. No redundancy left after leaving cables out: three cables can have
  // several exact solutions (the paper's branches, eqs. 57-60), and near a
  // singular pose the track can slip onto the wrong one. Enumerate the exact
  // solutions; if another one is as consistent with the prediction (or there
  // is no prediction), the branch is ambiguous: alarm.
  bool branch_ambiguous = false;
  if (status != PoseStatus::kAlarm && final_fit.ok && final_fit.m == 3 && n_ >= 4) {
    RobustFit::Options o;
    o.max_iterations = options_.max_iterations;
    const int num_roots = fit_->SolveGlobalAll(readings, final_, o, &roots_);
    // Another exact solution near ours is a branch the track could slip to
    // unseen (they meet at singular poses): alarm while one exists. Far ones
    // (e.g. behind the anchors) cannot be reached by a moving machine.
    const double radius = options_.branch_ambiguity_radius_m / MetersPerUnit(layout_.units);
    const double radius_heading = DegToRad(options_.branch_ambiguity_heading_deg);
    for (int q = 0; q < num_roots; ++q) {
      const RobustFit::Result& g = roots_[q];
      if (!(g.chi2 <= Threshold(1))) continue;
      const Eigen::Vector3d d(g.pose.x - final_fit.pose.x, g.pose.y - final_fit.pose.y,
                              WrapAngle(g.pose.heading_rad - final_fit.pose.heading_rad));
      // The same root, converged again (the LM stops well within 1e-3 sigma).
      if (!(d.dot(final_fit.covariance.ldlt().solve(d)) > 1e-6)) continue;
      if (d.head<2>().norm() <= radius && std::abs(d[2]) <= radius_heading) {
        status = PoseStatus::kAlarm;
        branch_ambiguous = true;
        Message("three cables left and another solution %.3g away fits: branch ambiguous",
                d.head<2>().norm());
        break;
      }
    }
  }

  // 6. The reported fit.
  const bool unresolved = detected && isolated < 0 && status == PoseStatus::kAlarm && m >= 4;
  if (status != PoseStatus::kAlarm && isolated >= 0) {
    std::fill(ewma_.begin(), ewma_.end(), 0.0);
    report_.message.clear();
    for (int i = 0; i < n_; ++i) {
      if (!(i == isolated || (multi_isolated_ > 0 && set_[i] && !final_[i]))) continue;
      quarantined_[i] = 1;
      consistent_count_[i] = 0;
      report_.transducers[i].reason.assign("isolated");
      report_.message.append(report_.message.empty() ? "isolated " : ", ");
      report_.message.append(layout_.transducers[i].id);
    }
    if (report_.prior_used) report_.message.append(" (with the predicted pose)");
  }
  Linearize(readings, final_fit.pose);
  const Eigen::Matrix3d& P = final_fit.covariance;
  int used = 0;
  bool any_left_out = false;
  for (int i = 0; i < n_; ++i) {
    TransducerReport& tr = report_.transducers[i];
    tr.used = final_[i] != 0;
    used += tr.used;
    if (!tr.used) {
      any_left_out = true;
      if (!report_.excluded_ids.empty()) report_.excluded_ids.push_back(';');
      report_.excluded_ids.append(layout_.transducers[i].id);
    }
    if (!std::isfinite(readings[i])) continue;
    tr.residual = readings[i] - pred_reading_[i];
    tr.normalized_residual = tr.used ? StandardisedResidual(i, P) : PredictiveResidual(i, P);
  }
  if (status == PoseStatus::kOk && any_left_out) status = PoseStatus::kExcluded;
  // The geometry's integrity: a bias on cable i just below the chi-square
  // threshold moves pose component k by |(P a_i)_k| sqrt(thr / r_i) (r_i its
  // redundancy number); in component sigmas, the worst over i and k.
  double undetected = kInf;
  int undetected_i = -1;
  if (used >= 4) {
    const double sqrt_thr = std::sqrt(Threshold(used - 3));
    undetected = 0.0;
    for (int i = 0; i < n_; ++i) {
      if (!final_[i]) continue;
      const Eigen::Vector3d a = A_.row(i).transpose();
      const Eigen::Vector3d Pa = P * a;
      const double r_i = 1.0 - a.dot(Pa);
      for (int k = 0; k < 3; ++k) {
        const double slope = r_i > 1e-12 ? std::abs(Pa[k]) / std::sqrt(P(k, k) * r_i) : kInf;
        if (!(slope * sqrt_thr <= undetected)) {
          undetected = slope * sqrt_thr;
          undetected_i = i;
        }
      }
    }
  }
  report_.undetected_error_sigmas = undetected;
  if ((status == PoseStatus::kOk || status == PoseStatus::kExcluded) && used >= 4 &&
      undetected > options_.max_undetected_error_sigmas) {
    // Weak geometry: a fault could hide; do not call the pose good.
    status = PoseStatus::kAlarm;
    Message("weak geometry: an undetected fault on %s could move the pose %.3g sigma",
            layout_.transducers[std::max(0, undetected_i)].id.c_str(), undetected);
  }
  // Reachability guard. With three cables left nothing in the snapshot can
  // check the pose, and the tracker follows a fit that follows a faulty cable
  // (a stuck drum after a wrong exclusion walked 43 ft in 13 s in the error
  // analysis). The machine cannot outrun its speed limits: a pose without
  // redundancy must lie within max_speed * rate_margin * dt (plus 5 sigma)
  // of the last pose redundancy verified, and its heading within
  // max_yaw_rate * rate_margin * dt (plus 5 sigma); else it is not trusted.
  if (status == PoseStatus::kOk || status == PoseStatus::kExcluded) {
    if (used >= 4) {
      have_verified_ = true;
      verified_pose_ = final_fit.pose;
      verified_t_ = t;
    } else if (have_verified_) {
      const double dt = std::max(0.0, t - verified_t_);
      const ReadingCheckLimits& ml = motion_limits_;
      const double reach =
          ml.max_speed * ml.rate_margin * dt + 5.0 * std::sqrt(std::max(0.0, P(0, 0) + P(1, 1)));
      const double turn =
          ml.max_yaw_rate_rad_per_s * ml.rate_margin * dt + 5.0 * std::sqrt(std::max(0.0, P(2, 2)));
      const double moved =
          std::hypot(final_fit.pose.x - verified_pose_.x, final_fit.pose.y - verified_pose_.y);
      const double turned =
          std::abs(WrapAngle(final_fit.pose.heading_rad - verified_pose_.heading_rad));
      if (moved > reach || turned > turn) {
        status = PoseStatus::kAlarm;
        Message(
            "three-cable pose moved %.3g (heading %.3g deg) in %.3g s since the last verified "
            "pose: more than the machine's speed limits allow",
            moved, RadToDeg(turned), dt);
      }
    }
  }
  // The alarm latch. An inconsistency no single cable explained is held
  // until the estimator can vouch for the readings again; a reading check
  // that now names a faulty cable, or an isolation, resolves it. A branch
  // ambiguity is held likewise: the track may have slipped to the other
  // branch, so a three-cable pose needs recovery_samples unambiguous samples.
  if (unresolved || branch_ambiguous) {
    if (!alarm_latched_) {
      latch_branch_ = branch_ambiguous;
      // The track as it was before the alarm: held poses must agree with it.
      latch_track_ = tracker_;
    }
    latch_branch_ = latch_branch_ && branch_ambiguous;
    alarm_latched_ = true;
    latch_count_ = 0;
  } else if (alarm_latched_) {
    bool resolved = isolated >= 0 && status != PoseStatus::kAlarm;
    for (int i = 0; i < n_; ++i) resolved = resolved || newly_failed_[i];
    if (resolved) {
      alarm_latched_ = false;
    } else if (status == PoseStatus::kOk || status == PoseStatus::kExcluded) {
      // And a pose the machine could have reached: against the pre-alarm
      // track coasted to now (its covariance grown by the process noise). A
      // large fault can bring four readings back to consistency at a wrong
      // pose (a drift at the crosscut's weak end: 18 deg off), which only
      // the machine's dynamics can tell.
      bool track_agrees = true;
      Pose2 coasted;
      Eigen::Matrix3d coasted_cov;
      if (latch_track_.Extrapolate(t_m, &coasted, &coasted_cov)) {
        const Eigen::Vector3d nu(final_fit.pose.x - coasted.x, final_fit.pose.y - coasted.y,
                                 WrapAngle(final_fit.pose.heading_rad - coasted.heading_rad));
        const Eigen::Matrix3d S = coasted_cov + P + Q_jitter;
        track_agrees = nu.dot(S.ldlt().solve(nu)) <= Threshold(3);
      }
      if (track_agrees &&
          ((used >= 4 && undetected <= options_.alarm_release_max_undetected_sigmas) ||
           (used == 3 && latch_branch_))) {
        ++latch_count_;
      } else {
        latch_count_ = 0;
      }
      // Where no undetected fault could move the pose further than the
      // integrity goal, the readings vouch for themselves: no wait.
      const bool strong =
          track_agrees && used >= 4 && undetected <= options_.hold_free_undetected_sigmas;
      if (latch_count_ >= options_.recovery_samples || strong) {
        alarm_latched_ = false;
      } else {
        status = PoseStatus::kAlarm;
        report_.alarm_held = true;
        Message(
            "holding an unresolved alarm: %d of %d consistent samples in a geometry that "
            "bounds an undetected fault (now %.3g sigma, release at %.3g)",
            latch_count_, options_.recovery_samples, undetected,
            options_.alarm_release_max_undetected_sigmas);
      }
    } else {
      latch_count_ = 0;
    }
  }
  report_.status = status;
  report_.num_used = used;
  report_.chi2 = final_fit.chi2;
  report_.dof = used - 3;
  report_.chi2_threshold = Threshold(used - 3);
  double hpl = kInf, heading_pl = kInf;
  if (status != PoseStatus::kAlarm) {
    const ProtectionLevelResult pl = protection_->Compute(A_, final_, P, e_, any_left_out);
    hpl = pl.hpl;
    heading_pl = pl.heading_pl_rad;
  }

  // 7. Recovery of quarantined transducers, history and the track. A held
  // sample is not verified: it feeds neither (a track that followed it would
  // follow the fault, and its prior then isolate a healthy cable).
  const bool good = status == PoseStatus::kOk || status == PoseStatus::kExcluded;
  for (int i = 0; i < n_; ++i) {
    if (final_[i] && good) {
      last_good_reading_[i] = readings[i];
      last_good_t_[i] = t;
    }
    if (!quarantined_[i] || i == isolated || check_[i] != ReadingCheck::kPass) continue;
    if (multi_isolated_ > 0 && set_[i] && !final_[i]) continue;  // isolated just now
    // Residual in the transducer's own sigma, not inflated by the others'
    // uncertainty about its prediction: where the others cannot predict it
    // well (weak geometry) a bias could hide in that uncertainty, so the
    // transducer waits for a geometry that can vouch for it.
    const double z = report_.transducers[i].residual / layout_.transducers[i].sigma;
    if (good && std::isfinite(z) && std::abs(z) <= w_threshold_) {
      last_good_reading_[i] = readings[i];
      last_good_t_[i] = t;
      if (++consistent_count_[i] >= options_.recovery_samples) {
        quarantined_[i] = 0;
        consistent_count_[i] = 0;
      }
    } else {
      consistent_count_[i] = 0;
    }
  }
  if (status == PoseStatus::kOk && isolated < 0) {
    PushWindow();
  } else {
    ClearWindow();
  }
  if (good) {
    tracker_.Update(t_m, final_fit.pose, P + Q_jitter);
  } else if (status == PoseStatus::kAlarm && dof == 0) {
    // No redundancy to judge: follow the cables so an alarm does not latch.
    tracker_.Restart(t_m, all.pose, all.covariance);
  }

  // 8. The pose at the row time t. The snapshot is the pose at t_m: carried
  // forward by the track's velocity over the delay, its covariance grows by
  // the velocity's (delay^2 P_v) and the jitter's; the protection level by
  // the same terms at the integrity quantile. Without a track the velocity is
  // unknown within the machine's limits.
  const double delay = options_.reading_delay_s;
  const double jitter = options_.reading_time_jitter_s;
  Pose2 out = final_fit.pose;
  Eigen::Matrix3d out_cov = P;
  if (delay > 0 || jitter > 0) {
    const bool tracked = good && tracker_.Tracking(t_m);
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    Eigen::Matrix3d Pv;
    if (tracked) {
      v = tracker_.state().tail<3>();
      Pv = tracker_.covariance().bottomRightCorner<3, 3>();
    } else {
      const ReadingCheckLimits& ml = motion_limits_;
      Pv = Eigen::Vector3d(ml.max_speed * ml.max_speed, ml.max_speed * ml.max_speed,
                           ml.max_yaw_rate_rad_per_s * ml.max_yaw_rate_rad_per_s)
               .asDiagonal();
    }
    out = Pose2(out.x + v[0] * delay, out.y + v[1] * delay,
                WrapAngle(out.heading_rad + v[2] * delay));
    out_cov += Pv * (delay * delay + jitter * jitter) + v * v.transpose() * (jitter * jitter);
    hpl += integrity_quantile_ * (std::sqrt(std::max(0.0, Pv(0, 0) + Pv(1, 1))) * (delay + jitter) +
                                  v.head<2>().norm() * jitter);
    heading_pl += integrity_quantile_ *
                  (std::sqrt(std::max(0.0, Pv(2, 2))) * (delay + jitter) + std::abs(v[2]) * jitter);
  }
  if (options_.report_fused && good && tracker_.Tracking(t_m)) {
    // The fused track at t. Its protection level: the snapshot's bound plus
    // the (known) distance between the two (triangle inequality).
    Pose2 fused;
    Eigen::Matrix3d fused_cov;
    if (tracker_.Predict(t, &fused, &fused_cov)) {
      // Only the white part of the reading errors averages down in the
      // filter; the static part passes through it as it is in the snapshot.
      const double f = options_.white_error_fraction;
      hpl += std::hypot(fused.x - out.x, fused.y - out.y);
      heading_pl += std::abs(WrapAngle(fused.heading_rad - out.heading_rad));
      out = fused;
      out_cov = f * fused_cov + (1.0 - f) * out_cov;
    }
  }
  report_.pose = out;
  report_.covariance = 0.5 * (out_cov + out_cov.transpose());
  report_.hpl = hpl;
  report_.heading_pl_rad = heading_pl;
  // Alert limits: a pose whose protection level exceeds what the user can
  // accept is not available for guidance (the aviation rule PL > AL).
  if (report_.status == PoseStatus::kOk || report_.status == PoseStatus::kExcluded) {
    if (hpl > alert_limit_ || heading_pl > heading_alert_limit_rad_) {
      report_.status = PoseStatus::kAlarm;
      Message("protection level %.4g (heading %.4g deg) above the alert limit %.4g (%.4g deg)", hpl,
              RadToDeg(heading_pl), alert_limit_, RadToDeg(heading_alert_limit_rad_));
    }
  }
  return report_;
}

}  // namespace internal

PoseEstimator::PoseEstimator(const Layout& layout, const PoseEstimatorOptions& options)
    : impl_(new internal::PoseEstimatorImpl(layout, options)) {}
PoseEstimator::~PoseEstimator() = default;
PoseEstimator::PoseEstimator(PoseEstimator&&) noexcept = default;
PoseEstimator& PoseEstimator::operator=(PoseEstimator&&) noexcept = default;
const PoseReport& PoseEstimator::Update(double t, const Eigen::VectorXd& readings) {
  return impl_->Update(t, readings);
}
void PoseEstimator::Reset() { impl_->Reset(); }
const Status& PoseEstimator::status() const { return impl_->status_; }
const Layout& PoseEstimator::layout() const { return impl_->layout_; }
const PoseEstimatorOptions& PoseEstimator::options() const { return impl_->options_; }

}  // namespace wirepose
