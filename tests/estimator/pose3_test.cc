#include "estimator/pose3.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <random>

#include "estimator/cable_model.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// FORMATS.md: positive pitch lowers the machine's +x end, positive roll its
// -y (right) side; R = Rz(heading) Ry(pitch) Rx(roll).
TEST(Pose3, SignConventionsOfFormats) {
  const Pose3 pitched(0, 0, 0, 0, DegToRad(5), 0);
  EXPECT_LT(pitched.TransformToLocal({10, 0, 0})[2], 0.0);
  EXPECT_NEAR(pitched.TransformToLocal({10, 0, 0})[2], -10 * std::sin(DegToRad(5)), 1e-12);
  const Pose3 rolled(0, 0, 0, DegToRad(5), 0, 0);
  EXPECT_NEAR(rolled.TransformToLocal({0, -4, 0})[2], -4 * std::sin(DegToRad(5)), 1e-12);
  EXPECT_GT(rolled.TransformToLocal({0, 4, 0})[2], 0.0);
  // Heading applied last: pitch then a 90 deg turn puts the lowered +x end on +y.
  const Pose3 turned(0, 0, 0, 0, DegToRad(5), kPi / 2);
  const Eigen::Vector3d q = turned.TransformToLocal({10, 0, 0});
  EXPECT_NEAR(q[0], 0.0, 1e-12);
  EXPECT_NEAR(q[1], 10 * std::cos(DegToRad(5)), 1e-12);
  // Rotation is orthonormal with determinant 1.
  const Eigen::Matrix3d R = Pose3(1, 2, 3, 0.3, -0.2, 2.0).Rotation();
  EXPECT_NEAR((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-14);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
}

TEST(Pose3, PlanarIsEquationOneBitForBit) {
  const Layout layout = testing_util::NominalLayout();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-30, 30), h(-kPi, kPi);
  for (int trial = 0; trial < 200; ++trial) {
    const Pose2 p(u(rng) + 30, u(rng), h(rng));
    Eigen::VectorXd d2, d3;
    Eigen::MatrixXd J2, J3;
    PredictReadings(layout, p, &d2, &J2);
    PredictReadings3(layout, Pose3(p), &d3, &J3);
    for (int i = 0; i < d2.size(); ++i) {
      EXPECT_EQ(d2[i], d3[i]);
      EXPECT_EQ(J2(i, 0), J3(i, kPoseX));
      EXPECT_EQ(J2(i, 1), J3(i, kPoseY));
      EXPECT_EQ(J2(i, 2), J3(i, kPoseHeading));
    }
  }
}

// The full model is the planar one on the tilted attachment at height z + b'_z.
TEST(Pose3, TiltedAttachmentEquivalence) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-20, 20), h(-kPi, kPi), ang(-0.3, 0.3), z(0, 6);
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), z(rng));
    const Eigen::Vector3d b(u(rng) * 0.5, u(rng) * 0.5, z(rng));
    const Pose3 p(u(rng) + 25, u(rng), u(rng) * 0.1, ang(rng), ang(rng), h(rng));
    const double direct = (p.TransformToLocal(b) - a).norm();
    EXPECT_NEAR(CableDistance3(a, b, p), direct, 1e-11);
    Eigen::Vector3d bt = TiltAttachment(b, p.roll_rad, p.pitch_rad);
    bt[2] += p.z;
    EXPECT_NEAR(CableDistance(a, bt, p.Planar()), direct, 1e-11);
  }
}

TEST(Pose3, JacobianMatchesNumericDifferentiation) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-20, 20), h(-kPi, kPi), ang(-0.5, 0.5), z(0, 6);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), z(rng));
    const Eigen::Vector3d b(u(rng) * 0.5, u(rng) * 0.5, z(rng));
    const Pose3 pose(u(rng) + 25, u(rng), u(rng) * 0.1, ang(rng), ang(rng), h(rng));
    Eigen::Matrix<double, 1, 6> J;
    CableDistance3(a, b, pose, &J);
    const double step = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Pose3::Vector6d vp = pose.ToVector(), vm = pose.ToVector();
      vp[k] += step;
      vm[k] -= step;
      const double numeric = (CableDistance3(a, b, Pose3::FromVector(vp)) -
                              CableDistance3(a, b, Pose3::FromVector(vm))) /
                             (2 * step);
      EXPECT_NEAR(J[k], numeric, 1e-6) << "trial " << trial << " column " << k;
    }
  }
}

}  // namespace
}  // namespace wirepose
