#include "estimator/internal/consistency_tests.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace wirepose {
namespace internal {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Vector3d PoseInnovation(const Pose2& pose, const Pose2& predicted) {
  return Eigen::Vector3d(pose.x - predicted.x, pose.y - predicted.y,
                         WrapAngle(pose.heading_rad - predicted.heading_rad));
}

double Nis(const Eigen::Vector3d& nu, const Eigen::Matrix3d& S) {
  return nu.dot(S.ldlt().solve(nu));
}

ConsistencyTests::ConsistencyTests(const Layout& layout, const PoseEstimatorOptions& options,
                                   const Thresholds& thresholds, const ProtectionLevel& protection)
    : layout_(layout),
      options_(options),
      thresholds_(thresholds),
      protection_(protection),
      n_(layout.num_transducers()) {
  ewma_.assign(n_, 0.0);
  scaled_e_.setZero(n_);
  innovations_.failed.assign(n_, 0);
  ring_stat_.assign(options_.consistency_window_samples - 1, 0.0);
  ring_dof_.assign(options_.consistency_window_samples - 1, 0);
}

void ConsistencyTests::Reset() {
  std::fill(ewma_.begin(), ewma_.end(), 0.0);
  ClearWindow();
}

void ConsistencyTests::ResetBias() { std::fill(ewma_.begin(), ewma_.end(), 0.0); }

void ConsistencyTests::ClearWindow() {
  window_count_ = 0;
  window_sum_ = 0.0;
  window_sum_dof_ = 0;
  ring_next_ = 0;
}

void ConsistencyTests::PushWindow() {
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

void ConsistencyTests::Finish(bool push) {
  if (push) {
    PushWindow();
  } else {
    ClearWindow();
  }
}

ConsistencyResult ConsistencyTests::Test(const Eigen::VectorXd& readings,
                                         const std::vector<uint8_t>& candidates, int m,
                                         const CableFit& snapshot, const Prediction& prediction,
                                         RobustFit& solver, double chi2_scale,
                                         const Eigen::VectorXd* calibration_variance) {
  ConsistencyResult r;
  const int dof = m - 3;
  const double chi2 = chi2_scale == 1.0 ? snapshot.chi2 : snapshot.chi2 / chi2_scale;
  window_stat_ = kNaN;
  r.chi2_scale = chi2_scale;
  r.calibration_variance = calibration_variance;
  // Cable i's separation is proportional to its residual e_i, whose variance
  // the calibration raises from r_i to r_i + S_ii.
  const bool calibrated = calibration_variance != nullptr && calibration_variance->size() == n_;
  const Eigen::VectorXd* e = &snapshot.lin.e;
  if (calibrated) {
    for (int i = 0; i < n_; ++i) {
      scaled_e_[i] = snapshot.lin.e[i];
      if (!candidates[i] || !((*calibration_variance)[i] > 0)) continue;
      const Eigen::RowVector3d a = snapshot.lin.A.row(i);
      const double r_i = 1.0 - a * snapshot.covariance * a.transpose();
      if (r_i > 1e-12) scaled_e_[i] *= std::sqrt(r_i / (r_i + (*calibration_variance)[i]));
    }
    e = &scaled_e_;
  }
  r.separation = protection_.Compute(snapshot.lin.A, candidates, snapshot.covariance, *e, false);
  r.snapshot_inconsistent =
      thresholds_.Inconsistent(chi2, dof) || (dof >= 1 && r.separation.separation_alarm);

  if (prediction.prior) {
    const Pose2& pred = prediction.pose;
    const Eigen::Matrix3d& P_pred = prediction.covariance;
    // Innovation of the snapshot pose (3 dof), alone and together with the
    // snapshot's residuals (dof + 3): a fault that shows a little in both is
    // seen by the sum.
    const Eigen::Vector3d nu = PoseInnovation(snapshot.pose, pred);
    const double nis = Nis(nu, snapshot.covariance + P_pred);
    r.prior_pose_disagrees =
        !(nis <= thresholds_.Chi2(3)) || (dof >= 1 && !(chi2 + nis <= thresholds_.Chi2(dof + 3)));
    // Cable by cable: one cable's fault shows here at full size (1 dof) while
    // the pose-level tests see only its projection.
    Innovations& in = innovations_;
    std::fill(in.failed.begin(), in.failed.end(), 0);
    in.failures = 0;
    r.innovations = &in;
    for (int i = 0; i < n_; ++i) {
      if (!candidates[i]) continue;
      Eigen::RowVector3d J;
      const double predicted = solver.PredictReading(i, pred, &J);
      const double sigma = layout_.transducers[i].sigma;
      // The calibration's share of the reading's error that no pose absorbs
      // (S_ii, whitened) is in the innovation too: the track carries only the
      // part the pose absorbed.
      double var = sigma * sigma + J * P_pred * J.transpose();
      if (calibrated) var += sigma * sigma * (*calibration_variance)[i];
      if (!(std::abs(readings[i] - predicted) <= thresholds_.innovation * std::sqrt(var))) {
        in.failed[i] = 1;
        ++in.failures;
      }
    }
    // Over a window: under the model a Kalman filter's innovations are white
    // and the snapshots' residuals independent, so the sum over the last W
    // samples is chi-square with the summed dof; a ramping fault crosses it a
    // sample or more before any single-sample test.
    window_stat_ = chi2 + nis;
    window_dof_ = dof + 3;
    if (window_count_ > 0 && window_dof_ + window_sum_dof_ <= thresholds_.max_window_dof()) {
      const double sum = window_stat_ + window_sum_;
      if (!(sum <= thresholds_.WindowChi2(window_dof_ + window_sum_dof_)))
        r.prior_pose_disagrees = true;
    }
    r.prior_disagrees = r.prior_pose_disagrees || in.failures > 0;
  }

  // Persistent bias: each used cable's EWMA of its standardised residual; a
  // mean the noise cannot explain is a slow fault one snapshot misses.
  if (dof >= 1 && options_.bias_ewma_lambda > 0) {
    double best = 0.0, second = 0.0;
    for (int i = 0; i < n_; ++i) {
      if (!candidates[i]) {
        ewma_[i] = 0.0;
        continue;
      }
      const double w_i = StandardisedResidual(snapshot.lin, snapshot.covariance, i);
      const double w = std::isfinite(w_i) ? w_i : 0.0;
      ewma_[i] = (1.0 - options_.bias_ewma_lambda) * ewma_[i] + options_.bias_ewma_lambda * w;
      const double mag = std::abs(ewma_[i]);
      if (mag > best) {
        second = best;
        best = mag;
        r.bias_suspect = i;
      } else if (mag > second) {
        second = mag;
      }
    }
    if (!(best > thresholds_.ewma)) {
      r.bias_suspect = -1;
    } else {
      // With one redundancy all |w_i| are equal: not isolable.
      r.bias_ambiguous = m < 5 || second > 0.9 * best;
      r.bias_mean_w = ewma_[r.bias_suspect];
    }
  }
  r.detected = r.snapshot_inconsistent || r.prior_disagrees || r.bias_suspect >= 0;
  return r;
}

}  // namespace internal
}  // namespace wirepose
