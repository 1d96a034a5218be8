#include "estimator/internal/exclusion.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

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

int Exclusion::PlausibleWithPrediction(const Eigen::VectorXd& readings,
                                       const std::vector<uint8_t>& candidates, int m,
                                       const CableFit& snapshot, const Pose2& robust_pose,
                                       const Prediction& prediction, int* candidate) {
  *candidate = -1;
  if (m < 4) return 0;  // three cables: the others cannot fix a pose
  const double sqrt_threshold = std::sqrt(thresholds_.Chi2(m - 3));
  int plausible = 0;
  for (int j = 0; j < n_; ++j) {
    if (!candidates[j]) continue;
    std::copy(candidates.begin(), candidates.end(), sub_.begin());
    sub_[j] = 0;
    fitter_->FitSet(readings, sub_, robust_pose, nullptr, &scratch_);
    if (!scratch_.ok || thresholds_.Inconsistent(scratch_.chi2, m - 4)) continue;
    // The largest fault on j the snapshot test could have missed, as a pose
    // shift along j's signature: what the track may have absorbed.
    const Eigen::Vector3d a = snapshot.lin.A.row(j).transpose();
    const Eigen::Vector3d u = snapshot.covariance * a;
    const double r_j = 1.0 - a.dot(u);
    const double bound = r_j > 1e-9 ? (sqrt_threshold + thresholds_.integrity) / std::sqrt(r_j)
                                    : std::numeric_limits<double>::infinity();
    const Eigen::Vector3d d(scratch_.pose.x - prediction.pose.x,
                            scratch_.pose.y - prediction.pose.y,
                            WrapAngle(scratch_.pose.heading_rad - prediction.pose.heading_rad));
    const Eigen::LDLT<Eigen::Matrix3d> S(scratch_.covariance + prediction.covariance);
    const Eigen::Vector3d Wu = S.solve(u);
    const double uWu = u.dot(Wu);
    double beta = uWu > 0 ? Wu.dot(d) / uWu : 0.0;
    beta = std::max(-bound, std::min(bound, beta));
    const Eigen::Vector3d rest = d - beta * u;
    const double q = rest.dot(S.solve(rest));
    if (q <= thresholds_.sound_exclusion) {
      ++plausible;
      *candidate = j;
    }
  }
  return plausible;
}

bool Exclusion::FlaggedByPrediction(const Eigen::VectorXd& readings,
                                    const std::vector<uint8_t>& candidates, int m,
                                    const ConsistencyResult& tests, const Prediction& prediction,
                                    const Pose2& robust_pose) {
  // The cables whose own reading disagrees with the prediction, while the
  // snapshot's pose agrees with it: a fault on another cable cannot move
  // their innovations (the prediction is the track's), so they are the
  // suspects, and the rest, more than half of the cables and at least four,
  // verifies itself as in SeveralAtOnce (a fault the prediction missed
  // leaves the rest inconsistent).
  const int k = tests.innovation_failures;
  if (k < 1 || k > options_.max_exclusions_per_sample || m - k < std::max(4, m / 2 + 1) ||
      tests.innovation_failed == nullptr)
    return false;
  const std::vector<uint8_t>& flagged = *tests.innovation_failed;
  for (int i = 0; i < n_; ++i) sub_[i] = candidates[i] && !flagged[i];
  CableFit& f = final_;
  fitter_->FitSet(readings, sub_, robust_pose, nullptr, &f);
  if (!f.ok || thresholds_.Inconsistent(f.chi2, m - k - 3)) return false;
  // The rest's pose agrees with the prediction (the track did not pull it) ...
  const Eigen::Vector3d nu(f.pose.x - prediction.pose.x, f.pose.y - prediction.pose.y,
                           WrapAngle(f.pose.heading_rad - prediction.pose.heading_rad));
  const Eigen::Matrix3d S = f.covariance + prediction.covariance;
  if (!(nu.dot(S.ldlt().solve(nu)) <= thresholds_.Chi2(3))) return false;
  // ... and each suspect disagrees with the rest on its own: the snapshot
  // confirms what the prediction saw.
  for (int i = 0; i < n_; ++i) {
    if (candidates[i] && flagged[i] &&
        !(std::abs(PredictiveResidual(f.lin, f.covariance, i)) > thresholds_.w))
      return false;
  }
  return true;
}

bool Exclusion::SeveralAtOnce(const Eigen::VectorXd& readings,
                              const std::vector<uint8_t>& candidates, int m,
                              const CableFit& snapshot, int* removed) {
  // No single cable explains the inconsistency (e.g. multipath on several
  // ranges): leave out the largest standardised residual and refit, while
  // more than half of the cables and at least four remain (the rest can
  // still verify itself), until the rest is consistent.
  const int keep = std::max(4, m / 2 + 1);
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
  // 3. Cables the prediction flags and the others confirm.
  if (passing != 1 && prediction.prior && !tests.prior_pose_disagrees &&
      m >= options_.min_transducers_for_snapshot_isolation &&
      FlaggedByPrediction(readings, candidates, m, tests, prediction, robust_pose)) {
    std::copy(sub_.begin(), sub_.end(), used_.begin());
    fit_ = &final_;
    for (int i = 0; i < n_; ++i) {
      if (candidates[i] && !used_[i] && result.isolated < 0) result.isolated = i;
    }
    result.num_isolated_together = tests.innovation_failures;
    result.prior_used = true;
    result.status = PoseStatus::kExcluded;
  }
  // 4. With the prediction: a sound exclusion only.
  if (result.isolated < 0 && passing != 1 && prediction.prior &&
      (tests.snapshot_inconsistent || tests.prior_disagrees)) {
    result.plausible = PlausibleWithPrediction(readings, candidates, m, snapshot, robust_pose,
                                               prediction, &candidate);
    passing = result.plausible;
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
  // 5. Several at once.
  if (result.isolated < 0 && tests.snapshot_inconsistent &&
      options_.max_exclusions_per_sample >= 2 && m >= 6) {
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
    } else if (!tests.prior_pose_disagrees && tests.innovation_failures > 0 &&
               tests.innovation_failed != nullptr) {
      // Only readings disagree with the prediction: name them.
      FormatMessage(message, "the reading%s of ", tests.innovation_failures > 1 ? "s" : "");
      int named = 0;
      for (int i = 0; i < n_; ++i) {
        if (!candidates[i] || !(*tests.innovation_failed)[i]) continue;
        if (named++ > 0) message->append(", ");
        message->append(layout_.transducers[i].id);
      }
      message->append(tests.innovation_failures > 1 ? " disagree" : " disagrees");
      message->append(" with the prediction and the other cables do not confirm it");
    } else {
      FormatMessage(message,
                    "the pose disagrees with the prediction and no single cable explains it");
    }
    if (result.prior_used && result.plausible > 1) {
      char more[160];
      std::snprintf(more, sizeof(more),
                    "; the prediction cannot tell which of %d cables (it may have followed a "
                    "slow fault)",
                    result.plausible);
      message->append(more);
    }
  }
  return result;
}

}  // namespace internal
}  // namespace wirepose
