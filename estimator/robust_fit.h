// RobustFit: the per-sample cable fit of a planar pose to draw-wire readings.
//
// For every transducer i in the selected set the whitened residual is
//   e_i(pose) = (predicted_reading_i(pose) - reading_i) / sigma_i,
// predicted_reading_i = (|anchor_i - attachment_i(pose)| - zero_length_i) /
// scale_i (cable_model.h, FORMATS.md), and the fit minimises
//   sum_i rho(e_i^2) [+ |L^T (pose - prior)|^2 for an optional Gaussian prior],
// with rho the identity (least squares), a Huber or a Cauchy loss whose scale
// is in sigmas. Least squares is ceres::TinySolver (Levenberg-Marquardt, its
// residual vector sized once: one row per layout cable plus three prior rows,
// unused rows zero), no heap allocation. A robust loss is minimised by a
// small Levenberg-Marquardt of our own on the robust cost itself, with the
// Gauss-Newton curvature of ceres' (Triggs) loss correction clamped at zero:
// TinySolver judges steps by the squared norm of its residuals, which with a
// loss folded into the residuals is not the robust cost (it stalled), and
// iteratively reweighted least squares converges only linearly in weak
// geometry. A test checks the minimiser and cost against a ceres::Problem with
// the same loss. The analytic Jacobian is that of cable_model.h, evaluated
// with the heading's sine and cosine and each attachment's local position
// computed once per pose (not once per cable: 24 cables share 3 attachments on
// the UWB layout), in CableDistance's operand order, so the values are
// bit-identical to it. The robust solver stops when a rejected step's predicted
// decrease is below the round-off of the cost (further, ever smaller steps
// cannot be judged). Least squares hands over to Newton steps with the full
// Hessian (the residuals' curvature included) once close, judged by the
// gradient: its minimum is found to round-off, whatever the start (a 1-ulp
// change of the start moves the UWB run's poses by ~1e-13 m). Nothing is
// allocated per solve: leave-one-out fits reuse the buffers sized once.
//
// Not thread-safe, not even the const methods (PredictReading, Chi2): they
// share the per-pose cache. Use one RobustFit per thread.
//
// SolveGlobal needs no initial value: it scans the heading, solves the
// position for each heading by linear trilateration, refines the local minima
// and, when two solutions fit equally well (the mirror image in a line of
// collinear anchors), keeps the one on the machine side.
//
//   RobustFit fit(layout);
//   RobustFit::Result r = fit.Solve(readings, used, initial_pose, options);
#ifndef WIREPOSE_ESTIMATOR_ROBUST_FIT_H_
#define WIREPOSE_ESTIMATOR_ROBUST_FIT_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

// Robust loss of the cable fit; its scale is in sigmas.
enum class RobustLoss { kNone, kHuber, kCauchy };
// "none", "huber", "cauchy".
const char* RobustLossName(RobustLoss loss);
// Inverse of RobustLossName; false for any other name.
bool ParseRobustLoss(const std::string& name, RobustLoss* loss);

namespace internal {
class RobustFitSolver;
}
}  // namespace wirepose
namespace ceres {
class LossFunction;
}
namespace wirepose {

class RobustFit {
 public:
  struct Options {
    RobustLoss loss = RobustLoss::kNone;  // loss on each whitened residual
    double loss_scale_sigmas = 3.0;       // loss scale a (residuals are in sigmas)
    int max_iterations = 20;              // Levenberg-Marquardt iterations per solve
    // Robust losses: stop when a step is below tol (1 + |pose|).
    double reweighting_tolerance = 1e-13;
  };

  // A Gaussian prior on the pose: adds |sqrt_information * (pose - pose_prior)|^2
  // (heading difference wrapped), sqrt_information^T sqrt_information = P^-1.
  struct Prior {
    Pose2 pose;
    Eigen::Matrix3d sqrt_information = Eigen::Matrix3d::Identity();
  };

  struct Result {
    bool ok = false;    // converged to a finite pose
    Pose2 pose;         // heading wrapped to [-pi, pi)
    double chi2 = 0.0;  // sum of squared whitened residuals (no loss) + prior term
    double cost = 0.0;  // 0.5 * sum rho(e_i^2) + prior term / 2 (the objective)
    int iterations = 0;
  };

  // Caches the layout's geometry (a copy: the layout may go away).
  explicit RobustFit(const Layout& layout);
  ~RobustFit();
  RobustFit(const RobustFit&) = delete;
  RobustFit& operator=(const RobustFit&) = delete;

  int num_transducers() const { return n_; }

  // Takes the attachments' (machine-frame) coordinates again from `layout`,
  // which must have the same transducers, anchors and pairing as the one the
  // fit was built from: e.g. the attachments tilted by a measured attitude
  // (pose3.h). Allocates nothing.
  void SetAttachments(const Layout& layout);

  // `readings`: one per layout transducer (layout units); `used[i]` != 0
  // selects transducer i (its reading must be finite). Local fit from
  // `initial`.
  Result Solve(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
               const Pose2& initial, const Options& options, const Prior* prior = nullptr);

  // Global fit without an initial value. `machine_side_local` is the local
  // direction from the anchors into the machine's side (SCENARIO.md: +x): it
  // breaks ties between mirror solutions. Least squares unless options say
  // otherwise.
  Result SolveGlobal(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                     const Options& options,
                     const Eigen::Vector2d& machine_side_local = Eigen::Vector2d::UnitX());

  // Every distinct local solution the heading scan reaches (at most
  // kMaxSolutions, best cost first): with three cables, the branches.
  static constexpr int kMaxSolutions = 6;
  int SolveGlobalAll(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                     const Options& options, std::array<Result, kMaxSolutions>* solutions);

  // Predicted reading of transducer i at `pose` and (optionally) its Jacobian
  // d reading / d (x, y, heading_rad).
  double PredictReading(int i, const Pose2& pose, Eigen::RowVector3d* J = nullptr) const;

  // Sum over `used` of ((reading - predicted) / sigma)^2 at `pose`.
  double Chi2(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
              const Pose2& pose) const;

 private:
  Result Scan(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
              const Options& options, const Eigen::Vector2d& machine_side_local,
              std::array<Result, kMaxSolutions>* all_out, int* num_out);
  int LeastSquaresLevenbergMarquardt(const Eigen::VectorXd& readings,
                                     const std::vector<uint8_t>& used, const Prior* prior,
                                     const Options& options, Eigen::Vector3d* x) const;
  int RobustLevenbergMarquardt(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                               const ceres::LossFunction* loss, const Prior* prior,
                               const Options& options, Eigen::Vector3d* x) const;

  int n_ = 0;
  std::vector<Eigen::Vector3d> anchor_local_;
  std::vector<Eigen::Vector3d> attachment_machine_;
  std::vector<double> sigma_, zero_length_, scale_;
  std::unique_ptr<internal::RobustFitSolver> solver_;
};

// The robust loss rho(s) of `loss` with scale a, as ceres::LossFunction
// evaluates it: out = {rho(s), rho'(s), rho''(s)} for s = e^2.
void EvaluateRobustLoss(RobustLoss loss, double scale, double s, double out[3]);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_ROBUST_FIT_H_
