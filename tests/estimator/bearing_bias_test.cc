// The bearing bias of an attachment (layout.h, cable_model.h): its definition
// by hand, the analytic derivatives against central differences, the
// layout file's key and its refusals, the fit's pose -> readings -> pose with
// it, and the calibration Jacobian's columns.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/calibration_uncertainty.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "estimator/reading_checks.h"
#include "estimator/robust_fit.h"
#include "tests/estimator/room_layout.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::RoomLayout;
using testing_util::WithoutBias;

// By hand: an attachment at the machine's origin, the anchor at a known
// bearing psi in the machine frame: B = c2 cos 2psi + s2 sin 2psi.
TEST(BearingBias, DefinitionByHand) {
  const double bias[2] = {0.03, -0.02};
  const double attachment[3] = {0.0, 0.0, 0.0};
  for (double heading_deg : {0.0, 30.0, -135.0}) {
    for (double psi_deg : {0.0, 45.0, 90.0, 135.0, -60.0}) {
      const double h = DegToRad(heading_deg), psi = DegToRad(psi_deg);
      const double pose[3] = {1.0, -2.0, h};
      const double anchor[3] = {1.0 + 4.0 * std::cos(h + psi), -2.0 + 4.0 * std::sin(h + psi), 1.0};
      const double expected = 0.03 * std::cos(2 * psi) - 0.02 * std::sin(2 * psi);
      EXPECT_NEAR(BearingBias<double>(pose, anchor, attachment, bias), expected, 1e-15)
          << heading_deg << " " << psi_deg;
      // The double version, from the horizontal vector.
      EXPECT_NEAR(AddBearingBias(Eigen::Vector2d(0.03, -0.02), anchor[0] - 1.0, anchor[1] + 2.0,
                                 std::cos(h), std::sin(h), 0.0, 0.0, nullptr),
                  expected, 1e-15);
    }
  }
  // Straight overhead (no horizontal direction): 0.
  const double pose[3] = {0.0, 0.0, 0.3}, above[3] = {0.0, 0.0, 2.0};
  EXPECT_EQ(BearingBias<double>(pose, above, attachment, bias), 0.0);
}

// The modelled distance of a transducer (CableDistance(layout, ...)): value
// against the template, Jacobian against central differences.
TEST(BearingBias, DistanceJacobianMatchesNumericDifferentiation) {
  const Layout layout = RoomLayout();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2.5, 2.5), h(-kPi, kPi);
  for (int trial = 0; trial < 200; ++trial) {
    const Pose2 pose(u(rng), u(rng), h(rng));
    for (int i = 0; i < layout.num_transducers(); ++i) {
      Eigen::RowVector3d J;
      const double d = CableDistance(layout, i, pose, &J);
      const Attachment& m = layout.attachments[layout.transducers[i].attachment];
      const double p[3] = {pose.x, pose.y, pose.heading_rad};
      const double d_template =
          CableDistance<double>(p, layout.AnchorOf(i).data(), m.xyz_machine.data()) +
          BearingBias<double>(p, layout.AnchorOf(i).data(), m.xyz_machine.data(),
                              m.bearing_bias.data());
      EXPECT_NEAR(d, d_template, 1e-13);
      const double step = 1e-6;
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d vp = pose.ToVector(), vm = pose.ToVector();
        vp[k] += step;
        vm[k] -= step;
        const double numeric = (CableDistance(layout, i, Pose2::FromVector(vp)) -
                                CableDistance(layout, i, Pose2::FromVector(vm))) /
                               (2 * step);
        EXPECT_NEAR(J[k], numeric, 1e-7) << trial << " " << i << " " << k;
      }
    }
  }
}

// AddBearingBias's Hessian (what the fit's Newton polish uses) against
// central differences of its Jacobian, at random geometry.
TEST(BearingBias, HessianMatchesNumericDifferentiationOfTheJacobian) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-3, 3), h(-kPi, kPi), small(-0.3, 0.3);
  const Eigen::Vector2d bias(0.02, -0.035);
  auto jacobian = [&](const Eigen::Vector3d& pose, const Eigen::Vector2d& anchor,
                      const Eigen::Vector2d& b, double* J, double* H) {
    const double c = std::cos(pose[2]), s = std::sin(pose[2]);
    const double qx = pose[0] + c * b[0] - s * b[1], qy = pose[1] + s * b[0] + c * b[1];
    J[0] = J[1] = J[2] = 0.0;
    if (H != nullptr)
      for (int q = 0; q < 6; ++q) H[q] = 0.0;
    return AddBearingBias(bias, anchor[0] - qx, anchor[1] - qy, c, s, -s * b[0] - c * b[1],
                          c * b[0] - s * b[1], J, H);
  };
  const int kk[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Vector3d pose(u(rng), u(rng), h(rng));
    const Eigen::Vector2d anchor(u(rng) + 4.0, u(rng)), b(small(rng), small(rng));
    double J[3], H[6];
    jacobian(pose, anchor, b, J, H);
    const double step = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d vp = pose, vm = pose;
      vp[k] += step;
      vm[k] -= step;
      double Jp[3], Jm[3];
      const double Bp = jacobian(vp, anchor, b, Jp, nullptr);
      const double Bm = jacobian(vm, anchor, b, Jm, nullptr);
      EXPECT_NEAR(J[k], (Bp - Bm) / (2 * step), 1e-8) << trial << " " << k;
      for (int q = 0; q < 6; ++q) {
        if (kk[q][0] != k) continue;
        const int l = kk[q][1];
        EXPECT_NEAR(H[q], (Jp[l] - Jm[l]) / (2 * step), 1e-6) << trial << " " << q;
      }
    }
  }
}

// Planar Pose3: the full-pose distances are the planar ones bit for bit,
// bias included; tilted, their Jacobian (six columns) matches central
// differences.
TEST(BearingBias, FullPoseDistancesAgreeAndDifferentiate) {
  const Layout layout = RoomLayout();
  const Pose2 planar(0.4, -1.1, 2.0);
  Eigen::VectorXd d2, d3;
  Eigen::MatrixXd J2, J3;
  PredictDistances(layout, planar, &d2, &J2);
  PredictDistances3(layout, Pose3(planar), &d3, &J3);
  for (int i = 0; i < layout.num_transducers(); ++i) EXPECT_EQ(d2[i], d3[i]) << i;
  const Pose3 tilted(0.4, -1.1, 0.02, DegToRad(4), DegToRad(-3), 2.0);
  PredictDistances3(layout, tilted, &d3, &J3);
  const double step = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> vp = tilted.ToVector(), vm = tilted.ToVector();
    vp[k] += step;
    vm[k] -= step;
    Eigen::VectorXd dp, dm;
    PredictDistances3(layout, Pose3::FromVector(vp), &dp);
    PredictDistances3(layout, Pose3::FromVector(vm), &dm);
    for (int i = 0; i < layout.num_transducers(); ++i)
      EXPECT_NEAR(J3(i, k), (dp[i] - dm[i]) / (2 * step), 1e-7) << i << " " << k;
  }
}

// Property: pose -> readings (with the biases) -> pose through the fit; the
// same readings fitted without the biases miss the pose, the heading most.
TEST(BearingBias, FitRecoversThePoseOnlyWithTheBias) {
  const Layout layout = RoomLayout();
  const Layout bare = WithoutBias(layout);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-2.5, 2.5), h(-kPi, kPi);
  RobustFit fit(layout), fit_bare(bare);
  RobustFit::Options o;
  o.max_iterations = 50;
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  double worst_bare_heading = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const Pose2 truth(u(rng), u(rng), h(rng));
    Eigen::VectorXd readings;
    PredictReadings(layout, truth, &readings);
    const Pose2 start(truth.x + 0.2, truth.y - 0.1, truth.heading_rad + DegToRad(10));
    const RobustFit::Result r = fit.Solve(readings, all, start, o);
    ASSERT_TRUE(r.ok);
    EXPECT_NEAR(r.pose.x, truth.x, 1e-9);
    EXPECT_NEAR(r.pose.y, truth.y, 1e-9);
    EXPECT_NEAR(WrapAngle(r.pose.heading_rad - truth.heading_rad), 0.0, 1e-9);
    EXPECT_LT(fit.Chi2(readings, all, r.pose), 1e-12);
    const RobustFit::Result b = fit_bare.Solve(readings, all, start, o);
    ASSERT_TRUE(b.ok);
    worst_bare_heading = std::max(
        worst_bare_heading, std::abs(RadToDeg(WrapAngle(b.pose.heading_rad - truth.heading_rad))));
  }
  // Biases of 3-4 cm on tags 0.3 m apart: degrees of heading.
  EXPECT_GT(worst_bare_heading, 1.0);
}

// The file: written, read back equal; refused when malformed, not finite,
// or with an inclinometer; the covariance names its terms.
TEST(BearingBias, LayoutFileRoundTripAndRefusals) {
  const Layout layout = RoomLayout();
  ASSERT_TRUE(ValidateLayout(layout, "room").ok());
  const std::string text = LayoutToJson(layout);
  EXPECT_NE(text.find("\"bearing_bias\": [0.012, -0.032]"), std::string::npos) << text;
  Layout back;
  ASSERT_TRUE(ParseLayoutJson(text, "round trip", &back).ok());
  for (size_t b = 0; b < layout.attachments.size(); ++b)
    EXPECT_EQ(back.attachments[b].bearing_bias, layout.attachments[b].bearing_bias);
  // Without a bias the key is not written (files of today stay as they are).
  EXPECT_EQ(LayoutToJson(WithoutBias(layout)).find("bearing_bias"), std::string::npos);

  auto refusal = [&](const std::string& from, const std::string& to) {
    std::string bad = text;
    const size_t at = bad.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    bad.replace(at, from.size(), to);
    Layout l;
    const Status s = ParseLayoutJson(bad, "bad.json", &l);
    EXPECT_FALSE(s.ok()) << to;
    return s.message();
  };
  EXPECT_NE(refusal("[0.012, -0.032]", "[0.012]").find("attachments[0].bearing_bias"),
            std::string::npos);
  EXPECT_NE(refusal("[0.012, -0.032]", "[0.012, \"x\"]").find("attachments[0].bearing_bias"),
            std::string::npos);
  refusal("[0.012, -0.032]", "[0.012, 1e999]");  // the JSON reader's own overflow error
  Layout not_finite = layout;
  not_finite.attachments[0].bearing_bias[1] = std::nan("");
  EXPECT_EQ(ValidateLayout(not_finite, "nan").message(),
            "nan: attachments[0].bearing_bias: must be finite");
  Layout huge = layout;
  huge.attachments[2].bearing_bias = Eigen::Vector2d(12.0, 9.0);  // 15 m: the longest range
  EXPECT_TRUE(ValidateLayout(huge, "huge").ok());
  huge.attachments[2].bearing_bias = Eigen::Vector2d(12.0, 9.5);
  EXPECT_NE(ValidateLayout(huge, "huge")
                .message()
                .find("attachments[2].bearing_bias: amplitude 15.31 is larger than the longest "
                      "range (15 m)"),
            std::string::npos)
      << ValidateLayout(huge, "huge").message();
  Layout inclined = layout;
  inclined.inclinometer = Inclinometer();
  const Status s = ValidateLayout(inclined, "inclined");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("attachments[0].bearing_bias: not with an inclinometer"),
            std::string::npos)
      << s.message();

  LayoutParameter p;
  ASSERT_TRUE(ParseLayoutParameterName(layout, "attachments[t2].bearing_s2", &p));
  EXPECT_EQ(p.kind, LayoutParameter::Kind::kBearingBias);
  EXPECT_EQ(p.index, 2);
  EXPECT_EQ(p.axis, 1);
  EXPECT_EQ(LayoutParameterName(layout, p), "attachments[t2].bearing_s2");
  EXPECT_EQ(GetLayoutParameter(layout, p), -0.018);
  EXPECT_FALSE(ParseLayoutParameterName(layout, "attachments[t9].bearing_s2", &p));
}

// d reading / d parameter for the covariance's propagation: every column
// (anchor, attachment and bias terms, zero length, scale) against central
// differences of PredictReadings.
TEST(BearingBias, ReadingParameterJacobianMatchesNumericDifferentiation) {
  Layout layout = RoomLayout();
  layout.transducers[4].scale = 0.98;
  layout.transducers[4].zero_length = 0.03;
  std::vector<LayoutParameter> params;
  for (int axis = 0; axis < 3; ++axis) {
    params.push_back({LayoutParameter::Kind::kAnchor, 1, axis});
    params.push_back({LayoutParameter::Kind::kAttachment, 1, axis});
  }
  params.push_back({LayoutParameter::Kind::kBearingBias, 1, 0});
  params.push_back({LayoutParameter::Kind::kBearingBias, 1, 1});
  params.push_back({LayoutParameter::Kind::kZeroLength, 4, 0});
  params.push_back({LayoutParameter::Kind::kScale, 4, 0});
  const Pose2 pose(0.7, -0.4, 1.2);
  Eigen::MatrixXd B;
  ReadingParameterJacobian(layout, pose, params, &B);
  const double step = 1e-7;
  for (size_t j = 0; j < params.size(); ++j) {
    Layout lp = layout, lm = layout;
    const double v = GetLayoutParameter(layout, params[j]);
    SetLayoutParameter(params[j], v + step, &lp);
    SetLayoutParameter(params[j], v - step, &lm);
    Eigen::VectorXd rp, rm;
    PredictReadings(lp, pose, &rp);
    PredictReadings(lm, pose, &rm);
    for (int i = 0; i < layout.num_transducers(); ++i)
      EXPECT_NEAR(B(i, j), (rp[i] - rm[i]) / (2 * step), 1e-7)
          << LayoutParameterName(layout, params[j]) << " " << layout.transducers[i].id;
  }
}

// The rate check's bound covers the bias's change: a machine turning in place
// at the yaw-rate limit (speed limit 0, margin 1, no noise allowance) never
// fails it, bias included; the bound without the bias's share is exceeded
// by some cable, so the share is needed.
TEST(BearingBias, RateCheckAllowsForTheBiasChange) {
  Layout layout = RoomLayout();
  for (Transducer& t : layout.transducers) t.sigma = 1e-9;
  ReadingCheckLimits limits;
  limits.max_speed = 0.0;
  limits.max_yaw_rate_rad_per_s = DegToRad(30.0);
  limits.rate_margin = 1.0;
  limits.rate_tolerance_sigmas = 0.0;
  const ReadingChecker checker(layout, limits);
  const double dt = 0.01;
  double worst_without_share = 0.0;  // largest change over the bound without the bias's share
  Eigen::VectorXd last, now;
  for (int k = 0; k <= 1200; ++k) {
    const Pose2 pose(0.5, -0.8, DegToRad(-180.0 + 0.3 * k));  // 30 deg/s at dt
    PredictReadings(layout, pose, &now);
    if (k > 0) {
      for (int i = 0; i < layout.num_transducers(); ++i) {
        ASSERT_EQ(checker.Check(i, now[i], last[i], dt), ReadingCheck::kPass) << k << " " << i;
        worst_without_share =
            std::max(worst_without_share, std::abs(now[i] - last[i]) / (checker.MaxRate(i) * dt));
      }
    }
    last = now;
  }
  EXPECT_GT(worst_without_share, 1.05);
}

// The full-pose path does not model the bias: refused, not ignored.
TEST(BearingBias, FullPoseFromCablesRefusesIt) {
  PoseEstimatorOptions o;
  o.full_pose_from_cables = true;
  PoseEstimator estimator(RoomLayout(), o);
  EXPECT_FALSE(estimator.status().ok());
  EXPECT_NE(estimator.status().message().find("bearing_bias"), std::string::npos)
      << estimator.status().message();
}

}  // namespace
}  // namespace wirepose
