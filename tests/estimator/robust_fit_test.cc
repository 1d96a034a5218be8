#include "estimator/robust_fit.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/covariance_model.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::RandomLayout;
using testing_util::RandomPose;
using testing_util::TrueReadings;

std::vector<uint8_t> All(int n) { return std::vector<uint8_t>(n, 1); }

// Property: pose -> readings -> pose, from a start 2 ft / 15 deg off, for
// random layouts of 3 to 8 cables with height differences (most have no
// closed form: their topology is not 2 x 2).
TEST(RobustFit, NoiseFreeLocalFitRecoversPose) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> off(-1, 1);
  int tried = 0;
  for (int m = 3; m <= 8; ++m) {
    for (int trial = 0; trial < 40; ++trial) {
      const Layout layout = RandomLayout(m, &rng);
      const Pose2 truth = RandomPose(&rng);
      if (!testing_util::WellConditioned(layout, truth)) continue;
      ++tried;
      RobustFit fit(layout);
      const Pose2 start(truth.x + 2 * off(rng), truth.y + 2 * off(rng),
                        truth.heading_rad + DegToRad(15) * off(rng));
      for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
        // A robust loss from ~100 sigmas away (every residual in the loss's
        // flat part) may reach another minimum (Cauchy's cost is flat far
        // out; three cables have several exact solutions), so the robust fits
        // start 0.1 ft / 1 deg off, as the estimator starts them from its
        // prediction; least squares from 2 ft / 15 deg.
        const Pose2 start_m = (loss != RobustLoss::kNone) ? Pose2(truth.x + 0.1, truth.y - 0.1,
                                                                  truth.heading_rad + DegToRad(1))
                                                          : start;
        RobustFit::Options o;
        o.loss = loss;
        o.max_iterations = 50;
        o.reweighting_tolerance = 1e-15;
        const RobustFit::Result r = fit.Solve(TrueReadings(layout, truth), All(m), start_m, o);
        ASSERT_TRUE(r.ok);
        EXPECT_NEAR(r.pose.x, truth.x, 1e-9) << "m " << m << " loss " << RobustLossName(loss);
        EXPECT_NEAR(r.pose.y, truth.y, 1e-9);
        EXPECT_NEAR(WrapAngle(r.pose.heading_rad - truth.heading_rad), 0.0, 1e-9);
      }
    }
  }
  EXPECT_GT(tried, 150);
}

// The global start needs no initial value. With 4+ cables in general position
// the noise-free pose is the unique zero-cost solution.
TEST(RobustFit, NoiseFreeGlobalFitRecoversPose) {
  std::mt19937 rng(12);
  int tried = 0;
  for (int m = 4; m <= 8; ++m) {
    for (int trial = 0; trial < 30; ++trial) {
      const Layout layout = RandomLayout(m, &rng);
      const Pose2 truth = RandomPose(&rng);
      if (!testing_util::WellConditioned(layout, truth)) continue;
      ++tried;
      RobustFit fit(layout);
      RobustFit::Options o;
      o.max_iterations = 50;
      const RobustFit::Result r = fit.SolveGlobal(TrueReadings(layout, truth), All(m), o);
      ASSERT_TRUE(r.ok);
      EXPECT_NEAR(r.pose.x, truth.x, 1e-9) << "m " << m << " trial " << trial;
      EXPECT_NEAR(r.pose.y, truth.y, 1e-9);
      EXPECT_NEAR(WrapAngle(r.pose.heading_rad - truth.heading_rad), 0.0, 1e-9);
    }
  }
  EXPECT_GT(tried, 100);
}

// The nominal layout's anchors are collinear (x = 0) and its attachments are
// two points: the mirror pose in the anchor line fits the lengths exactly.
// The global fit must answer on the machine side (+x), SCENARIO.md.
TEST(RobustFit, GlobalFitIsNotTrappedOnTheMirrorSolution) {
  const Layout layout = testing_util::NominalLayout();
  RobustFit fit(layout);
  std::mt19937 rng(13);
  for (int trial = 0; trial < 200; ++trial) {
    const Pose2 truth = RandomPose(&rng);
    const Eigen::VectorXd r = TrueReadings(layout, truth);
    // The mirror in the anchor line x = 0 maps the attachments (0, +-4) of
    // the machine frame onto a rigid pose (-x, y, -heading): same readings.
    const Pose2 mirror(-truth.x, truth.y, -truth.heading_rad);
    ASSERT_NEAR((TrueReadings(layout, mirror) - r).norm(), 0.0, 1e-9);
    RobustFit::Options o;
    const RobustFit::Result g = fit.SolveGlobal(r, All(4), o);
    ASSERT_TRUE(g.ok);
    EXPECT_NEAR(g.pose.x, truth.x, 1e-9) << trial;
    EXPECT_NEAR(g.pose.y, truth.y, 1e-9);
    EXPECT_NEAR(WrapAngle(g.pose.heading_rad - truth.heading_rad), 0.0, 1e-9);
  }
}

// A whitened cable residual for ceres::Problem, analytic Jacobian from
// cable_model.h, for the cross-check below.
class CableResidual : public ceres::SizedCostFunction<1, 3> {
 public:
  CableResidual(const Layout& layout, int i, double reading)
      : layout_(layout), i_(i), reading_(reading) {}
  bool Evaluate(double const* const* p, double* residual, double** jacobians) const override {
    const Pose2 pose(p[0][0], p[0][1], p[0][2]);
    const Transducer& t = layout_.transducers[i_];
    Eigen::RowVector3d J;
    const double d = CableDistance(layout_.AnchorOf(i_), layout_.AttachmentOf(i_), pose, &J);
    residual[0] = ((d - t.zero_length) / t.scale - reading_) / t.sigma;
    if (jacobians && jacobians[0])
      for (int k = 0; k < 3; ++k) jacobians[0][k] = J[k] / (t.scale * t.sigma);
    return true;
  }

 private:
  const Layout& layout_;
  int i_;
  double reading_;
};

// TinySolver with the loss inside the functor minimises the same objective as
// a full ceres::Problem with the same loss: same minimiser, same cost.
TEST(RobustFit, MatchesCeresProblemWithTheSameLoss) {
  std::mt19937 rng(14);
  std::normal_distribution<double> noise(0, 1);
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int m = 5 + trial % 4;
    const Layout layout = RandomLayout(m, &rng);
    const Pose2 truth = RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    Eigen::VectorXd r = TrueReadings(layout, truth);
    for (int i = 0; i < m; ++i) r[i] += 0.0208 * noise(rng);
    r[trial % m] += 0.5;  // a 24-sigma outlier
    for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy, RobustLoss::kNone}) {
      RobustFit fit(layout);
      RobustFit::Options o;
      o.loss = loss;
      o.loss_scale_sigmas = 2.0;
      o.max_iterations = 100;
      o.reweighting_tolerance = 1e-15;
      const Pose2 start(truth.x + 0.3, truth.y - 0.2, truth.heading_rad + 0.02);
      const RobustFit::Result tiny = fit.Solve(r, All(m), start, o);
      ASSERT_TRUE(tiny.ok);

      double x[3] = {start.x, start.y, start.heading_rad};
      ceres::Problem problem;
      for (int i = 0; i < m; ++i) {
        ceres::LossFunction* lf = nullptr;
        if (loss == RobustLoss::kHuber) lf = new ceres::HuberLoss(2.0);
        if (loss == RobustLoss::kCauchy) lf = new ceres::CauchyLoss(2.0);
        problem.AddResidualBlock(new CableResidual(layout, i, r[i]), lf, x);
      }
      ceres::Solver::Options so;
      so.linear_solver_type = ceres::DENSE_QR;
      so.function_tolerance = 1e-16;
      so.gradient_tolerance = 1e-16;
      so.parameter_tolerance = 1e-14;
      so.max_num_iterations = 5000;
      ceres::Solver::Summary summary;
      ceres::Solve(so, &problem, &summary);
      ASSERT_TRUE(summary.IsSolutionUsable());
      // Ceres' Huber/Cauchy steps use the reweighting curvature and can crawl
      // in weak geometry: compare only with a converged Ceres run.
      if (summary.termination_type != ceres::CONVERGENCE) continue;
      // Cauchy is non-convex: compare only when both found the same basin.
      if (loss == RobustLoss::kCauchy &&
          std::abs(summary.final_cost - tiny.cost) > 1e-6 * (1 + summary.final_cost))
        continue;
      // Same minimiser to a small fraction of the pose's sigma (the robust
      // valley is flat along the weak direction of a random geometry).
      const Eigen::Matrix3d P = PoseCovariance(layout, truth).covariance;
      EXPECT_LT(testing_util::SigmaErrors(tiny.pose, Pose2(x[0], x[1], x[2]), P).maxCoeff(), 1e-3)
          << RobustLossName(loss) << " trial " << trial;
      EXPECT_NEAR(tiny.cost, summary.final_cost, 1e-7 * (1 + summary.final_cost));
      ++compared;
    }
  }
  EXPECT_GT(compared, 60);
}

// The robust fit resists an outlier the least-squares fit does not.
TEST(RobustFit, HuberAndCauchyDownweightAnOutlier) {
  std::mt19937 rng(15);
  double err_ls = 0, err_huber = 0, err_cauchy = 0;
  int count = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const Layout layout = RandomLayout(7, &rng);
    const Pose2 truth = RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    Eigen::VectorXd r = TrueReadings(layout, truth);
    r[trial % 7] += 1.0;  // 48 sigma
    RobustFit fit(layout);
    auto error = [&](RobustLoss loss) {
      RobustFit::Options o;
      o.loss = loss;
      o.max_iterations = 100;
      const RobustFit::Result res = fit.Solve(r, All(7), truth, o);
      return std::hypot(res.pose.x - truth.x, res.pose.y - truth.y);
    };
    err_ls += error(RobustLoss::kNone);
    err_huber += error(RobustLoss::kHuber);
    err_cauchy += error(RobustLoss::kCauchy);
    ++count;
  }
  ASSERT_GT(count, 20);
  EXPECT_LT(err_huber, 0.5 * err_ls);
  EXPECT_LT(err_cauchy, 0.2 * err_ls);
}

// The Ceres loss values the functor uses: Huber rho(s) = s inside, 2a sqrt(s)
// - a^2 outside; Cauchy rho(s) = a^2 log(1 + s / a^2) (ceres/loss_function.h).
TEST(RobustFit, LossValues) {
  double out[3];
  EvaluateRobustLoss(RobustLoss::kHuber, 2.0, 9.0, out);
  EXPECT_NEAR(out[0], 2 * 2.0 * 3.0 - 4.0, 1e-12);
  EXPECT_NEAR(out[1], 2.0 / 3.0, 1e-12);
  EvaluateRobustLoss(RobustLoss::kCauchy, 2.0, 9.0, out);
  EXPECT_NEAR(out[0], 4.0 * std::log(1 + 9.0 / 4.0), 1e-12);
  EXPECT_NEAR(out[1], 1.0 / (1 + 9.0 / 4.0), 1e-12);
  EvaluateRobustLoss(RobustLoss::kNone, 2.0, 9.0, out);
  EXPECT_EQ(out[0], 9.0);
}

// The gradient of the objective the fit minimises (0.5 sum rho(e_i^2)),
// computed by central differences of Result::cost, vanishes at the solution:
// checks the analytic Jacobian and the loss correction together.
TEST(RobustFit, SolutionIsAStationaryPointOfTheRobustCost) {
  std::mt19937 rng(16);
  for (int trial = 0; trial < 20; ++trial) {
    const Layout layout = RandomLayout(6, &rng);
    const Pose2 truth = RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    Eigen::VectorXd r = TrueReadings(layout, truth);
    r[0] += 0.3;
    r[1] -= 0.05;
    RobustFit fit(layout);
    RobustFit::Options o;
    o.loss = RobustLoss::kHuber;
    o.max_iterations = 100;
    const RobustFit::Result res = fit.Solve(r, All(6), truth, o);
    ASSERT_TRUE(res.ok);
    // Cost at a pose, through a 0-iteration "fit" is not available: evaluate
    // the Huber objective directly.
    auto cost = [&](const Eigen::Vector3d& v) {
      double c = 0;
      for (int i = 0; i < 6; ++i) {
        const double e = (r[i] - fit.PredictReading(i, Pose2::FromVector(v))) / 0.0208;
        double rho[3];
        EvaluateRobustLoss(RobustLoss::kHuber, 3.0, e * e, rho);
        c += 0.5 * rho[0];
      }
      return c;
    };
    const Eigen::Vector3d x = res.pose.ToVector();
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d xp = x, xm = x;
      const double h = 1e-6;
      xp[k] += h;
      xm[k] -= h;
      const double g = (cost(xp) - cost(xm)) / (2 * h);
      // Scale: a unit residual moves ~1/sigma per unit of x.
      EXPECT_NEAR(g, 0.0, 1e-3) << "component " << k;
    }
    EXPECT_NEAR(cost(x), res.cost, 1e-9 * (1 + res.cost));
  }
}

// Analytic Jacobian of PredictReading against central differences.
TEST(RobustFit, PredictReadingJacobianMatchesNumeric) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 50; ++trial) {
    Layout layout = RandomLayout(5, &rng);
    layout.transducers[trial % 5].scale = 1.01;
    layout.transducers[trial % 5].zero_length = 0.7;
    RobustFit fit(layout);
    const Pose2 p = RandomPose(&rng);
    for (int i = 0; i < 5; ++i) {
      Eigen::RowVector3d J;
      fit.PredictReading(i, p, &J);
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d vp = p.ToVector(), vm = p.ToVector();
        vp[k] += 1e-6;
        vm[k] -= 1e-6;
        const double num = (fit.PredictReading(i, Pose2::FromVector(vp)) -
                            fit.PredictReading(i, Pose2::FromVector(vm))) /
                           2e-6;
        EXPECT_NEAR(J[k], num, 1e-6);
      }
    }
  }
}

}  // namespace
}  // namespace wirepose
