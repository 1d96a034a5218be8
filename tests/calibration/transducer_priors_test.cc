// Transducer priors from a layout calibrated elsewhere (ApplyTransducerPriors,
// wirepose_calibrate --transducer_priors): values and standard deviations
// copied exactly, refusals that leave the layout alone, and what they are
// for: a bench survey over the whole workspace carries the scales into a
// calibration whose own survey covers a corner.
#include "calibration/transducer_priors.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "calibration/geometric_calibration.h"
#include "tests/calibration/calibration_result.h"
#include "tests/calibration/simulated_survey.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::CornerSurvey;
using testing_util::CrosscutSurvey;
using testing_util::FindParameter;
using testing_util::InstalledOffNominal;
using testing_util::SimulateSurvey;
using testing_util::SolveWithoutLimit;

Layout EightCables() {
  return testing_util::FourAnchorEightCableLayout(testing_util::NominalLayout());
}

// The covariance diagonal entry of one layout number, read by name.
double Variance(const Layout& l, const std::string& name) {
  const CalibrationCovariance& c = *l.calibration_covariance;
  const auto it = std::find(c.parameters.begin(), c.parameters.end(), name);
  EXPECT_NE(it, c.parameters.end()) << name;
  if (it == c.parameters.end()) return NAN;
  const auto k = it - c.parameters.begin();
  return c.matrix(k, k);
}

GeometricCalibrationResult BenchCalibration(const Layout& truth, unsigned seed) {
  const auto bench = SimulateSurvey(truth, CrosscutSurvey(), seed);
  return CalibrateGeometry(EightCables(), bench.readings, &bench.truth,
                           SolveWithoutLimit("zero_length,scale"));
}

TEST(TransducerPriors, CopiesValuesAndStandardDeviations) {
  const GeometricCalibrationResult bench = BenchCalibration(InstalledOffNominal(EightCables()), 1);
  ASSERT_TRUE(bench.status.ok()) << bench.status.ToString();
  ASSERT_TRUE(bench.layout.calibration_covariance.has_value());
  const Layout nominal = EightCables();
  Layout layout = nominal;
  TransducerPriorsSummary summary;
  ASSERT_TRUE(ApplyTransducerPriors(bench.layout, "bench.json", &layout, &summary).ok());
  EXPECT_EQ(summary.zero_length_priors, 8);
  EXPECT_EQ(summary.scale_priors, 8);
  EXPECT_EQ(summary.values_only, 0);
  // The inflation, computed here from the covariance's 16 x 16 block of the
  // transducer terms: sqrt of its correlation matrix's largest eigenvalue.
  const CalibrationCovariance& cov = *bench.layout.calibration_covariance;
  std::vector<int> rows;
  for (size_t k = 0; k < cov.parameters.size(); ++k)
    if (cov.parameters[k].rfind("transducers[", 0) == 0) rows.push_back(static_cast<int>(k));
  ASSERT_EQ(rows.size(), 16u);
  Eigen::MatrixXd corr(16, 16);
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j)
      corr(i, j) = cov.matrix(rows[i], rows[j]) /
                   std::sqrt(cov.matrix(rows[i], rows[i]) * cov.matrix(rows[j], rows[j]));
  const double inflation =
      std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(corr).eigenvalues().maxCoeff());
  EXPECT_GT(inflation, 1.05);  // a zero length and its scale are correlated
  EXPECT_NEAR(summary.inflation, inflation, 1e-9);
  char want[160];
  std::snprintf(want, sizeof want,
                "8 zero lengths and 8 scales with priors (std devs x %.3f for their correlation), "
                "0 values without",
                inflation);
  EXPECT_EQ(summary.ToString(), want);
  // The inflated priors claim no more than the covariance in any direction:
  // diag(sigma^2) - Cov is positive semi-definite.
  Eigen::MatrixXd gap(16, 16);
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j) gap(i, j) = -cov.matrix(rows[i], rows[j]);
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    for (int k = 0; k < 16; ++k) {
      if (cov.parameters[rows[k]] == "transducers[" + t.id + "].zero_length")
        gap(k, k) += *t.zero_length_sigma * *t.zero_length_sigma;
      if (cov.parameters[rows[k]] == "transducers[" + t.id + "].scale")
        gap(k, k) += *t.scale_sigma * *t.scale_sigma;
    }
  }
  const Eigen::VectorXd scale_back = gap.diagonal().cwiseAbs().cwiseSqrt().cwiseInverse();
  EXPECT_GT((scale_back.asDiagonal() * gap * scale_back.asDiagonal())
                .selfadjointView<Eigen::Lower>()
                .eigenvalues()
                .minCoeff(),
            -1e-9);
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    const Transducer& b = bench.layout.transducers[i];
    EXPECT_EQ(t.zero_length, b.zero_length);
    EXPECT_EQ(t.scale, b.scale);
    ASSERT_TRUE(t.zero_length_sigma && t.scale_sigma);
    EXPECT_NEAR(
        *t.zero_length_sigma,
        inflation * std::sqrt(Variance(bench.layout, "transducers[" + t.id + "].zero_length")),
        1e-12);
    EXPECT_NEAR(*t.scale_sigma,
                inflation * std::sqrt(Variance(bench.layout, "transducers[" + t.id + "].scale")),
                1e-12);
    // The std devs the bench calibration reported, times the inflation.
    EXPECT_NEAR(*t.scale_sigma, inflation * FindParameter(bench, t.id + ".scale")->std_dev, 1e-12);
    EXPECT_NEAR(*t.zero_length_sigma,
                inflation * FindParameter(bench, t.id + ".zero_length")->std_dev, 1e-12);
    // Nothing but the two terms: the sigma stays the layout's.
    EXPECT_EQ(t.sigma, nominal.transducers[i].sigma);
  }
  for (size_t a = 0; a < layout.anchors.size(); ++a)
    EXPECT_EQ(layout.anchors[a].xyz_local, nominal.anchors[a].xyz_local);
  EXPECT_FALSE(layout.calibration_covariance.has_value());

  // The scales alone.
  Layout scales_only = nominal;
  TransducerPriorTerms terms;
  ASSERT_TRUE(ParseTransducerPriorTerms("scale", &terms).ok());
  EXPECT_FALSE(terms.zero_length);
  EXPECT_TRUE(terms.scale);
  ASSERT_TRUE(
      ApplyTransducerPriors(bench.layout, "bench.json", &scales_only, &summary, terms).ok());
  EXPECT_EQ(summary.zero_length_priors, 0);
  EXPECT_EQ(summary.scale_priors, 8);
  EXPECT_EQ(summary.values_only, 0);
  EXPECT_EQ(TransducerPriorTermsToString(terms), "scale");
  EXPECT_GE(summary.inflation, 1.0);
  // A principal block's largest eigenvalue is at most the whole matrix's
  // (Cauchy interlacing).
  EXPECT_LE(summary.inflation, inflation + 1e-12);
  for (int i = 0; i < scales_only.num_transducers(); ++i) {
    EXPECT_EQ(scales_only.transducers[i].zero_length, nominal.transducers[i].zero_length);
    EXPECT_FALSE(scales_only.transducers[i].zero_length_sigma.has_value());
    EXPECT_EQ(scales_only.transducers[i].scale, bench.layout.transducers[i].scale);
  }

  // A layout without covariance: values, and its own priors where it has them.
  Layout plain = nominal;
  plain.transducers[0].scale = 1.002;
  plain.transducers[0].scale_sigma = 0.001;
  Layout from_plain = nominal;
  ASSERT_TRUE(ApplyTransducerPriors(plain, "plain.json", &from_plain, &summary).ok());
  EXPECT_EQ(from_plain.transducers[0].scale, 1.002);
  EXPECT_EQ(from_plain.transducers[0].scale_sigma, 0.001);
  EXPECT_EQ(summary.scale_priors, 1);
  EXPECT_EQ(summary.values_only, 15);
  EXPECT_EQ(summary.inflation, 1.0);
}

TEST(TransducerPriors, RefusalsLeaveTheLayoutUnchanged) {
  const GeometricCalibrationResult bench = BenchCalibration(InstalledOffNominal(EightCables()), 2);
  ASSERT_TRUE(bench.status.ok()) << bench.status.ToString();
  const Layout nominal = EightCables();
  auto refused = [&](const Layout& elsewhere, const std::string& want) {
    Layout layout = nominal;
    TransducerPriorsSummary summary;
    const Status s = ApplyTransducerPriors(elsewhere, "e.json", &layout, &summary);
    EXPECT_FALSE(s.ok()) << want;
    EXPECT_NE(s.message().find("e.json"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find(want), std::string::npos) << s.message();
    for (int i = 0; i < layout.num_transducers(); ++i) {
      EXPECT_EQ(layout.transducers[i].zero_length, nominal.transducers[i].zero_length);
      EXPECT_FALSE(layout.transducers[i].scale_sigma.has_value());
    }
  };
  Layout inches = bench.layout;
  inches.units = LengthUnit::kInches;
  refused(inches, "units in");
  Layout missing = bench.layout;
  missing.calibration_covariance.reset();  // its names would no longer resolve
  missing.transducers.pop_back();
  refused(missing, "no transducer 'T8'");
  Layout rewired = bench.layout;
  rewired.transducers[0].anchor = 1;  // T1 on the other anchor
  refused(rewired, "transducer 'T1' joins");
  // A zero variance (its row and column zero) passes the layout rules but is
  // no prior; a negative or NaN one breaks the rules (the covariance must be
  // finite and positive semi-definite) and is refused by them.
  for (double bad : {0.0, -1e-6, std::numeric_limits<double>::quiet_NaN()}) {
    Layout broken = bench.layout;
    CalibrationCovariance& c = *broken.calibration_covariance;
    const auto k = std::find(c.parameters.begin(), c.parameters.end(), "transducers[T3].scale") -
                   c.parameters.begin();
    ASSERT_LT(static_cast<size_t>(k), c.parameters.size());
    if (bad == 0.0) {  // its whole row and column: still positive semi-definite
      c.matrix.row(k).setZero();
      c.matrix.col(k).setZero();
    }
    c.matrix(k, k) = bad;
    refused(broken, bad == 0.0 ? "transducers[T3].scale has variance" : "calibration_covariance");
  }
  // A prior the layout rules refuse (a scale's sigma must stay below 0.5).
  Layout loose = nominal;
  loose.transducers[4].scale_sigma = 0.7;
  refused(loose, "scale_sigma");

  TransducerPriorTerms terms;
  EXPECT_TRUE(ParseTransducerPriorTerms("scale,zero_length", &terms).ok());
  EXPECT_TRUE(terms.zero_length && terms.scale);
  EXPECT_EQ(TransducerPriorTermsToString(terms), "zero_length,scale");
  EXPECT_FALSE(ParseTransducerPriorTerms("anchors", &terms).ok());
  EXPECT_FALSE(ParseTransducerPriorTerms("", &terms).ok());
  EXPECT_FALSE(ParseTransducerPriorTerms("scale,", &terms).ok());
}

// What they are for. Over 12 installations: a bench survey over the whole
// crosscut, then the field survey in its first 5 ft. With the bench's priors
// every scale's standard deviation is below both the corner's alone and the
// bench's prior (two independent measurements), the scales' errors are
// consistent with it (not overconfident: the priors' inflation), smaller than the corner's alone,
// and the corner's calibration passes the std-dev limit that refuses it alone.
TEST(TransducerPriors, ABenchSurveyCarriesTheScalesBeyondTheCorner) {
  const Layout nominal = EightCables();
  const Layout truth = InstalledOffNominal(nominal);
  double sum_sq = 0.0, err_alone_sq = 0.0, err_with_sq = 0.0, ratio_max = 0.0;
  int n = 0, refused_alone = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const GeometricCalibrationResult bench = BenchCalibration(truth, seed);
    ASSERT_TRUE(bench.status.ok()) << bench.status.ToString();
    const auto corner = SimulateSurvey(truth, CornerSurvey(), 100 + seed);
    Layout with_priors = nominal;
    ASSERT_TRUE(ApplyTransducerPriors(bench.layout, "bench", &with_priors, nullptr).ok());
    const GeometricCalibrationOptions o = SolveWithoutLimit("zero_length,scale");
    const GeometricCalibrationResult a =
        CalibrateGeometry(nominal, corner.readings, &corner.truth, o);
    const GeometricCalibrationResult b =
        CalibrateGeometry(with_priors, corner.readings, &corner.truth, o);
    ASSERT_TRUE(a.status.ok()) << a.status.ToString();
    ASSERT_TRUE(b.status.ok()) << b.status.ToString();
    for (int i = 0; i < truth.num_transducers(); ++i) {
      const std::string name = truth.transducers[i].id + ".scale";
      const double sd_a = FindParameter(a, name)->std_dev, sd_b = FindParameter(b, name)->std_dev;
      const double sd_bench = *with_priors.transducers[i].scale_sigma;
      ratio_max = std::max(ratio_max, sd_b / std::min(sd_a, sd_bench));
      const double e_b = FindParameter(b, name)->value - truth.transducers[i].scale;
      const double e_a = FindParameter(a, name)->value - truth.transducers[i].scale;
      sum_sq += e_b * e_b / (sd_b * sd_b);
      err_with_sq += e_b * e_b;
      err_alone_sq += e_a * e_a;
      ++n;
    }
    // The library's default std-dev limit (3 x the median sigma, as a length
    // over each cable's range).
    GeometricCalibrationOptions limited = o;
    limited.max_std_dev_sigmas = GeometricCalibrationOptions().max_std_dev_sigmas;
    refused_alone +=
        !CalibrateGeometry(nominal, corner.readings, &corner.truth, limited).status.ok();
    const GeometricCalibrationResult c =
        CalibrateGeometry(with_priors, corner.readings, &corner.truth, limited);
    EXPECT_TRUE(c.status.ok()) << c.status.ToString();
  }
  const double rms = std::sqrt(sum_sq / n);
  std::printf(
      "sd ratio max %.3f, normalised rms %.3f, scale error rms %.2e with, %.2e alone, "
      "%d of 12 refused alone\n",
      ratio_max, rms, std::sqrt(err_with_sq / n), std::sqrt(err_alone_sq / n), refused_alone);
  // Measured (seeded, so the same every run): ratio max 0.93, normalised RMS
  // 0.91 over 96 scales, 1.26 without the inflation. Conservative priors give
  // at most 1 in expectation; the bounds allow 3 x the Monte Carlo error of
  // an RMS of 96 (about 0.07) around [0.8, 1], and the upper one fails the
  // uninflated priors. Scale errors 2.3e-4 with the priors, 2.1e-3 alone.
  EXPECT_LT(ratio_max, 1.0);
  EXPECT_GT(rms, 0.6);
  EXPECT_LT(rms, 1.2);
  EXPECT_LT(err_with_sq, 0.5 * err_alone_sq);
  EXPECT_EQ(refused_alone, 12);
}

}  // namespace
}  // namespace wirepose
