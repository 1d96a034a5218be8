#include "estimator/internal/integrity_guard.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/internal/message.h"

namespace wirepose {
namespace internal {

constexpr double kInf = std::numeric_limits<double>::infinity();

IntegrityGuard::IntegrityGuard(const Layout& layout, const PoseEstimatorOptions& options,
                               const Thresholds& thresholds,
                               const ReadingCheckLimits& motion_limits)
    : layout_(layout), options_(options), thresholds_(thresholds), motion_(motion_limits) {}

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

bool IntegrityGuard::Reachable(double t, const CableFit& fit, int num_used, std::string* message) {
  if (num_used >= 4) {
    have_verified_ = true;
    verified_pose_ = fit.pose;
    verified_t_ = t;
    return true;
  }
  if (!have_verified_) return true;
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
