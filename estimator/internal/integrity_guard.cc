#include "estimator/internal/integrity_guard.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/internal/message.h"
#include "estimator/protection_level.h"

namespace wirepose {
namespace internal {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kShiftCapS = 5.0;  // cap of the undetected-shift allowance, in seconds of motion

IntegrityGuard::IntegrityGuard(const Layout& layout, const PoseEstimatorOptions& options,
                               const Thresholds& thresholds,
                               const ReadingCheckLimits& motion_limits)
    : layout_(layout), options_(options), thresholds_(thresholds), motion_(motion_limits) {
  // The coasted track's bound at the integrity risk: radial (chi-square 2
  // tail, as protection_level.h) and one-dimensional for the heading.
  k_position_ = std::sqrt(-2.0 * std::log(options_.integrity_risk));
  k_heading_ = thresholds_.integrity;
}

bool IntegrityGuard::BranchAmbiguous(const Eigen::VectorXd& readings,
                                     const std::vector<uint8_t>& used, const CableFit& fit,
                                     RobustFit& solver, std::string* message) {
  if (!fit.ok || fit.m != 3 || layout_.num_transducers() < 4) return false;
  RobustFit::Options o;
  o.max_iterations = options_.max_iterations;
  const int num_roots = solver.SolveGlobalAll(readings, used, o, &roots_);
  // Another exact solution near ours is a branch the track could slip to
  // unseen (they meet at singular poses). Far ones (e.g. behind the anchors)
  // cannot be reached by a moving machine.
  const double radius = options_.branch_ambiguity_radius_m / MetersPerUnit(layout_.units);
  const double radius_heading = DegToRad(options_.branch_ambiguity_heading_deg);
  for (int q = 0; q < num_roots; ++q) {
    const RobustFit::Result& g = roots_[q];
    if (!(g.chi2 <= thresholds_.Chi2(1))) continue;
    const Eigen::Vector3d d(g.pose.x - fit.pose.x, g.pose.y - fit.pose.y,
                            WrapAngle(g.pose.heading_rad - fit.pose.heading_rad));
    // The same root, converged again (the LM stops well within 1e-3 sigma).
    if (!(d.dot(fit.covariance.ldlt().solve(d)) > 1e-6)) continue;
    if (d.head<2>().norm() <= radius && std::abs(d[2]) <= radius_heading) {
      FormatMessage(message,
                    "three cables left and another solution %.3g away fits: branch ambiguous",
                    d.head<2>().norm());
      return true;
    }
  }
  return false;
}

double IntegrityGuard::UndetectedErrorSigmas(const CableFit& fit, const std::vector<uint8_t>& used,
                                             int num_used, int* worst) const {
  *worst = -1;
  if (num_used < 4) return kInf;
  const Eigen::Matrix3d& P = fit.covariance;
  const double sqrt_thr = std::sqrt(thresholds_.Chi2(num_used - 3));
  double undetected = 0.0;
  for (int i = 0; i < layout_.num_transducers(); ++i) {
    if (!used[i]) continue;
    const Eigen::Vector3d a = fit.lin.A.row(i).transpose();
    const Eigen::Vector3d Pa = P * a;
    const double r_i = 1.0 - a.dot(Pa);
    for (int k = 0; k < 3; ++k) {
      const double slope = r_i > 1e-12 ? std::abs(Pa[k]) / std::sqrt(P(k, k) * r_i) : kInf;
      if (!(slope * sqrt_thr <= undetected)) {
        undetected = slope * sqrt_thr;
        *worst = i;
      }
    }
  }
  return undetected;
}

IntegrityGuard::PassageResult IntegrityGuard::Passage(double t_m, const CableFit& fit,
                                                      const Eigen::Matrix3d& jitter, int num_used,
                                                      double undetected_error_sigmas,
                                                      const ConstantVelocityTracker& tracker,
                                                      std::string* message) {
  PassageResult r;
  if (num_used < 4) {  // three cables: the reachability guard and the monitor decide
    in_passage_ = false;
    return r;
  }
  const bool weak = !(undetected_error_sigmas <= options_.alarm_release_max_undetected_sigmas);
  if (weak && !in_passage_) {
    in_passage_ = true;
    passage_start_t_m_ = t_m;
    passage_track_ = tracker;
    entry_hpl_ = std::isfinite(last_hpl_) ? last_hpl_ : 0.0;
    entry_heading_pl_ = std::isfinite(last_heading_pl_) ? last_heading_pl_ : 0.0;
  }
  if (!in_passage_) return r;
  if (!weak) in_passage_ = false;  // leaving: this last sample is still checked
  r.in_passage = true;
  Pose2 coasted;
  Eigen::Matrix3d coasted_cov;
  if (!passage_track_.Extrapolate(t_m, &coasted, &coasted_cov)) return r;  // no track to follow
  const Eigen::Vector3d nu(fit.pose.x - coasted.x, fit.pose.y - coasted.y,
                           WrapAngle(fit.pose.heading_rad - coasted.heading_rad));
  const Eigen::Matrix3d S = coasted_cov + fit.covariance + jitter;
  if (!(nu.dot(S.ldlt().solve(nu)) <= thresholds_.Chi2(3))) {
    in_passage_ = false;
    r.ok = false;
    FormatMessage(message,
                  "the pose left the track from before a passage through weak geometry "
                  "(%.1f s; there an undetected fault could move it more than %.3g sigma): it may "
                  "be another exact solution",
                  t_m - passage_start_t_m_, options_.alarm_release_max_undetected_sigmas);
    return r;
  }
  r.hpl_floor = nu.head<2>().norm() + k_position_ * MaxPositionSigma(coasted_cov) + entry_hpl_;
  r.heading_pl_floor = std::abs(nu[2]) + k_heading_ * std::sqrt(std::max(0.0, coasted_cov(2, 2))) +
                       entry_heading_pl_;
  return r;
}

Eigen::Matrix3d IntegrityGuard::UndetectedShiftCovariance(const CableFit& fit,
                                                          const std::vector<uint8_t>& used,
                                                          int num_used) const {
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  if (num_used < 4) return Q;
  const Eigen::Matrix3d& P = fit.covariance;
  const double sqrt_thr = std::sqrt(thresholds_.Chi2(num_used - 3));
  for (int i = 0; i < layout_.num_transducers(); ++i) {
    if (!used[i]) continue;
    const Eigen::Vector3d a = fit.lin.A.row(i).transpose();
    const Eigen::Vector3d u = P * a;
    const double r_i = 1.0 - a.dot(u);
    double slope = 0.0;
    for (int k = 0; k < 3; ++k)
      slope = std::max(slope, r_i > 1e-12 ? std::abs(u[k]) / std::sqrt(P(k, k) * r_i) : kInf);
    if (slope * sqrt_thr <= options_.alarm_release_max_undetected_sigmas) continue;
    double b = (sqrt_thr + thresholds_.integrity) / std::sqrt(std::max(r_i, 1e-12));
    // Beyond what the machine can move in max_gap_s the dynamics decide
    // anyway; a bounded shift keeps the tracker's covariance well conditioned.
    const double cap_position = motion_.max_speed * kShiftCapS;
    const double cap_heading = motion_.max_yaw_rate_rad_per_s * kShiftCapS;
    const double reach = std::max({std::abs(u[0]) / cap_position, std::abs(u[1]) / cap_position,
                                   std::abs(u[2]) / cap_heading});
    if (reach > 0) b = std::min(b, 1.0 / reach);
    Q += (b * b) * u * u.transpose();
  }
  return Q;
}

void IntegrityGuard::NoteTrusted(double t, const CableFit& fit, int num_used) {
  if (num_used < 4) return;
  have_verified_ = true;
  track_continuous_ = true;
  verified_pose_ = fit.pose;
  verified_t_ = t;
}

bool IntegrityGuard::Reachable(double t, const CableFit& fit, int num_used, std::string* message) {
  if (num_used >= 4 || !have_verified_) return true;
  if (!track_continuous_) {
    FormatMessage(message,
                  "three cables left and the track restarted since the last pose redundancy "
                  "verified (%.1f s): which of their exact solutions is the machine's is unknown",
                  verified_t_);
    return false;
  }
  const Eigen::Matrix3d& P = fit.covariance;
  const double dt = std::max(0.0, t - verified_t_);
  const double reach = motion_.max_speed * motion_.rate_margin * dt +
                       5.0 * std::sqrt(std::max(0.0, P(0, 0) + P(1, 1)));
  const double turn = motion_.max_yaw_rate_rad_per_s * motion_.rate_margin * dt +
                      5.0 * std::sqrt(std::max(0.0, P(2, 2)));
  const double moved = std::hypot(fit.pose.x - verified_pose_.x, fit.pose.y - verified_pose_.y);
  const double turned = std::abs(WrapAngle(fit.pose.heading_rad - verified_pose_.heading_rad));
  if (moved > reach || turned > turn) {
    FormatMessage(message,
                  "three-cable pose moved %.3g (heading %.3g deg) in %.3g s since the last "
                  "verified pose: more than the machine's speed limits allow",
                  moved, RadToDeg(turned), dt);
    return false;
  }
  return true;
}

}  // namespace internal
}  // namespace wirepose
