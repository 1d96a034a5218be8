// Attitude hypothesis: whether a seam attitude the planar model does not
// carry explains an inconsistency better than the cable the exclusion named
// (docs/ESTIMATOR.md, "Seam").
//
// The planar path (no inclinometer) fits x, y and heading to a machine taken
// as level. On a layout that sees the attitude (attachments or anchors at
// different heights, >= 7 cables) a tilted machine leaves residuals the
// exclusion can pin on one cable, and the rest then fits a level machine at
// a wrong pose (docs/SEAM.md, the ten-cable layout's planar rows: excluded
// rows beyond the HPL). Before an isolation is accepted the snapshot is
// tested against the hypothesis "the machine is tilted": with whitened rows
// A (pose) and B (d readings / d (z, roll, pitch) at the level pose) of the
// cables used and residuals e, the part of B the pose cannot absorb,
// B' = B - A P A^T B, fits e by least squares (directions B' does not see,
// eigenvalues of B'^T B' below 1e-9 of the largest, are left out); the
// hypothesis is plausible when the chi-square left, e^T e - the explained
// part, is within the consistency threshold on m - 6 dof and the fitted roll
// and pitch are within 10 deg (twice IC 9254's typical 5 deg seam). Then the
// isolation is not trusted: the sample is an alarm naming the tilt. And on a
// consistent sample the explained part is the generalised likelihood-ratio
// statistic of "tilted" against "level" (chi-square on the k directions B'
// sees, under a level machine): beyond its threshold at the false-alarm
// probability the tilt is detected, an alarm too (a level fit that passes
// its own chi-square can still be many sigma off).
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_ATTITUDE_HYPOTHESIS_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_ATTITUDE_HYPOTHESIS_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"

namespace wirepose {
namespace internal {

struct AttitudeExplanation {
  bool plausible = false;
  double z = 0.0, roll_rad = 0.0, pitch_rad = 0.0;  // the fitted attitude
  double chi2_before = 0.0, chi2_after = 0.0;
  int dof = 0;            // of chi2_after
  int seen = 0;           // directions of the attitude B' sees (0-3)
  bool detected = false;  // explained part beyond chi2_seen's threshold
};

class AttitudeHypothesis {
 public:
  // `layout` (the working layout, untilted) must outlive the stage.
  explicit AttitudeHypothesis(const Layout& layout);

  // The test above on `fit` (a planar least-squares fit of the `used`
  // cables, its lin valid). Needs >= 7 cables used; fewer: not plausible.
  AttitudeExplanation Test(const CableFit& fit, const std::vector<uint8_t>& used,
                           const Thresholds& thresholds);

 private:
  const Layout& layout_;
  Eigen::VectorXd readings_;
  Eigen::MatrixXd J_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_ATTITUDE_HYPOTHESIS_H_
