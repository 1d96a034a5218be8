#include "estimator/internal/attitude_hypothesis.h"

#include <Eigen/Dense>
#include <cmath>

#include "estimator/cable_model.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"

namespace wirepose {
namespace internal {
namespace {
constexpr double kMaxSeamAngleDeg = 10.0;  // twice IC 9254's typical 5 deg
}  // namespace

AttitudeHypothesis::AttitudeHypothesis(const Layout& layout) : layout_(layout) {
  const int n = layout.num_transducers();
  readings_.resize(n);
  J_.resize(n, 6);
}

AttitudeExplanation AttitudeHypothesis::Test(const CableFit& fit, const std::vector<uint8_t>& used,
                                             const Thresholds& thresholds) {
  AttitudeExplanation out;
  const int n = layout_.num_transducers();
  int m = 0;
  for (int i = 0; i < n; ++i) m += used[i] ? 1 : 0;
  if (m < 7) return out;
  PredictReadings3(layout_, Pose3(fit.pose), &readings_, &J_);
  // Normal-equation pieces over the used cables (whitened).
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero(), AtB = Eigen::Matrix3d::Zero(),
                  BtB = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Ate = Eigen::Vector3d::Zero(), Bte = Eigen::Vector3d::Zero();
  double ete = 0.0;
  for (int i = 0; i < n; ++i) {
    if (!used[i] || !std::isfinite(fit.lin.e[i])) continue;
    const double sigma = layout_.transducers[i].sigma;
    const Eigen::Vector3d a = fit.lin.A.row(i).transpose();
    const Eigen::Vector3d b(J_(i, kPoseZ) / sigma, J_(i, kPoseRoll) / sigma,
                            J_(i, kPosePitch) / sigma);
    const double e = fit.lin.e[i];
    AtA += a * a.transpose();
    AtB += a * b.transpose();
    BtB += b * b.transpose();
    Ate += a * e;
    Bte += b * e;
    ete += e * e;
  }
  const Eigen::Matrix3d P = AtA.ldlt().solve(Eigen::Matrix3d::Identity());
  // B'^T B' and B'^T e' with B' = (I - A P A^T) B, e' = (I - A P A^T) e.
  const Eigen::Matrix3d G = BtB - AtB.transpose() * P * AtB;
  const Eigen::Vector3d g = Bte - AtB.transpose() * P * Ate;
  const double chi2 = ete - Ate.dot(P * Ate);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(G);
  const double top = eig.eigenvalues().maxCoeff();
  if (!(top > 0)) return out;
  Eigen::Vector3d delta = Eigen::Vector3d::Zero();
  double explained = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double lambda = eig.eigenvalues()[k];
    if (!(lambda > 1e-9 * top)) continue;
    const Eigen::Vector3d v = eig.eigenvectors().col(k);
    const double c = v.dot(g);
    delta += (c / lambda) * v;
    explained += c * c / lambda;
    ++out.seen;
  }
  out.z = delta[0];
  out.roll_rad = delta[1];
  out.pitch_rad = delta[2];
  out.chi2_before = chi2;
  out.chi2_after = chi2 - explained;
  out.dof = m - 6;
  const double max_angle = DegToRad(kMaxSeamAngleDeg);
  const bool seam_like =
      std::abs(out.roll_rad) <= max_angle && std::abs(out.pitch_rad) <= max_angle;
  out.plausible = seam_like && !thresholds.Inconsistent(out.chi2_after, out.dof);
  out.detected = seam_like && out.seen > 0 && thresholds.Inconsistent(explained, out.seen);
  return out;
}

}  // namespace internal
}  // namespace wirepose
