#include "estimator/internal/exclusion.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "estimator/internal/message.h"

namespace wirepose {
namespace internal {

double SignatureCosine(const Eigen::MatrixXd& A, const Eigen::Matrix3d& P, int i, int j) {
  const Eigen::Vector3d ai = A.row(i).transpose();
  const Eigen::Vector3d aj = A.row(j).transpose();
  const double mii = 1.0 - ai.dot(P * ai);
  const double mjj = 1.0 - aj.dot(P * aj);
  const double mij = (i == j ? 1.0 : 0.0) - ai.dot(P * aj);
  if (!(mii > 1e-12) || !(mjj > 1e-12)) return 1.0;
  return std::min(1.0, std::abs(mij) / std::sqrt(mii * mjj));
}

Exclusion::Exclusion(const Layout& layout, const PoseEstimatorOptions& options,
                     const Thresholds& thresholds, CableFitter* fitter)
    : layout_(layout),
      options_(options),
      thresholds_(thresholds),
      fitter_(fitter),
      n_(layout.num_transducers()) {
  used_.assign(n_, 0);
  sub_.assign(n_, 0);
  scratch_.Resize(n_);
  final_.Resize(n_);
}

int Exclusion::LeaveOneOut(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates,
                           int dof_without, const Pose2& start, const RobustFit::Prior* prior,
                           int* candidate) {
  int passing = 0;
  *candidate = -1;
  for (int i = 0; i < n_; ++i) {
    if (!candidates[i]) continue;
    std::copy(candidates.begin(), candidates.end(), sub_.begin());
    sub_[i] = 0;
    fitter_->FitSet(readings, sub_, start, prior, &scratch_);
    const bool passes = prior == nullptr ? !thresholds_.Inconsistent(scratch_.chi2, dof_without)
                                         : scratch_.chi2 <= thresholds_.Chi2(dof_without);
    if (scratch_.ok && passes) {
      ++passing;
      *candidate = i;
    }
  }
  return passing;
}

bool Exclusion::SeveralAtOnce(const Eigen::VectorXd& readings,
                              const std::vector<uint8_t>& candidates, int m,
                              const CableFit& snapshot, int* removed) {
  // No single cable explains the inconsistency (e.g. multipath on several
  // ranges): leave out the largest standardised residual and refit, while
  // more than half of the cables and min_transducers_for_snapshot_isolation
  // remain, until the rest is consistent.
  const int keep = std::max(options_.min_transducers_for_snapshot_isolation, m / 2 + 1);
  std::copy(candidates.begin(), candidates.end(), sub_.begin());
  CableFit& f = final_;
  f = snapshot;
  int left = m;
  *removed = 0;
  bool consistent = false;
  while (left > keep && *removed < options_.max_exclusions_per_sample) {
    int worst = -1;
    double worst_w = 0.0;
    for (int i = 0; i < n_; ++i) {
      if (!sub_[i]) continue;
      const double w = std::abs(StandardisedResidual(f.lin, f.covariance, i));
      if (w > worst_w) {
        worst_w = w;
        worst = i;
      }
    }
    if (worst < 0) break;
    sub_[worst] = 0;
    --left;
    ++*removed;
    fitter_->FitSet(readings, sub_, f.pose, nullptr, &f);
    if (!f.ok) break;
    if (!thresholds_.Inconsistent(f.chi2, left - 3)) {
      consistent = true;
      break;
    }
  }
  // Each one left out must disagree with the others' pose on its own.
  for (int i = 0; i < n_ && consistent; ++i) {
    if (!candidates[i] || sub_[i]) continue;
    consistent = !(std::abs(PredictiveResidual(f.lin, f.covariance, i)) <= thresholds_.w);
  }
  return consistent;
}

ExclusionResult Exclusion::Run(const Eigen::VectorXd& readings,
                               const std::vector<uint8_t>& candidates, int m,
                               const CableFit& snapshot, const Pose2& robust_pose,
                               const ConsistencyResult& tests, const Prediction& prediction,
                               std::string* message) {
  ExclusionResult result;
  std::copy(candidates.begin(), candidates.end(), used_.begin());
  fit_ = &snapshot;
  if (!tests.detected) return result;
  const int dof = m - 3;

  // 1. From the snapshot.
  int candidate = -1, passing = 0;
  if (tests.snapshot_inconsistent &&
      m >= std::max(4, options_.min_transducers_for_snapshot_isolation)) {
    passing = LeaveOneOut(readings, candidates, dof - 1, robust_pose, nullptr, &candidate);
    if (passing == 1) {
      // Separable from every other suspect in parity space?
      for (int j = 0; j < n_; ++j) {
        if (!candidates[j] || j == candidate) continue;
        if (SignatureCosine(snapshot.lin.A, snapshot.covariance, candidate, j) >
            thresholds_.cos_min_angle) {
          passing = 0;
          break;
        }
      }
    }
  }
  // 2. The persistent-bias suspect.
  if (passing != 1 && !tests.snapshot_inconsistent && !tests.prior_disagrees &&
      tests.bias_suspect >= 0 && !tests.bias_ambiguous) {
    passing = 1;
    candidate = tests.bias_suspect;
  }
  // 3. With the prediction as three pseudo-measurements.
  if (passing != 1 && prediction.prior && (tests.snapshot_inconsistent || tests.prior_disagrees)) {
    RobustFit::Prior prior;
    prior.pose = prediction.pose;
    Eigen::Matrix3d info = prediction.covariance.inverse();
    info = 0.5 * (info + info.transpose());
    Eigen::LLT<Eigen::Matrix3d> llt(info);
    prior.sqrt_information = llt.matrixU();
    passing = LeaveOneOut(readings, candidates, m - 1, robust_pose, &prior, &candidate);
    result.prior_used = true;
  }
  if (passing == 1) {
    used_[candidate] = 0;
    fitter_->FitSet(readings, used_, robust_pose, nullptr, &final_);
    if (final_.ok && !thresholds_.Inconsistent(final_.chi2, m - 4)) {
      result.isolated = candidate;
      result.status = PoseStatus::kExcluded;
      fit_ = &final_;
    } else {
      std::copy(candidates.begin(), candidates.end(), used_.begin());
    }
  }
  // 4. Several at once.
  if (result.isolated < 0 && tests.snapshot_inconsistent &&
      options_.max_exclusions_per_sample >= 2 &&
      m >= std::max(6, options_.min_transducers_for_snapshot_isolation + 1)) {
    int removed = 0;
    if (SeveralAtOnce(readings, candidates, m, snapshot, &removed)) {
      std::copy(sub_.begin(), sub_.end(), used_.begin());
      fit_ = &final_;
      for (int i = 0; i < n_; ++i) {
        if (candidates[i] && !used_[i] && result.isolated < 0) result.isolated = i;
      }
      result.num_isolated_together = removed;
      result.prior_used = false;  // the snapshot decided
      result.status = PoseStatus::kExcluded;
    }
  }
  if (result.isolated < 0) {
    result.status = PoseStatus::kAlarm;
    if (tests.bias_suspect >= 0 && !tests.snapshot_inconsistent && !tests.prior_disagrees) {
      FormatMessage(message, "persistent residual bias on %s (mean w %.3g, threshold %.3g)%s",
                    layout_.transducers[tests.bias_suspect].id.c_str(), tests.bias_mean_w,
                    thresholds_.ewma, tests.bias_ambiguous ? ": not isolable" : "");
    } else if (tests.snapshot_inconsistent) {
      FormatMessage(message,
                    "readings inconsistent (chi2 %.4g, threshold %.4g, %d dof)%s: fault not "
                    "isolable",
                    snapshot.chi2, thresholds_.Chi2(dof), dof,
                    tests.separation.separation_alarm ? ", solution separation exceeded" : "");
    } else {
      FormatMessage(message,
                    "the pose disagrees with the prediction and no single cable explains it");
    }
  }
  return result;
}

}  // namespace internal
}  // namespace wirepose
