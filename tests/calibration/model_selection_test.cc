// --solve=auto: blocked cross-validation over time blocks of the rows.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "calibration/geometric_calibration.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SimulateSurvey;
using testing_util::SurveyOptions;

const CandidateScore& Chosen(const GeometricCalibrationResult& r) {
  for (const CandidateScore& c : r.candidates)
    if (c.chosen) return c;
  ADD_FAILURE() << "nothing chosen";
  return r.candidates.front();
}

double Score(const GeometricCalibrationResult& r, const std::string& solve) {
  for (const CandidateScore& c : r.candidates)
    if (c.solve == solve) return c.held_out_rms;
  ADD_FAILURE() << "no candidate " << solve;
  return NAN;
}

SurveyOptions Path() {
  SurveyOptions so;
  so.num_poses = 400;
  so.path = true;  // time blocks are places
  return so;
}

// The true installation differs in its anchors and zero lengths: the lists
// without anchors predict held-out blocks worse, and the one chosen solves
// them; every candidate's figure is reported, one is chosen.
TEST(ModelSelection, ChoosesTheListTheErrorsNeed) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  truth.anchors[0].xyz_local += Eigen::Vector3d(0.3, -0.2, 0);
  truth.anchors[1].xyz_local += Eigen::Vector3d(-0.2, 0.3, 0);
  for (int i = 0; i < 4; ++i) truth.transducers[i].zero_length = 0.1 * (i + 1);
  SurveyOptions so;
  so.num_poses = 400;  // poses all over the entry: the anchors are identifiable
  const auto s = SimulateSurvey(truth, so, 3);
  GeometricCalibrationOptions o;
  o.solve_auto = true;
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, &s.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_EQ(r.candidates.size(), 9u);  // none + 8 lists with zero_length
  int chosen = 0;
  for (const CandidateScore& c : r.candidates) {
    chosen += c.chosen;
    EXPECT_EQ(c.folds_fitted, 5) << c.solve << ": " << c.note;
    EXPECT_TRUE(std::isfinite(c.held_out_rms)) << c.solve;
  }
  EXPECT_EQ(chosen, 1);
  EXPECT_NE(Chosen(r).solve.find("anchors"), std::string::npos) << r.Report();
  EXPECT_GT(Score(r, "none"), 3.0);  // 0.3 ft errors: ~10 sigma
  EXPECT_GT(Score(r, "zero_length"), 1.5 * Score(r, "anchors,zero_length"));
  // Held-out residuals of the right model are the noise: ~1 sigma.
  EXPECT_NEAR(Score(r, "anchors,zero_length"), 1.0, 0.15);
  EXPECT_EQ(r.layout.num_transducers(), 4);
  EXPECT_TRUE(r.layout.calibration_covariance.has_value());
  // The chosen list's estimates are the truth within their std devs.
  for (const CalibratedParameter& p : r.parameters)
    if (p.name == "A1.x") {
      EXPECT_NEAR(p.value, 0.3, 4 * p.std_dev);
    }
  EXPECT_NE(r.Report().find("<- chosen"), std::string::npos);
}

// Only the zero lengths are off: richer lists fit the noise of their
// training blocks and predict held-out blocks no better; zero_length wins.
TEST(ModelSelection, KeepsTheSimpleListWhenItIsTheTruth) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  for (int i = 0; i < 4; ++i) truth.transducers[i].zero_length = 0.2 - 0.1 * i;
  const auto s = SimulateSurvey(truth, Path(), 5);
  GeometricCalibrationOptions o;
  o.solve_auto = true;
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, &s.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(Chosen(r).solve, "zero_length") << r.Report();
  EXPECT_EQ(r.parameters.size(), 4u);
}

// Self-calibration (no truth): each held-out row's pose is fitted, its
// redundant readings score the list. Five cables.
TEST(ModelSelection, WorksWithoutTruth) {
  Layout nominal = testing_util::NominalLayout();
  nominal.anchors.push_back({"A3", Eigen::Vector3d(-3, 0.5, 1.0)});
  Transducer t5 = nominal.transducers[0];
  t5.id = "T5";
  t5.anchor = 2;
  t5.attachment = 1;
  nominal.transducers.push_back(t5);
  Layout truth = nominal;
  for (int i = 0; i < 5; ++i) truth.transducers[i].zero_length = 0.15 * (i % 3);
  SurveyOptions so;
  so.num_poses = 300;
  const auto s = SimulateSurvey(truth, so, 7);
  GeometricCalibrationOptions o;
  o.solve_auto = true;
  ASSERT_TRUE(ParseCalibrationCandidates("none; zero_length", &o.candidates).ok());
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, nullptr, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_EQ(r.candidates.size(), 2u);
  EXPECT_EQ(Chosen(r).solve, "zero_length") << r.Report();
  EXPECT_GT(Score(r, "none"), 2.0 * Score(r, "zero_length"));
}

// Every list that predicts better than the layout as it is is refused (here
// self-calibration of a 2 x 2 layout's anchors and attachments: std devs
// beyond the limit): the model choice refuses too, it does not fall back to
// calibrating nothing.
TEST(ModelSelection, NeverFallsBackToNothing) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  truth.anchors[1].xyz_local.y() += 0.3;
  SurveyOptions so;
  so.num_poses = 150;
  const auto s = SimulateSurvey(truth, so, 9);
  GeometricCalibrationOptions o;
  o.solve_auto = true;
  ASSERT_TRUE(
      ParseCalibrationCandidates("none;anchors,attachments,zero_length", &o.candidates).ok());
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, nullptr, o);
  EXPECT_FALSE(r.status.ok()) << r.Report();
  EXPECT_NE(r.status.message().find("every candidate"), std::string::npos) << r.status.message();
  ASSERT_EQ(r.candidates.size(), 2u);
  EXPECT_FALSE(r.candidates[0].chosen);
  EXPECT_NE(r.candidates[0].note.find("not a fallback"), std::string::npos);
}

TEST(ModelSelection, CandidateLists) {
  std::vector<CalibrationParameterSet> c;
  ASSERT_TRUE(ParseCalibrationCandidates("none;zero_length; zero_length,scale ", &c).ok());
  ASSERT_EQ(c.size(), 3u);
  EXPECT_TRUE(c[0].empty());
  EXPECT_EQ(c[2].ToString(), "zero_length,scale");
  EXPECT_FALSE(ParseCalibrationCandidates("zero_length;wheels", &c).ok());
  EXPECT_FALSE(ParseCalibrationCandidates(" ; ", &c).ok());
  EXPECT_EQ(DefaultCalibrationCandidates().size(), 9u);
}

}  // namespace
}  // namespace wirepose
