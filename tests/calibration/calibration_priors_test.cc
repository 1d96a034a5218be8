// Geometric calibration with survey priors, considered parameters, the
// std-dev limit, the variance-factor rule, correlated errors, the calibrated
// layout's region and covariance, and the sigma and height options.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "calibration/geometric_calibration.h"
#include "estimator/calibration_uncertainty.h"
#include "tests/calibration/calibration_result.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SimulateSurvey;
using testing_util::SurveyOptions;

GeometricCalibrationOptions Solve(const std::string& list) {
  GeometricCalibrationOptions o;
  EXPECT_TRUE(ParseCalibrationParameterSet(list, &o.solve).ok());
  return o;
}

const CalibratedParameter* Find(const GeometricCalibrationResult& r, const std::string& name) {
  return testing_util::FindParameter(r, name);
}

// A prior on a zero length and the data's own estimate combine as two
// independent measurements of one number: inverse-variance weighting.
TEST(CalibrationPriors, ZeroLengthPriorCombinesWithTheData) {
  Layout truth = testing_util::NominalLayout();
  truth.transducers[2].zero_length = 0.005;  // the survey says 0 +- 0.004
  SurveyOptions so;
  so.num_poses = 40;
  const auto s = SimulateSurvey(truth, so, 3);
  GeometricCalibrationOptions o = Solve("zero_length");
  o.correlated_errors = false;
  o.scale_covariance_by_fit = false;
  const Layout initial = testing_util::NominalLayout();  // zero lengths 0
  const GeometricCalibrationResult data_only = CalibrateGeometry(initial, s.readings, &s.truth, o);
  ASSERT_TRUE(data_only.status.ok()) << data_only.status.ToString();
  Layout with_prior = initial;
  with_prior.transducers[2].zero_length_sigma = 0.004;
  const GeometricCalibrationResult both = CalibrateGeometry(with_prior, s.readings, &s.truth, o);
  ASSERT_TRUE(both.status.ok()) << both.status.ToString();
  const CalibratedParameter* d = Find(data_only, "T3.zero_length");
  const CalibratedParameter* b = Find(both, "T3.zero_length");
  ASSERT_TRUE(d && b);
  const double wd = 1 / (d->std_dev * d->std_dev), wp = 1 / (0.004 * 0.004);
  EXPECT_NEAR(b->std_dev, 1 / std::sqrt(wd + wp), 1e-6);
  EXPECT_NEAR(b->value, (wd * d->value + wp * 0.0) / (wd + wp), 1e-5);
  EXPECT_EQ(b->prior_sigma, 0.004);
  EXPECT_EQ(both.num_priors, 1);
  // The other zero lengths are untouched by the prior.
  EXPECT_NEAR(Find(both, "T1.zero_length")->value, Find(data_only, "T1.zero_length")->value, 1e-6);
}

// A survey prior the data contradict (75 of its sigmas away) is refused,
// naming it: it would otherwise win and turn the cable's readings into
// outliers.
TEST(CalibrationPriors, ContradictedPriorIsRefused) {
  Layout truth = testing_util::NominalLayout();
  truth.transducers[2].zero_length = 0.3;
  SurveyOptions so;
  so.num_poses = 40;
  const auto s = SimulateSurvey(truth, so, 3);
  Layout initial = testing_util::NominalLayout();
  initial.transducers[2].zero_length_sigma = 0.004;
  const GeometricCalibrationResult r =
      CalibrateGeometry(initial, s.readings, &s.truth, Solve("zero_length"));
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument) << r.status.ToString();
  EXPECT_NE(r.status.message().find("the data contradict the survey prior of T3.zero_length"),
            std::string::npos)
      << r.status.message();
}

// A prior sigma of 0 holds the number: it is not solved even if listed.
TEST(CalibrationPriors, ZeroSigmaHoldsTheNumber) {
  Layout initial = testing_util::NominalLayout();
  initial.transducers[0].zero_length_sigma = 0.0;
  Layout truth = initial;
  truth.transducers[1].zero_length = 0.2;
  const auto s = SimulateSurvey(truth, SurveyOptions(), 5);
  const GeometricCalibrationResult r =
      CalibrateGeometry(initial, s.readings, &s.truth, Solve("zero_length"));
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_EQ(r.parameters.size(), 3u);
  for (const CalibratedParameter& p : r.parameters) EXPECT_NE(p.name, "T1.zero_length");
  EXPECT_EQ(r.layout.transducers[0].zero_length, 0.0);
}

// Anchors surveyed to 0.05 ft but not solved: the zero lengths absorb the
// anchors' error, and their std devs must say so (considered parameters).
// Over 40 surveys with the true anchors drawn from the prior, the zero
// lengths' errors over their std devs have RMS ~1; without the anchors' prior
// (the same layout, the anchors taken as exact) they are several times
// larger.
TEST(CalibrationPriors, ConsideredPriorsMakeTheStdDevsHonest) {
  std::mt19937 rng(17);
  std::normal_distribution<double> n01(0, 1);
  double sum_with = 0, sum_without = 0;
  int n = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Layout surveyed = testing_util::NominalLayout();
    for (Anchor& a : surveyed.anchors) a.xyz_sigma = Eigen::Vector3d(0.05, 0.05, 0.05);
    Layout truth = surveyed;
    for (Anchor& a : truth.anchors)
      a.xyz_local += Eigen::Vector3d(0.05 * n01(rng), 0.05 * n01(rng), 0.05 * n01(rng));
    SurveyOptions so;
    so.num_poses = 60;
    const auto s = SimulateSurvey(truth, so, 100 + trial);
    GeometricCalibrationOptions o = Solve("zero_length");
    o.correlated_errors = false;
    const GeometricCalibrationResult with = CalibrateGeometry(surveyed, s.readings, &s.truth, o);
    Layout exact = surveyed;
    for (Anchor& a : exact.anchors) a.xyz_sigma.reset();
    const GeometricCalibrationResult without = CalibrateGeometry(exact, s.readings, &s.truth, o);
    ASSERT_TRUE(with.status.ok()) << with.status.ToString();
    ASSERT_TRUE(without.status.ok()) << without.status.ToString();
    // The true zero lengths are 0; the estimates absorb the anchors' survey
    // error, which only the considered covariance accounts for.
    for (int i = 0; i < 4; ++i) {
      const std::string name = "T" + std::to_string(i + 1) + ".zero_length";
      const CalibratedParameter* pw = Find(with, name);
      const CalibratedParameter* po = Find(without, name);
      ASSERT_TRUE(pw && po);
      sum_with += (pw->value / pw->std_dev) * (pw->value / pw->std_dev);
      sum_without += (po->value / po->std_dev) * (po->value / po->std_dev);
      ++n;
    }
    // The covariance in the calibrated layout carries the anchors too.
    ASSERT_TRUE(with.layout.calibration_covariance.has_value());
    const CalibrationCovariance& c = *with.layout.calibration_covariance;
    int anchors = 0;
    for (size_t k = 0; k < c.parameters.size(); ++k)
      if (c.parameters[k].rfind("anchors[", 0) == 0) {
        ++anchors;
        EXPECT_DOUBLE_EQ(c.matrix(k, k), 0.05 * 0.05) << c.parameters[k];
      }
    EXPECT_EQ(anchors, 6);
  }
  const double rms_with = std::sqrt(sum_with / n), rms_without = std::sqrt(sum_without / n);
  EXPECT_GT(rms_with, 0.7);
  EXPECT_LT(rms_with, 1.35);
  EXPECT_GT(rms_without, 2.0 * rms_with) << rms_without;
}

// Self-calibration with anchors surveyed: the priors fix the local frame, no
// anchor is held by the gauge.
TEST(CalibrationPriors, PriorsFixTheSelfCalibrationFrame) {
  Layout surveyed = testing_util::NominalLayout();
  for (Anchor& a : surveyed.anchors) a.xyz_sigma = Eigen::Vector3d(0.02, 0.02, 0.0);
  Layout truth = surveyed;
  truth.anchors[0].xyz_local += Eigen::Vector3d(0.02, -0.01, 0);
  truth.anchors[1].xyz_local += Eigen::Vector3d(-0.01, 0.015, 0);
  SurveyOptions so;
  so.num_poses = 200;
  const auto s = SimulateSurvey(truth, so, 21);
  GeometricCalibrationOptions o = Solve("anchors,zero_length");
  o.max_std_dev_sigmas = std::numeric_limits<double>::infinity();
  const GeometricCalibrationResult r = CalibrateGeometry(surveyed, s.readings, nullptr, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_NE(r.gauge.find("fixed by the survey priors of 2 points"), std::string::npos) << r.gauge;
  EXPECT_NE(Find(r, "A1.x"), nullptr);  // solved, not held
  for (const char* name : {"A1.x", "A1.y", "A2.x", "A2.y"}) {
    const CalibratedParameter* p = Find(r, name);
    ASSERT_TRUE(p);
    EXPECT_LE(p->std_dev, 0.02 * 1.0001) << name;  // never looser than the survey
  }
}

// Issue 17: a self-calibration whose std devs are several reading sigmas
// (here 0.1-0.2 ft against 0.0208 ft) is refused by default, naming the
// parameters, with poses that would help; it was accepted before (the limit
// was 5 pct of the range, 3.1 ft).
TEST(CalibrationPriors, RefusesStdDevsBeyondTheLimit) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  truth.anchors[1].xyz_local.y() += 0.25;
  for (int i = 0; i < 4; ++i) truth.transducers[i].zero_length = 0.1 * i;
  SurveyOptions so;
  so.num_poses = 250;
  const auto s = SimulateSurvey(truth, so, 11);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, nullptr, Solve("anchors,attachments,zero_length"));
  EXPECT_EQ(r.status.code(), StatusCode::kNotIdentifiable) << r.status.ToString();
  EXPECT_TRUE(r.parameters.empty());
  EXPECT_NE(r.status.message().find("standard deviations above their limits"), std::string::npos)
      << r.status.message();
  EXPECT_NE(r.status.message().find("T1.zero_length +-"), std::string::npos);
  EXPECT_NE(r.status.message().find("limit 0.0624"), std::string::npos);  // 3 x 0.0208 ft
  EXPECT_FALSE(r.suggested_poses.empty());
  // Zero-length priors of 0.1 ft (a tape measure) make the same data acceptable:
  // the limit is then the prior.
  Layout surveyed = nominal;
  for (Transducer& t : surveyed.transducers) t.zero_length_sigma = 0.3;
  const GeometricCalibrationResult ok =
      CalibrateGeometry(surveyed, s.readings, nullptr, Solve("anchors,attachments,zero_length"));
  EXPECT_TRUE(ok.status.ok()) << ok.status.ToString();
  for (const CalibratedParameter& p : ok.parameters) EXPECT_LE(p.std_dev, p.limit) << p.name;
}

// Issue 17: the variance factor may inflate the std devs, never shrink them
// below the a priori model. Readings twice as good as the layout says
// (variance factor ~0.25) keep the a priori std devs (they were halved
// before); readings twice as bad double them.
TEST(CalibrationPriors, VarianceFactorInflatesNeverShrinks) {
  const Layout layout = testing_util::NominalLayout();
  for (double factor : {0.5, 2.0}) {
    SurveyOptions so;
    so.noise_factor = factor;
    so.num_poses = 200;
    const auto s = SimulateSurvey(layout, so, 23);
    GeometricCalibrationOptions o = Solve("anchors,zero_length");
    o.correlated_errors = false;
    const GeometricCalibrationResult fit = CalibrateGeometry(layout, s.readings, &s.truth, o);
    o.scale_covariance_by_fit = false;
    const GeometricCalibrationResult apriori = CalibrateGeometry(layout, s.readings, &s.truth, o);
    ASSERT_TRUE(fit.status.ok() && apriori.status.ok()) << fit.status.ToString();
    EXPECT_NEAR(fit.variance_factor, factor * factor, 0.15 * factor * factor);
    EXPECT_EQ(fit.covariance_scale, factor < 1 ? 1.0 : fit.variance_factor);
    for (size_t k = 0; k < fit.parameters.size(); ++k) {
      const double ratio = fit.parameters[k].std_dev / apriori.parameters[k].std_dev;
      if (factor < 1)
        EXPECT_DOUBLE_EQ(ratio, 1.0) << fit.parameters[k].name;
      else
        EXPECT_NEAR(ratio, 2.0, 0.2) << fit.parameters[k].name;
    }
  }
}

// Errors correlated from row to row (AR(1), rho = 0.95: integrated
// autocorrelation time (1 + rho) / (1 - rho) = 39 rows) carry ~1/39 of the
// information of white ones: the calibration sees it and its std devs grow
// by ~sqrt(39); white errors give tau = 1.
TEST(CalibrationPriors, CorrelatedErrorsWeighLess) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  for (int i = 0; i < 4; ++i) truth.transducers[i].zero_length = 0.05 * i;
  SurveyOptions so;
  so.num_poses = 1500;
  so.path = true;
  const auto white = SimulateSurvey(truth, so, 29);
  so.ar1 = 0.95;
  const auto red = SimulateSurvey(truth, so, 29);
  GeometricCalibrationOptions o = Solve("zero_length");
  const GeometricCalibrationResult rw = CalibrateGeometry(nominal, white.readings, &white.truth, o);
  const GeometricCalibrationResult rr = CalibrateGeometry(nominal, red.readings, &red.truth, o);
  ASSERT_TRUE(rw.status.ok() && rr.status.ok()) << rr.status.ToString();
  EXPECT_EQ(rw.correlation_rows, 1.0);
  EXPECT_GT(rr.correlation_rows, 39 * 0.6);
  EXPECT_LT(rr.correlation_rows, 39 * 1.5);
  for (size_t k = 0; k < rr.parameters.size(); ++k) {
    const double ratio = rr.parameters[k].std_dev / rw.parameters[k].std_dev;
    EXPECT_GT(ratio, std::sqrt(39.0) * 0.7) << rr.parameters[k].name;
    EXPECT_LT(ratio, std::sqrt(39.0) * 1.4) << rr.parameters[k].name;
  }
}

TEST(CalibrationPriors, CalibratedLayoutCarriesRegionAndCovariance) {
  const Layout nominal = testing_util::NominalLayout();
  Layout truth = nominal;
  truth.anchors[1].xyz_local += Eigen::Vector3d(-0.1, 0.2, 0);
  truth.transducers[0].zero_length = 0.2;
  SurveyOptions so;
  so.x_min = 12;
  so.x_max = 20;
  so.h_min_deg = -10;
  so.h_max_deg = 25;
  const auto s = SimulateSurvey(truth, so, 31);
  const GeometricCalibrationResult r =
      CalibrateGeometry(nominal, s.readings, &s.truth, Solve("anchors,zero_length"));
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  ASSERT_TRUE(r.layout.calibration_region.has_value());
  const CalibrationRegion& region = *r.layout.calibration_region;
  EXPECT_EQ(region.num_poses, 150);
  for (const Pose2& p : s.truth.poses)
    EXPECT_FALSE(OutsideCalibrationRegion(region, p, 1e-9, 1e-9));
  EXPECT_TRUE(OutsideCalibrationRegion(region, Pose2(30, 0, 0)));
  EXPECT_TRUE(OutsideCalibrationRegion(region, Pose2(16, 0, DegToRad(60))));
  EXPECT_GE(region.heading_from_deg, -10.0);
  EXPECT_LE(region.heading_to_deg, 25.0);
  EXPECT_GT(region.heading_to_deg - region.heading_from_deg, 30.0);
  // The covariance: every solved number, its std dev squared on the diagonal.
  ASSERT_TRUE(r.layout.calibration_covariance.has_value());
  const CalibrationCovariance& c = *r.layout.calibration_covariance;
  ASSERT_EQ(c.parameters.size(), r.parameters.size());
  for (size_t k = 0; k < c.parameters.size(); ++k) {
    // "A1.x" <-> "anchors[A1].x", "T1.zero_length" <-> "transducers[T1].zero_length".
    const std::string& name = r.parameters[k].name;
    const std::string id = name.substr(0, name.find('.')), field = name.substr(name.find('.'));
    const std::string list = id[0] == 'A' ? "anchors" : "transducers";
    EXPECT_EQ(c.parameters[k], list + "[" + id + "]" + field);
    EXPECT_NEAR(std::sqrt(c.matrix(k, k)), r.parameters[k].std_dev,
                1e-12 + 1e-9 * r.parameters[k].std_dev);
  }
  // It survives the file.
  Layout again;
  ASSERT_TRUE(ParseLayoutJson(LayoutToJson(r.layout), "cal.json", &again).ok());
  EXPECT_EQ(again.calibration_covariance->matrix, c.matrix);
}

TEST(CalibrationPriors, SigmaFromTheCalibrationRows) {
  const Layout layout = testing_util::NominalLayout();
  SurveyOptions so;
  so.noise_factor = 2.0;
  so.num_poses = 300;
  const auto s = SimulateSurvey(layout, so, 37);
  GeometricCalibrationOptions o = Solve("zero_length");
  o.estimate_sigma = true;
  const GeometricCalibrationResult r = CalibrateGeometry(layout, s.readings, &s.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_NEAR(r.sigma_factor, 2.0, 0.15);
  for (const Transducer& t : r.layout.transducers)
    EXPECT_NEAR(t.sigma, 0.0208 * r.sigma_factor, 1e-12);
  EXPECT_NEAR(r.variance_factor, 1.0, 0.02);  // in the new sigmas
}

TEST(CalibrationPriors, MachineHeightFromTheTruth) {
  Layout body = testing_util::NominalLayout();
  for (Attachment& a : body.attachments) a.xyz_machine.z() -= 3.0;  // 0.5: the body frame
  const Layout truth = testing_util::NominalLayout();               // attachments at 3.5
  SurveyOptions so;
  so.truth_z = 3.0;  // the machine frame's height
  const auto s = SimulateSurvey(truth, so, 41);
  GeometricCalibrationOptions o = Solve("zero_length");
  o.height_from_truth = true;
  const GeometricCalibrationResult r = CalibrateGeometry(body, s.readings, &s.truth, o);
  ASSERT_TRUE(r.status.ok()) << r.status.ToString();
  EXPECT_DOUBLE_EQ(r.machine_height, 3.0);
  EXPECT_DOUBLE_EQ(r.layout.attachments[0].xyz_machine.z(), 3.5);
  for (const CalibratedParameter& p : r.parameters) EXPECT_LE(std::fabs(p.value), 4 * p.std_dev);
  // No z column: refused with a clear message.
  auto no_z = s;
  no_z.truth.z.clear();
  const GeometricCalibrationResult refused = CalibrateGeometry(body, no_z.readings, &no_z.truth, o);
  EXPECT_NE(refused.status.message().find("no z column"), std::string::npos)
      << refused.status.ToString();
}

}  // namespace
}  // namespace wirepose
