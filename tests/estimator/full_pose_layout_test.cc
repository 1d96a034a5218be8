// The design figures of the ten-cable full-pose layout
// (data/layouts/ic9254_ten_3d.json), from the geometry alone, and the design
// criterion they are judged by (docs/ESTIMATOR.md, "Full pose from the
// cables", "Fault detection and the layout"): over a reference maneuver
// (SCENARIO.md) on the level floor and on 5 deg planes through the anchors'
// foot falling in eight directions (IC 9254's gradient bound), each cable's
// redundancy number r_i = 1 - h_ii of the whitened six-state fit (its
// minimal detectable bias (w + z_0.8) / sqrt(r_i) sigma at the estimator's
// false-alarm probability 1e-4 and 80 pct power) and each pair's residual
// correlation |rho_ij| = |Q_ij| / sqrt(Q_ii Q_jj), Q = I - H. The criterion:
// every MDB within 8 sigma (the 10-sigma jump with a 1.25 margin:
// r_i >= 0.350) and every |rho_ij| <= 1 - 2 (z_0.8 / (w + z_0.8))^2 = 0.937
// (the bias that tells cable i from cable j with 80 pct probability by the
// larger standardised residual is then no larger than the one that detects
// it). The shipped layout does not meet it (T7/T8 and T9/T10 along the
// advance; most cables along the crosscut): the figures below are pinned to
// an independent computation (numeric Jacobian, plain numpy) so that a
// redesign shows its own.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/layout.h"
#include "estimator/pose3.h"
#include "estimator/statistics.h"
#include "layout_opt/geometry.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// The machine on a plane of `slope_deg` through the local origin falling
// towards `dir_deg` (simulator/seam.h's conventions: z the plane at the
// machine-frame origin, pitch = atan(-dh/du), roll = atan(dh/dv cos pitch)).
Pose3 OnPlane(double x, double y, double heading, double slope_deg, double dir_deg) {
  const double t = std::tan(DegToRad(slope_deg)), d = DegToRad(dir_deg);
  const double z = -t * (x * std::cos(d) + y * std::sin(d));
  const double cu = -t * std::cos(heading - d), cv = -t * std::sin(d - heading);
  const double pitch = std::atan(-cu);
  return Pose3(x, y, z, std::atan(cv * std::cos(pitch)), pitch, heading);
}

// The workspace: a maneuver's smoothstep (SCENARIO.md) at `n` poses, on the
// level floor and on 5 deg planes falling in eight directions.
// maneuver 0: the advance, 1: the crosscut.
std::vector<Pose3> Workspace(int n, int maneuver) {
  std::vector<Pose3> poses;
  for (int k = 0; k < n; ++k) {
    const double u = k / (n - 1.0), s = u * u * (3 - 2 * u);
    const double planar[2][3] = {{10 + 40 * s, 0, 0}, {14 + 26 * s, -4 * s, DegToRad(90) * s}};
    const double* p = planar[maneuver];
    poses.push_back(OnPlane(p[0], p[1], p[2], 0, 0));
    for (int j = 0; j < 8; ++j) poses.push_back(OnPlane(p[0], p[1], p[2], 5, 45.0 * j));
  }
  return poses;
}

struct DesignFigures {
  double min_redundancy = 1.0;
  double max_correlation = 0.0;
  std::string weakest, closest;  // where
};

DesignFigures Evaluate(const Layout& layout, const std::vector<Pose3>& poses) {
  DesignFigures f;
  const int n = layout.num_transducers();
  for (const Pose3& pose : poses) {
    Eigen::VectorXd readings;
    Eigen::MatrixXd J;
    PredictReadings3(layout, pose, &readings, &J);
    for (int i = 0; i < n; ++i) J.row(i) /= layout.transducers[i].sigma;
    const Eigen::MatrixXd P = (J.transpose() * J).inverse();
    const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(n, n) - J * P * J.transpose();
    for (int i = 0; i < n; ++i) {
      if (Q(i, i) < f.min_redundancy) {
        f.min_redundancy = Q(i, i);
        f.weakest = layout.transducers[i].id + " at x " + std::to_string(pose.x) + " heading " +
                    std::to_string(RadToDeg(pose.heading_rad));
      }
      for (int j = i + 1; j < n; ++j) {
        const double rho = std::abs(Q(i, j)) / std::sqrt(Q(i, i) * Q(j, j));
        if (rho > f.max_correlation) {
          f.max_correlation = rho;
          f.closest = layout.transducers[i].id + "/" + layout.transducers[j].id + " at x " +
                      std::to_string(pose.x) + " heading " +
                      std::to_string(RadToDeg(pose.heading_rad));
        }
      }
    }
  }
  return f;
}

// The criterion's two limits from the estimator's default false-alarm
// probability (1e-4 per sample, two-sided) and 80 pct power.
double W() { return NormalUpperQuantile(1e-4 / 2); }
double Z80() { return NormalUpperQuantile(0.2); }
double MinRedundancy() { return std::pow((W() + Z80()) / 8.0, 2); }
double MaxCorrelation() { return 1 - 2 * std::pow(Z80() / (W() + Z80()), 2); }

TEST(FullPoseLayout, CriterionLimits) {
  // Independent values: the normal quantiles 3.8906 (1e-4 two-sided) and
  // 0.8416 (80 pct).
  EXPECT_NEAR(W(), 3.8906, 1e-4);
  EXPECT_NEAR(Z80(), 0.8416, 1e-4);
  EXPECT_NEAR(MinRedundancy(), 0.3499, 1e-4);
  EXPECT_NEAR(MaxCorrelation(), 0.9367, 1e-4);
}

// Independent values: a plain numpy recomputation (central-difference
// Jacobian of the distances, the same workspace; docs/ESTIMATOR.md).
TEST(FullPoseLayout, TenCableLayoutDesignFigures) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  ASSERT_EQ(layout.num_transducers(), 10);
  const DesignFigures advance = Evaluate(layout, Workspace(41, 0));
  const DesignFigures crosscut = Evaluate(layout, Workspace(41, 1));
  // Along the advance T7 and T8 are the weakest (MDB 11.0 sigma) and T8's
  // residual is 0.992 correlated with T10's (T7's with T9's): a 10-sigma jump
  // on T8 moves T10's standardised residual almost as much as its own.
  EXPECT_NEAR(advance.min_redundancy, 0.185, 0.002) << advance.weakest;
  EXPECT_NEAR(advance.max_correlation, 0.992, 0.002) << advance.closest;
  EXPECT_NEAR(crosscut.min_redundancy, 0.132, 0.002) << crosscut.weakest;
  EXPECT_NEAR(crosscut.max_correlation, 1.000, 0.002) << crosscut.closest;
  // Hence the criterion fails on both maneuvers.
  EXPECT_LT(advance.min_redundancy, MinRedundancy());
  EXPECT_GT(advance.max_correlation, MaxCorrelation());
}

// SCENARIO.md: cables keep clear of the body (0 <= x <= 34, |y| <= 5.5,
// 0 <= z <= 3.5) and the conveyor boom (-10 <= x <= 0, |y| <= 1.5, same
// heights), machine frame. Along the level crosscut (41 poses) T5, T7, T9
// and T10 of the shipped layout pass through them once the machine has
// turned (24, 24, 25 and 15 poses; the numpy recomputation's slab clipping
// gives the same counts); along the advance every cable is clear.
TEST(FullPoseLayout, TenCableLayoutClearanceAlongManeuvers) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  Box3 body, boom;
  body.min << 0, -5.5, 0;
  body.max << 34, 5.5, 3.5;
  boom.min << -10, -1.5, 0;
  boom.max << 0, 1.5, 3.5;
  const int expected_crosscut[10] = {0, 0, 0, 0, 24, 0, 24, 0, 25, 15};
  for (int maneuver = 0; maneuver < 2; ++maneuver) {
    const std::vector<Pose3> all = Workspace(41, maneuver);
    for (int i = 0; i < layout.num_transducers(); ++i) {
      int blocked = 0;
      for (size_t k = 0; k < all.size(); k += 9) {  // the level floor's poses
        const Pose3& p = all[k];
        const Eigen::Matrix3d R = p.Rotation();
        const Eigen::Vector3d t(p.x, p.y, p.z);
        // The anchor in the machine frame; the attachment is already there.
        const Eigen::Vector3d a = R.transpose() * (layout.AnchorOf(i) - t);
        const Eigen::Vector3d& b = layout.AttachmentOf(i);
        if (SegmentLengthInsideBox(a, b, body) + SegmentLengthInsideBox(a, b, boom) > 1e-6)
          ++blocked;
      }
      EXPECT_EQ(blocked, maneuver == 0 ? 0 : expected_crosscut[i])
          << layout.transducers[i].id << (maneuver == 0 ? " advance" : " crosscut");
    }
  }
}

}  // namespace
}  // namespace wirepose
