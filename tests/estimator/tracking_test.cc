// The stateful parts of PoseEstimator: the sampling delay removed from the
// reported pose, the fused report and its covariance, the persistent-bias
// test under static errors, and the alarm hold.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "estimator/pose_estimator.h"
#include "simulator/maneuver.h"
#include "simulator/simulator.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::NoisyReadings;
using testing_util::PoseError;
using testing_util::TrueReadings;

struct RunStats {
  int samples = 0;
  int trusted = 0;  // ok or excluded
  double max_pos_err = 0.0;
  double sum_pos_err2 = 0.0;
  double nees_sum = 0.0;
  int nees_count = 0;
};

// The advance with exact readings taken up to one sample period before their
// row time (the simulator's 5 Hz hold: IC 9254's sample-rate error).
RunStats RunHold(const PoseEstimatorOptions& options, uint64_t seed) {
  const Layout layout = testing_util::NominalLayout();
  Maneuver advance;
  Maneuver::Reference("advance", &advance);
  const Trajectory trajectory = Trajectory::FromManeuver(advance);
  SimulationOptions sim_options;
  sim_options.errors = SensorErrorModel::None();
  sim_options.errors.sampling = SamplingError::kHold;
  sim_options.seed = seed;
  SimulationResult sim;
  const Status s = Simulate(layout, trajectory, trajectory.SampleTimes(5.0), sim_options, &sim);
  EXPECT_TRUE(s.ok()) << s.ToString();
  PoseEstimator estimator(layout, options);
  RunStats out;
  for (const SimulatedSample& smp : sim.samples) {
    const PoseReport& r = estimator.Update(smp.t, smp.readings);
    ++out.samples;
    if (r.status != PoseStatus::kOk && r.status != PoseStatus::kExcluded) continue;
    ++out.trusted;
    if (smp.t < 5.0) continue;  // the track's velocity settles
    const Eigen::Vector3d e = PoseError(r.pose, smp.truth);
    const double pos = e.head<2>().norm();
    out.max_pos_err = std::max(out.max_pos_err, pos);
    out.sum_pos_err2 += pos * pos;
  }
  return out;
}

// IC 9254 budgets the sample-rate error at 0.54 ft/s x 0.2 s = 0.108 ft: the
// readings are up to one period old. Told the hold (delay 0.1 s, jitter 0.2 /
// sqrt(12) s), the estimator carries each pose forward to its row time: the
// error left is the age's spread about its mean, at most 0.54 x 0.1 = 0.054 ft
// (plus the velocity estimate's error), and the poses stay consistent. Not
// told, it reports poses up to 0.108 ft behind, which the tracker's tests
// flag as jerky motion.
TEST(Tracking, SamplingDelayIsRemoved) {
  PoseEstimatorOptions told;
  told.reading_delay_s = 0.1;
  told.reading_time_jitter_s = 0.2 / std::sqrt(12.0);
  const PoseEstimatorOptions not_told;
  for (uint64_t seed : {1, 2, 3}) {
    const RunStats a = RunHold(told, seed);
    const RunStats b = RunHold(not_told, seed);
    std::printf(
        "seed %d: told max %.4f rms %.4f ft (%d/%d trusted); not told max %.4f rms %.4f "
        "(%d/%d)\n",
        static_cast<int>(seed), a.max_pos_err, std::sqrt(a.sum_pos_err2 / a.trusted), a.trusted,
        a.samples, b.max_pos_err, std::sqrt(b.sum_pos_err2 / b.trusted), b.trusted, b.samples);
    EXPECT_EQ(a.trusted, a.samples) << seed;  // every pose trusted
    EXPECT_LT(a.max_pos_err, 0.054 + 0.006) << seed;
    EXPECT_GT(b.max_pos_err, 0.09) << seed;  // most of the 0.108 ft
    EXPECT_LE(b.max_pos_err, 0.108 + 1e-6) << seed;
    EXPECT_LT(std::sqrt(a.sum_pos_err2 / a.trusted), 0.6 * std::sqrt(b.sum_pos_err2 / b.trusted))
        << seed;
  }
}

// A trajectory the constant-velocity model describes exactly: white
// accelerations of the model's own sigmas, integrated at 5 Hz (Bar-Shalom et
// al. sec. 6.3.2). With white reading noise the fused covariance is then the
// true one: NEES 3. The snapshot is also checked, and the fused pose must be
// better than the snapshot.
TEST(Tracking, FusedCovarianceIsHonest) {
  const Layout layout = testing_util::NominalLayout();
  PoseEstimatorOptions options;
  options.white_error_fraction = 1.0;
  const double ft_per_m = 1.0 / 0.3048;
  const double accel = options.accel_sigma_m_per_s2 * ft_per_m;
  const double angular = DegToRad(options.angular_accel_sigma_deg_per_s2);
  const double dt = 0.2;
  double nees_fused = 0, nees_snap = 0, err2_fused = 0, err2_snap = 0;
  int count = 0;
  for (int run = 0; run < 40; ++run) {
    std::mt19937 rng(500 + run);
    std::normal_distribution<double> n01(0.0, 1.0);
    PoseEstimatorOptions fused_options = options;
    fused_options.report_fused = true;
    PoseEstimator fused(layout, fused_options), snapshot(layout, options);
    // State (x, y, heading, vx, vy, omega), started in good geometry.
    Eigen::Matrix<double, 6, 1> s;
    s << 25.0, 0.0, 0.0, 0.3, 0.0, 0.0;
    for (int k = 0; k < 150; ++k) {
      const double t = k * dt;
      const Pose2 truth(s[0], s[1], s[2]);
      const Eigen::VectorXd r = NoisyReadings(layout, truth, &rng);
      const PoseReport& a = fused.Update(t, r);
      const PoseReport& b = snapshot.Update(t, r);
      if (k >= 20 && a.status == PoseStatus::kOk && b.status == PoseStatus::kOk) {
        const Eigen::Vector3d ea = PoseError(a.pose, truth), eb = PoseError(b.pose, truth);
        nees_fused += ea.dot(a.covariance.ldlt().solve(ea));
        nees_snap += eb.dot(b.covariance.ldlt().solve(eb));
        err2_fused += ea.head<2>().squaredNorm();
        err2_snap += eb.head<2>().squaredNorm();
        ++count;
      }
      // Piecewise-constant white acceleration over the step (the discrete
      // model's Q is that of a continuous white acceleration; over 0.2 s the
      // difference is below 1 pct of the covariance).
      for (int j = 0; j < 3; ++j) {
        const double a_j = (j < 2 ? accel : angular) * n01(rng);
        s[j] += s[j + 3] * dt + 0.5 * a_j * dt * dt;
        s[j + 3] += a_j * dt;
      }
    }
  }
  std::printf("fused NEES %.3f, snapshot NEES %.3f, fused/snapshot MSE %.3f over %d samples\n",
              nees_fused / count, nees_snap / count, err2_fused / err2_snap, count);
  ASSERT_GT(count, 4000);
  // 3 dof, ~5000 correlated samples: a few percent of sampling error.
  EXPECT_NEAR(nees_fused / count, 3.0, 0.3);
  EXPECT_NEAR(nees_snap / count, 3.0, 0.2);
  EXPECT_LT(err2_fused, 0.8 * err2_snap);
}

// A static error per cable and run (IC 9254's budget: non-linearity, A/D
// offset and gain) of the layout's sigma, no white noise. The persistent-bias
// test must not take it for a fault with the default white_error_fraction 0;
// told the errors are white (1), its EWMA threshold is 4.4 x 0.23 = 1.0 sigma
// of mean residual and a static error that large trips it in many runs.
TEST(Tracking, StaticErrorsDoNotTripThePersistentBiasTest) {
  const Layout layout = testing_util::NominalLayout();
  Maneuver advance;
  Maneuver::Reference("advance", &advance);
  auto flagged_fraction = [&](double white_fraction) {
    int flagged = 0, total = 0;
    for (int run = 0; run < 30; ++run) {
      std::mt19937 rng(900 + run);
      std::normal_distribution<double> n01(0.0, 1.0);
      Eigen::VectorXd bias(layout.num_transducers());
      for (int i = 0; i < bias.size(); ++i) bias[i] = layout.transducers[i].sigma * n01(rng);
      PoseEstimatorOptions options;
      options.white_error_fraction = white_fraction;
      PoseEstimator estimator(layout, options);
      for (double t : advance.SampleTimes(5.0)) {
        const PoseReport& r = estimator.Update(t, TrueReadings(layout, advance.PoseAt(t)) + bias);
        ++total;
        if (r.status != PoseStatus::kOk) ++flagged;
      }
    }
    return static_cast<double>(flagged) / total;
  };
  const double static_model = flagged_fraction(0.0), white_model = flagged_fraction(1.0);
  std::printf("flagged: %.4f (white_error_fraction 0), %.4f (1)\n", static_model, white_model);
  EXPECT_LT(static_model, 0.01);
  EXPECT_GT(white_model, 0.10);
}

// An inconsistency no single cable explains (4 cables, before the tracker can
// serve as a prior) is an alarm, and it is held until recovery_samples
// consistent samples in good geometry have followed; then ok again.
TEST(Tracking, UnresolvedAlarmIsHeld) {
  const Layout layout = testing_util::NominalLayout();
  Maneuver advance;
  Maneuver::Reference("advance", &advance);
  PoseEstimatorOptions options;
  options.recovery_samples = 10;
  PoseEstimator estimator(layout, options);
  std::mt19937 rng(77);
  std::vector<PoseStatus> status;
  std::vector<bool> held;
  int k = 0;
  for (double t : advance.SampleTimes(5.0)) {
    if (k > 30) break;
    Eigen::VectorXd r = NoisyReadings(layout, advance.PoseAt(t), &rng);
    // 12 sigma on T1 (under the rate check's 0.33 ft a sample), before the
    // tracker's warm-up (5 samples) lets it serve as a prior.
    if (k == 2) r[0] += 0.25;
    const PoseReport& rep = estimator.Update(t, r);
    status.push_back(rep.status);
    held.push_back(rep.alarm_held);
    EXPECT_EQ(rep.num_used, 4);
    EXPECT_TRUE(std::isfinite(rep.undetected_error_sigmas));
    ++k;
  }
  EXPECT_EQ(status[1], PoseStatus::kOk);
  EXPECT_EQ(status[2], PoseStatus::kAlarm);
  EXPECT_FALSE(held[2]);
  for (int j = 3; j < 12; ++j) {
    EXPECT_EQ(status[j], PoseStatus::kAlarm) << j;
    EXPECT_TRUE(held[j]) << j;
  }
  // The 10th consistent sample releases the hold.
  for (int j = 12; j <= 30; ++j) EXPECT_EQ(status[j], PoseStatus::kOk) << j;
  // Released on consistency alone with an infinite bound? Only by the count.
  options.alarm_release_max_undetected_sigmas = 1.0;  // geometry never good enough
  PoseEstimator strict(layout, options);
  std::mt19937 rng2(77);
  k = 0;
  int alarms = 0;
  for (double t : advance.SampleTimes(5.0)) {
    if (k > 30) break;
    Eigen::VectorXd r = NoisyReadings(layout, advance.PoseAt(t), &rng2);
    if (k == 2) r[0] += 0.25;
    alarms += strict.Update(t, r).status == PoseStatus::kAlarm;
    ++k;
  }
  EXPECT_EQ(alarms, 29);  // samples 2..30
}

// After an unresolved alarm, four readings consistent again are not enough:
// they must also describe a pose the machine could have reached, against the
// track as it was before the alarm (a large fault can land the readings back
// on the consistent set at a wrong pose: docs/ERROR_ANALYSIS.md). Here two
// cables go wrong together (not isolable), then all four read a pose turning
// away from the truth (15 deg in 4 s, back in 1 s), exactly consistent:
// without the track check the hold would release after 10 samples and report
// those poses ok. Back on the truth, 5.5 s into the hold, the coasted track's
// heading is beyond its 3 deg budget (hold_track_max_heading_2sigma_deg): it
// vouches for nothing, and the nominal layout's four cables cannot vouch for
// themselves, so the alarm stays (until an isolation or a reset); with a
// budget opened to 30 deg the track agrees again and releases.
TEST(Tracking, HeldAlarmIsNotReleasedOnAnUnreachablePose) {
  for (const double budget_deg : {3.0, 30.0}) {
    const Layout layout = testing_util::NominalLayout();
    Maneuver advance;
    Maneuver::Reference("advance", &advance);
    PoseEstimatorOptions options;
    options.white_error_fraction = 1.0;
    options.check_rate = false;  // the test is of the hold, not of the reading checks
    options.hold_track_max_heading_2sigma_deg = budget_deg;
    PoseEstimator estimator(layout, options);
    std::mt19937 rng(12);
    int trusted_wrong = 0, released_after = -1, k = 0;
    for (double t : advance.SampleTimes(5.0)) {
      if (t > 60) break;
      const Pose2 truth = advance.PoseAt(t);
      Eigen::VectorXd r = NoisyReadings(layout, truth, &rng);
      if (t >= 30 && t < 30.5) {
        r[0] += 0.3;  // two cables at once: no single one explains it
        r[3] += 0.3;
      } else if (t >= 30.5 && t < 34.5) {
        // Exactly consistent readings of a pose turning away from the truth,
        // 15 deg in 4 s.
        const double turn = DegToRad(15.0) * (t - 30.5) / 4.0;
        r = TrueReadings(layout, Pose2(truth.x, truth.y, truth.heading_rad + turn));
      } else if (t >= 34.5 && t < 35.5) {
        const double turn = DegToRad(15.0) * (35.5 - t);  // and back
        r = TrueReadings(layout, Pose2(truth.x, truth.y, truth.heading_rad + turn));
      }
      const PoseReport& rep = estimator.Update(t, r);
      const bool trusted = rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded;
      if (trusted && std::abs(WrapAngle(rep.pose.heading_rad - truth.heading_rad)) > DegToRad(5.0))
        ++trusted_wrong;
      if (t >= 30 && t < 35.5) EXPECT_EQ(rep.status, PoseStatus::kAlarm) << t;
      if (t >= 35.5 && trusted && released_after < 0) released_after = k;
      if (t >= 35.5 && budget_deg == 3.0) {
        EXPECT_EQ(rep.status, PoseStatus::kAlarm) << t;
        // (the heading budget's reason, after 10 s hold_continuity_max_s's)
        EXPECT_NE(rep.message.find("released where the geometry bounds an undetected fault"),
                  std::string::npos)
            << t << " " << rep.message;
        EXPECT_GT(rep.undetected_error_sigmas, options.hold_free_undetected_sigmas) << t;
      }
      if (t >= 35.5) ++k;
    }
    EXPECT_EQ(trusted_wrong, 0) << budget_deg;
    if (budget_deg == 3.0) continue;
    // Back on the truth the coasted track agrees again (its covariance has
    // grown over the 5 s): released within the recovery samples, not stuck.
    EXPECT_GE(released_after, 0);
    EXPECT_LE(released_after, 12);
  }
}

TEST(Tracking, BadTimingOptionsAreRefused) {
  const Layout layout = testing_util::NominalLayout();
  for (int c = 0; c < 5; ++c) {
    PoseEstimatorOptions o;
    if (c == 0) o.reading_delay_s = -0.1;
    if (c == 1) o.reading_time_jitter_s = std::nan("");
    if (c == 2) o.white_error_fraction = 1.5;
    if (c == 3) o.consistency_window_samples = 0;
    if (c == 4) o.alarm_release_max_undetected_sigmas = 0;
    PoseEstimator estimator(layout, o);
    EXPECT_FALSE(estimator.status().ok()) << c;
    const PoseReport& r = estimator.Update(0.0, TrueReadings(layout, Pose2(25, 0, 0)));
    EXPECT_EQ(r.status, PoseStatus::kInvalid) << c;
  }
}

}  // namespace
}  // namespace wirepose
