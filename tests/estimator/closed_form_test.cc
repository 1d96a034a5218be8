// Tests of the IC 9254 closed-form solutions (estimator/closed_form.h).
//
// Sources of the expected numbers:
// - round trips: a pose is turned into readings by the independent cable model
//   (estimator/cable_model.h, PredictReadings: 3-D distance, zero_length,
//   scale), and the closed form must give the pose back (property pose ->
//   lengths -> pose, exact in exact arithmetic);
// - the true branch sign of a pose is computed from the attachments' local
//   positions (ThreeTransducerBranchSign: the sign of epsilon / eta in eqs.
//   57-60) and checked here once by hand for the nominal start pose;
// - hand computations for the nominal layout (SCENARIO.md) are given inline.
#include "estimator/closed_form.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "estimator/cable_model.h"
#include "simulator/maneuver.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

constexpr double kTol = 1e-9;  // ft and rad (issue 2 item 4)

double PoseError(const Pose2& a, const Pose2& b) {
  return std::max({std::abs(a.x - b.x), std::abs(a.y - b.y),
                   std::abs(WrapAngle(a.heading_rad - b.heading_rad))});
}

bool Finite(const Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.heading_rad);
}

Eigen::VectorXd Readings(const Layout& layout, const Pose2& pose) {
  Eigen::VectorXd r;
  PredictReadings(layout, pose, &r);
  return r;
}

// Horizontal distance of point p from the line through q1 and q2.
double DistanceFromLine(const Eigen::Vector2d& p, const Eigen::Vector2d& q1,
                        const Eigen::Vector2d& q2) {
  const Eigen::Vector2d u = (q2 - q1).normalized();
  const Eigen::Vector2d d = p - q1;
  return std::abs(u.x() * d.y() - u.y() * d.x());
}

// How far every triangle the closed forms use is from flat, at `pose`: the
// smallest of the attachments' distances from the anchor line and the anchors'
// distances from the line through the attachments (layout units). The
// solutions lose digits as 1 / this (the conditioning of a flat triangle).
double Flatness(const Layout& layout, const ClosedFormTopology& topo, const Pose2& pose) {
  const Eigen::Vector2d a1 = layout.anchors[topo.anchor1].xyz_local.head<2>();
  const Eigen::Vector2d a2 = layout.anchors[topo.anchor2].xyz_local.head<2>();
  const Eigen::Vector2d m9 =
      pose.TransformToLocal(layout.attachments[topo.attachment9].xyz_machine.head<2>());
  const Eigen::Vector2d m10 =
      pose.TransformToLocal(layout.attachments[topo.attachment10].xyz_machine.head<2>());
  return std::min({DistanceFromLine(m9, a1, a2), DistanceFromLine(m10, a1, a2),
                   DistanceFromLine(a1, m9, m10), DistanceFromLine(a2, m9, m10)});
}

// A pose in SCENARIO.md's reference workspace: machine in the entry or the
// crosscut, x 8..55, |y| <= 6, heading -30..120 deg.
Pose2 RandomWorkspacePose(std::mt19937* rng) {
  std::uniform_real_distribution<double> ux(8.0, 55.0), uy(-6.0, 6.0),
      uh(DegToRad(-30.0), DegToRad(120.0));
  const double x = ux(*rng), y = uy(*rng), h = uh(*rng);
  return Pose2(x, y, h);
}

TEST(ClosedForm, StatusNames) {
  EXPECT_STREQ(ClosedFormStatusName(ClosedFormStatus::kOk), "ok");
  EXPECT_STREQ(ClosedFormStatusName(ClosedFormStatus::kSideConditionViolated),
               "side_condition_violated");
  EXPECT_STREQ(ClosedFormStatusName(ClosedFormStatus::kNoTriangle), "no_triangle");
}

TEST(ClosedForm, FindsNominalTopology) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  // SCENARIO.md: T1 = A1-M9, T2 = A1-M10, T3 = A2-M9, T4 = A2-M10.
  EXPECT_EQ(layout.anchors[topo.anchor1].id, "A1");
  EXPECT_EQ(layout.anchors[topo.anchor2].id, "A2");
  EXPECT_EQ(layout.attachments[topo.attachment9].id, "M9");
  EXPECT_EQ(layout.attachments[topo.attachment10].id, "M10");
  EXPECT_EQ(layout.transducers[topo.transducer[0]].id, "T1");
  EXPECT_EQ(layout.transducers[topo.transducer[1]].id, "T2");
  EXPECT_EQ(layout.transducers[topo.transducer[2]].id, "T3");
  EXPECT_EQ(layout.transducers[topo.transducer[3]].id, "T4");
  // The anchor line is x = 0; the machine side is +x (SCENARIO.md).
  EXPECT_NEAR(topo.machine_side_normal.x(), 1.0, 1e-15);
  EXPECT_NEAR(topo.machine_side_normal.y(), 0.0, 1e-15);
}

// The nominal start pose (10, 0, 0) by hand: T1 = A1(0,-4,4) -> M9 (10,4,3.5)
// = sqrt(100 + 64 + 0.25), T2 = T3 = sqrt(100 + 0.25), T4 = sqrt(164.25).
TEST(ClosedForm, NominalStartPoseByHand) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  Eigen::VectorXd r(4);
  r << std::sqrt(164.25), std::sqrt(100.25), std::sqrt(100.25), std::sqrt(164.25);
  const ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_NEAR(s.pose.x, 10.0, 1e-12);
  EXPECT_NEAR(s.pose.y, 0.0, 1e-12);
  EXPECT_NEAR(s.pose.heading_rad, 0.0, 1e-12);
  // By hand at (10, 0, 0): a = sign(cross(M10 - A1, M9 - A1)) =
  // sign(cross((10,0), (10,8))) = +1; b = sign(cross((10,-8), (10,0))) = +1:
  // both positive in the initial position, as eqs. 57-60 require.
  for (int e = 0; e < 4; ++e) {
    EXPECT_EQ(ThreeTransducerBranchSign(layout, topo, Pose2(10, 0, 0), e), 1) << e;
    const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, e);
    ASSERT_TRUE(t.branch[0].ok()) << e << " " << t.branch[0].message;
    EXPECT_LT(PoseError(t.branch[0].pose, Pose2(10, 0, 0)), 1e-12) << e;
  }
}

// With SCENARIO.md's anchors (A1 = (0,-4), A2 = (0,4)) the paper's upper sign
// +alpha of eq. 20 would put M9 at x < 0: the mirror pose. The machine-side
// answer is the true one, and the mirror pose has the same lengths.
TEST(ClosedForm, NominalLayoutUsesMachineSideNotPaperUpperSign) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  const Pose2 truth(20, 1, DegToRad(10));
  // The mirror image in the anchor line x = 0: attachments (x, y) -> (-x, y);
  // the pose that puts M9 (0,4) and M10 (0,-4) there (theta_8 = pi/2).
  const Eigen::Vector2d m9 = truth.TransformToLocal(Eigen::Vector2d(0, 4));
  const Eigen::Vector2d m10 = truth.TransformToLocal(Eigen::Vector2d(0, -4));
  const Eigen::Vector2d m9m(-m9.x(), m9.y()), m10m(-m10.x(), m10.y());
  const double hm = std::atan2((m9m - m10m).y(), (m9m - m10m).x()) - kPi / 2;
  const Pose2 mirror(m9m.x() + 4 * std::sin(hm), m9m.y() - 4 * std::cos(hm), hm);
  EXPECT_LT((Readings(layout, mirror) - Readings(layout, truth)).cwiseAbs().maxCoeff(), 1e-12);
  const ClosedFormSolution s = SolveFourTransducer(layout, topo, Readings(layout, truth));
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_LT(PoseError(s.pose, truth), kTol);
  EXPECT_GT(PoseError(s.pose, mirror), 1.0);
}

TEST(ClosedForm, FourTransducerRoundTripReferenceWorkspace) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  std::mt19937 rng(20261212);
  int used = 0;
  double worst = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const Pose2 truth = RandomWorkspacePose(&rng);
    if (!SideConditionHolds(layout, topo, truth, 0.5)) continue;
    ++used;
    ClosedFormOptions options;
    options.reference = truth;
    const ClosedFormSolution s =
        SolveFourTransducer(layout, topo, Readings(layout, truth), options);
    ASSERT_TRUE(s.ok()) << trial << ": " << s.message;
    const double err = PoseError(s.pose, truth);
    worst = std::max(worst, err);
    ASSERT_LT(err, kTol) << trial << " x=" << truth.x << " y=" << truth.y
                         << " h=" << RadToDeg(truth.heading_rad);
  }
  // The workspace keeps the attachments well in front of the anchors (x
  // >= 4.5).
  EXPECT_EQ(used, 5000);
  RecordProperty("worst_error", std::to_string(worst));
}

// Each three-transducer solution, on the branch the true pose has, gives the
// pose back; the other branch is a different pose that reproduces the same
// three readings (so both branches are genuine solutions of eqs. 3-6).
TEST(ClosedForm, ThreeTransducerRoundTripReferenceWorkspace) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  std::mt19937 rng(977);
  std::array<int, 4> used = {0, 0, 0, 0};
  std::array<int, 2> branch_seen = {0, 0};
  for (int trial = 0; trial < 4000; ++trial) {
    const Pose2 truth = RandomWorkspacePose(&rng);
    if (!SideConditionHolds(layout, topo, truth, 0.5)) continue;
    // Skip the thin band where an anchor is within 1e-3 ft of the line through
    // the attachments: there the branches meet and a flat triangle amplifies
    // rounding (1 / flatness); the crosscut test covers passing through it.
    if (Flatness(layout, topo, truth) < 1e-3) continue;
    const Eigen::VectorXd r = Readings(layout, truth);
    for (int e = 0; e < 4; ++e) {
      const int sign = ThreeTransducerBranchSign(layout, topo, truth, e);
      ASSERT_NE(sign, 0);
      const int k = sign > 0 ? 0 : 1;
      ++branch_seen[k];
      const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, e);
      ASSERT_TRUE(t.branch[k].ok()) << trial << " excl " << e << ": " << t.branch[k].message;
      ASSERT_LT(PoseError(t.branch[k].pose, truth), kTol)
          << trial << " excl " << e << " x=" << truth.x << " y=" << truth.y
          << " h=" << RadToDeg(truth.heading_rad);
      ++used[e];
      // The other branch: same three readings, different pose.
      const ClosedFormSolution& other = t.branch[1 - k];
      if (other.status == ClosedFormStatus::kOk ||
          other.status == ClosedFormStatus::kSideConditionViolated) {
        const Eigen::VectorXd ro = Readings(layout, other.pose);
        for (int role = 0; role < 4; ++role) {
          if (role == e) continue;
          const int ti = topo.transducer[role];
          ASSERT_NEAR(ro[ti], r[ti], 1e-9) << trial << " excl " << e << " role " << role;
        }
        EXPECT_GT(PoseError(other.pose, truth), 1e-6);
      }
    }
  }
  for (int e = 0; e < 4; ++e) EXPECT_GT(used[e], 3500) << e;
  // The workspace holds poses on both branches (heading -30..120 deg).
  EXPECT_GT(branch_seen[0], 100);
  EXPECT_GT(branch_seen[1], 100);
}

TEST(ClosedForm, RoundTripWithZeroLengthAndScale) {
  Layout layout = testing_util::NominalLayout();
  const double zero[4] = {1.5, 0.25, 2.0, 0.75};
  const double scale[4] = {1.01, 0.995, 1.003, 0.98};
  for (int i = 0; i < 4; ++i) {
    layout.transducers[i].zero_length = zero[i];
    layout.transducers[i].scale = scale[i];
  }
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  std::mt19937 rng(5);
  for (int trial = 0; trial < 2000; ++trial) {
    const Pose2 truth = RandomWorkspacePose(&rng);
    if (Flatness(layout, topo, truth) < 1e-3) continue;
    const Eigen::VectorXd r = Readings(layout, truth);
    const ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_LT(PoseError(s.pose, truth), kTol) << trial;
    for (int e = 0; e < 4; ++e) {
      const int k = ThreeTransducerBranchSign(layout, topo, truth, e) > 0 ? 0 : 1;
      const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, e);
      ASSERT_TRUE(t.branch[k].ok()) << t.branch[k].message;
      ASSERT_LT(PoseError(t.branch[k].pose, truth), kTol) << trial << " excl " << e;
    }
  }
  // Ignoring zero_length and scale would be wrong: the same readings in the
  // unmodified layout give another pose.
  const Layout plain = testing_util::NominalLayout();
  const Pose2 truth(30, 2, 0.3);
  const ClosedFormSolution s = SolveFourTransducer(plain, topo, Readings(layout, truth));
  EXPECT_GT(PoseError(s.pose, truth), 0.1);
}

// A random layout with the 2 x 2 topology: anchors behind the machine at
// random heights, attachments on the machine body, ids and the order of
// anchors, attachments and transducers shuffled, an extra transducer that is
// not part of the topology, zero_length and scale set.
struct RandomLayout {
  Layout layout;
  int a1 = 0, a2 = 0, m9 = 0, m10 = 0;  // indices of the generating roles
};

RandomLayout MakeRandomLayout(std::mt19937* rng) {
  std::uniform_real_distribution<double> ax(-6.0, 6.0), ay(-9.0, 9.0), az(0.0, 6.0);
  std::uniform_real_distribution<double> bx(0.0, 34.0), by(-5.5, 5.5), bz(0.0, 3.5);
  std::uniform_real_distribution<double> zl(0.0, 3.0), sc(0.98, 1.02);
  Eigen::Vector3d anchors[3], atts[3];
  do {
    for (auto& a : anchors) a = Eigen::Vector3d(ax(*rng), ay(*rng), az(*rng));
  } while ((anchors[0] - anchors[1]).head<2>().norm() < 3.0);
  do {
    for (auto& b : atts) b = Eigen::Vector3d(bx(*rng), by(*rng), bz(*rng));
  } while ((atts[0] - atts[1]).head<2>().norm() < 3.0);
  RandomLayout out;
  Layout& L = out.layout;
  L.name = "random";
  // Shuffled positions of the generating anchors/attachments.
  std::vector<int> pa = {0, 1, 2}, pm = {0, 1, 2};
  std::shuffle(pa.begin(), pa.end(), *rng);
  std::shuffle(pm.begin(), pm.end(), *rng);
  L.anchors.resize(3);
  L.attachments.resize(3);
  const char* anchor_ids[3] = {"north", "B7", "a"};
  const char* att_ids[3] = {"rear_left", "X", "m1"};
  for (int i = 0; i < 3; ++i) {
    L.anchors[pa[i]] = Anchor{anchor_ids[i], anchors[i]};
    L.attachments[pm[i]] = Attachment{att_ids[i], atts[i]};
  }
  out.a1 = pa[0];
  out.a2 = pa[1];
  out.m9 = pm[0];
  out.m10 = pm[1];
  // Four topology cables plus one from the third anchor to the third
  // attachment.
  std::vector<std::pair<int, int>> cables = {
      {pa[0], pm[0]}, {pa[0], pm[1]}, {pa[1], pm[0]}, {pa[1], pm[1]}, {pa[2], pm[2]}};
  std::shuffle(cables.begin(), cables.end(), *rng);
  const char* tids[5] = {"w4", "Z", "cable-1", "T9", "q"};
  for (int i = 0; i < 5; ++i) {
    Transducer t;
    t.id = tids[i];
    t.anchor = cables[i].first;
    t.attachment = cables[i].second;
    t.range = 80;
    t.sigma = 0.02;
    t.zero_length = zl(*rng);
    t.scale = sc(*rng);
    L.transducers.push_back(t);
  }
  return out;
}

TEST(ClosedForm, RoundTripRandomLayoutsWithHeightsAndShuffledIds) {
  std::mt19937 rng(42);
  int layouts = 0, poses = 0;
  for (int l = 0; l < 60; ++l) {
    const RandomLayout rl = MakeRandomLayout(&rng);
    const Layout& layout = rl.layout;
    ASSERT_TRUE(ValidateLayout(layout, "random").ok())
        << ValidateLayout(layout, "random").message();
    ClosedFormTopology topo;
    ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
    // The topology found is the generating one (up to swapping A1/A2 and
    // M9/M10, which the layout order decides).
    EXPECT_EQ(std::min(topo.anchor1, topo.anchor2), std::min(rl.a1, rl.a2));
    EXPECT_EQ(std::max(topo.anchor1, topo.anchor2), std::max(rl.a1, rl.a2));
    EXPECT_EQ(std::min(topo.attachment9, topo.attachment10), std::min(rl.m9, rl.m10));
    EXPECT_EQ(std::max(topo.attachment9, topo.attachment10), std::max(rl.m9, rl.m10));
    for (int role = 0; role < 4; ++role) {
      const Transducer& t = layout.transducers[topo.transducer[role]];
      EXPECT_EQ(t.anchor, role < 2 ? topo.anchor1 : topo.anchor2);
      EXPECT_EQ(t.attachment, role % 2 == 0 ? topo.attachment9 : topo.attachment10);
    }
    ++layouts;
    std::uniform_real_distribution<double> ux(10.0, 50.0), uy(-6.0, 6.0), uh(-kPi, kPi);
    for (int trial = 0; trial < 100; ++trial) {
      const Pose2 truth(ux(rng), uy(rng), uh(rng));
      // Only poses the closed form can answer: side condition with margin and
      // no triangle flatter than 0.5 ft (conditioning, see Flatness).
      if (!SideConditionHolds(layout, topo, truth, 0.5)) continue;
      if (Flatness(layout, topo, truth) < 0.5) continue;
      ++poses;
      const Eigen::VectorXd r = Readings(layout, truth);
      const ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
      ASSERT_TRUE(s.ok()) << s.message;
      ASSERT_LT(PoseError(s.pose, truth), kTol) << "layout " << l << " trial " << trial;
      for (int e = 0; e < 4; ++e) {
        const int k = ThreeTransducerBranchSign(layout, topo, truth, e) > 0 ? 0 : 1;
        const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, e);
        ASSERT_TRUE(t.branch[k].ok()) << t.branch[k].message;
        ASSERT_LT(PoseError(t.branch[k].pose, truth), kTol)
            << "layout " << l << " trial " << trial << " excl " << e;
      }
    }
  }
  EXPECT_EQ(layouts, 60);
  EXPECT_GT(poses, 1000);
}

// SCENARIO.md crosscut (14,0,0) -> (40,-4,90 deg) at 5 Hz: every tracked
// three-transducer solution equals the truth at every sample, its sign equals
// the truth's branch sign wherever that is defined, and at least one solution
// changes sign on the way (else the test would prove nothing).
TEST(ClosedForm, TrackerFollowsCrosscutThroughSignChanges) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  Maneuver crosscut;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &crosscut));
  const std::vector<double> times = crosscut.SampleTimes(5.0);
  ASSERT_GT(times.size(), 300u);  // duration 1.5 * 26.31 / 0.54 = 73.07 s

  ThreeTransducerTracker tracker(layout, topo);
  tracker.Initialize(times[0], crosscut.PoseAt(times[0]));
  std::array<int, 4> tracked_changes = {0, 0, 0, 0}, truth_changes = {0, 0, 0, 0};
  std::array<int, 4> last_tracked = {1, 1, 1, 1}, last_truth = {1, 1, 1, 1};
  // What a fixed sign (no tracking) would give after the change.
  std::array<double, 4> untracked_worst = {0, 0, 0, 0};
  int loose_samples = 0;
  for (double t : times) {
    const Pose2 truth = crosscut.PoseAt(t);
    const Eigen::VectorXd r = Readings(layout, truth);
    for (int e = 0; e < 4; ++e) {
      const ClosedFormSolution s = tracker.Update(t, r, e);
      ASSERT_TRUE(s.ok()) << "t=" << t << " excl " << e << ": " << s.message;
      // gap: distance of the solution's anchor from the line through M9 and
      // M10, the height of its second triangle. The readings carry rounding of
      // ~1e-14 ft (1 ulp of ~40 ft), which a flat triangle amplifies by about
      // length / gap (~40 / gap): at the crosscut's last sample A1 is only
      // 1.8e-4 ft from that line (the end pose (40,-4,90) puts it on it), so
      // there the bound is scaled by 1e-3 / gap. That is still 1e3 times
      // smaller than the distance to the other branch (asserted below).
      const Eigen::Vector2d anchor =
          layout.anchors[e >= 2 ? topo.anchor1 : topo.anchor2].xyz_local.head<2>();
      const double gap =
          DistanceFromLine(anchor, truth.TransformToLocal({0, 4}), truth.TransformToLocal({0, -4}));
      const double tol = kTol * std::max(1.0, 1e-3 / gap);
      if (tol > kTol) ++loose_samples;
      ASSERT_LT(PoseError(s.pose, truth), tol) << "t=" << t << " excl " << e;
      const ThreeTransducerSolution both = SolveThreeTransducer(layout, topo, r, e);
      const int other = tracker.sign(e) > 0 ? 1 : 0;
      if (gap > 1e-6) {
        EXPECT_GT(PoseError(both.branch[other].pose, truth), 1e3 * tol)
            << "t=" << t << " excl " << e;
      }
      const int truth_sign = ThreeTransducerBranchSign(layout, topo, truth, e);
      if (tracker.sign(e) != last_tracked[e]) ++tracked_changes[e];
      last_tracked[e] = tracker.sign(e);
      // Where the anchor is (nearly) on the line through the attachments both
      // branches coincide and the sign is immaterial.
      if (gap > 1e-6) {
        EXPECT_EQ(tracker.sign(e), truth_sign) << "t=" << t << " excl " << e;
        if (truth_sign != last_truth[e]) ++truth_changes[e];
        last_truth[e] = truth_sign;
      }
      untracked_worst[e] = std::max(untracked_worst[e], PoseError(both.branch[0].pose, truth));
    }
  }
  // Only the last sample (t = 73.0 s, 0.07 s before the end) for psi_3, psi_4.
  EXPECT_LE(loose_samples, 2);
  // Independent count (ThreeTransducerBranchSign of the truth): b (psi_1,
  // psi_2) changes once, when A2 = (0,4) crosses the machine's rear line; a
  // (psi_3, psi_4) never does: A1 = (0,-4) only reaches that line at the end
  // pose (40,-4,90), where the rear line is y = -4.
  EXPECT_EQ(truth_changes[0], 1);
  EXPECT_EQ(truth_changes[1], 1);
  EXPECT_EQ(truth_changes[2], 0);
  EXPECT_EQ(truth_changes[3], 0);
  const int total = std::accumulate(truth_changes.begin(), truth_changes.end(), 0);
  ASSERT_GE(total, 1);
  for (int e = 0; e < 4; ++e) EXPECT_EQ(tracked_changes[e], truth_changes[e]) << e;
  // Without tracking, the +1 branch of psi_1 and psi_2 is far off after the
  // change.
  EXPECT_GT(untracked_worst[0], 1.0);
  EXPECT_GT(untracked_worst[1], 1.0);
  EXPECT_LT(untracked_worst[2], 1e-8);
  EXPECT_LT(untracked_worst[3], 1e-8);
}

// The tracker also works from the paper's initial configuration (signs +1)
// without Initialize, survives failed samples (a NaN reading) and rejects a
// bad role; along the advance (10,0,0) -> (50,0,0) no sign changes (by hand:
// heading stays 0, so both anchors stay behind the rear line x = 10..50).
TEST(ClosedForm, TrackerStartsWithoutInitializeAndSurvivesGaps) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  Maneuver advance;
  ASSERT_TRUE(Maneuver::Reference("advance", &advance));
  ThreeTransducerTracker tracker(layout, topo);
  EXPECT_EQ(tracker.Update(0, Readings(layout, advance.PoseAt(0)), 7).status,
            ClosedFormStatus::kInvalidReading);
  int k = 0, failed = 0;
  for (double t : advance.SampleTimes(5.0)) {
    const Pose2 truth = advance.PoseAt(t);
    Eigen::VectorXd r = Readings(layout, truth);
    if (k % 50 == 25) r[topo.transducer[0]] = std::nan("");  // T1 drops out
    for (int e = 0; e < 4; ++e) {
      const ClosedFormSolution s = tracker.Update(t, r, e);
      if (k % 50 == 25 && e != 0) {
        EXPECT_EQ(s.status, ClosedFormStatus::kInvalidReading);
        ++failed;
        continue;
      }
      ASSERT_TRUE(s.ok()) << "t=" << t << " excl " << e << ": " << s.message;
      ASSERT_LT(PoseError(s.pose, truth), kTol) << "t=" << t << " excl " << e;
      EXPECT_EQ(tracker.sign(e), 1);
    }
    ++k;
  }
  EXPECT_GT(failed, 0);
}

// With SCENARIO.md's nominal reading noise (1-sigma 0.0208 ft) the second
// triangle is within noise of flat for many samples around a sign change, so
// the tracker is corroborated by the four-transducer solution (the paper's
// strategy while all four cables are trusted). Then, on three fixed noise
// seeds, (1) no sample fails (the tracker's default triangle tolerance turns
// noise-level misses into flat triangles) and (2) wherever the solution's
// anchor is more than 2 ft from the line through the attachments, the tracked
// sign is the truth's (ThreeTransducerBranchSign of the true pose), so psi_1
// and psi_2 do change sign through the crosscut.
TEST(ClosedForm, CorroboratedTrackerKeepsTheBranchUnderReadingNoise) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  Maneuver crosscut;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &crosscut));
  for (int seed : {1, 2, 3}) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, 0.0208);
    ThreeTransducerTracker tracker(layout, topo);
    tracker.Initialize(0.0, crosscut.PoseAt(0.0));
    int checked = 0;
    for (double t : crosscut.SampleTimes(5.0)) {
      const Pose2 truth = crosscut.PoseAt(t);
      Eigen::VectorXd r = Readings(layout, truth);
      for (int i = 0; i < r.size(); ++i) r[i] += noise(rng);
      const ClosedFormSolution four = SolveFourTransducer(layout, topo, r);
      ASSERT_TRUE(four.ok()) << four.message;
      for (int e = 0; e < 4; ++e) {
        const ClosedFormSolution s = tracker.Update(t, r, e, four.pose);
        ASSERT_TRUE(s.ok()) << "seed " << seed << " t=" << t << " excl " << e << ": " << s.message;
        const Eigen::Vector2d anchor =
            layout.anchors[e >= 2 ? topo.anchor1 : topo.anchor2].xyz_local.head<2>();
        const double gap = DistanceFromLine(anchor, truth.TransformToLocal({0, 4}),
                                            truth.TransformToLocal({0, -4}));
        if (gap > 2.0) {
          ++checked;
          EXPECT_EQ(tracker.sign(e), ThreeTransducerBranchSign(layout, topo, truth, e))
              << "seed " << seed << " t=" << t << " excl " << e;
        }
      }
    }
    EXPECT_GT(checked, 1200);  // of 4 x 366 samples
    EXPECT_EQ(tracker.sign(0), -1);
    EXPECT_EQ(tracker.sign(1), -1);
  }
}

TEST(ClosedForm, FourTransducerClosureShowsInconsistentReadings) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  Eigen::VectorXd r = Readings(layout, Pose2(25, 2, 0.4));
  ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s.closure, 0.0, 1e-12);
  r[topo.transducer[0]] += 0.5;  // T1 reads 0.5 ft long
  s = SolveFourTransducer(layout, topo, r);
  ASSERT_TRUE(s.ok());
  EXPECT_GT(std::abs(s.closure), 0.05);
}

// Side condition: a machine behind the anchor line (x < 0) has exactly the
// lengths of its mirror image in front; given a reference pose there, the
// solver reports kSideConditionViolated instead of silently answering.
TEST(ClosedForm, SideConditionViolationReported) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  const Pose2 behind(-20, 1, 0.2);
  EXPECT_FALSE(SideConditionHolds(layout, topo, behind));
  EXPECT_TRUE(SideConditionHolds(layout, topo, Pose2(20, 1, 0.2)));
  const Eigen::VectorXd r = Readings(layout, behind);
  ClosedFormOptions options;
  options.reference = behind;
  const ClosedFormSolution s = SolveFourTransducer(layout, topo, r, options);
  EXPECT_EQ(s.status, ClosedFormStatus::kSideConditionViolated) << s.message;
  EXPECT_FALSE(s.message.empty());
  EXPECT_TRUE(Finite(s.pose));
  // The answer is the machine-side one: the mirror image in x = 0, whose
  // attachments are those of `behind` with x negated. By hand: M9 - M10 =
  // 8 (-sin 0.2, cos 0.2) mirrors to 8 (sin 0.2, cos 0.2), heading -0.2, and
  // the origin (midpoint of M9 and M10) (-20, 1) mirrors to (20, 1).
  EXPECT_TRUE(SideConditionHolds(layout, topo, s.pose));
  EXPECT_LT(PoseError(s.pose, Pose2(20, 1, -0.2)), kTol);
  for (int e = 0; e < 4; ++e) {
    const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, e, options);
    EXPECT_EQ(t.branch[0].status, ClosedFormStatus::kSideConditionViolated) << e;
    EXPECT_EQ(t.branch[1].status, ClosedFormStatus::kSideConditionViolated) << e;
  }
  // A three-transducer branch whose answer itself crosses the line. At
  // (3, 0, 0), psi_4's other branch (a = -1) reflects M10 = (3,-4) in the line
  // A1 -> M9 = (0,-4) -> (3,4): by hand M10' = (-2.26, -2.03), behind x = 0.
  {
    const Eigen::VectorXd near = Readings(layout, Pose2(3, 0, 0));
    const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, near, 3);
    ASSERT_TRUE(t.branch[0].ok()) << t.branch[0].message;
    EXPECT_LT(PoseError(t.branch[0].pose, Pose2(3, 0, 0)), kTol);
    EXPECT_EQ(t.branch[1].status, ClosedFormStatus::kSideConditionViolated) << t.branch[1].message;
    const Eigen::Vector2d m10 = t.branch[1].pose.TransformToLocal(Eigen::Vector2d(0, -4));
    EXPECT_NEAR(m10.x(), 3.0 * 9.0 / 73.0 - 3.0 * 64.0 / 73.0, 1e-9);
    EXPECT_NEAR(m10.y(), -4.0 + 2.0 * 3.0 * 24.0 / 73.0, 1e-9);
  }
  // One attachment across the line (M10 behind, M9 in front) also counts.
  // Pose (1, 0, 80 deg): M9 = (1 - 4 sin 80, 4 cos 80) has x = -2.94 < 0,
  // M10 = (1 + 4 sin 80, -4 cos 80) has x = 4.94 > 0.
  const Pose2 straddling(1, 0, DegToRad(80));
  EXPECT_FALSE(SideConditionHolds(layout, topo, straddling));
  options.reference = straddling;
  EXPECT_EQ(SolveFourTransducer(layout, topo, Readings(layout, straddling), options).status,
            ClosedFormStatus::kSideConditionViolated);
}

// Both attachments on the anchor line x = 0 (pose (0, 10, 0): M9 = (0,14),
// M10 = (0,6)): the triangles are flat and the side is undecidable.
TEST(ClosedForm, AttachmentOnAnchorLineReported) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  const Eigen::VectorXd r = Readings(layout, Pose2(0, 10, 0));
  const ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kSideConditionViolated) << s.message;
  EXPECT_TRUE(Finite(s.pose));
  for (int e = 0; e < 4; ++e) {
    const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, e);
    for (int k = 0; k < 2; ++k) {
      EXPECT_NE(t.branch[k].status, ClosedFormStatus::kOk) << e << " " << k;
      EXPECT_TRUE(Finite(t.branch[k].pose));
    }
  }
}

// Five anchors/attachments' worth of transducers, permuted ids and order: the
// topology is found and the solution round-trips.
TEST(ClosedForm, FindsTopologyInLargerLayout) {
  Layout layout;
  layout.name = "big";
  layout.anchors = {
      {"Q", {5, 8, 1}}, {"left", {0, 4, 4}}, {"P", {-3, -7, 2}}, {"right", {0, -4, 4}}};
  layout.attachments = {{"nose", {30, 0, 3}}, {"r", {0, -4, 3.5}}, {"l", {0, 4, 3.5}}};
  auto add = [&layout](const std::string& id, int a, int m) {
    Transducer t;
    t.id = id;
    t.anchor = a;
    t.attachment = m;
    t.range = 62.5;
    t.sigma = 0.02;
    layout.transducers.push_back(t);
  };
  // Only "left" and "right" reach both "r" and "l"; Q and P reach one each.
  add("c5", 0, 0);
  add("k", 3, 2);
  add("c1", 2, 1);
  add("zz", 1, 1);
  add("T1", 0, 2);
  add("m", 3, 1);
  add("x9", 1, 2);
  ASSERT_TRUE(ValidateLayout(layout, "big").ok()) << ValidateLayout(layout, "big").message();
  ClosedFormTopology topo;
  const Status st = FindClosedFormTopology(layout, &topo);
  ASSERT_TRUE(st.ok()) << st.message();
  // Layout order: anchor 1 ("left") is A1, attachment 1 ("r") is M9.
  EXPECT_EQ(topo.anchor1, 1);
  EXPECT_EQ(topo.anchor2, 3);
  EXPECT_EQ(topo.attachment9, 1);
  EXPECT_EQ(topo.attachment10, 2);
  EXPECT_EQ(layout.transducers[topo.transducer[0]].id, "zz");  // left-r
  EXPECT_EQ(layout.transducers[topo.transducer[1]].id, "x9");  // left-l
  EXPECT_EQ(layout.transducers[topo.transducer[2]].id, "m");   // right-r
  EXPECT_EQ(layout.transducers[topo.transducer[3]].id, "k");   // right-l
  std::mt19937 rng(3);
  for (int trial = 0; trial < 500; ++trial) {
    const Pose2 truth = RandomWorkspacePose(&rng);
    if (Flatness(layout, topo, truth) < 1e-3) continue;
    Eigen::VectorXd r = Readings(layout, truth);
    r[0] = std::nan("");  // c5 is not part of the topology: not needed
    const ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
    ASSERT_TRUE(s.ok()) << s.message;
    ASSERT_LT(PoseError(s.pose, truth), kTol);
  }
}

TEST(ClosedForm, LayoutWithoutTopologyGetsClearStatus) {
  Layout layout = testing_util::NominalLayout();
  // Re-route T4 (A2-M10) to a third attachment: no anchor pair shares two
  // attachments any more.
  layout.attachments.push_back({"M11", {10, 0, 3}});
  layout.transducers[3].attachment = 2;
  ClosedFormTopology topo;
  const Status st = FindClosedFormTopology(layout, &topo);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("2 x 2"), std::string::npos) << st.message();

  // The topology exists but its anchors coincide in plan (heights differ).
  Layout flat = testing_util::NominalLayout();
  flat.anchors[1].xyz_local = Eigen::Vector3d(0, -4, 1);
  const Status st2 = FindClosedFormTopology(flat, &topo);
  EXPECT_EQ(st2.code(), StatusCode::kDegenerate) << st2.message();
}

TEST(ClosedForm, DegenerateGeometryGetsStatus) {
  const Layout nominal = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(nominal, &topo).ok());
  const Eigen::VectorXd r = Readings(nominal, Pose2(20, 0, 0));
  // r8 = 0: both attachments above one another.
  Layout l8 = nominal;
  l8.attachments[1].xyz_machine = Eigen::Vector3d(0, 4, 1.0);
  ClosedFormSolution s = SolveFourTransducer(l8, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kDegenerate);
  EXPECT_NE(s.message.find("r8"), std::string::npos) << s.message;
  EXPECT_TRUE(Finite(s.pose));
  // r3 = 0: both anchors above one another.
  Layout l3 = nominal;
  l3.anchors[1].xyz_local = Eigen::Vector3d(0, -4, 1.0);
  s = SolveFourTransducer(l3, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kDegenerate);
  EXPECT_NE(s.message.find("r3"), std::string::npos) << s.message;
  EXPECT_EQ(SolveThreeTransducer(l3, topo, r, 0).branch[1].status, ClosedFormStatus::kDegenerate);
  // A topology that does not match the layout.
  ClosedFormTopology wrong = topo;
  std::swap(wrong.transducer[0], wrong.transducer[1]);
  EXPECT_EQ(SolveFourTransducer(nominal, wrong, r).status, ClosedFormStatus::kDegenerate);
  // A topology indexing points the layout lacks.
  ClosedFormTopology out_of_range = topo;
  out_of_range.attachment10 = 9;
  EXPECT_FALSE(SideConditionHolds(nominal, out_of_range, Pose2(20, 0, 0)));
  EXPECT_EQ(ThreeTransducerBranchSign(nominal, out_of_range, Pose2(20, 0, 0), 0), 0);
  EXPECT_EQ(SolveFourTransducer(nominal, out_of_range, r).status, ClosedFormStatus::kDegenerate);
  // Out-of-range excluded role.
  EXPECT_NE(SolveThreeTransducer(nominal, topo, r, 4).branch[0].status, ClosedFormStatus::kOk);
}

TEST(ClosedForm, BadReadingsGetTheirStatus) {
  const Layout layout = testing_util::NominalLayout();
  ClosedFormTopology topo;
  ASSERT_TRUE(FindClosedFormTopology(layout, &topo).ok());
  const Eigen::VectorXd good = Readings(layout, Pose2(20, 0, 0));

  Eigen::VectorXd r = good;
  r[0] = std::nan("");
  ClosedFormSolution s = SolveFourTransducer(layout, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kInvalidReading);
  EXPECT_NE(s.message.find("T1"), std::string::npos) << s.message;
  EXPECT_TRUE(Finite(s.pose));
  // The three-transducer solution without T1 does not need it ...
  EXPECT_TRUE(SolveThreeTransducer(layout, topo, r, 0).branch[0].ok());
  // ... the others do.
  for (int e = 1; e < 4; ++e) {
    EXPECT_EQ(SolveThreeTransducer(layout, topo, r, e).branch[0].status,
              ClosedFormStatus::kInvalidReading);
  }
  r = good;
  r[2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(SolveFourTransducer(layout, topo, r).status, ClosedFormStatus::kInvalidReading);

  // Absurdly long readings (their squares overflow).
  r = good;
  r[0] = 1e300;
  r[2] = 1e300;
  s = SolveFourTransducer(layout, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kInvalidReading) << s.message;
  EXPECT_TRUE(Finite(s.pose));

  // Shorter than the height difference: every nominal cable drops 0.5 ft
  // (anchors at z = 4, attachments at z = 3.5), so a 0.3 ft cable is
  // impossible.
  r = good;
  r[1] = 0.3;
  s = SolveFourTransducer(layout, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kInvalidReading);
  EXPECT_NE(s.message.find("height"), std::string::npos) << s.message;
  // A negative cable length.
  r = good;
  r[3] = -2.0;
  EXPECT_EQ(SolveFourTransducer(layout, topo, r).status, ClosedFormStatus::kInvalidReading);

  // Triangle inequality: T1 = T3 = 2 ft cannot reach from anchors r3 = 8 ft
  // apart to one point M9 (2 + 2 < 8).
  r = good;
  r[0] = 2.0;
  r[2] = 2.0;
  s = SolveFourTransducer(layout, topo, r);
  EXPECT_EQ(s.status, ClosedFormStatus::kNoTriangle);
  EXPECT_NE(s.message.find("A1-A2-M9 (T1, T3)"), std::string::npos) << s.message;
  EXPECT_TRUE(Finite(s.pose));
  // Second triangle of psi_4: A1-M9-M10 with T2 far longer than T1 + r8.
  r = good;
  r[1] = good[0] + 8.0 + 5.0;
  const ThreeTransducerSolution t = SolveThreeTransducer(layout, topo, r, 3);
  EXPECT_EQ(t.branch[0].status, ClosedFormStatus::kNoTriangle);
  EXPECT_EQ(t.branch[1].status, ClosedFormStatus::kNoTriangle);

  // Wrong number of readings.
  EXPECT_EQ(SolveFourTransducer(layout, topo, Eigen::VectorXd::Zero(3)).status,
            ClosedFormStatus::kInvalidReading);
}

}  // namespace
}  // namespace wirepose
