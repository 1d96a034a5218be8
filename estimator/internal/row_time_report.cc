#include "estimator/internal/row_time_report.h"

#include <algorithm>
#include <cmath>

namespace wirepose {
namespace internal {

RowTimePose ReportAtRowTime(const PoseEstimatorOptions& options,
                            const ReadingCheckLimits& motion_limits, double integrity_quantile,
                            double t, double t_m, const Pose2& snapshot, const Eigen::Matrix3d& P,
                            double hpl, double heading_pl_rad, bool trusted,
                            const ConstantVelocityTracker& tracker) {
  RowTimePose out;
  out.pose = snapshot;
  out.covariance = P;
  double heading_pl = heading_pl_rad;
  const double delay = options.reading_delay_s;
  const double jitter = options.reading_time_jitter_s;
  if (delay > 0 || jitter > 0) {
    const bool tracked = trusted && tracker.Tracking(t_m);
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    Eigen::Matrix3d Pv;
    if (tracked) {
      v = tracker.state().tail<3>();
      Pv = tracker.covariance().bottomRightCorner<3, 3>();
    } else {
      const ReadingCheckLimits& ml = motion_limits;
      Pv = Eigen::Vector3d(ml.max_speed * ml.max_speed, ml.max_speed * ml.max_speed,
                           ml.max_yaw_rate_rad_per_s * ml.max_yaw_rate_rad_per_s)
               .asDiagonal();
    }
    out.pose = Pose2(out.pose.x + v[0] * delay, out.pose.y + v[1] * delay,
                     WrapAngle(out.pose.heading_rad + v[2] * delay));
    out.covariance +=
        Pv * (delay * delay + jitter * jitter) + v * v.transpose() * (jitter * jitter);
    hpl += integrity_quantile * (std::sqrt(std::max(0.0, Pv(0, 0) + Pv(1, 1))) * (delay + jitter) +
                                 v.head<2>().norm() * jitter);
    heading_pl += integrity_quantile *
                  (std::sqrt(std::max(0.0, Pv(2, 2))) * (delay + jitter) + std::abs(v[2]) * jitter);
  }
  if (options.report_fused && trusted && tracker.Tracking(t_m)) {
    Pose2 fused;
    Eigen::Matrix3d fused_cov;
    if (tracker.Predict(t, &fused, &fused_cov)) {
      const double f = options.white_error_fraction;
      hpl += std::hypot(fused.x - out.pose.x, fused.y - out.pose.y);
      heading_pl += std::abs(WrapAngle(fused.heading_rad - out.pose.heading_rad));
      out.pose = fused;
      out.covariance = f * fused_cov + (1.0 - f) * out.covariance;
    }
  }
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  out.hpl = hpl;
  out.heading_pl_rad = heading_pl;
  return out;
}

}  // namespace internal
}  // namespace wirepose
