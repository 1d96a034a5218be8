// Unsurveyed rows (GeometricCalibrationOptions::unsurveyed): readings whose
// poses nobody surveyed join a calibration with truth, each row's pose solved
// with the layout. A survey that covers a corner of the workspace, plus the
// readings logged wherever the machine went.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "calibration/geometric_calibration.h"
#include "estimator/robust_fit.h"
#include "tests/calibration/calibration_result.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::CornerSurvey;
using testing_util::CrosscutSurvey;
using testing_util::InstalledOffNominal;
using testing_util::SimulateSurvey;
using testing_util::SolveWithoutLimit;

// Eight cables (four anchors, two attachments): four readings more than a
// pose needs, so unsurveyed rows carry information about the layout.
Layout EightCables() {
  return testing_util::FourAnchorEightCableLayout(testing_util::NominalLayout());
}

double StdDev(const GeometricCalibrationResult& r, const std::string& name) {
  const CalibratedParameter* p = testing_util::FindParameter(r, name);
  return p != nullptr ? p->std_dev : NAN;
}

double Value(const GeometricCalibrationResult& r, const std::string& name) {
  const CalibratedParameter* p = testing_util::FindParameter(r, name);
  return p != nullptr ? p->value : NAN;
}

// Over 20 installations' surveys: with the unsurveyed rows every scale's
// standard deviation shrinks (more readings never add uncertainty: the
// information only grows), the scales' errors stay consistent with it
// (normalised RMS near 1), and the solved poses of the unsurveyed rows are
// where the simulation put them.
TEST(UnsurveyedRows, CarryTheScalesBeyondTheSurvey) {
  const Layout nominal = EightCables();
  const Layout truth = InstalledOffNominal(nominal);
  double sum_sq = 0.0, sd_ratio_max = 0.0, pose_sq = 0.0, reference_sq = 0.0, refit_max = 0.0;
  int n = 0;
  RobustFit reference(truth);  // each row's pose from the true layout
  RobustFit::Options fit_options;
  fit_options.loss = RobustLoss::kNone;  // the calibration's last fits are plain least squares
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const auto survey = SimulateSurvey(truth, CornerSurvey(), seed);
    auto unsurveyed = SimulateSurvey(truth, CrosscutSurvey(), 1000 + seed);
    for (double& t : unsurveyed.readings.t) t += 0.1;  // between the survey's rows
    GeometricCalibrationOptions alone = SolveWithoutLimit("zero_length,scale");
    GeometricCalibrationOptions with = alone;
    with.unsurveyed = &unsurveyed.readings;
    const GeometricCalibrationResult a =
        CalibrateGeometry(nominal, survey.readings, &survey.truth, alone);
    const GeometricCalibrationResult b =
        CalibrateGeometry(nominal, survey.readings, &survey.truth, with);
    ASSERT_TRUE(a.status.ok()) << a.status.ToString();
    ASSERT_TRUE(b.status.ok()) << b.status.ToString();
    EXPECT_EQ(b.unsurveyed_rows_used, 120);
    EXPECT_EQ(b.rows_used, 180);
    EXPECT_EQ(b.rows_in_log, 180);
    EXPECT_EQ(a.unsurveyed_rows_used, 0);
    EXPECT_TRUE(a.poses.empty());
    ASSERT_EQ(b.poses.size(), 120u);
    for (int i = 0; i < truth.num_transducers(); ++i) {
      const std::string name = truth.transducers[i].id + ".scale";
      const double sd_a = StdDev(a, name), sd_b = StdDev(b, name);
      sd_ratio_max = std::max(sd_ratio_max, sd_b / sd_a);
      const double e = Value(b, name) - truth.transducers[i].scale;
      sum_sq += e * e / (sd_b * sd_b);
      ++n;
    }
    // The unsurveyed rows' poses, matched by time, against the poses the true
    // layout gives the same readings.
    const std::vector<uint8_t> used(truth.num_transducers(), 1);
    RobustFit calibrated(b.layout);
    for (size_t k = 0; k < b.poses.size(); ++k) {
      ASSERT_NEAR(b.pose_times[k], unsurveyed.truth.t[k] + 0.1, 1e-9);
      const Pose2& p = unsurveyed.truth.poses[k];
      pose_sq += (b.poses[k].Translation() - p.Translation()).squaredNorm();
      const RobustFit::Result f =
          reference.Solve(unsurveyed.readings.readings[k], used, p, fit_options);
      ASSERT_TRUE(f.ok);
      reference_sq += (f.pose.Translation() - p.Translation()).squaredNorm();
      // Each solved pose is its row's own fit under the calibrated layout.
      const RobustFit::Result g =
          calibrated.Solve(unsurveyed.readings.readings[k], used, b.poses[k], fit_options);
      ASSERT_TRUE(g.ok);
      refit_max = std::max(refit_max, (g.pose.Translation() - b.poses[k].Translation()).norm());
    }
  }
  // Measured: every ratio at most 0.47 (the corner alone sees little of a
  // scale), normalised RMS 1.17 (160 scales; the model's errors are white,
  // so 1 is expected, within about 0.06 Monte Carlo error plus the
  // linearisation).
  std::printf("sd ratio max %.3f, rms %.3f, pose error RMS %.4f (true layout %.4f), refit %.2g\n",
              sd_ratio_max, std::sqrt(sum_sq / n), std::sqrt(pose_sq / 2400),
              std::sqrt(reference_sq / 2400), refit_max);
  EXPECT_LT(sd_ratio_max, 0.6);
  const double rms = std::sqrt(sum_sq / n);
  EXPECT_GT(rms, 0.7);
  EXPECT_LT(rms, 1.35);
  // The solved poses: each its row's fit under the calibrated layout, and
  // off the truth by the readings' noise plus the calibration's error
  // (measured 1.47 x the true layout's fits on the same readings).
  EXPECT_LT(refit_max, 0.25 * 0.0208);  // measured 0.0007 ft; a quarter of a cable sigma
  EXPECT_LT(pose_sq, 2.0 * 2.0 * reference_sq);
  EXPECT_GT(pose_sq, reference_sq);
}

// Without unsurveyed rows the options change nothing; bad requests are
// refused with a message.
TEST(UnsurveyedRows, RefusalsAndTheDefaultPath) {
  const Layout nominal = EightCables();
  const Layout truth = InstalledOffNominal(nominal);
  const auto survey = SimulateSurvey(truth, CornerSurvey(), 3);
  auto unsurveyed = SimulateSurvey(truth, CrosscutSurvey(), 4);
  GeometricCalibrationOptions o = SolveWithoutLimit("zero_length");
  o.unsurveyed = &unsurveyed.readings;
  // No truth: every row would be unsurveyed (that is self-calibration).
  GeometricCalibrationResult r = CalibrateGeometry(nominal, survey.readings, nullptr, o);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("self-calibration"), std::string::npos) << r.status.message();
  // A time offset: the free poses would absorb it.
  GeometricCalibrationOptions timed = SolveWithoutLimit("zero_length,time_offset");
  timed.unsurveyed = &unsurveyed.readings;
  r = CalibrateGeometry(nominal, survey.readings, &survey.truth, timed);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("time_offset"), std::string::npos) << r.status.message();
  // Readings of another layout.
  ReadingsLog wrong = unsurveyed.readings;
  for (Eigen::VectorXd& z : wrong.readings) z.conservativeResize(3);
  o.unsurveyed = &wrong;
  r = CalibrateGeometry(nominal, survey.readings, &survey.truth, o);
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("do not match"), std::string::npos) << r.status.message();
  // Rows with fewer than three readings cannot give a pose: left out.
  ReadingsLog sparse = unsurveyed.readings;
  for (Eigen::VectorXd& z : sparse.readings) z.tail(6).setConstant(NAN);
  o.unsurveyed = &sparse;
  r = CalibrateGeometry(nominal, survey.readings, &survey.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.unsurveyed_rows_used, 0);
  // And the model choice takes them through every time block's fit.
  GeometricCalibrationOptions autos;
  autos.solve_auto = true;
  autos.unsurveyed = &unsurveyed.readings;
  r = CalibrateGeometry(nominal, survey.readings, &survey.truth, autos);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.unsurveyed_rows_used, 120);
  EXPECT_EQ(r.candidates.size(), DefaultCalibrationCandidates(nominal, false).size());
  EXPECT_NE(r.Report().find("120 unsurveyed"), std::string::npos) << r.Report();
}

}  // namespace
}  // namespace wirepose
