#include "estimator/calibration_uncertainty.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/protection_level.h"
#include "estimator/robust_fit.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// The nominal layout with a fifth cable (a third anchor low on the floor, a
// third attachment forward) and non-trivial zero lengths and scales, so that
// every column of B is exercised.
Layout FiveCables() {
  Layout l = testing_util::NominalLayout();
  l.anchors.push_back({"A3", Eigen::Vector3d(-3, 0.5, 1.0)});
  l.attachments.push_back({"M11", Eigen::Vector3d(12, 1.0, 2.0)});
  Transducer t = l.transducers[0];
  t.id = "T5";
  t.anchor = 2;
  t.attachment = 2;
  l.transducers.push_back(t);
  for (int i = 0; i < l.num_transducers(); ++i) {
    l.transducers[i].zero_length = 0.3 + 0.1 * i;
    l.transducers[i].scale = 1.0 + 0.002 * (i - 2);
  }
  return l;
}

// Every parameter kind of the layout.
std::vector<LayoutParameter> AllParameters(const Layout& l) {
  std::vector<LayoutParameter> p;
  for (int a = 0; a < static_cast<int>(l.anchors.size()); ++a)
    for (int k = 0; k < 3; ++k) p.push_back({LayoutParameter::Kind::kAnchor, a, k});
  for (int b = 0; b < static_cast<int>(l.attachments.size()); ++b)
    for (int k = 0; k < 3; ++k) p.push_back({LayoutParameter::Kind::kAttachment, b, k});
  for (int i = 0; i < l.num_transducers(); ++i) {
    p.push_back({LayoutParameter::Kind::kZeroLength, i, 0});
    p.push_back({LayoutParameter::Kind::kScale, i, 0});
  }
  return p;
}

// A random symmetric positive definite matrix with standard deviations about
// `sd` and correlations.
Eigen::MatrixXd RandomCovariance(int p, double sd, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(p, p);
  for (int i = 0; i < p; ++i)
    for (int j = 0; j <= i; ++j) L(i, j) = (i == j ? 1.0 : 0.3) * n01(rng) * sd;
  for (int i = 0; i < p; ++i) L(i, i) = std::fabs(L(i, i)) + 0.5 * sd;
  return L * L.transpose();
}

// RandomCovariance(p, 0.01, seed) over `params` (~0.01 ft), with the scales'
// rows and columns shrunk to ~1e-4 (0.01 of a scale would be large).
Eigen::MatrixXd TestCovariance(const std::vector<LayoutParameter>& params, unsigned seed) {
  const int p = static_cast<int>(params.size());
  Eigen::VectorXd unit = Eigen::VectorXd::Ones(p);
  for (int j = 0; j < p; ++j)
    if (params[j].kind == LayoutParameter::Kind::kScale) unit[j] = 0.01;
  return unit.asDiagonal() * RandomCovariance(p, 0.01, seed) * unit.asDiagonal();
}

// The installation's true layout: `l` (the calibrated numbers) less an error
// L z, z ~ N(0, I) drawn from `rng` (error = calibrated - true).
Layout Installed(const Layout& l, const std::vector<LayoutParameter>& params,
                 const Eigen::MatrixXd& L, std::mt19937* rng) {
  std::normal_distribution<double> n01(0, 1);
  const int p = static_cast<int>(params.size());
  Eigen::VectorXd z(p);
  for (int j = 0; j < p; ++j) z[j] = n01(*rng);
  const Eigen::VectorXd error = L * z;
  Layout truth = l;
  for (int j = 0; j < p; ++j)
    SetLayoutParameter(params[j], GetLayoutParameter(l, params[j]) - error[j], &truth);
  return truth;
}

Layout WithCovariance(Layout l, const std::vector<LayoutParameter>& p, const Eigen::MatrixXd& P) {
  CalibrationCovariance c;
  for (const LayoutParameter& q : p) c.parameters.push_back(LayoutParameterName(l, q));
  c.matrix = P;
  l.calibration_covariance = c;
  return l;
}

// B against central differences of PredictReadings.
TEST(CalibrationUncertainty, ReadingJacobianMatchesNumericDifferences) {
  const Layout l = FiveCables();
  const std::vector<LayoutParameter> params = AllParameters(l);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(10, 40), uy(-5, 5), uh(-0.5, 1.5);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose2 pose(ux(rng), uy(rng), uh(rng));
    Eigen::MatrixXd B;
    ReadingParameterJacobian(l, pose, params, &B);
    ASSERT_EQ(B.rows(), 5);
    ASSERT_EQ(B.cols(), static_cast<Eigen::Index>(params.size()));
    for (size_t j = 0; j < params.size(); ++j) {
      const double h = 1e-6;
      Layout plus = l, minus = l;
      SetLayoutParameter(params[j], GetLayoutParameter(l, params[j]) + h, &plus);
      SetLayoutParameter(params[j], GetLayoutParameter(l, params[j]) - h, &minus);
      Eigen::VectorXd rp, rm;
      PredictReadings(plus, pose, &rp);
      PredictReadings(minus, pose, &rm);
      const Eigen::VectorXd numeric = (rp - rm) / (2 * h);
      for (int i = 0; i < 5; ++i)
        EXPECT_NEAR(B(i, static_cast<Eigen::Index>(j)), numeric[i], 1e-7)
            << LayoutParameterName(l, params[j]) << " cable " << i;
    }
  }
}

// G against the fit itself: the pose a least-squares fit (robust_fit.h)
// returns from exact readings of a slightly different layout.
TEST(CalibrationUncertainty, GainMatchesRefitsOfPerturbedLayouts) {
  const Layout l = FiveCables();
  const std::vector<LayoutParameter> params = AllParameters(l);
  const Layout with =
      WithCovariance(l, params, Eigen::MatrixXd::Identity(params.size(), params.size()));
  CalibrationUncertainty cal(with);
  const Pose2 pose(24, 2, 0.6);
  std::vector<uint8_t> used(5, 1);
  used[1] = 0;  // four cables: the gain of the set actually used
  Eigen::Matrix3d P;
  Eigen::MatrixXd G;
  ASSERT_TRUE(cal.PoseCovariance(pose, used, nullptr, &P, &G));
  RobustFit fit(l);
  RobustFit::Options o;
  o.max_iterations = 50;
  for (size_t j = 0; j < params.size(); ++j) {
    const double h = 1e-5;
    // The true layout differs by +h: fitting its readings with `l` (whose
    // error dParams = calibrated - true is -h) moves the pose by G (-h).
    Layout truth = l;
    SetLayoutParameter(params[j], GetLayoutParameter(l, params[j]) + h, &truth);
    Eigen::VectorXd readings;
    PredictReadings(truth, pose, &readings);
    const RobustFit::Result r = fit.Solve(readings, used, pose, o);
    ASSERT_TRUE(r.ok);
    const Eigen::Vector3d d_pose(r.pose.x - pose.x, r.pose.y - pose.y,
                                 WrapAngle(r.pose.heading_rad - pose.heading_rad));
    const Eigen::Vector3d predicted = G.col(static_cast<Eigen::Index>(j)) * (-h);
    // Linear in h: the second-order rest is ~h relative.
    EXPECT_NEAR((d_pose - predicted).norm(), 0.0, 1e-3 * predicted.norm() + 1e-11)
        << LayoutParameterName(l, params[j]) << ": refit " << d_pose.transpose() << " gain "
        << predicted.transpose();
  }
}

// Monte Carlo: calibration errors drawn from P_params, the true layout =
// calibrated + error, exact readings of the truth fitted with the calibrated
// layout; the scatter of the fitted poses about the truth must be P_cal.
TEST(CalibrationUncertainty, AddedCovarianceMatchesTheScatterOfFits) {
  const Layout l = FiveCables();
  const std::vector<LayoutParameter> params = AllParameters(l);
  const Eigen::MatrixXd P = TestCovariance(params, 11);
  CalibrationUncertainty cal(WithCovariance(l, params, P));
  const Eigen::MatrixXd L = P.llt().matrixL();
  RobustFit fit(l);
  RobustFit::Options o;
  o.max_iterations = 50;
  std::mt19937 rng(5);
  for (const Pose2& pose : {Pose2(15, 0, 0.1), Pose2(38, 6, 1.4)}) {
    const std::vector<uint8_t> used(5, 1);
    Eigen::Matrix3d P_cal;
    ASSERT_TRUE(cal.PoseCovariance(pose, used, nullptr, &P_cal));
    constexpr int kDraws = 4000;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int k = 0; k < kDraws; ++k) {
      Eigen::VectorXd readings;
      PredictReadings(Installed(l, params, L, &rng), pose, &readings);
      const RobustFit::Result r = fit.Solve(readings, used, pose, o);
      ASSERT_TRUE(r.ok);
      const Eigen::Vector3d e(r.pose.x - pose.x, r.pose.y - pose.y,
                              WrapAngle(r.pose.heading_rad - pose.heading_rad));
      scatter += e * e.transpose();
    }
    scatter /= kDraws;
    // Sampling error of a variance from 4000 draws: ~2.2 pct (sqrt(2 / n));
    // linearisation adds less at these sizes.
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(std::sqrt(scatter(i, i) / P_cal(i, i)), 1.0, 0.05) << "coordinate " << i;
      for (int j = 0; j < i; ++j) {
        const double rho_mc = scatter(i, j) / std::sqrt(scatter(i, i) * scatter(j, j));
        const double rho = P_cal(i, j) / std::sqrt(P_cal(i, i) * P_cal(j, j));
        EXPECT_NEAR(rho_mc, rho, 0.05) << i << "," << j;
      }
    }
  }
}

// What the calibration's error leaves in the fit's residuals: with exact
// readings of the true layout, the calibrated layout's fit has chi-square
// (I - H) B_w dParams squared, whose mean over dParams ~ N(0, P_params) is
// tr(S). Four cables (1 dof): S has one eigenvalue, so the mean chi-square is
// lambda_max itself; five cables (2 dof): between lambda_max and 2 lambda_max.
TEST(CalibrationUncertainty, ResidualVarianceMatchesTheChiSquareOfFits) {
  for (int cables : {4, 5}) {
    Layout l = FiveCables();
    if (cables == 4) l.transducers.pop_back();
    const std::vector<LayoutParameter> params = AllParameters(l);
    const Eigen::MatrixXd P = TestCovariance(params, 13);
    CalibrationUncertainty cal(WithCovariance(l, params, P));
    const Eigen::MatrixXd L = P.llt().matrixL();
    RobustFit fit(l);
    RobustFit::Options o;
    o.max_iterations = 50;
    std::mt19937 rng(7);
    for (const Pose2& pose : {Pose2(15, 0, 0.1), Pose2(38, 6, 1.4)}) {
      const std::vector<uint8_t> used(cables, 1);
      const double lambda = cal.ResidualVarianceMax(pose, used);
      ASSERT_GT(lambda, 0.0);
      constexpr int kDraws = 4000;
      double mean_chi2 = 0;
      for (int k = 0; k < kDraws; ++k) {
        Eigen::VectorXd readings;
        PredictReadings(Installed(l, params, L, &rng), pose, &readings);
        const RobustFit::Result r = fit.Solve(readings, used, pose, o);
        ASSERT_TRUE(r.ok);
        mean_chi2 += r.chi2 / kDraws;
      }
      // A chi-square-like mean from 4000 draws: sqrt(2 / n) = 2.2 pct (1 dof).
      if (cables == 4) {
        EXPECT_NEAR(mean_chi2 / lambda, 1.0, 0.08) << "pose " << pose.x;
      } else {
        EXPECT_GT(mean_chi2 / lambda, 1.0 - 0.08) << "pose " << pose.x;
        EXPECT_LT(mean_chi2 / lambda, 2.0 + 0.16) << "pose " << pose.x;
      }
    }
  }
  // No covariance, or cables that do not fix the pose: nothing.
  CalibrationUncertainty none(testing_util::NominalLayout());
  EXPECT_EQ(none.ResidualVarianceMax(Pose2(15, 0, 0), std::vector<uint8_t>(4, 1)), 0.0);
}

TEST(CalibrationUncertainty, TimeOffsetMovesThePoseAlongItsVelocity) {
  Layout l = testing_util::NominalLayout();
  l = WithCovariance(l, {{LayoutParameter::Kind::kTimeOffset, -1, 0}},
                     Eigen::MatrixXd::Constant(1, 1, 0.01 * 0.01));  // 10 ms
  CalibrationUncertainty cal(l);
  const std::vector<uint8_t> used(4, 1);
  Eigen::Matrix3d P;
  ASSERT_TRUE(cal.PoseCovariance(Pose2(20, 0, 0), used, nullptr, &P));
  EXPECT_EQ(P.norm(), 0.0);  // standing still: no effect
  const Eigen::Vector3d v(0.5, -0.2, 0.05);
  ASSERT_TRUE(cal.PoseCovariance(Pose2(20, 0, 0), used, &v, &P));
  EXPECT_NEAR(P(0, 0), 0.5 * 0.5 * 1e-4, 1e-15);
  EXPECT_NEAR(P(0, 1), -0.5 * 0.2 * 1e-4, 1e-15);
  EXPECT_NEAR(P(2, 2), 0.05 * 0.05 * 1e-4, 1e-15);
}

TEST(CalibrationUncertainty, NoCovarianceNoRegionNoEffect) {
  CalibrationUncertainty cal(testing_util::NominalLayout());
  EXPECT_FALSE(cal.has_covariance());
  EXPECT_FALSE(cal.has_region());
  EXPECT_FALSE(cal.Outside(Pose2(1e6, 0, 0)));
  Eigen::Matrix3d P;
  EXPECT_TRUE(cal.PoseCovariance(Pose2(20, 0, 0.2), std::vector<uint8_t>(4, 1), nullptr, &P));
  EXPECT_EQ(P.norm(), 0.0);
  // Two cables cannot fix a pose: refused.
  std::vector<uint8_t> two = {1, 1, 0, 0};
  EXPECT_FALSE(cal.PoseCovariance(Pose2(20, 0, 0.2), two, nullptr, &P));
}

TEST(CalibrationUncertainty, RegionHullAndHeadingArc) {
  CalibrationRegion r;
  r.hull = {{0, 0}, {10, 0}, {10, 4}, {0, 4}};  // counter-clockwise
  r.heading_from_deg = -20;
  r.heading_to_deg = 30;
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(0))));
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(10, 4, DegToRad(30))));  // on the boundary
  EXPECT_TRUE(OutsideCalibrationRegion(r, Pose2(11, 2, 0)));
  EXPECT_TRUE(OutsideCalibrationRegion(r, Pose2(5, -0.5, 0)));
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, -0.5, 0), 0.6));  // within the tolerance
  EXPECT_NEAR(DistanceOutsideHull(r.hull, {13, 8}), 5.0, 1e-12);      // 3-4-5 from the corner
  EXPECT_TRUE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(31))));
  EXPECT_TRUE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(-21))));
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(-21)), 0, 2.0));
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(30 - 360))));  // same heading
  // An arc across +-180: from 170 to 200 (= -160).
  r.heading_from_deg = 170;
  r.heading_to_deg = 200;
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(-170))));
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(179))));
  EXPECT_TRUE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(0))));
  r.heading_from_deg = -180;
  r.heading_to_deg = 180;
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(5, 2, DegToRad(123))));
  // A single calibration pose: a point.
  r.hull = {{3, 3}};
  EXPECT_TRUE(OutsideCalibrationRegion(r, Pose2(3.2, 3, 0)));
  EXPECT_FALSE(OutsideCalibrationRegion(r, Pose2(3.2, 3, 0), 0.25));
}

// The protection-level multipliers are protection_level.h's.
TEST(CalibrationUncertainty, ProtectionTermsUseTheEstimatorsMultipliers) {
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  P(0, 0) = 4e-4;
  P(1, 1) = 1e-4;
  P(2, 2) = 9e-6;
  const ProtectionLevel pl(1e-4, 1e-7, 24);
  for (int n : {4, 5, 24}) {
    const CalibrationProtectionTerms t = CalibrationProtection(P, n, 1e-7);
    EXPECT_NEAR(t.position, pl.k_md(n) * 0.02, 1e-12) << n;
    // K1 = Q^-1(1e-7 / (2 (n + 1))) = Q^-1(1e-8) = 5.612 for n = 4 (normal table).
    if (n == 4) {
      EXPECT_NEAR(t.heading_rad / 3e-3, 5.612, 0.001);
    }
  }
}

}  // namespace
}  // namespace wirepose
