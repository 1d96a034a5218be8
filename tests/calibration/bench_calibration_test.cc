#include "calibration/bench_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SourcePath;

const char kAppendixA[] = "data/calibration/ic9254_appendix_a.csv";

// Appendix B, as printed: offset (V), slope (V/in), "+-" (in), maximum error
// (in).
struct PrintedEquation {
  double offset_v, slope_v_per_in, plus_minus_in, max_error_in;
  double offset_digits, slope_digits,
      max_error_digits;  // half a unit of the last digit
};
const PrintedEquation kAppendixB[5] = {
    {0.03460, 0.012947, 0.89625, 0.239444, 0.5e-5, 0.5e-6, 0.5e-6},
    {0.02820, 0.012970, 1.014279, 0.223591, 0.5e-5, 0.5e-6, 0.5e-6},
    {0.03080, 0.012948, 1.120895, 0.35526, 0.5e-5, 0.5e-6, 0.5e-5},
    {0.02780, 0.012992, 3.201727, 0.246305, 0.5e-5, 0.5e-6, 0.5e-6},
    {0.02580, 0.012940, 2.772926, 0.030911, 0.5e-5, 0.5e-6, 0.5e-6},
};

BenchCalibration Fit(const BenchOptions& options) {
  BenchData data;
  Status s = LoadBenchCsv(SourcePath(kAppendixA), options, &data);
  EXPECT_TRUE(s.ok()) << s.ToString();
  BenchCalibration cal;
  s = FitBenchCalibration(data, &cal);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return cal;
}

BenchOptions Step3At375() {
  BenchOptions o;
  o.step_travel_overrides[3] = 375.0;
  return o;
}

TEST(BenchCalibration, TranscriptionHasFiveTransducersOfFiveSteps) {
  BenchData data;
  ASSERT_TRUE(LoadBenchCsv(SourcePath(kAppendixA), BenchOptions(), &data).ok());
  EXPECT_EQ(data.units, LengthUnit::kInches);
  ASSERT_EQ(data.transducer_ids.size(), 5u);
  EXPECT_EQ(data.points.size(), 25u);
  // Appendix A, transducer 4 step 4 (the one output above its ideal).
  const BenchPoint& p = data.points[18];
  EXPECT_EQ(p.transducer, "4");
  EXPECT_EQ(p.step, 4);
  EXPECT_DOUBLE_EQ(p.travel, 562.5);
  EXPECT_DOUBLE_EQ(p.volts, 7.339);
  EXPECT_DOUBLE_EQ(p.ideal_v, 7.336);
  EXPECT_DOUBLE_EQ(p.delta_mv, 3.0);
}

// The ideal column is the endpoint line; at the printed step-3 travel 357.00
// it is off by ~0.23 V in every transducer, and implies 375 (= 750 / 2).
// Every printed delta equals |ideal - output| (docs/CALIBRATION.md).
TEST(BenchCalibration, CrossChecksFlagStep3TravelOnly) {
  BenchData data;
  ASSERT_TRUE(LoadBenchCsv(SourcePath(kAppendixA), BenchOptions(), &data).ok());
  ASSERT_EQ(data.warnings.size(), 5u);
  for (const std::string& w : data.warnings) {
    EXPECT_NE(w.find("step 3"), std::string::npos) << w;
    EXPECT_NE(w.find("implies travel 37"), std::string::npos) << w;
  }
  ASSERT_EQ(data.implied_step_travel.size(), 1u);
  EXPECT_DOUBLE_EQ(data.implied_step_travel.at(3), 375.0);  // median of 374.96 ... 375.04
  BenchData fixed;
  ASSERT_TRUE(LoadBenchCsv(SourcePath(kAppendixA), Step3At375(), &fixed).ok());
  EXPECT_TRUE(fixed.warnings.empty());
  EXPECT_TRUE(fixed.implied_step_travel.empty());
}

// Appendix B transducers 1-4: offset, slope and maximum error to the printed
// digits, from the output column with step 3 at 375 in.
TEST(BenchCalibration, ReproducesAppendixBTransducers1To4) {
  const BenchCalibration cal = Fit(Step3At375());
  ASSERT_EQ(cal.transducers.size(), 5u);
  for (int k = 0; k < 4; ++k) {
    SCOPED_TRACE("transducer " + std::to_string(k + 1));
    const BenchLine& l = cal.transducers[k];
    const PrintedEquation& b = kAppendixB[k];
    EXPECT_NEAR(l.offset_v, b.offset_v, b.offset_digits);
    EXPECT_NEAR(l.slope_v_per_unit, b.slope_v_per_in, b.slope_digits);
    EXPECT_NEAR(l.max_error, b.max_error_in, b.max_error_digits);
  }
}

// With the printed 357.00 the lines are nowhere near appendix B: e.g.
// transducer 1 offset 0.08474 V (independent computation, docs/CALIBRATION.md)
// and maximum error ~14 in.
TEST(BenchCalibration, PrintedTravelCannotGiveAppendixB) {
  const BenchCalibration cal = Fit(BenchOptions());
  for (int k = 0; k < 4; ++k) {
    EXPECT_GT(std::fabs(cal.transducers[k].offset_v - kAppendixB[k].offset_v), 0.04);
    EXPECT_GT(cal.transducers[k].max_error, 14.0);
  }
  EXPECT_NEAR(cal.transducers[0].offset_v, 0.08474, 0.5e-5);
  EXPECT_NEAR(cal.transducers[0].slope_v_per_unit, 0.012937, 0.5e-6);
}

// Transducer 5's printed equation and the pooled one come from transducer 5's
// *ideal* column: the output column gives offset 0.02400, max error 0.309151
// (the printed 0.030911 is the ideal column's); pooling the outputs gives
// offset 0.02908 and max error 1.740855 instead of 0.02944 and 1.694514.
TEST(BenchCalibration, Transducer5AndPooledUseTransducer5Ideal) {
  const BenchCalibration out = Fit(Step3At375());
  EXPECT_NEAR(out.transducers[4].offset_v, 0.02400, 0.5e-5);
  EXPECT_NEAR(out.transducers[4].max_error, 0.309151, 0.5e-6);
  EXPECT_NEAR(out.pooled.offset_v, 0.02908, 0.5e-5);
  EXPECT_NEAR(out.pooled.slope_v_per_unit, 0.012959, 0.5e-6);
  EXPECT_NEAR(out.pooled.max_error, 1.740855, 0.5e-6);

  BenchOptions ideal = Step3At375();
  ideal.volts_column = "ideal_v";
  const BenchCalibration ideal_cal = Fit(ideal);
  const BenchLine& t5 = ideal_cal.transducers[4];
  EXPECT_NEAR(t5.offset_v, kAppendixB[4].offset_v, 0.5e-5);
  EXPECT_NEAR(t5.slope_v_per_unit, kAppendixB[4].slope_v_per_in, 0.5e-6);
  EXPECT_NEAR(t5.max_error, kAppendixB[4].max_error_in, 0.5e-6);

  // Pool transducers 1-4 outputs with transducer 5's ideal values.
  BenchData data;
  ASSERT_TRUE(LoadBenchCsv(SourcePath(kAppendixA), Step3At375(), &data).ok());
  for (BenchPoint& p : data.points)
    if (p.transducer == "5") p.volts = p.ideal_v;
  BenchCalibration mixed;
  ASSERT_TRUE(FitBenchCalibration(data, &mixed).ok());
  EXPECT_NEAR(mixed.pooled.offset_v, 0.02944, 0.5e-5);
  EXPECT_NEAR(mixed.pooled.slope_v_per_unit, 0.012959, 0.5e-6);
  EXPECT_NEAR(mixed.pooled.max_error, 1.694514, 0.5e-6);
}

// The "+-" of appendix B is not the residual standard deviation: a standard
// deviation with n - 2 = 3 degrees of freedom is at most sqrt(5/3) times the
// maximum error, and every printed "+-" exceeds that.
TEST(BenchCalibration, PlusMinusIsNotTheResidualSigma) {
  const BenchCalibration cal = Fit(Step3At375());
  // Independent computation (docs/CALIBRATION.md): 0.182238 in.
  EXPECT_NEAR(cal.transducers[0].sigma, 0.182238, 0.5e-6);
  for (int k = 0; k < 4; ++k) {
    EXPECT_LE(cal.transducers[k].sigma, std::sqrt(5.0 / 3.0) * cal.transducers[k].max_error);
    EXPECT_GT(kAppendixB[k].plus_minus_in, std::sqrt(5.0 / 3.0) * kAppendixB[k].max_error_in);
  }
}

// What the "+-" is: three times the RMS (divisor n) of each transducer's
// errors read with the *general* (pooled) line, and for the general equation
// three times the RMS of all 25 (the data as appendix B used them: step 3 at
// 375 in, transducer 5 from its ideal column). Every printed digit matches.
TEST(BenchCalibration, PlusMinusIsThreeRmsAboutTheGeneralLine) {
  BenchOptions options = Step3At375();
  options.ideal_for_transducers = {"5"};
  const BenchCalibration cal = Fit(options);
  const double printed_digits[5] = {0.5e-5, 0.5e-6, 0.5e-6, 0.5e-6, 0.5e-6};
  for (int k = 0; k < 5; ++k)
    EXPECT_NEAR(3.0 * cal.transducers[k].rms_about_pooled, kAppendixB[k].plus_minus_in,
                printed_digits[k])
        << "transducer " << k + 1;
  EXPECT_NEAR(3.0 * cal.pooled.rms_about_pooled, 2.050786, 0.5e-6);
}

// Issue 17: a bench calibration whose lines miss their points by more than
// the transducers' stated accuracy (IC 9254: 0.1 pct of the 750 in range,
// 0.75 in) is an error, naming each such transducer and its largest error:
// the printed step-3 travel gives ~14.3 in; corrected, every line is within
// 0.22-0.36 in (transducer 5 from its output: 0.31 in).
TEST(BenchCalibration, LinesBeyondTheStatedAccuracyAreRefused) {
  BenchData printed;
  ASSERT_TRUE(LoadBenchCsv(SourcePath(kAppendixA), BenchOptions(), &printed).ok());
  BenchCalibration cal;
  ASSERT_TRUE(FitBenchCalibration(printed, &cal).ok());
  Status s = CheckBenchAccuracy(printed, cal, 0.1);
  EXPECT_FALSE(s.ok());
  for (const char* id : {"transducer 1 14.", "transducer 3 14.", "transducer 5 14."})
    EXPECT_NE(s.message().find(id), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("(stated 0.75 in)"), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos);
  BenchOptions fixed;
  fixed.step_travel_overrides[3] = 375.0;
  BenchData corrected;
  ASSERT_TRUE(LoadBenchCsv(SourcePath(kAppendixA), fixed, &corrected).ok());
  ASSERT_TRUE(FitBenchCalibration(corrected, &cal).ok());
  EXPECT_TRUE(CheckBenchAccuracy(corrected, cal, 0.1).ok());
  // A stated accuracy of 0.04 pct (0.3 in) refuses transducers 3 and 5 only
  // (0.355 and 0.309 in).
  s = CheckBenchAccuracy(corrected, cal, 0.04);
  EXPECT_NE(s.message().find("transducer 3 0.3553"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("transducer 5 0.3092"), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find("transducer 1 "), std::string::npos) << s.message();
  EXPECT_FALSE(CheckBenchAccuracy(corrected, cal, 0.0).ok());
}

TEST(BenchCalibration, JsonHasTheDocumentedKeys) {
  const BenchCalibration cal = Fit(Step3At375());
  const nlohmann::json j = nlohmann::json::parse(BenchCalibrationToJson(cal));
  EXPECT_EQ(j["units"], "in");
  ASSERT_EQ(j["transducers"].size(), 5u);
  EXPECT_EQ(j["transducers"][0]["id"], "1");
  EXPECT_DOUBLE_EQ(j["transducers"][0]["offset_v"].get<double>(), cal.transducers[0].offset_v);
  for (const char* key :
       {"offset_v", "slope_v_per_unit", "sigma", "max_error", "rms_about_pooled"}) {
    EXPECT_TRUE(j["transducers"][3].contains(key)) << key;
    EXPECT_TRUE(j["pooled"].contains(key)) << key;
  }
}

// Merging into the nominal layout (feet): slope in V/ft = 12 x V/in, which for
// transducer 1 is the 0.155364 the nominal layout carries (SCENARIO.md).
TEST(BenchCalibration, MergeConvertsSlopeToLayoutUnits) {
  const BenchCalibration cal = Fit(Step3At375());
  Layout layout = testing_util::NominalLayout();
  for (Transducer& t : layout.transducers) t.calibration.reset();
  ASSERT_TRUE(MergeBenchCalibration(cal, {}, &layout).ok());
  ASSERT_TRUE(layout.transducers[0].calibration.has_value());
  EXPECT_NEAR(layout.transducers[0].calibration->slope_v_per_unit, 0.155364, 12 * 0.5e-6);
  EXPECT_DOUBLE_EQ(layout.transducers[0].calibration->slope_v_per_unit,
                   12.0 * cal.transducers[0].slope_v_per_unit);
  EXPECT_DOUBLE_EQ(layout.transducers[3].calibration->offset_v, cal.transducers[3].offset_v);

  std::vector<std::pair<std::string, std::string>> mapping;
  ASSERT_TRUE(ParseBenchMapping("5:T2", &mapping).ok());
  ASSERT_TRUE(MergeBenchCalibration(cal, mapping, &layout).ok());
  EXPECT_DOUBLE_EQ(layout.transducers[1].calibration->offset_v, cal.transducers[4].offset_v);

  ASSERT_TRUE(ParseBenchMapping("9:T1", &mapping).ok());
  EXPECT_FALSE(MergeBenchCalibration(cal, mapping, &layout).ok());
  ASSERT_TRUE(ParseBenchMapping("1:T9", &mapping).ok());
  EXPECT_FALSE(MergeBenchCalibration(cal, mapping, &layout).ok());
  EXPECT_FALSE(ParseBenchMapping("1T1", &mapping).ok());
}

TEST(BenchCalibration, BadInputIsAStatus) {
  BenchData data;
  Status s = ParseBenchCsv("transducer,travel_in\n1,0\n", "x.csv", BenchOptions(), &data);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("output_v"), std::string::npos) << s.message();
  s = ParseBenchCsv("transducer,output_v\n1,0\n", "x.csv", BenchOptions(), &data);
  EXPECT_NE(s.message().find("travel_in"), std::string::npos) << s.message();
  s = ParseBenchCsv("transducer,travel_in,output_v\n1,0,abc\n", "x.csv", BenchOptions(), &data);
  EXPECT_FALSE(s.ok());
  ASSERT_TRUE(
      ParseBenchCsv("transducer,travel_in,output_v\n1,0,0\n1,1,1\n", "x.csv", BenchOptions(), &data)
          .ok());
  BenchCalibration cal;
  s = FitBenchCalibration(data, &cal);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("at least 3"), std::string::npos) << s.message();
  ASSERT_TRUE(ParseBenchCsv("transducer,travel_m,output_v\n1,2,0\n1,2,1\n1,2,2\n", "x.csv",
                            BenchOptions(), &data)
                  .ok());
  EXPECT_EQ(data.units, LengthUnit::kMeters);
  EXPECT_FALSE(FitBenchCalibration(data, &cal).ok());
}

}  // namespace
}  // namespace wirepose
