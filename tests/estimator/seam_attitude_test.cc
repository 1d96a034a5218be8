// The estimator on a seam that is not flat (issue 12): inclinometer inputs,
// the attitude's considered covariance, and the planar estimator's bias.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>

#include "estimator/cable_model.h"
#include "estimator/pose_estimator.h"
#include "simulator/seam.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Layout WithInclinometer(double sigma_deg = 0.1) {
  Layout layout = testing_util::NominalLayout();
  layout.inclinometer = Inclinometer{sigma_deg, 0.0, 0.0};
  return layout;
}

Eigen::VectorXd Readings3(const Layout& layout, const Pose3& pose) {
  Eigen::VectorXd r;
  PredictReadings3(layout, pose, &r);
  return r;
}

// Height of the plane through the anchors' foot (the local origin, z = 0)
// whose normal is the body's z axis at this attitude (SCENARIO.md: the
// anchors stand on the floor there).
double PlaneZ(double x, double y, double roll_rad, double pitch_rad, double heading_rad) {
  const Eigen::Vector3d n = Pose3(0, 0, 0, roll_rad, pitch_rad, heading_rad).Rotation().col(2);
  return -(n[0] * x + n[1] * y) / n[2];
}

AttitudeReading Attitude(double roll_deg, double pitch_deg) {
  AttitudeReading a;
  a.roll_deg = roll_deg;
  a.pitch_deg = pitch_deg;
  return a;
}

// A level machine with an inclinometer that reads 0: the same pose, bit for
// bit, as the planar estimator (the tilted attachments are b itself), and a
// covariance grown by the attitude's share only.
TEST(SeamAttitude, LevelInclinometerGivesThePlanarPose) {
  const Layout planar = testing_util::NominalLayout();
  const Layout tilted = WithInclinometer();
  PoseEstimator a(planar), b(tilted);
  for (int k = 0; k < 30; ++k) {
    const Pose2 truth(12 + 0.1 * k, 0.2, DegToRad(0.5 * k));
    Eigen::VectorXd r;
    PredictReadings(planar, truth, &r);
    r[1] += 0.01 * std::sin(k);  // something for the fit to do
    const PoseReport ra = a.Update(0.2 * k, r);
    const PoseReport& rb = b.Update(0.2 * k, r, Attitude(0, 0));
    ASSERT_EQ(ra.status, rb.status);
    EXPECT_EQ(ra.pose.x, rb.pose.x);
    EXPECT_EQ(ra.pose.y, rb.pose.y);
    EXPECT_EQ(ra.pose.heading_rad, rb.pose.heading_rad);
    EXPECT_EQ(ra.attitude_source, AttitudeSource::kPlanar);
    EXPECT_EQ(rb.attitude_source, AttitudeSource::kInclinometer);
    EXPECT_NEAR((rb.covariance - ra.covariance - rb.attitude_covariance).norm(), 0.0,
                1e-15 * ra.covariance.norm() + 1e-18);
    EXPECT_GT(rb.hpl, ra.hpl);
  }
}

// A constant 5 deg roll (then pitch) on a plane floor: the planar estimator's
// pose moves by several of its sigmas while it reports ok (issue 12's
// measurement); with the inclinometer's exact angles the pose is the truth
// and the floor model's z the machine's.
TEST(SeamAttitude, InclinometerRemovesTheTiltBias) {
  const Layout planar = testing_util::NominalLayout();
  const Layout tilted = WithInclinometer();
  for (int axis = 0; axis < 2; ++axis) {
    const double roll = axis == 0 ? DegToRad(5) : 0.0, pitch = axis == 1 ? DegToRad(5) : 0.0;
    PoseEstimator a(planar), b(tilted);
    double worst_planar = 0, worst_sigmas = 0, worst_tilted = 0;
    for (int k = 0; k < 40; ++k) {
      // The machine on a plane floor through the anchors' foot (the local
      // origin, z = 0: SCENARIO.md), tilted by its attitude:
      // z = -(n_x x + n_y y) / n_z, n = R e_z (independent of seam_attitude.cc:
      // the plane through the origin whose normal is the body's z axis).
      Pose3 truth(15 + 0.1 * k, -0.5 + 0.02 * k, 0.0, roll, pitch, DegToRad(4.0));
      truth.z = PlaneZ(truth.x, truth.y, roll, pitch, truth.heading_rad);
      const Eigen::VectorXd r = Readings3(planar, truth);
      const PoseReport& ra = a.Update(0.2 * k, r);
      const double e = std::hypot(ra.pose.x - truth.x, ra.pose.y - truth.y);
      worst_planar = std::max(worst_planar, e);
      worst_sigmas =
          std::max(worst_sigmas, e / std::sqrt(ra.covariance.topLeftCorner<2, 2>().trace()));
      EXPECT_EQ(ra.status, PoseStatus::kOk);  // the bias passes every test
      const PoseReport& rb = b.Update(0.2 * k, r, Attitude(RadToDeg(roll), RadToDeg(pitch)));
      ASSERT_EQ(rb.status, PoseStatus::kOk) << rb.message;
      // The first pose carries the plane back to the anchors' foot, the
      // later ones from the pose before.
      worst_tilted = std::max(worst_tilted, std::hypot(rb.pose.x - truth.x, rb.pose.y - truth.y));
      EXPECT_NEAR(rb.full_pose.z, truth.z, 0.01) << "k " << k;
      EXPECT_NEAR(rb.full_pose.roll_rad, roll, 1e-15);
      EXPECT_NEAR(rb.full_pose.pitch_rad, pitch, 1e-15);
    }
    EXPECT_GT(worst_planar, 0.1) << "axis " << axis;  // ft: more than the paper's budget allows
    EXPECT_GT(worst_sigmas, 3.0) << "axis " << axis;
    EXPECT_LT(worst_tilted, 0.005) << "axis " << axis;  // ft: 20 times better
  }
}

// The floor model's prior for a machine at (x, y, heading) before any
// reference (seam_attitude.h): the rolls' 0.15 m and half a 5 deg gradient's
// rise from the anchors to the footprint's centre (the shipped layout's: 17 ft
// ahead of the origin).
double FloorPriorSigmaFt(double x, double y, double heading_rad) {
  const double d = std::hypot(x + 17.0 * std::cos(heading_rad), y + 17.0 * std::sin(heading_rad));
  return std::hypot(0.15 / 0.3048, 0.5 * std::tan(DegToRad(5)) * d);
}

// The considered covariance against a Monte Carlo of the errors it models:
// exact cables, the inclinometer off by N(0, sigma) per axis, the floor off
// the plane through the anchors' foot by the prior the estimator states at
// the machine; the floor model carries the plane of the attitude it reads,
// so z's error is correlated with the attitude's (N's cross terms). The
// scatter of the fitted poses matches P_att.
TEST(SeamAttitude, ConsideredCovarianceMatchesMonteCarlo) {
  const Layout tilted = WithInclinometer(0.5);  // large enough to dominate the fit
  PoseEstimatorOptions options;
  options.check_rate = false;
  std::mt19937 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  const Pose3 truth0(25, 1.0, 0.0, DegToRad(2), DegToRad(-3), DegToRad(20));
  const double floor_sigma = FloorPriorSigmaFt(truth0.x, truth0.y, truth0.heading_rad);
  const int kDraws = 3000;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d predicted = Eigen::Matrix3d::Zero();
  for (int k = 0; k < kDraws; ++k) {
    Pose3 truth = truth0;
    truth.z = PlaneZ(truth.x, truth.y, truth.roll_rad, truth.pitch_rad, truth.heading_rad) +
              floor_sigma * g(rng);
    const Eigen::VectorXd r = Readings3(tilted, truth);
    const double roll_deg = RadToDeg(truth.roll_rad) + 0.5 * g(rng);
    const double pitch_deg = RadToDeg(truth.pitch_rad) + 0.5 * g(rng);
    PoseEstimator estimator(tilted, options);  // a snapshot each time
    const PoseReport& rep = estimator.Update(0.0, r, Attitude(roll_deg, pitch_deg));
    ASSERT_EQ(rep.status, PoseStatus::kOk) << rep.message;
    const Eigen::Vector3d e(rep.pose.x - truth.x, rep.pose.y - truth.y,
                            WrapAngle(rep.pose.heading_rad - truth.heading_rad));
    scatter += e * e.transpose() / kDraws;
    predicted += rep.attitude_covariance / kDraws;
  }
  // Each variance within 3 Monte Carlo standard errors (sqrt(2 / N) relative)
  // plus the linearisation's few percent.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(scatter(i, i) / predicted(i, i), 1.0, 3 * std::sqrt(2.0 / kDraws) + 0.05)
        << "axis " << i << " scatter " << scatter(i, i) << " predicted " << predicted(i, i);
  }
}

// The cables run nearly level, so the readings are not linear in z over the
// floor model's sigma: with the attitude exact and only z unknown (1.2 ft at
// 25 ft from the anchors), the fitted x scatters as the first-order term
// G N G^T alone would not say (it misses the curvature d2 L / dz2 =
// (1 - u_z^2) / L: it predicts under a fifth of the scatter here); with the second-order term
// (3/4) var_z^2 G2 G2^T (seam_attitude.h) the prediction covers it (its
// second moment about zero, the mean included, as the scatter is).
TEST(SeamAttitude, SecondOrderFloorHeightTermMatchesMonteCarlo) {
  const Layout tilted = WithInclinometer(1e-4);
  PoseEstimatorOptions options;
  options.check_rate = false;
  std::mt19937 rng(23);
  std::normal_distribution<double> g(0.0, 1.0);
  const Pose3 truth0(25, 0.5, 0.0, 0.0, 0.0, DegToRad(5));
  const double floor_sigma = FloorPriorSigmaFt(truth0.x, truth0.y, truth0.heading_rad);
  const int kDraws = 3000;
  double scatter = 0, predicted = 0;
  for (int k = 0; k < kDraws; ++k) {
    Pose3 truth = truth0;
    truth.z = floor_sigma * g(rng);
    PoseEstimator estimator(tilted, options);
    const PoseReport& rep = estimator.Update(0.0, Readings3(tilted, truth), Attitude(0, 0));
    ASSERT_EQ(rep.status, PoseStatus::kOk) << rep.message;
    scatter += std::pow(rep.pose.x - truth.x, 2) / kDraws;
    predicted += rep.attitude_covariance(0, 0) / kDraws;
  }
  // x's scatter is a fourth moment of z: its Monte Carlo standard error is
  // larger than a Gaussian's (sqrt(96 / 2 / N) relative for dz^2 / 2 terms).
  EXPECT_NEAR(scatter / predicted, 1.0, 3 * std::sqrt(48.0 / kDraws) / 2 + 0.05)
      << "scatter " << scatter << " predicted " << predicted;
}

TEST(SeamAttitude, FullCovarianceIsAConsistentJointCovariance) {
  const Layout tilted = WithInclinometer();
  PoseEstimator estimator(tilted);
  const Pose3 truth(20, 0, 0, DegToRad(3), DegToRad(2), DegToRad(10));
  const PoseReport& r = estimator.Update(0.0, Readings3(tilted, truth), Attitude(3, 2));
  ASSERT_EQ(r.status, PoseStatus::kOk);
  const Eigen::Matrix<double, 6, 6>& F = r.full_covariance;
  EXPECT_NEAR((F - F.transpose()).norm(), 0.0, 1e-18);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(F);
  EXPECT_GT(es.eigenvalues().minCoeff(), -1e-15);
  EXPECT_NEAR(F(kPoseRoll, kPoseRoll), std::pow(DegToRad(0.1), 2), 1e-15);
  // The floor model's prior before a reference (seam_attitude.h): the rolls'
  // 0.15 m and half a 5 deg slope's rise from the anchors to the footprint's centre,
  // and the inclinometer's 0.1 deg carried through the plane back to them
  // (numeric derivatives of PlaneZ); the cables add what they see of z.
  const double h = 1e-6, var_att = std::pow(DegToRad(0.1), 2);
  const double dz_droll = (PlaneZ(20, 0, DegToRad(3) + h, DegToRad(2), DegToRad(10)) -
                           PlaneZ(20, 0, DegToRad(3) - h, DegToRad(2), DegToRad(10))) /
                          (2 * h);
  const double dz_dpitch = (PlaneZ(20, 0, DegToRad(3), DegToRad(2) + h, DegToRad(10)) -
                            PlaneZ(20, 0, DegToRad(3), DegToRad(2) - h, DegToRad(10))) /
                           (2 * h);
  const double prior = std::pow(FloorPriorSigmaFt(20, 0, DegToRad(10)), 2) +
                       (dz_droll * dz_droll + dz_dpitch * dz_dpitch) * var_att;
  EXPECT_NEAR(F(kPoseZ, kPoseRoll), dz_droll * var_att,
              1e-6 * std::abs(dz_droll) * var_att + 1e-15);
  EXPECT_NEAR(F(kPoseZ, kPosePitch), dz_dpitch * var_att,
              1e-6 * std::abs(dz_dpitch) * var_att + 1e-15);
  EXPECT_LE(F(kPoseZ, kPoseZ), prior * (1 + 1e-12));
  // The nominal layout's equal heights see little of z: the prior stays
  // (it was the anchors' foot's 0.15 m alone before the floor was located).
  EXPECT_GT(F(kPoseZ, kPoseZ), 0.9 * prior);
  EXPECT_EQ(F(kPoseX, kPoseX), r.covariance(0, 0));
  EXPECT_EQ(F(kPoseHeading, kPoseY), r.covariance(2, 1));
}

// Static reading errors (IC 9254's budget: white_error_fraction 0) do not
// average over samples, so what the cables say of z must not be fed back into
// the floor model each sample: the five-cable layout (T5 sees z through a
// 30 in height difference) on a flat floor with constant errors of one sigma
// (+ on T1 and T3, - on T2, T4 and T5) while the machine advances and turns.
// With the floor model as the reference the height stays within 3 of its
// sigmas (1.6; the worst of all 64 sign patterns of constant or
// length-proportional one-sigma errors: 2.0); fed back as if the errors were
// white (white_error_fraction 1, where samples do average) the same readings
// walk it off by more than 3 sigma (the seam report's five_in rows under the
// paper's errors had z 28-34 in off under a 4.4 in sigma); some of those
// samples are alarms (not counted), the trusted ones still walk.
TEST(SeamAttitude, StaticErrorsDoNotWalkTheHeight) {
  Layout layout = testing_util::ShippedLayout("ic9254_five_in.json");
  layout.inclinometer = Inclinometer{0.1, 0.0, 0.0};
  double worst[2] = {0, 0};
  for (int white = 0; white < 2; ++white) {
    PoseEstimatorOptions options;
    options.white_error_fraction = white;
    PoseEstimator estimator(layout, options);
    ASSERT_TRUE(estimator.status().ok()) << estimator.status().message();
    for (int k = 0; k < 200; ++k) {
      // inches: 14 ft out to 47 ft, 2 in per sample, turning to 80 deg.
      const double heading = DegToRad(std::min(90.0, 0.4 * k));
      const Pose3 truth(168 + 2.0 * k, 0.05 * k, 0.0, 0.0, 0.0, heading);
      Eigen::VectorXd r = Readings3(layout, truth);
      const double sign[5] = {1, -1, 1, -1, -1};
      for (int i = 0; i < 5; ++i) r[i] += sign[i] * layout.transducers[i].sigma;
      const PoseReport& rep = estimator.Update(0.2 * k, r, Attitude(0, 0));
      if (white == 0) ASSERT_EQ(rep.status, PoseStatus::kOk) << "k " << k << ": " << rep.message;
      if (!(rep.status == PoseStatus::kOk || rep.status == PoseStatus::kExcluded)) continue;
      const double sigma_z = std::sqrt(rep.full_covariance(kPoseZ, kPoseZ));
      worst[white] = std::max(worst[white], std::abs(rep.full_pose.z - truth.z) / sigma_z);
    }
  }
  EXPECT_LT(worst[0], 3.0);
  EXPECT_GT(worst[1], 3.0);  // the mechanism this guards against
}

// With white reading errors (white_error_fraction 1) and the attitude
// measured, samples average, so the cables' view of the height does too: at
// a standing machine the height's sigma falls well below one sample's, and
// it stays honest (the final errors over their sigmas, across 40 runs, have
// an RMS near 1). Without that averaging the height's gain stays near one
// half, and a cable's slow drift walks it
// (FaultCampaign.InclinometerHeightDoesNotFollowADrift).
TEST(SeamAttitude, WhiteErrorsAverageTheHeight) {
  Layout layout = testing_util::ShippedLayout("ic9254_five_in.json");
  layout.inclinometer = Inclinometer{0.1, 0.0, 0.0};
  PoseEstimatorOptions options;
  options.white_error_fraction = 1.0;
  const Pose3 truth(300, 10, 0.0, 0.0, 0.0, DegToRad(20));
  std::mt19937 rng(12);
  std::normal_distribution<double> n01(0, 1);
  double sum_sq = 0.0, first_sigma = 0.0, last_sigma = 0.0;
  const int runs = 40;
  for (int run = 0; run < runs; ++run) {
    PoseEstimator estimator(layout, options);
    ASSERT_TRUE(estimator.status().ok()) << estimator.status().message();
    for (int k = 0; k < 100; ++k) {
      Eigen::VectorXd r = Readings3(layout, truth);
      for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * n01(rng);
      const PoseReport& rep = estimator.Update(0.2 * k, r, Attitude(0, 0));
      const double sigma_z = std::sqrt(rep.full_covariance(kPoseZ, kPoseZ));
      if (k == 0) first_sigma = sigma_z;
      if (k == 99) {
        last_sigma = sigma_z;
        const double e = (rep.full_pose.z - truth.z) / sigma_z;
        sum_sq += e * e;
      }
    }
  }
  EXPECT_LT(last_sigma, 0.5 * first_sigma);
  const double rms = std::sqrt(sum_sq / runs);
  EXPECT_GT(rms, 0.6);
  EXPECT_LT(rms, 1.5);
}

// On a constant 5 deg gradient the floor model is exact (the plane the
// machine stands on is the floor's), so with exact readings and an exact
// inclinometer the height stays the truth through a 90 deg turn. Each
// sample's floor height is taken at the track's prediction, which leads the
// fit in a turn; the next reference is the trusted pose at its own height on
// the plane. Placing the prediction's height at the fit instead accumulated
// the difference: 0.042 ft by the end of this turn, growing with its length.
TEST(SeamAttitude, GradientHeightStaysExactThroughATurn) {
  const Layout layout = WithInclinometer();
  const double slope = DegToRad(5.0);  // falling along +x: z = -tan(slope) x
  const Eigen::Vector3d n = Eigen::Vector3d(std::sin(slope), 0.0, std::cos(slope));
  for (int white = 0; white < 2; ++white) {
    PoseEstimatorOptions options;
    options.white_error_fraction = white;
    PoseEstimator estimator(layout, options);
    ASSERT_TRUE(estimator.status().ok()) << estimator.status().message();
    double worst = 0.0;
    const int samples = 400;  // 80 s at 5 Hz: within 0.54 ft/s and 3.23 deg/s
    for (int k = 0; k < samples; ++k) {
      const double u = static_cast<double>(k) / (samples - 1);
      const double s = u * u * (3.0 - 2.0 * u);  // SCENARIO.md's smoothstep
      const double x = 14.0 + 26.0 * s, y = -4.0 * s, heading = DegToRad(90.0 * s);
      // The body's z axis is the plane's normal: in the heading frame
      // n = (cos r sin p, -sin r, cos r cos p).
      const double nu = std::cos(heading) * n[0] + std::sin(heading) * n[1];
      const double nv = -std::sin(heading) * n[0] + std::cos(heading) * n[1];
      const double roll = std::asin(-nv), pitch = std::atan2(nu, n[2]);
      const Pose3 truth(x, y, -std::tan(slope) * x, roll, pitch, heading);
      const PoseReport& rep = estimator.Update(0.2 * k, Readings3(layout, truth),
                                               Attitude(RadToDeg(roll), RadToDeg(pitch)));
      ASSERT_EQ(rep.status, PoseStatus::kOk) << "k " << k << ": " << rep.message;
      worst = std::max(worst, std::abs(rep.full_pose.z - truth.z));
    }
    EXPECT_LT(worst, 0.01) << "white " << white;
  }
}

// The first height: the footprint's plane carried back to the anchors' foot.
// On IC 9254's 50 ft rolls (5 deg) the plane follows the floor's height at
// the footprint's centre, 17 ft ahead of the origin, so the slope's error
// acts over the distance from there: with the footprint's centre, the height
// errors of a machine 10 ft out, over 32 phases of the roll, have an RMS of
// about one sigma; with the origin's 10 ft (the layout without a footprint)
// nearly two (bench/floor_carry.py: 1.3 ft RMS against 0.66).
TEST(SeamAttitude, FirstHeightPriorCoversTheRolls) {
  double rms[2] = {0, 0};
  for (int with_footprint = 0; with_footprint < 2; ++with_footprint) {
    Layout layout = WithInclinometer(0.1);  // the shipped layout: SCENARIO.md's body
    ASSERT_TRUE(layout.footprint.has_value());
    if (!with_footprint) layout.footprint.reset();
    double sum = 0.0;
    const int phases = 32;
    for (int k = 0; k < phases; ++k) {
      SeamOptions o;
      o.kind = SeamKind::kRolls;
      o.roll_slope_deg = 5.0;
      o.wavelengths = {50.0};
      o.phases_deg = {360.0 * k / phases};
      SeamFloor floor;
      ASSERT_TRUE(SeamFloor::Create(o, LengthUnit::kFeet, &floor).ok());
      const Pose3 truth = floor.PoseOn(Pose2(10.0, 0.0, 0.0));
      PoseEstimator estimator(layout);
      const PoseReport& rep =
          estimator.Update(0.0, Readings3(layout, truth),
                           Attitude(RadToDeg(truth.roll_rad), RadToDeg(truth.pitch_rad)));
      ASSERT_EQ(rep.status, PoseStatus::kOk) << rep.message;
      const double e = (rep.full_pose.z - truth.z) / std::sqrt(rep.full_covariance(kPoseZ, kPoseZ));
      sum += e * e;
    }
    rms[with_footprint] = std::sqrt(sum / phases);
  }
  EXPECT_GT(rms[0], 1.6);
  EXPECT_GT(rms[1], 0.7);
  EXPECT_LT(rms[1], 1.3);
}

// A surveyed start height: the floor model starts from it and carries the
// footprint centre's height, the height the footprint's plane follows on a
// roll. The 40 ft advance on IC 9254's 50 ft rolls (5 deg) along the entry,
// exact readings and attitude, over 8 phases (with a survey, also as white
// errors): bench/floor_carry.py computes the
// centre's carry from an exact start to within 0.31 ft of the truth on any
// phase, the origin's to 1.8 ft; the anchors' foot start (no survey) is
// further still. The reported sigma (the survey's and the centre's drift, at
// most half of 2 A d: docs/ESTIMATOR.md, "Seam") covers every error within
// 3 sigma and is not a blanket: the normalised errors' RMS is 0.5-1.3 with
// the survey. The first height is the survey's, and PoseEstimator::Reset
// forgets it.
TEST(SeamAttitude, SurveyedStartFollowsTheRolls) {
  const Layout layout = WithInclinometer(0.1);
  double worst[2] = {0, 0};
  double sum_normalised = 0.0;
  long count = 0;
  for (int surveyed = 0; surveyed < 2; ++surveyed) {
    // Phases 0-7 with the default static errors; with a survey, again as
    // white errors (white_error_fraction 1: the cables' view, which the
    // nominal layout's equal heights do not give, could enter the reference).
    for (int k = 0; k < (surveyed ? 16 : 8); ++k) {
      SeamOptions o;
      o.kind = SeamKind::kRolls;
      o.roll_slope_deg = 5.0;
      o.wavelengths = {50.0};
      o.phases_deg = {45.0 * (k % 8)};
      SeamFloor floor;
      ASSERT_TRUE(SeamFloor::Create(o, LengthUnit::kFeet, &floor).ok());
      const Pose3 start = floor.PoseOn(Pose2(10.0, 0.0, 0.0));
      PoseEstimatorOptions options;
      options.white_error_fraction = k < 8 ? 0.0 : 1.0;
      if (surveyed) {
        options.surveyed_start_height_m = start.z * 0.3048;
        options.surveyed_start_height_sigma_m = 0.03;
      }
      PoseEstimator estimator(layout, options);
      ASSERT_TRUE(estimator.status().ok()) << estimator.status().message();
      const int samples = 556;  // SCENARIO.md: 1.5 x 40 ft / 0.54 ft/s at 5 Hz
      for (int i = 0; i < samples; ++i) {
        const double u = static_cast<double>(i) / (samples - 1);
        const double x = 10.0 + 40.0 * u * u * (3.0 - 2.0 * u);
        const Pose3 truth = floor.PoseOn(Pose2(x, 0.0, 0.0));
        const PoseReport& rep =
            estimator.Update(0.2 * i, Readings3(layout, truth),
                             Attitude(RadToDeg(truth.roll_rad), RadToDeg(truth.pitch_rad)));
        ASSERT_EQ(rep.status, PoseStatus::kOk) << "phase " << k << ", sample " << i;
        const double e = rep.full_pose.z - truth.z;
        if (surveyed && i == 0) EXPECT_NEAR(e, 0.0, 1e-9);
        // Within its reported 3 sigma all the way.
        const double sigma = std::sqrt(rep.full_covariance(kPoseZ, kPoseZ));
        EXPECT_LT(std::abs(e), 3.0 * sigma)
            << "phase " << k << ", sample " << i << ", surveyed " << surveyed;
        if (surveyed) {
          sum_normalised += (e / sigma) * (e / sigma);
          ++count;
        }
        worst[surveyed] = std::max(worst[surveyed], std::abs(e));
      }
      if (surveyed) {
        // Reset: the anchors' foot again (its sigma is the floor's, 0.49 ft and more).
        estimator.Reset();
        const PoseReport& rep =
            estimator.Update(0.0, Readings3(layout, start),
                             Attitude(RadToDeg(start.roll_rad), RadToDeg(start.pitch_rad)));
        ASSERT_EQ(rep.status, PoseStatus::kOk);
        EXPECT_GT(std::sqrt(rep.full_covariance(kPoseZ, kPoseZ)), 0.49);
      }
    }
  }
  EXPECT_LT(worst[1], 0.35);
  EXPECT_GT(worst[0], 0.6);
  const double rms = std::sqrt(sum_normalised / count);
  EXPECT_GT(rms, 0.5);
  EXPECT_LT(rms, 1.3);
  std::cout << "surveyed: worst " << worst[1] << " ft, normalised RMS " << rms
            << "; anchors' foot: worst " << worst[0] << " ft\n";
}

// The survey is used only near where it was taken: a start 1.1 m from the
// surveyed position, with a 0.3 m radius, is refused with a note (a daemon
// restarted after the machine moved), and the floor model starts from the
// anchors' foot instead; within the radius the first height is the survey's.
TEST(SeamAttitude, SurveyedStartOnlyWhereItWasSurveyed) {
  const Layout layout = WithInclinometer(0.1);
  const Pose3 truth(20.0, 0.0, 0.0, 0.0, 0.0, 0.0);  // level, on the anchors' floor
  for (double surveyed_x_m : {20.0 * 0.3048, 5.0}) {
    PoseEstimatorOptions options;
    options.surveyed_start_height_m = 0.3;  // 0.98 ft: not this floor's, to tell them apart
    options.surveyed_start_height_sigma_m = 0.03;
    options.surveyed_start_position_m = Eigen::Vector2d(surveyed_x_m, 0.0);
    options.surveyed_start_radius_m = 0.3;
    PoseEstimator estimator(layout, options);
    ASSERT_TRUE(estimator.status().ok()) << estimator.status().message();
    const PoseReport& rep = estimator.Update(0.0, Readings3(layout, truth), Attitude(0.0, 0.0));
    const bool near = surveyed_x_m > 6.0;
    EXPECT_EQ(rep.message.find("surveyed start height not used") != std::string::npos, !near)
        << rep.message;
    if (near) {
      EXPECT_NEAR(rep.full_pose.z, 0.3 / 0.3048, 1e-9);
      EXPECT_NEAR(std::sqrt(rep.full_covariance(kPoseZ, kPoseZ)), 0.03 / 0.3048, 1e-6);
    } else {
      EXPECT_NEAR(rep.full_pose.z, 0.0, 1e-9);
      EXPECT_GT(std::sqrt(rep.full_covariance(kPoseZ, kPoseZ)), 0.49);
    }
  }
  // A survey needs the footprint, whose centre it carries.
  Layout bare = layout;
  bare.footprint.reset();
  PoseEstimatorOptions surveyed;
  surveyed.surveyed_start_height_sigma_m = 0.03;
  PoseEstimator refused(bare, surveyed);
  EXPECT_FALSE(refused.status().ok());
  EXPECT_NE(refused.status().message().find("footprint"), std::string::npos)
      << refused.status().message();
  PoseEstimatorOptions o;
  o.surveyed_start_radius_m = -1;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o = {};
  o.surveyed_start_position_m = Eigen::Vector2d(kNaN, 0);
  EXPECT_FALSE(ValidateOptions(o).ok());
}

TEST(SeamAttitude, BadAttitudeInputHasADefinedStatus) {
  const Layout planar = testing_util::NominalLayout();
  const Pose3 truth(20, 0, 0, 0, 0, 0);
  {
    PoseEstimator estimator(planar);
    const PoseReport& r = estimator.Update(0.0, Readings3(planar, truth), Attitude(1, 1));
    EXPECT_EQ(r.status, PoseStatus::kInvalid);
    EXPECT_NE(r.message.find("declares no inclinometer"), std::string::npos) << r.message;
  }
  const Layout tilted = WithInclinometer();
  for (const AttitudeReading& bad :
       {Attitude(50, 0), Attitude(0, -45.5), Attitude(kNaN, 1), Attitude(1, kNaN),
        Attitude(std::numeric_limits<double>::infinity(), 0)}) {
    PoseEstimator estimator(tilted);
    const PoseReport& r = estimator.Update(0.0, Readings3(tilted, truth), bad);
    EXPECT_EQ(r.status, PoseStatus::kOk) << r.message;
    EXPECT_EQ(r.attitude_source, AttitudeSource::kLevelAssumed);
    EXPECT_NE(r.message.find("machine taken as level"), std::string::npos) << r.message;
    EXPECT_NEAR(std::sqrt(r.full_covariance(kPoseRoll, kPoseRoll)), DegToRad(2.5), 1e-12);
    // The level assumption's uncertainty is in the covariance.
    EXPECT_GT(r.attitude_covariance.trace(), 0.0);
  }
  // The plain Update of a layout with an inclinometer: missing readings.
  PoseEstimator estimator(tilted);
  EXPECT_EQ(estimator.Update(0.0, Readings3(tilted, truth)).attitude_source,
            AttitudeSource::kLevelAssumed);
}

TEST(SeamAttitude, OptionsAreChecked) {
  PoseEstimatorOptions o;
  o.floor_height_sigma_m = -1;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o = {};
  o.missing_inclinometer_attitude_sigma_deg = kNaN;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o = {};
  o.level_seam_attitude_sigma_deg = 50;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o = {};
  o.surveyed_start_height_m = kNaN;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o = {};
  o.surveyed_start_height_sigma_m = -0.01;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o.surveyed_start_height_sigma_m = kNaN;
  EXPECT_FALSE(ValidateOptions(o).ok());
  o.surveyed_start_height_sigma_m = 0.03;
  EXPECT_TRUE(ValidateOptions(o).ok());
}

}  // namespace
}  // namespace wirepose
