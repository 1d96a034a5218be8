// The full pose from the cables (options.full_pose_from_cables) on hold
// samples (IC 9254's 5 Hz sample-and-hold: each row's readings taken up to
// one sample period before the row time; the estimator told the delay and
// its jitter, reading_delay_s and reading_time_jitter_s,
// docs/ESTIMATOR.md step 1 and 10). The jitter moves the fitted pose along
// the track's velocity by v (age - delay); the six-state prediction must
// carry that spread (v v^T jitter^2, as the planar path's prediction does),
// else a machine moving at its speed limit meets the fit-against-prediction
// tests with errors several times the cables' sigma and alarms on clean
// readings. Expected: over 300 clean samples the alarms the false-alarm
// probability allows (1e-4 per test and sample: none expected), and the
// reported 6 x 6 covariance covering the error (no row beyond 5 sigma).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/pose3.h"
#include "estimator/pose_estimator.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

constexpr double kRate = 5.0;     // Hz, the paper's
constexpr double kSpeed = 0.5;    // ft/s along x (the speed limit is 0.54)
constexpr double kYawRate = 0.0;  // rad/s

// The true pose at time t: advancing along +x on a level floor.
Pose3 TruthAt(double t) { return Pose3(14.0 + kSpeed * t, 0.0, 0.0, 0.0, 0.0, kYawRate * t); }

struct Counts {
  int alarm_onsets = 0, not_ok = 0, beyond_5sigma = 0, trusted = 0;
  std::string first_alarm;
};

// n hold samples at kRate: row k at t = k / kRate, its readings the 3-D
// model at t - age (age uniform in [0, 1 / kRate)) plus white noise of each
// transducer's sigma; the estimator told delay 1 / (2 rate) and jitter
// 1 / (rate sqrt(12)) (the moments of that age).
Counts RunHold(int n, uint64_t seed) {
  const Layout layout = testing_util::TenCableLayout();
  PoseEstimatorOptions o = testing_util::FullPoseOptions();
  o.reading_delay_s = 0.5 / kRate;
  o.reading_time_jitter_s = 1.0 / (kRate * std::sqrt(12.0));
  PoseEstimator estimator(layout, o);
  EXPECT_TRUE(estimator.status().ok()) << estimator.status().ToString();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> age(0.0, 1.0 / kRate);
  Counts c;
  bool alarm_before = false;
  for (int k = 0; k < n; ++k) {
    const double t = k / kRate;
    const Eigen::VectorXd r = testing_util::NoisyReadings3(layout, TruthAt(t - age(rng)), &rng);
    const PoseReport& rep = estimator.Update(t, r);
    const bool alarm = rep.status == PoseStatus::kAlarm;
    if (alarm && !alarm_before) {
      ++c.alarm_onsets;
      if (c.first_alarm.empty()) c.first_alarm = std::to_string(t) + " s: " + rep.message;
    }
    alarm_before = alarm;
    if (rep.status != PoseStatus::kOk) {
      ++c.not_ok;
      continue;
    }
    ++c.trusted;
    // The reported pose is at the row time t.
    Pose3::Vector6d e = rep.full_pose.ToVector() - TruthAt(t).ToVector();
    e[kPoseHeading] = WrapAngle(e[kPoseHeading]);
    const Pose3::Vector6d sd = rep.full_covariance.diagonal().cwiseSqrt();
    if ((e.cwiseAbs().array() > 5.0 * sd.array()).any()) ++c.beyond_5sigma;
  }
  return c;
}

TEST(FullPoseSampling, HoldSamplesAtSpeedAreConsistent) {
  for (uint64_t seed : {1, 2, 3}) {
    const Counts c = RunHold(300, seed);
    EXPECT_EQ(c.alarm_onsets, 0) << "seed " << seed << ": " << c.first_alarm;
    // The first sample has no track (ok without one); all are trusted.
    EXPECT_EQ(c.not_ok, 0) << "seed " << seed;
    EXPECT_EQ(c.beyond_5sigma, 0) << "seed " << seed;
    EXPECT_EQ(c.trusted, 300) << "seed " << seed;
  }
}

}  // namespace
}  // namespace wirepose
