// Protection level: a bound on the horizontal position error that holds at a
// configured integrity risk under the single-transducer-fault hypothesis, by
// solution separation (as in aviation ARAIM, Blanch et al., "Baseline
// advanced RAIM user algorithm", 2015), simplified and documented in
// docs/ESTIMATOR.md.
//
// Let x0 be the least-squares pose from the used set U (covariance P0) and x_i
// the pose without transducer i (covariance P_i). Linearised about x0 the
// separation is Delta_i = x_i - x0 = -P_i a_i e_i (a_i = J_i^T / sigma_i, e_i the
// whitened residual), with covariance P_i - P0 (rank one). For each i:
//   sigma_ss,i = sqrt(lambda_max((P_i - P0)_xy)),  T_i = K_fa sigma_ss,i,
//   K_fa = Q^-1(p_fa / (2 N))              (two-sided, rank-one separation),
//   sigma_i = sqrt(lambda_max((P_i)_xy)),     K_md = sqrt(-2 ln(p_ir / (N + 1))),
// since |e_xy|^2 <= lambda_max * e_xy^T P_xy^-1 e_xy ~ chi2_2 whose tail is
// exp(-k^2 / 2). The separation test flags hypothesis i when |Delta_i,xy| > T_i
// or its heading part exceeds K_fa sigma_ss,i,h (the heading bound needs it);
// when no test flags,
//   HPL = max(K_md sigma_0, max_i (T_i + K_md sigma_i)).
// The integrity risk is split evenly over the N + 1 hypotheses with the prior
// probability of a fault taken as 1 (conservative). A transducer whose removal
// leaves the pose unobservable (redundancy number ~ 0) makes HPL infinite: its
// fault cannot be detected. With no redundancy (|U| = 3) HPL is infinite unless
// the caller says the faulty transducer was already excluded (single-fault
// hypothesis: the rest are fault-free), when HPL = K_md sigma_0.
#ifndef WIREPOSE_ESTIMATOR_PROTECTION_LEVEL_H_
#define WIREPOSE_ESTIMATOR_PROTECTION_LEVEL_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace wirepose {

struct ProtectionLevelResult {
  double hpl = 0.0;  // layout units; +inf when no protection
  // The same bound on the heading error (radians), one-dimensional:
  //   HDG_PL = max(K1 sigma_0,h, max_i (K_fa sigma_ss,i,h + K1 sigma_i,h)),
  // sigma_ss,i,h^2 = (P_i - P0)_hh, sigma_i,h^2 = (P_i)_hh, K1 = Q^-1(p_ir / (2 (N + 1))).
  double heading_pl_rad = 0.0;
  bool separation_alarm = false;  // some |Delta_i| exceeded its threshold T_i
  int worst = -1;                 // the transducer with the largest |Delta_i| / T_i
  double worst_ratio = 0.0;       // that ratio
};

class ProtectionLevel {
 public:
  // `max_transducers`: largest N (thresholds are tabulated up to it).
  ProtectionLevel(double false_alarm_probability, double integrity_risk, int max_transducers);

  // A_rows: whitened Jacobian rows (J_i / sigma_i, n x 3); used: the set U;
  // P0 = (sum_U a_i a_i^T)^-1; e: whitened residuals (reading - predicted) /
  // sigma at x0. `fault_already_excluded` as explained above.
  // `hypotheses` > 0: the integrity risk is split over that many hypotheses
  // (e.g. N + 1 + the dual-fault pairs) instead of N + 1.
  ProtectionLevelResult Compute(const Eigen::MatrixXd& A_rows, const std::vector<uint8_t>& used,
                                const Eigen::Matrix3d& P0, const Eigen::VectorXd& e,
                                bool fault_already_excluded, int hypotheses = 0) const;

  // Two faults at once (a roof fall on two cables). For every pair F of the
  // monitored cables C (every cable with a reading that passed its checks,
  // the excluded ones included: ARAIM keeps monitoring subsets after an
  // exclusion), the fit without F linearised about x0 (the reported fit),
  //   x_F - x0 = I_F^-1 sum_{k in C \ F} a_k e_k,  I_F = sum_{k in C \ F} a_k a_k^T,
  // is unbiased under "F is faulty", and so is the bound
  //   HPL_F = |(x_F - x0)_xy| + K_md sigma_F,  HDG_F = |(x_F - x0)_h| + K1 sigma_F,h
  // on the reported pose's error (no detection test needed). A pair whose
  // rest has redundancy and fails its own chi-square test at the false-alarm
  // probability is rejected (under "F is faulty" the rest is fault-free).
  // Needs |C| >= 5 (the rest must fix the pose). `hypotheses` as above.
  // Returns the largest HPL_F and HDG_F over the pairs whose rest fixes the
  // pose; the others (the layout cannot bound them) are counted.
  struct DualFaultBound {
    double hpl = 0.0;
    double heading_pl_rad = 0.0;
    int pairs = 0;
    int unbounded_pairs = 0;  // pairs whose rest leaves the pose undetermined
    int ruled_out = 0;        // pairs the rest's chi-square or the prediction rules out
  };
  // The tracker's prediction, for ruling out the pair hypotheses it
  // contradicts: under "F is faulty" the rest's pose x_F is the truth, which
  // the prediction x_p bounds up to its covariance and up to what a fault on
  // F the tests missed could have fed into the track: a shift U c (U = P'
  // [a_j a_k], P' the covariance of the fit with j and k in) for any bias c
  // whose parity c^T G c (G the parity projector restricted to j, k) stays
  // within detection^2, unbounded along a combination the parity cannot see
  // (two faults that conspire). A pair with
  //   min over such c of |x_F - x_p - U c|^2 in (P_F + P_p)^-1 > threshold
  // is ruled out.
  struct PredictionCheck {
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // x_p - x0 (heading wrapped)
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    double detection = 0.0;  // sqrt(chi-square threshold of the used set) + k
    double threshold = 0.0;  // chi-square (3 dof) at the wrong-rejection probability
  };
  // `used`: the cables of x0 (P0 their covariance); `prediction` may be null.
  DualFaultBound ComputeDualFault(const Eigen::MatrixXd& A_rows, const Eigen::VectorXd& e,
                                  const std::vector<uint8_t>& candidates,
                                  const std::vector<uint8_t>& used, const Eigen::Matrix3d& P0,
                                  int hypotheses, const PredictionCheck* prediction) const;

  double k_fa(int n) const { return k_fa_[n]; }
  double k_md(int n) const { return k_md_[n]; }
  // The heading's one-dimensional multiplier K1 = Q^-1(p_ir / (2 (N + 1))).
  double k_md1(int n) const { return k_md1_[n]; }

 private:
  double KMd(int n, int hypotheses) const;
  double KMd1(int n, int hypotheses) const;

  std::vector<double> k_fa_, k_md_, k_md1_;  // indexed by N = |U|
  std::vector<double> k_md_h_, k_md1_h_;     // indexed by the number of hypotheses
  std::vector<double> chi2_;                 // chi-square quantile at p_fa by dof
};

// sqrt of the largest eigenvalue of the xy block of a 3x3 covariance.
double MaxPositionSigma(const Eigen::Matrix3d& P);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_PROTECTION_LEVEL_H_
