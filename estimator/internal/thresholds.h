// Thresholds: every test's decision limit, computed once per estimator from
// its options (never per sample).
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_THRESHOLDS_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_THRESHOLDS_H_

#include <limits>
#include <vector>

#include "estimator/pose_estimator.h"

namespace wirepose {
namespace internal {

class Thresholds {
 public:
  // n: the layout's number of transducers.
  Thresholds(const PoseEstimatorOptions& options, int n);

  // Chi-square quantile at the false-alarm probability for `dof` (NaN
  // outside 1 .. n + 3): the snapshot and prior tests.
  double Chi2(int dof) const {
    return dof >= 1 && dof < static_cast<int>(chi2_.size())
               ? chi2_[dof]
               : std::numeric_limits<double>::quiet_NaN();
  }
  // The same up to the windowed test's largest summed dof; NaN beyond.
  double WindowChi2(int dof) const {
    return dof >= 1 && dof < static_cast<int>(window_chi2_.size())
               ? window_chi2_[dof]
               : std::numeric_limits<double>::quiet_NaN();
  }
  int max_window_dof() const { return static_cast<int>(window_chi2_.size()) - 1; }
  // A fit of `dof` redundancy fails its chi-square test.
  bool Inconsistent(double chi2, int dof) const { return dof >= 1 && !(chi2 <= Chi2(dof)); }

  double w = 0.0;              // two-sided normal quantile for one standardised residual
  double innovation = 0.0;     // per-cable innovation, two-sided, Bonferroni over n cables
  double ewma = 0.0;           // the persistent-bias test's limit (white_error_fraction)
  double integrity = 0.0;      // two-sided normal quantile at the integrity risk
  double cos_min_angle = 1.0;  // cos(min_signature_angle_deg)
  // Sound exclusion with the prediction: a cable's hypothesis stays plausible
  // while its disagreement with the prediction is below this chi-square (3
  // dof) quantile at false_exclusion_probability.
  double sound_exclusion = 0.0;

 private:
  std::vector<double> chi2_, window_chi2_;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_THRESHOLDS_H_
