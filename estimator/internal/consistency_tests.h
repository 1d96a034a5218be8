// Consistency tests stage: do this sample's readings agree with each other,
// with the track, and with their own recent past?
//
// At the false-alarm probability of the options (docs/ESTIMATOR.md, step 4):
// - snapshot: chi-square of the weighted residuals (dof = m - 3) and the
//   solution-separation test of protection_level.h;
// - against the prediction (once the track has warmed up; its covariance
//   includes the sampling jitter): the innovation NIS (3 dof); snapshot
//   chi-square + NIS (dof + 3); that sum over the last
//   consistency_window_samples consistent samples; and every cable's reading
//   against its predicted reading (variance sigma^2 + J P_pred J^T,
//   Bonferroni over the cables);
// - persistent bias: an EWMA of each cable's standardised residual (Baarda's
//   w) against a limit that allows for static errors (white_error_fraction).
// State kept between samples: the window of consistent statistics and the
// EWMAs; nothing else.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_CONSISTENCY_TESTS_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_CONSISTENCY_TESTS_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "estimator/internal/cable_fit.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/protection_level.h"
#include "estimator/robust_fit.h"

namespace wirepose {
namespace internal {

// The tracker's prediction at the readings' sampling time t_m.
struct Prediction {
  bool have = false;   // a track exists at t_m
  bool prior = false;  // and has warmed up: it may judge the snapshot
  double t_m = 0.0;
  Pose2 pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // includes jitter
  Eigen::Matrix3d jitter = Eigen::Matrix3d::Zero();      // v v^T jitter^2
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();    // the track's (x, y, heading) rates
};

// The cables whose reading failed the per-cable innovation test (against
// its reading predicted at the prediction, over sqrt(sigma^2 + J P_pred J^T
// (+ sigma^2 S_ii for a calibrated layout))): `failed` 1 for those
// (candidates only), `failures` how many.
struct Innovations {
  std::vector<uint8_t> failed;
  int failures = 0;
};

// The pose innovation (x, y, heading wrapped) of `pose` against `predicted`,
// and its NIS in the metric S^-1.
Eigen::Vector3d PoseInnovation(const Pose2& pose, const Pose2& predicted);
double Nis(const Eigen::Vector3d& nu, const Eigen::Matrix3d& S);

struct ConsistencyResult {
  bool snapshot_inconsistent = false;  // chi-square or separation test failed
  ProtectionLevelResult separation;    // the snapshot's solution separation
  bool prior_disagrees = false;        // a test against the prediction failed
  // ... of which those of the pose (NIS, snapshot chi-square + NIS, the
  // window); and the cables' own (null without a prior; owned by
  // ConsistencyTests, valid until its next Test).
  bool prior_pose_disagrees = false;
  const Innovations* innovations = nullptr;
  // What the snapshot's tests allowed for a calibrated layout's error (Test's
  // arguments): the chi-square's divisor and S_ii per cable (null: none).
  double chi2_scale = 1.0;
  const Eigen::VectorXd* calibration_variance = nullptr;
  int bias_suspect = -1;               // the cable whose EWMA is beyond its limit, or -1
  double bias_mean_w = 0.0;            // that cable's EWMA (mean standardised residual)
  bool bias_ambiguous = false;         // several cables' EWMAs alike: not isolable
  bool detected = false;               // any of the above
};

class ConsistencyTests {
 public:
  ConsistencyTests(const Layout& layout, const PoseEstimatorOptions& options,
                   const Thresholds& thresholds, const ProtectionLevel& protection);

  // Tests the snapshot fit `snapshot` of the m `candidates` and updates the
  // EWMAs. `solver` predicts readings at the predicted pose. A calibrated
  // layout's error adds S to the whitened residuals' covariance
  // (CalibrationUncertainty::ResidualVarianceMax): the snapshot's chi-square
  // enters every test divided by `chi2_scale` = 1 + lambda_max(S), and the
  // solution-separation test sees each cable's residual e_i scaled by
  // sqrt(r_i / (r_i + S_ii)) (`calibration_variance`: S_ii per transducer;
  // null, or scale 1, for any other layout). A separation is proportional to
  // its cable's residual, so that allowance is exact per hypothesis.
  ConsistencyResult Test(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates,
                         int m, const CableFit& snapshot, const Prediction& prediction,
                         RobustFit& solver, double chi2_scale = 1.0,
                         const Eigen::VectorXd* calibration_variance = nullptr);

  // End of a sample: a consistent sample nobody was isolated in joins the
  // window (push), any other sample empties it.
  void Finish(bool push);
  // An isolation changes the cable set: the EWMAs start again.
  void ResetBias();
  void Reset();
  double ewma(int i) const { return ewma_[i]; }

 private:
  void ClearWindow();
  void PushWindow();

  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  const Thresholds& thresholds_;
  const ProtectionLevel& protection_;
  int n_ = 0;
  std::vector<double> ewma_;
  Eigen::VectorXd scaled_e_;  // the snapshot's residuals with the calibration's allowance
  Innovations innovations_;
  // This sample's chi2 + NIS and dof, and the last (window - 1) consistent
  // samples' in a ring.
  double window_stat_ = 0.0;
  int window_dof_ = 0;
  std::vector<double> ring_stat_;
  std::vector<int> ring_dof_;
  int ring_next_ = 0, window_count_ = 0;
  double window_sum_ = 0.0;
  int window_sum_dof_ = 0;
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_CONSISTENCY_TESTS_H_
