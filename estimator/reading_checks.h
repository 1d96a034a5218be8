// Reading checks: IC 9254's cross-checks made per transducer, before any fit.
//
// A reading is missing (NaN / inf), under range (< -tol), over range
// (> range + tol), or changes faster than the machine can move it. A point b
// on the machine moves at most |v| + |omega| |b_xy| (v the origin's velocity,
// omega the yaw rate), and a cable's length changes no faster than its end
// moves, so
//   |d reading / dt| <= (v_max + omega_max |b_xy|) / scale,
// times a margin, plus the noise of two readings (sqrt 2 sigma each). An
// attachment's bearing bias (layout.h) of amplitude A adds up to
// 2 A |d psi / dt| <= 2 A (omega_max + (v_max + omega_max |b_xy|) / rho),
// rho the cable's horizontal length at the shorter of the two readings.
//
//   ReadingChecker checker(layout, limits);
//   ReadingCheck c = checker.Check(i, reading, last_accepted_reading, dt);
#ifndef WIREPOSE_ESTIMATOR_READING_CHECKS_H_
#define WIREPOSE_ESTIMATOR_READING_CHECKS_H_

#include <vector>

#include "estimator/layout.h"

namespace wirepose {

// Why a reading was refused before the fit (kPass when it was not).
enum class ReadingCheck { kPass, kMissing, kUnderRange, kOverRange, kRate };
// "", "missing", "under_range", "over_range", "rate".
const char* ReadingCheckReason(ReadingCheck check);

struct ReadingCheckLimits {
  double range_tolerance_sigmas = 5.0;  // out of range beyond this many sigmas
  double max_speed = 0.54;              // layout units / s
  double max_yaw_rate_rad_per_s = 3.23 * 3.14159265358979323846 / 180.0;
  double rate_margin = 1.2;  // multiplies the speed bound
  double rate_tolerance_sigmas = 5.0;
  bool check_rate = true;
};

// Per-transducer reading checks with the layout's ranges and geometry.
class ReadingChecker {
 public:
  ReadingChecker(const Layout& layout, const ReadingCheckLimits& limits);
  // Checks reading i; `last_reading` / `dt` (s) refer to the last reading of i
  // that was accepted (dt <= 0 or a NaN last_reading skips the rate check).
  ReadingCheck Check(int i, double reading, double last_reading, double dt) const;
  // The bound on |d reading / dt| of transducer i (layout units / s), without
  // a bearing bias's share (which depends on the distance).
  double MaxRate(int i) const { return max_rate_[i]; }

 private:
  ReadingCheckLimits limits_;
  std::vector<double> range_, sigma_, max_rate_;
  // The bearing bias's share: its amplitude, the attachment's fastest speed
  // (v_max + omega_max |b_xy|), the cable's height difference, zero length
  // and scale.
  std::vector<double> bias_amplitude_, point_speed_, dz_, zero_length_, scale_;
};

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_READING_CHECKS_H_
