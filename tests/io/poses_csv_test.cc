#include "io/poses_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "estimator/pose2.h"
#include "io/readings_csv.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// A hand-built report for the nominal layout (T1..T4): every field set to a
// value chosen here, so reading it back must give exactly these values (to
// the 10 significant digits the writer keeps).
PoseReport SampleReport() {
  PoseReport r;
  r.t = 12.4;
  r.status = PoseStatus::kExcluded;
  r.pose = Pose2(12.5, -3.25, DegToRad(30.0));
  r.covariance.setZero();
  r.covariance(0, 0) = 0.01 * 0.01;
  r.covariance(1, 1) = 0.02 * 0.02;
  r.covariance(2, 2) = DegToRad(0.5) * DegToRad(0.5);
  r.covariance(0, 1) = r.covariance(1, 0) = 1e-5;
  r.hpl = 0.125;
  r.heading_pl_rad = DegToRad(2.5);
  r.transducers.resize(4);
  for (int i = 0; i < 4; ++i) {
    r.transducers[i].used = i != 1;
    r.transducers[i].residual = 0.001 * (i + 1);
    r.transducers[i].normalized_residual = -0.5 * (i + 1);
  }
  r.transducers[1].reason = "isolated";
  r.transducers[1].residual = 1.75;
  r.excluded_ids = "T2";
  r.message = "T2 isolated";
  return r;
}

std::string WriteOne(const Layout& layout, const PoseReport& report) {
  PosesCsvWriter writer(layout);
  std::string text = writer.Header();
  writer.AppendRow(report, &text);
  return text;
}

TEST(PosesCsv, HeaderHasRequiredColumnsFirstThenExtensions) {
  const Layout layout = testing_util::NominalLayout();
  PosesCsvWriter writer(layout);
  // FORMATS.md required columns, then hpl, heading_pl_deg, res/nres/why per
  // transducer, message.
  EXPECT_EQ(writer.Header(),
            "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded,hpl,"
            "heading_pl_deg,"
            "res_T1,nres_T1,why_T1,res_T2,nres_T2,why_T2,res_T3,nres_T3,why_T3,"
            "res_T4,nres_T4,why_T4,message\n");
}

// A layout with a calibration_region gets one more column before message:
// whether each pose lies outside that region (issue 11); without one the
// header stays as above (outputs of uncalibrated layouts unchanged).
TEST(PosesCsv, OutsideCalibrationRegionColumnOnlyWithARegion) {
  Layout layout = testing_util::NominalLayout();
  CalibrationRegion region;
  region.hull = {Eigen::Vector2d(10, -1), Eigen::Vector2d(20, -1), Eigen::Vector2d(20, 1)};
  layout.calibration_region = region;
  PosesCsvWriter writer(layout);
  EXPECT_EQ(writer.Header(),
            "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded,hpl,"
            "heading_pl_deg,"
            "res_T1,nres_T1,why_T1,res_T2,nres_T2,why_T2,res_T3,nres_T3,why_T3,"
            "res_T4,nres_T4,why_T4,outside_calibration_region,message\n");
  PoseReport outside = SampleReport();
  outside.outside_calibration_region = true;
  PoseReport inside = SampleReport();
  inside.t = 12.6;
  inside.outside_calibration_region = false;
  PoseReport invalid = SampleReport();
  invalid.t = 12.8;
  invalid.status = PoseStatus::kInvalid;
  invalid.outside_calibration_region = true;  // no pose: nothing to say
  std::string text = writer.Header();
  writer.AppendRow(outside, &text);
  writer.AppendRow(inside, &text);
  writer.AppendRow(invalid, &text);
  PosesCsv poses;
  Status s = ParsePosesCsv(text, "poses.csv", &poses);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(poses.rows.size(), 3u);
  EXPECT_EQ(poses.rows[0].outside_calibration_region, 1);
  EXPECT_EQ(poses.rows[1].outside_calibration_region, 0);
  EXPECT_EQ(poses.rows[2].outside_calibration_region, -1);
  EXPECT_EQ(poses.rows[0].message, "T2 isolated");  // the column did not shift message
  // A file without the column reads as absent.
  ASSERT_TRUE(
      ParsePosesCsv(WriteOne(testing_util::NominalLayout(), outside), "p.csv", &poses).ok());
  EXPECT_EQ(poses.rows[0].outside_calibration_region, -1);
  // Anything but 0, 1 or empty is refused with its line.
  const std::string bad = text.substr(0, text.find('\n') + 1) +
                          "12.4,12.5,-3.25,30,0.01,0.02,0.5,"
                          "ok,,0.1,2,0,0,,0,0,,0,0,,0,0,,yes,\n";
  s = ParsePosesCsv(bad, "poses.csv", &poses);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("poses.csv:2: column outside_calibration_region: \"yes\""),
            std::string::npos)
      << s.message();
}

TEST(PosesCsv, RowRoundTripsEveryField) {
  const Layout layout = testing_util::NominalLayout();
  PosesCsv poses;
  Status s = ParsePosesCsv(WriteOne(layout, SampleReport()), "poses.csv", &poses);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(poses.rows.size(), 1u);
  ASSERT_EQ(poses.transducer_ids, (std::vector<std::string>{"T1", "T2", "T3", "T4"}));
  const PosesCsvRow& row = poses.rows[0];
  EXPECT_EQ(row.line_number, 2);
  EXPECT_DOUBLE_EQ(row.t, 12.4);
  EXPECT_DOUBLE_EQ(row.x, 12.5);
  EXPECT_DOUBLE_EQ(row.y, -3.25);
  // Heading and its sigma are written in degrees (FORMATS.md).
  EXPECT_NEAR(row.heading_deg, 30.0, 1e-8);
  EXPECT_NEAR(row.sigma_x, 0.01, 1e-12);
  EXPECT_NEAR(row.sigma_y, 0.02, 1e-12);
  EXPECT_NEAR(row.sigma_heading_deg, 0.5, 1e-10);
  EXPECT_EQ(row.status, PoseStatus::kExcluded);
  EXPECT_EQ(row.excluded, (std::vector<std::string>{"T2"}));
  EXPECT_DOUBLE_EQ(row.hpl, 0.125);
  EXPECT_NEAR(row.heading_pl_deg, 2.5, 1e-9);
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(row.normalized_residual[i], -0.5 * (i + 1)) << i;
  }
  EXPECT_DOUBLE_EQ(row.residual[0], 0.001);
  EXPECT_DOUBLE_EQ(row.residual[1], 1.75);
  EXPECT_EQ(row.reason[0], "");
  EXPECT_EQ(row.reason[1], "isolated");
  EXPECT_EQ(row.message, "T2 isolated");
}

TEST(PosesCsv, KeepsTenSignificantDigitsAndFifteenForTime) {
  const Layout layout = testing_util::NominalLayout();
  PoseReport r = SampleReport();
  r.t = 1700000000.125;        // an epoch time stamp with milliseconds
  r.pose.x = 12345.678901234;  // 10 digits: 12345.67890, within half of 1e-5
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(WriteOne(layout, r), "p", &poses).ok());
  EXPECT_DOUBLE_EQ(poses.rows[0].t, 1700000000.125);
  EXPECT_NEAR(poses.rows[0].x, 12345.678901234, 5e-6);
}

TEST(PosesCsv, NonFiniteValuesAreWrittenAsNan) {
  const Layout layout = testing_util::NominalLayout();
  PoseReport r = SampleReport();
  r.hpl = kNan;
  r.transducers[2].residual = kNan;
  r.transducers[2].normalized_residual = kNan;
  r.transducers[3].normalized_residual = std::numeric_limits<double>::infinity();
  const std::string text = WriteOne(layout, r);
  // Row fields: 9 required, hpl is the 10th, heading_pl_deg the 11th.
  std::vector<std::string> fields;
  SplitCsvLine(text.substr(text.find('\n') + 1), &fields);
  ASSERT_EQ(fields.size(), 24u);
  EXPECT_EQ(fields[9], "nan");
  EXPECT_EQ(fields[17], "nan");  // res_T3
  EXPECT_EQ(fields[18], "nan");  // nres_T3
  EXPECT_EQ(fields[21], "inf");  // nres_T4
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(text, "p", &poses).ok());
  EXPECT_TRUE(std::isnan(poses.rows[0].hpl));
  EXPECT_TRUE(std::isnan(poses.rows[0].residual[2]));
  EXPECT_TRUE(std::isinf(poses.rows[0].normalized_residual[3]));
}

TEST(PosesCsv, InvalidRowHasNoPose) {
  const Layout layout = testing_util::NominalLayout();
  PoseReport r = SampleReport();
  r.status = PoseStatus::kInvalid;  // pose holds the last known pose
  r.covariance.setZero();           // as the estimator reports it
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(WriteOne(layout, r), "p", &poses).ok());
  const PosesCsvRow& row = poses.rows[0];
  EXPECT_EQ(row.status, PoseStatus::kInvalid);
  EXPECT_TRUE(std::isnan(row.x));
  EXPECT_TRUE(std::isnan(row.y));
  EXPECT_TRUE(std::isnan(row.heading_deg));
  // Not zero: a zero sigma would claim a perfect pose.
  EXPECT_TRUE(std::isnan(row.sigma_x));
  EXPECT_TRUE(std::isnan(row.sigma_heading_deg));
}

TEST(PosesCsv, NegativeVarianceGivesNanSigma) {
  const Layout layout = testing_util::NominalLayout();
  PoseReport r = SampleReport();
  r.covariance(1, 1) = -1e-6;
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(WriteOne(layout, r), "p", &poses).ok());
  EXPECT_TRUE(std::isnan(poses.rows[0].sigma_y));
  EXPECT_NEAR(poses.rows[0].sigma_x, 0.01, 1e-12);
}

TEST(PosesCsv, TextFieldsCannotBreakTheRow) {
  const Layout layout = testing_util::NominalLayout();
  PoseReport r = SampleReport();
  r.message = "T2, T3 disagree\nsee log";
  r.transducers[0].reason = "a,b";
  r.excluded_ids = "T2;T3";
  PosesCsv poses;
  Status s = ParsePosesCsv(WriteOne(layout, r), "p", &poses);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(poses.rows[0].message, "T2; T3 disagree see log");
  EXPECT_EQ(poses.rows[0].reason[0], "a;b");
  EXPECT_EQ(poses.rows[0].excluded, (std::vector<std::string>{"T2", "T3"}));
}

TEST(PosesCsv, ReportWithFewerTransducersGetsEmptyFields) {
  const Layout layout = testing_util::NominalLayout();
  PoseReport r = SampleReport();
  r.transducers.resize(2);
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(WriteOne(layout, r), "p", &poses).ok());
  EXPECT_DOUBLE_EQ(poses.rows[0].residual[1], 1.75);
  EXPECT_TRUE(std::isnan(poses.rows[0].residual[3]));
  EXPECT_EQ(poses.rows[0].reason[3], "");
}

TEST(PosesCsv, ReadsColumnsInAnyOrderWithoutExtensions) {
  // FORMATS.md: required columns in any order, matched by name.
  const std::string text =
      "status,excluded,t,sigma_heading_deg,y,x,heading_deg,sigma_y,sigma_x,extra\n"
      "ok,,0.2,0.1,2,1,3,0.02,0.01,zz\n"
      "\n"
      "alarm,T1;T4,0.4,0.2,5,4,6,0.03,0.04,zz\n";
  PosesCsv poses;
  Status s = ParsePosesCsv(text, "p.csv", &poses);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(poses.rows.size(), 2u);
  EXPECT_TRUE(poses.transducer_ids.empty());
  EXPECT_EQ(poses.rows[0].status, PoseStatus::kOk);
  EXPECT_DOUBLE_EQ(poses.rows[0].x, 1);
  EXPECT_DOUBLE_EQ(poses.rows[0].y, 2);
  EXPECT_DOUBLE_EQ(poses.rows[0].heading_deg, 3);
  EXPECT_TRUE(std::isnan(poses.rows[0].hpl));
  EXPECT_TRUE(poses.rows[0].excluded.empty());
  EXPECT_EQ(poses.rows[1].line_number, 4);
  EXPECT_EQ(poses.rows[1].status, PoseStatus::kAlarm);
  EXPECT_EQ(poses.rows[1].excluded, (std::vector<std::string>{"T1", "T4"}));
  EXPECT_DOUBLE_EQ(poses.rows[1].sigma_x, 0.04);
}

void ExpectError(const std::string& text, const std::string& needle) {
  PosesCsv poses;
  Status s = ParsePosesCsv(text, "p.csv", &poses);
  EXPECT_FALSE(s.ok()) << text;
  EXPECT_NE(s.message().find(needle), std::string::npos)
      << "message: " << s.message() << "\nexpected to contain: " << needle;
}

TEST(PosesCsv, RejectsMalformedFilesNamingLineAndColumn) {
  const std::string header =
      "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded\n";
  ExpectError("", "p.csv: empty file");
  ExpectError("t,x,y,heading_deg,sigma_x,sigma_heading_deg,status,excluded\n",
              "missing column \"sigma_y\"");
  ExpectError(header + "0,1,2,3,0.1,0.1,0.1,good,\n",
              "p.csv:2: column status: \"good\" is not one of");
  ExpectError(header + "0,1,2,3,0.1,0.1,0.1,ok,\n0.2,one,2,3,0.1,0.1,0.1,ok,\n",
              "p.csv:3: column x");
  ExpectError(header + "0,1,2,3,0.1,0.1,0.1,ok\n", "p.csv:2: 8 fields, header has 9");
  ExpectError(header + "0,1,2,3,0.1,0.1,0.1,ok,,hpl\n", "p.csv:2: 10 fields");
  ExpectError(
      "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded,hpl\n"
      "0,1,2,3,0.1,0.1,0.1,ok,,abc\n",
      "p.csv:2: column hpl");
}

TEST(PosesCsv, ReadPosesCsvNamesAMissingFile) {
  PosesCsv poses;
  Status s = ReadPosesCsv("/nonexistent/poses.csv", &poses);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/poses.csv"), std::string::npos);
}

TEST(PosesCsv, AppendRowReusesTheCallersBuffer) {
  // The online app formats every sample into one string: once it has grown,
  // formatting another row must not reallocate it.
  const Layout layout = testing_util::NominalLayout();
  PosesCsvWriter writer(layout);
  const PoseReport r = SampleReport();
  std::string row;
  writer.AppendRow(r, &row);
  const size_t length = row.size();
  row.reserve(2 * length);
  const size_t capacity = row.capacity();
  const char* data = row.data();
  for (int i = 0; i < 100; ++i) {
    row.clear();
    writer.AppendRow(r, &row);
  }
  EXPECT_EQ(row.size(), length);
  EXPECT_EQ(row.capacity(), capacity);
  EXPECT_EQ(row.data(), data);
}

TEST(PosesCsv, StatusNamesRoundTrip) {
  for (PoseStatus s :
       {PoseStatus::kOk, PoseStatus::kExcluded, PoseStatus::kAlarm, PoseStatus::kInvalid}) {
    PoseStatus back = PoseStatus::kOk;
    ASSERT_TRUE(ParsePoseStatus(PoseStatusName(s), &back));
    EXPECT_EQ(back, s);
  }
  PoseStatus unused;
  EXPECT_FALSE(ParsePoseStatus("OK", &unused));
  EXPECT_FALSE(ParsePoseStatus("", &unused));
}

}  // namespace
}  // namespace wirepose
