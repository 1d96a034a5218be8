// Geometric calibration of the bearing bias (--solve=...,bearing_bias): a
// simulated room survey of known biases recovers them within their std devs
// (also from half of the room), finds none where there is none, is chosen
// by --solve=auto when present, and the estimator's heading is better with
// it than without on poses outside the calibration window.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "calibration/geometric_calibration.h"
#include "estimator/pose_estimator.h"
#include "tests/calibration/calibration_result.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/room_layout.h"

namespace wirepose {
namespace {

using testing_util::FindParameter;
using testing_util::RoomLayout;
using testing_util::SimulateSurvey;
using testing_util::SurveyOptions;
using testing_util::WithoutBias;

SurveyOptions Room(double x_min, double x_max) {
  SurveyOptions o;
  o.num_poses = 400;
  o.x_min = x_min;
  o.x_max = x_max;
  o.y_min = -2.5;
  o.y_max = 2.5;
  o.h_min_deg = -180;
  o.h_max_deg = 180;
  return o;
}

GeometricCalibrationOptions Solve(const std::string& list) {
  GeometricCalibrationOptions o;
  EXPECT_TRUE(ParseCalibrationParameterSet(list, &o.solve).ok());
  return o;
}

// Every bias term within 4 std devs of the truth; returns the largest error
// in std devs.
double CheckBiases(const GeometricCalibrationResult& r, const Layout& truth) {
  double worst = 0.0;
  for (const Attachment& m : truth.attachments) {
    for (int k = 0; k < 2; ++k) {
      const CalibratedParameter* p =
          FindParameter(r, m.id + (k == 0 ? ".bearing_c2" : ".bearing_s2"));
      if (p == nullptr) return 1e9;
      EXPECT_GT(p->std_dev, 0.0);
      const double z = std::abs(p->value - m.bearing_bias[k]) / p->std_dev;
      EXPECT_LT(z, 4.0) << p->name << " " << p->value << " +- " << p->std_dev;
      worst = std::max(worst, z);
    }
  }
  return worst;
}

TEST(BearingBiasCalibration, RecoversTheBiasesOfTheWholeRoomAndOfHalfOfIt) {
  const Layout truth = RoomLayout();
  const Layout nominal = WithoutBias(truth);
  for (const auto& [x_min, x_max] : {std::pair{-2.5, 2.5}, std::pair{0.3, 2.5}}) {
    const testing_util::SimulatedSurvey s = SimulateSurvey(truth, Room(x_min, x_max), 21);
    const GeometricCalibrationResult r = CalibrateGeometry(
        nominal, s.readings, &s.truth, Solve("attachments,zero_length,bearing_bias"));
    ASSERT_TRUE(r.status.ok()) << r.status.message();
    CheckBiases(r, truth);
    // The layout carries them, and their covariance.
    for (size_t b = 0; b < truth.attachments.size(); ++b)
      EXPECT_LT((r.layout.attachments[b].bearing_bias - truth.attachments[b].bearing_bias).norm(),
                0.005);
    ASSERT_TRUE(r.layout.calibration_covariance.has_value());
    const std::vector<std::string>& names = r.layout.calibration_covariance->parameters;
    EXPECT_NE(std::find(names.begin(), names.end(), "attachments[t1].bearing_s2"), names.end());
  }
}

TEST(BearingBiasCalibration, FindsNoneWhereThereIsNone) {
  const Layout truth = WithoutBias(RoomLayout());
  const testing_util::SimulatedSurvey s = SimulateSurvey(truth, Room(-2.5, 2.5), 22);
  const GeometricCalibrationResult r =
      CalibrateGeometry(truth, s.readings, &s.truth, Solve("attachments,zero_length,bearing_bias"));
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  CheckBiases(r, truth);
}

// Model choice: with biases in the world, auto's held-out figure prefers a
// list with bearing_bias; the 4 bias lists join the 9 (every tag sees 8
// anchors).
TEST(BearingBiasCalibration, AutoChoosesItWhenTheWorldHasIt) {
  const Layout truth = RoomLayout();
  const Layout nominal = WithoutBias(truth);
  EXPECT_EQ(DefaultCalibrationCandidates(nominal, false).size(), 13u);
  SurveyOptions so = Room(-2.5, 2.5);
  so.path = true;  // time blocks are places
  so.num_poses = 200;
  const testing_util::SimulatedSurvey s = SimulateSurvey(truth, so, 23);
  GeometricCalibrationOptions o;
  o.solve_auto = true;
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, &s.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.message();
  ASSERT_EQ(r.candidates.size(), 13u);
  std::string chosen;
  for (const auto& c : r.candidates)
    if (c.chosen) chosen = c.solve;
  EXPECT_NE(chosen.find("bearing_bias"), std::string::npos) << chosen;
}

// Calibrated on half of the room, estimating the other half: the heading
// error RMS with the calibrated bias is below the one calibrated without it.
TEST(BearingBiasCalibration, HeadingOutsideTheWindowIsBetterWithIt) {
  const Layout truth = RoomLayout();
  const Layout nominal = WithoutBias(truth);
  const testing_util::SimulatedSurvey window = SimulateSurvey(truth, Room(0.3, 2.5), 24);
  SurveyOptions far = Room(-2.5, -0.3);
  far.num_poses = 300;
  const testing_util::SimulatedSurvey scored = SimulateSurvey(truth, far, 25);
  double rms[2];
  for (int with = 0; with < 2; ++with) {
    const GeometricCalibrationResult r = CalibrateGeometry(
        nominal, window.readings, &window.truth,
        Solve(with ? "attachments,zero_length,bearing_bias" : "attachments,zero_length"));
    ASSERT_TRUE(r.status.ok()) << r.status.message();
    double sum = 0.0;
    int n = 0;
    for (int k = 0; k < scored.readings.num_rows(); ++k) {
      PoseEstimator e(r.layout);  // independent poses: no tracking between them
      const PoseReport& p = e.Update(scored.readings.t[k], scored.readings.readings[k]);
      if (p.status == PoseStatus::kInvalid) continue;
      const double dh = RadToDeg(WrapAngle(p.pose.heading_rad - scored.truth.poses[k].heading_rad));
      sum += dh * dh;
      ++n;
    }
    ASSERT_GT(n, 250);
    rms[with] = std::sqrt(sum / n);
  }
  EXPECT_LT(rms[1], 0.8 * rms[0]) << "with " << rms[1] << " deg, without " << rms[0] << " deg";
}

}  // namespace
}  // namespace wirepose
