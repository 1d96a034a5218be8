// Cable fit stage: least-squares fits of a set of cables, each carrying the
// linearisation at its own solution, and the snapshot fit of a sample.
//
// A CableFit is the weighted least-squares pose of a set U of cables with
//   P = (sum_U a_i a_i^T [+ prior information])^-1,  a_i = J_i^T / sigma_i,
// and its Linearization: the whitened Jacobian rows a_i^T, residuals
// e_i = (reading_i - predicted_i) / sigma_i and predicted readings of EVERY
// layout cable at that pose (rows outside U too: their predictive residuals
// test them). The tests read the linearisation of the fit they judge, never
// a shared one.
//
// The snapshot fit of a sample: a robust fit (options.loss) from the best
// start (the tracker's prediction; else the IC 9254 closed form on the 2 x 2
// topology; else the heading scan), then the least-squares refit of the
// candidate set from it ("robust solve, flag, refit": the tests and the
// covariance come from the least-squares fit). From a prediction, a fit that
// fails or is inconsistent is compared with a global one (heading scan), so a
// bad start cannot trap it in a local minimum.
//
// Nothing is allocated per sample: CableFit buffers are sized once and fits
// write into them.
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_CABLE_FIT_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_CABLE_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "estimator/closed_form.h"
#include "estimator/internal/thresholds.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "estimator/pose_estimator.h"
#include "estimator/robust_fit.h"

namespace wirepose {
namespace internal {

// The cable model linearised at one pose, for every layout cable.
struct Linearization {
  Eigen::MatrixXd A;          // n x 3: row i = J_i / sigma_i (d reading / d pose)
  Eigen::VectorXd e;          // (reading_i - predicted_i) / sigma_i; NaN without a reading
  Eigen::VectorXd predicted;  // predicted reading of each cable (layout units)

  void Resize(int n);
};

// Cable i's standardised residual in a fit of covariance P that used it
// (Baarda's w: e_i / sqrt(1 - a_i^T P a_i)); NaN where its redundancy number
// is ~0.
double StandardisedResidual(const Linearization& lin, const Eigen::Matrix3d& P, int i);
// Cable i's predictive residual against a fit that left it out:
// e_i / sqrt(1 + a_i^T P a_i + extra_variance) (extra_variance: whitened,
// e.g. a calibrated layout's S_ii).
double PredictiveResidual(const Linearization& lin, const Eigen::Matrix3d& P, int i,
                          double extra_variance = 0.0);

struct CableFit {
  bool ok = false;          // converged, finite, full rank
  bool degenerate = false;  // converged but the information is singular
  Pose2 pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double chi2 = std::numeric_limits<double>::quiet_NaN();  // weighted SSR (+ prior term)
  int m = 0;                                               // cables in the fit
  Linearization lin;  // at `pose`; valid when the solver converged (ok or degenerate)

  void Resize(int n) { lin.Resize(n); }
};

// Inverse of a symmetric positive 3x3 information matrix; false when it is
// singular to working precision (degenerate geometry).
bool InvertInformation(const Eigen::Matrix3d& info, Eigen::Matrix3d* cov);

class CableFitter {
 public:
  // `layout` and `options` must outlive the fitter (the estimator owns both).
  CableFitter(const Layout& layout, const PoseEstimatorOptions& options);

  int num_transducers() const { return n_; }
  RobustFit& solver() { return *solver_; }
  // The IC 9254 2 x 2 topology, when the layout has it (and use_closed_form).
  bool has_topology() const { return has_topology_; }
  const ClosedFormTopology& topology() const { return topology_; }

  // Least-squares fit of the cables with used[i] != 0 from `start`, with an
  // optional Gaussian prior on the pose; writes *out (its buffers reused).
  // `start` is a copy: it may be out->pose.
  void FitSet(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used, Pose2 start,
              const RobustFit::Prior* prior, CableFit* out);
  // The linearisation of every cable at `pose`.
  void Linearize(const Eigen::VectorXd& readings, const Pose2& pose, Linearization* out);

  // The snapshot fit of `candidates` (m of them). `prediction` (may be null)
  // is the tracker's pose at the sampling time. Writes the least-squares fit
  // into *fit and the robust solution it started from into *robust_pose;
  // false (with *fit not ok) when no start was found (the heading scan failed).
  struct SnapshotResult {
    bool started = false;  // a start was found
    bool global = false;   // the start came from the heading scan
  };
  SnapshotResult FitSnapshot(const Eigen::VectorXd& readings,
                             const std::vector<uint8_t>& candidates, int m, const Pose2* prediction,
                             const Thresholds& thresholds, CableFit* fit, Pose2* robust_pose);

 private:
  bool Start(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates,
             const Pose2* prediction, Pose2* start, bool* global);

  const Layout& layout_;
  const PoseEstimatorOptions& options_;
  int n_ = 0;
  std::unique_ptr<RobustFit> solver_;
  bool has_topology_ = false;
  ClosedFormTopology topology_;
  CableFit global_fit_;  // scratch for the global comparison
};

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_CABLE_FIT_H_
