// The full pose from the cables alone (full_pose_fit.h): pose -> readings ->
// pose, the covariance against Monte Carlo, the identifiability refusal.
#include "estimator/full_pose_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>

#include "estimator/cable_model.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

Eigen::VectorXd Readings3(const Layout& layout, const Pose3& pose) {
  Eigen::VectorXd r;
  PredictReadings3(layout, pose, &r);
  return r;
}

// A random pose of the reference maneuvers' region on a seam of up to 5 deg
// (ft): the machine 10 to 50 ft out, heading -30 to 90 deg.
Pose3 RandomPose(std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return Pose3(10 + 40 * u(*rng), -4 + 8 * u(*rng), -1 + 2 * u(*rng), DegToRad(-5 + 10 * u(*rng)),
               DegToRad(-5 + 10 * u(*rng)), DegToRad(-30 + 120 * u(*rng)));
}

FullPoseFitOptions DefaultLimits(const Layout& layout) {
  FullPoseFitOptions o;
  o.max_position_sigma = 200 * layout.transducers[0].sigma;  // PoseEstimatorOptions::max_dilution
  o.max_angle_sigma_rad = DegToRad(2.5);
  return o;
}

// Noise-free readings of a random full pose give that pose back, from a
// start that knows only the planar part roughly (z = roll = pitch = 0).
TEST(FullPoseFit, RoundTripOnRandomPoses) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  FullPoseFit fit;
  for (int k = 0; k < 200; ++k) {
    const Pose3 truth = RandomPose(&rng);
    Pose3 start(truth.x + 0.3 * g(rng), truth.y + 0.3 * g(rng), 0, 0, 0,
                truth.heading_rad + DegToRad(3) * g(rng));
    FitFullPose(layout, Readings3(layout, truth), all, start, FullPoseFitOptions(), &fit);
    ASSERT_TRUE(fit.converged) << k << ": " << fit.reason;
    const Pose3::Vector6d d = fit.pose.ToVector() - truth.ToVector();
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(d[j], 0.0, 1e-9) << k << " state " << j;
    EXPECT_LT(fit.chi2, 1e-12);
    EXPECT_EQ(fit.m, 10);
  }
}

// The information is the whitened Jacobian's A^T A: against central
// differences of the 3-D cable model (an independent derivative).
TEST(FullPoseFit, InformationMatchesNumericJacobian) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  const Pose3 p(27, -2, 0.4, DegToRad(2), DegToRad(-3), DegToRad(45));
  Eigen::MatrixXd Jn(layout.num_transducers(), 6);
  for (int j = 0; j < 6; ++j) {
    Pose3::Vector6d h = Pose3::Vector6d::Zero();
    h[j] = 1e-6;
    Jn.col(j) = (Readings3(layout, Pose3::FromVector(p.ToVector() + h)) -
                 Readings3(layout, Pose3::FromVector(p.ToVector() - h))) /
                2e-6;
  }
  const Matrix6d expected = Jn.transpose() * Jn / (0.0208 * 0.0208);
  const Matrix6d info = FullPoseInformation(layout, p, all);
  EXPECT_LT((info - expected).norm(), 1e-6 * expected.norm());
}

// The fit's own linearisation (rotation once per pose) is the 3-D cable
// model's: predicted readings and whitened rows against PredictReadings3.
TEST(FullPoseFit, LinearisationMatchesCableModel) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  std::mt19937_64 rng(5);
  FullPoseFit fit;
  for (int k = 0; k < 20; ++k) {
    const Pose3 p = RandomPose(&rng);
    Eigen::VectorXd r;
    Eigen::MatrixXd J;
    PredictReadings3(layout, p, &r, &J);
    // One iteration from the truth: the step is ~0 and the rows are at p.
    FullPoseFitOptions one;
    one.max_iterations = 1;
    FitFullPose(layout, r, all, p, one, &fit);
    EXPECT_LT((fit.predicted - r).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((fit.A * 0.0208 - J).cwiseAbs().maxCoeff(), 1e-9);
  }
}

// White reading noise of the layout sigmas: the fitted pose's errors have
// the reported covariance (NEES ~ chi-square with 6 dof, mean 6 and standard
// error sqrt(12 / N)) and chi2 has mean m - 6 = 4 (variance 8).
TEST(FullPoseFit, CovarianceMatchesMonteCarlo) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  const Pose3 truth(30, 1, -0.5, DegToRad(3), DegToRad(-4), DegToRad(20));
  const Eigen::VectorXd clean = Readings3(layout, truth);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const int kDraws = 3000;
  double nees = 0, chi2 = 0;
  Pose3::Vector6d sum_sq = Pose3::Vector6d::Zero();
  FullPoseFit fit;
  Matrix6d P;
  for (int k = 0; k < kDraws; ++k) {
    Eigen::VectorXd r = clean;
    for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * g(rng);
    FitFullPose(layout, r, all, truth, FullPoseFitOptions(), &fit);
    ASSERT_TRUE(fit.converged) << fit.reason;
    Pose3::Vector6d e = fit.pose.ToVector() - truth.ToVector();
    e[kPoseHeading] = WrapAngle(e[kPoseHeading]);
    nees += e.dot(fit.covariance.ldlt().solve(e)) / kDraws;
    chi2 += fit.chi2 / kDraws;
    sum_sq += e.cwiseAbs2() / kDraws;
  }
  // The CRB at the true pose (the fits' own covariances vary with their
  // errors: the roll's 1-sigma of 1.2 deg changes the heading's Jacobian).
  ASSERT_TRUE(FullPoseIdentifiable(layout, FullPoseInformation(layout, truth, all),
                                   FullPoseFitOptions(), &P, nullptr));
  const double se = std::sqrt(12.0 / kDraws);
  EXPECT_NEAR(nees, 6.0, 4 * se);
  EXPECT_NEAR(chi2, 4.0, 4 * std::sqrt(8.0 / kDraws));
  // Each state's sample variance against the CRB (relative standard error
  // sqrt(2 / N) = 2.6 pct; 4 of them).
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(sum_sq[j] / P(j, j), 1.0, 0.11) << "state " << j;
}

// Every attachment of ic9254_six_in.json at 42 in: a roll moves them all like
// a sideways shift (and a pitch like a shift along x), so the cables cannot
// determine the full pose; the refusal names the weak direction.
TEST(FullPoseFit, RefusesSixInLayoutWithReason) {
  const Layout layout = testing_util::ShippedLayout("ic9254_six_in.json");
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  FullPoseFit fit;
  const double kIn = 12.0;
  for (const Pose3& truth : {Pose3(10 * kIn, 0, 0, 0, 0, 0), Pose3(30 * kIn, 0, 0, 0, 0, 0),
                             Pose3(27 * kIn, -2 * kIn, 0, 0, 0, DegToRad(45)),
                             Pose3(40 * kIn, -4 * kIn, 0, 0, 0, DegToRad(90))}) {
    FitFullPose(layout, Readings3(layout, truth), all, truth, DefaultLimits(layout), &fit);
    EXPECT_FALSE(fit.identifiable) << truth.x;
    EXPECT_NE(fit.reason.find("full pose not identifiable"), std::string::npos) << fit.reason;
    EXPECT_NE(fit.reason.find("weak direction"), std::string::npos) << fit.reason;
    // The CRB itself says so (independent of the fit): some angle's 1-sigma
    // beyond 2.5 deg or the information singular.
    Matrix6d P;
    EXPECT_FALSE(FullPoseIdentifiable(layout, FullPoseInformation(layout, truth, all),
                                      DefaultLimits(layout), &P, nullptr));
  }
  // Where it is merely weak (not singular) the reason names the angle, and
  // the weak direction mixes it with a shift.
  const Pose3 weak(27 * kIn, -2 * kIn, 0, 0, 0, DegToRad(45));
  FitFullPose(layout, Readings3(layout, weak), all, weak, DefaultLimits(layout), &fit);
  EXPECT_NE(fit.reason.find("roll sigma"), std::string::npos) << fit.reason;
}

// The ten-cable 3-D layout determines the full pose along both reference
// maneuvers within the estimator's default limits.
TEST(FullPoseFit, TenCableLayoutIdentifiableAlongManeuvers) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  const std::vector<uint8_t> all(layout.num_transducers(), 1);
  for (int k = 0; k <= 20; ++k) {
    const double s = k / 20.0;
    for (const Pose3& p : {Pose3(10 + 40 * s, 0, 0, 0, 0, 0),
                           Pose3(14 + 26 * s, -4 * s, 0, 0, 0, DegToRad(90 * s))}) {
      std::string reason;
      EXPECT_TRUE(FullPoseIdentifiable(layout, FullPoseInformation(layout, p, all),
                                       DefaultLimits(layout), nullptr, &reason))
          << p.x << " " << p.y << ": " << reason;
    }
  }
}

TEST(FullPoseFit, TooFewOrBadReadings) {
  const Layout layout = testing_util::ShippedLayout("ic9254_ten_3d.json");
  const Pose3 truth(30, 0, 0, 0, 0, 0);
  Eigen::VectorXd r = Readings3(layout, truth);
  std::vector<uint8_t> used(layout.num_transducers(), 1);
  used[0] = used[1] = used[2] = used[3] = used[4] = 0;
  FullPoseFit fit;
  FitFullPose(layout, r, used, truth, FullPoseFitOptions(), &fit);
  EXPECT_FALSE(fit.converged);
  EXPECT_EQ(fit.reason, "only 5 usable readings (6 needed for the full pose)");
  used.assign(layout.num_transducers(), 1);
  r[4] = std::numeric_limits<double>::quiet_NaN();
  FitFullPose(layout, r, used, truth, FullPoseFitOptions(), &fit);
  EXPECT_FALSE(fit.converged);
  EXPECT_FALSE(fit.reason.empty());
  // Without the NaN cable: nine cables still fix the pose.
  used[4] = 0;
  FitFullPose(layout, r, used, truth, FullPoseFitOptions(), &fit);
  EXPECT_TRUE(fit.converged) << fit.reason;
  EXPECT_EQ(fit.m, 9);
}

}  // namespace
}  // namespace wirepose
