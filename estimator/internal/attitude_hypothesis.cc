#include "estimator/internal/attitude_hypothesis.h"

#include <Eigen/Dense>
#include <cmath>

#include "estimator/cable_model.h"
#include "estimator/internal/seam_attitude.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"

namespace wirepose {
namespace internal {
namespace {
constexpr double kMaxSeamAngleDeg = 10.0;  // twice IC 9254's typical 5 deg
// The seam's attitude 1-sigma that weighs the directions the cables do not
// tell apart: IC 9254's 5 deg as a 2-sigma bound (the 10 deg above are 4 of
// it, as the height's bound is 4 of its sigma).
constexpr double kSeamBoundSigmas = 4.0;
constexpr double kSeamAngleSigmaDeg = kMaxSeamAngleDeg / kSeamBoundSigmas;
// A direction of the attitude counts as seen when the cables determine it at
// least as well as that prior (information >= 1 in the prior's units); a
// direction they hardly see would otherwise explain anything with a huge
// tilt.
constexpr double kSeenInformation = 1.0;
}  // namespace

AttitudeHypothesis::AttitudeHypothesis(const Layout& layout, const PoseEstimatorOptions& options,
                                       double max_speed)
    : layout_(layout),
      floor_var_(std::pow(options.floor_height_sigma_m / MetersPerUnit(layout.units), 2)),
      rate_(max_speed * std::tan(DegToRad(kMaxSeamAngleDeg / 2.0)),
            DegToRad(options.full_pose_attitude_rate_deg_per_s),
            DegToRad(options.full_pose_attitude_rate_deg_per_s)) {
  const int n = layout.num_transducers();
  readings_.resize(n);
  J_.resize(n, 6);
}

AttitudeExplanation AttitudeHypothesis::Test(const CableFit& fit, const std::vector<uint8_t>& used,
                                             const Thresholds& thresholds, double t) {
  AttitudeExplanation out;
  const int n = layout_.num_transducers();
  int m = 0;
  for (int i = 0; i < n; ++i) m += used[i] ? 1 : 0;
  if (m < 5) return out;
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
  // B'^T B' and B'^T e' with B' = (I - A P A^T) B, e' = (I - A P A^T) e, in
  // the seam's units u = D^-1 (z, roll, pitch), D its 1-sigmas: where the
  // cables do not tell the height from a tilt (five cables: one direction
  // seen), the least-norm attitude is then the likeliest on the seam, not
  // the one the units happen to favour. The height's scale is the prior at
  // the origin, not at the footprint's centre as the seam stage's first
  // height (session 9): a scale for the directions the cables see, kept as
  // measured (docs/SEAM.md's planar rows, docs/FAULT_CAMPAIGN.md).
  const Eigen::Vector3d d(std::sqrt(AnchorFootHeightVariance(floor_var_, fit.pose.x, fit.pose.y)),
                          DegToRad(kSeamAngleSigmaDeg), DegToRad(kSeamAngleSigmaDeg));
  const Eigen::Matrix3d G = d.asDiagonal() * (BtB - AtB.transpose() * P * AtB) * d.asDiagonal();
  const Eigen::Vector3d g = d.asDiagonal() * (Bte - AtB.transpose() * P * Ate);
  const double chi2 = ete - Ate.dot(P * Ate);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(G);
  // The tracked attitude in the same units; each seen direction may depart
  // from it by the seam's rate over the time since, and both fits' noise.
  const double dt = has_track_ ? std::max(0.0, t - track_t_) : 0.0;
  const Eigen::Vector3d track_u = track_.cwiseQuotient(d);
  const Eigen::Vector3d drift_var =
      track_var_.cwiseQuotient(d.cwiseAbs2()) + (rate_ * dt).cwiseQuotient(d).cwiseAbs2();
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  Eigen::Vector3d u_var = Eigen::Vector3d::Zero();  // of u's components (seam units)
  double explained = 0.0, step_chi2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double lambda = eig.eigenvalues()[k];
    if (!(lambda >= kSeenInformation)) continue;
    const Eigen::Vector3d v = eig.eigenvectors().col(k);
    const double c = v.dot(g);
    u += (c / lambda) * v;
    u_var += v.cwiseAbs2() / lambda;
    explained += c * c / lambda;
    ++out.seen;
    if (has_track_) {
      const double step = c / lambda - v.dot(track_u);
      step_chi2 += step * step / (1.0 / lambda + v.cwiseAbs2().dot(drift_var));
    }
  }
  out.sudden = thresholds.Inconsistent(step_chi2, out.seen);
  out.variance = d.cwiseAbs2().cwiseProduct(u_var);
  out.z = d[0] * u[0];
  out.roll_rad = d[1] * u[1];
  out.pitch_rad = d[2] * u[2];
  out.chi2_before = chi2;
  out.chi2_after = chi2 - explained;
  out.dof = m - 3 - out.seen;
  const bool seam_like = u.cwiseAbs().maxCoeff() <= kSeamBoundSigmas;
  out.plausible =
      seam_like && out.seen > 0 && !out.sudden && !thresholds.Inconsistent(out.chi2_after, out.dof);
  out.detected = seam_like && out.seen > 0 && thresholds.Inconsistent(explained, out.seen);
  return out;
}

void AttitudeHypothesis::Track(const AttitudeExplanation& x, double t) {
  if (x.seen == 0) return;
  track_ = Eigen::Vector3d(x.z, x.roll_rad, x.pitch_rad);
  track_var_ = x.variance;
  track_t_ = t;
  has_track_ = true;
}

}  // namespace internal
}  // namespace wirepose
