#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "estimator/covariance_model.h"
#include "estimator/pose_estimator.h"
#include "estimator/statistics.h"
#include "simulator/maneuver.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::NoisyReadings;
using testing_util::SigmaErrors;
using testing_util::TrueReadings;

enum class Fault { kStuck, kJump, kDrift, kSnapped, kObstructed, kDropout };
const char* FaultName(Fault f) {
  switch (f) {
    case Fault::kStuck:
      return "stuck";
    case Fault::kJump:
      return "jump";
    case Fault::kDrift:
      return "drift";
    case Fault::kSnapped:
      return "snapped";
    case Fault::kObstructed:
      return "obstructed";
    case Fault::kDropout:
      return "dropout";
  }
  return "";
}

struct FaultRun {
  int samples_after = 0;        // samples once the fault is large (> 20 sigma)
  int excluded_right = 0;       // ... with status excluded and the faulty cable out
  int alarm = 0;                // ... with status alarm
  int invalid = 0;              // ... with status invalid
  int faulty_used_trusted = 0;  // ... ok/excluded with the faulty cable used (must be 0)
  int first_detect_delay = -1;  // samples from onset to the first non-ok status
  int trusted = 0;              // samples reported ok / excluded
  int over_5_sigma = 0;         // ... of which more than 5 sigma off
};

// Runs the crosscut with a fault on transducer `k` from t = 20 s.
FaultRun RunFault(const Layout& layout, Fault fault, int k, uint32_t seed) {
  Maneuver crosscut;
  Maneuver::Reference("crosscut", &crosscut);
  std::mt19937 rng(seed);
  PoseEstimatorOptions options;
  options.white_error_fraction = 1.0;  // NoisyReadings: white Gaussian noise
  PoseEstimator estimator(layout, options);
  const double onset = 20.0;
  const double sigma = layout.transducers[k].sigma;
  double stuck_value = std::nan("");
  FaultRun run;
  int sample = 0;
  for (double t : crosscut.SampleTimes(5.0)) {
    const Pose2 truth = crosscut.PoseAt(t);
    Eigen::VectorXd r = NoisyReadings(layout, truth, &rng);
    const double clean = TrueReadings(layout, truth)[k];
    double magnitude = 0.0;  // |faulty - true| (layout units)
    if (t >= onset) {
      switch (fault) {
        case Fault::kStuck:
          if (std::isnan(stuck_value)) stuck_value = r[k];
          r[k] = stuck_value;
          break;
        case Fault::kJump:
          r[k] += 0.5;
          break;  // 24 sigma
        case Fault::kDrift:
          r[k] += 0.02 * (t - onset);
          break;  // 1 sigma / s
        case Fault::kSnapped:
          r[k] = 0.05;
          break;  // retracted to ~0
        case Fault::kObstructed:
          r[k] += 3.0;
          break;  // wrapped round a prop
        case Fault::kDropout:
          r[k] = std::nan("");
          break;
      }
      magnitude = fault == Fault::kDropout ? 1e9 : std::abs(r[k] - clean);
    }
    const PoseReport& rep = estimator.Update(t, r);
    // The suite-wide rule, on every sample.
    if (rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded) {
      const Eigen::Vector3d z = SigmaErrors(rep.pose, truth, rep.covariance);
      ++run.trusted;
      if (z.maxCoeff() >= 5.0) ++run.over_5_sigma;
      EXPECT_LT(z.maxCoeff(), 5.0)
          << FaultName(fault) << " on " << layout.transducers[k].id << " t " << t << " z "
          << z.transpose() << " " << PoseStatusName(rep.status) << " excluded '" << rep.excluded_ids
          << "' " << rep.message;
    }
    if (t >= onset && run.first_detect_delay < 0 && rep.status != PoseStatus::kOk)
      run.first_detect_delay = sample;
    if (t >= onset) ++sample;
    if (magnitude > 20 * sigma) {
      ++run.samples_after;
      const bool faulty_used = rep.transducers[k].used;
      if (rep.status == PoseStatus::kAlarm) ++run.alarm;
      if (rep.status == PoseStatus::kInvalid) ++run.invalid;
      if (rep.status == PoseStatus::kExcluded && !faulty_used) ++run.excluded_right;
      if ((rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded) && faulty_used)
        ++run.faulty_used_trusted;
    }
  }
  return run;
}

// Every fault on every cable: the 5-sigma rule on every sample, the faulty
// cable never in a trusted pose once large, and isolation where isolable.
// With 4 cables a slowly growing bias (stuck, drift) passes the single-sample
// chi-square test until it has moved the pose by up to ~6 sigma
// (docs/ESTIMATOR.md); the windowed prior test and the alarm latch are what
// keep those samples from being reported good.
// Samples from onset until a bias growing at `rate` (layout units / s) on
// cable k is detected by the snapshot chi-square test with probability 0.999
// at the onset pose: it must reach (sqrt(chi2_dof(p_fa)) + Q^-1(1e-3)) sigma /
// sqrt(r_k), r_k the cable's redundancy number (the minimal detectable bias).
int SlowFaultDetectionBound(const Layout& layout, int k, const Pose2& onset_pose, double rate) {
  const int n = layout.num_transducers();
  Eigen::VectorXd readings;
  Eigen::MatrixXd J;
  PredictReadings(layout, onset_pose, &readings, &J);
  for (int i = 0; i < n; ++i) J.row(i) /= layout.transducers[i].sigma;
  const Eigen::Matrix3d P = (J.transpose() * J).inverse();
  const double r_k = 1.0 - J.row(k).dot(P * J.row(k).transpose());
  const double p_fa = PoseEstimatorOptions().false_alarm_probability;
  const double mdb = (std::sqrt(ChiSquareUpperQuantile(p_fa, n - 3)) + NormalUpperQuantile(1e-3)) *
                     layout.transducers[k].sigma / std::sqrt(r_k);
  return static_cast<int>(std::ceil(5.0 * mdb / rate)) + 1;
}

// The rate at which a cable stuck at the onset drifts from the truth: the
// true reading's rate of change there.
double StuckRate(const Layout& layout, int k, const Maneuver& m, double onset) {
  return std::abs(TrueReadings(layout, m.PoseAt(onset + 0.2))[k] -
                  TrueReadings(layout, m.PoseAt(onset))[k]) /
         0.2;
}

void FaultCampaign(const Layout& layout, double min_isolated_fraction_fast,
                   double min_isolated_fraction_slow) {
  const int n = layout.num_transducers();
  Maneuver crosscut;
  Maneuver::Reference("crosscut", &crosscut);
  const double onset = 20.0;  // RunFault's
  for (Fault fault : {Fault::kStuck, Fault::kJump, Fault::kDrift, Fault::kSnapped,
                      Fault::kObstructed, Fault::kDropout}) {
    for (int k = 0; k < n; ++k) {
      const FaultRun run = RunFault(layout, fault, k, 100 + 10 * k + static_cast<int>(fault));
      const bool slow = fault == Fault::kStuck || fault == Fault::kDrift;
      EXPECT_EQ(run.over_5_sigma, 0) << FaultName(fault) << " on " << k;
      std::printf(
          "%d cables %-10s on %s: %3d samples > 20 sigma, %3d excluded, %3d alarm, "
          "%3d invalid, %3d trusted with it, first non-ok after %d samples, "
          "%d of %d trusted over 5 sigma\n",
          n, FaultName(fault), layout.transducers[k].id.c_str(), run.samples_after,
          run.excluded_right, run.alarm, run.invalid, run.faulty_used_trusted,
          run.first_detect_delay, run.over_5_sigma, run.trusted);
      ASSERT_GT(run.samples_after, 20) << FaultName(fault);
      // Detected: a slow fault no later than the snapshot test alone would see it.
      if (slow) {
        const double rate = fault == Fault::kDrift ? 0.02 : StuckRate(layout, k, crosscut, onset);
        const int bound = SlowFaultDetectionBound(layout, k, crosscut.PoseAt(onset), rate);
        EXPECT_GE(run.first_detect_delay, 0) << FaultName(fault) << " on " << k;
        EXPECT_LE(run.first_detect_delay, bound) << FaultName(fault) << " on " << k;
        std::printf("    detected after %d samples, bound %d\n", run.first_detect_delay, bound);
      }
      // Detected: once large, the faulty cable never contributes to a pose
      // reported as trustworthy.
      EXPECT_EQ(run.faulty_used_trusted, 0) << FaultName(fault) << " on " << k;
      // Isolated: most of those samples are "excluded" with the right cable out.
      // (Four cables cannot isolate a slow fault: a drift has pulled the track
      // before any test fires, so its prediction cannot tell which cable it
      // was; those are alarms, min_isolated_fraction_slow 0: nothing to assert.)
      const double fraction = static_cast<double>(run.excluded_right) / run.samples_after;
      const double min_fraction = slow ? min_isolated_fraction_slow : min_isolated_fraction_fast;
      if (min_fraction > 0)
        EXPECT_GE(fraction, min_fraction) << FaultName(fault) << " on " << layout.transducers[k].id;
    }
  }
}

// Five cables: every fast fault is isolable from the snapshot. A slow one
// (stuck, drift) is detected no later than the snapshot test alone would see
// it (the bound above) and never trusted once large, but is not always
// isolated: where its first detection cannot be pinned on one cable (the
// sound exclusion refuses) the estimator holds an unresolved alarm, and by
// the time the bias is large enough to isolate, the pre-alarm track coasted
// to then knows the heading worse than IC 9254's 3 deg (2 sigma,
// hold_track_max_heading_2sigma_deg) and cannot vouch for the isolation,
// while four cables cannot vouch for themselves: the alarm stays (measured:
// drift on T2 and T4 all alarm; on T1, T3, T5 isolated). So for slow faults
// there is no isolated fraction to assert, as with four cables.
TEST(FaultDetection, FiveCableFaultsAreIsolated) {
  FaultCampaign(testing_util::FiveCableLayout(), 0.95, 0.0);
}

// Four cables: a snapshot detects only; the tracker's prediction isolates, or
// the estimator raises an alarm. Never a trusted pose from the faulty cable.
TEST(FaultDetection, FourCableFaultsAreIsolatedWithThePriorOrAlarmed) {
  // Late in the crosscut the nominal layout nears singular poses where three
  // cables have two nearby solutions: alarms there (each held for
  // recovery_samples), isolation before. Measured: 38-60 pct of the samples
  // after the fault are excluded with the right cable out.
  FaultCampaign(testing_util::NominalLayout(), 0.35, 0.0);
}

// Several faults at once (UWB multipath hits several ranges): with 24 ranges
// (data/layouts/uwb_planar_rbl.json: 8 anchors x 3 tags) two or three ranges
// 15 sigma long in the same sample are all left out (largest standardised
// residual first), the pose stays within 5 sigma; with five cables two faults
// are never excluded (three would be left), only alarmed.
TEST(FaultDetection, SimultaneousFaultsAreExcludedWithManyCables) {
  Layout uwb;
  ASSERT_TRUE(LoadLayout(testing_util::SourcePath("data/layouts/uwb_planar_rbl.json"), &uwb).ok());
  const int n = uwb.num_transducers();
  PoseEstimatorOptions options;
  options.white_error_fraction = 1.0;
  options.check_rate = false;  // the 1.05 m jumps would also trip the rate check
  options.accel_sigma_m_per_s2 = 1.0;
  options.angular_accel_sigma_deg_per_s2 = 30.0;
  for (int num_faults : {2, 3}) {
    PoseEstimator estimator(uwb, options);
    std::mt19937 rng(40 + num_faults);
    std::uniform_int_distribution<int> pick(0, n - 1);
    int faulty_samples = 0, excluded_right = 0;
    for (int k = 0; k < 600; ++k) {
      const double t = 0.1 * k;
      // A 1 m circle at 0.3 m/s, turning with the motion.
      const double a = 0.3 * t;
      const Pose2 truth(std::cos(a), std::sin(a), WrapAngle(a + M_PI / 2));
      Eigen::VectorXd r = NoisyReadings(uwb, truth, &rng);
      std::vector<int> bad;
      if (k % 10 == 5) {
        while (static_cast<int>(bad.size()) < num_faults) {
          const int i = pick(rng);
          if (std::find(bad.begin(), bad.end(), i) == bad.end()) bad.push_back(i);
        }
        for (int i : bad) r[i] += 15 * uwb.transducers[i].sigma;
        ++faulty_samples;
      }
      const PoseReport& rep = estimator.Update(t, r);
      if (rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded) {
        EXPECT_LT(SigmaErrors(rep.pose, truth, rep.covariance).maxCoeff(), 5.0) << k;
        for (int i : bad) EXPECT_FALSE(rep.transducers[i].used) << k << " " << i;
      }
      if (!bad.empty() && rep.status == PoseStatus::kExcluded) {
        bool all_out = true;
        // Out, isolated now or (hit again) still recovering from last time.
        for (int i : bad) all_out = all_out && !rep.transducers[i].used;
        excluded_right += all_out;
      }
    }
    std::printf("24 ranges, %d simultaneous faults: %d of %d samples excluded right\n", num_faults,
                excluded_right, faulty_samples);
    EXPECT_GE(excluded_right, 0.95 * faulty_samples) << num_faults;
  }
  // Five cables: two faults leave three, no redundancy to vouch for them.
  const Layout five = testing_util::FiveCableLayout();
  PoseEstimatorOptions five_options;
  five_options.white_error_fraction = 1.0;
  PoseEstimator estimator(five, five_options);
  std::mt19937 rng(7);
  Maneuver advance;
  Maneuver::Reference("advance", &advance);
  int k = 0, alarms = 0;
  for (double t : advance.SampleTimes(5.0)) {
    if (t > 40) break;
    const Pose2 truth = advance.PoseAt(t);
    Eigen::VectorXd r = NoisyReadings(five, truth, &rng);
    const bool faulty = t >= 20 && k % 10 == 0;
    if (faulty) {
      r[0] += 0.3;  // 14 sigma, under the rate check's bound
      r[3] -= 0.3;
    }
    const PoseReport& rep = estimator.Update(t, r);
    if (rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded)
      EXPECT_LT(SigmaErrors(rep.pose, truth, rep.covariance).maxCoeff(), 5.0) << t;
    if (faulty) alarms += rep.status == PoseStatus::kAlarm;
    ++k;
  }
  EXPECT_GT(alarms, 0);
}

// 24 UWB ranges, one range 5 sigma long every 10th sample (a multipath
// delay), on noise whose core is 0.7 sigma: under the snapshot's chi-square
// (about 0.5 x 21 + 0.9 x 25 against 54 for 21 dof) but beyond the per-cable
// innovation threshold (4.6 sigma) unless the noise hides it. With the tags
// at the dataset's height (0.97 m, the anchors' plane at 1.04 m: the cables
// do not see a tilt) the prediction flags the range, the other 23 confirm
// it (w ~ 4.7 against 3.9): it is left out, never alarmed. (Without
// exclusion step 3, measured when it was added: 31 left out, 5 alarms.)
// With the shipped file's tags at z = 0 the cables see a tilt, which
// explains so small a fault as well: every such sample is an alarm naming
// the tilt, the planar model's documented price (attitude_hypothesis.h).
// Every trusted pose is within 5 sigma either way.
TEST(FaultDetection, ASingleRangeOnlyThePredictionCatchesIsExcluded) {
  for (double tag_z : {0.9705, 0.0}) {
    Layout uwb;
    ASSERT_TRUE(
        LoadLayout(testing_util::SourcePath("data/layouts/uwb_planar_rbl.json"), &uwb).ok());
    for (Attachment& a : uwb.attachments) a.xyz_machine.z() += tag_z;
    const int n = uwb.num_transducers();
    // The noise's core is 0.7 sigma: a real layout's sigma also covers the
    // tails (multipath) the calibration rows' residuals hold.
    Layout core = uwb;
    for (Transducer& tr : core.transducers) tr.sigma *= 0.7;
    PoseEstimatorOptions options;
    options.white_error_fraction = 1.0;
    options.check_rate = false;
    options.accel_sigma_m_per_s2 = 1.0;
    options.angular_accel_sigma_deg_per_s2 = 30.0;
    PoseEstimator estimator(uwb, options);
    std::mt19937 rng(46);
    std::uniform_int_distribution<int> pick(0, n - 1);
    int faulty = 0, caught = 0, alarms = 0, tilt = 0;
    for (int k = 0; k < 600; ++k) {
      const double t = 0.1 * k;
      const double a = 0.3 * t;
      const Pose2 truth(std::cos(a), std::sin(a), WrapAngle(a + M_PI / 2));
      Eigen::VectorXd r = NoisyReadings(core, truth, &rng);
      int bad = -1;
      if (k >= 20 && k % 10 == 5) {
        bad = pick(rng);
        r[bad] += 5 * uwb.transducers[bad].sigma;
        ++faulty;
      }
      const PoseReport& rep = estimator.Update(t, r);
      alarms += rep.status == PoseStatus::kAlarm;
      tilt += rep.status == PoseStatus::kAlarm &&
              rep.message.find("as a machine tilted") != std::string::npos;
      if (rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded)
        EXPECT_LT(SigmaErrors(rep.pose, truth, rep.covariance).maxCoeff(), 5.0) << k;
      if (bad >= 0 && rep.status == PoseStatus::kExcluded && !rep.transducers[bad].used) ++caught;
    }
    std::printf(
        "24 ranges, tags at z %.4g m, one 5 sigma long in %d samples: %d left out, %d alarms in "
        "600 (%d a tilt)\n",
        tag_z, faulty, caught, alarms, tilt);
    if (tag_z > 0) {
      EXPECT_EQ(alarms, 0);
      EXPECT_GE(caught, faulty / 2);
    } else {
      EXPECT_GT(alarms, 0);
      EXPECT_EQ(tilt, alarms);
    }
  }
}

// A cable that drops out and comes back is taken back after
// recovery_samples consistent samples.
TEST(FaultDetection, RecoveredTransducerIsTakenBack) {
  const Layout layout = testing_util::FiveCableLayout();
  PoseEstimatorOptions options;
  options.recovery_samples = 10;
  PoseEstimator estimator(layout, options);
  std::mt19937 rng(51);
  Maneuver advance;
  Maneuver::Reference("advance", &advance);
  int last_excluded = -1, sample = 0;
  for (double t : advance.SampleTimes(5.0)) {
    if (t > 30) break;
    Eigen::VectorXd r = NoisyReadings(layout, advance.PoseAt(t), &rng);
    if (t >= 10 && t < 12) r[2] += 1.0;  // a 2 s jump of 1 ft on T3
    const PoseReport& rep = estimator.Update(t, r);
    if (t >= 10 && t < 12) {
      EXPECT_EQ(rep.status, PoseStatus::kExcluded);
      EXPECT_FALSE(rep.transducers[2].used);
    }
    if (t >= 12 && !rep.transducers[2].used) {
      // The first sample after the jump: still excluded (no consistent
      // sample yet); then converging back.
      EXPECT_EQ(rep.transducers[2].reason, sample == 0 ? "excluded" : "recovering") << sample;
      last_excluded = sample;
    }
    if (t >= 12) ++sample;
  }
  // Back after exactly 10 consistent samples (then used from the 11th).
  EXPECT_EQ(last_excluded, 9);
}

}  // namespace
}  // namespace wirepose
