// Exclusion stage (estimator/internal/exclusion.h): the parity-space
// signatures, leave-one-out isolation from the snapshot, the persistent-bias
// suspect, isolation with the prediction as three pseudo-measurements, and
// several cables at once.
//
// The stage runs on real snapshot fits and the real consistency tests; what
// it returns is checked against fits computed here without it (the pose and
// covariance of the remaining cables, from cable_model.h Jacobians), against
// the injected faults, and against the signature angles from explicit parity
// projector columns.
#include "estimator/internal/exclusion.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "estimator/cable_model.h"
#include "estimator/internal/cable_fit.h"
#include "estimator/internal/consistency_tests.h"
#include "estimator/internal/thresholds.h"
#include "estimator/protection_level.h"
#include "tests/estimator/estimator_test_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace internal {
namespace {

using testing_util::FiveCableLayout;
using testing_util::NominalLayout;

std::vector<uint8_t> All(int n) { return std::vector<uint8_t>(n, 1); }

// Parity-space signatures: with 4 cables and 3 unknowns there is one parity
// direction, so all signatures are parallel (|cos| = 1): a snapshot cannot
// isolate. A fifth cable makes them separable.
TEST(Exclusion, SignatureAngles) {
  const Layout four = NominalLayout();
  const Pose2 pose(25, 1, 0.3);
  auto whitened = [](const Layout& layout, const Pose2& p, Eigen::MatrixXd* A, Eigen::Matrix3d* P) {
    Eigen::VectorXd r;
    PredictReadings(layout, p, &r, A);
    for (int i = 0; i < layout.num_transducers(); ++i) A->row(i) /= layout.transducers[i].sigma;
    *P = (A->transpose() * *A).inverse();
  };
  Eigen::MatrixXd A;
  Eigen::Matrix3d P;
  whitened(four, pose, &A, &P);
  std::vector<uint8_t> used(4, 1);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(SignatureCosine(A, P, i, j), 1.0, 1e-9);
  const Layout five = FiveCableLayout();
  whitened(five, pose, &A, &P);
  used.assign(5, 1);
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(SignatureCosine(A, P, i, i), 1.0, 1e-12);
    for (int j = i + 1; j < 5; ++j) EXPECT_LT(SignatureCosine(A, P, i, j), 0.99);
  }
}

// The signature of a bias on reading i is the column M e_i of the parity
// projector M = I - A P A^T: the cosine between two columns, computed here as
// vectors, is what SignatureCosine gives from M's entries.
TEST(Exclusion, SignatureCosineIsTheAngleBetweenProjectorColumns) {
  std::mt19937 rng(12);
  int checked = 0;
  for (const Layout& layout : {FiveCableLayout(), testing_util::RandomLayout(7, &rng)}) {
    const int n = layout.num_transducers();
    for (int trial = 0; trial < 10; ++trial) {
      const Pose2 pose = testing_util::RandomPose(&rng);
      if (!testing_util::WellConditioned(layout, pose)) continue;
      Eigen::VectorXd r;
      Eigen::MatrixXd A;
      PredictReadings(layout, pose, &r, &A);
      for (int i = 0; i < n; ++i) A.row(i) /= layout.transducers[i].sigma;
      const Eigen::Matrix3d P = (A.transpose() * A).inverse();
      const Eigen::MatrixXd M = Eigen::MatrixXd::Identity(n, n) - A * P * A.transpose();
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const Eigen::VectorXd ci = M.col(i), cj = M.col(j);
          const double cos = std::abs(ci.dot(cj)) / (ci.norm() * cj.norm());
          EXPECT_NEAR(SignatureCosine(A, P, i, j), std::min(1.0, cos), 1e-9) << i << " " << j;
        }
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 8);
  // No redundancy: every signature vanishes, nothing is separable.
  const Layout nominal = NominalLayout();
  Eigen::VectorXd r;
  Eigen::MatrixXd A;
  PredictReadings(nominal, Pose2(25, 0, 0.1), &r, &A);
  A.conservativeResize(3, 3);
  for (int i = 0; i < 3; ++i) A.row(i) /= 0.0208;
  const Eigen::Matrix3d P = (A.transpose() * A).inverse();
  EXPECT_EQ(SignatureCosine(A, P, 0, 1), 1.0);
}

// One estimator's worth of stages for one sample.
struct Stage {
  Stage(const Layout& l, const PoseEstimatorOptions& o = PoseEstimatorOptions())
      : layout(l),
        options(o),
        n(l.num_transducers()),
        thresholds(options, n),
        protection(options.false_alarm_probability, options.integrity_risk, n),
        fitter(layout, options),
        tests(layout, options, thresholds, protection),
        exclusion(layout, options, thresholds, &fitter) {
    snapshot.Resize(n);
    check.Resize(n);
  }
  // Snapshot fit from `start`, the consistency tests and the exclusion.
  ExclusionResult Run(const Eigen::VectorXd& r, const Pose2& start,
                      const Prediction& prediction = Prediction(),
                      const std::vector<uint8_t>* candidates_in = nullptr) {
    candidates = candidates_in ? *candidates_in : All(n);
    int m = 0;
    for (uint8_t c : candidates) m += c;
    fitter.FitSet(r, candidates, start, nullptr, &snapshot);
    EXPECT_TRUE(snapshot.ok);
    result = tests.Test(r, candidates, m, snapshot, prediction, fitter.solver());
    message.clear();
    return exclusion.Run(r, candidates, m, snapshot, start, result, prediction, &message);
  }
  // The least-squares fit of the cables the exclusion kept, computed here.
  void FitUsed(const Eigen::VectorXd& r, const Pose2& start) {
    fitter.FitSet(r, exclusion.used(), start, nullptr, &check);
  }

  Layout layout;
  PoseEstimatorOptions options;
  int n;
  Thresholds thresholds;
  ProtectionLevel protection;
  CableFitter fitter;
  ConsistencyTests tests;
  Exclusion exclusion;
  CableFit snapshot, check;
  std::vector<uint8_t> candidates;
  ConsistencyResult result;
  std::string message;
};

TEST(Exclusion, NothingDetectedNothingDone) {
  const Layout layout = FiveCableLayout();
  Stage s(layout);
  std::mt19937 rng(4);
  const Pose2 truth(25, 1, 0.2);
  const ExclusionResult r = s.Run(testing_util::NoisyReadings(layout, truth, &rng), truth);
  ASSERT_FALSE(s.result.detected);
  EXPECT_EQ(r.status, PoseStatus::kOk);
  EXPECT_EQ(r.isolated, -1);
  EXPECT_EQ(&s.exclusion.fit(), &s.snapshot);
  EXPECT_EQ(s.exclusion.used(), All(5));
  EXPECT_TRUE(s.message.empty());
}

// Five cables: a 1 ft (48 sigma) fault on any one cable is isolated from the
// snapshot where every pair of signatures is more than 10 deg apart; the
// reported fit is the least-squares fit of the other four, within 5 sigma of
// the truth.
TEST(Exclusion, FiveCablesIsolateAGrossFaultFromTheSnapshot) {
  const Layout layout = FiveCableLayout();
  Stage s(layout);
  std::mt19937 rng(21);
  int isolated = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Pose2 truth = testing_util::RandomPose(&rng);
    if (!testing_util::WellConditioned(layout, truth)) continue;
    const int k = trial % 5;
    Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
    r[k] += 1.0;
    const ExclusionResult x = s.Run(r, truth);
    ASSERT_TRUE(s.result.snapshot_inconsistent) << trial;
    bool separable = true;
    for (int j = 0; j < 5; ++j)
      if (j != k &&
          SignatureCosine(s.snapshot.lin.A, s.snapshot.covariance, k, j) > std::cos(DegToRad(10)))
        separable = false;
    if (!separable) {
      EXPECT_EQ(x.status, PoseStatus::kAlarm) << trial;
      continue;
    }
    ASSERT_EQ(x.status, PoseStatus::kExcluded) << trial << " " << s.message;
    EXPECT_EQ(x.isolated, k);
    EXPECT_EQ(x.num_isolated_together, 0);
    EXPECT_FALSE(x.prior_used);
    std::vector<uint8_t> expected = All(5);
    expected[k] = 0;
    EXPECT_EQ(s.exclusion.used(), expected);
    const CableFit& f = s.exclusion.fit();
    EXPECT_EQ(f.m, 4);
    s.FitUsed(r, truth);
    EXPECT_NEAR(f.pose.x, s.check.pose.x, 1e-9);
    EXPECT_NEAR(f.pose.y, s.check.pose.y, 1e-9);
    EXPECT_TRUE(f.covariance.isApprox(s.check.covariance, 1e-9));
    EXPECT_FALSE(s.thresholds.Inconsistent(f.chi2, 1));
    EXPECT_LT(testing_util::SigmaErrors(f.pose, truth, f.covariance).maxCoeff(), 5.0);
    ++isolated;
  }
  EXPECT_GT(isolated, 15);
}

// Each leave-one-out fit is judged at its own redundancy (m - 4), not the
// snapshot's: T5 5.6 sigma off at (26, 1, 0.2 rad), noise-free. Without T5
// the rest fit exactly; without any other cable chi2 exceeds the 1-dof limit
// (15.14), for one of them not the 2-dof one (18.42): judged at the
// snapshot's dof that one would pass too and nothing would be isolated.
TEST(Exclusion, LeaveOneOutFitsAreJudgedAtTheirOwnDof) {
  const Layout layout = FiveCableLayout();
  Stage s(layout);
  const Pose2 truth(26, 1, 0.2);
  Eigen::VectorXd r = testing_util::TrueReadings(layout, truth);
  r[4] += 5.6 * 0.0208;
  CableFit without;
  without.Resize(5);
  int within_two_dof = 0;
  for (int j = 0; j < 5; ++j) {
    std::vector<uint8_t> u = All(5);
    u[j] = 0;
    s.fitter.FitSet(r, u, truth, nullptr, &without);
    if (j == 4) {
      ASSERT_LT(without.chi2, 1e-9);
    } else {
      ASSERT_GT(without.chi2, s.thresholds.Chi2(1)) << j;
      within_two_dof += without.chi2 <= s.thresholds.Chi2(2);
    }
  }
  ASSERT_GE(within_two_dof, 1);
  const ExclusionResult x = s.Run(r, truth);
  ASSERT_TRUE(s.result.snapshot_inconsistent);
  EXPECT_EQ(x.status, PoseStatus::kExcluded) << s.message;
  EXPECT_EQ(x.isolated, 4);
}

// Signatures closer than min_signature_angle_deg are not told apart: at 89.9
// deg (cos 0.0017) every pair here is "too close" and the fault is alarmed,
// with the chi-square in the message.
TEST(Exclusion, CloseSignaturesAreNotIsolated) {
  const Layout layout = FiveCableLayout();
  PoseEstimatorOptions o;
  o.min_signature_angle_deg = 89.9;
  Stage s(layout, o);
  std::mt19937 rng(6);
  const Pose2 truth(27, -1, DegToRad(10));
  Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
  r[2] += 1.0;
  const ExclusionResult x = s.Run(r, truth);
  double max_cos = 0.0;
  for (int j = 0; j < 5; ++j)
    if (j != 2)
      max_cos = std::max(max_cos, SignatureCosine(s.snapshot.lin.A, s.snapshot.covariance, 2, j));
  ASSERT_GT(max_cos, std::cos(DegToRad(89.9)));
  EXPECT_EQ(x.status, PoseStatus::kAlarm);
  EXPECT_EQ(x.isolated, -1);
  EXPECT_EQ(s.exclusion.used(), All(5));
  EXPECT_EQ(&s.exclusion.fit(), &s.snapshot);
  char expected[200];
  std::snprintf(expected, sizeof(expected),
                "readings inconsistent (chi2 %.4g, threshold %.4g, 2 dof)", s.snapshot.chi2,
                s.thresholds.Chi2(2));
  EXPECT_EQ(s.message.rfind(expected, 0), 0u) << s.message;
  EXPECT_NE(s.message.find("fault not isolable"), std::string::npos);
  // The same sample at the default 10 deg is isolated.
  Stage d(layout);
  EXPECT_EQ(d.Run(r, truth).isolated, 2);
}

// Four cables: one parity direction, so the snapshot alone cannot isolate
// (alarm). With the prediction as three pseudo-measurements the faulty cable
// is the only one whose removal passes; the reported fit is the other three
// WITHOUT the prior (its covariance is their inverse information).
TEST(Exclusion, FourCablesIsolateWithThePredictionOnly) {
  const Layout layout = NominalLayout();
  std::mt19937 rng(9);
  int isolated = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const Pose2 truth(20 + 2 * trial, 0.5 * (trial % 3) - 0.5, DegToRad(5 * (trial % 5) - 10));
    const int k = trial % 4;
    Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
    r[k] += 0.5;  // 24 sigma
    Stage s(layout);
    ExclusionResult x = s.Run(r, truth);
    ASSERT_TRUE(s.result.snapshot_inconsistent) << trial;
    EXPECT_EQ(x.status, PoseStatus::kAlarm) << trial;
    EXPECT_FALSE(x.prior_used);
    EXPECT_NE(s.message.find("fault not isolable"), std::string::npos);
    // The prediction: the truth with a 0.02 ft / 0.1 deg covariance.
    Prediction p;
    p.have = p.prior = true;
    p.pose = truth;
    p.covariance =
        Eigen::Vector3d(0.02 * 0.02, 0.02 * 0.02, std::pow(DegToRad(0.1), 2)).asDiagonal();
    Stage t(layout);
    x = t.Run(r, truth, p);
    ASSERT_EQ(x.status, PoseStatus::kExcluded) << trial << " " << t.message;
    EXPECT_EQ(x.isolated, k);
    EXPECT_TRUE(x.prior_used);
    std::vector<uint8_t> expected = All(4);
    expected[k] = 0;
    EXPECT_EQ(t.exclusion.used(), expected);
    const CableFit& f = t.exclusion.fit();
    EXPECT_EQ(f.m, 3);
    Eigen::VectorXd pr;
    Eigen::MatrixXd J;
    PredictReadings(layout, f.pose, &pr, &J);
    Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
    for (int i = 0; i < 4; ++i)
      if (i != k) info += J.row(i).transpose() * J.row(i) / (0.0208 * 0.0208);
    const Eigen::Matrix3d P = info.inverse();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        EXPECT_NEAR(f.covariance(a, b), P(a, b), 1e-6 * std::sqrt(P(a, a) * P(b, b)));
    EXPECT_LT(f.chi2, 1e-9);  // three cables fit exactly: no prior term in it
    ++isolated;
  }
  EXPECT_EQ(isolated, 12);
}

// A prediction that disagrees with consistent readings (0.5 ft off, 0.02 ft
// sigma) while no cable explains it: alarm, with its own message.
TEST(Exclusion, APredictionNoCableExplainsIsAnAlarm) {
  const Layout layout = FiveCableLayout();
  Stage s(layout);
  std::mt19937 rng(13);
  const Pose2 truth(26, 1, DegToRad(-5));
  const Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
  Prediction p;
  p.have = p.prior = true;
  p.pose = Pose2(truth.x + 0.5, truth.y, truth.heading_rad);
  p.covariance = Eigen::Vector3d(4e-4, 4e-4, 1e-6).asDiagonal();
  const ExclusionResult x = s.Run(r, truth, p);
  ASSERT_TRUE(s.result.prior_disagrees);
  ASSERT_FALSE(s.result.snapshot_inconsistent);
  EXPECT_EQ(x.status, PoseStatus::kAlarm);
  EXPECT_TRUE(x.prior_used);
  EXPECT_EQ(s.message, "the pose disagrees with the prediction and no single cable explains it");
}

// The persistent-bias suspect (only the EWMA fired): isolated when isolable
// and when the fit without it passes its chi-square; "not isolable" alarms
// name the cable, its mean w and the limit.
TEST(Exclusion, PersistentBiasSuspect) {
  const Layout layout = FiveCableLayout();
  const Pose2 truth(24, -1, DegToRad(8));
  std::mt19937 rng(15);
  Eigen::VectorXd r = testing_util::NoisyReadings(layout, truth, &rng);
  r[3] += 3 * 0.0208;  // a bias no snapshot test sees
  Stage s(layout);
  s.fitter.FitSet(r, All(5), truth, nullptr, &s.snapshot);
  ASSERT_FALSE(s.thresholds.Inconsistent(s.snapshot.chi2, 2));
  ConsistencyResult tests;
  tests.detected = true;
  tests.bias_suspect = 3;
  tests.bias_mean_w = 1.234;
  std::string message;
  ExclusionResult x =
      s.exclusion.Run(r, All(5), 5, s.snapshot, truth, tests, Prediction(), &message);
  EXPECT_EQ(x.status, PoseStatus::kExcluded);
  EXPECT_EQ(x.isolated, 3);
  EXPECT_EQ(s.exclusion.fit().m, 4);
  // Ambiguous: not isolated.
  tests.bias_ambiguous = true;
  x = s.exclusion.Run(r, All(5), 5, s.snapshot, truth, tests, Prediction(), &message);
  EXPECT_EQ(x.status, PoseStatus::kAlarm);
  char expected[200];
  std::snprintf(expected, sizeof(expected),
                "persistent residual bias on T4 (mean w 1.23, threshold %.3g): not isolable",
                s.thresholds.ewma);
  EXPECT_EQ(message, expected);
  // A suspect whose removal leaves an inconsistent fit (the real fault, 1 ft,
  // is on T1): refused.
  Eigen::VectorXd q = r;
  q[0] += 1.0;
  s.fitter.FitSet(q, All(5), truth, nullptr, &s.snapshot);
  tests.bias_ambiguous = false;
  tests.bias_suspect = 3;
  // (The snapshot itself is inconsistent here, so step 1 runs first: keep it
  // out of the way by telling the stage only the EWMA fired.)
  x = s.exclusion.Run(q, All(5), 5, s.snapshot, truth, tests, Prediction(), &message);
  EXPECT_EQ(x.status, PoseStatus::kAlarm);
  EXPECT_EQ(x.isolated, -1);
  EXPECT_EQ(s.exclusion.used(), All(5));
}

// UWB layout (8 anchors x 3 tags = 24 ranges, sigma 0.07 m).
// The UWB layout as these cases were found with: the shipped file's anchors
// and tags, the tags at the body frame's mean motion-capture height (0.9705 m
// over the fast run) and every range's sigma 0.07 m. (The shipped file keeps
// the tags in the body frame and the dataset README's 0.05 m: scripts/realdata
// takes both from its calibration rows.)
Layout UwbLayout() {
  Layout uwb;
  const Status st = LoadLayout(testing_util::SourcePath("data/layouts/uwb_planar_rbl.json"), &uwb);
  if (!st.ok()) throw std::runtime_error(st.ToString());
  for (Attachment& a : uwb.attachments) a.xyz_machine.z() += 0.9705;
  for (Transducer& t : uwb.transducers) t.sigma = 0.07;
  return uwb;
}

// Several at once: 2, 3 and 4 ranges 15 sigma long in one sample are all
// left out, exactly those; the fit is the least-squares fit of the rest.
TEST(Exclusion, SeveralFaultsLeftOutTogether) {
  const Layout uwb = UwbLayout();
  const int n = uwb.num_transducers();
  ASSERT_EQ(n, 24);
  std::mt19937 rng(44);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int excluded = 0, samples = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const int num_faults = 2 + trial % 3;
    const double a = 0.3 * trial;
    const Pose2 truth(std::cos(a), std::sin(a), WrapAngle(a + kPi / 2));
    Eigen::VectorXd r = testing_util::NoisyReadings(uwb, truth, &rng);
    std::vector<uint8_t> expected = All(n);
    int first = n;
    for (int f = 0; f < num_faults;) {
      const int i = pick(rng);
      if (!expected[i]) continue;
      expected[i] = 0;
      r[i] += 15 * 0.07;
      first = std::min(first, i);
      ++f;
    }
    Stage s(uwb);
    const ExclusionResult x = s.Run(r, truth);
    ++samples;
    ASSERT_TRUE(s.result.snapshot_inconsistent);
    if (x.status != PoseStatus::kExcluded) continue;
    EXPECT_EQ(s.exclusion.used(), expected) << trial;
    EXPECT_EQ(x.num_isolated_together, num_faults);
    EXPECT_EQ(x.isolated, first);
    s.FitUsed(r, truth);
    EXPECT_NEAR(s.exclusion.fit().pose.x, s.check.pose.x, 1e-9);
    EXPECT_NEAR(s.exclusion.fit().pose.y, s.check.pose.y, 1e-9);
    EXPECT_FALSE(s.thresholds.Inconsistent(s.exclusion.fit().chi2, n - num_faults - 3));
    ++excluded;
  }
  std::printf("24 ranges, 2-4 faults of 15 sigma: %d of %d samples excluded\n", excluded, samples);
  EXPECT_GE(excluded, 0.9 * samples);
}

// Several at once leaves out the largest w first, and that can be a healthy
// range: three faults (a1t2, a3t0, a6t2: +1.08, +0.765, -1.055 m) at
// (-0.3375, 0.946, 0.846 rad) make the healthy a5t2's w the largest. Without
// the four the rest is consistent, but a5t2 agrees with it on its own
// (|predictive residual| <= w): the rule refuses the set, the sample alarms.
TEST(Exclusion, SeveralAtOnceRefusesASetWithACableThatAgrees) {
  const Layout uwb = UwbLayout();
  const int n = uwb.num_transducers();
  Stage s(uwb);
  const Pose2 truth(-0.33754185274965265, 0.94597190680892251, 0.84593148455368494);
  Eigen::VectorXd r = testing_util::TrueReadings(uwb, truth);
  r[5] += 1.08;
  r[9] += 0.765;
  r[20] -= 1.055;
  s.fitter.FitSet(r, All(n), truth, nullptr, &s.snapshot);
  int largest = -1;
  double best = 0.0;
  for (int i = 0; i < n; ++i) {
    const double w = std::abs(StandardisedResidual(s.snapshot.lin, s.snapshot.covariance, i));
    if (w > best) {
      best = w;
      largest = i;
    }
  }
  ASSERT_EQ(largest, 17);
  std::vector<uint8_t> rest = All(n);
  for (int i : {5, 9, 17, 20}) rest[i] = 0;
  s.fitter.FitSet(r, rest, truth, nullptr, &s.check);
  ASSERT_FALSE(s.thresholds.Inconsistent(s.check.chi2, n - 4 - 3));
  ASSERT_LE(std::abs(PredictiveResidual(s.check.lin, s.check.covariance, 17)), s.thresholds.w);
  const ExclusionResult x = s.Run(r, truth);
  ASSERT_TRUE(s.result.snapshot_inconsistent);
  EXPECT_EQ(x.status, PoseStatus::kAlarm);
  EXPECT_EQ(x.num_isolated_together, 0);
  EXPECT_EQ(s.exclusion.used(), All(n));
}

// The limits of several-at-once: at most max_exclusions_per_sample, never
// fewer than max(5, m/2 + 1) left (24 ranges: 13, so 12 faults cannot be
// removed even with no cap), never below 6 candidates (5 cables, 2 faults).
TEST(Exclusion, SeveralAtOnceStaysWithinItsLimits) {
  const Layout uwb = UwbLayout();
  const int n = uwb.num_transducers();
  std::mt19937 rng(45);
  const Pose2 truth(0.5, -0.3, 0.7);
  Eigen::VectorXd r = testing_util::NoisyReadings(uwb, truth, &rng);
  Eigen::VectorXd four = r;
  for (int i : {1, 7, 12, 20}) four[i] += 15 * 0.07;
  {
    Stage s(uwb);
    ASSERT_EQ(s.Run(four, truth).num_isolated_together, 4);
  }
  for (int cap : {1, 3}) {
    PoseEstimatorOptions o;
    o.max_exclusions_per_sample = cap;
    Stage s(uwb, o);
    const ExclusionResult x = s.Run(four, truth);
    EXPECT_EQ(x.status, PoseStatus::kAlarm) << cap;
    EXPECT_EQ(s.exclusion.used(), All(n));
  }
  {
    PoseEstimatorOptions o;
    o.max_exclusions_per_sample = 24;
    Stage s(uwb, o);
    Eigen::VectorXd twelve = r;
    for (int i = 0; i < 24; i += 2) twelve[i] += 15 * 0.07;
    EXPECT_EQ(s.Run(twelve, truth).status, PoseStatus::kAlarm);
  }
  {
    const Layout five = FiveCableLayout();
    Stage s(five);
    std::mt19937 g(3);
    const Pose2 t(26, 0, 0.1);
    Eigen::VectorXd q = testing_util::NoisyReadings(five, t, &g);
    q[1] += 0.5;
    q[4] -= 0.5;
    const ExclusionResult x = s.Run(q, t);
    ASSERT_TRUE(s.result.snapshot_inconsistent);
    EXPECT_EQ(x.status, PoseStatus::kAlarm);
    EXPECT_EQ(x.num_isolated_together, 0);
  }
}

// Step 3, a reading only the prediction flags, at its boundary. True
// readings, the prediction at the truth, one cable k sigma long, k just over
// the innovation threshold: the snapshot is consistent (chi-square r_i k^2)
// and its pose agrees with the prediction, so only the cable's own test
// fails. The others' fit is then the truth, and the cable's w against it is
// k sqrt(r_i) (r_i its redundancy number, from the Jacobian here): it is left
// out exactly when that is beyond the single-residual threshold. 24 UWB
// ranges (r_i ~ 0.9): every cable; five cables (r_i ~ 0.4): an alarm that
// names the cable for those the others cannot confirm.
TEST(Exclusion, AReadingOnlyThePredictionFlagsIsLeftOutWhenTheOthersConfirmIt) {
  int excluded = 0, alarmed = 0, separation = 0;
  for (const Layout& layout : {UwbLayout(), FiveCableLayout()}) {
    const int n = layout.num_transducers();
    const Pose2 truth = n == 24 ? Pose2(0.4, -0.2, 0.6) : Pose2(26, 1, DegToRad(-5));
    Eigen::VectorXd exact;
    Eigen::MatrixXd J;
    PredictReadings(layout, truth, &exact, &J);
    Eigen::MatrixXd A = J;
    for (int i = 0; i < n; ++i) A.row(i) /= layout.transducers[i].sigma;
    const Eigen::Matrix3d P = (A.transpose() * A).inverse();
    Prediction p;
    p.have = p.prior = true;
    p.pose = truth;
    p.covariance = 1e-4 * P;
    for (int i = 0; i < n; ++i) {
      Stage s(layout);
      const double sigma = layout.transducers[i].sigma;
      const double sd = std::sqrt(sigma * sigma + J.row(i) * p.covariance * J.row(i).transpose());
      const double k = s.thresholds.innovation * sd / sigma + 0.2;
      Eigen::VectorXd r = exact;
      r[i] += k * sigma;
      const ExclusionResult x = s.Run(r, truth, p);
      ASSERT_FALSE(s.thresholds.Inconsistent(s.snapshot.chi2, n - 3)) << i;
      separation += s.result.separation.separation_alarm;
      ASSERT_FALSE(s.result.prior_pose_disagrees) << i;
      ASSERT_EQ(s.result.innovations->failures, 1) << i;
      const double r_i = 1.0 - A.row(i) * P * A.row(i).transpose();
      std::vector<uint8_t> rest = All(n);
      rest[i] = 0;
      if (k * std::sqrt(r_i) > s.thresholds.w) {
        ASSERT_EQ(x.status, PoseStatus::kExcluded) << i << " " << s.message;
        EXPECT_EQ(x.isolated, i);
        EXPECT_TRUE(x.prior_used);
        EXPECT_EQ(s.exclusion.used(), rest);
        EXPECT_NEAR(s.exclusion.fit().pose.x, truth.x, 1e-6);
        EXPECT_NEAR(s.exclusion.fit().pose.y, truth.y, 1e-6);
        EXPECT_NEAR(s.exclusion.fit().pose.heading_rad, truth.heading_rad, 1e-6);
        ++excluded;
      } else {
        EXPECT_EQ(x.status, PoseStatus::kAlarm) << i;
        EXPECT_EQ(s.exclusion.used(), All(n));
        EXPECT_EQ(s.message, "the reading of " + layout.transducers[i].id +
                                 " disagrees with the prediction, but the other cables do not "
                                 "confirm it");
        ++alarmed;
      }
      if (n == 24) {
        EXPECT_EQ(x.status, PoseStatus::kExcluded) << i;
      }
    }
  }
  std::printf("flagged by the prediction: %d left out, %d alarms, %d separation alarms\n", excluded,
              alarmed, separation);
  // Both outcomes on the five cables (the 24 ranges are all left out).
  EXPECT_GE(excluded, 25);
  EXPECT_GE(alarmed, 1);
}

// Step 3 leaves out several flagged readings together, within
// max_exclusions_per_sample; over the cap it alarms.
TEST(Exclusion, FlaggedReadingsAreLeftOutTogetherWithinTheCap) {
  const Layout uwb = UwbLayout();
  const int n = uwb.num_transducers();
  const Pose2 truth(-0.5, 0.3, -2.0);
  Eigen::VectorXd r = testing_util::TrueReadings(uwb, truth);
  r[3] += 5 * 0.07;
  r[16] += 5 * 0.07;
  Prediction p;
  p.have = p.prior = true;
  p.pose = truth;
  p.covariance = Eigen::Vector3d(1e-6, 1e-6, 1e-6).asDiagonal();
  std::vector<uint8_t> rest = All(n);
  rest[3] = rest[16] = 0;
  {
    Stage s(uwb);
    const ExclusionResult x = s.Run(r, truth, p);
    ASSERT_FALSE(s.thresholds.Inconsistent(s.snapshot.chi2, n - 3));
    ASSERT_EQ(s.result.innovations->failures, 2);
    ASSERT_EQ(x.status, PoseStatus::kExcluded) << s.message;
    EXPECT_EQ(x.isolated, 3);
    EXPECT_EQ(x.num_isolated_together, 2);
    EXPECT_EQ(s.exclusion.used(), rest);
  }
  PoseEstimatorOptions o;
  o.max_exclusions_per_sample = 1;
  Stage s(uwb, o);
  const ExclusionResult x = s.Run(r, truth, p);
  EXPECT_EQ(x.status, PoseStatus::kAlarm);
  EXPECT_EQ(s.exclusion.used(), All(n));
  EXPECT_FALSE(s.message.empty());
}

// A slow fault the track followed. 24 ranges: cable A 4.9 sigma long, the
// prediction pulled along A's pose signature by the snapshot's whole shift
// from it (truth + 4.9 P a_A), so A's innovation (4.9 r_A) passes; a healthy
// B 4.8 sigma off (noise) fails its own. Every other condition of step 3
// holds (asserted: the pose tests pass, the rest without B is consistent,
// agrees with the prediction, and B disagrees with it beyond w), but A's |w|
// in the snapshot is larger than B's: the fault may be A's, which pulled the
// track, so B is not left out (an alarm naming A, or A left out by step 1).
// Searched over B and its error; the cases are counted.
TEST(Exclusion, AFlaggedCableWhoseResidualIsNotTheLargestIsKept) {
  const Layout uwb = UwbLayout();
  const int n = uwb.num_transducers();
  const Pose2 truth(0.3, -0.4, 0.5);
  const int a = 2;  // a0t2
  Eigen::VectorXd exact;
  Eigen::MatrixXd J;
  PredictReadings(uwb, truth, &exact, &J);
  const Eigen::MatrixXd A = J / 0.07;
  const Eigen::Matrix3d P = (A.transpose() * A).inverse();
  const Eigen::Vector3d shift = P * A.row(a).transpose() * 4.9;
  Prediction p;
  p.have = p.prior = true;
  p.pose = Pose2(truth.x + shift[0], truth.y + shift[1], truth.heading_rad + shift[2]);
  p.covariance = 1e-4 * P;
  int cases = 0, a_out = 0;
  for (int b = 0; b < n; ++b) {
    for (double e : {-5.0, -4.8, 4.8, 5.0}) {
      if (b == a) continue;
      Eigen::VectorXd r = exact;
      r[a] += 4.9 * 0.07;
      r[b] += e * 0.07;
      Stage s(uwb);
      const ExclusionResult x = s.Run(r, truth, p);
      if (s.result.prior_pose_disagrees || s.result.innovations->failures != 1 ||
          !s.result.innovations->failed[b])
        continue;
      const double w_a = StandardisedResidual(s.snapshot.lin, s.snapshot.covariance, a);
      const double w_b = StandardisedResidual(s.snapshot.lin, s.snapshot.covariance, b);
      if (!(std::abs(w_a) > std::abs(w_b))) continue;
      // Every other condition of step 3 holds.
      std::vector<uint8_t> rest = All(n);
      rest[b] = 0;
      s.fitter.FitSet(r, rest, truth, nullptr, &s.check);
      ASSERT_FALSE(s.thresholds.Inconsistent(s.check.chi2, n - 4));
      if (!(std::abs(PredictiveResidual(s.check.lin, s.check.covariance, b)) > s.thresholds.w))
        continue;
      const Eigen::Vector3d nu = PoseInnovation(s.check.pose, p.pose);
      ASSERT_LE(Nis(nu, s.check.covariance + p.covariance), s.thresholds.Chi2(3));
      ++cases;
      // B stays in; A may go (the snapshot's own step 1 can name it).
      EXPECT_TRUE(s.exclusion.used()[b]) << b << " " << e;
      if (x.status == PoseStatus::kExcluded) {
        EXPECT_FALSE(s.exclusion.used()[a]);
        ++a_out;
      } else {
        EXPECT_EQ(x.status, PoseStatus::kAlarm);
        EXPECT_EQ(s.message, "the reading of " + uwb.transducers[b].id +
                                 " disagrees with the prediction, but the snapshot's largest "
                                 "residual is a0t2's (a fault there may have pulled the track)");
      }
    }
  }
  std::printf("a track pulled by a0t2, a healthy range flagged: %d cases, a0t2 left out in %d\n",
              cases, a_out);
  EXPECT_GE(cases, 3);
}

// Step 3 needs enough left: five cables, two flagged, three would remain:
// an alarm, nothing left out. (Its other condition on the rest, consistency,
// follows from the gates when a cable is flagged and confirmed: the pose
// tests bound the snapshot's chi-square by chi2(dof + 3), and each cable left
// out takes w^2 > 15 of it.)
TEST(Exclusion, Step3NeedsEnoughLeft) {
  {
    const Layout five = FiveCableLayout();
    const Pose2 truth(26, 1, DegToRad(-5));
    Eigen::VectorXd r = testing_util::TrueReadings(five, truth);
    Stage s(five);
    Prediction p;
    p.have = p.prior = true;
    p.pose = truth;
    p.covariance = Eigen::Vector3d(1e-8, 1e-8, 1e-10).asDiagonal();
    r[0] += 0.2;  // 9.6 sigma each: flagged, the pose tests pass or not,
    r[2] -= 0.2;  // but three cables would be left
    const ExclusionResult x = s.Run(r, truth, p);
    ASSERT_GE(s.result.innovations->failures, 2);
    EXPECT_EQ(x.status, PoseStatus::kAlarm);
    EXPECT_EQ(s.exclusion.used(), All(5));
  }
}

}  // namespace
}  // namespace internal
}  // namespace wirepose
