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

int IntegrityGuard::ThreeCableRoots(const Eigen::VectorXd& readings,
                                    const std::vector<uint8_t>& used, CableFitter& fitter) {
  if (fitter.has_topology()) {
    // Three of the paper's four cables: eqs. 20-51, both branches exactly.
    const ClosedFormTopology& topo = fitter.topology();
    int excluded = -1, in = 0;
    for (int k = 0; k < 4; ++k) {
      if (used[topo.transducer[k]]) {
        ++in;
      } else {
        excluded = k;
      }
    }
    if (in == 3 && excluded >= 0) {
      ClosedFormOptions o;
      // Noise makes the second triangle of a near-flip pose slightly
      // infeasible: accept misses of a few sigmas (a flat triangle).
      double sigmas = 0.0;
      for (int k = 0; k < 4; ++k)
        if (k != excluded) sigmas += layout_.transducers[topo.transducer[k]].sigma;
      o.triangle_tolerance = 3.0 * sigmas;
      const ThreeTransducerSolution three =
          SolveThreeTransducer(layout_, topo, readings, excluded, o);
      int num = 0;
      for (const ClosedFormSolution& b : three.branch) {
        if (b.status != ClosedFormStatus::kOk &&
            b.status != ClosedFormStatus::kSideConditionViolated)
          continue;
        RobustFit::Result& r = roots_[num++];
        r.ok = true;
        r.pose = b.pose;
        r.chi2 = fitter.solver().Chi2(readings, used, b.pose);
      }
      return num;
    }
  }
  RobustFit::Options o;
  o.max_iterations = options_.max_iterations;
  return fitter.solver().SolveGlobalAll(readings, used, o, &roots_);
}

namespace {

// The anchor's signed distance from the line through the two attachments of
// the topology at `pose` (its sign is the branch sign a or b of eqs. 57-60).
double AnchorSide(const Layout& layout, const ClosedFormTopology& topo, int anchor,
                  const Pose2& pose) {
  const Eigen::Vector2d m9 =
      pose.TransformToLocal(layout.attachments[topo.attachment9].xyz_machine.head<2>());
  const Eigen::Vector2d m10 =
      pose.TransformToLocal(layout.attachments[topo.attachment10].xyz_machine.head<2>());
  const Eigen::Vector2d a = layout.anchors[anchor].xyz_local.head<2>();
  const Eigen::Vector2d u = m10 - a, v = m9 - a;
  return (u[0] * v[1] - u[1] * v[0]) / std::max(1e-12, (m9 - m10).norm());
}

}  // namespace

IntegrityGuard::BranchResult IntegrityGuard::CheckBranch(const Eigen::VectorXd& readings,
                                                         const std::vector<uint8_t>& used,
                                                         const CableFit& fit, CableFitter& fitter,
                                                         const Prediction& prediction,
                                                         std::string* message) {
  BranchResult r;
  r.fit = &fit;
  if (!fit.ok || fit.m != 3 || layout_.num_transducers() < 4) return r;
  const int num_roots = ThreeCableRoots(readings, used, fitter);
  const bool tracked = have_verified_ && track_continuous_ && prediction.prior;
  const char* unit = LengthUnitName(layout_.units);
  auto nis = [&](const Pose2& p, const Eigen::Matrix3d& P) {
    const Eigen::Vector3d nu(p.x - prediction.pose.x, p.y - prediction.pose.y,
                             WrapAngle(p.heading_rad - prediction.pose.heading_rad));
    return nu.dot((prediction.covariance + P).ldlt().solve(nu));
  };
  auto in_doubt = [&](bool on_track) {
    r.ambiguous = true;
    r.on_track = on_track;
    return r;
  };

  // The paper's branches on the 2 x 2 topology: the predicted sign decides.
  int role = -1;
  if (tracked && fitter.has_topology()) {
    const ClosedFormTopology& topo = fitter.topology();
    int in = 0;
    for (int k = 0; k < 4; ++k) {
      if (used[topo.transducer[k]]) {
        ++in;
      } else {
        role = k;
      }
    }
    if (in != 3) role = -1;
  }
  if (role >= 0) {
    const ClosedFormTopology& topo = fitter.topology();
    const int anchor = role >= 2 ? topo.anchor1 : topo.anchor2;
    const double side = AnchorSide(layout_, topo, anchor, prediction.pose);
    Eigen::RowVector3d grad;
    for (int c = 0; c < 3; ++c) {
      const double h = c == 2 ? 1e-6 : 1e-6 * (1.0 + std::abs(prediction.pose.x));
      Eigen::Vector3d lo = prediction.pose.ToVector(), hi = lo;
      lo[c] -= h;
      hi[c] += h;
      grad[c] = (AnchorSide(layout_, topo, anchor, Pose2::FromVector(hi)) -
                 AnchorSide(layout_, topo, anchor, Pose2::FromVector(lo))) /
                (2 * h);
    }
    const double variance = (grad * prediction.covariance * grad.transpose())(0, 0);
    const double sigma = std::sqrt(std::max(0.0, variance));
    const char* anchor_id = layout_.anchors[anchor].id.c_str();
    if (!(std::abs(side) > thresholds_.integrity * sigma)) {
      FormatMessage(message,
                    "three cables left and %s within %.3g %s of the line through the "
                    "attachments (%.3g sigma): the branches meet there (eqs. 57-60)",
                    anchor_id, std::abs(side), unit, sigma > 0 ? std::abs(side) / sigma : 0.0);
      return in_doubt(true);
    }
    const int want = side > 0 ? 1 : -1;
    // The side the track crosses to must be the side its rates carry the
    // line to (the paper: the sign of the angular velocity decides).
    if (last_branch_sign_ != 0 && want != last_branch_sign_) {
      const double rate = grad.dot(prediction.velocity);
      if (!(rate * want > 0)) {
        FormatMessage(message,
                      "three cables left: the predicted branch flips to %s %s the line while "
                      "the track's rates carry it the other way (eqs. 57-60)",
                      anchor_id, want > 0 ? "left of" : "right of");
        return in_doubt(false);
      }
    }
    const int have = AnchorSide(layout_, topo, anchor, fit.pose) > 0 ? 1 : -1;
    if (have != want) {
      // Readings biased near the meeting point: the fit followed the other
      // branch. Take the solution on the predicted side.
      int pick = -1;
      for (int q = 0; q < num_roots; ++q) {
        if (!(roots_[q].chi2 <= thresholds_.Chi2(1))) continue;
        if ((AnchorSide(layout_, topo, anchor, roots_[q].pose) > 0 ? 1 : -1) == want) pick = q;
      }
      if (pick < 0) {
        FormatMessage(message,
                      "three cables left and no solution on the branch the track predicts "
                      "(eqs. 57-60)");
        return in_doubt(false);
      }
      branch_fit_.Resize(layout_.num_transducers());
      fitter.FitSet(readings, used, roots_[pick].pose, nullptr, &branch_fit_);
      if (!branch_fit_.ok ||
          !(nis(branch_fit_.pose, branch_fit_.covariance) <= thresholds_.Chi2(3))) {
        FormatMessage(message,
                      "three cables left and the solution on the predicted branch disagrees "
                      "with the track");
        return in_doubt(false);
      }
      r.fit = &branch_fit_;
    }
    last_branch_sign_ = want;
    if (!(nis(r.fit->pose, r.fit->covariance) <= thresholds_.Chi2(3))) {
      FormatMessage(message,
                    "three cables left and the fit left the verified track: which of their "
                    "exact solutions is the machine's is in doubt");
      return in_doubt(false);
    }
    return r;
  }
  last_branch_sign_ = 0;

  if (tracked && !(nis(fit.pose, fit.covariance) <= thresholds_.Chi2(3))) {
    FormatMessage(message,
                  "three cables left and the fit left the verified track: which of their "
                  "exact solutions is the machine's is in doubt");
    return in_doubt(false);
  }
  const double radius = options_.branch_ambiguity_radius_m / MetersPerUnit(layout_.units);
  const double radius_heading = DegToRad(options_.branch_ambiguity_heading_deg);
  for (int q = 0; q < num_roots; ++q) {
    const RobustFit::Result& g = roots_[q];
    if (!(g.chi2 <= thresholds_.Chi2(1))) continue;
    const Eigen::Vector3d d(g.pose.x - fit.pose.x, g.pose.y - fit.pose.y,
                            WrapAngle(g.pose.heading_rad - fit.pose.heading_rad));
    // The same root, converged again (the LM stops well within 1e-3 sigma).
    if (!(d.dot(fit.covariance.ldlt().solve(d)) > 1e-6)) continue;
    if (tracked) {
      // The branch cannot change without the solutions meeting: one the
      // prediction rules out is not where the machine is.
      if (nis(g.pose, fit.covariance) > thresholds_.sound_exclusion) continue;
      FormatMessage(message,
                    "three cables left and another solution %.3g %s (%.3g deg) away also fits "
                    "the verified track: branch ambiguous",
                    d.head<2>().norm(), unit, RadToDeg(std::abs(d[2])));
      return in_doubt(true);
    }
    if (d.head<2>().norm() <= radius && std::abs(d[2]) <= radius_heading) {
      FormatMessage(message,
                    "three cables left and another solution %.3g %s (%.3g deg) away fits: branch "
                    "ambiguous",
                    d.head<2>().norm(), unit, RadToDeg(std::abs(d[2])));
      return in_doubt(false);
    }
  }
  return r;
}

double IntegrityGuard::UndetectedErrorSigmas(const CableFit& fit, const std::vector<uint8_t>& used,
                                             int num_used, int* worst) const {
  *worst = -1;
  if (num_used < 4) return kInf;
  return UndetectedErrorBound<3>(fit.lin.A, fit.covariance, used, thresholds_.Chi2(num_used - 3),
                                 worst);
}

void WeakPassage::Left(double t_m, double release_sigmas, std::string* message) {
  in = false;
  FormatMessage(message,
                "the pose left the track from before a passage through weak geometry "
                "(%.1f s; there an undetected fault could move it more than %.3g sigma): it may "
                "be another exact solution",
                t_m - start_t_m, release_sigmas);
}

IntegrityGuard::PassageResult IntegrityGuard::Passage(double t_m, const CableFit& fit,
                                                      const Eigen::Matrix3d& jitter, int num_used,
                                                      double undetected_error_sigmas,
                                                      const ConstantVelocityTracker& tracker,
                                                      std::string* message) {
  PassageResult r;
  if (num_used < 4) {  // three cables: the reachability guard and the monitor decide
    passage_.in = false;
    return r;
  }
  const bool weak = !(undetected_error_sigmas <= options_.alarm_release_max_undetected_sigmas);
  bool checked = false;
  if (passage_.Step(t_m, weak, &checked)) passage_track_ = tracker;
  if (!checked) return r;
  r.in_passage = true;
  Pose2 coasted;
  Eigen::Matrix3d coasted_cov;
  if (!passage_track_.Extrapolate(t_m, &coasted, &coasted_cov)) return r;  // no track to follow
  const Eigen::Vector3d nu(fit.pose.x - coasted.x, fit.pose.y - coasted.y,
                           WrapAngle(fit.pose.heading_rad - coasted.heading_rad));
  const Eigen::Matrix3d S = coasted_cov + fit.covariance + jitter;
  if (!(nu.dot(S.ldlt().solve(nu)) <= thresholds_.Chi2(3))) {
    r.ok = false;
    passage_.Left(t_m, options_.alarm_release_max_undetected_sigmas, message);
    return r;
  }
  r.hpl_floor = passage_.HplFloor(nu.head<2>().norm(), k_position_ * MaxPositionSigma(coasted_cov));
  r.heading_pl_floor = passage_.HeadingPlFloor(
      std::abs(nu[2]), k_heading_ * std::sqrt(std::max(0.0, coasted_cov(2, 2))));
  return r;
}

Eigen::Matrix3d IntegrityGuard::UndetectedShiftCovariance(const CableFit& fit,
                                                          const std::vector<uint8_t>& used,
                                                          int num_used) const {
  if (num_used < 4) return Eigen::Matrix3d::Zero();
  const double cap_position = motion_.max_speed * kShiftCapS;
  const double cap[3] = {cap_position, cap_position, motion_.max_yaw_rate_rad_per_s * kShiftCapS};
  return UndetectedShiftCovarianceOf<3>(
      fit.lin.A, fit.covariance, used, thresholds_.Chi2(num_used - 3),
      options_.alarm_release_max_undetected_sigmas, thresholds_.integrity, cap);
}

bool IntegrityGuard::ThreeCableGeometryGood(const CableFit& fit, int num_used,
                                            std::string* message) const {
  if (num_used != 3 || layout_.num_transducers() < 4) return true;
  const double to_units = 1.0 / MetersPerUnit(layout_.units);
  const double position = 2.0 * MaxPositionSigma(fit.covariance);
  const double heading = 2.0 * std::sqrt(std::max(0.0, fit.covariance(2, 2)));
  const double max_position = options_.three_cable_max_position_2sigma_m * to_units;
  const double max_heading = DegToRad(options_.three_cable_max_heading_2sigma_deg);
  if (position <= max_position && heading <= max_heading) return true;
  FormatMessage(message,
                "three cables left and their geometry too weak here: 2 sigma %.3g %s and %.3g "
                "deg (trusted up to %.3g %s and %.3g deg)",
                position, LengthUnitName(layout_.units), RadToDeg(heading), max_position,
                LengthUnitName(layout_.units), RadToDeg(max_heading));
  return false;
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
                  "three-cable pose moved %.3g %s (heading %.3g deg) in %.3g s since the last "
                  "verified pose: more than the machine's speed limits allow",
                  moved, LengthUnitName(layout_.units), RadToDeg(turned), dt);
    return false;
  }
  return true;
}

}  // namespace internal
}  // namespace wirepose
