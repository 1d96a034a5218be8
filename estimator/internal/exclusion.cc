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

namespace {

// The fewest cables a set left after an exclusion may have: more than half
// of the m candidates and at least four (the rest verifies itself).
int MinRest(int m) { return std::max(4, m / 2 + 1); }

}  // namespace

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
    const Eigen::Vector3d d = PoseInnovation(scratch_.pose, prediction.pose);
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

Exclusion::Flagged Exclusion::FlaggedByPrediction(const Eigen::VectorXd& readings,
                                                  const std::vector<uint8_t>& candidates, int m,
                                                  const CableFit& snapshot,
                                                  const ConsistencyResult& tests,
                                                  const Prediction& prediction,
                                                  const Pose2& robust_pose, int* explains) {
  *explains = -1;
  const Innovations& in = *tests.innovations;
  const int k = in.failures;
  if (k < 1 || k > options_.max_exclusions_per_sample || m - k < MinRest(m))
    return Flagged::kNotApplicable;
  for (int i = 0; i < n_; ++i) sub_[i] = candidates[i] && !in.failed[i];
  // The rest: consistent (with the calibration's allowance, as the snapshot
  // was tested) ...
  CableFit& f = final_;
  fitter_->FitSet(readings, sub_, robust_pose, nullptr, &f);
  if (!f.ok || thresholds_.Inconsistent(f.chi2 / tests.chi2_scale, m - k - 3))
    return Flagged::kRestInconsistent;
  // ... agreeing with the prediction ...
  if (!(Nis(PoseInnovation(f.pose, prediction.pose), f.covariance + prediction.covariance) <=
        thresholds_.Chi2(3)))
    return Flagged::kRestDisagrees;
  // ... and each one flagged disagreeing with it on its own (its predictive
  // residual, whose variance a calibrated layout raises by S_ii): the
  // snapshot confirms what the prediction saw.
  const Eigen::VectorXd* S = tests.calibration_variance;
  for (int i = 0; i < n_; ++i) {
    if (!candidates[i] || !in.failed[i]) continue;
    const double s_ii = S != nullptr && S->size() == n_ && (*S)[i] > 0 ? (*S)[i] : 0.0;
    if (!(std::abs(PredictiveResidual(f.lin, f.covariance, i, s_ii)) > thresholds_.w))
      return Flagged::kNotConfirmed;
  }
  // A fault on a cable kept could have pulled the track, and so the
  // innovations (slow faults do). In the snapshot, though, a single fault on
  // j gives j the largest standardised residual, |w_i| <= |w_j| for every
  // other i (|M_ij| <= sqrt(M_ii M_jj)), along its own parity signature: so
  // each flagged cable must have a larger |w| than every cable kept, and a
  // signature separable from theirs (as in step 1).
  double kept_max = 0.0;
  for (int j = 0; j < n_; ++j) {
    if (!sub_[j]) continue;
    const double w = std::abs(StandardisedResidual(snapshot.lin, snapshot.covariance, j));
    if (w > kept_max || !std::isfinite(w)) {
      kept_max = std::isfinite(w) ? w : std::numeric_limits<double>::infinity();
      *explains = j;
    }
  }
  for (int i = 0; i < n_; ++i) {
    if (!candidates[i] || !in.failed[i]) continue;
    if (!(std::abs(StandardisedResidual(snapshot.lin, snapshot.covariance, i)) > kept_max))
      return Flagged::kNotLargest;
    for (int j = 0; j < n_; ++j) {
      if (sub_[j] &&
          SignatureCosine(snapshot.lin.A, snapshot.covariance, i, j) > thresholds_.cos_min_angle) {
        *explains = j;
        return Flagged::kNotSeparable;
      }
    }
  }
  *explains = -1;
  return Flagged::kExcluded;
}

bool Exclusion::SeveralAtOnce(const Eigen::VectorXd& readings,
                              const std::vector<uint8_t>& candidates, int m,
                              const CableFit& snapshot, int* removed) {
  // No single cable explains the inconsistency (e.g. multipath on several
  // ranges): leave out the largest standardised residual and refit, while
  // more than half of the cables and at least four remain (the rest can
  // still verify itself), until the rest is consistent.
  const int keep = MinRest(m);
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

void Exclusion::AcceptSubset(const std::vector<uint8_t>& candidates, int removed, bool prior_used,
                             ExclusionResult* result) {
  std::copy(sub_.begin(), sub_.end(), used_.begin());
  fit_ = &final_;
  for (int i = 0; i < n_; ++i) {
    if (candidates[i] && !used_[i] && result->isolated < 0) result->isolated = i;
  }
  result->num_isolated_together = removed;
  result->prior_used = prior_used;
  result->status = PoseStatus::kExcluded;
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
  Flagged flagged = Flagged::kNotApplicable;
  int explains = -1;
  if (passing != 1 && prediction.prior && !tests.prior_pose_disagrees &&
      tests.innovations != nullptr && m >= options_.min_transducers_for_snapshot_isolation) {
    flagged = FlaggedByPrediction(readings, candidates, m, snapshot, tests, prediction, robust_pose,
                                  &explains);
    if (flagged == Flagged::kExcluded)
      AcceptSubset(candidates, tests.innovations->failures, true, &result);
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
      AcceptSubset(candidates, removed, false, &result);  // the snapshot decided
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
    } else if (flagged != Flagged::kNotApplicable) {
      // Step 3 judged the readings that alone disagree with the prediction:
      // name them and why they were kept.
      const int k = tests.innovations->failures;
      FormatMessage(message, "the reading%s of ", k > 1 ? "s" : "");
      int named = 0;
      for (int i = 0; i < n_; ++i) {
        if (!candidates[i] || !tests.innovations->failed[i]) continue;
        if (named++ > 0) message->append(", ");
        message->append(layout_.transducers[i].id);
      }
      message->append(k > 1 ? " disagree" : " disagrees");
      message->append(" with the prediction, but ");
      switch (flagged) {
        case Flagged::kRestInconsistent:
          message->append("the other cables are inconsistent without ");
          message->append(k > 1 ? "them" : "it");
          break;
        case Flagged::kRestDisagrees:
          message->append("the other cables' pose disagrees with the prediction too");
          break;
        case Flagged::kNotConfirmed:
          message->append("the other cables do not confirm ");
          message->append(k > 1 ? "them" : "it");
          break;
        case Flagged::kNotLargest:
          message->append("the snapshot's largest residual is ");
          message->append(layout_.transducers[std::max(0, explains)].id);
          message->append("'s (a fault there may have pulled the track)");
          break;
        default:  // kNotSeparable
          message->append("a fault on ");
          message->append(layout_.transducers[std::max(0, explains)].id);
          message->append(" looks the same in the snapshot");
          break;
      }
    } else {
      FormatMessage(message,
                    "the pose disagrees with the prediction and no single cable explains it");
    }
    if (flagged == Flagged::kNotApplicable && result.prior_used && result.plausible > 1) {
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
