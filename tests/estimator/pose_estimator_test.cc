#include "estimator/pose_estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "estimator/covariance_model.h"
#include "simulator/maneuver.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::NoisyReadings;
using testing_util::RandomLayout;
using testing_util::RandomPose;
using testing_util::SigmaErrors;
using testing_util::TrueReadings;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The suite-wide rule: a pose reported ok or excluded is never more than 5
// sigma (of its own covariance) off in x, y or heading.
void ExpectTrustworthy(const PoseReport& r, const Pose2& truth, const char* where) {
  if (r.status != PoseStatus::kOk && r.status != PoseStatus::kExcluded) return;
  const Eigen::Vector3d z = SigmaErrors(r.pose, truth, r.covariance);
  EXPECT_LT(z.maxCoeff(), 5.0) << where << " t " << r.t << " status " << PoseStatusName(r.status)
                               << " excluded '" << r.excluded_ids << "' z " << z.transpose();
}

TEST(PoseEstimator, StatusNames) {
  EXPECT_STREQ(PoseStatusName(PoseStatus::kOk), "ok");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kExcluded), "excluded");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kAlarm), "alarm");
  EXPECT_STREQ(PoseStatusName(PoseStatus::kInvalid), "invalid");
}

// Property pose -> readings -> pose through the whole estimator, from a cold
// start (closed form for the nominal 2 x 2 layout, heading scan otherwise),
// for random layouts of 4 to 8 cables with height differences (mostly without
// a closed form), and then along a short track.
TEST(PoseEstimator, NoiseFreeReadingsGiveTheTruePose) {
  std::mt19937 rng(21);
  int runs = 0;
  for (int m = 4; m <= 8; ++m) {
    for (int trial = 0; trial < 25; ++trial) {
      const Layout layout = RandomLayout(m, &rng);
      const Pose2 truth = RandomPose(&rng);
      if (!testing_util::WellConditioned(layout, truth)) continue;
      ++runs;
      PoseEstimator estimator(layout);
      ASSERT_TRUE(estimator.status().ok());
      for (int k = 0; k < 3; ++k) {
        const Pose2 p(truth.x + 0.05 * k, truth.y, truth.heading_rad + 0.002 * k);
        const PoseReport& r = estimator.Update(0.2 * k, TrueReadings(layout, p));
        ASSERT_EQ(r.status, PoseStatus::kOk) << r.message << " m " << m;
        EXPECT_NEAR(r.pose.x, p.x, 1e-9) << "m " << m << " trial " << trial;
        EXPECT_NEAR(r.pose.y, p.y, 1e-9);
        EXPECT_NEAR(WrapAngle(r.pose.heading_rad - p.heading_rad), 0.0, 1e-9);
        EXPECT_EQ(r.num_used, m);
        EXPECT_TRUE(std::isfinite(r.hpl));
        EXPECT_TRUE(r.excluded_ids.empty());
      }
    }
  }
  EXPECT_GT(runs, 60);
  // The nominal layout (closed form start, mirror-free answer).
  const Layout nominal = testing_util::NominalLayout();
  PoseEstimator estimator(nominal);
  for (int k = 0; k < 50; ++k) {
    const Pose2 truth = RandomPose(&rng);
    estimator.Reset();
    const PoseReport& r = estimator.Update(0, TrueReadings(nominal, truth));
    ASSERT_EQ(r.status, PoseStatus::kOk) << r.message;
    EXPECT_NEAR(r.pose.x, truth.x, 1e-9);
    EXPECT_NEAR(r.pose.y, truth.y, 1e-9);
    EXPECT_NEAR(WrapAngle(r.pose.heading_rad - truth.heading_rad), 0.0, 1e-9);
  }
}

// Three cables: no redundancy. Started near the truth (a track), the
// estimator follows the true solution exactly; hpl is infinite (no fault could
// be detected).
TEST(PoseEstimator, ThreeCablesFollowTheTrack) {
  std::mt19937 rng(22);
  int cold_starts = 0, tracked = 0;
  for (int trial = 0; trial < 80 && tracked < 15; ++trial) {
    const Layout layout = RandomLayout(3, &rng);
    const Pose2 truth = RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    ++cold_starts;
    PoseEstimator estimator(layout);
    const PoseReport& first = estimator.Update(0, TrueReadings(layout, truth));
    ASSERT_NE(first.status, PoseStatus::kInvalid) << first.message;
    // Whatever exact solution the cold start found fits the readings.
    EXPECT_LT(first.chi2, 1e-12);
    // Another exact root is a valid cold start, but not the track under test.
    if (std::abs(first.pose.x - truth.x) > 1e-6) continue;
    ++tracked;
    for (int k = 1; k < 20; ++k) {
      const Pose2 p(truth.x + 0.08 * k, truth.y - 0.02 * k, truth.heading_rad + 0.004 * k);
      const PoseReport& r = estimator.Update(0.2 * k, TrueReadings(layout, p));
      ASSERT_EQ(r.status, PoseStatus::kOk) << r.message;
      EXPECT_NEAR(r.pose.x, p.x, 1e-9);
      EXPECT_NEAR(r.pose.y, p.y, 1e-9);
      EXPECT_NEAR(WrapAngle(r.pose.heading_rad - p.heading_rad), 0.0, 1e-9);
      EXPECT_TRUE(std::isinf(r.hpl));
    }
  }
  // The tracking itself ran on at least ten layouts (counted after the
  // cold start found the true root).
  std::printf("three cables: %d cold starts, %d tracked\n", cold_starts, tracked);
  EXPECT_GE(tracked, 10);
}

struct MonteCarloStats {
  int n = 0;
  double nees = 0;
  Eigen::Vector3d sq_error = Eigen::Vector3d::Zero();
  Eigen::Vector3d predicted_var = Eigen::Vector3d::Zero();
  int not_ok = 0;
  int hpl_exceeded = 0;
  int geometry_alarms = 0;
};

// Gaussian noise on a layout along a maneuver: NEES and efficiency of the
// reported covariance.
MonteCarloStats RunMonteCarlo(const Layout& layout, const Maneuver& maneuver, int repeats,
                              uint32_t seed) {
  std::mt19937 rng(seed);
  MonteCarloStats s;
  for (int rep = 0; rep < repeats; ++rep) {
    PoseEstimator estimator(layout);
    for (double t : maneuver.SampleTimes(5.0)) {
      const Pose2 truth = maneuver.PoseAt(t);
      const PoseReport& r = estimator.Update(t, NoisyReadings(layout, truth, &rng));
      ExpectTrustworthy(r, truth, "monte carlo");
      if (r.status != PoseStatus::kOk) {
        ++s.not_ok;
        if (r.message.find("weak geometry") != std::string::npos ||
            r.message.find("degenerate") != std::string::npos)
          ++s.geometry_alarms;
        continue;
      }
      const Eigen::Vector3d e = testing_util::PoseError(r.pose, truth);
      s.nees += e.dot(r.covariance.ldlt().solve(e));
      s.sq_error += e.cwiseProduct(e);
      s.predicted_var += r.covariance.diagonal();
      if (std::hypot(e[0], e[1]) > r.hpl) ++s.hpl_exceeded;
      ++s.n;
    }
  }
  return s;
}

// NEES of a correct 3-dof covariance averages 3 with standard deviation
// sqrt(6 / n) (chi-square, 3 dof); over n >= 2000 samples, 3 +- 0.17 is 3
// sigma. Efficiency: the least-squares fit attains the Cramer-Rao bound, so
// the RMS error matches the covariance's prediction (within 10 pct).
void ExpectHonest(const MonteCarloStats& s, const char* what) {
  ASSERT_GT(s.n, 2000) << what;
  const double nees = s.nees / s.n;
  EXPECT_NEAR(nees, 3.0, 3 * std::sqrt(6.0 / s.n)) << what;
  for (int k = 0; k < 3; ++k) {
    const double rms = std::sqrt(s.sq_error[k] / s.n);
    const double predicted = std::sqrt(s.predicted_var[k] / s.n);
    EXPECT_NEAR(rms / predicted, 1.0, 0.1) << what << " component " << k;
  }
  // False alarms: at p_fa = 1e-3 per test, a handful at most (weak-geometry
  // and branch alarms of the crosscut's near-singular poses are counted apart).
  EXPECT_LT(s.not_ok - s.geometry_alarms, 0.01 * s.n) << what;
  EXPECT_EQ(s.hpl_exceeded, 0) << what;
  std::printf(
      "%s: %d samples, NEES %.3f, RMS/predicted x %.3f y %.3f heading %.3f, "
      "%d not ok (%d weak geometry)\n",
      what, s.n, nees, std::sqrt(s.sq_error[0] / s.predicted_var[0]),
      std::sqrt(s.sq_error[1] / s.predicted_var[1]), std::sqrt(s.sq_error[2] / s.predicted_var[2]),
      s.not_ok, s.geometry_alarms);
}

TEST(PoseEstimator, MonteCarloNeesAndEfficiencyNominalCrosscut) {
  Maneuver crosscut;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &crosscut));
  const MonteCarloStats s = RunMonteCarlo(testing_util::NominalLayout(), crosscut, 7, 31);
  ExpectHonest(s, "nominal crosscut");
}

TEST(PoseEstimator, MonteCarloNeesAndEfficiencyRandomLayouts) {
  std::mt19937 rng(32);
  Maneuver m = Maneuver::Smoothstep("short", Pose2(15, 0, 0), Pose2(25, 2, DegToRad(20)));
  MonteCarloStats total;
  int layouts = 0;
  for (int trial = 0; trial < 40 && layouts < 8; ++trial) {
    const Layout layout = RandomLayout(5 + trial % 4, &rng);
    bool good = true;
    for (double t : {0.0, 0.5 * m.duration(), m.duration()})
      good = good && testing_util::WellConditioned(layout, m.PoseAt(t));
    if (!good) continue;
    ++layouts;
    const MonteCarloStats s = RunMonteCarlo(layout, m, 2, 33 + trial);
    total.n += s.n;
    total.nees += s.nees;
    total.sq_error += s.sq_error;
    total.predicted_var += s.predicted_var;
    total.not_ok += s.not_ok;
    total.hpl_exceeded += s.hpl_exceeded;
    total.geometry_alarms += s.geometry_alarms;
  }
  ExpectHonest(total, "random layouts");
}

// Machine on the anchor line: the nominal attachments sit right under the
// anchors at pose (0, 0, 0), every cable is vertical, the Jacobian vanishes.
TEST(PoseEstimator, MachineOnTheAnchorLineGivesAStatus) {
  const Layout layout = testing_util::NominalLayout();
  PoseEstimator estimator(layout);
  const PoseReport& r = estimator.Update(0, TrueReadings(layout, Pose2(0, 0, 0)));
  EXPECT_TRUE(r.status == PoseStatus::kInvalid || r.status == PoseStatus::kAlarm)
      << PoseStatusName(r.status);
  EXPECT_FALSE(r.message.empty());
  // And on the way there, never a confident wrong pose.
  estimator.Reset();
  for (int k = 0; k <= 50; ++k) {
    const Pose2 truth(2.0 - 0.04 * k, 0, 0);
    const PoseReport& q = estimator.Update(0.2 * k, TrueReadings(layout, truth));
    ExpectTrustworthy(q, truth, "towards the anchor line");
  }
}

// Parallel cables: three anchors and three attachments on lines x = 0, joined
// straight across, at heading 0 every cable runs along x: nothing fixes y.
TEST(PoseEstimator, ParallelCablesGiveAStatus) {
  Layout layout;
  layout.name = "parallel";
  for (int k = 0; k < 3; ++k) {
    layout.anchors.push_back({"A" + std::to_string(k), {0.0, -4.0 + 4.0 * k, 3.5}});
    layout.attachments.push_back({"M" + std::to_string(k), {0.0, -4.0 + 4.0 * k, 3.5}});
    Transducer t;
    t.id = "T" + std::to_string(k);
    t.anchor = k;
    t.attachment = k;
    t.range = 62.5;
    t.sigma = 0.0208;
    layout.transducers.push_back(t);
  }
  ASSERT_TRUE(ValidateLayout(layout, "parallel").ok());
  PoseEstimator estimator(layout);
  const PoseReport& r = estimator.Update(0, TrueReadings(layout, Pose2(20, 0, 0)));
  EXPECT_EQ(r.status, PoseStatus::kInvalid) << r.message;
  EXPECT_NE(r.message.find("degenerate"), std::string::npos) << r.message;
}

TEST(PoseEstimator, BadInputGivesAStatus) {
  const Layout layout = testing_util::NominalLayout();
  PoseEstimator estimator(layout);
  const Pose2 truth(20, 1, 0.1);
  Eigen::VectorXd good = TrueReadings(layout, truth);
  EXPECT_EQ(estimator.Update(0, good).status, PoseStatus::kOk);

  const PoseReport& wrong_size = estimator.Update(0.2, Eigen::VectorXd::Zero(3));
  EXPECT_EQ(wrong_size.status, PoseStatus::kInvalid);
  EXPECT_NE(wrong_size.message.find("expected 4"), std::string::npos) << wrong_size.message;

  EXPECT_EQ(estimator.Update(kNaN, good).status, PoseStatus::kInvalid);
  EXPECT_EQ(estimator.Update(std::numeric_limits<double>::infinity(), good).status,
            PoseStatus::kInvalid);
  const PoseReport& back = estimator.Update(-1.0, good);
  EXPECT_EQ(back.status, PoseStatus::kInvalid);
  EXPECT_NE(back.message.find("backwards"), std::string::npos);

  // Every reading NaN / inf: too few usable readings.
  Eigen::VectorXd bad = good;
  bad << kNaN, std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
      kNaN;
  const PoseReport& r = estimator.Update(0.4, bad);
  EXPECT_EQ(r.status, PoseStatus::kInvalid);
  EXPECT_EQ(r.transducers[0].reason, "missing");
  EXPECT_EQ(r.transducers[1].reason, "missing");
  EXPECT_EQ(r.excluded_ids, "T1;T2;T3;T4");

  // One infinite reading: left out, the other three give the pose.
  Eigen::VectorXd one = TrueReadings(layout, truth);
  one[2] = std::numeric_limits<double>::infinity();
  const PoseReport& e = estimator.Update(0.6, one);
  EXPECT_EQ(e.status, PoseStatus::kExcluded) << e.message;
  EXPECT_EQ(e.excluded_ids, "T3");
  EXPECT_FALSE(e.transducers[2].used);
  EXPECT_EQ(e.transducers[2].reason, "missing");
  EXPECT_NEAR(e.pose.x, truth.x, 1e-9);

  // A bad layout: a status, every Update invalid.
  Layout broken = layout;
  broken.transducers[0].sigma = -1;
  PoseEstimator bad_estimator(broken);
  EXPECT_FALSE(bad_estimator.status().ok());
  EXPECT_EQ(bad_estimator.Update(0, good).status, PoseStatus::kInvalid);
  // Bad options too.
  PoseEstimatorOptions o;
  o.false_alarm_probability = 2.0;
  PoseEstimator bad_options(layout, o);
  EXPECT_FALSE(bad_options.status().ok());
  EXPECT_EQ(bad_options.Update(0, good).status, PoseStatus::kInvalid);
}

// A gap longer than max_gap_s restarts the track.
TEST(PoseEstimator, GapRestartsTheTrack) {
  const Layout layout = testing_util::NominalLayout();
  PoseEstimator estimator(layout);
  std::mt19937 rng(41);
  EXPECT_TRUE(estimator.Update(0, NoisyReadings(layout, Pose2(20, 0, 0), &rng)).restarted);
  EXPECT_FALSE(estimator.Update(0.2, NoisyReadings(layout, Pose2(20, 0, 0), &rng)).restarted);
  const PoseReport& r = estimator.Update(5.0, NoisyReadings(layout, Pose2(30, 2, 0.3), &rng));
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.status, PoseStatus::kOk) << r.message;
  EXPECT_NEAR(r.pose.x, 30, 0.2);
}

// The per-transducer report: residuals, normalised residuals.
TEST(PoseEstimator, TransducerReport) {
  const Layout layout = testing_util::NominalLayout();
  PoseEstimator estimator(layout);
  const Pose2 truth(25, -1, 0.2);
  Eigen::VectorXd r = TrueReadings(layout, truth);
  r[1] += 0.01;  // half a sigma: consistent
  const PoseReport& rep = estimator.Update(0, r);
  ASSERT_EQ(rep.status, PoseStatus::kOk);
  ASSERT_EQ(rep.transducers.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(rep.transducers[i].used);
    EXPECT_EQ(rep.transducers[i].reason, "");
    EXPECT_TRUE(std::isfinite(rep.transducers[i].residual));
  }
  // With one redundancy all four standardised residuals have the same
  // magnitude (one parity direction), and chi2 = w^2 (Baarda).
  const double w = std::abs(rep.transducers[0].normalized_residual);
  for (int i = 1; i < 4; ++i)
    EXPECT_NEAR(std::abs(rep.transducers[i].normalized_residual), w, 1e-6);
  EXPECT_NEAR(w * w, rep.chi2, 1e-6);
  EXPECT_EQ(rep.dof, 1);
}

}  // namespace
}  // namespace wirepose
