// Row-time report stage: the pose at the row time t from the snapshot at the
// readings' sampling time t_m = t - reading_delay_s (IC 9254's sample-rate
// error), or the tracker's fused pose.
//
// The snapshot is carried forward by the track's velocity v over the delay;
// its covariance grows by P_v (delay^2 + jitter^2) + v v^T jitter^2 and the
// protection levels by the same terms at the integrity quantile. Without a
// track the velocity is unknown within the machine's speed limits (its
// sigma). With report_fused, the fused track at t is reported with
// covariance f P_fused + (1 - f) P_snapshot (f = white_error_fraction: only
// white errors average down in the filter) and protection levels the
// snapshot's plus the distance between the two poses (triangle inequality).
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_ROW_TIME_REPORT_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_ROW_TIME_REPORT_H_

#include <Eigen/Core>

#include "estimator/pose2.h"
#include "estimator/pose_estimator.h"
#include "estimator/reading_checks.h"
#include "estimator/tracker.h"

namespace wirepose {
namespace internal {

struct RowTimePose {
  Pose2 pose;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double hpl = 0.0;
  double heading_pl_rad = 0.0;
};

// `snapshot` at t_m with covariance P and protection levels; `trusted`: the
// sample's pose is ok / excluded (only then is the track's velocity used);
// `tracker` is after this sample's update.
RowTimePose ReportAtRowTime(const PoseEstimatorOptions& options,
                            const ReadingCheckLimits& motion_limits, double integrity_quantile,
                            double t, double t_m, const Pose2& snapshot, const Eigen::Matrix3d& P,
                            double hpl, double heading_pl_rad, bool trusted,
                            const ConstantVelocityTracker& tracker);

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_ROW_TIME_REPORT_H_
