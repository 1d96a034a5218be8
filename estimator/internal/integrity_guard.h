// Integrity guard stage: the checks that keep a pose the readings cannot
// vouch for from being reported good.
//
// - Branch ambiguity (three cables, no redundancy): three cables can have
//   several exact solutions (IC 9254's branches, eqs. 57-60), and near a
//   singular pose the track can slip onto the wrong one. Another exact
//   solution within branch_ambiguity_radius_m and _heading_deg of the fit
//   makes the pose kAlarm.
// - Undetected-error bound: with redundancy, a bias on cable i just under the
//   chi-square threshold moves pose component k by
//   |(P a_i)_k| sqrt(threshold / r_i) (r_i its redundancy number); over
//   sqrt(P_kk), the worst i and k: the geometry's integrity in sigmas.
//   Above max_undetected_error_sigmas: kAlarm ("weak geometry").
// - Reachability (no redundancy): a three-cable pose must lie within the
//   machine's speed limits (times rate_margin, plus 5 sigma) of the last pose
//   redundancy verified (>= 4 cables, trusted); else kAlarm. State kept: that
//   verified pose.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_INTEGRITY_GUARD_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_INTEGRITY_GUARD_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/reading_checks.h"
#include "estimator/robust_fit.h"

namespace wirepose {
namespace internal {

class IntegrityGuard {
 public:
  IntegrityGuard(const Layout& layout, const PoseEstimatorOptions& options,
                 const Thresholds& thresholds, const ReadingCheckLimits& motion_limits);

  // True when `fit` uses exactly three cables and another exact solution of
  // them lies close (writes *message).
  bool BranchAmbiguous(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                       const CableFit& fit, RobustFit& solver, std::string* message);

  // The undetected-error bound of `fit` over the cables in `used` (num_used
  // of them; +inf below 4) and the cable that attains it (-1 if none).
  double UndetectedErrorSigmas(const CableFit& fit, const std::vector<uint8_t>& used, int num_used,
                               int* worst) const;

  // The reachability guard for a trusted pose at t: with >= 4 cables it
  // becomes the verified pose; with 3 it must be reachable from it. Returns
  // false (and writes *message) when it is not.
  bool Reachable(double t, const CableFit& fit, int num_used, std::string* message);

  void Reset() { have_verified_ = false; }

 private:
  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  const Thresholds& thresholds_;
  ReadingCheckLimits motion_;
  bool have_verified_ = false;
  Pose2 verified_pose_;
  double verified_t_ = 0.0;
  std::array<RobustFit::Result, RobustFit::kMaxSolutions> roots_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_INTEGRITY_GUARD_H_
