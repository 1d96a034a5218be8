// Exclusion stage: which cable (or cables) to leave out when the consistency
// tests detect a fault, and the fit without them.
//
// Tried in order (docs/ESTIMATOR.md, step 5):
// 1. from the snapshot, with >= min_transducers_for_snapshot_isolation
//    candidates: leave-one-out least-squares fits; a cable is isolated when
//    it is the only one whose removal passes the chi-square and its parity-
//    space signature (SignatureCosine) is more than min_signature_angle_deg
//    from every other cable's;
// 2. the persistent-bias suspect, when only the EWMA test fired and it is
//    isolable (>= 5 cables, a clear margin);
// 3. the cables whose readings alone fail the per-cable innovation test,
//    when every pose-level test against the prediction passed, with
//    >= min_transducers_for_snapshot_isolation candidates and step 1 not
//    decisive (the snapshot consistent, or inconsistent with several
//    leave-one-out fits passing). They are left out together (at most
//    max_exclusions_per_sample) when the rest, more than half of the cables
//    and at least four, is consistent, agrees with the prediction (NIS), and
//    each one left out disagrees with it on its own (|w| beyond the
//    single-residual threshold): the prediction detects, the snapshot
//    confirms. The innovations compare each reading with the track alone,
//    so a fault elsewhere moves them only through the track, when it has
//    absorbed it (a slow fault). A single fault on j gives j the snapshot's
//    largest |w| (Baarda: |M_ij| <= sqrt(M_ii M_jj)), so each cable left out
//    must also have a larger |w| in the snapshot than every cable kept, and
//    a parity signature separable from theirs (as in step 1). A single
//    multipath range among 24 fails its innovation long before the
//    snapshot's chi-square;
// 4. with the tracker's prediction (4 cables: one parity direction, every
//    signature parallel), a sound exclusion only: for each cable j, the pose
//    x_j of the others (consistent on its own when it has redundancy) is
//    compared with the prediction x_p allowing for a fault on j that the
//    track may already have absorbed, a shift beta u_j along j's pose
//    signature u_j = P a_j with |beta| <= (sqrt(chi2 threshold) + k) /
//    sqrt(r_j) (the largest whitened bias the snapshot test misses, r_j the
//    redundancy number, k the integrity quantile):
//      q_j = min over |beta| <= B_j of |x_j - x_p - beta u_j|^2 in the metric
//            (P_j + P_p)^-1.
//    Under "j is faulty" q_j is chi-square with 3 dof, so j is plausible
//    while q_j <= chi2_3(false_exclusion_probability). Exactly one plausible
//    cable is isolated; none or several: kAlarm (a slow fault that pulled
//    the track leaves several plausible). The probability of leaving out a
//    healthy cable is then below false_exclusion_probability;
// 5. several cables at once (>= 6 candidates, max_exclusions_per_sample): the
//    largest w first, refit, while more than half of the cables and at least
//    four remain (the rest verifies itself), accepted when the rest is
//    consistent and every cable left out disagrees with it on its own.
// The fit without the isolated cables must pass its own chi-square test.
// Nothing identified: kAlarm with the reason. Stateless between samples.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_EXCLUSION_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_EXCLUSION_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/internal/consistency_tests.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace internal {

// |cos| of the angle between the parity-space signatures of cables i and j:
// with whitened Jacobian rows a (lin.A) and P = (A^T A)^-1 of the fit, a bias
// on reading i moves the residual vector along M e_i, M = I - A P A^T, so
// |cos| = |M_ij| / sqrt(M_ii M_jj). 1 when either signature vanishes (not
// detectable). With 4 cables and 3 unknowns every signature is the same
// single parity direction.
double SignatureCosine(const Eigen::MatrixXd& A, const Eigen::Matrix3d& P, int i, int j);

struct ExclusionResult {
  PoseStatus status = PoseStatus::kOk;  // kOk (nothing to do), kExcluded or kAlarm
  int isolated = -1;                    // the (first) cable isolated now, or -1
  int num_isolated_together = 0;        // > 0: how many left out together (steps 3, 5)
  bool prior_used = false;              // step 3 isolated or step 4 was tried
  int plausible = 0;                    // step 4: cables whose hypothesis fits
};

class Exclusion {
 public:
  Exclusion(const Layout& layout, const PoseEstimatorOptions& options, const Thresholds& thresholds,
            CableFitter* fitter);

  // `snapshot`: the least-squares fit of the m `candidates`, from
  // `robust_pose`. On kExcluded, fit() / used() are the fit without the
  // isolated cables; otherwise used() is `candidates` and fit() the snapshot.
  // On kAlarm, *message says why.
  ExclusionResult Run(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates,
                      int m, const CableFit& snapshot, const Pose2& robust_pose,
                      const ConsistencyResult& tests, const Prediction& prediction,
                      std::string* message);

  const CableFit& fit() const { return *fit_; }
  const std::vector<uint8_t>& used() const { return used_; }

 private:
  // Leave-one-out fits of the candidates (with `prior` when given): the cable
  // whose removal alone passes, in *candidate; returns how many pass.
  int LeaveOneOut(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates,
                  int dof_without, const Pose2& start, const RobustFit::Prior* prior,
                  int* candidate);
  // Step 4: the cables whose hypothesis the prediction cannot rule out (the
  // last one in *candidate); returns how many.
  int PlausibleWithPrediction(const Eigen::VectorXd& readings,
                              const std::vector<uint8_t>& candidates, int m,
                              const CableFit& snapshot, const Pose2& robust_pose,
                              const Prediction& prediction, int* candidate);
  // Step 3's verdict on the cables whose readings alone failed the
  // innovation test.
  enum class Flagged {
    kNotApplicable,     // no such cable, over the cap, or too few would be left
    kRestInconsistent,  // the rest fails its chi-square
    kRestDisagrees,     // the rest's pose fails the NIS against the prediction
    kNotConfirmed,      // a flagged cable agrees with the rest (|w| <= threshold)
    kNotLargest,        // a kept cable's |w| in the snapshot is as large
    kNotSeparable,      // a kept cable's parity signature is too close
    kExcluded,          // left out: sub_ is the rest, final_ its fit
  };
  Flagged FlaggedByPrediction(const Eigen::VectorXd& readings,
                              const std::vector<uint8_t>& candidates, int m,
                              const CableFit& snapshot, const ConsistencyResult& tests,
                              const Prediction& prediction, const Pose2& robust_pose,
                              int* explains);
  // Takes sub_ (the rest) and final_ (its fit) as the exclusion's result.
  void AcceptSubset(const std::vector<uint8_t>& candidates, int removed, bool prior_used,
                    ExclusionResult* result);
  bool SeveralAtOnce(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates, int m,
                     const CableFit& snapshot, int* removed);

  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  const Thresholds& thresholds_;
  CableFitter* fitter_;
  int n_ = 0;
  std::vector<uint8_t> used_, sub_;
  CableFit scratch_, final_;
  const CableFit* fit_ = nullptr;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_EXCLUSION_H_
