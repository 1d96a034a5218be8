#include "realdata/pose_comparison.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "io/readings_csv.h"

namespace wirepose {
namespace {

CsvTable Table(const std::string& text, const std::string& source) {
  CsvTable t;
  Status s = ParseCsvTable(text, source, &t);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return t;
}

const char kPoseHeader[] = "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded\n";

// Four epochs; errors by hand:
//   0: (0.03, 0.04) -> 5 cm, heading +2 deg, ok
//   1: (0, 0) -> 0 cm, heading 179 vs -179 -> -2 deg (wrapped), excluded a0t1
//   2: alarm (not scored, flagged), excluded a0t1;a3t2
//   3: invalid with an empty pose (not scored, flagged)
// Translation RMSE over the scored epochs: sqrt((5^2 + 0^2) / 2) = 3.5355 cm;
// heading RMSE sqrt((2^2 + 2^2) / 2) = 2 deg; flagged 2 / 4 = 50 pct.
const char kPoses[] =
    "0.0,1.03,2.04,12,0.01,0.01,1,ok,\n"
    "0.01,1,2,179,0.01,0.01,1,excluded,a0t1\n"
    "0.02,5,5,40,0.01,0.01,1,alarm,a0t1;a3t2\n"
    "0.03,,,,,,,invalid,\n";
const char kTruth[] =
    "t,x,y,heading_deg,fault\n"
    "0,1,2,10,\n"
    "0.01,1,2,-179,\n"
    "0.02,1,2,10,\n"
    "0.03,1,2,10,\n";

TEST(PoseComparison, ScoresOkAndExcludedEpochsAndCountsEveryEpoch) {
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(Table(std::string(kPoseHeader) + kPoses, "p.csv"),
                           Table(kTruth, "t.csv"), {}, &c)
                  .ok());
  EXPECT_EQ(c.num_epochs(), 4);
  EXPECT_EQ(c.num_ok, 1);
  EXPECT_EQ(c.num_excluded, 1);
  EXPECT_EQ(c.num_alarm, 1);
  EXPECT_EQ(c.num_invalid, 1);
  EXPECT_EQ(c.num_scored, 2);
  EXPECT_NEAR(c.translation_cm.rmse, std::sqrt(12.5), 1e-9);
  EXPECT_NEAR(c.translation_cm.max, 5.0, 1e-9);
  EXPECT_NEAR(c.translation_cm.median, 2.5, 1e-9);  // midpoint of {0, 5}
  EXPECT_NEAR(c.heading_deg.rmse, 2.0, 1e-9);
  EXPECT_NEAR(c.epochs[1].heading_error_deg, -2.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.flagged_pct, 50.0);
  ASSERT_EQ(c.exclusions.size(), 2u);
  EXPECT_EQ(c.exclusions[0], (std::pair<std::string, int>{"a0t1", 2}));
  EXPECT_EQ(c.exclusions[1], (std::pair<std::string, int>{"a3t2", 1}));
  EXPECT_EQ(ComparisonSummaryLine(c),
            "translation_rmse_cm=3.54 heading_rmse_deg=2.00 epochs=4 flagged_pct=50.00");
  // The report and the picture carry the same figures.
  EXPECT_NE(ComparisonReport(c).find("alarm 1, invalid 1"), std::string::npos);
  const std::string svg = ComparisonSvg(c, "a < b & c");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("rmse 3.54"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find(">a &lt; b &amp; c<"), std::string::npos);  // the title, escaped
}

TEST(PoseComparison, UnitsComeFromTheLayout) {
  // Feet: 0.05 ft = 1.524 cm.
  PoseComparisonOptions o;
  o.meters_per_unit = 0.3048;
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(Table(std::string(kPoseHeader) + "0,1.03,2.04,10,0,0,0,ok,\n", "p"),
                           Table("t,x,y,heading_deg\n0,1,2,10\n", "t"), o, &c)
                  .ok());
  EXPECT_NEAR(c.translation_cm.rmse, 1.524, 1e-9);
}

TEST(PoseComparison, NoScoredEpochGivesNan) {
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(Table(std::string(kPoseHeader) + "0,,,,,,,invalid,\n", "p"),
                           Table("t,x,y,heading_deg\n0,1,2,10\n", "t"), {}, &c)
                  .ok());
  EXPECT_EQ(ComparisonSummaryLine(c),
            "translation_rmse_cm=nan heading_rmse_deg=nan epochs=1 flagged_pct=100.00");
}

void ExpectError(const std::string& poses, const std::string& truth, const std::string& needle) {
  PoseComparison c;
  Status s = ComparePoses(Table(poses, "p.csv"), Table(truth, "t.csv"), {}, &c);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find(needle), std::string::npos) << s.message();
}

TEST(PoseComparison, MisalignedOrMalformedTablesAreStatuses) {
  const std::string h = kPoseHeader;
  ExpectError(h + kPoses, "t,x,y,heading_deg\n0,1,2,10\n", "p.csv has 4 rows but t.csv has 1");
  ExpectError(h + "0.5,1,2,10,0,0,0,ok,\n", "t,x,y,heading_deg\n0,1,2,10\n",
              "the tables are not aligned");
  ExpectError(h + "0,1,2,10,0,0,0,good,\n", "t,x,y,heading_deg\n0,1,2,10\n",
              "unknown status 'good'");
  ExpectError("t,x,y,heading_deg,status\n0,1,2,10,ok\n", "t,x,y,heading_deg\n0,1,2,10\n",
              "excluded");
  ExpectError(h + "0,1,2,10,0,0,0,ok,\n", "t,x,y,heading_deg\n0,1,,10\n", "t.csv");
}

TEST(PoseComparison, AddsTheStampColumnRowByRow) {
  const CsvTable poses = Table(std::string(kPoseHeader) + kPoses, "p.csv");
  const CsvTable stamps = Table(
      "t,stamp\n0,2022-08-15 9:42:24.766\n0.01,2022-08-15 9:42:24.776\n"
      "0.02,2022-08-15 9:42:24.786\n0.03,2022-08-15 9:42:24.796\n",
      "s.csv");
  std::string csv;
  ASSERT_TRUE(PosesWithStamps(poses, stamps, 1e-6, &csv).ok());
  const CsvTable out = Table(csv, "out");
  ASSERT_EQ(out.rows.size(), 4u);
  ASSERT_EQ(out.columns.back(), "stamp");
  EXPECT_EQ(out.columns.size(), poses.columns.size() + 1);
  EXPECT_EQ(out.rows[3].back(), "2022-08-15 9:42:24.796");
  EXPECT_EQ(out.rows[2][out.Column("excluded")], "a0t1;a3t2");
  EXPECT_EQ(out.rows[0][out.Column("x")], "1.03");  // fields copied verbatim
  // Misaligned stamps are refused.
  const CsvTable late = Table("t,stamp\n0,a\n0.01,b\n0.02,c\n0.5,d\n", "s.csv");
  Status s = PosesWithStamps(poses, late, 1e-6, &csv);
  EXPECT_NE(s.message().find("s.csv"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace wirepose
