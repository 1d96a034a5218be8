// Endpoint terms (endpoint_zero_length, endpoint_scale): a zero length and a
// scale per anchor and per attachment, summed along each transducer, the
// model of ranges between radios whose bias is both radios' antenna delays.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <string>

#include "calibration/geometric_calibration.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SimulateSurvey;
using testing_util::SurveyOptions;

// Four anchors and two attachments, every pair joined: 8 transducers whose
// endpoint terms have 4 + 2 - 1 = 5 independent combinations.
Layout RadioLayout() {
  const Layout l = testing_util::FourAnchorEightCableLayout(testing_util::NominalLayout());
  EXPECT_TRUE(ValidateLayout(l, "radio layout").ok());
  return l;
}

// The installation: each transducer's zero length and scale are sums of its
// ends' terms (ft, and parts of 1).
const double kAnchorZero[4] = {0.12, -0.05, 0.2, 0.08};
const double kAttachmentZero[2] = {0.1, -0.07};
const double kAnchorScale[4] = {2e-3, -1e-3, 3e-3, 0.0};
const double kAttachmentScale[2] = {1e-3, -2e-3};

Layout RadioTruth(const Layout& nominal, bool scales) {
  Layout t = nominal;
  for (Transducer& tr : t.transducers) {
    tr.zero_length = kAnchorZero[tr.anchor] + kAttachmentZero[tr.attachment];
    if (scales) tr.scale = 1.0 + kAnchorScale[tr.anchor] + kAttachmentScale[tr.attachment];
  }
  return t;
}

GeometricCalibrationOptions Solve(const std::string& list) {
  GeometricCalibrationOptions o;
  EXPECT_TRUE(ParseCalibrationParameterSet(list, &o.solve).ok());
  return o;
}

// The calibration covariance's standard deviation of a transducer's
// "zero_length" or "scale".
double StdDev(const Layout& l, const std::string& id, const std::string& field) {
  const std::string name = "transducers[" + id + "]." + field;
  const CalibrationCovariance& c = *l.calibration_covariance;
  for (size_t k = 0; k < c.parameters.size(); ++k)
    if (c.parameters[k] == name) return std::sqrt(c.matrix(k, k));
  ADD_FAILURE() << "no " << name << " in the calibration covariance";
  return NAN;
}

TEST(EndpointTerms, CountsTheIndependentCombinations) {
  EXPECT_EQ(NumEndpointTerms(RadioLayout()), 5);
  EXPECT_EQ(NumEndpointTerms(testing_util::NominalLayout()), 3);  // 2 + 2 - 1 for 4 cables
  // Every transducer on its own anchor: as many terms as transducers.
  Layout own = testing_util::NominalLayout();
  own.anchors.push_back({"A3", Eigen::Vector3d(0, -4.5, 4)});
  own.anchors.push_back({"A4", Eigen::Vector3d(0, 4.5, 4)});
  own.transducers[1].anchor = 2;
  own.transducers[3].anchor = 3;
  EXPECT_EQ(NumEndpointTerms(own), 4);
  // The default candidates gain the endpoint lists only when asked and only
  // where they are fewer unknowns; the bearing-bias lists (each list with
  // attachments again) where every attachment reaches 3 anchors or more, as
  // the radio layout's reach 4, the nominal's 2.
  EXPECT_EQ(DefaultCalibrationCandidates(RadioLayout(), false).size(), 9u + 4u);
  EXPECT_EQ(DefaultCalibrationCandidates(RadioLayout(), true).size(), 17u + 8u);
  EXPECT_EQ(DefaultCalibrationCandidates(own, true).size(), 9u);
  CalibrationParameterSet s;
  ASSERT_TRUE(ParseCalibrationParameterSet("anchors,endpoint_zero_length,endpoint_scale", &s).ok());
  EXPECT_EQ(s.ToString(), "anchors,endpoint_zero_length,endpoint_scale");
}

// Surveyed poses: the summed zero lengths and scales come back within their
// reported standard deviations, one term is held by the gauge, and the
// covariance the layout carries has the model's rank (5 + 5 of 16).
TEST(EndpointTerms, RecoverTheSumsWithTheirCovariance) {
  const Layout nominal = RadioLayout();
  const Layout truth = RadioTruth(nominal, true);
  const auto s = SimulateSurvey(truth, SurveyOptions(), 11);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("endpoint_zero_length,endpoint_scale"));
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.parameters.size(), 10u) << r.Report();
  EXPECT_NE(r.gauge.find("M10 held at 0"), std::string::npos) << r.gauge;
  for (int i = 0; i < truth.num_transducers(); ++i) {
    const Transducer& t = truth.transducers[i];
    const Transducer& e = r.layout.transducers[i];
    const double sz = StdDev(r.layout, t.id, "zero_length");
    const double ss = StdDev(r.layout, t.id, "scale");
    EXPECT_GT(sz, 0.0);
    EXPECT_LT(sz, 0.05);
    EXPECT_LE(std::fabs(e.zero_length - t.zero_length), 4 * sz) << t.id;
    EXPECT_LE(std::fabs(e.scale - t.scale), 4 * ss) << t.id;
  }
  const Eigen::VectorXd eig =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(r.layout.calibration_covariance->matrix)
          .eigenvalues();
  ASSERT_EQ(eig.size(), 16);
  int rank = 0;
  for (int k = 0; k < eig.size(); ++k) rank += eig[k] > 1e-9 * eig.maxCoeff();
  EXPECT_EQ(rank, 10);
}

// Monte Carlo over seeds: the sums' errors over their reported standard
// deviations have an RMS near 1 (the covariance is honest), and the model
// with 5 offsets is tighter than 8 per-transducer zero lengths on the same
// readings (fewer unknowns for the same information).
TEST(EndpointTerms, SumsAreConsistentAndTighterThanPerTransducer) {
  const Layout nominal = RadioLayout();
  const Layout truth = RadioTruth(nominal, false);
  SurveyOptions so;
  so.num_poses = 60;
  double sum_sq = 0.0, sd_endpoint = 0.0, sd_own = 0.0;
  int n = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    const auto s = SimulateSurvey(truth, so, seed);
    const GeometricCalibrationResult r =
        CalibrateGeometry(nominal, s.readings, &s.truth, Solve("endpoint_zero_length"));
    const GeometricCalibrationResult own =
        CalibrateGeometry(nominal, s.readings, &s.truth, Solve("zero_length"));
    ASSERT_TRUE(r.status.ok()) << r.status.ToString();
    ASSERT_TRUE(own.status.ok()) << own.status.ToString();
    for (int i = 0; i < truth.num_transducers(); ++i) {
      const std::string& id = truth.transducers[i].id;
      const double sd = StdDev(r.layout, id, "zero_length");
      const double e = r.layout.transducers[i].zero_length - truth.transducers[i].zero_length;
      sum_sq += e * e / (sd * sd);
      sd_endpoint += sd;
      sd_own += StdDev(own.layout, id, "zero_length");
      ++n;
    }
  }
  const double rms = std::sqrt(sum_sq / n);
  EXPECT_GT(rms, 0.8);  // measured 1.00 (40 surveys x 8 sums; Monte Carlo error ~0.04)
  EXPECT_LT(rms, 1.25);
  EXPECT_LT(sd_endpoint, 0.9 * sd_own);  // measured 0.79
}

// Both a term per transducer and a term per end: they trade off, refused.
TEST(EndpointTerms, RefusesBothModelsAtOnce) {
  const Layout nominal = RadioLayout();
  const auto s = SimulateSurvey(RadioTruth(nominal, false), SurveyOptions(), 5);
  const GeometricCalibrationResult r = CalibrateGeometry(
      nominal, s.readings, &s.truth, Solve("zero_length,endpoint_zero_length"));
  EXPECT_EQ(r.status.code(), StatusCode::kNotIdentifiable) << r.status.ToString();
  EXPECT_TRUE(r.parameters.empty());
}

// Self-calibration: the endpoint gauge joins the frame's.
TEST(EndpointTerms, SelfCalibrationWithAnchors) {
  const Layout nominal = RadioLayout();
  Layout truth = RadioTruth(nominal, false);
  truth.anchors[2].xyz_local += Eigen::Vector3d(0.3, -0.2, 0);
  const auto s = SimulateSurvey(truth, SurveyOptions(), 21);
  GeometricCalibrationOptions o = Solve("anchors,endpoint_zero_length");
  o.max_std_dev_sigmas = std::numeric_limits<double>::infinity();  // consistency, not acceptance
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, nullptr, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_NE(r.gauge.find("local frame"), std::string::npos) << r.gauge;
  EXPECT_NE(r.gauge.find("held at 0"), std::string::npos) << r.gauge;
  for (int i = 0; i < truth.num_transducers(); ++i) {
    const std::string& id = truth.transducers[i].id;
    EXPECT_LE(std::fabs(r.layout.transducers[i].zero_length - truth.transducers[i].zero_length),
              4 * StdDev(r.layout, id, "zero_length"))
        << id;
  }
}

// --solve=auto with the endpoint lists: when the installation is a sum of
// end terms, the endpoint model predicts held-out blocks at least as well
// as the per-transducer one with more unknowns, and is chosen.
TEST(EndpointTerms, ModelChoicePrefersTheEndpointModelWhenItIsTheTruth) {
  const Layout nominal = RadioLayout();
  const Layout truth = RadioTruth(nominal, true);
  SurveyOptions so;
  so.num_poses = 150;
  so.path = true;
  const auto s = SimulateSurvey(truth, so, 3);
  GeometricCalibrationOptions o;
  o.solve_auto = true;
  o.endpoint_candidates = true;
  const GeometricCalibrationResult r = CalibrateGeometry(nominal, s.readings, &s.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_EQ(r.candidates.size(), 17u + 8u);  // and the bearing-bias lists (4 anchors each)
  std::string chosen;
  for (const CandidateScore& c : r.candidates)
    if (c.chosen) chosen = c.solve;
  EXPECT_NE(chosen.find("endpoint_zero_length"), std::string::npos) << r.Report();
}

}  // namespace
}  // namespace wirepose
