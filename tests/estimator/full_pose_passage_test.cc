// The weak-geometry passage on the full-pose path (options.full_pose_from_cables,
// internal/full_pose_stage.h step 4a; the planar guard's contract in
// internal/integrity_guard.h): where the six-state undetected-error bound
// exceeds alarm_release_max_undetected_sigmas the pose must agree with the
// track from before the passage, the levels are at least that track's bound,
// and the tracker is told the shifts an undetected fault could cause.
//
// On ic9254_ten_3d.json the bound stays below the release bound along both
// reference maneuvers fault-free (no passage; docs/SEAM.md "The
// undetected-error bound along the maneuvers"); passages come from a lost
// cable: without T8, T10's redundancy number is about 0.008 (T8 and T10 are
// 0.99 correlated, full_pose_layout_test), and a slow fault on T10 moves the
// pose along a direction the other cables hardly see.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "estimator/cable_model.h"
#include "estimator/pose_estimator.h"
#include "simulator/maneuver.h"
#include "simulator/seam.h"
#include "simulator/simulator.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool Trusted(const PoseReport& r) {
  return r.status == PoseStatus::kOk || r.status == PoseStatus::kExcluded;
}

Pose3::Vector6d Error(const PoseReport& r, const Pose3& truth) {
  Pose3::Vector6d e = r.full_pose.ToVector() - truth.ToVector();
  e[kPoseHeading] = WrapAngle(e[kPoseHeading]);
  return e;
}

bool Beyond5Sigma(const PoseReport& r, const Pose3& truth) {
  const Pose3::Vector6d e = Error(r, truth);
  for (int j = 0; j < 6; ++j)
    if (std::abs(e[j]) > 5 * std::sqrt(r.full_covariance(j, j))) return true;
  return false;
}

// Fault-free along both reference maneuvers on the flat floor and the 5 deg
// rolls: the bound the estimator reports is finite, within the release bound
// (the fact that leaves the shipped layout without a fault-free passage), and
// equal to its definition recomputed here with a central-difference Jacobian.
// seam_report (20 seeds per maneuver): max 10.8 on the flat floor, 10.0 on the
// rolls, 10.3 on the gradient, each at the crosscut's end (worst cable T4).
TEST(FullPosePassage, TenCableBoundStaysBelowTheReleaseBoundFaultFree) {
  const Layout layout = testing_util::TenCableLayout();
  const PoseEstimatorOptions o = testing_util::FullPoseOptions();
  double max_bound = 0;
  int rows = 0;
  for (int floor = 0; floor < 2; ++floor) {
    SeamOptions seam;
    if (floor == 1) {
      seam.kind = SeamKind::kRolls;
      seam.roll_slope_deg = 5.0;
      seam.wavelengths = {50.0};
    }
    for (const char* name : {"advance", "crosscut"}) {
      Maneuver m;
      ASSERT_TRUE(Maneuver::Reference(name, &m));
      SimulationOptions so;
      so.errors = SensorErrorModel::None();
      so.errors.sampling = SamplingError::kNone;
      so.seam = seam;
      so.seed = 3;
      const Trajectory trajectory = Trajectory::FromManeuver(m);
      SimulationResult run;
      ASSERT_TRUE(Simulate(layout, trajectory, trajectory.SampleTimes(5.0), so, &run).ok());
      PoseEstimator estimator(layout, o);
      std::mt19937_64 rng(11 + floor);
      std::normal_distribution<double> g(0.0, 1.0);
      for (const SimulatedSample& smp : run.samples) {
        Eigen::VectorXd r = smp.readings;
        for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * g(rng);
        const PoseReport& rep = estimator.Update(smp.t, r);
        ASSERT_NE(rep.status, PoseStatus::kInvalid) << name << " " << smp.t << " " << rep.message;
        if (rep.num_used < 10) continue;  // a false-alarm isolation: another geometry
        ++rows;
        ASSERT_TRUE(std::isfinite(rep.undetected_error_sigmas)) << name << " " << smp.t;
        max_bound = std::max(max_bound, rep.undetected_error_sigmas);
        if (rows % 50 != 0) continue;
        // The definition, independently: whitened Jacobian by central
        // differences at the reported pose, P = (A^T A)^-1, the worst cable
        // and state of |(P a_i)_k| sqrt(chi2_thr / (r_i P_kk)).
        Eigen::MatrixXd A(10, 6);
        for (int k = 0; k < 6; ++k) {
          Pose3::Vector6d lo = rep.full_pose.ToVector(), hi = lo;
          lo[k] -= 1e-6;
          hi[k] += 1e-6;
          Eigen::VectorXd rl, rh;
          PredictReadings3(layout, Pose3::FromVector(lo), &rl);
          PredictReadings3(layout, Pose3::FromVector(hi), &rh);
          for (int i = 0; i < 10; ++i)
            A(i, k) = (rh[i] - rl[i]) / 2e-6 / layout.transducers[i].sigma;
        }
        const Eigen::Matrix<double, 6, 6> P =
            (A.transpose() * A).ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
        double bound = 0;
        for (int i = 0; i < 10; ++i) {
          const Pose3::Vector6d a = A.row(i).transpose(), Pa = P * a;
          const double ri = 1.0 - a.dot(Pa);
          for (int k = 0; k < 6; ++k)
            bound =
                std::max(bound, std::abs(Pa[k]) * std::sqrt(rep.chi2_threshold / (ri * P(k, k))));
        }
        EXPECT_NEAR(rep.undetected_error_sigmas, bound, 1e-4 * bound) << name << " " << smp.t;
      }
    }
  }
  EXPECT_GT(rows, 1500);
  EXPECT_LE(max_bound, o.alarm_release_max_undetected_sigmas);
  EXPECT_GT(max_bound, o.hold_free_undetected_sigmas);  // the count decides releases
}

// The machine advancing at 0.5 ft/s on a level floor (ft, 5 Hz); T8 lost at
// k = 30 (NaN: out of the fit, the bound jumps beyond the release bound: a
// passage); T10 ramping from k = 40 at `per_sample` sigma per sample.
struct PassageRun {
  int beyond_5_sigma = 0, beyond_level = 0, alarms = 0, in_passage = 0, left_track = 0;
  double max_hpl_in_passage = 0;
};

PassageRun RunLostT8RampOnT10(double per_sample, int seeds = 20) {
  const Layout layout = testing_util::TenCableLayout();
  PassageRun out;
  for (int seed = 0; seed < seeds; ++seed) {
    const PoseEstimatorOptions o = testing_util::FullPoseOptions();
    PoseEstimator estimator(layout, o);
    std::mt19937_64 rng(100 + seed);
    for (int k = 0; k < 200; ++k) {
      const Pose3 truth(14 + 0.1 * k, 0.0, 0.0, 0.0, 0.0, 0.0);
      Eigen::VectorXd r = testing_util::NoisyReadings3(layout, truth, &rng);
      if (k >= 30) r[7] = kNaN;
      if (k >= 40) r[9] += per_sample * (k - 40) * layout.transducers[9].sigma;
      const PoseReport& rep = estimator.Update(0.2 * k, r);
      out.alarms += rep.status == PoseStatus::kAlarm;
      out.left_track +=
          rep.message.find("left the track from before a passage") != std::string::npos;
      if (!Trusted(rep)) continue;
      const Pose3::Vector6d e = Error(rep, truth);
      out.beyond_5_sigma += Beyond5Sigma(rep, truth);
      out.beyond_level +=
          std::hypot(e[0], e[1]) > rep.hpl || std::abs(e[kPoseHeading]) > rep.heading_pl_rad;
      if (k >= 30 && rep.undetected_error_sigmas > o.alarm_release_max_undetected_sigmas) {
        ++out.in_passage;
        out.max_hpl_in_passage = std::max(out.max_hpl_in_passage, rep.hpl);
      }
    }
  }
  return out;
}

// A ramp of 0.3 sigma per sample on T10 through the passage T8's loss opens.
// Measured (20 seeds): without the guard (main at f754998) 870 trusted rows
// more than 5 sigma off, with it 123 (the pose leaving the pre-passage track
// is an alarm, and the track, told the undetected shifts, no longer follows
// the fit along T10's weak direction, so the prediction sees the ramp);
// 0 beyond a level in both. The limit 300 sits between the two.
TEST(FullPosePassage, RampThroughAPassageIsMostlyNotTrusted) {
  const PassageRun run = RunLostT8RampOnT10(0.3);
  EXPECT_LE(run.beyond_5_sigma, 300);
  EXPECT_EQ(run.beyond_level, 0);
  EXPECT_GT(run.in_passage, 0);  // the scenario is a passage
  EXPECT_GT(run.alarms, 0);
}

// The slower ramp (0.1 sigma per sample): 1712 rows beyond 5 sigma without
// the guard, 992 with it (20 seeds): a fault this slow moves the pose less
// per second than the coasted pre-passage track's uncertainty grows, so the
// guard only halves it. Not a test of success: a pin of the gap, so that
// closing it shows. Levels: 0 beyond in both.
TEST(FullPosePassage, SlowRampThroughAPassageKnownGap) {
  const PassageRun run = RunLostT8RampOnT10(0.1);
  EXPECT_LE(run.beyond_5_sigma, 1300);
  EXPECT_GT(run.beyond_5_sigma, 0);
  EXPECT_EQ(run.beyond_level, 0);
}

// In the passage the levels are at least the coasted pre-passage track's
// bound: with T8 lost and no fault at all, the rows stay trusted and within
// their levels, and the HPL grows with the time since the passage began
// (the coasted track's uncertainty) beyond the nine cables' own level.
TEST(FullPosePassage, FaultFreePassageKeepsTrustAndRaisesTheLevels) {
  const Layout layout = testing_util::TenCableLayout();
  const PoseEstimatorOptions o = testing_util::FullPoseOptions();
  PoseEstimator estimator(layout, o);
  std::mt19937_64 rng(7);
  double hpl_at_entry = 0, hpl_later = 0;
  int trusted = 0, rows = 0;
  for (int k = 0; k < 100; ++k) {
    const Pose3 truth(14 + 0.1 * k, 0.0, 0.0, 0.0, 0.0, 0.0);
    Eigen::VectorXd r = testing_util::NoisyReadings3(layout, truth, &rng);
    if (k >= 30) r[7] = kNaN;
    const PoseReport& rep = estimator.Update(0.2 * k, r);
    if (k < 30) continue;
    ++rows;
    EXPECT_GT(rep.undetected_error_sigmas, o.alarm_release_max_undetected_sigmas) << k;
    if (!Trusted(rep)) continue;
    ++trusted;
    const Pose3::Vector6d e = Error(rep, truth);
    EXPECT_LE(std::hypot(e[0], e[1]), rep.hpl) << k;
    EXPECT_LE(std::abs(e[kPoseHeading]), rep.heading_pl_rad) << k;
    if (k == 30) hpl_at_entry = rep.hpl;
    if (k == 99) hpl_later = rep.hpl;
  }
  EXPECT_GE(trusted, rows * 9 / 10);
  ASSERT_GT(hpl_at_entry, 0);
  EXPECT_GT(hpl_later, 5 * hpl_at_entry);  // measured 37.4 vs 1.71 (3.40 without the guard)
}

}  // namespace
}  // namespace wirepose
