#include "estimator/internal/thresholds.h"

#include <cmath>

#include "estimator/pose2.h"
#include "estimator/statistics.h"

namespace wirepose {
namespace internal {

Thresholds::Thresholds(const PoseEstimatorOptions& o, int n) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  const double p_fa = o.false_alarm_probability;
  chi2_.assign(n + 4, kNaN);
  for (int dof = 1; dof < n + 4; ++dof) chi2_[dof] = ChiSquareUpperQuantile(p_fa, dof);
  window_chi2_.assign(o.consistency_window_samples * (n + 3) + 1, kNaN);
  for (size_t dof = 1; dof < window_chi2_.size(); ++dof)
    window_chi2_[dof] = ChiSquareUpperQuantile(p_fa, static_cast<int>(dof));
  w = NormalUpperQuantile(p_fa / 2.0);
  integrity = NormalUpperQuantile(o.integrity_risk / 2.0);
  innovation = NormalUpperQuantile(p_fa / (2.0 * n));
  cos_min_angle = std::cos(DegToRad(o.min_signature_angle_deg));
  sound_exclusion = ChiSquareUpperQuantile(o.false_exclusion_probability, 3);
  // Stationary sigma of an EWMA of a unit-variance error whose fraction f is
  // white and the rest static: sqrt((1 - f) + f lambda / (2 - lambda)).
  const double l = o.bias_ewma_lambda;
  const double f = o.white_error_fraction;
  ewma = NormalUpperQuantile(p_fa / (2.0 * n)) * std::sqrt((1.0 - f) + f * l / (2.0 - l));
}

}  // namespace internal
}  // namespace wirepose
