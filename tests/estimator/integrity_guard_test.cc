// Integrity guard stage (estimator/internal/integrity_guard.h): the
// undetected-error bound, the three-cable branch ambiguity and the
// reachability guard.
//
// Sources: the bound against biases injected just below / above the
// chi-square threshold and the pose shift a refit actually shows; the branch
// check against an independent root search (Newton on the three cable
// equations of cable_model.h from a grid of starts); reachability limits from
// the SCENARIO.md speed limits by hand.
#include "estimator/internal/integrity_guard.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/internal/cable_fit.h"
#include "estimator/internal/thresholds.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace internal {
namespace {

using testing_util::FiveCableLayout;
using testing_util::NominalLayout;

std::vector<uint8_t> All(int n) { return std::vector<uint8_t>(n, 1); }

// SCENARIO.md: 0.54 ft/s, 3.23 deg/s, margin 1.2 (the estimator's defaults in
// the layout's feet).
ReadingCheckLimits ScenarioLimits() {
  ReadingCheckLimits l;
  l.max_speed = 0.54;
  l.max_yaw_rate_rad_per_s = DegToRad(3.23);
  l.rate_margin = 1.2;
  return l;
}

struct Guard {
  explicit Guard(const Layout& l, const PoseEstimatorOptions& o = PoseEstimatorOptions())
      : layout(l),
        options(o),
        thresholds(options, l.num_transducers()),
        guard(layout, options, thresholds, ScenarioLimits()),
        fitter(layout, options) {
    fit.Resize(l.num_transducers());
  }
  Layout layout;
  PoseEstimatorOptions options;
  Thresholds thresholds;
  IntegrityGuard guard;
  CableFitter fitter;
  CableFit fit;
};

// The bound says: a bias on cable i just under the chi-square threshold moves
// pose component k by |(P a_i)_k| sqrt(thr / r_i). Measured here: the bias
// b_i = f sqrt(thr / r_i) sigma_i (r_i from the explicit projector) is added
// to exact readings and the cables refitted; at f just below 1 the
// chi-square passes and the largest shift over i and k, in sigmas, is f
// times the bound; just above 1 the chi-square fails. The bound is a
// linearisation: with every sigma scaled by 0.01 (the bound in sigmas is
// unchanged, the biases 100 times smaller) it holds to 0.5 pct at f = 0.995 /
// 1.005; at the real sigmas (biases of 5-10 sigma, up to 0.3 ft) to 5 pct at
// f = 0.9 / 1.1.
TEST(IntegrityGuard, UndetectedErrorBoundIsTheShiftOfTheLargestUndetectedBias) {
  for (const double sigma_scale : {0.01, 1.0}) {
    const bool linear = sigma_scale < 1;
    const double below = linear ? 0.995 : 0.9, above = linear ? 1.005 : 1.1;
    const double tol = linear ? 0.005 : 0.05;
    std::mt19937 rng(5);
    std::vector<Layout> layouts = {NominalLayout(), FiveCableLayout()};
    layouts.push_back(testing_util::RandomLayout(7, &rng));
    for (Layout& layout : layouts) {
      const int n = layout.num_transducers();
      for (Transducer& t : layout.transducers) t.sigma *= sigma_scale;
      Guard g(layout);
      int poses = 0;
      for (int trial = 0; trial < 40 && poses < 4; ++trial) {
        const Pose2 truth = testing_util::RandomPose(&rng);
        if (!testing_util::WellConditioned(layout, truth)) continue;
        ++poses;
        const Eigen::VectorXd exact = testing_util::TrueReadings(layout, truth);
        g.fitter.FitSet(exact, All(n), truth, nullptr, &g.fit);
        ASSERT_TRUE(g.fit.ok);
        int worst = -2;
        const double bound = g.guard.UndetectedErrorSigmas(g.fit, All(n), n, &worst);
        const Eigen::Matrix3d P = g.fit.covariance;
        Eigen::VectorXd pr;
        Eigen::MatrixXd A;
        PredictReadings(layout, truth, &pr, &A);
        for (int i = 0; i < n; ++i) A.row(i) /= layout.transducers[i].sigma;
        const Eigen::MatrixXd R = Eigen::MatrixXd::Identity(n, n) - A * P * A.transpose();
        const double thr = g.thresholds.Chi2(n - 3);
        double measured = 0.0;
        int measured_worst = -1;
        std::vector<double> per_cable(n);
        CableFit biased;
        biased.Resize(n);
        for (int i = 0; i < n; ++i) {
          for (const double f : {below, above}) {
            Eigen::VectorXd r = exact;
            r[i] += f * std::sqrt(thr / R(i, i)) * layout.transducers[i].sigma;
            g.fitter.FitSet(r, All(n), truth, nullptr, &biased);
            ASSERT_TRUE(biased.ok);
            EXPECT_EQ(g.thresholds.Inconsistent(biased.chi2, n - 3), f > 1)
                << n << " cables, cable " << i << " chi2 " << biased.chi2 << " thr " << thr;
            if (f > 1) continue;
            const Eigen::Vector3d d = testing_util::PoseError(biased.pose, truth);
            double shift = 0.0;
            for (int k = 0; k < 3; ++k)
              shift = std::max(shift, std::abs(d[k]) / std::sqrt(P(k, k)));
            per_cable[i] = shift / f;
            if (shift / f > measured) {
              measured = shift / f;
              measured_worst = i;
            }
          }
        }
        EXPECT_NEAR(measured, bound, tol * bound) << n << " cables, sigma x " << sigma_scale;
        // The cable that attains it (unless another is within the tolerance).
        std::vector<double> sorted = per_cable;
        std::sort(sorted.rbegin(), sorted.rend());
        if (sorted[0] - sorted[1] > 2 * tol * bound) {
          EXPECT_EQ(worst, measured_worst) << n;
        }
        if (!linear)
          std::printf("%d cables: bound %.3f sigma, measured %.3f (cable %d)\n", n, bound, measured,
                      measured_worst);
      }
      EXPECT_EQ(poses, 4) << n;
    }
  }
}

// Without redundancy nothing is detectable: +inf, no cable. A cable that
// alone fixes the heading (three cables on M9, one on M10: r = 0) also
// gives +inf, and it is the worst.
TEST(IntegrityGuard, UndetectedErrorBoundIsInfiniteWithoutRedundancy) {
  const Layout nominal = NominalLayout();
  Guard g(nominal);
  const Pose2 truth(25, 0, 0.2);
  const std::vector<uint8_t> three = {1, 1, 1, 0};
  g.fitter.FitSet(testing_util::TrueReadings(nominal, truth), three, truth, nullptr, &g.fit);
  int worst = 7;
  EXPECT_EQ(g.guard.UndetectedErrorSigmas(g.fit, three, 3, &worst),
            std::numeric_limits<double>::infinity());
  EXPECT_EQ(worst, -1);

  Layout layout = nominal;
  layout.anchors.push_back({"A3", {-2.0, 0.0, 1.0}});
  layout.transducers[1].anchor = 2;      // T2: A3 - M9
  layout.transducers[1].attachment = 0;  // T1, T2, T3 on M9, T4 alone on M10
  Guard h(layout);
  h.fitter.FitSet(testing_util::TrueReadings(layout, truth), All(4), truth, nullptr, &h.fit);
  ASSERT_TRUE(h.fit.ok);
  const Eigen::Vector3d a = h.fit.lin.A.row(3).transpose();
  ASSERT_LT(1.0 - a.dot(h.fit.covariance * a), 1e-9);  // T4's redundancy number
  EXPECT_EQ(h.guard.UndetectedErrorSigmas(h.fit, All(4), 4, &worst),
            std::numeric_limits<double>::infinity());
  EXPECT_EQ(worst, 3);
}

// Independent root search for three cables: Newton on reading_i(pose) =
// target_i (cable_model.h's analytic Jacobian, a 3 x 3 system) from a grid of
// starts covering +-radius and +-45 deg around `around`. Returns the distinct
// exact roots (residual < 1e-10).
std::vector<Pose2> ExactRoots(const Layout& layout, const std::vector<int>& idx,
                              const Eigen::VectorXd& readings, const Pose2& around, double radius) {
  std::vector<Pose2> roots;
  for (double dx = -radius; dx <= radius + 1e-9; dx += radius / 5) {
    for (double dy = -radius; dy <= radius + 1e-9; dy += radius / 5) {
      for (double dh = -45; dh <= 45; dh += 7.5) {
        Eigen::Vector3d x(around.x + dx, around.y + dy, around.heading_rad + DegToRad(dh));
        bool converged = false;
        for (int it = 0; it < 40 && !converged; ++it) {
          Eigen::VectorXd r;
          Eigen::MatrixXd J;
          PredictReadings(layout, Pose2::FromVector(x), &r, &J);
          Eigen::Vector3d f;
          Eigen::Matrix3d Js;
          for (int k = 0; k < 3; ++k) {
            f[k] = r[idx[k]] - readings[idx[k]];
            Js.row(k) = J.row(idx[k]);
          }
          if (f.cwiseAbs().maxCoeff() < 1e-10) {
            converged = true;
            break;
          }
          Eigen::Vector3d step = Js.fullPivLu().solve(-f);
          if (!step.allFinite()) break;
          if (step.norm() > 1.0) step /= step.norm();
          x += step;
        }
        if (!converged) continue;
        const Pose2 p(x[0], x[1], WrapAngle(x[2]));
        bool duplicate = false;
        for (const Pose2& q : roots)
          duplicate |= std::abs(q.x - p.x) + std::abs(q.y - p.y) +
                           std::abs(WrapAngle(q.heading_rad - p.heading_rad)) <
                       1e-7;
        if (!duplicate) roots.push_back(p);
      }
    }
  }
  return roots;
}

// The crosscut (SCENARIO.md: (14, 0, 0) to (40, -4, 90 deg), smoothstep
// s(u) = 3u^2 - 2u^3) at fraction u of its duration.
Pose2 Crosscut(double u) {
  const double s = 3 * u * u - 2 * u * u * u;
  return Pose2(14 + 26 * s, -4 * s, DegToRad(90 * s));
}

struct BranchCase {
  bool guard_says = false;
  bool other_root_near = false;  // from the independent search
  double other_distance = std::numeric_limits<double>::infinity();
  double other_heading_deg = 0.0;
  std::string message;
};

// T1 left out of the nominal layout, exact readings at the crosscut pose.
BranchCase Branches(double u) {
  const Layout layout = NominalLayout();
  Guard g(layout);
  const Pose2 truth = Crosscut(u);
  const Eigen::VectorXd r = testing_util::TrueReadings(layout, truth);
  const std::vector<uint8_t> used = {0, 1, 1, 1};
  g.fitter.FitSet(r, used, truth, nullptr, &g.fit);
  EXPECT_TRUE(g.fit.ok);
  BranchCase c;
  c.guard_says = g.guard.CheckBranch(r, used, g.fit, g.fitter, Prediction(), &c.message).ambiguous;
  const double radius = 1.5 / 0.3048;  // branch_ambiguity_radius_m in feet
  for (const Pose2& q : ExactRoots(layout, {1, 2, 3}, r, g.fit.pose, radius)) {
    const double d = std::hypot(q.x - g.fit.pose.x, q.y - g.fit.pose.y);
    const double dh = RadToDeg(WrapAngle(q.heading_rad - g.fit.pose.heading_rad));
    if (d < 1e-6 && std::abs(dh) < 1e-6) continue;  // the fit's own root
    if (d <= radius && std::abs(dh) <= 45.0 && d < c.other_distance) {
      c.other_root_near = true;
      c.other_distance = d;
      c.other_heading_deg = dh;
    }
  }
  return c;
}

// Where the branches are well apart (>= 12 deg) or absent, the guard agrees
// with the independent search; its message gives the other root's distance.
TEST(IntegrityGuard, BranchAmbiguityAgreesWithAnIndependentRootSearch) {
  int ambiguous = 0;
  for (const double u : {0.1, 0.3, 0.5, 0.60, 0.64, 0.68, 0.70, 0.86, 0.90, 0.96, 1.0}) {
    const BranchCase c = Branches(u);
    EXPECT_EQ(c.guard_says, c.other_root_near)
        << "u " << u << " other root " << c.other_distance << " ft, " << c.other_heading_deg
        << " deg; guard: " << c.message;
    if (c.guard_says && c.other_root_near) {
      char expected[160];
      std::snprintf(expected, sizeof(expected),
                    "three cables left and another solution %.3g ft (%.3g deg) away fits: "
                    "branch ambiguous",
                    c.other_distance, std::abs(c.other_heading_deg));
      EXPECT_EQ(c.message, expected) << u;
      ++ambiguous;
    }
  }
  EXPECT_GE(ambiguous, 7);  // u 0.60 .. 1.0
}

// Where the branches meet. The heading scan (5 deg steps) used to miss the
// other branch there: two exact solutions within about one grid step fell
// into one minimum. On the 2 x 2 topology the guard now takes both branches
// from the closed form (eqs. 20-51). Nominal layout, T1 left out, exact
// readings on the crosscut: the independent Newton search finds another exact
// solution at u 0.72: 0.696 ft / 10.0 deg, u 0.74: 0.436 ft / 6.2 deg, u 0.78:
// 0.048 ft / -0.7 deg, u 0.80: 0.270 ft / -3.9 deg (all within 1.5 m and 45
// deg), and the guard must report each.
TEST(IntegrityGuard, BranchAmbiguityIsSeenWhereTheBranchesMeet) {
  for (const double u : {0.72, 0.74, 0.76, 0.78, 0.80, 0.82}) {
    const BranchCase c = Branches(u);
    ASSERT_TRUE(c.other_root_near) << u;
    EXPECT_TRUE(c.guard_says) << "u " << u << ": another exact solution " << c.other_distance
                              << " ft, " << c.other_heading_deg << " deg away, not reported";
  }
}

TEST(IntegrityGuard, BranchCheckOnlyForThreeCablesOfALargerLayout) {
  const Layout layout = NominalLayout();
  Guard g(layout);
  const Pose2 truth = Crosscut(0.9);  // ambiguous with three cables (above)
  const Eigen::VectorXd r = testing_util::TrueReadings(layout, truth);
  std::string message;
  g.fitter.FitSet(r, All(4), truth, nullptr, &g.fit);
  EXPECT_FALSE(g.guard.CheckBranch(r, All(4), g.fit, g.fitter, Prediction(), &message).ambiguous);
  // A three-transducer layout: its branches are its normal state.
  Layout three = layout;
  three.transducers.erase(three.transducers.begin());
  Guard h(three);
  const Eigen::VectorXd q = testing_util::TrueReadings(three, truth);
  h.fitter.FitSet(q, All(3), truth, nullptr, &h.fit);
  ASSERT_TRUE(h.fit.ok);
  EXPECT_FALSE(h.guard.CheckBranch(q, All(3), h.fit, h.fitter, Prediction(), &message).ambiguous);
  EXPECT_TRUE(message.empty());
}

CableFit FitAt(const Pose2& pose, double sigma_xy, double sigma_h) {
  CableFit f;
  f.ok = true;
  f.pose = pose;
  f.covariance =
      Eigen::Vector3d(sigma_xy * sigma_xy, sigma_xy * sigma_xy, sigma_h * sigma_h).asDiagonal();
  return f;
}

// Reach after dt from the last verified pose, by hand: 0.54 ft/s * 1.2 * dt +
// 5 sqrt(P_xx + P_yy), and 3.23 deg/s * 1.2 * dt + 5 sigma_h. With sigma_xy =
// 0.01 (sqrt(2) 0.01 = 0.01414) and dt = 0.2: 0.1296 + 0.0707 = 0.2003 ft;
// sigma_h = 0.001 rad: 0.7752 deg + 0.2865 deg = 1.0617 deg.
TEST(IntegrityGuard, ReachabilityFromTheMachinesSpeedLimits) {
  const double reach = 0.54 * 1.2 * 0.2 + 5 * std::sqrt(2.0) * 0.01;
  const double turn = DegToRad(3.23 * 1.2 * 0.2) + 5 * 0.001;
  EXPECT_NEAR(reach, 0.2003, 1e-4);
  EXPECT_NEAR(RadToDeg(turn), 1.0617, 1e-4);
  const Pose2 verified(30, -2, DegToRad(40));
  for (const double f : {0.999, 1.001}) {
    for (const int axis : {0, 1, 2}) {
      Guard g(NominalLayout());
      std::string message;
      ASSERT_TRUE(g.guard.Reachable(10.0, FitAt(verified, 0.01, 0.001), 4, &message));
      g.guard.NoteTrusted(10.0, FitAt(verified, 0.01, 0.001), 4);
      Pose2 p = verified;
      if (axis == 0) p.x += f * reach * std::cos(0.7);
      if (axis == 0) p.y += f * reach * std::sin(0.7);
      if (axis == 1) p.heading_rad += f * turn;
      if (axis == 2) p.heading_rad -= f * turn;
      const bool ok = g.guard.Reachable(10.2, FitAt(p, 0.01, 0.001), 3, &message);
      EXPECT_EQ(ok, f < 1) << "axis " << axis << " f " << f;
      if (!ok) {
        EXPECT_NE(message.find("more than the machine's speed limits allow"), std::string::npos);
      }
    }
  }
}

// Only a trusted pose with >= 4 cables becomes the verified one (NoteTrusted,
// after the hold decided the sample); before any, a three-cable pose is
// accepted; headings wrap; Reset forgets.
TEST(IntegrityGuard, ReachabilityKeepsTheLastVerifiedPose) {
  Guard g(NominalLayout());
  std::string message;
  const Pose2 a(30, 0, DegToRad(179.8));
  EXPECT_TRUE(g.guard.Reachable(0.0, FitAt(Pose2(100, 100, 0), 0.01, 0.001), 3, &message));
  g.guard.NoteTrusted(0.0, FitAt(Pose2(100, 100, 0), 0.01, 0.001), 3);  // three: not verified
  EXPECT_TRUE(g.guard.Reachable(0.0, FitAt(a, 0.01, 0.001), 4, &message));
  g.guard.NoteTrusted(0.0, FitAt(a, 0.01, 0.001), 4);
  // Three-cable poses do not move the reference: at 0.4 s the reach from a
  // is 0.54 * 1.2 * 0.4 + 0.0707 = 0.330 ft, so 0.30 passes and 0.35 fails
  // (from the pose at 0.2 s, 0.20 ft in 0.2 s, it would pass).
  EXPECT_TRUE(
      g.guard.Reachable(0.2, FitAt(Pose2(30.15, 0, a.heading_rad), 0.01, 0.001), 3, &message));
  EXPECT_TRUE(
      g.guard.Reachable(0.4, FitAt(Pose2(30.30, 0, a.heading_rad), 0.01, 0.001), 3, &message));
  EXPECT_FALSE(
      g.guard.Reachable(0.4, FitAt(Pose2(30.35, 0, a.heading_rad), 0.01, 0.001), 3, &message));
  // Across +-180 deg: 179.8 -> -179.6 is 0.6 deg, not 359.4.
  EXPECT_TRUE(
      g.guard.Reachable(0.2, FitAt(Pose2(30, 0, DegToRad(-179.6)), 0.01, 0.001), 3, &message));
  // Time before the verified pose counts as dt = 0.
  EXPECT_FALSE(
      g.guard.Reachable(-1.0, FitAt(Pose2(30.08, 0, a.heading_rad), 0.01, 0.001), 3, &message));
  g.guard.Reset();
  EXPECT_TRUE(g.guard.Reachable(0.4, FitAt(Pose2(90, 9, 0), 0.01, 0.001), 3, &message));
}

// A track that restarted since the verified pose leaves a three-cable pose's
// branch unknown: refused even right beside the verified pose; a new
// verified pose (>= 4 cables, trusted) restores continuity.
TEST(IntegrityGuard, ThreeCablesAfterATrackRestartAreRefused) {
  Guard g(NominalLayout());
  std::string message;
  const Pose2 a(30, 0, 0.0);
  g.guard.NoteTrusted(0.0, FitAt(a, 0.01, 0.001), 4);
  g.guard.NoteTrack(true);
  EXPECT_TRUE(g.guard.Reachable(0.2, FitAt(a, 0.01, 0.001), 3, &message));
  g.guard.NoteTrack(false);  // no prediction at this sample: the track restarted
  EXPECT_FALSE(g.guard.Reachable(0.2, FitAt(a, 0.01, 0.001), 3, &message));
  EXPECT_NE(message.find("the track restarted"), std::string::npos) << message;
  g.guard.NoteTrusted(0.4, FitAt(a, 0.01, 0.001), 4);
  EXPECT_TRUE(g.guard.Reachable(0.6, FitAt(a, 0.01, 0.001), 3, &message));
}

}  // namespace
}  // namespace internal
}  // namespace wirepose

namespace wirepose {
namespace internal {
namespace {

// The paper's branches on the 2 x 2 topology (eqs. 57-60): T1 left out of
// the nominal layout, both closed-form branches, the prediction at the truth
// with its covariance; the guard on a verified, continuous track.
struct BranchSetup {
  BranchSetup() : g(NominalLayout()) {
    truth = Crosscut(0.5);
    r = testing_util::TrueReadings(g.layout, truth);
    ClosedFormTopology topo;
    EXPECT_TRUE(FindClosedFormTopology(g.layout, &topo).ok());
    const ThreeTransducerSolution three = SolveThreeTransducer(g.layout, topo, r, 0);
    for (const ClosedFormSolution& b : three.branch) {
      const double d = std::hypot(b.pose.x - truth.x, b.pose.y - truth.y);
      if (d > 0.5) other = b.pose;  // the branch the machine is not on
    }
    prediction.have = prediction.prior = true;
    prediction.pose = truth;
    prediction.covariance = Eigen::Vector3d(1e-4, 1e-4, 1e-6).asDiagonal();
    CableFit verified;
    verified.Resize(4);
    g.fitter.FitSet(r, All(4), truth, nullptr, &verified);
    g.guard.NoteTrusted(0.0, verified, 4);
    g.guard.NoteTrack(true);
  }
  Guard g;
  Pose2 truth, other;
  Eigen::VectorXd r;
  Prediction prediction;
  const std::vector<uint8_t> used = {0, 1, 1, 1};
};

// A fit on the other branch (readings biased near a meeting point make the
// branches pass each other) is moved onto the branch the prediction's side
// of the line gives: the answer is the truth again.
TEST(IntegrityGuard, TheBranchIsThePredictedSide) {
  BranchSetup b;
  ASSERT_GT(std::hypot(b.other.x - b.truth.x, b.other.y - b.truth.y), 0.5);
  b.g.fitter.FitSet(b.r, b.used, b.other, nullptr, &b.g.fit);
  ASSERT_TRUE(b.g.fit.ok);
  std::string message;
  const IntegrityGuard::BranchResult res =
      b.g.guard.CheckBranch(b.r, b.used, b.g.fit, b.g.fitter, b.prediction, &message);
  EXPECT_FALSE(res.ambiguous) << message;
  ASSERT_NE(res.fit, &b.g.fit);
  EXPECT_NEAR(res.fit->pose.x, b.truth.x, 1e-6);
  EXPECT_NEAR(res.fit->pose.y, b.truth.y, 1e-6);
  // A fit already on the predicted branch is kept as it is.
  b.g.fitter.FitSet(b.r, b.used, b.truth, nullptr, &b.g.fit);
  const IntegrityGuard::BranchResult same =
      b.g.guard.CheckBranch(b.r, b.used, b.g.fit, b.g.fitter, b.prediction, &message);
  EXPECT_FALSE(same.ambiguous);
  EXPECT_EQ(same.fit, &b.g.fit);
}

// Within k sigma (the integrity quantile, 5.33) of the line the prediction
// cannot tell the sides: in doubt, and the track coasts (on_track).
TEST(IntegrityGuard, NearTheLineTheBranchIsInDoubt) {
  BranchSetup b;
  b.g.fitter.FitSet(b.r, b.used, b.truth, nullptr, &b.g.fit);
  b.prediction.covariance = Eigen::Vector3d(25.0, 25.0, 0.3).asDiagonal();  // 5 ft, 31 deg
  std::string message;
  const IntegrityGuard::BranchResult res =
      b.g.guard.CheckBranch(b.r, b.used, b.g.fit, b.g.fitter, b.prediction, &message);
  EXPECT_TRUE(res.ambiguous);
  EXPECT_TRUE(res.on_track);
  EXPECT_NE(message.find("the branches meet there"), std::string::npos) << message;
}

// The paper's angular-rate rule as a cross-check: the predicted side flips
// while the track's rates carry the line the other way: in doubt.
TEST(IntegrityGuard, AFlipAgainstTheTracksRatesIsInDoubt) {
  BranchSetup b;
  b.g.fitter.FitSet(b.r, b.used, b.truth, nullptr, &b.g.fit);
  std::string message;
  ASSERT_FALSE(
      b.g.guard.CheckBranch(b.r, b.used, b.g.fit, b.g.fitter, b.prediction, &message).ambiguous);
  // Now the prediction on the other branch's side, the rates unchanged
  // (zero: nothing carries the line across).
  b.prediction.pose = b.other;
  b.prediction.velocity.setZero();
  const IntegrityGuard::BranchResult res =
      b.g.guard.CheckBranch(b.r, b.used, b.g.fit, b.g.fitter, b.prediction, &message);
  EXPECT_TRUE(res.ambiguous);
  EXPECT_FALSE(res.on_track);
  EXPECT_NE(message.find("rates carry it the other way"), std::string::npos) << message;
}

// The trust region of three cables (the paper's budget, 2 sigma 0.25 ft and
// 3 deg): the fit's own covariance decides.
TEST(IntegrityGuard, ThreeCablesAreTrustedOnlyWithinThePapersBudget) {
  Guard g(NominalLayout());
  std::string message;
  CableFit f = FitAt(Pose2(30, 0, 0), 0.06, DegToRad(1.4));  // 2 sigma 0.17 ft, 2.8 deg
  EXPECT_TRUE(g.guard.ThreeCableGeometryGood(f, 3, &message));
  f = FitAt(Pose2(30, 0, 0), 0.13, DegToRad(1.0));  // 2 sqrt(lambda_max) = 0.26 ft
  EXPECT_FALSE(g.guard.ThreeCableGeometryGood(f, 3, &message));
  EXPECT_NE(message.find("geometry too weak"), std::string::npos);
  f = FitAt(Pose2(30, 0, 0), 0.05, DegToRad(1.6));  // 3.2 deg
  EXPECT_FALSE(g.guard.ThreeCableGeometryGood(f, 3, &message));
  EXPECT_TRUE(g.guard.ThreeCableGeometryGood(f, 4, &message));  // redundancy: not this rule
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
