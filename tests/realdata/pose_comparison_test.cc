#include "realdata/pose_comparison.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "io/readings_csv.h"
#include "tests/common/svg_inspect.h"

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
  EXPECT_NE(svg.find("(3.54 cm)"), std::string::npos);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  EXPECT_NE(svg.find(">a &lt; b &amp; c<"), std::string::npos);  // the title, escaped
}

TEST(PoseComparison, ReportSaysWhatWasScoredAndScoresEveryPoseToo) {
  // issue 17: a faulted run scored on 218 of 366 rows looked better than a
  // fault-free one. The fixture's alarm epoch (pose (5, 5), truth (1, 2)) is
  // 5 m off: over every epoch with a pose (0, 1, 2) the position RMSE is
  // sqrt((5^2 + 0^2 + 500^2) / 3) cm = 288.69 cm, heading sqrt((4 + 4 + 900) / 3)
  // deg = 17.40 deg (the alarm's 40 vs 10); not ok 3 of 4 = 75 pct.
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(Table(std::string(kPoseHeader) + kPoses, "p.csv"),
                           Table(kTruth, "t.csv"), {}, &c)
                  .ok());
  EXPECT_EQ(c.num_with_pose, 3);
  EXPECT_NEAR(c.translation_all_cm.rmse, std::sqrt((25.0 + 250000.0) / 3.0), 1e-9);
  EXPECT_NEAR(c.heading_all_deg.rmse, std::sqrt((4.0 + 4.0 + 900.0) / 3.0), 1e-9);
  EXPECT_DOUBLE_EQ(c.not_ok_pct, 75.0);
  EXPECT_DOUBLE_EQ(c.flagged_pct, 50.0);
  const std::string r = ComparisonReport(c);
  EXPECT_NE(r.find("scored (ok or excluded, with a pose): 2 of 4 epochs (50.0 %); the headline "
                   "errors leave out 2 epochs"),
            std::string::npos)
      << r;
  EXPECT_NE(r.find("over all 3 epochs with a pose (alarms included): position rmse 2.8869 m "
                   "(288.69 cm)"),
            std::string::npos)
      << r;
  EXPECT_NE(r.find("not ok: 3 of 4 epochs (75.0 %): excluded 1 (25.0 %"), std::string::npos) << r;
  // Transducers out of the fit, from the excluded column (no why_ columns).
  EXPECT_NE(r.find("a0t1 out of the fit from 0.0 s to 0.0 s, 2 rows: excluded 2\n"),
            std::string::npos)
      << r;
  EXPECT_NE(r.find("a3t2 out of the fit at 0.0 s, 1 row: excluded 1"), std::string::npos) << r;
}

TEST(PoseComparison, OutagesFromTheWhyColumnsWithTimes) {
  const std::string header =
      "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded,why_T1,why_T2,why_T3,"
      "why_T4,message\n";
  const std::string rows =
      "0,1,2,10,0,0,0,ok,,,,,,\n"
      "30,1,2,10,0,0,0,excluded,T2,,isolated,,,isolated T2\n"
      "30.2,1,2,10,0,0,0,excluded,T2,,recovering,,,\n";
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(Table(header + rows, "p.csv"),
                           Table("t,x,y,heading_deg\n0,1,2,10\n30,1,2,10\n30.2,1,2,10\n", "t"), {},
                           &c)
                  .ok());
  const std::string r = ComparisonReport(c);
  EXPECT_NE(r.find("T2 out of the fit from 30.0 s to the end (30.2 s), 2 rows: isolated 1, "
                   "recovering 1; down to 3 cables in the fit: no redundancy, a second fault "
                   "could not be detected; at 30.0 s the estimator said \"isolated T2\""),
            std::string::npos)
      << r;
}

TEST(PoseComparison, UnitsComeFromTheLayout) {
  // Feet: 0.05 ft = 1.524 cm.
  PoseComparisonOptions o;
  o.meters_per_unit = 0.3048;
  o.unit = "ft";
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(Table(std::string(kPoseHeader) + "0,1.03,2.04,10,0,0,0,ok,\n", "p"),
                           Table("t,x,y,heading_deg\n0,1,2,10\n", "t"), o, &c)
                  .ok());
  EXPECT_NEAR(c.translation_cm.rmse, 1.524, 1e-9);
  EXPECT_NE(ComparisonReport(c).find("rmse 0.050 ft (1.52 cm)"), std::string::npos)
      << ComparisonReport(c);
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

// A 200-epoch run in feet along SCENARIO.md's entry, with every status, the
// sigma and protection-level columns, and the mine outline.
std::string LongRun(CsvTable* poses, CsvTable* truth) {
  std::string p =
      "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded,hpl,"
      "heading_pl_deg\n";
  std::string tr = "t,x,y,heading_deg\n";
  for (int i = 0; i < 200; ++i) {
    const double t = 0.2 * i, x = 10 + 0.1 * i, h = 0.2 * i;
    const char* status = i < 120 ? "ok" : i < 150 ? "excluded" : i < 190 ? "alarm" : "invalid";
    char row[256];
    if (i < 190) {
      std::snprintf(row, sizeof(row), "%.1f,%.4f,%.4f,%.3f,0.02,0.03,0.2,%s,%s,0.4,2.5\n", t,
                    x + 0.01 * std::sin(i), 0.01 * std::cos(i), h + 0.1, status,
                    i >= 120 && i < 150 ? "T2" : "");
    } else {
      std::snprintf(row, sizeof(row), "%.1f,nan,nan,nan,nan,nan,nan,invalid,,nan,nan\n", t);
    }
    p += row;
    std::snprintf(row, sizeof(row), "%.1f,%.4f,0,%.3f\n", t, x, h);
    tr += row;
  }
  *poses = Table(p, "p.csv");
  *truth = Table(tr, "t.csv");
  return p;
}

TEST(PoseComparison, PictureKeepsEveryLabelInsideAndMarksEveryStatus) {
  CsvTable poses, truth;
  LongRun(&poses, &truth);
  PoseComparisonOptions o;
  o.meters_per_unit = 0.3048;
  PoseComparison c;
  ASSERT_TRUE(ComparePoses(poses, truth, o, &c).ok());
  ComparisonSvgOptions so;
  so.unit = "ft";
  so.free_space = {{{-20, -10}, {90, -10}, {90, 10}, {-20, 10}},
                   {{30, 10}, {50, 10}, {50, 45}, {30, 45}}};
  const std::string svg = ComparisonSvg(
      c,
      "a long title that has to wrap because it names the dataset, the run, the split and "
      "the calibration unknowns, as scripts/realdata does",
      so);
  using testing_svg::Count;
  const auto outside = testing_svg::TextsOutside(svg);
  EXPECT_TRUE(outside.empty()) << outside.size() << " texts outside, first " << outside[0];
  const auto overlaps = testing_svg::OverlappingTexts(svg);
  EXPECT_TRUE(overlaps.empty()) << overlaps.size() << " overlaps, first " << overlaps[0];
  using testing_svg::CountElements;
  // The mine: both free-space polygons, on pillar colour.
  EXPECT_EQ(CountElements(svg, "polygon", "fill=\"#f7f4ec\""), 2);
  EXPECT_EQ(CountElements(svg, "rect", "fill=\"#c8b89f\""), 1 + 1);  // + legend
  // Markers: 30 excluded diamonds and 40 alarm triangles in the plan view
  // (plus one of each in the legend); 10 invalid crosses (plus the legend's).
  EXPECT_EQ(CountElements(svg, "polygon", "fill=\"#ff7f0e\""), 30 + 1);
  EXPECT_EQ(CountElements(svg, "polygon", "fill=\"#d62728\""), 40 + 1);
  EXPECT_EQ(CountElements(svg, "path", "stroke=\"#7f7f7f\""), 10 + 1);
  // Status strip: one run each of ok, excluded, alarm, invalid.
  for (const char* colour : {"#b7dfb7", "#ff7f0e", "#d62728", "#7f7f7f"})
    EXPECT_EQ(CountElements(svg, "rect", "height=\"16\" fill=\"" + std::string(colour) + "\""), 1)
        << colour;
  // Bands (2 sigma, one per strip, over the 150 scored epochs) and the
  // protection levels (dashed: one line in the position strip, two in the
  // heading strip).
  EXPECT_EQ(CountElements(svg, "path", "fill=\"#c6dbef\""), 2);
  EXPECT_EQ(CountElements(svg, "polyline", "stroke-dasharray=\"5,3\""), 3);
  // Heading marks (truth and estimate arrows) and axes in feet.
  EXPECT_GE(CountElements(svg, "path", "stroke=\"#000000\""), 24);
  EXPECT_EQ(Count(svg, ">x (ft)</text>"), 1);
  EXPECT_EQ(Count(svg, ">t (s)</text>"), 1);
}

}  // namespace
}  // namespace wirepose
