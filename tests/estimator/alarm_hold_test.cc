// Alarm hold stage (estimator/internal/alarm_hold.h): an unresolved alarm or
// a branch ambiguity stays an alarm until recovery_samples consecutive
// samples vouch for themselves.
//
// The stage is driven with hand-built inputs on a machine advancing at
// 0.5 ft/s (the track fed 5 s of its poses at 5 Hz). Expected counts come from
// the contract (released after exactly N samples, never while the geometry
// is weak or the pose disagrees with the coasted track); the agreement is
// recomputed here from the track's own extrapolation (NIS, 3 dof).
#include "estimator/internal/alarm_hold.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "estimator/internal/thresholds.h"
#include "estimator/pose2.h"
#include "estimator/tracker.h"

namespace wirepose {
namespace internal {
namespace {

constexpr double kDt = 0.2;

// The estimator's tracker options in feet (pose_estimator.cc TrackerOptionsFor).
TrackerOptions FeetTrackerOptions() {
  TrackerOptions o;
  o.accel_sigma = 0.02 / 0.3048;
  o.angular_accel_sigma_rad = DegToRad(0.3);
  o.max_speed = 0.54;
  o.max_yaw_rate_rad = DegToRad(3.23);
  o.max_gap_s = 1.0;
  return o;
}

Pose2 Truth(double t) { return Pose2(10.0 + 0.5 * t, 1.0, DegToRad(5)); }
const Eigen::Matrix3d kCov = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();

struct Hold {
  explicit Hold(const PoseEstimatorOptions& o = PoseEstimatorOptions())
      : options(o),
        thresholds(options, 4),
        hold(options, thresholds),
        tracker(FeetTrackerOptions()) {
    for (int k = 0; k <= 25; ++k) tracker.Update(k * kDt, Truth(k * kDt), kCov);
    t = 25 * kDt;
  }
  // One sample at the next time; `offset` moves the fit's pose off the truth.
  PoseStatus Step(HoldInput in, double offset_x = 0.0) {
    t += kDt;
    in.t_m = t;
    in.pose = Truth(t);
    in.pose.x += offset_x;
    in.covariance = kCov;
    return hold.Apply(in, tracker, &message, &held);
  }
  static HoldInput Good(double undetected = 8.0, int num_used = 4) {
    HoldInput in;
    in.status = PoseStatus::kOk;
    in.num_used = num_used;
    in.undetected_error_sigmas = undetected;
    return in;
  }
  static HoldInput Unresolved() {
    HoldInput in = Good();
    in.unresolved = true;
    in.status = PoseStatus::kAlarm;
    return in;
  }
  // 2 sigma of the heading of the track as it is now, coasted to `t_at`
  // (deg): the hold's budget test recomputed from the track's own model.
  double CoastedHeading2SigmaDeg(double t_at) const {
    Pose2 p;
    Eigen::Matrix3d c;
    if (!tracker.Extrapolate(t_at, &p, &c)) return -1.0;
    return RadToDeg(2.0 * std::sqrt(c(2, 2)));
  }
  // The last sampling time (from the hold's start, a sample every kDt) at
  // which the coasted track's heading is within the budget.
  int SamplesWithinBudget() const {
    int n = 0;
    while (n < 1000 &&
           CoastedHeading2SigmaDeg(t + (n + 1) * kDt) <= options.hold_track_max_heading_2sigma_deg)
      ++n;
    return n;
  }
  PoseEstimatorOptions options;
  Thresholds thresholds;
  AlarmHold hold;
  ConstantVelocityTracker tracker;
  double t = 0.0;
  std::string message;
  bool held = false;
};

TEST(AlarmHold, NothingHeldWithoutAnUnresolvedAlarm) {
  Hold h;
  EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kOk);
  EXPECT_FALSE(h.held);
  HoldInput alarm = Hold::Good();
  alarm.status = PoseStatus::kAlarm;  // e.g. weak geometry: not held
  EXPECT_EQ(h.Step(alarm), PoseStatus::kAlarm);
  EXPECT_FALSE(h.held);
  EXPECT_FALSE(h.hold.holding());
  EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kOk);
  EXPECT_TRUE(h.message.empty());
}

// Released after exactly recovery_samples consistent samples (bound 8 sigma:
// between hold_free 5 and release 12), not one earlier; until then kAlarm
// with the count in the message.
TEST(AlarmHold, ReleasedAfterExactlyRecoverySamples) {
  for (const int n : {1, 3, 10}) {
    PoseEstimatorOptions o;
    o.recovery_samples = n;
    Hold h(o);
    EXPECT_EQ(h.Step(Hold::Unresolved()), PoseStatus::kAlarm);
    EXPECT_FALSE(h.held);  // the alarm's own sample is an alarm, not a held one
    EXPECT_TRUE(h.hold.holding());
    for (int k = 1; k < n; ++k) {
      EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kAlarm) << n << " " << k;
      EXPECT_TRUE(h.held);
      char expected[256];
      std::snprintf(expected, sizeof(expected),
                    "holding an unresolved alarm: %d of %d consistent samples in a geometry that "
                    "bounds an undetected fault (now 8 sigma, release at 12)",
                    k, n);
      EXPECT_EQ(h.message, expected);
    }
    EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kOk) << n;
    EXPECT_FALSE(h.held);
    EXPECT_FALSE(h.hold.holding());
  }
}

// A bound at or below hold_free_undetected_sigmas (5) releases at the first
// consistent sample; just above it waits the N samples.
TEST(AlarmHold, StrongGeometryReleasesAtOnce) {
  for (const double bound : {2.7, 5.0, 5.01}) {
    Hold h;
    h.Step(Hold::Unresolved());
    int held = 0;
    while (h.Step(Hold::Good(bound)) == PoseStatus::kAlarm) ++held;
    EXPECT_EQ(held, bound <= 5.0 ? 0 : 9) << bound;
  }
}

// Weak geometry (bound above alarm_release_max_undetected_sigmas, 12) never
// releases; at exactly 12 it counts.
TEST(AlarmHold, WeakGeometryNeverReleases) {
  Hold h;
  // 4 samples above the release bound, then 10 at it: released on the 10th,
  // 14 samples into the hold, while the coasted track's heading is still
  // within its budget (15 samples here: ACoastedTrackBeyondTheHeadingBudget...).
  ASSERT_GE(h.SamplesWithinBudget(), 14);
  h.Step(Hold::Unresolved());
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(h.Step(Hold::Good(12.5)), PoseStatus::kAlarm) << k;
    EXPECT_TRUE(h.held);
  }
  for (int k = 0; k < 9; ++k) EXPECT_EQ(h.Step(Hold::Good(12.0)), PoseStatus::kAlarm);
  EXPECT_EQ(h.Step(Hold::Good(12.0)), PoseStatus::kOk);
}

// A warmed-up track coasted for seconds no longer knows the heading well
// enough to vouch (hold_track_max_heading_2sigma_deg, 3): here its heading's
// 2 sigma passes 3 deg 3 s into the hold and is ~19 deg at 8 s (the budget
// test recomputed from the track's own Extrapolate), and agreement with it
// would accept another exact solution tens of degrees off (the error
// analysis's drift case: 25 deg off released as ok). 30 samples above the
// release bound, then ten consistent ones: released only under a budget
// that still covers the coasted track 8 s on; past the budget a sample whose
// geometry vouches for itself releases at once (as past the horizon), with
// the reason in the message until then.
TEST(AlarmHold, ACoastedTrackBeyondTheHeadingBudgetDoesNotVouch) {
  for (double budget_deg : {3.0, 25.0}) {
    PoseEstimatorOptions o;
    o.hold_track_max_heading_2sigma_deg = budget_deg;
    Hold h(o);
    const bool covered = h.SamplesWithinBudget() >= 40;
    EXPECT_EQ(covered, budget_deg > 19.0) << budget_deg;
    h.Step(Hold::Unresolved());
    for (int k = 0; k < 30; ++k) EXPECT_EQ(h.Step(Hold::Good(12.5)), PoseStatus::kAlarm) << k;
    for (int k = 0; k < 9; ++k) EXPECT_EQ(h.Step(Hold::Good(12.0)), PoseStatus::kAlarm);
    EXPECT_EQ(h.Step(Hold::Good(12.0)), covered ? PoseStatus::kOk : PoseStatus::kAlarm)
        << budget_deg;
    if (covered) continue;
    EXPECT_NE(h.message.find("the pre-alarm track coasted to now knows the heading to"),
              std::string::npos)
        << h.message;
    EXPECT_EQ(h.Step(Hold::Good(5.0)), PoseStatus::kOk);
  }
}

// A track younger than the warm-up when the hold began judges by
// reachability alone (as at start-up, without a track): its heading budget
// does not apply, and ten consistent samples release 8 s on.
TEST(AlarmHold, AYoungTrackHasNoHeadingBudget) {
  Hold h;
  h.tracker.Reset();
  for (int k = 0; k < 3; ++k)
    h.tracker.Update(h.t - (2 - k) * kDt, Truth(h.t - (2 - k) * kDt), kCov);
  ASSERT_LT(h.tracker.num_updates(), h.options.tracker_warmup_samples);
  // At the release its heading is far beyond the budget.
  ASSERT_GT(h.CoastedHeading2SigmaDeg(h.t + 40 * kDt),
            3.0 * h.options.hold_track_max_heading_2sigma_deg);
  h.Step(Hold::Unresolved());
  for (int k = 0; k < 30; ++k) EXPECT_EQ(h.Step(Hold::Good(12.5)), PoseStatus::kAlarm) << k;
  for (int k = 0; k < 9; ++k) EXPECT_EQ(h.Step(Hold::Good(12.0)), PoseStatus::kAlarm);
  EXPECT_EQ(h.Step(Hold::Good(12.0)), PoseStatus::kOk);
}

// Past hold_continuity_max_s the coasted track vouches for nothing: ten
// consistent samples no longer release (50 samples = 10 s above the bound
// first), only a geometry that bounds an undetected fault within
// hold_free_undetected_sigmas (5) does, at once.
TEST(AlarmHold, PastTheHorizonOnlyTheReadingsRelease) {
  Hold h;
  h.Step(Hold::Unresolved());
  for (int k = 0; k < 50; ++k) EXPECT_EQ(h.Step(Hold::Good(12.5)), PoseStatus::kAlarm) << k;
  for (int k = 0; k < 30; ++k) {
    EXPECT_EQ(h.Step(Hold::Good(12.0)), PoseStatus::kAlarm) << k;
    EXPECT_NE(h.message.find("longer than the pre-alarm track can vouch"), std::string::npos);
  }
  EXPECT_EQ(h.Step(Hold::Good(5.0)), PoseStatus::kOk);
}

// A hold raised because the pose left its track in weak geometry
// (vouch_only) is released only where the readings vouch for themselves,
// however consistent the samples.
TEST(AlarmHold, VouchOnlyHoldIgnoresContinuity) {
  Hold h;
  HoldInput start = Hold::Unresolved();
  start.vouch_only = true;
  h.Step(start);
  for (int k = 0; k < 20; ++k) EXPECT_EQ(h.Step(Hold::Good(8.0)), PoseStatus::kAlarm) << k;
  EXPECT_EQ(h.Step(Hold::Good(4.9)), PoseStatus::kOk);
}

// "Consecutive": a sample that is not ok / excluded, or a new unresolved
// alarm, starts the count again.
TEST(AlarmHold, ABadSampleRestartsTheCount) {
  for (const bool again : {false, true}) {
    Hold h;
    ASSERT_GE(h.SamplesWithinBudget(), 15);  // all of it within the track's budget
    h.Step(Hold::Unresolved());
    for (int k = 0; k < 3; ++k) EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kAlarm);
    HoldInput bad = Hold::Good();
    bad.status = PoseStatus::kAlarm;
    EXPECT_EQ(h.Step(again ? Hold::Unresolved() : bad), PoseStatus::kAlarm);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kAlarm) << again << k;
    EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kOk) << again;
  }
}

// An isolation or a new reading-check failure resolves the hold at once; the
// status is then whatever the sample's is.
TEST(AlarmHold, AResolutionEndsTheHold) {
  Hold h;
  h.Step(Hold::Unresolved());
  EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kAlarm);
  HoldInput isolated = Hold::Good(20.0, 3);  // weak, three cables: would never count
  isolated.resolved = true;
  isolated.status = PoseStatus::kExcluded;
  EXPECT_EQ(h.Step(isolated), PoseStatus::kExcluded);
  EXPECT_FALSE(h.held);
  EXPECT_FALSE(h.hold.holding());
}

// Kept on an unreachable pose: consistent readings at a pose 3 ft off the
// machine's path. The hold judges it against the track as it was when the
// hold began, coasted to now: NIS = nu^T (P_coast + P + jitter)^-1 nu
// (recomputed here from the track's Extrapolate) stays above chi2_3 for the
// first samples, and falls below it as the coasted covariance grows (white
// acceleration: ~t^4). The hold is released exactly recovery_samples after
// the first sample that agrees, and never before. The live tracker passed in
// is made to follow the wrong pose: the stage must use its own copy. (The
// heading budget is opened here, 30 deg, so that the agreement alone is
// seen; with the default 3 deg the track stops vouching before the 3 ft
// agree, and the hold is never released by the count.)
TEST(AlarmHold, KeptWhileThePoseDisagreesWithTheCoastedTrack) {
  PoseEstimatorOptions wide;
  wide.hold_track_max_heading_2sigma_deg = 30.0;
  Hold h(wide);
  const int within_wide_budget = h.SamplesWithinBudget();
  const ConstantVelocityTracker at_start = h.tracker;
  h.Step(Hold::Unresolved());
  int first_agreeing = -1, released = -1;
  for (int k = 1; k <= 80 && released < 0; ++k) {
    const double t_next = h.t + kDt;
    Pose2 coasted;
    Eigen::Matrix3d coasted_cov;
    ASSERT_TRUE(at_start.Extrapolate(t_next, &coasted, &coasted_cov));
    Pose2 wrong = Truth(t_next);
    wrong.x += 3.0;
    const Eigen::Vector3d nu(wrong.x - coasted.x, wrong.y - coasted.y,
                             WrapAngle(wrong.heading_rad - coasted.heading_rad));
    const double nis = nu.dot((coasted_cov + kCov).inverse() * nu);
    if (first_agreeing < 0 && nis <= h.thresholds.Chi2(3)) first_agreeing = k;
    // The live track follows the wrong pose (it must not matter).
    h.tracker.Update(t_next, wrong, kCov);
    if (h.Step(Hold::Good(), 3.0) != PoseStatus::kAlarm) released = k;
  }
  ASSERT_GT(first_agreeing, 5);  // 3 ft is far at first
  ASSERT_LE(first_agreeing + h.options.recovery_samples, within_wide_budget);
  EXPECT_EQ(released, first_agreeing + h.options.recovery_samples - 1)
      << "first agreeing sample " << first_agreeing;
  {
    Hold d;  // the default budget: the count ends past it, never released
    ASSERT_LT(d.SamplesWithinBudget(), first_agreeing + d.options.recovery_samples - 1);
    d.Step(Hold::Unresolved());
    for (int k = 1; k <= 80; ++k) EXPECT_EQ(d.Step(Hold::Good(), 3.0), PoseStatus::kAlarm) << k;
  }
  std::printf(
      "3 ft off the path: agrees with the coasted track after %d samples (%.1f s), "
      "released after %d\n",
      first_agreeing, first_agreeing * kDt, released);
  // On the path the same hold is released after N.
  Hold g;
  g.Step(Hold::Unresolved());
  int k = 1;
  while (g.Step(Hold::Good()) == PoseStatus::kAlarm) ++k;
  EXPECT_EQ(k, g.options.recovery_samples);
}

// A branch ambiguity is released by three-cable samples with no other root
// near (they count); an unresolved alarm is not (three cables cannot vouch),
// and one during a branch hold makes it an unresolved hold.
TEST(AlarmHold, BranchHoldsCountThreeCableSamples) {
  HoldInput branch = Hold::Good(0.0, 3);
  branch.branch_ambiguous = true;
  branch.status = PoseStatus::kAlarm;
  const HoldInput three = Hold::Good(std::numeric_limits<double>::infinity(), 3);
  {
    Hold h;
    h.Step(branch);
    EXPECT_TRUE(h.hold.holding());
    for (int k = 1; k < 10; ++k) EXPECT_EQ(h.Step(three), PoseStatus::kAlarm) << k;
    EXPECT_EQ(h.Step(three), PoseStatus::kOk);
  }
  {
    Hold h;
    h.Step(Hold::Unresolved());
    for (int k = 0; k < 30; ++k) EXPECT_EQ(h.Step(three), PoseStatus::kAlarm) << k;
  }
  {
    Hold h;
    h.Step(branch);
    h.Step(three);
    h.Step(Hold::Unresolved());
    for (int k = 0; k < 2; ++k) EXPECT_EQ(h.Step(three), PoseStatus::kAlarm) << k;
    // Four cables release it as usual (within the track's heading budget).
    ASSERT_GE(h.SamplesWithinBudget(), 10);
    for (int k = 1; k < 10; ++k) EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kAlarm);
    EXPECT_EQ(h.Step(Hold::Good()), PoseStatus::kOk);
  }
  // Strong geometry needs four cables: a three-cable sample never releases at
  // once, even with a zero bound.
  {
    Hold h;
    h.Step(branch);
    EXPECT_EQ(h.Step(Hold::Good(0.0, 3)), PoseStatus::kAlarm);
  }
}

// No track when the hold began: nothing to agree with, consistency and
// geometry decide. Reset ends a hold.
TEST(AlarmHold, WithoutATrackAndAfterReset) {
  Hold h;
  h.tracker.Reset();
  h.Step(Hold::Unresolved());
  int k = 1;
  while (h.Step(Hold::Good(), 50.0) == PoseStatus::kAlarm) ++k;  // 50 ft off: no track to judge
  EXPECT_EQ(k, 10);
  Hold g;
  g.Step(Hold::Unresolved());
  g.hold.Reset();
  EXPECT_FALSE(g.hold.holding());
  EXPECT_EQ(g.Step(Hold::Good()), PoseStatus::kOk);
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
