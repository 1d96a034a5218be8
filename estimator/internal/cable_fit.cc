#include "estimator/internal/cable_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace wirepose {
namespace internal {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void Linearization::Resize(int n) {
  A.setZero(n, 3);
  e.setZero(n);
  predicted.setZero(n);
}

double StandardisedResidual(const Linearization& lin, const Eigen::Matrix3d& P, int i) {
  const Eigen::Vector3d a = lin.A.row(i).transpose();
  const double redundancy = 1.0 - a.dot(P * a);
  return redundancy > 1e-9 ? lin.e[i] / std::sqrt(redundancy) : kNaN;
}

double PredictiveResidual(const Linearization& lin, const Eigen::Matrix3d& P, int i,
                          double extra_variance) {
  const Eigen::Vector3d a = lin.A.row(i).transpose();
  return lin.e[i] / std::sqrt(1.0 + a.dot(P * a) + extra_variance);
}

bool InvertInformation(const Eigen::Matrix3d& info, Eigen::Matrix3d* cov) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(info);
  const Eigen::Vector3d ev = es.eigenvalues();
  const double max_ev = ev.maxCoeff();
  if (!std::isfinite(max_ev) || !(ev.minCoeff() > 1e-12 * std::max(1.0, max_ev))) return false;
  *cov = es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  return cov->allFinite();
}

CableFitter::CableFitter(const Layout& layout, const PoseEstimatorOptions& options)
    : layout_(layout), options_(options), n_(layout.num_transducers()) {
  solver_.reset(new RobustFit(layout_));
  has_topology_ = options_.use_closed_form && FindClosedFormTopology(layout_, &topology_).ok();
  if (has_topology_) {
    // Anchor line normal into the machine side, as the option says.
    const Eigen::Vector2d a1 = layout_.anchors[topology_.anchor1].xyz_local.head<2>();
    const Eigen::Vector2d a2 = layout_.anchors[topology_.anchor2].xyz_local.head<2>();
    Eigen::Vector2d nrm(-(a2 - a1)[1], (a2 - a1)[0]);
    if (nrm.norm() > 0) {
      nrm.normalize();
      if (nrm.dot(options_.machine_side_local) < 0) nrm = -nrm;
      topology_.machine_side_normal = nrm;
    }
  }
  global_fit_.Resize(n_);
}

void CableFitter::Linearize(const Eigen::VectorXd& readings, const Pose2& pose,
                            Linearization* out) {
  Eigen::RowVector3d J;
  for (int i = 0; i < n_; ++i) {
    const double sigma = layout_.transducers[i].sigma;
    out->predicted[i] = solver_->PredictReading(i, pose, &J);
    out->A.row(i) = J / sigma;
    out->e[i] = std::isfinite(readings[i]) ? (readings[i] - out->predicted[i]) / sigma : kNaN;
  }
}

void CableFitter::FitSet(const Eigen::VectorXd& readings, const std::vector<uint8_t>& used,
                         Pose2 start, const RobustFit::Prior* prior, CableFit* out) {
  out->ok = false;
  out->degenerate = false;
  out->pose = Pose2();
  out->covariance.setZero();
  out->chi2 = kNaN;
  out->m = 0;
  for (int i = 0; i < n_; ++i) out->m += used[i] ? 1 : 0;
  RobustFit::Options o;
  o.loss = RobustLoss::kNone;
  o.max_iterations = options_.max_iterations;
  const RobustFit::Result r = solver_->Solve(readings, used, start, o, prior);
  if (!r.ok) return;
  out->pose = r.pose;
  out->chi2 = r.chi2;
  Linearize(readings, out->pose, &out->lin);
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n_; ++i) {
    if (!used[i]) continue;
    const Eigen::Vector3d a = out->lin.A.row(i).transpose();
    info += a * a.transpose();
  }
  if (prior != nullptr) info += prior->sqrt_information.transpose() * prior->sqrt_information;
  if (!InvertInformation(info, &out->covariance)) {
    out->degenerate = true;
    return;
  }
  out->ok = true;
}

bool CableFitter::Start(const Eigen::VectorXd& readings, const std::vector<uint8_t>& candidates,
                        const Pose2* prediction, Pose2* start, bool* global) {
  *global = false;
  if (prediction != nullptr) {
    *start = *prediction;
    return true;
  }
  if (has_topology_) {
    bool all = true;
    for (int k = 0; k < 4; ++k) all = all && candidates[topology_.transducer[k]];
    if (all) {
      const ClosedFormSolution cf = SolveFourTransducer(layout_, topology_, readings);
      if (cf.ok() && std::isfinite(cf.pose.x) && std::isfinite(cf.pose.y) &&
          std::isfinite(cf.pose.heading_rad)) {
        *start = cf.pose;
        return true;
      }
    }
  }
  RobustFit::Options o;
  o.max_iterations = options_.max_iterations;
  const RobustFit::Result g =
      solver_->SolveGlobal(readings, candidates, o, options_.machine_side_local);
  if (!g.ok) return false;
  *start = g.pose;
  *global = true;
  return true;
}

CableFitter::SnapshotResult CableFitter::FitSnapshot(const Eigen::VectorXd& readings,
                                                     const std::vector<uint8_t>& candidates, int m,
                                                     const Pose2* prediction,
                                                     const Thresholds& thresholds, CableFit* fit,
                                                     Pose2* robust_pose) {
  SnapshotResult result;
  Pose2 start;
  if (!Start(readings, candidates, prediction, &start, &result.global)) {
    fit->ok = false;
    fit->degenerate = false;
    return result;
  }
  result.started = true;
  *robust_pose = start;
  if (options_.loss != RobustLoss::kNone) {
    RobustFit::Options o;
    o.loss = options_.loss;
    o.loss_scale_sigmas = options_.loss_scale_sigmas;
    o.max_iterations = options_.max_iterations;
    const RobustFit::Result r = solver_->Solve(readings, candidates, start, o);
    if (r.ok) *robust_pose = r.pose;
  }
  FitSet(readings, candidates, *robust_pose, nullptr, fit);
  if (!result.global && (!fit->ok || thresholds.Inconsistent(fit->chi2, m - 3))) {
    // Not trapped in a local minimum from a bad start? Compare with a global fit.
    RobustFit::Options o;
    o.max_iterations = options_.max_iterations;
    const RobustFit::Result g =
        solver_->SolveGlobal(readings, candidates, o, options_.machine_side_local);
    if (g.ok && (!fit->ok || g.chi2 < fit->chi2 - 1e-9 * (1.0 + fit->chi2))) {
      FitSet(readings, candidates, g.pose, nullptr, &global_fit_);
      if (global_fit_.ok || !fit->ok) {
        std::swap(*fit, global_fit_);
        *robust_pose = g.pose;
      }
    }
  }
  return result;
}

}  // namespace internal
}  // namespace wirepose
