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
//   redundancy verified (>= 4 cables, trusted), on a track that has not
//   restarted since (a cold start on three cables may land on another of
//   their exact solutions); else kAlarm. State kept: that verified pose.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_INTEGRITY_GUARD_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_INTEGRITY_GUARD_H_

#include <Eigen/Core>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/internal/consistency_tests.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/reading_checks.h"
#include "estimator/robust_fit.h"
#include "estimator/tracker.h"

namespace wirepose {
namespace internal {

// How far an undetected fault on one used cable could move a fit of N
// states, in the fit's sigmas: worst cable i and state k of
// |(P a_i)_k| sqrt(chi2_threshold / r_i) / sqrt(P_kk), a_i the whitened row
// of A, r_i = 1 - a_i^T P a_i its redundancy number (+inf where r_i vanishes).
// *worst: the cable that attains it (-1 if none). The planar path's bound
// (N = 3) and the full pose's (N = 6).
template <int N>
double UndetectedErrorBound(const Eigen::MatrixXd& A, const Eigen::Matrix<double, N, N>& P,
                            const std::vector<uint8_t>& used, double chi2_threshold, int* worst) {
  *worst = -1;
  const double sqrt_thr = std::sqrt(chi2_threshold);
  double undetected = 0.0;
  for (size_t i = 0; i < used.size(); ++i) {
    if (!used[i]) continue;
    const Eigen::Matrix<double, N, 1> a = A.row(i).transpose();
    const Eigen::Matrix<double, N, 1> Pa = P * a;
    const double r_i = 1.0 - a.dot(Pa);
    for (int k = 0; k < N; ++k) {
      const double slope = r_i > 1e-12 ? std::abs(Pa[k]) / std::sqrt(P(k, k) * r_i)
                                       : std::numeric_limits<double>::infinity();
      if (!(slope * sqrt_thr <= undetected)) {
        undetected = slope * sqrt_thr;
        *worst = static_cast<int>(i);
      }
    }
  }
  return undetected;
}

// The covariance of the shifts undetected faults could cause in a fit of N
// states: the sum over the used cables whose own undetected-error bound
// (UndetectedErrorBound's, on chi2_threshold) exceeds release_sigmas of
// B_i^2 u_i u_i^T, u_i = P a_i, B_i = (sqrt(chi2_threshold) + k) / sqrt(r_i),
// each B_i capped so that no state moves more than `cap` (per state, in its
// units: what the machine can move in a few seconds). Zero outside weak
// geometry. The planar path's (N = 3) and the full pose's (N = 6).
template <int N>
Eigen::Matrix<double, N, N> UndetectedShiftCovarianceOf(const Eigen::MatrixXd& A,
                                                        const Eigen::Matrix<double, N, N>& P,
                                                        const std::vector<uint8_t>& used,
                                                        double chi2_threshold,
                                                        double release_sigmas, double k,
                                                        const double (&cap)[N]) {
  Eigen::Matrix<double, N, N> Q = Eigen::Matrix<double, N, N>::Zero();
  const double sqrt_thr = std::sqrt(chi2_threshold);
  for (size_t i = 0; i < used.size(); ++i) {
    if (!used[i]) continue;
    const Eigen::Matrix<double, N, 1> a = A.row(i).transpose();
    const Eigen::Matrix<double, N, 1> u = P * a;
    const double r_i = 1.0 - a.dot(u);
    double slope = 0.0;
    for (int j = 0; j < N; ++j)
      slope = std::max(slope, r_i > 1e-12 ? std::abs(u[j]) / std::sqrt(P(j, j) * r_i)
                                          : std::numeric_limits<double>::infinity());
    if (slope * sqrt_thr <= release_sigmas) continue;
    double b = (sqrt_thr + k) / std::sqrt(std::max(r_i, 1e-12));
    // Beyond what the machine can move in a few seconds the dynamics decide
    // anyway; a bounded shift keeps the tracker's covariance well conditioned.
    double reach = 0.0;
    for (int j = 0; j < N; ++j) reach = std::max(reach, std::abs(u[j]) / cap[j]);
    if (reach > 0) b = std::min(b, 1.0 / reach);
    Q += (b * b) * u * u.transpose();
  }
  return Q;
}

// A weak-geometry passage's state (IntegrityGuard::Passage; the full pose's
// in full_pose_stage.h): whether one is on, since when, and the protection
// levels carried into it.
struct WeakPassage {
  bool in = false;
  double start_t_m = 0.0;
  double last_hpl = 0.0, last_heading_pl = 0.0;    // of the last trusted sample before it
  double entry_hpl = 0.0, entry_heading_pl = 0.0;  // carried through it

  // One sample with redundancy: `weak` when its bound exceeds the release
  // bound. Returns true when the passage begins here (the caller keeps the
  // track as it was); *checked: this sample must agree with that track (in
  // the passage, or its last sample on leaving).
  bool Step(double t_m, bool weak, bool* checked) {
    bool entered = false;
    if (weak && !in) {
      in = true;
      entered = true;
      start_t_m = t_m;
      entry_hpl = std::isfinite(last_hpl) ? last_hpl : 0.0;
      entry_heading_pl = std::isfinite(last_heading_pl) ? last_heading_pl : 0.0;
    }
    *checked = in;
    if (in && !weak) in = false;  // leaving: this last sample is still checked
    return entered;
  }
  // The levels of a trusted sample outside any passage.
  void NoteLevels(double hpl, double heading_pl_rad) {
    if (!in) {
      last_hpl = hpl;
      last_heading_pl = heading_pl_rad;
    }
  }
  // The floors of the levels in the passage: the distance to the coasted
  // track plus its bound (k sigma) plus the levels at entry.
  double HplFloor(double distance, double k_sigma) const { return distance + k_sigma + entry_hpl; }
  double HeadingPlFloor(double distance, double k_sigma) const {
    return distance + k_sigma + entry_heading_pl;
  }
  // The pose left the coasted track: the passage ends, *message says why.
  void Left(double t_m, double release_sigmas, std::string* message);
};

class IntegrityGuard {
 public:
  IntegrityGuard(const Layout& layout, const PoseEstimatorOptions& options,
                 const Thresholds& thresholds, const ReadingCheckLimits& motion_limits);

  // Three cables left (`fit` uses exactly three): which of their exact
  // solutions is the machine's (IC 9254's branches, eqs. 57-60).
  //
  // On the 2 x 2 topology the closed form gives both branches, told apart by
  // the sign (a or b) of the anchor's side of the line through the two
  // attachments; the branches meet where the anchor is on that line (the
  // paper's nu or eta ~ 0 or pi). On a track continuous from a verified pose
  // (warmed-up prediction) the sign is the predicted pose's: where the
  // prediction puts the anchor more than k sigma (the integrity quantile, the
  // prediction's covariance) off the line the branch with that sign is the
  // answer - the fit is moved onto it if needed (readings biased near the
  // meeting point make the branches pass each other without meeting, so
  // nearness alone would follow the wrong one) - and the side it crosses to
  // must be the side the track's rates carry the line to (the paper's
  // angular-rate rule as a cross-check). Within k sigma of the line: in doubt.
  //
  // Other layouts, or without such a track: another solution the prediction
  // cannot rule out (NIS against the prediction and the fit's covariance
  // above chi2_3 at false_exclusion_probability), or without a track one
  // within branch_ambiguity_radius_m and _heading_deg, puts it in doubt.
  struct BranchResult {
    bool ambiguous = false;
    bool on_track = false;          // in doubt only because the branches meet: coast the track
    const CableFit* fit = nullptr;  // the fit to report (`fit`, or the other branch's)
  };
  BranchResult CheckBranch(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                           const CableFit& fit, CableFitter& fitter, const Prediction& prediction,
                           std::string* message);

  // The undetected-error bound of `fit` over the cables in `used` (num_used
  // of them; +inf below 4) and the cable that attains it (-1 if none).
  double UndetectedErrorSigmas(const CableFit& fit, const std::vector<uint8_t>& used, int num_used,
                               int* worst) const;

  // The covariance of the shifts undetected faults could cause: the sum over
  // the used cables whose own bound exceeds alarm_release_max_undetected_sigmas
  // of B_i^2 u_i u_i^T, u_i = P a_i, B_i = (sqrt(chi2 threshold) + k) /
  // sqrt(r_i). Added to what the tracker is told about such a snapshot, so
  // that the track keeps the weak direction from its dynamics rather than
  // from a fit a fault could steer (zero outside weak geometry).
  Eigen::Matrix3d UndetectedShiftCovariance(const CableFit& fit, const std::vector<uint8_t>& used,
                                            int num_used) const;

  // The reachability guard for a pose at t: with 3 cables it must be
  // reachable from the last verified pose (NoteTrusted). Returns false (and
  // writes *message) when it is not.
  bool Reachable(double t, const CableFit& fit, int num_used, std::string* message);
  // Three cables left of a larger layout: false (writes *message) where their
  // geometry does not fix the pose within three_cable_max_position_2sigma_m
  // and _heading_2sigma_deg.
  bool ThreeCableGeometryGood(const CableFit& fit, int num_used, std::string* message) const;
  // End of a sample whose pose is trusted (after the hold): with >= 4 cables
  // it becomes the verified pose the reachability guard measures from.
  void NoteTrusted(double t, const CableFit& fit, int num_used);
  // Every sample: whether the track continued (a prediction existed). A
  // track that restarted since the last verified pose leaves a three-cable
  // pose's branch unknown: Reachable then refuses it.
  void NoteTrack(bool continued) {
    if (!continued) track_continuous_ = false;
  }

  // Weak-geometry passage (>= 4 cables): while the undetected-error bound
  // exceeds alarm_release_max_undetected_sigmas, a fault on the weak cable
  // could move the pose beyond what the linearised protection level covers
  // (onto another exact solution of the other cables: the paper's branches
  // meet there). Entering one keeps the track as it was (`tracker`, before
  // this sample's update) and the protection levels of the last sample
  // before it. Through the passage and on leaving it, the pose must agree
  // with that track coasted to now (NIS, 3 dof, at the false-alarm
  // probability), and the protection levels are at least the coasted track's
  // bound plus the distance to it plus the levels at entry (what an
  // undetected fault could already have moved the track). Returns false
  // (and writes *message) when the pose leaves the coasted track.
  struct PassageResult {
    bool ok = true;
    bool in_passage = false;
    double hpl_floor = 0.0;         // layout units
    double heading_pl_floor = 0.0;  // radians
  };
  PassageResult Passage(double t_m, const CableFit& fit, const Eigen::Matrix3d& jitter,
                        int num_used, double undetected_error_sigmas,
                        const ConstantVelocityTracker& tracker, std::string* message);
  // The protection levels of a trusted sample outside any passage (the
  // allowance carried into the next passage).
  void NoteProtectionLevels(double hpl, double heading_pl_rad) {
    passage_.NoteLevels(hpl, heading_pl_rad);
  }
  const ConstantVelocityTracker& passage_track() const { return passage_track_; }
  bool in_passage() const { return passage_.in; }
  double passage_start_t_m() const { return passage_.start_t_m; }

  void Reset() {
    have_verified_ = false;
    track_continuous_ = false;
    passage_.in = false;
    last_branch_sign_ = 0;
  }

 private:
  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  const Thresholds& thresholds_;
  ReadingCheckLimits motion_;
  bool have_verified_ = false;
  bool track_continuous_ = false;  // no track restart since the verified pose
  CableFit branch_fit_;            // the fit moved onto the predicted branch
  int last_branch_sign_ = 0;
  WeakPassage passage_;
  ConstantVelocityTracker passage_track_;      // the track when the passage began
  double k_position_ = 0.0, k_heading_ = 0.0;  // integrity quantiles
  Pose2 verified_pose_;
  double verified_t_ = 0.0;
  // The exact solutions of the three cables left (root, then its chi2).
  int ThreeCableRoots(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                      CableFitter& fitter);
  std::array<RobustFit::Result, RobustFit::kMaxSolutions> roots_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_INTEGRITY_GUARD_H_
