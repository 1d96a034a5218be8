// Cable fit stage (estimator/internal/cable_fit.h): the linearisation every
// fit carries, the least-squares fits of a cable set (with and without a
// prior), Baarda's w and the predictive residual, and the snapshot fit.
//
// Expected values are computed here independently: Jacobians by central
// differences of cable_model.h's PredictReadings, covariances and projectors
// from those Jacobians with Eigen, the linear-regression identities of the
// residuals (trace of the projector = m - 3; a left-out cable's predictive
// residual equals its w in the fit that used it).
#include "estimator/internal/cable_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/internal/thresholds.h"
#include "estimator/pose_estimator.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace internal {
namespace {

using testing_util::FiveCableLayout;
using testing_util::NoisyReadings;
using testing_util::NominalLayout;
using testing_util::TrueReadings;

std::vector<uint8_t> All(int n) { return std::vector<uint8_t>(n, 1); }
std::vector<uint8_t> Without(int n, int k) {
  std::vector<uint8_t> u(n, 1);
  u[k] = 0;
  return u;
}
int Count(const std::vector<uint8_t>& u) {
  int m = 0;
  for (uint8_t b : u) m += b ? 1 : 0;
  return m;
}

// d reading / d pose by central differences of PredictReadings (n x 3).
Eigen::MatrixXd NumericJacobian(const Layout& layout, const Pose2& pose) {
  const int n = layout.num_transducers();
  Eigen::MatrixXd J(n, 3);
  const double h[3] = {1e-6, 1e-6, 1e-7};
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d p = pose.ToVector(), q = pose.ToVector();
    p[k] += h[k];
    q[k] -= h[k];
    Eigen::VectorXd rp, rq;
    PredictReadings(layout, Pose2::FromVector(p), &rp);
    PredictReadings(layout, Pose2::FromVector(q), &rq);
    J.col(k) = (rp - rq) / (2 * h[k]);
  }
  return J;
}

// Whitened numeric Jacobian rows of the cables in `used` (m x 3).
Eigen::MatrixXd WhitenedRows(const Layout& layout, const Pose2& pose,
                             const std::vector<uint8_t>& used) {
  const Eigen::MatrixXd J = NumericJacobian(layout, pose);
  Eigen::MatrixXd A(Count(used), 3);
  int r = 0;
  for (int i = 0; i < layout.num_transducers(); ++i)
    if (used[i]) A.row(r++) = J.row(i) / layout.transducers[i].sigma;
  return A;
}

// Layouts with zero lengths and scales that are not 0 / 1, so the reading
// model's every term is exercised.
Layout ScaledFiveCableLayout() {
  Layout layout = FiveCableLayout();
  for (int i = 0; i < layout.num_transducers(); ++i) {
    layout.transducers[i].zero_length = 0.5 + 0.25 * i;
    layout.transducers[i].scale = 1.0 + 0.002 * (i - 2);
  }
  return layout;
}

TEST(CableFit, LinearizationRowsMatchCentralDifferences) {
  std::mt19937 rng(3);
  std::vector<Layout> layouts = {NominalLayout(), FiveCableLayout(), ScaledFiveCableLayout()};
  for (int m : {4, 6, 8}) layouts.push_back(testing_util::RandomLayout(m, &rng));
  const PoseEstimatorOptions options;
  int checked = 0;
  for (const Layout& layout : layouts) {
    const int n = layout.num_transducers();
    CableFitter fitter(layout, options);
    Linearization lin;
    lin.Resize(n);
    for (int trial = 0; trial < 10; ++trial) {
      const Pose2 pose = testing_util::RandomPose(&rng);
      Eigen::VectorXd readings = NoisyReadings(layout, pose, &rng);
      readings[trial % n] = std::nan("");
      fitter.Linearize(readings, pose, &lin);
      Eigen::VectorXd predicted;
      PredictReadings(layout, pose, &predicted);
      const Eigen::MatrixXd J = NumericJacobian(layout, pose);
      for (int i = 0; i < n; ++i) {
        const double sigma = layout.transducers[i].sigma;
        EXPECT_NEAR(lin.predicted[i], predicted[i], 1e-11) << layout.name << " " << i;
        for (int k = 0; k < 3; ++k)
          EXPECT_NEAR(lin.A(i, k) * sigma, J(i, k), 2e-6 * (1.0 + std::abs(J(i, k))))
              << layout.name << " cable " << i << " column " << k;
        if (i == trial % n) {
          EXPECT_TRUE(std::isnan(lin.e[i]));
        } else {
          EXPECT_NEAR(lin.e[i], (readings[i] - predicted[i]) / sigma, 1e-9);
        }
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 60);
}

// pose -> readings -> pose, for every cable set of the five-cable layout
// with redundancy or none (all 5, each 4, each 3); the covariance is the
// inverse of the information from the numeric Jacobian. Sets with redundancy
// start 1 ft / 5 deg off; three cables have several exact solutions (T1, T3,
// T5 here has another 0.27 ft away), so they start 0.05 ft / 0.5 deg off.
TEST(CableFit, FitSetRecoversThePoseAndTheInverseInformation) {
  const Layout layout = ScaledFiveCableLayout();
  const int n = layout.num_transducers();
  const PoseEstimatorOptions options;
  CableFitter fitter(layout, options);
  CableFit fit;
  fit.Resize(n);
  const Pose2 truth(27.0, 1.5, DegToRad(20));
  const Eigen::VectorXd readings = TrueReadings(layout, truth);
  const Pose2 far(truth.x + 1.0, truth.y - 1.0, truth.heading_rad + DegToRad(5));
  const Pose2 near(truth.x + 0.05, truth.y - 0.05, truth.heading_rad + DegToRad(0.5));
  int sets = 0;
  for (int mask = 0; mask < (1 << n); ++mask) {
    std::vector<uint8_t> used(n);
    for (int i = 0; i < n; ++i) used[i] = (mask >> i) & 1;
    if (Count(used) < 3) continue;
    fitter.FitSet(readings, used, Count(used) > 3 ? far : near, nullptr, &fit);
    ASSERT_TRUE(fit.ok) << mask;
    EXPECT_FALSE(fit.degenerate);
    EXPECT_EQ(fit.m, Count(used));
    EXPECT_NEAR(fit.pose.x, truth.x, 1e-8) << mask;
    EXPECT_NEAR(fit.pose.y, truth.y, 1e-8) << mask;
    EXPECT_NEAR(WrapAngle(fit.pose.heading_rad - truth.heading_rad), 0.0, 1e-9) << mask;
    EXPECT_LT(fit.chi2, 1e-12);
    const Eigen::MatrixXd A = WhitenedRows(layout, truth, used);
    const Eigen::Matrix3d P = (A.transpose() * A).inverse();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(fit.covariance(r, c), P(r, c), 1e-5 * std::sqrt(P(r, r) * P(c, c))) << mask;
    ++sets;
  }
  EXPECT_EQ(sets, 16);  // 1 + 5 + 10
}

// With noise: the solution is a stationary point of the weighted SSR
// (A_U^T e_U ~ 0), chi2 is that SSR, and rows outside U carry their own
// residual at the fitted pose (their predictive residuals test them).
TEST(CableFit, FitSetIsTheLeastSquaresMinimumAndLinearizesEveryCable) {
  const Layout layout = FiveCableLayout();
  const int n = layout.num_transducers();
  CableFitter fitter(layout, PoseEstimatorOptions());
  CableFit fit;
  fit.Resize(n);
  std::mt19937 rng(17);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose2 truth = testing_util::RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    Eigen::VectorXd readings = NoisyReadings(layout, truth, &rng);
    const int k = trial % n;
    readings[k] += 1.0;  // cable k is left out and far off
    const std::vector<uint8_t> used = Without(n, k);
    fitter.FitSet(readings, used, truth, nullptr, &fit);
    ASSERT_TRUE(fit.ok);
    Eigen::VectorXd predicted;
    PredictReadings(layout, fit.pose, &predicted);
    double ssr = 0.0;
    Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const double e = (readings[i] - predicted[i]) / layout.transducers[i].sigma;
      EXPECT_NEAR(fit.lin.e[i], e, 1e-8) << i;
      EXPECT_NEAR(fit.lin.predicted[i], predicted[i], 1e-11);
      if (!used[i]) continue;
      ssr += e * e;
      // The rows are the analytic Jacobian (checked against central
      // differences above): the numeric one's 1e-7 error would hide round-off.
      gradient += fit.lin.A.row(i).transpose() * e;
    }
    EXPECT_NEAR(fit.chi2, ssr, 1e-9 * (1 + ssr));
    // The Gauss-Newton step still to go, P A^T e, in sigmas of each
    // component: the fit is the minimum to a millionth of a sigma (measured:
    // <= 1e-7; the solver's tolerances stop it there, not at round-off).
    const Eigen::Vector3d step = fit.covariance * gradient;
    for (int c = 0; c < 3; ++c)
      EXPECT_LT(std::abs(step[c]) / std::sqrt(fit.covariance(c, c)), 1e-6) << trial << " " << c;
    EXPECT_GT(std::abs(fit.lin.e[k]), 20.0);  // the left-out cable's 1 ft
  }
}

// The defect issue 14 names: a later fit must not overwrite the linearisation
// an earlier fit's tests read. Each CableFit keeps the one at its own pose.
TEST(CableFit, EachFitKeepsTheLinearizationAtItsOwnPose) {
  const Layout layout = FiveCableLayout();
  const int n = layout.num_transducers();
  CableFitter fitter(layout, PoseEstimatorOptions());
  std::mt19937 rng(5);
  const Pose2 truth(22.0, -2.0, DegToRad(-15));
  Eigen::VectorXd readings = NoisyReadings(layout, truth, &rng);
  readings[1] += 0.8;
  CableFit all, without;
  all.Resize(n);
  without.Resize(n);
  fitter.FitSet(readings, All(n), truth, nullptr, &all);
  const CableFit copy = all;
  fitter.FitSet(readings, Without(n, 1), truth, nullptr, &without);
  ASSERT_TRUE(all.ok && without.ok);
  // The two poses differ (the 0.8 ft on T2 pulls the first one).
  EXPECT_GT(std::hypot(all.pose.x - without.pose.x, all.pose.y - without.pose.y), 0.01);
  Linearization fresh;
  fresh.Resize(n);
  fitter.Linearize(readings, all.pose, &fresh);
  EXPECT_EQ(all.lin.A, fresh.A);
  EXPECT_EQ(all.lin.predicted, fresh.predicted);
  EXPECT_EQ(all.lin.A, copy.lin.A);
  EXPECT_EQ(all.covariance, copy.covariance);
  fitter.Linearize(readings, without.pose, &fresh);
  EXPECT_EQ(without.lin.A, fresh.A);
  EXPECT_NE(without.lin.predicted, all.lin.predicted);
}

// A Gaussian prior: three cables (no redundancy of their own) plus the prior
// as three pseudo-measurements. At the minimum A^T e = L^T L (x - x_prior);
// chi2 = |e_U|^2 + |L (x - x_prior)|^2; P = (A^T A + L^T L)^-1.
TEST(CableFit, PriorEntersAsThreePseudoMeasurements) {
  const Layout layout = NominalLayout();
  const int n = layout.num_transducers();
  CableFitter fitter(layout, PoseEstimatorOptions());
  CableFit fit;
  fit.Resize(n);
  std::mt19937 rng(23);
  const Pose2 truth(30.0, 0.5, DegToRad(10));
  const Eigen::VectorXd readings = NoisyReadings(layout, truth, &rng);
  RobustFit::Prior prior;
  prior.pose = Pose2(truth.x + 0.05, truth.y - 0.03, truth.heading_rad + 0.002);
  const Eigen::Matrix3d prior_cov = Eigen::Vector3d(0.02 * 0.02, 0.03 * 0.03, 1e-6).asDiagonal();
  prior.sqrt_information = Eigen::Matrix3d(prior_cov.inverse().llt().matrixU());
  const std::vector<uint8_t> used = Without(n, 3);
  fitter.FitSet(readings, used, truth, &prior, &fit);
  ASSERT_TRUE(fit.ok);
  const Eigen::Matrix3d L2 = prior.sqrt_information.transpose() * prior.sqrt_information;
  const Eigen::MatrixXd A = WhitenedRows(layout, fit.pose, used);
  Eigen::VectorXd predicted;
  PredictReadings(layout, fit.pose, &predicted);
  Eigen::VectorXd e(3);
  for (int i = 0, r = 0; i < n; ++i)
    if (used[i]) e[r++] = (readings[i] - predicted[i]) / layout.transducers[i].sigma;
  const Eigen::Vector3d dx(fit.pose.x - prior.pose.x, fit.pose.y - prior.pose.y,
                           WrapAngle(fit.pose.heading_rad - prior.pose.heading_rad));
  const Eigen::Vector3d g = A.transpose() * e - L2 * dx;
  EXPECT_LT(g.norm(), 1e-5 * (A.transpose() * e).norm() + 1e-6);
  EXPECT_NEAR(fit.chi2, e.squaredNorm() + dx.dot(L2 * dx), 1e-9);
  EXPECT_GT(dx.dot(L2 * dx), 0.1);  // the prior pulls: the term is not trivially 0
  const Eigen::Matrix3d P = (A.transpose() * A + L2).inverse();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(fit.covariance(r, c), P(r, c), 1e-5 * std::sqrt(P(r, r) * P(c, c)));
  // Without the prior the same three cables fit exactly: chi2 ~ 0.
  CableFit plain;
  plain.Resize(n);
  fitter.FitSet(readings, used, truth, nullptr, &plain);
  EXPECT_LT(plain.chi2, 1e-12);
}

// Two cables cannot determine three unknowns: the solver converges but the
// information is singular.
TEST(CableFit, TwoCablesAreDegenerate) {
  const Layout layout = NominalLayout();
  CableFitter fitter(layout, PoseEstimatorOptions());
  CableFit fit;
  fit.Resize(4);
  const Pose2 truth(25.0, 0.0, 0.1);
  fitter.FitSet(TrueReadings(layout, truth), {1, 0, 0, 1}, truth, nullptr, &fit);
  EXPECT_FALSE(fit.ok);
  EXPECT_TRUE(fit.degenerate);
  EXPECT_EQ(fit.m, 2);
}

TEST(CableFit, InvertInformation) {
  Eigen::Matrix3d cov;
  ASSERT_TRUE(InvertInformation(Eigen::Vector3d(1, 2, 4).asDiagonal(), &cov));
  EXPECT_TRUE(cov.isApprox(Eigen::Matrix3d(Eigen::Vector3d(1, 0.5, 0.25).asDiagonal()), 1e-15));
  // A full symmetric positive matrix: cov * info = I.
  Eigen::Matrix3d B;
  B << 2, 1, 0, 1, 3, 1, 0, 1, 4;
  const Eigen::Matrix3d info = B * B.transpose();
  ASSERT_TRUE(InvertInformation(info, &cov));
  EXPECT_TRUE((cov * info).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
  // Rank 2 (a a^T + b b^T), an eigenvalue below 1e-12 of the largest, NaN:
  // refused. Just above the limit: accepted.
  const Eigen::Vector3d a(1, 2, 3), b(0, 1, -1);
  EXPECT_FALSE(InvertInformation(a * a.transpose() + b * b.transpose(), &cov));
  EXPECT_FALSE(InvertInformation(Eigen::Vector3d(1, 1, 1e-13).asDiagonal(), &cov));
  EXPECT_TRUE(InvertInformation(Eigen::Vector3d(1, 1, 1e-11).asDiagonal(), &cov));
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(1, 1) = std::nan("");
  EXPECT_FALSE(InvertInformation(nan, &cov));
}

// Baarda's w from an explicit projector: with A_U the whitened rows of the
// fit and P its covariance, R = I - A_U P A_U^T. Its diagonal holds the
// redundancy numbers (they sum to m - 3), the least-squares residuals lie in
// its range (R e = e), and w_i = e_i / sqrt(R_ii).
TEST(Residuals, StandardisedResidualIsBaardasWFromTheProjector) {
  std::mt19937 rng(29);
  for (const Layout& layout :
       {NominalLayout(), FiveCableLayout(), testing_util::RandomLayout(7, &rng)}) {
    const int n = layout.num_transducers();
    CableFitter fitter(layout, PoseEstimatorOptions());
    CableFit fit;
    fit.Resize(n);
    int fits = 0;
    for (int trial = 0; trial < 30 && fits < 8; ++trial) {
      const Pose2 truth = testing_util::RandomPose(&rng);
      if (!testing_util::WellConditioned(layout, truth)) continue;
      const Eigen::VectorXd readings = NoisyReadings(layout, truth, &rng);
      fitter.FitSet(readings, All(n), truth, nullptr, &fit);
      ASSERT_TRUE(fit.ok);
      ++fits;
      const Eigen::MatrixXd A = WhitenedRows(layout, fit.pose, All(n));
      const Eigen::MatrixXd R =
          Eigen::MatrixXd::Identity(n, n) - A * fit.covariance * A.transpose();
      EXPECT_NEAR(R.trace(), n - 3, 1e-6) << layout.name;
      EXPECT_LT((R * R - R).norm(), 1e-6);  // idempotent: P is (A^T A)^-1
      EXPECT_LT((R * fit.lin.e - fit.lin.e).norm(), 1e-6 * (1 + fit.lin.e.norm()));
      for (int i = 0; i < n; ++i) {
        const double w = fit.lin.e[i] / std::sqrt(R(i, i));
        EXPECT_NEAR(StandardisedResidual(fit.lin, fit.covariance, i), w, 1e-6 * (1 + std::abs(w)))
            << layout.name << " " << i;
      }
      // One redundant cable: a single parity direction, every |w_i| equal.
      if (n == 4) {
        for (int i = 1; i < 4; ++i)
          EXPECT_NEAR(std::abs(StandardisedResidual(fit.lin, fit.covariance, i)),
                      std::abs(StandardisedResidual(fit.lin, fit.covariance, 0)), 1e-6);
      }
    }
    EXPECT_EQ(fits, 8) << layout.name;
  }
}

// No redundancy: every redundancy number is 0 and w is undefined.
TEST(Residuals, ThreeCablesHaveNoStandardisedResidual) {
  const Layout layout = NominalLayout();
  CableFitter fitter(layout, PoseEstimatorOptions());
  CableFit fit;
  fit.Resize(4);
  std::mt19937 rng(2);
  const Pose2 truth(25.0, 1.0, 0.2);
  fitter.FitSet(NoisyReadings(layout, truth, &rng), Without(4, 2), truth, nullptr, &fit);
  ASSERT_TRUE(fit.ok);
  for (int i : {0, 1, 3}) EXPECT_TRUE(std::isnan(StandardisedResidual(fit.lin, fit.covariance, i)));
  EXPECT_TRUE(std::isfinite(PredictiveResidual(fit.lin, fit.covariance, 2)));
}

// A bias b (in sigmas) on cable k of exact readings: linearised, the residual
// is R (b e_k), so e_k = r_k b, w_k = sqrt(r_k) b and chi2 = r_k b^2. Exact
// to first order: b = 0.5 sigma keeps the fit's non-linearity below 1e-3 of
// the values (at 8 sigma it is ~1 pct: the pose moves ~0.2 ft on 25-45 ft
// cables).
TEST(Residuals, ABiasShowsInWScaledBySqrtOfTheRedundancyNumber) {
  const Layout layout = FiveCableLayout();
  const int n = layout.num_transducers();
  CableFitter fitter(layout, PoseEstimatorOptions());
  CableFit fit;
  fit.Resize(n);
  const Pose2 truth(26.0, -1.0, DegToRad(12));
  const Eigen::MatrixXd A = WhitenedRows(layout, truth, All(n));
  const Eigen::MatrixXd R =
      Eigen::MatrixXd::Identity(n, n) - A * (A.transpose() * A).inverse() * A.transpose();
  const double b = 0.5;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd readings = TrueReadings(layout, truth);
    readings[k] += b * layout.transducers[k].sigma;
    fitter.FitSet(readings, All(n), truth, nullptr, &fit);
    ASSERT_TRUE(fit.ok);
    const double r_k = R(k, k);
    EXPECT_NEAR(StandardisedResidual(fit.lin, fit.covariance, k), std::sqrt(r_k) * b,
                1e-3 * std::sqrt(r_k) * b)
        << k;
    EXPECT_NEAR(fit.chi2, r_k * b * b, 2e-3 * r_k * b * b) << k;
    for (int i = 0; i < n; ++i) EXPECT_NEAR(fit.lin.e[i], R(i, k) * b, 1e-3 * b) << k << " " << i;
  }
}

// The linear-regression identity of the deleted residual: cable k's
// predictive residual against the fit without it, e_(k) / sqrt(1 + a^T P_(k) a),
// equals its w in the fit with it, e_k / sqrt(1 - a^T P a). Exact for a
// linear model: the readings' errors (noise plus 6 sigma on cable k) are
// scaled by 0.01 so the fit's non-linearity stays below 1e-3 of w (at full
// size it is ~1 pct); both residuals scale with the errors.
TEST(Residuals, PredictiveResidualOfALeftOutCableEqualsItsW) {
  const Layout layout = FiveCableLayout();
  const int n = layout.num_transducers();
  CableFitter fitter(layout, PoseEstimatorOptions());
  CableFit all, without;
  all.Resize(n);
  without.Resize(n);
  std::mt19937 rng(31);
  int checked = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Pose2 truth = testing_util::RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    const int k = trial % n;
    const Eigen::VectorXd exact = TrueReadings(layout, truth);
    Eigen::VectorXd readings = NoisyReadings(layout, truth, &rng) - exact;
    readings[k] += 6.0 * layout.transducers[k].sigma;
    readings = exact + 0.01 * readings;
    fitter.FitSet(readings, All(n), truth, nullptr, &all);
    fitter.FitSet(readings, Without(n, k), truth, nullptr, &without);
    ASSERT_TRUE(all.ok && without.ok);
    const double w = StandardisedResidual(all.lin, all.covariance, k);
    const double pred = PredictiveResidual(without.lin, without.covariance, k);
    ASSERT_GT(std::abs(w), 0.01);
    EXPECT_NEAR(pred, w, 1e-3 * std::abs(w)) << trial;
    // By hand from the left-out fit's own numbers.
    const Eigen::Vector3d a = without.lin.A.row(k).transpose();
    EXPECT_DOUBLE_EQ(pred, without.lin.e[k] / std::sqrt(1.0 + a.dot(without.covariance * a)));
    ++checked;
  }
  EXPECT_GT(checked, 20);
}

// The snapshot fit without a track: the closed form starts it on the nominal
// (2 x 2) layout, the heading scan where the closed form does not apply.
TEST(CableFitSnapshot, StartsFromTheClosedFormOrTheHeadingScan) {
  const PoseEstimatorOptions options;
  const Thresholds thresholds(options, 5);
  const Pose2 truth(31.0, -2.0, DegToRad(35));
  {
    const Layout layout = NominalLayout();
    CableFitter fitter(layout, options);
    CableFit fit;
    fit.Resize(4);
    Pose2 robust;
    const CableFitter::SnapshotResult r = fitter.FitSnapshot(TrueReadings(layout, truth), All(4), 4,
                                                             nullptr, thresholds, &fit, &robust);
    EXPECT_TRUE(r.started);
    EXPECT_FALSE(r.global);
    ASSERT_TRUE(fit.ok);
    EXPECT_NEAR(fit.pose.x, truth.x, 1e-8);
    EXPECT_NEAR(fit.pose.y, truth.y, 1e-8);
    EXPECT_NEAR(fit.pose.heading_rad, truth.heading_rad, 1e-9);
    EXPECT_EQ(fit.m, 4);
  }
  {
    // No closed form when asked not to, or when a cable of the 2 x 2
    // topology is not a candidate.
    const Layout layout = FiveCableLayout();
    PoseEstimatorOptions no_cf = options;
    no_cf.use_closed_form = false;
    for (const auto& [opts, candidates] :
         {std::make_pair(no_cf, All(5)), std::make_pair(options, Without(5, 0))}) {
      CableFitter fitter(layout, opts);
      CableFit fit;
      fit.Resize(5);
      Pose2 robust;
      const CableFitter::SnapshotResult r =
          fitter.FitSnapshot(TrueReadings(layout, truth), candidates, Count(candidates), nullptr,
                             thresholds, &fit, &robust);
      EXPECT_TRUE(r.started);
      EXPECT_TRUE(r.global);
      ASSERT_TRUE(fit.ok);
      EXPECT_NEAR(fit.pose.x, truth.x, 1e-8);
      EXPECT_NEAR(fit.pose.y, truth.y, 1e-8);
      EXPECT_NEAR(fit.pose.heading_rad, truth.heading_rad, 1e-9);
      EXPECT_EQ(fit.m, Count(candidates));
    }
    // With the closed form and every cable: not global.
    CableFitter fitter(layout, options);
    CableFit fit;
    fit.Resize(5);
    Pose2 robust;
    EXPECT_FALSE(
        fitter
            .FitSnapshot(TrueReadings(layout, truth), All(5), 5, nullptr, thresholds, &fit, &robust)
            .global);
  }
}

// A prediction on the wrong side of the anchors (the nominal layout's mirror
// pose (-x, y, -heading), exact for its four cables) traps a local fit; the
// five-cable layout's T5 breaks the symmetry, the fit is inconsistent, and
// the comparison with the heading scan finds the true pose.
TEST(CableFitSnapshot, AnInconsistentFitFromAPredictionIsComparedWithAGlobalOne) {
  const Layout layout = FiveCableLayout();
  PoseEstimatorOptions options;
  const Thresholds thresholds(options, 5);
  CableFitter fitter(layout, options);
  CableFit fit;
  fit.Resize(5);
  const Pose2 truth(24.0, 1.0, DegToRad(20));
  const Pose2 mirror(-truth.x, truth.y, -truth.heading_rad);
  const Eigen::VectorXd readings = TrueReadings(layout, truth);
  // The four nominal cables really do fit the mirror pose exactly.
  const Eigen::VectorXd at_mirror = TrueReadings(layout, mirror);
  for (int i = 0; i < 4; ++i) ASSERT_NEAR(at_mirror[i], readings[i], 1e-9);
  // A local fit from the mirror alone stays there, inconsistent (T5).
  CableFit local;
  local.Resize(5);
  fitter.FitSet(readings, All(5), mirror, nullptr, &local);
  ASSERT_TRUE(local.ok);
  ASSERT_TRUE(thresholds.Inconsistent(local.chi2, 2)) << local.chi2;
  Pose2 robust;
  const CableFitter::SnapshotResult r =
      fitter.FitSnapshot(readings, All(5), 5, &mirror, thresholds, &fit, &robust);
  EXPECT_TRUE(r.started);
  EXPECT_FALSE(r.global);  // the start was the prediction
  ASSERT_TRUE(fit.ok);
  EXPECT_NEAR(fit.pose.x, truth.x, 1e-8);
  EXPECT_NEAR(fit.pose.y, truth.y, 1e-8);
  EXPECT_NEAR(fit.pose.heading_rad, truth.heading_rad, 1e-9);
  EXPECT_LT(fit.chi2, 1e-12);
  // Its linearisation is at its own (true) pose.
  Linearization fresh;
  fresh.Resize(5);
  fitter.Linearize(readings, fit.pose, &fresh);
  EXPECT_TRUE(fit.lin.A.isApprox(fresh.A, 1e-12));
}

// "Robust solve, flag, refit": the robust (Huber) solution from the
// prediction is where the least-squares fit of all the candidates starts (the
// tests and the covariance come from the latter). With ~100 sigma on T3 the
// global least-squares comparison finds no lower minimum, so the robust
// solution is kept. (That Huber solution is itself 3.8 ft off: its cost
// there, 241.8, is below the 291.3 at the truth. A bounded influence does not
// bound the leverage in this weak-y geometry; leave-one-out recovers.)
TEST(CableFitSnapshot, IsTheLeastSquaresRefitFromTheRobustSolution) {
  const Layout layout = FiveCableLayout();
  PoseEstimatorOptions options;  // Huber, 3 sigma
  ASSERT_EQ(options.loss, RobustLoss::kHuber);
  const Thresholds thresholds(options, 5);
  CableFitter fitter(layout, options);
  const Pose2 truth(28.0, 0.0, DegToRad(-25));
  std::mt19937 rng(8);
  Eigen::VectorXd readings = NoisyReadings(layout, truth, &rng);
  readings[2] += 2.0;  // ~100 sigma on T3
  const Pose2 prediction(truth.x + 0.05, truth.y - 0.05, truth.heading_rad + 0.003);
  CableFit fit, refit;
  fit.Resize(5);
  refit.Resize(5);
  Pose2 robust;
  const CableFitter::SnapshotResult r =
      fitter.FitSnapshot(readings, All(5), 5, &prediction, thresholds, &fit, &robust);
  ASSERT_TRUE(r.started && fit.ok);
  RobustFit::Options huber;
  huber.loss = RobustLoss::kHuber;
  huber.loss_scale_sigmas = options.loss_scale_sigmas;
  huber.max_iterations = options.max_iterations;
  const RobustFit::Result h = fitter.solver().Solve(readings, All(5), prediction, huber);
  ASSERT_TRUE(h.ok);
  EXPECT_NEAR(robust.x, h.pose.x, 1e-12);
  EXPECT_NEAR(robust.y, h.pose.y, 1e-12);
  EXPECT_NEAR(robust.heading_rad, h.pose.heading_rad, 1e-12);
  EXPECT_GT(std::hypot(robust.x - fit.pose.x, robust.y - fit.pose.y), 0.1);  // not the LS fit
  fitter.FitSet(readings, All(5), robust, nullptr, &refit);
  ASSERT_TRUE(refit.ok);
  EXPECT_NEAR(fit.pose.x, refit.pose.x, 1e-9);
  EXPECT_NEAR(fit.pose.y, refit.pose.y, 1e-9);
  EXPECT_NEAR(fit.chi2, refit.chi2, 1e-9 * refit.chi2);
  EXPECT_TRUE(fit.covariance.isApprox(refit.covariance, 1e-9));
  // No loss: the robust solution is the start itself.
  PoseEstimatorOptions none = options;
  none.loss = RobustLoss::kNone;
  CableFitter plain(layout, none);
  plain.FitSnapshot(readings, All(5), 5, &prediction, thresholds, &fit, &robust);
  EXPECT_EQ(robust.x, prediction.x);
  EXPECT_EQ(robust.heading_rad, prediction.heading_rad);
}

// Three cables on one attachment with collinear anchors: for every heading
// the trilateration is rank deficient, no start exists.
TEST(CableFitSnapshot, NoStartWithoutAnyDeterminedHeading) {
  Layout layout;
  layout.name = "one attachment";
  layout.anchors = {{"A1", {0, -4, 4}}, {"A2", {0, 4, 4}}, {"A3", {0, 0, 4}}};
  layout.attachments = {{"M1", {0, 4, 3.5}}};
  for (int i = 0; i < 3; ++i) {
    Transducer t;
    t.id = "T" + std::to_string(i + 1);
    t.anchor = i;
    t.attachment = 0;
    t.range = 62.5;
    t.sigma = 0.0208;
    layout.transducers.push_back(t);
  }
  PoseEstimatorOptions options;
  const Thresholds thresholds(options, 3);
  CableFitter fitter(layout, options);
  CableFit fit;
  fit.Resize(3);
  fit.ok = true;  // must be cleared
  Pose2 robust;
  const CableFitter::SnapshotResult r = fitter.FitSnapshot(
      TrueReadings(layout, Pose2(20, 0, 0.3)), All(3), 3, nullptr, thresholds, &fit, &robust);
  EXPECT_FALSE(r.started);
  EXPECT_FALSE(fit.ok);
  EXPECT_FALSE(fit.degenerate);
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
