// Attitude hypothesis: whether a seam attitude the planar model does not
// carry explains an inconsistency better than the cable the exclusion named
// (docs/ESTIMATOR.md, "Seam").
//
// The planar path (no inclinometer) fits x, y and heading to a machine taken
// as level. On a layout that sees the attitude (attachments or anchors at
// different heights, >= 5 cables) a tilted machine leaves residuals the
// exclusion can pin on one cable, and the rest then fits a level machine at
// a wrong pose (docs/SEAM.md, the planar rows: on the five-cable layout's
// 5 deg gradient every row `excluded`, 0.47 ft off under a 0.13 ft sigma).
// Before an isolation is accepted the snapshot is tested against the
// hypothesis "the machine is tilted": with whitened rows A (pose) and B
// (d readings / d (z, roll, pitch) at the level pose) of the cables used and
// residuals e, the part of B the pose cannot absorb, B' = B - A P A^T B,
// fits e by least squares in the seam's units (z over the floor height's
// sigma at the machine, AnchorFootHeightVariance; roll and pitch over
// 2.5 deg, IC 9254's 5 deg as a 2-sigma bound), on the directions the cables
// see at least as well as that prior (eigenvalues of the scaled B'^T B'
// >= 1: five cables see one, a mix of z and pitch; a direction hardly seen
// would explain anything with a huge tilt). The hypothesis is plausible when
// it sees a direction, the chi-square left, e^T e - the explained part, is
// within the consistency threshold on m - 3 - seen dof, and the fitted
// attitude is within 4 of its prior sigmas (roll and pitch within 10 deg,
// twice IC 9254's typical 5 deg seam), and it is not a step: a seam tilts the
// machine slowly, so an attitude departing from the one tracked over the
// samples before (Track) by more than the seam's rates and the fits' noise
// allow is a cable's fault. Then the isolation is not trusted:
// the sample is an alarm naming the tilt. And on a consistent sample the
// explained part is the generalised likelihood-ratio statistic of "tilted"
// against "level" (chi-square on the directions B' sees, under a level
// machine): beyond its threshold at the false-alarm probability the tilt is
// detected, an alarm too (a level fit that passes its own chi-square can
// still be many sigma off). The price, on a level floor: a small fault a
// seam tilt explains as well is an alarm, not an isolation (docs/
// FAULT_CAMPAIGN.md); an inclinometer (the attitude modelled) removes both.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_ATTITUDE_HYPOTHESIS_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_ATTITUDE_HYPOTHESIS_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace internal {

struct AttitudeExplanation {
  bool plausible = false;
  double z = 0.0, roll_rad = 0.0, pitch_rad = 0.0;  // the fitted attitude
  double chi2_before = 0.0, chi2_after = 0.0;
  int dof = 0;            // of chi2_after
  int seen = 0;           // directions of the attitude B' sees (0-3)
  bool detected = false;  // explained part beyond chi2_seen's threshold
  // The fitted attitude changed since the tracked one faster than a seam can
  // (a step, not a seam: the hypothesis is then not plausible).
  bool sudden = false;
  Eigen::Vector3d variance = Eigen::Vector3d::Zero();  // the fitted attitude's, per component
};

class AttitudeHypothesis {
 public:
  // `layout` (the working layout, untilted) must outlive the stage;
  // options.floor_height_sigma_m gives the height's prior.
  // `max_speed`: the machine's speed limit (layout units / s).
  AttitudeHypothesis(const Layout& layout, const PoseEstimatorOptions& options, double max_speed);

  // The test above on `fit` (a planar least-squares fit of the `used`
  // cables, its lin valid). Needs >= 5 cables used; fewer: not plausible.
  // `t`: the sample's time (s), for the tracked attitude's age.
  AttitudeExplanation Test(const CableFit& fit, const std::vector<uint8_t>& used,
                           const Thresholds& thresholds, double t);
  // A seam's attitude changes slowly: the attitude fitted on a sample that
  // was not an isolation is tracked, and a later fit that departs from it
  // by more than the seam's rates (the height at max_speed tan 5 deg, the
  // angles at options.full_pose_attitude_rate_deg_per_s) and both fits'
  // noise allow, on the directions seen (chi-square on them at the false-
  // alarm probability), is a step: a cable's fault, not a tilt.
  void Track(const AttitudeExplanation& x, double t);
  void Reset() { has_track_ = false; }

 private:
  const Layout& layout_;
  Eigen::VectorXd readings_;
  Eigen::MatrixXd J_;
  double floor_var_;      // layout units^2 (options.floor_height_sigma_m)
  Eigen::Vector3d rate_;  // the seam's (z, roll, pitch) rates per second
  bool has_track_ = false;
  double track_t_ = 0.0;
  Eigen::Vector3d track_ = Eigen::Vector3d::Zero();      // (z, roll, pitch)
  Eigen::Vector3d track_var_ = Eigen::Vector3d::Zero();  // its fit's variance per component
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_ATTITUDE_HYPOTHESIS_H_
