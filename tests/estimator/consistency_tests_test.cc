// Consistency tests stage (estimator/internal/consistency_tests.h): the
// snapshot chi-square and separation tests, the four tests against the
// prediction, the window, and the persistent-bias EWMA.
//
// Sources of the expected numbers: Monte Carlo false-alarm rates within a
// binomial interval around p_fa; the test statistics recomputed here from
// their definitions (NIS with S = P + P_pred, per-cable variance sigma^2 +
// J P_pred J^T with J from cable_model.h); the separation test's equivalence,
// derived here, with a Bonferroni test on Baarda's w; the EWMA recursion by
// hand.
#include "estimator/internal/consistency_tests.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/internal/cable_fit.h"
#include "estimator/internal/thresholds.h"
#include "estimator/protection_level.h"
#include "estimator/statistics.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace internal {
namespace {

using testing_util::FiveCableLayout;
using testing_util::NominalLayout;

// Everything one ConsistencyTests needs, owned together.
struct Stage {
  Stage(const Layout& l, const PoseEstimatorOptions& o)
      : layout(l),
        options(o),
        n(l.num_transducers()),
        thresholds(options, n),
        protection(options.false_alarm_probability, options.integrity_risk, n),
        fitter(layout, options),
        tests(layout, options, thresholds, protection) {
    fit.Resize(n);
  }
  Layout layout;
  PoseEstimatorOptions options;
  int n;
  Thresholds thresholds;
  ProtectionLevel protection;
  CableFitter fitter;
  ConsistencyTests tests;
  CableFit fit;
};

std::vector<uint8_t> All(int n) { return std::vector<uint8_t>(n, 1); }

// Binomial count check: |k - N p| <= 4 sqrt(N p (1 - p)) (a correct test
// fails it with probability 6e-5; the seeds are fixed, not chosen).
void ExpectBinomial(int count, int trials, double p, const char* what) {
  const double mean = trials * p, sd = std::sqrt(trials * p * (1 - p));
  EXPECT_NEAR(count, mean, 4 * sd) << what << ": " << count << " of " << trials << ", p " << p;
}

// The chi-square test's false-alarm rate is p_fa; the separation test flags
// exactly when some |w_i| exceeds K_fa = Q^-1(p_fa / 2N): with a_i the
// whitened row, r_i = 1 - a_i^T P a_i, the separation x_i - x_0 = -(P a_i /
// r_i) e_i has covariance P a_i a_i^T P / r_i, so |separation| / sigma_ss =
// |e_i| / sqrt(r_i) = |w_i| for the position and the heading alike; its rate
// is at most p_fa (Bonferroni).
TEST(ConsistencyTests, SnapshotFalseAlarmRatesMatchTheirProbabilities) {
  PoseEstimatorOptions o;
  o.false_alarm_probability = 0.05;  // a rate a few thousand samples can measure
  for (const Layout& layout : {NominalLayout(), FiveCableLayout()}) {
    Stage s(layout, o);
    const int n = s.n;
    const double k_fa = NormalUpperQuantile(0.05 / (2.0 * n));
    std::mt19937 rng(1000 + n);
    const int kTrials = 4000;
    int chi2_alarms = 0, separation_alarms = 0, snapshot_alarms = 0, trials = 0;
    const Prediction no_prediction;
    while (trials < kTrials) {
      const Pose2 truth = testing_util::RandomPose(&rng);
      if (!testing_util::WellConditioned(layout, truth)) continue;
      const Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
      s.fitter.FitSet(r, All(n), truth, nullptr, &s.fit);
      ASSERT_TRUE(s.fit.ok);
      ++trials;
      const ConsistencyResult c =
          s.tests.Test(r, All(n), n, s.fit, no_prediction, s.fitter.solver());
      const bool chi2 = s.thresholds.Inconsistent(s.fit.chi2, n - 3);
      double max_w = 0.0;
      for (int i = 0; i < n; ++i)
        max_w = std::max(max_w, std::abs(StandardisedResidual(s.fit.lin, s.fit.covariance, i)));
      if (std::abs(max_w - k_fa) > 1e-6 * k_fa) {
        EXPECT_EQ(c.separation.separation_alarm, max_w > k_fa) << max_w << " " << k_fa;
      }
      EXPECT_EQ(c.snapshot_inconsistent, chi2 || c.separation.separation_alarm);
      EXPECT_FALSE(c.prior_disagrees);
      chi2_alarms += chi2;
      separation_alarms += c.separation.separation_alarm;
      snapshot_alarms += c.snapshot_inconsistent;
      EXPECT_LE(max_w * max_w, s.fit.chi2 * (1 + 1e-6) + 1e-6);  // equal with 4 cables
    }
    ExpectBinomial(chi2_alarms, kTrials, 0.05, "chi-square");
    EXPECT_LE(separation_alarms, kTrials * 0.05 + 4 * std::sqrt(kTrials * 0.05 * 0.95));
    // Every w_i^2 <= chi2 (Cauchy-Schwarz on e = R e), so when K_fa^2 is at
    // least the chi-square limit the separation test only repeats it: here
    // 4 cables 2.50^2 = 6.24 > 3.84, 5 cables 2.58^2 = 6.63 > 5.99. (At
    // p_fa 1e-4 with 5 cables, 4.26^2 = 18.2 < 18.4: there it adds alarms.)
    ASSERT_GE(k_fa * k_fa, s.thresholds.Chi2(n - 3));
    EXPECT_EQ(snapshot_alarms, chi2_alarms);
    std::printf("%d cables, p_fa 0.05, %d samples: chi2 %d, separation %d, either %d\n", n, kTrials,
                chi2_alarms, separation_alarms, snapshot_alarms);
  }
}

// No redundancy: nothing to test on a snapshot.
TEST(ConsistencyTests, ThreeCablesAreNeverInconsistent) {
  const Layout layout = NominalLayout();
  Stage s(layout, PoseEstimatorOptions());
  const Pose2 truth(25, 0, 0.2);
  Eigen::VectorXd r = testing_util::TrueReadings(layout, truth);
  const std::vector<uint8_t> three = {1, 1, 1, 0};
  s.fitter.FitSet(r, three, truth, nullptr, &s.fit);
  ASSERT_TRUE(s.fit.ok);
  s.fit.chi2 = 1e6;  // whatever it says
  const ConsistencyResult c = s.tests.Test(r, three, 3, s.fit, Prediction(), s.fitter.solver());
  EXPECT_FALSE(c.snapshot_inconsistent);
  EXPECT_FALSE(c.detected);
}

// The prediction tests under their own model: snapshot noise and a
// prediction drawn from N(truth, P_pred). Each statistic recomputed here is
// calibrated (its rate is p_fa), and the stage disagrees exactly when one of
// them exceeds its limit (window 1: no window term).
TEST(ConsistencyTests, PredictionTestsAreTheDocumentedStatisticsAtPfa) {
  PoseEstimatorOptions o;
  o.false_alarm_probability = 0.05;
  o.consistency_window_samples = 1;
  const Layout layout = FiveCableLayout();
  Stage s(layout, o);
  const int n = s.n;
  std::mt19937 rng(77);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const Eigen::Matrix3d P_pred =
      Eigen::Vector3d(0.03 * 0.03, 0.05 * 0.05, 0.004 * 0.004).asDiagonal();
  const Eigen::Matrix3d L = P_pred.llt().matrixL();
  const int kTrials = 4000;
  int nis_alarms = 0, sum_alarms = 0, cable_alarms = 0, disagrees = 0, trials = 0;
  while (trials < kTrials) {
    const Pose2 truth = testing_util::RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    ++trials;
    const Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
    s.fitter.FitSet(r, All(n), truth, nullptr, &s.fit);
    ASSERT_TRUE(s.fit.ok);
    Prediction pred;
    pred.have = pred.prior = true;
    const Eigen::Vector3d d = L * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng));
    pred.pose = Pose2(truth.x + d[0], truth.y + d[1], truth.heading_rad + d[2]);
    pred.covariance = P_pred;
    const ConsistencyResult c = s.tests.Test(r, All(n), n, s.fit, pred, s.fitter.solver());
    // The statistics by hand.
    const Eigen::Vector3d nu(s.fit.pose.x - pred.pose.x, s.fit.pose.y - pred.pose.y,
                             WrapAngle(s.fit.pose.heading_rad - pred.pose.heading_rad));
    const double nis = nu.dot((s.fit.covariance + P_pred).inverse() * nu);
    const bool nis_out = nis > s.thresholds.Chi2(3);
    const bool sum_out = s.fit.chi2 + nis > ChiSquareUpperQuantile(0.05, n);  // dof (n-3) + 3
    Eigen::VectorXd predicted;
    Eigen::MatrixXd J;
    PredictReadings(layout, pred.pose, &predicted, &J);
    bool cable_out = false;
    int cables_out = 0;
    ASSERT_NE(c.innovations, nullptr);
    for (int i = 0; i < n; ++i) {
      const double sigma = layout.transducers[i].sigma;
      const double var = sigma * sigma + J.row(i) * P_pred * J.row(i).transpose();
      const double w = (r[i] - predicted[i]) / std::sqrt(var);
      const bool out = std::abs(w) > NormalUpperQuantile(0.05 / (2 * n));
      cable_out |= out;
      cables_out += out;
      EXPECT_EQ(c.innovations->failed[i], out ? 1 : 0) << trials << " " << i;
    }
    EXPECT_EQ(c.innovations->failures, cables_out);
    EXPECT_EQ(c.prior_pose_disagrees, nis_out || sum_out) << trials;
    EXPECT_EQ(c.prior_disagrees, nis_out || sum_out || cable_out) << trials;
    EXPECT_EQ(c.detected, c.prior_disagrees || c.snapshot_inconsistent || c.bias_suspect >= 0);
    nis_alarms += nis_out;
    sum_alarms += sum_out;
    cable_alarms += cable_out;
    disagrees += c.prior_disagrees;
    s.tests.Finish(true);
  }
  ExpectBinomial(nis_alarms, kTrials, 0.05, "NIS, 3 dof");
  ExpectBinomial(sum_alarms, kTrials, 0.05, "chi2 + NIS, dof + 3");
  // Per cable, two-sided at p_fa / 2n each: the union at most p_fa.
  EXPECT_LE(cable_alarms, kTrials * 0.05 + 4 * std::sqrt(kTrials * 0.05 * 0.95));
  // ... and at least one cable's rate, p_fa / n.
  EXPECT_GE(cable_alarms, kTrials * 0.01 - 4 * std::sqrt(kTrials * 0.01 * 0.99));
  std::printf("prediction tests, p_fa 0.05, %d samples: NIS %d, sum %d, per cable %d, any %d\n",
              kTrials, nis_alarms, sum_alarms, cable_alarms, disagrees);
}

// Hand-built inputs that isolate one decision at a time: the snapshot's
// residuals are zero (no separation, no bias), its chi2 and pose are set, the
// readings equal the predicted readings (no per-cable innovation), and the
// covariances are diagonal so NIS = nu_x^2 / (P_xx + P_pred,xx).
struct Crafted {
  explicit Crafted(int consistency_window = 2, const Layout& l = NominalLayout()) : layout(l) {
    options.consistency_window_samples = consistency_window;
    stage.reset(new Stage(layout, options));
    const int n = stage->n;
    pred.have = pred.prior = true;
    pred.pose = Pose2(25.0, 0.5, 0.1);
    pred.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
    stage->fitter.Linearize(testing_util::TrueReadings(layout, pred.pose), pred.pose,
                            &stage->fit.lin);
    stage->fit.lin.e.setZero();
    stage->fit.ok = true;
    stage->fit.m = n;
    stage->fit.covariance = Eigen::Vector3d(2e-4, 3e-4, 2e-6).asDiagonal();
    readings = testing_util::TrueReadings(layout, pred.pose);
  }
  // One sample with snapshot chi2 and innovation NIS.
  ConsistencyResult Sample(double chi2, double nis) {
    CableFit& f = stage->fit;
    f.chi2 = chi2;
    const double s_xx = f.covariance(0, 0) + pred.covariance(0, 0);
    f.pose = Pose2(pred.pose.x + std::sqrt(nis * s_xx), pred.pose.y, pred.pose.heading_rad);
    return stage->tests.Test(readings, All(stage->n), stage->n, f, pred, stage->fitter.solver());
  }
  Layout layout;
  PoseEstimatorOptions options;
  std::unique_ptr<Stage> stage;
  Prediction pred;
  Eigen::VectorXd readings;
};

TEST(ConsistencyTests, InnovationAloneAtItsThreeDofLimit) {
  Crafted c;
  const double limit = c.stage->thresholds.Chi2(3);
  EXPECT_FALSE(c.Sample(0.0, limit * (1 - 1e-9)).prior_disagrees);
  EXPECT_TRUE(c.Sample(0.0, limit * (1 + 1e-9)).prior_disagrees);
  // Not warmed up: the prediction judges nothing.
  c.pred.prior = false;
  const ConsistencyResult r = c.Sample(0.0, 100.0);
  EXPECT_FALSE(r.prior_disagrees);
  EXPECT_FALSE(r.detected);
}

// A fault that shows a little in both: chi2 and NIS each within their limits,
// the sum beyond chi2_{dof+3} (4 cables: 15.14, 21.11 and 23.51 at 1e-4).
TEST(ConsistencyTests, SnapshotPlusInnovationAtTheSummedDofLimit) {
  Crafted c;
  const Thresholds& t = c.stage->thresholds;
  const double chi2 = 14.0;
  ASSERT_LT(chi2, t.Chi2(1));
  const double nis_limit = t.Chi2(4) - chi2;  // 9.51
  ASSERT_LT(nis_limit, t.Chi2(3));
  ConsistencyResult r = c.Sample(chi2, nis_limit * (1 - 1e-9));
  EXPECT_FALSE(r.snapshot_inconsistent);
  EXPECT_FALSE(r.prior_disagrees);
  r = c.Sample(chi2, nis_limit * (1 + 1e-9));
  EXPECT_FALSE(r.snapshot_inconsistent);
  EXPECT_TRUE(r.prior_disagrees);
  EXPECT_TRUE(r.detected);
}

// Cable by cable: reading - predicted reading against Q^-1(p_fa / 2n) sqrt(
// sigma^2 + J P_pred J^T), J from cable_model.h; a cable that is not a
// candidate is not tested.
TEST(ConsistencyTests, EachCableAgainstItsPredictedReading) {
  Crafted c;
  const int n = c.stage->n;
  Eigen::VectorXd predicted;
  Eigen::MatrixXd J;
  PredictReadings(c.layout, c.pred.pose, &predicted, &J);
  const double k = NormalUpperQuantile(1e-4 / (2.0 * n));
  for (int i = 0; i < n; ++i) {
    const double sigma = c.layout.transducers[i].sigma;
    const double sd =
        std::sqrt(sigma * sigma + J.row(i) * c.pred.covariance * J.row(i).transpose());
    for (const double f : {1 - 1e-7, 1 + 1e-7}) {
      for (const double sign : {-1.0, 1.0}) {
        c.readings = predicted;
        c.readings[i] += sign * f * k * sd;
        EXPECT_EQ(c.Sample(0.0, 0.0).prior_disagrees, f > 1) << i << " " << f << " " << sign;
      }
    }
    // Far off, but not a candidate.
    c.readings = predicted;
    c.readings[i] += 1.0;
    std::vector<uint8_t> others = All(n);
    others[i] = 0;
    c.stage->fit.chi2 = 0.0;
    c.stage->fit.pose = c.pred.pose;
    EXPECT_FALSE(
        c.stage->tests
            .Test(c.readings, others, n - 1, c.stage->fit, c.pred, c.stage->fitter.solver())
            .prior_disagrees);
  }
}

// The window (2 samples): each sample's chi2 + NIS (4 dof) passes alone
// (<= 23.51), two of 20 sum to 40 > chi2_8 = 31.83; a sample that was not
// consistent empties the window.
TEST(ConsistencyTests, WindowSumsTheLastConsistentSamples) {
  Crafted c(2);
  const Thresholds& t = c.stage->thresholds;
  ASSERT_NEAR(t.WindowChi2(8), 31.8276, 1e-3);  // chi2_8 at 1e-4 (closed form: thresholds_test)
  EXPECT_FALSE(c.Sample(10.0, 10.0).prior_disagrees);  // nothing in the window yet
  c.stage->tests.Finish(true);
  EXPECT_TRUE(c.Sample(10.0, 10.0).prior_disagrees);
  // Cleared by an inconsistent sample: the same pair passes again.
  c.stage->tests.Finish(false);
  EXPECT_FALSE(c.Sample(10.0, 10.0).prior_disagrees);
  c.stage->tests.Finish(true);
  EXPECT_TRUE(c.Sample(10.0, 10.0).prior_disagrees);
  // Window 1: never a sum.
  Crafted one(1);
  one.Sample(10.0, 10.0);
  one.stage->tests.Finish(true);
  EXPECT_FALSE(one.Sample(10.0, 10.0).prior_disagrees);
}

// The window forgets: with 2 samples, after 23 then 0.5 were pushed the next
// 23 is judged with the 0.5 only (23.5 <= 31.83); had the 23 been kept the
// three would sum to 46.5 > chi2_12 = 39.13.
TEST(ConsistencyTests, WindowDropsItsOldestSample) {
  Crafted c(2);
  const Thresholds& t = c.stage->thresholds;
  ASSERT_GT(46.5, t.WindowChi2(12));
  EXPECT_FALSE(c.Sample(11.5, 11.5).prior_disagrees);
  c.stage->tests.Finish(true);
  EXPECT_FALSE(c.Sample(0.25, 0.25).prior_disagrees);
  c.stage->tests.Finish(true);
  EXPECT_FALSE(c.Sample(11.5, 11.5).prior_disagrees);
  // Window 3 keeps both: 23 + 0.5 + 23 = 46.5 > chi2_12.
  Crafted three(3);
  EXPECT_FALSE(three.Sample(11.5, 11.5).prior_disagrees);
  three.stage->tests.Finish(true);
  EXPECT_FALSE(three.Sample(0.25, 0.25).prior_disagrees);
  three.stage->tests.Finish(true);
  EXPECT_TRUE(three.Sample(11.5, 11.5).prior_disagrees);
}

// The persistent-bias EWMA: a constant standardised residual w0 on cable k
// gives ewma_s = w0 (1 - (1 - lambda)^s) after s samples, so the test fires
// first at the smallest s with |ewma_s| > limit, not a sample earlier.
TEST(ConsistencyTests, BiasEwmaFollowsItsRecursionAndFiresOnTime) {
  PoseEstimatorOptions o;
  o.white_error_fraction = 1.0;  // limit 0.98 at n = 5
  const Layout layout = FiveCableLayout();
  Stage s(layout, o);
  const int n = s.n;
  const Pose2 truth(27.0, 1.0, DegToRad(15));
  const int k = 3;
  Eigen::VectorXd r = testing_util::TrueReadings(layout, truth);
  r[k] += 3.0 * layout.transducers[k].sigma;
  s.fitter.FitSet(r, All(n), truth, nullptr, &s.fit);
  ASSERT_TRUE(s.fit.ok);
  ASSERT_FALSE(s.thresholds.Inconsistent(s.fit.chi2, 2));  // no snapshot test sees it
  std::vector<double> w(n);
  double best = 0.0, second = 0.0;
  for (int i = 0; i < n; ++i) {
    w[i] = StandardisedResidual(s.fit.lin, s.fit.covariance, i);
    const double a = std::abs(w[i]);
    if (a > best) {
      second = best;
      best = a;
    } else {
      second = std::max(second, a);
    }
  }
  ASSERT_EQ(std::abs(w[k]), best);
  const double lambda = o.bias_ewma_lambda, limit = s.thresholds.ewma;
  const int fires =
      static_cast<int>(std::ceil(std::log(1.0 - limit / best) / std::log(1.0 - lambda)));
  ASSERT_GT(fires, 2);
  std::vector<double> ewma(n, 0.0);
  for (int sample = 1; sample <= fires + 2; ++sample) {
    const ConsistencyResult c = s.tests.Test(r, All(n), n, s.fit, Prediction(), s.fitter.solver());
    for (int i = 0; i < n; ++i) {
      ewma[i] = (1 - lambda) * ewma[i] + lambda * w[i];
      EXPECT_NEAR(s.tests.ewma(i), ewma[i], 1e-12);
    }
    EXPECT_NEAR(s.tests.ewma(k), w[k] * (1 - std::pow(1 - lambda, sample)), 1e-12);
    if (sample < fires) {
      EXPECT_EQ(c.bias_suspect, -1) << sample;
      EXPECT_FALSE(c.detected);
    } else {
      EXPECT_EQ(c.bias_suspect, k) << sample << " fires at " << fires;
      EXPECT_NEAR(c.bias_mean_w, ewma[k], 1e-12);
      EXPECT_EQ(c.bias_ambiguous, second > 0.9 * best);
      EXPECT_TRUE(c.detected);
      EXPECT_FALSE(c.snapshot_inconsistent);
    }
    s.tests.Finish(true);
  }
  // A cable that is not a candidate has no history; ResetBias / Reset clear all.
  std::vector<uint8_t> four = All(n);
  four[0] = 0;
  s.fitter.FitSet(r, four, truth, nullptr, &s.fit);
  s.tests.Test(r, four, n - 1, s.fit, Prediction(), s.fitter.solver());
  EXPECT_EQ(s.tests.ewma(0), 0.0);
  EXPECT_NE(s.tests.ewma(k), 0.0);
  s.tests.ResetBias();
  for (int i = 0; i < n; ++i) EXPECT_EQ(s.tests.ewma(i), 0.0);
}

// One redundant cable: every |w_i| is the same, so a persistent bias is
// never isolable; without redundancy the EWMAs are not updated; lambda 0
// disables the test.
TEST(ConsistencyTests, BiasIsAmbiguousWithFourCablesAndOffWithoutRedundancy) {
  PoseEstimatorOptions o;
  o.white_error_fraction = 1.0;
  const Layout layout = NominalLayout();
  const Pose2 truth(27.0, 1.0, DegToRad(15));
  Eigen::VectorXd r = testing_util::TrueReadings(layout, truth);
  r[1] += 4.0 * layout.transducers[1].sigma;
  {
    Stage s(layout, o);
    s.fitter.FitSet(r, All(4), truth, nullptr, &s.fit);
    ConsistencyResult c;
    for (int k = 0; k < 60 && c.bias_suspect < 0; ++k)
      c = s.tests.Test(r, All(4), 4, s.fit, Prediction(), s.fitter.solver());
    ASSERT_GE(c.bias_suspect, 0);
    EXPECT_TRUE(c.bias_ambiguous);
    // Three cables: the EWMAs keep their values.
    const double before = s.tests.ewma(0);
    const std::vector<uint8_t> three = {1, 1, 1, 0};
    s.fitter.FitSet(r, three, truth, nullptr, &s.fit);
    EXPECT_EQ(s.tests.Test(r, three, 3, s.fit, Prediction(), s.fitter.solver()).bias_suspect, -1);
    EXPECT_EQ(s.tests.ewma(0), before);
    s.tests.Reset();
    EXPECT_EQ(s.tests.ewma(0), 0.0);
  }
  {
    o.bias_ewma_lambda = 0.0;
    Stage s(layout, o);
    s.fitter.FitSet(r, All(4), truth, nullptr, &s.fit);
    for (int k = 0; k < 100; ++k)
      EXPECT_EQ(s.tests.Test(r, All(4), 4, s.fit, Prediction(), s.fitter.solver()).bias_suspect,
                -1);
  }
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
