// Fault detection: the statistics and per-transducer checks the estimator
// uses to decide which readings deserve trust.
//
// - Reading checks (IC 9254's cross-checks made per transducer): a reading is
//   missing (NaN / inf), under range (< -tol), over range (> range + tol), or
//   changes faster than the machine can move it. A point b on the machine
//   moves at most |v| + |omega| |b_xy| (v the origin's velocity, omega the yaw
//   rate), and a cable's length changes no faster than its end moves, so
//     |d reading / dt| <= (v_max + omega_max |b_xy|) / scale.
// - Chi-square quantiles for the global test on weighted residuals (threshold
//   by redundancy m - 3) and Gaussian quantiles for the protection level.
// - Fault signatures: with whitened Jacobian A (rows J_i / sigma_i), a bias on
//   reading i moves the residual vector along M e_i, M = I - A (A^T A)^-1 A^T
//   (the parity-space projector). Two transducers whose signatures are nearly
//   parallel (|cos| = |M_ij| / sqrt(M_ii M_jj) near 1) cannot be told apart by
//   a snapshot: with 4 cables and 3 unknowns every signature is the same
//   single parity direction.
#ifndef WIREPOSE_ESTIMATOR_FAULT_DETECTION_H_
#define WIREPOSE_ESTIMATOR_FAULT_DETECTION_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "estimator/layout.h"

namespace wirepose {

// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes 6.2: series for
// x < a + 1, continued fraction otherwise).
double RegularizedGammaQ(double a, double x);
// P(chi2_dof > x).
double ChiSquareSurvival(double x, int dof);
// The x with P(chi2_dof > x) = p (bisection on ChiSquareSurvival, rel. 1e-12);
// dof >= 1, 0 < p < 1. E.g. dof 1, p 1e-3 -> 10.828.
double ChiSquareUpperQuantile(double p, int dof);
// The k with P(N(0,1) > k) = p.
double NormalUpperQuantile(double p);

// Why a reading was refused before the fit ("" when it passed).
enum class ReadingCheck { kPass, kMissing, kUnderRange, kOverRange, kRate };
// "", "missing", "under_range", "over_range", "rate".
const char* ReadingCheckReason(ReadingCheck check);

struct ReadingCheckLimits {
  double range_tolerance_sigmas = 5.0;
  double max_speed = 0.54;  // layout units / s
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
  // The bound on |d reading / dt| of transducer i (layout units / s).
  double MaxRate(int i) const { return max_rate_[i]; }

 private:
  ReadingCheckLimits limits_;
  std::vector<double> range_, sigma_, max_rate_;
};

// |cos| of the angle between the parity-space signatures of rows i and j of
// the whitened Jacobian `A_rows` (n x 3, only rows with used != 0 count),
// given P = (A^T A)^-1. 1 when either signature vanishes (not detectable).
double SignatureCosine(const Eigen::MatrixXd& A_rows, const std::vector<uint8_t>& used,
                       const Eigen::Matrix3d& P, int i, int j);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_FAULT_DETECTION_H_
