#include "estimator/pose2.h"

#include <gtest/gtest.h>

namespace wirepose {
namespace {

// IC 9254 eqs. 1-2 worked example: (17, -18) + R(20 deg) (20, 10) = (32, -2),
// with the intermediate R(20 deg) (20, 10) = (15, 16) = A_R2, all "to the
// paper's rounding" (whole feet).
TEST(Pose2, PaperWorkedExampleEq1) {
  const Pose2 local_T_machine(17.0, -18.0, DegToRad(20.0));
  const Eigen::Vector2d rotated = local_T_machine.Rotation() * Eigen::Vector2d(20, 10);
  EXPECT_NEAR(rotated.x(), 15.0, 0.5);
  EXPECT_NEAR(rotated.y(), 16.0, 0.5);
  const Eigen::Vector2d p = local_T_machine.TransformToLocal({20, 10});
  EXPECT_NEAR(p.x(), 32.0, 0.5);
  EXPECT_NEAR(p.y(), -2.0, 0.5);
  // Independent computation: 20 cos20 - 10 sin20 = 15.373651, 20 sin20 + 10 cos20 = 16.237329.
  EXPECT_NEAR(p.x(), 17.0 + 15.373651, 1e-6);
  EXPECT_NEAR(p.y(), -18.0 + 16.237329, 1e-6);
}

TEST(Pose2, WrapAngle) {
  EXPECT_NEAR(WrapAngle(3 * kPi), -kPi, 1e-12);
  EXPECT_NEAR(WrapAngle(-0.5), -0.5, 1e-15);
  EXPECT_NEAR(WrapAngle(2 * kPi + 0.25), 0.25, 1e-12);
  EXPECT_NEAR(WrapAngle(-2 * kPi - 0.25), -0.25, 1e-12);
}

}  // namespace
}  // namespace wirepose
