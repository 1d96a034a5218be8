#include "estimator/reading_checks.h"

#include <cmath>

namespace wirepose {

const char* ReadingCheckReason(ReadingCheck check) {
  switch (check) {
    case ReadingCheck::kPass:
      return "";
    case ReadingCheck::kMissing:
      return "missing";
    case ReadingCheck::kUnderRange:
      return "under_range";
    case ReadingCheck::kOverRange:
      return "over_range";
    case ReadingCheck::kRate:
      return "rate";
  }
  return "";
}

ReadingChecker::ReadingChecker(const Layout& layout, const ReadingCheckLimits& limits)
    : limits_(limits) {
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    range_.push_back(t.range);
    sigma_.push_back(t.sigma);
    const double b_xy = layout.AttachmentOf(i).head<2>().norm();
    const double scale = std::abs(t.scale) > 0 ? std::abs(t.scale) : 1.0;
    const double point_speed = limits.max_speed + limits.max_yaw_rate_rad_per_s * b_xy;
    max_rate_.push_back(point_speed / scale);
    bias_amplitude_.push_back(layout.attachments[t.attachment].bearing_bias.norm());
    point_speed_.push_back(point_speed);
    dz_.push_back(layout.AttachmentOf(i)[2] - layout.AnchorOf(i)[2]);
    zero_length_.push_back(t.zero_length);
    scale_.push_back(scale);
  }
}

ReadingCheck ReadingChecker::Check(int i, double reading, double last_reading, double dt) const {
  if (!std::isfinite(reading)) return ReadingCheck::kMissing;
  const double tol = limits_.range_tolerance_sigmas * sigma_[i];
  if (reading < -tol) return ReadingCheck::kUnderRange;
  if (reading > range_[i] + tol) return ReadingCheck::kOverRange;
  if (limits_.check_rate && dt > 0 && std::isfinite(last_reading)) {
    // Two readings each with noise sigma: their difference has sigma sqrt 2.
    double rate = max_rate_[i];
    if (bias_amplitude_[i] > 0) {
      const double d = std::max(0.0, zero_length_[i] + scale_[i] * std::min(reading, last_reading));
      const double rho = std::sqrt(std::max(0.0, d * d - dz_[i] * dz_[i]));
      if (!(rho > 0)) return ReadingCheck::kPass;  // over the anchor: any bearing rate
      rate += 2.0 * bias_amplitude_[i] * (limits_.max_yaw_rate_rad_per_s + point_speed_[i] / rho) /
              scale_[i];
    }
    const double bound = limits_.rate_margin * rate * dt +
                         limits_.rate_tolerance_sigmas * std::sqrt(2.0) * sigma_[i];
    if (std::abs(reading - last_reading) > bound) return ReadingCheck::kRate;
  }
  return ReadingCheck::kPass;
}

}  // namespace wirepose
