// Transducer health stage (estimator/internal/transducer_health.h): which
// readings enter a sample's fit, exclusion and readmission, and the history
// the rate check compares with.
//
// The stage is driven sample by sample as the estimator drives it: Check, then
// (what the fit and the tests decide, set by hand here) Finish with the
// residuals at the reported pose. Expected counts come from the contract
// (readmission after exactly recovery_samples consistent trusted samples),
// expected rate bounds from the SCENARIO.md speed limits by hand.
#include "estimator/internal/transducer_health.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "estimator/internal/thresholds.h"
#include "estimator/pose2.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// SCENARIO.md: 0.54 ft/s, 3.23 deg/s (the estimator's defaults, converted to
// the layout's feet).
ReadingCheckLimits ScenarioLimits() {
  ReadingCheckLimits l;
  l.max_speed = 0.54;
  l.max_yaw_rate_rad_per_s = DegToRad(3.23);
  l.rate_margin = 1.2;
  l.rate_tolerance_sigmas = 5.0;
  l.range_tolerance_sigmas = 5.0;
  return l;
}

// One stage with its reports, driven like the estimator drives it.
struct Harness {
  explicit Harness(const Layout& l, const PoseEstimatorOptions& o = PoseEstimatorOptions())
      : layout(l),
        options(o),
        health(layout, options, ScenarioLimits()),
        reports(layout.num_transducers()),
        none(layout.num_transducers(), 0) {}

  int Check(double t, const Eigen::VectorXd& r) { return health.Check(t, r, &reports); }
  // Ends the sample: the fit used the candidates (unless `used` is given),
  // each reading's residual at the reported pose is `residual_sigmas` of its
  // own sigma.
  void Finish(double t, const Eigen::VectorXd& r, bool trusted, double residual_sigmas = 0.0,
              const std::vector<uint8_t>* just_isolated = nullptr) {
    for (int i = 0; i < layout.num_transducers(); ++i)
      reports[i].residual = residual_sigmas * layout.transducers[i].sigma;
    health.Finish(t, r, trusted, health.candidates(), just_isolated ? *just_isolated : none,
                  reports, w);
  }
  bool Candidate(int i) const { return health.candidates()[i] != 0; }

  Layout layout;
  PoseEstimatorOptions options;
  TransducerHealth health;
  std::vector<TransducerReport> reports;
  std::vector<uint8_t> none;
  double w = Thresholds(PoseEstimatorOptions(), 5).w;  // 3.89 at p_fa 1e-4
};

Eigen::VectorXd Readings(const Layout& layout) {
  return testing_util::TrueReadings(layout, Pose2(25.0, 0.5, DegToRad(10)));
}

TEST(TransducerHealth, EachCheckGivesItsReasonAndOnlyPassingReadingsAreCandidates) {
  Harness h(testing_util::FiveCableLayout());
  Eigen::VectorXd r = Readings(h.layout);
  r[1] = kNaN;
  r[2] = -0.2;        // < -5 sigma (-0.104)
  r[4] = 62.5 + 0.2;  // > range + 5 sigma
  EXPECT_EQ(h.Check(0.0, r), 2);
  EXPECT_TRUE(h.Candidate(0));
  EXPECT_FALSE(h.Candidate(1));
  EXPECT_FALSE(h.Candidate(2));
  EXPECT_TRUE(h.Candidate(3));
  EXPECT_FALSE(h.Candidate(4));
  EXPECT_EQ(h.reports[0].reason, "");
  EXPECT_EQ(h.reports[1].reason, "missing");
  EXPECT_EQ(h.reports[2].reason, "under_range");
  EXPECT_EQ(h.reports[3].reason, "");
  EXPECT_EQ(h.reports[4].reason, "over_range");
  EXPECT_EQ(h.health.check(1), ReadingCheck::kMissing);
  EXPECT_EQ(h.health.check(2), ReadingCheck::kUnderRange);
  EXPECT_EQ(h.health.check(4), ReadingCheck::kOverRange);
  // Out of range excludes (newly); a missing reading does not.
  EXPECT_FALSE(h.health.newly_failed(1));
  EXPECT_TRUE(h.health.newly_failed(2));
  EXPECT_TRUE(h.health.newly_failed(4));
  EXPECT_TRUE(h.health.any_newly_failed());
}

TEST(TransducerHealth, AMissingReadingIsLeftOutOfItsSampleOnly) {
  Harness h(testing_util::NominalLayout());
  Eigen::VectorXd r = Readings(h.layout);
  const double good = r[3];
  r[3] = kNaN;
  EXPECT_EQ(h.Check(0.0, r), 3);
  EXPECT_FALSE(h.Candidate(3));
  EXPECT_FALSE(h.health.any_newly_failed());
  h.Finish(0.0, r, true);
  r[3] = good;
  EXPECT_EQ(h.Check(0.2, r), 4);
  EXPECT_TRUE(h.Candidate(3));
  EXPECT_EQ(h.reports[3].reason, "");
}

// Readmission after exactly recovery_samples consistent trusted samples, not
// one earlier; the failing sample itself does not count.
TEST(TransducerHealth, ReadmittedAfterExactlyRecoverySamplesConsistentSamples) {
  for (int recovery : {1, 3, 10}) {
    PoseEstimatorOptions o;
    o.recovery_samples = recovery;
    Harness h(testing_util::FiveCableLayout(), o);
    Eigen::VectorXd r = Readings(h.layout);
    const double good = r[2];
    r[2] = 70.0;  // over range
    h.Check(0.0, r);
    ASSERT_TRUE(h.health.newly_failed(2));
    h.Finish(0.0, r, true);
    r[2] = good;
    double t = 0.0;
    for (int k = 1; k <= recovery; ++k) {
      t += 0.2;
      EXPECT_EQ(h.Check(t, r), 4) << "recovery " << recovery << " sample " << k;
      EXPECT_FALSE(h.Candidate(2));
      // "excluded" until it has been consistent once, then "recovering".
      EXPECT_EQ(h.reports[2].reason, k == 1 ? "excluded" : "recovering") << k;
      EXPECT_FALSE(h.health.newly_failed(2));  // excluded already
      h.Finish(t, r, true, 1.0);
    }
    EXPECT_EQ(h.Check(t + 0.2, r), 5) << recovery;
    EXPECT_TRUE(h.Candidate(2));
    EXPECT_EQ(h.reports[2].reason, "");
  }
}

// "Consecutive": a residual beyond w (in its own sigma) or an untrusted
// sample starts the count again.
TEST(TransducerHealth, AnInconsistentOrUntrustedSampleRestartsTheCount) {
  for (const bool untrusted : {false, true}) {
    Harness h(testing_util::FiveCableLayout());  // recovery_samples 10
    Eigen::VectorXd r = Readings(h.layout);
    h.Check(0.0, r);
    h.health.Exclude(1);
    std::vector<uint8_t> just(5, 0);
    just[1] = 1;
    h.Finish(0.0, r, true, 0.0, &just);
    double t = 0.0;
    auto step = [&](bool trusted, double z) {
      t += 0.2;
      h.Check(t, r);
      const bool candidate = h.Candidate(1);
      h.Finish(t, r, trusted, z);
      return candidate;
    };
    for (int k = 0; k < 9; ++k) EXPECT_FALSE(step(true, 0.5));
    // The tenth breaks the run (a residual beyond -w counts as beyond w).
    EXPECT_FALSE(untrusted ? step(false, 0.5) : step(true, -1.01 * h.w));
    for (int k = 0; k < 10; ++k) EXPECT_FALSE(step(true, -0.5)) << untrusted << " " << k;
    EXPECT_TRUE(step(true, 0.0)) << untrusted;
  }
}

// The readmission test is |residual| <= w sigma_i with the transducer's own
// sigma (0.05 on T2, 0.0208 on T1): the largest residual whose ratio is w
// passes, the next double does not; T1 with T2's residual (2.4 w) stays out.
TEST(TransducerHealth, ReadmissionThresholdIsWInTheTransducersOwnSigma) {
  Layout layout = testing_util::FiveCableLayout();
  layout.transducers[1].sigma = 0.05;
  PoseEstimatorOptions o;
  o.recovery_samples = 1;
  for (const bool above : {false, true}) {
    Harness h(layout, o);
    const double w = h.w;
    double limit = w * 0.05;  // the largest residual with residual / 0.05 <= w
    while (limit / 0.05 > w) limit = std::nextafter(limit, 0.0);
    while (std::nextafter(limit, 1.0) / 0.05 <= w) limit = std::nextafter(limit, 1.0);
    const Eigen::VectorXd r = Readings(layout);
    h.Check(0.0, r);
    h.health.Exclude(0);
    h.health.Exclude(1);
    std::vector<uint8_t> just(5, 0);
    just[0] = just[1] = 1;
    h.Finish(0.0, r, true, 0.0, &just);
    h.Check(0.2, r);
    for (TransducerReport& tr : h.reports) tr.residual = 0.0;
    h.reports[1].residual = above ? std::nextafter(limit, 1.0) : limit;
    h.reports[0].residual = limit;
    h.health.Finish(0.2, r, true, h.health.candidates(), h.none, h.reports, w);
    h.Check(0.4, r);
    EXPECT_EQ(h.Candidate(1), !above) << above;
    EXPECT_FALSE(h.Candidate(0));
  }
}

// An isolation's own sample is no readmission step ("just isolated"): the
// count starts at the next one.
TEST(TransducerHealth, TheIsolatingSampleDoesNotCount) {
  PoseEstimatorOptions o;
  o.recovery_samples = 2;
  Harness h(testing_util::FiveCableLayout(), o);
  const Eigen::VectorXd r = Readings(h.layout);
  h.Check(0.0, r);
  h.health.Exclude(4);
  std::vector<uint8_t> just(5, 0);
  just[4] = 1;
  h.Finish(0.0, r, true, 0.0, &just);
  h.Check(0.2, r);
  EXPECT_FALSE(h.Candidate(4));
  h.Finish(0.2, r, true);
  h.Check(0.4, r);
  EXPECT_FALSE(h.Candidate(4));  // one consistent sample of two
  h.Finish(0.4, r, true);
  h.Check(0.6, r);
  EXPECT_TRUE(h.Candidate(4));
}

// Exclusions must not starve the fit: below three candidates the excluded
// transducers with a passing reading come back at once; one whose reading
// fails stays out.
TEST(TransducerHealth, ExclusionsNeverLeaveFewerThanThreeWhenReadingsPass) {
  Harness h(testing_util::NominalLayout());
  Eigen::VectorXd r = Readings(h.layout);
  h.Check(0.0, r);
  h.health.Exclude(0);
  h.health.Exclude(1);
  EXPECT_EQ(h.Check(0.2, r), 4);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(h.reports[i].reason, "") << i;
  // Readmitted for good (their count is not pending).
  h.Finish(0.2, r, true);
  EXPECT_EQ(h.Check(0.4, r), 4);
  // One excluded, one missing: 2 left, so the excluded one comes back.
  h.health.Exclude(0);
  r[2] = kNaN;
  EXPECT_EQ(h.Check(0.6, r), 3);
  EXPECT_TRUE(h.Candidate(0));
  // Excluded with a failing reading: not readmitted, the sample has 2.
  Harness g(testing_util::NominalLayout());
  Eigen::VectorXd q = Readings(g.layout);
  g.Check(0.0, q);
  g.health.Exclude(3);
  q[0] = kNaN;
  q[3] = -1.0;  // under range
  EXPECT_EQ(g.Check(0.2, q), 2);
  EXPECT_FALSE(g.Candidate(3));
}

// The rate bound by hand for T1 (attachment M9 at |b_xy| = 4 ft):
// 1.2 (0.54 + 0.056374 * 4) dt + 5 sqrt(2) 0.0208, dt from the last reading
// of that transducer in a trusted pose.
double RateBound(double dt) {
  return 1.2 * (0.54 + 3.23 * kPi / 180.0 * 4.0) * dt + 5.0 * std::sqrt(2.0) * 0.0208;
}

TEST(TransducerHealth, RateIsCheckedAgainstTheLastReadingOfATrustedPose) {
  EXPECT_NEAR(RateBound(0.2), 0.3308, 1e-4);
  EXPECT_NEAR(RateBound(0.4), 0.5145, 1e-4);
  const Layout layout = testing_util::NominalLayout();
  const Eigen::VectorXd r0 = Readings(layout);
  for (const bool middle_trusted : {true, false}) {
    Harness h(layout);
    h.Check(0.0, r0);
    h.Finish(0.0, r0, true);
    // 0.2 s later, 0.9 of the bound: passes.
    Eigen::VectorXd r1 = r0;
    r1[0] += 0.9 * RateBound(0.2);
    EXPECT_EQ(h.Check(0.2, r1), 4);
    h.Finish(0.2, r1, middle_trusted);
    // 0.4 s after r0, 1.01 of its bound, but only 0.22 from r1 (< 0.33):
    // a rate failure only if the untrusted r1 was not remembered.
    Eigen::VectorXd r2 = r0;
    r2[0] += 1.01 * RateBound(0.4);
    ASSERT_LT(r2[0] - r1[0], RateBound(0.2));
    h.Check(0.4, r2);
    EXPECT_EQ(h.health.check(0), middle_trusted ? ReadingCheck::kPass : ReadingCheck::kRate)
        << middle_trusted;
    if (!middle_trusted) {
      EXPECT_EQ(h.reports[0].reason, "rate");
      EXPECT_TRUE(h.health.newly_failed(0));
      EXPECT_FALSE(h.Candidate(0));
    }
  }
  // Just inside and just outside the bound.
  for (const double f : {0.99, 1.01}) {
    Harness h(layout);
    h.Check(0.0, r0);
    h.Finish(0.0, r0, true);
    Eigen::VectorXd r = r0;
    r[0] -= f * RateBound(0.2);
    h.Check(0.2, r);
    EXPECT_EQ(h.health.check(0), f < 1 ? ReadingCheck::kPass : ReadingCheck::kRate) << f;
  }
}

TEST(TransducerHealth, NoRateCheckAfterAGapOrForACableTheFitDidNotUse) {
  const Layout layout = testing_util::NominalLayout();
  const Eigen::VectorXd r0 = Readings(layout);
  Harness h(layout);  // max_gap_s 1
  h.Check(0.0, r0);
  h.Finish(0.0, r0, true);
  Eigen::VectorXd r = r0;
  r[1] += 3.0;      // far beyond any bound
  h.Check(1.2, r);  // 1.2 s > max_gap_s: no history
  EXPECT_EQ(h.health.check(1), ReadingCheck::kPass);
  // A cable the trusted fit did not use keeps its older reading.
  Harness g(layout);
  g.Check(0.0, r0);
  std::vector<uint8_t> used = {1, 1, 1, 0};
  for (TransducerReport& tr : g.reports) tr.residual = 0.0;
  g.health.Finish(0.0, r0, true, used, g.none, g.reports, g.w);
  Eigen::VectorXd q = r0;
  q[3] += 5.0;
  g.Check(0.2, q);
  EXPECT_EQ(g.health.check(3), ReadingCheck::kPass);  // no history for T4
  EXPECT_EQ(g.health.check(0), ReadingCheck::kPass);
}

// A transducer that passes readmission steps has its reading remembered too,
// so the rate check after its return compares with where it is now.
TEST(TransducerHealth, ReadmissionStepsRefreshTheRateHistory) {
  const Layout layout = testing_util::FiveCableLayout();
  PoseEstimatorOptions o;
  o.recovery_samples = 3;
  Harness h(layout, o);
  Eigen::VectorXd r = Readings(layout);
  h.Check(0.0, r);
  h.Finish(0.0, r, true);
  h.health.Exclude(0);
  std::vector<uint8_t> just(5, 0);
  just[0] = 1;
  h.Check(0.2, r);
  h.Finish(0.2, r, true, 0.0, &just);
  // While recovering, T1 moves 0.3 ft a sample (< 0.33, the 0.2 s bound), 0.9
  // ft in all: against its reading at t = 0 that is beyond the 0.8 s bound
  // (0.88).
  double t = 0.2;
  for (int k = 1; k <= 3; ++k) {
    t += 0.2;
    r[0] += 0.3;
    h.Check(t, r);
    EXPECT_EQ(h.health.check(0), ReadingCheck::kPass) << k;
    h.Finish(t, r, true);
  }
  ASSERT_GT(0.9, RateBound(0.8));
  t += 0.2;
  h.Check(t, r);
  EXPECT_TRUE(h.Candidate(0));
  EXPECT_EQ(h.health.check(0), ReadingCheck::kPass);
}

// The header does not say what a missing reading does to a recovering
// transducer's count; pinned as implemented: it neither counts nor restarts
// it (the samples around it are still consecutive consistent ones).
TEST(TransducerHealth, AMissingReadingNeitherCountsNorRestartsRecovery) {
  PoseEstimatorOptions o;
  o.recovery_samples = 4;
  Harness h(testing_util::FiveCableLayout(), o);
  Eigen::VectorXd r = Readings(h.layout);
  h.Check(0.0, r);
  h.health.Exclude(2);
  std::vector<uint8_t> just(5, 0);
  just[2] = 1;
  h.Finish(0.0, r, true, 0.0, &just);
  double t = 0.0;
  auto step = [&](bool missing) {
    t += 0.2;
    Eigen::VectorXd q = r;
    if (missing) q[2] = kNaN;
    h.Check(t, q);
    const bool candidate = h.Candidate(2);
    h.Finish(t, q, true);
    return candidate;
  };
  EXPECT_FALSE(step(false));
  EXPECT_FALSE(step(false));
  EXPECT_FALSE(step(true));
  EXPECT_FALSE(step(false));
  EXPECT_FALSE(step(false));  // the fourth consistent one
  EXPECT_TRUE(step(false));
}

TEST(TransducerHealth, ResetForgetsExclusionsAndHistory) {
  const Layout layout = testing_util::FiveCableLayout();
  Harness h(layout);
  const Eigen::VectorXd r = Readings(layout);
  h.Check(0.0, r);
  h.Finish(0.0, r, true);
  h.health.Exclude(3);
  h.health.Reset();
  Eigen::VectorXd q = r;
  q[0] += 3.0;  // a rate failure against the forgotten history
  EXPECT_EQ(h.Check(0.2, q), 5);
  EXPECT_EQ(h.health.check(0), ReadingCheck::kPass);
  EXPECT_TRUE(h.Candidate(3));
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
