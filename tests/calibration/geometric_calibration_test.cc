#include "calibration/geometric_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "estimator/cable_model.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// A small survey generator (independent of the calibration code): poses in the
// SCENARIO.md entry (x 10..45 ft, |y| <= 6 ft, heading -30..90 deg), readings
// from the true layout via cable_model.h, Gaussian noise of each sigma, and a
// fraction of readings replaced by gross outliers (2 to 10 ft off).
struct Survey {
  ReadingsLog readings;
  TruthLog truth;
};

Survey Simulate(const Layout& truth_layout, int num_poses, double outlier_fraction, unsigned seed,
                bool identical_poses = false) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(10, 45), uy(-6, 6), uh(-30, 90), u01(0, 1), big(2, 10);
  std::normal_distribution<double> n01(0, 1);
  Survey s;
  s.readings.source = "simulated";
  s.truth.source = "simulated truth";
  const Pose2 fixed(25, 1, DegToRad(20));
  for (int k = 0; k < num_poses; ++k) {
    const Pose2 pose = identical_poses ? fixed : Pose2(ux(rng), uy(rng), DegToRad(uh(rng)));
    Eigen::VectorXd r;
    PredictReadings(truth_layout, pose, &r);
    for (int i = 0; i < r.size(); ++i) {
      r[i] += truth_layout.transducers[i].sigma * n01(rng);
      if (u01(rng) < outlier_fraction) r[i] += (u01(rng) < 0.5 ? -1 : 1) * big(rng);
    }
    const double t = 0.2 * k;
    s.readings.t.push_back(t);
    s.readings.readings.push_back(r);
    s.truth.t.push_back(t);
    s.truth.poses.push_back(pose);
  }
  return s;
}

// The true installation differs from the nominal (initial) layout by a few
// tenths of a foot. For self-calibration the truth respects the stated gauge
// (A1 and M9 where the initial layout has them, A2 and M10 on their initial
// bearings), so that estimates and truth share one frame.
Layout PerturbedTruth(const Layout& nominal, bool respect_gauge) {
  Layout t = nominal;
  t.anchors[0].xyz_local +=
      respect_gauge ? Eigen::Vector3d(0, 0, 0) : Eigen::Vector3d(0.3, -0.2, 0);
  t.anchors[1].xyz_local +=
      respect_gauge ? Eigen::Vector3d(0, 0.25, 0) : Eigen::Vector3d(-0.2, 0.35, 0);
  t.attachments[0].xyz_machine +=
      respect_gauge ? Eigen::Vector3d(0, 0, 0) : Eigen::Vector3d(0.25, 0.1, 0);
  t.attachments[1].xyz_machine +=
      respect_gauge ? Eigen::Vector3d(0, -0.3, 0) : Eigen::Vector3d(-0.15, -0.2, 0);
  const double zl[4] = {0.4, -0.3, 0.25, 0.5};
  for (int i = 0; i < 4; ++i) t.transducers[i].zero_length = zl[i];
  return t;
}

// The true value of a reported parameter.
double TrueValue(const Layout& truth, const std::string& name) {
  const size_t dot = name.find('.');
  const std::string id = name.substr(0, dot), field = name.substr(dot + 1);
  const int axis = field == "x" ? 0 : field == "y" ? 1 : field == "z" ? 2 : -1;
  if (int a = truth.AnchorIndex(id); a >= 0) return truth.anchors[a].xyz_local[axis];
  if (int b = truth.AttachmentIndex(id); b >= 0) return truth.attachments[b].xyz_machine[axis];
  if (name == "time_offset_s") return truth.time_offset_s;
  const Transducer& t = truth.transducers[truth.TransducerIndex(id)];
  return field == "zero_length" ? t.zero_length : t.scale;
}

void ExpectWithin3Sigma(const GeometricCalibrationResult& r, const Layout& truth,
                        size_t expected_count, double max_std_dev = 0.1) {
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.parameters.size(), expected_count);
  for (const CalibratedParameter& p : r.parameters) {
    const double true_value = TrueValue(truth, p.name);
    EXPECT_GT(p.std_dev, 0.0) << p.name;
    EXPECT_LT(p.std_dev, max_std_dev) << p.name;  // the survey does determine it
    EXPECT_LE(std::fabs(p.value - true_value), 3.0 * p.std_dev)
        << p.name << " estimate " << p.value << " truth " << true_value << " sd " << p.std_dev;
  }
}

GeometricCalibrationOptions Solve(const std::string& list) {
  GeometricCalibrationOptions o;
  EXPECT_TRUE(ParseCalibrationParameterSet(list, &o.solve).ok());
  return o;
}

TEST(GeometricCalibration, SurveyedPosesWithOutliers) {
  const Layout nominal = testing_util::NominalLayout();
  const Layout truth = PerturbedTruth(nominal, false);
  const Survey s = Simulate(truth, 150, 0.01, 7);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("anchors,attachments,zero_length"));
  // 2 anchors x 2 + 2 attachments x 2 + 4 zero lengths.
  ExpectWithin3Sigma(r, truth, 12);
  EXPECT_GE(r.outliers, 3);  // 1 pct of 600 readings were gross
  EXPECT_LE(r.outliers, 12);
  EXPECT_TRUE(r.gauge.empty());
  // The calibrated layout carries the estimates.
  EXPECT_NEAR(r.layout.transducers[3].zero_length, 0.5, 0.1);
}

TEST(GeometricCalibration, SelfCalibrationWithOutliers) {
  const Layout nominal = testing_util::NominalLayout();
  const Layout truth = PerturbedTruth(nominal, true);
  const Survey s = Simulate(truth, 250, 0.01, 11);
  // The estimates' consistency is checked here, not their acceptance: these
  // std devs (~0.1-0.2 ft, 5-9 reading sigmas) are beyond the default limit
  // (RefusesStdDevsBeyondTheLimit).
  GeometricCalibrationOptions o = Solve("anchors,attachments,zero_length");
  o.max_std_dev_sigmas = std::numeric_limits<double>::infinity();
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, nullptr, o);
  // Gauge: A1 fixed, A2 on its bearing (+y, so only A2.y moves), M9 fixed,
  // M10 on its bearing (M10.y); 4 zero lengths. With one redundant cable per
  // pose the zero lengths are known to ~0.1 ft only.
  ExpectWithin3Sigma(r, truth, 6, 0.25);
  EXPECT_NE(r.gauge.find("A1 keeps its initial x, y"), std::string::npos) << r.gauge;
  EXPECT_NE(r.gauge.find("M9 keeps its initial x, y"), std::string::npos) << r.gauge;
  EXPECT_GE(r.outliers, 3);
  // The poses come back too, near the truth.
  ASSERT_EQ(r.poses.size(), 250u);
  int close = 0;
  for (size_t k = 0; k < r.poses.size(); ++k)
    close += std::hypot(r.poses[k].x - s.truth.poses[k].x, r.poses[k].y - s.truth.poses[k].y) < 1.0;
  EXPECT_GE(close, 225);  // 90 pct within 1 ft
}

// Four anchors, two attachments, eight cables: self-calibration of every
// anchor (gauge: A1 fixed, A2 on its bearing) and every zero length.
TEST(GeometricCalibration, SelfCalibrationOfEightCables) {
  const Layout nominal = testing_util::FourAnchorEightCableLayout(testing_util::NominalLayout());
  ASSERT_TRUE(ValidateLayout(nominal, "eight cables").ok());
  Layout truth = nominal;
  truth.anchors[1].xyz_local.y() += 0.3;  // on its bearing (+y) from A1
  truth.anchors[2].xyz_local += Eigen::Vector3d(0.4, -0.3, 0);
  truth.anchors[3].xyz_local += Eigen::Vector3d(-0.35, 0.2, 0);
  for (int i = 0; i < 8; ++i) truth.transducers[i].zero_length = 0.1 * (i % 3) - 0.1;
  const Survey s = Simulate(truth, 150, 0.01, 37);
  GeometricCalibrationOptions o = Solve("anchors,zero_length");
  o.max_std_dev_sigmas = std::numeric_limits<double>::infinity();  // consistency, not acceptance
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, nullptr, o);
  // A2.y, A3.x, A3.y, A4.x, A4.y and 8 zero lengths. An anchor's coordinate
  // along its cables trades off against their zero lengths: ~0.1-0.15 ft.
  ExpectWithin3Sigma(r, truth, 13, 0.25);
}

TEST(GeometricCalibration, HeightsAndScaleWithSurveyedPoses) {
  // Attachments low on the machine, so that the cables climb (a cable's
  // sensitivity to a height is dz / length).
  Layout low = testing_util::NominalLayout();
  for (Attachment& b : low.attachments) b.xyz_machine.z() = 0.5;
  const Layout& nominal = low;
  Layout truth = nominal;
  truth.anchors[0].xyz_local.z() = 4.3;
  truth.anchors[1].xyz_local.z() = 3.8;
  truth.transducers[1].scale = 1.004;
  truth.transducers[2].scale = 0.997;
  const Survey s = Simulate(truth, 150, 0.01, 3);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("anchors_z,scale"));
  ExpectWithin3Sigma(r, truth, 6);
}

// Readings stamped t were taken at t + 0.08 s on the truth clock; the machine
// moves at up to ~1.5 ft/s, so the shift is visible.
TEST(GeometricCalibration, TimeOffsetWithSurveyedPoses) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  truth.time_offset_s = 0.08;
  truth.transducers[0].zero_length = 0.2;
  std::mt19937 rng(5);
  std::normal_distribution<double> n01(0, 1);
  Survey s;
  auto pose_at = [](double t) {
    return Pose2(25 + 12 * std::sin(0.1 * t), 4 * std::sin(0.23 * t),
                 DegToRad(30 + 40 * std::sin(0.07 * t)));
  };
  for (int k = 0; k <= 3000; ++k) {  // truth at 100 Hz for 30 s
    s.truth.t.push_back(0.01 * k);
    s.truth.poses.push_back(pose_at(0.01 * k));
  }
  for (int k = 0; k < 140; ++k) {  // readings at 5 Hz
    const double t = 1.0 + 0.2 * k;
    Eigen::VectorXd r;
    PredictReadings(truth, pose_at(t + truth.time_offset_s), &r);
    for (int i = 0; i < r.size(); ++i) r[i] += truth.transducers[i].sigma * n01(rng);
    s.readings.t.push_back(t);
    s.readings.readings.push_back(r);
  }
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("zero_length,time_offset"));
  ExpectWithin3Sigma(r, truth, 5);
  EXPECT_NEAR(r.layout.time_offset_s, 0.08, 0.02);
}

TEST(GeometricCalibration, MissingReadingsAreSkipped) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  for (int i = 0; i < 4; ++i) truth.transducers[i].zero_length = 0.1 * (i + 1);
  Survey s = Simulate(truth, 120, 0.0, 13);
  for (size_t k = 0; k < s.readings.readings.size(); k += 3)
    s.readings.readings[k][k % 4] = std::nan("");
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("zero_length"));
  ExpectWithin3Sigma(r, truth, 4);
  EXPECT_EQ(r.readings_used, 120 * 4 - 40);
}

// Refusals: no numbers, the parameters named, a suggestion.
void ExpectRefused(const GeometricCalibrationResult& r, const std::string& must_name) {
  EXPECT_EQ(r.status.code(), StatusCode::kNotIdentifiable) << r.status.ToString();
  EXPECT_TRUE(r.parameters.empty());
  EXPECT_NE(r.status.message().find(must_name), std::string::npos) << r.status.message();
  EXPECT_FALSE(r.unidentified.empty());
}

TEST(GeometricCalibration, RefusesIdenticalSurveyedPoses) {
  const Layout nominal = testing_util::NominalLayout();
  const Survey s = Simulate(PerturbedTruth(nominal, false), 60, 0.0, 17, true);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("anchors,zero_length"));
  ExpectRefused(r, "zero_length");
  // Poses elsewhere would help.
  EXPECT_FALSE(r.suggested_poses.empty());
  EXPECT_NE(r.status.message().find("poses that would help"), std::string::npos);
}

TEST(GeometricCalibration, RefusesIdenticalPosesWithoutTruth) {
  const Layout nominal = testing_util::NominalLayout();
  const Survey s = Simulate(PerturbedTruth(nominal, true), 60, 0.0, 19, true);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, nullptr, Solve("anchors,attachments"));
  ExpectRefused(r, "A2");
}

TEST(GeometricCalibration, RefusesHeightsOfAFlatLayout) {
  Layout flat = testing_util::NominalLayout();
  for (Anchor& a : flat.anchors) a.xyz_local.z() = 0;
  for (Attachment& b : flat.attachments) b.xyz_machine.z() = 0;
  const Survey s = Simulate(flat, 100, 0.0, 23);
  const GeometricCalibrationResult r =
      CalibrateGeometry(flat, s.readings, &s.truth, Solve("anchors_z,attachments_z"));
  ExpectRefused(r, "M9.z");
  EXPECT_NE(r.status.message().find("no reachable planar pose"), std::string::npos)
      << r.status.message();
}

TEST(GeometricCalibration, RefusesTooFewPoses) {
  const Layout nominal = testing_util::NominalLayout();
  const Survey s = Simulate(PerturbedTruth(nominal, true), 3, 0.0, 29);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, nullptr, Solve("anchors,attachments,zero_length"));
  ExpectRefused(r, "readings for");
}

TEST(GeometricCalibration, BadRequests) {
  CalibrationParameterSet set;
  EXPECT_FALSE(ParseCalibrationParameterSet("anchors,wheels", &set).ok());
  EXPECT_FALSE(ParseCalibrationParameterSet("", &set).ok());
  ASSERT_TRUE(ParseCalibrationParameterSet("zero_length,time_offset", &set).ok());
  EXPECT_EQ(set.ToString(), "zero_length,time_offset");
  const Layout nominal = testing_util::NominalLayout();
  const Survey s = Simulate(nominal, 20, 0.0, 31);
  GeometricCalibrationOptions o;
  o.solve = set;
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, nullptr, o);
  EXPECT_FALSE(r.status.ok());
  EXPECT_NE(r.status.message().find("time_offset needs"), std::string::npos);
}

}  // namespace
}  // namespace wirepose
