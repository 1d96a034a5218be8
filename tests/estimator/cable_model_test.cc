#include "estimator/cable_model.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

TEST(CableModel, NominalStartPoseByHand) {
  const Layout layout = testing_util::NominalLayout();
  Eigen::VectorXd d;
  PredictDistances(layout, Pose2(10, 0, 0), &d);
  // T1 = A1(0,-4,4) -> M9 at (10,4,3.5): sqrt(100 + 64 + 0.25).
  EXPECT_NEAR(d[0], std::sqrt(164.25), 1e-12);
  // T2 = A1 -> M10 at (10,-4,3.5): sqrt(100 + 0 + 0.25).
  EXPECT_NEAR(d[1], std::sqrt(100.25), 1e-12);
  EXPECT_NEAR(d[2], std::sqrt(100.25), 1e-12);
  EXPECT_NEAR(d[3], std::sqrt(164.25), 1e-12);
}

// Analytic Jacobian against central differences at random poses and points.
TEST(CableModel, JacobianMatchesNumericDifferentiation) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-20, 20), h(-kPi, kPi), z(0, 6);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d a(u(rng), u(rng), z(rng));
    const Eigen::Vector3d b(u(rng) * 0.5, u(rng) * 0.5, z(rng));
    const Pose2 pose(u(rng) + 25, u(rng), h(rng));
    Eigen::RowVector3d J;
    CableDistance(a, b, pose, &J);
    const double step = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d vp = pose.ToVector(), vm = pose.ToVector();
      vp[k] += step;
      vm[k] -= step;
      const double numeric = (CableDistance(a, b, Pose2::FromVector(vp)) -
                              CableDistance(a, b, Pose2::FromVector(vm))) /
                             (2 * step);
      EXPECT_NEAR(J[k], numeric, 1e-7 * (1 + std::abs(numeric))) << trial << " " << k;
    }
  }
}

TEST(CableModel, TemplateAgreesWithDouble) {
  const double pose[3] = {12.5, -3.0, 0.7};
  const double a[3] = {0.0, -4.0, 4.0};
  const double b[3] = {1.0, 4.0, 3.5};
  const double d = CableDistance(Eigen::Vector3d(a[0], a[1], a[2]),
                                 Eigen::Vector3d(b[0], b[1], b[2]), Pose2(12.5, -3.0, 0.7));
  EXPECT_DOUBLE_EQ(CableDistance<double>(pose, a, b), d);
}

TEST(CableModel, ReadingsUseZeroLengthAndScale) {
  Layout layout = testing_util::NominalLayout();
  layout.transducers[0].zero_length = 1.5;
  layout.transducers[0].scale = 1.01;
  Eigen::VectorXd d, r;
  Eigen::MatrixXd Jd, Jr;
  PredictDistances(layout, Pose2(20, 1, 0.1), &d, &Jd);
  PredictReadings(layout, Pose2(20, 1, 0.1), &r, &Jr);
  EXPECT_NEAR(ReadingToDistance(layout.transducers[0], r[0]), d[0], 1e-12);
  EXPECT_NEAR(Jr(0, 2) * 1.01, Jd(0, 2), 1e-12);
}

TEST(CableModel, HorizontalLength) {
  EXPECT_DOUBLE_EQ(HorizontalLength(5.0, 3.0), 4.0);
  EXPECT_TRUE(std::isnan(HorizontalLength(1.0, 2.0)));
}

}  // namespace
}  // namespace wirepose
