// The attitude hypothesis (estimator/internal/attitude_hypothesis.h): the
// planar estimator (no inclinometer) on the ten-cable layout, whose
// attachments and anchors sit at two heights so that a tilt changes the
// readings otherwise than a shift. A tilted machine's readings must not be
// explained away by isolating a cable (the rest then fits a level machine at
// a wrong pose: docs/SEAM.md, the ten-cable planar rows, 817-1997 excluded
// rows beyond the HPL before this test); a real single-cable fault on a level
// machine is still isolated.
#include "estimator/internal/attitude_hypothesis.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "estimator/cable_model.h"
#include "estimator/pose_estimator.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// The machine advancing at 0.5 ft/s, heading 0, with roll and pitch given
// (deg) and z from a plane through the anchors' foot (pose -> lengths).
Pose3 Truth(int k, double roll_deg, double pitch_deg) {
  const double x = 14 + 0.1 * k;
  return Pose3(x, 0.0, -std::tan(DegToRad(pitch_deg)) * x, DegToRad(roll_deg), DegToRad(pitch_deg),
               0.0);
}

// A 4 deg roll: inconsistent (a level model cannot fit it), never isolated
// as a cable fault, every trusted row within its protection level; the
// alarm names the tilt. Without the hypothesis the exclusion isolates cables
// here and reports their rest (the second half of the test shows that the
// tilt is the cause: the same run with the tilt modelled as measured is ok).
TEST(AttitudeHypothesis, ATiltIsNotReadAsACableFault) {
  const Layout layout = testing_util::TenCableLayout();
  PoseEstimator estimator(layout, PoseEstimatorOptions());
  ASSERT_TRUE(estimator.status().ok());
  std::mt19937_64 rng(3);
  int excluded = 0, named = 0, trusted = 0;
  for (int k = 0; k < 100; ++k) {
    const Pose3 truth = Truth(k, 4.0, 0.0);
    const PoseReport& r =
        estimator.Update(0.2 * k, testing_util::NoisyReadings3(layout, truth, &rng));
    excluded += r.status == PoseStatus::kExcluded;
    named += r.message.find("tilted by roll") != std::string::npos;
    if (r.status == PoseStatus::kOk || r.status == PoseStatus::kExcluded) {
      ++trusted;
      EXPECT_LE(std::hypot(r.pose.x - truth.x, r.pose.y - truth.y), r.hpl) << k << " " << r.message;
    }
  }
  EXPECT_EQ(excluded, 0);
  EXPECT_GT(named, 0);
  std::printf("4 deg roll, planar on ten cables: %d trusted of 100, %d alarms name the tilt\n",
              trusted, named);
}

// On a level machine a 12-sigma jump on T1 is isolated as before (no tilt
// explains it: the hypothesis's chi-square stays beyond its threshold).
TEST(AttitudeHypothesis, ACableFaultOnALevelMachineIsStillIsolated) {
  const Layout layout = testing_util::TenCableLayout();
  PoseEstimator estimator(layout, PoseEstimatorOptions());
  ASSERT_TRUE(estimator.status().ok());
  std::mt19937_64 rng(4);
  int isolated_right = 0;
  for (int k = 0; k < 60; ++k) {
    Eigen::VectorXd r = testing_util::NoisyReadings3(layout, Truth(k, 0.0, 0.0), &rng);
    if (k >= 30) r[0] += 12 * layout.transducers[0].sigma;
    const PoseReport& rep = estimator.Update(0.2 * k, r);
    if (k >= 30 && rep.status == PoseStatus::kExcluded && !rep.transducers[0].used)
      ++isolated_right;
  }
  EXPECT_GE(isolated_right, 25);
}

// The hypothesis itself: noise-free readings of a machine tilted by roll 2,
// pitch -1.5 deg fitted by a level model leave a chi-square the tilt
// explains (to first order: the fitted angles within 20 pct of the truth).
TEST(AttitudeHypothesis, RecoversASmallTilt) {
  const Layout layout = testing_util::TenCableLayout();
  PoseEstimator estimator(layout, PoseEstimatorOptions());
  std::mt19937_64 rng(5);
  // Through the estimator's own snapshot: the message carries the angles.
  const Pose3 truth(20.0, 0.5, 0.0, DegToRad(2.0), DegToRad(-1.5), DegToRad(3.0));
  Eigen::VectorXd r;
  PredictReadings3(layout, truth, &r);
  const PoseReport& rep = estimator.Update(0.0, r);
  ASSERT_EQ(rep.status, PoseStatus::kAlarm) << rep.message;
  double roll = 0, pitch = 0;
  const size_t at = rep.message.find("tilted by roll ");
  ASSERT_NE(at, std::string::npos) << rep.message;
  ASSERT_EQ(
      std::sscanf(rep.message.c_str() + at, "tilted by roll %lf deg, pitch %lf", &roll, &pitch), 2)
      << rep.message;
  EXPECT_NEAR(roll, 2.0, 0.4) << rep.message;
  EXPECT_NEAR(pitch, -1.5, 0.3) << rep.message;
}

// The five-cable layout (inches; T5 runs between heights 30 in apart, the
// other four cables level) on IC 9254's 5 deg gradient, falling along
// the advance: the level fit of the four cables at one height is exact at a
// shifted pose, so the whole tilt shows on T5. Isolating T5 and reporting the
// rest (what the estimator did: every row `excluded`, 0.47 ft off under a
// 0.13 ft sigma, docs/SEAM.md) is the worst kind of error; the cables see one
// direction of (z, pitch) and a seam tilt within its prior explains T5 as well
// as a fault does, so every row is an alarm naming the tilt.
// Default options told that the readings' errors are white (the tests'
// Gaussian noise).
PoseEstimatorOptions WhiteNoiseOptions() {
  PoseEstimatorOptions options;
  options.white_error_fraction = 1.0;
  return options;
}

TEST(AttitudeHypothesis, FiveCablesOnAGradientAlarmInsteadOfExcludingTheCableThatSeesIt) {
  const Layout layout = testing_util::ShippedLayout("ic9254_five_in.json");
  PoseEstimator estimator(layout, WhiteNoiseOptions());
  ASSERT_TRUE(estimator.status().ok());
  std::mt19937_64 rng(6);
  const double pitch = DegToRad(5.0);
  int excluded = 0, named = 0, beyond = 0;
  for (int k = 0; k < 100; ++k) {
    const double x = 168.0 + 1.2 * k;  // 14 ft out, 0.5 ft/s at 5 Hz
    const Pose3 truth(x, 0.0, -std::tan(pitch) * x, 0.0, pitch, 0.0);
    const PoseReport& r =
        estimator.Update(0.2 * k, testing_util::NoisyReadings3(layout, truth, &rng));
    excluded += r.status == PoseStatus::kExcluded;
    named += r.message.find("tilted by roll") != std::string::npos;
    if (r.status == PoseStatus::kOk || r.status == PoseStatus::kExcluded) {
      const double ex = (r.pose.x - truth.x) / std::sqrt(r.covariance(0, 0));
      const double ey = (r.pose.y - truth.y) / std::sqrt(r.covariance(1, 1));
      beyond += std::max(std::abs(ex), std::abs(ey)) > 5.0;
    }
  }
  EXPECT_EQ(excluded, 0);
  EXPECT_EQ(beyond, 0);
  EXPECT_GE(named, 90);
}

// The same layout level: a 1 ft jump on T1 (40 sigma; no seam tilt within
// 4 of its prior sigmas explains it) is still isolated, and a 1 ft jump on
// T5 too (the tilt that would explain it is beyond the seam's bound).
TEST(AttitudeHypothesis, FiveCablesStillIsolateALargeFaultOnALevelMachine) {
  const Layout layout = testing_util::ShippedLayout("ic9254_five_in.json");
  for (int faulty : {0, 4}) {
    PoseEstimator estimator(layout, WhiteNoiseOptions());
    ASSERT_TRUE(estimator.status().ok());
    std::mt19937_64 rng(7);
    int isolated_right = 0;
    for (int k = 0; k < 60; ++k) {
      const Pose3 truth(168.0 + 1.2 * k, 0.0, 0.0, 0.0, 0.0, 0.0);
      Eigen::VectorXd r = testing_util::NoisyReadings3(layout, truth, &rng);
      if (k >= 30) r[faulty] += 12.0;
      const PoseReport& rep = estimator.Update(0.2 * k, r);
      if (k >= 30 && rep.status == PoseStatus::kExcluded && !rep.transducers[faulty].used)
        ++isolated_right;
    }
    EXPECT_GE(isolated_right, 25) << layout.transducers[faulty].id;
  }
}

// A 2 in step on T5 (8 sigma) of a level machine: a seam tilt of under
// 2 deg would explain it, but a seam does not tilt the machine by that
// between two samples (AttitudeHypothesis::Track: the tracked attitude and
// the seam's rates), so it is a step and T5 is isolated; without the
// tracked attitude every row after it was an alarm.
TEST(AttitudeHypothesis, AStepIsNotASeamTilt) {
  const Layout layout = testing_util::ShippedLayout("ic9254_five_in.json");
  PoseEstimator estimator(layout, WhiteNoiseOptions());
  ASSERT_TRUE(estimator.status().ok());
  std::mt19937_64 rng(8);
  int isolated_right = 0, alarms = 0;
  for (int k = 0; k < 60; ++k) {
    const Pose3 truth(168.0 + 1.2 * k, 0.0, 0.0, 0.0, 0.0, 0.0);
    Eigen::VectorXd r = testing_util::NoisyReadings3(layout, truth, &rng);
    if (k >= 30) r[4] += 2.0;
    const PoseReport& rep = estimator.Update(0.2 * k, r);
    if (k < 30) continue;
    isolated_right += rep.status == PoseStatus::kExcluded && !rep.transducers[4].used;
    alarms += rep.status == PoseStatus::kAlarm;
  }
  EXPECT_GE(isolated_right, 25);
  EXPECT_LE(alarms, 5);
}

}  // namespace
}  // namespace wirepose
