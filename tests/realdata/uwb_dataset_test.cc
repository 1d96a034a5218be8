#include "realdata/uwb_dataset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "estimator/cable_model.h"
#include "estimator/layout.h"
#include "io/readings_csv.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SourcePath;

constexpr int64_t kNs = 1000000000;

Layout UwbLayout() {
  Layout layout;
  Status s = LoadLayout(SourcePath("data/layouts/uwb_planar_rbl.json"), &layout);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return layout;
}

// Expected numbers: the days from 1970-01-01 to 2022-08-15 are 19219
// (python3: (datetime.date(2022,8,15) - datetime.date(1970,1,1)).days).
TEST(UwbDataset, ParsesTheDatasetStamp) {
  int64_t ns = 0;
  ASSERT_TRUE(ParseWallClockStamp("2022-08-15 9:42:24.766", &ns).ok());
  EXPECT_EQ(ns, (19219LL * 86400 + 9 * 3600 + 42 * 60 + 24) * kNs + 766000000LL);
  int64_t ns2 = 0;
  ASSERT_TRUE(ParseWallClockStamp("2022-08-15 10:00:00.000", &ns2).ok());
  EXPECT_EQ(ns2 - ns, (17 * 60 + 35) * kNs + 234000000LL);  // 9:42:24.766 -> 10:00:00
  // Fraction digits scale by position; none at all is whole seconds.
  ASSERT_TRUE(ParseWallClockStamp("2022-08-15 9:42:24.7", &ns2).ok());
  EXPECT_EQ(ns2 - ns, -66000000LL);
  ASSERT_TRUE(ParseWallClockStamp("2022-08-15 9:42:24.766000001", &ns2).ok());
  EXPECT_EQ(ns2 - ns, 1);
  ASSERT_TRUE(ParseWallClockStamp("2022-08-15 09:42:24", &ns2).ok());
  EXPECT_EQ(ns - ns2, 766000000LL);
  // Across midnight and a leap day: 2024-02-28 23:59:59 + 1 day + 1 s = 2024-03-01 00:00:00.
  int64_t a = 0, b = 0;
  ASSERT_TRUE(ParseWallClockStamp("2024-02-28 23:59:59", &a).ok());
  ASSERT_TRUE(ParseWallClockStamp("2024-03-01 0:00:00", &b).ok());
  EXPECT_EQ(b - a, (86400 + 1) * kNs);
  ASSERT_TRUE(ParseWallClockStamp("1970-01-01 0:00:00", &a).ok());
  EXPECT_EQ(a, 0);
}

TEST(UwbDataset, RejectsMalformedStamps) {
  int64_t ns;
  for (const char* bad :
       {"", "2022-08-15", "2022-08-15 9:42", "2022-08-15T9:42:24.766", "2022-08-15 9:42:24.",
        "2022-08-15 9:42:24.766x", "2022-13-15 9:42:24.766", "2022-02-29 9:42:24",
        "2022-08-15 24:00:00", "2022-08-15 9:60:00", "22-08-15 9:42:24", " 2022-08-15 9:42:24",
        "2022-08-15 9:42:24.1234567890"}) {
    Status s = ParseWallClockStamp(bad, &ns);
    EXPECT_FALSE(s.ok()) << "'" << bad << "'";
    EXPECT_NE(s.message().find("bad time stamp"), std::string::npos) << s.message();
  }
}

// Dataset README: heading = 2 atan2(col 7, col 6). Columns (cos(h/2), sin(h/2))
// therefore give h back; the first mocap row of the fast run, (0.999842465,
// 0.017156934), gives 1.96615662 deg (python3 math.degrees(2 * math.atan2(...))).
TEST(UwbDataset, HeadingFormula) {
  for (double h_deg : {0.0, 30.0, 100.0, -135.0, 179.0}) {
    const double h = DegToRad(h_deg);
    EXPECT_NEAR(MocapHeadingRad(std::cos(h / 2), std::sin(h / 2)), h, 1e-12) << h_deg;
  }
  // 200 deg wraps to -160 deg; the sign of the pair does not matter (q = -q).
  const double h = DegToRad(200.0);
  EXPECT_NEAR(MocapHeadingRad(std::cos(h / 2), std::sin(h / 2)), DegToRad(-160.0), 1e-12);
  EXPECT_NEAR(MocapHeadingRad(-std::cos(0.3), -std::sin(0.3)), 0.6, 1e-12);
  EXPECT_NEAR(RadToDeg(MocapHeadingRad(0.999842465, 0.017156934)), 1.96615662, 1e-7);
}

const char kUwbRows[] =
    "2022-08-15 9:42:24.766,3.98,3.67,4.06\n"
    "2022-08-15 9:42:24.775,4.01,,4.05\n"
    "\n"
    "2022-08-15 9:42:24.782,4,3.67,nan\r\n";

TEST(UwbDataset, ParsesUwbRowsKeepingStampsAndDropouts) {
  UwbRecords r;
  ASSERT_TRUE(ParseUwbCsv(kUwbRows, "u.csv", 3, &r).ok());
  ASSERT_EQ(r.stamps.size(), 3u);
  EXPECT_EQ(r.stamps[0], "2022-08-15 9:42:24.766");
  EXPECT_EQ(r.stamps[2], "2022-08-15 9:42:24.782");
  EXPECT_EQ(r.line_numbers[2], 4);
  EXPECT_EQ(r.stamp_ns[1] - r.stamp_ns[0], 9000000);
  EXPECT_DOUBLE_EQ(r.ranges(0, 2), 4.06);
  EXPECT_TRUE(std::isnan(r.ranges(1, 1)));
  EXPECT_TRUE(std::isnan(r.ranges(2, 2)));
  EXPECT_DOUBLE_EQ(r.ranges(2, 0), 4.0);
}

void ExpectUwbError(const std::string& text, const std::string& needle) {
  UwbRecords r;
  Status s = ParseUwbCsv(text, "u.csv", 3, &r);
  EXPECT_FALSE(s.ok()) << text;
  EXPECT_NE(s.message().find(needle), std::string::npos) << s.message();
}

TEST(UwbDataset, MalformedUwbLinesAreStatuses) {
  ExpectUwbError("2022-08-15 9:42:24.766,3.98,3.67\n", "u.csv:1: expected a stamp and 3");
  ExpectUwbError("2022-08-15 9:42:24.766,3.98,3.67,4,5\n", "found 5 fields");
  ExpectUwbError("2022-08-15 9:42:24.766,1,2,3\n2022-08-15 9:42:24.7x6,1,2,3\n",
                 "u.csv:2: bad time stamp");
  ExpectUwbError("2022-08-15 9:42:24.766,1,abc,3\n", "u.csv:1: range 2 'abc'");
  ExpectUwbError("2022-08-15 9:42:24.766,1,-0.5,3\n", "range 2 '-0.5'");
  ExpectUwbError("2022-08-15 9:42:24.766,1,inf,3\n", "range 2 'inf'");
  ExpectUwbError("2022-08-15 9:42:24.766,1,2,3\n2022-08-15 9:42:24.765,1,2,3\n",
                 "u.csv:2: time goes backwards");
  ExpectUwbError("\n\n", "no UWB rows");
}

const char kMocap[] =
    "time,x,y,z,rotation,,,\n"
    "2022-08-15 9:42:24.000,0.0,1.0,0.96,0.0,0.99984769,0.01745241,0.0\n"  // 2 deg
    "2022-08-15 9:42:24.010,0.1,1.2,0.98,0.0,0.99984769,0.01745241,0.0\n"
    "2022-08-15 9:42:24.010,0.1,1.2,0.97,0.0,0.99984769,0.01745241,0.0\n"   // repeated stamp
    "2022-08-15 9:42:24.020,0.2,1.0,0.96,0.0,-0.00872654,0.99996192,0.0\n"  // 181 deg
    "2022-08-15 9:42:24.030,0.3,1.0,0.96,0.0,0.00872654,0.99996192,0.0\n"   // 179 deg
    "2022-08-15 9:42:24.500,0.4,1.0,0.96,0.0,0.00872654,0.99996192,0.0\n";  // after a gap

TEST(UwbDataset, InterpolatesPositionLinearlyAndHeadingByAngle) {
  MocapTrack m;
  ASSERT_TRUE(ParseMocapCsv(kMocap, "m.csv", &m).ok());
  ASSERT_EQ(m.stamp_ns.size(), 6u);
  EXPECT_NEAR(RadToDeg(m.heading_rad[0]), 2.0, 1e-6);
  const int64_t t0 = m.stamp_ns[0], ms = 1000000, gap = 100 * ms;
  Pose2 p;
  double z = 0;
  // A quarter of the way from sample 0 to 1.
  ASSERT_TRUE(InterpolateMocap(m, t0 + 2500000, gap, &p, &z));
  EXPECT_NEAR(p.x, 0.025, 1e-12);
  EXPECT_NEAR(p.y, 1.05, 1e-12);
  EXPECT_NEAR(z, 0.965, 1e-12);
  EXPECT_NEAR(RadToDeg(p.heading_rad), 2.0, 1e-6);
  // At the repeated stamp: the sample itself, no division by a zero interval.
  ASSERT_TRUE(InterpolateMocap(m, t0 + 10 * ms, gap, &p));
  EXPECT_NEAR(p.x, 0.1, 1e-12);
  EXPECT_TRUE(std::isfinite(p.heading_rad));
  // Between 181 deg (= -179) and 179 deg the short way is through 180 deg,
  // not through 0: the midpoint heading is +-180 deg.
  ASSERT_TRUE(InterpolateMocap(m, t0 + 25 * ms, gap, &p));
  EXPECT_NEAR(p.x, 0.25, 1e-12);
  EXPECT_NEAR(std::fabs(RadToDeg(p.heading_rad)), 180.0, 1e-5);
  // A quarter from 181 towards 179: 180.5 deg = -179.5 deg.
  ASSERT_TRUE(InterpolateMocap(m, t0 + 22500000, gap, &p));
  EXPECT_NEAR(RadToDeg(p.heading_rad), -179.5, 1e-5);
  // The last stamp itself is inside.
  ASSERT_TRUE(InterpolateMocap(m, t0 + 500 * ms, 1000 * ms, &p));
  EXPECT_NEAR(p.x, 0.4, 1e-12);
  // Outside the track, or across a gap longer than allowed: no truth.
  EXPECT_FALSE(InterpolateMocap(m, t0 - 1, gap, &p));
  EXPECT_FALSE(InterpolateMocap(m, t0 + 501 * ms, gap, &p));
  EXPECT_FALSE(InterpolateMocap(m, t0 + 100 * ms, gap, &p));
  EXPECT_TRUE(InterpolateMocap(m, t0 + 100 * ms, 500 * ms, &p));
}

// A tracker that lost the body repeats its last pose: the repeats are left
// out, and a hold longer than the gap limit is a gap (no truth), while a
// short one is interpolated across to the next real sample.
TEST(UwbDataset, HeldMocapSamplesAreNotTruth) {
  std::string text = "time,x,y,z,rotation,,,\n";
  auto row = [&](int ms, double x) {
    char line[160];
    std::snprintf(line, sizeof(line),
                  "2022-08-15 9:42:24.%03d,%.3f,1.0,0.96,0.0,0.99984769,0.01745241,0.0\n", ms, x);
    text += line;
  };
  row(0, 0.00);
  row(10, 0.01);
  row(20, 0.02);  // held for 30 ms: rows 30, 40 repeat it
  row(30, 0.02);
  row(40, 0.02);
  row(50, 0.05);  // held for 200 ms: rows 60 .. 250 repeat it
  for (int ms = 60; ms <= 250; ms += 10) row(ms, 0.05);
  row(260, 0.26);
  row(270, 0.27);
  MocapTrack m;
  ASSERT_TRUE(ParseMocapCsv(text, "m.csv", &m).ok());
  EXPECT_EQ(m.num_held, 2 + 20);
  ASSERT_EQ(m.stamp_ns.size(), 6u);  // 0, 10, 20, 50, 260, 270 ms
  const int64_t t0 = m.stamp_ns[0], ms = 1000000, gap = 100 * ms;
  Pose2 p;
  // Inside the short hold: between the held pose (20 ms) and the next real
  // one (50 ms), not the stair the repeats draw.
  ASSERT_TRUE(InterpolateMocap(m, t0 + 35 * ms, gap, &p));
  EXPECT_NEAR(p.x, 0.035, 1e-12);
  // Inside the long hold: no truth, though the file has a row every 10 ms.
  EXPECT_FALSE(InterpolateMocap(m, t0 + 150 * ms, gap, &p));
  EXPECT_FALSE(InterpolateMocap(m, t0 + 255 * ms, gap, &p));
  ASSERT_TRUE(InterpolateMocap(m, t0 + 265 * ms, gap, &p));
  EXPECT_NEAR(p.x, 0.265, 1e-12);
}

TEST(UwbDataset, MalformedMocapLinesAreStatuses) {
  MocapTrack m;
  const std::string h = "time,x,y,z,rotation,,,\n";
  const std::string row = "2022-08-15 9:42:24.000,0,1,0.9,0,1,0,0\n";
  Status s = ParseMocapCsv(h + row + "2022-08-15 9:42:23.000,0,1,0.9,0,1,0,0\n", "m.csv", &m);
  EXPECT_NE(s.message().find("m.csv:3: time goes backwards"), std::string::npos) << s.message();
  s = ParseMocapCsv(h + row + "2022-08-15 9:42:25.000,0,1,0.9,0,1,0\n", "m.csv", &m);
  EXPECT_NE(s.message().find("m.csv:3: expected time, x, y, z"), std::string::npos) << s.message();
  s = ParseMocapCsv(h + row + "2022-08-15 9:42:25.000,0,y,0.9,0,1,0,0\n", "m.csv", &m);
  EXPECT_NE(s.message().find("m.csv:3: column 3 'y'"), std::string::npos) << s.message();
  s = ParseMocapCsv(h + row + "2022-08-15 9:42:25.000,0,1,0.9,0,0,0,1\n", "m.csv", &m);
  EXPECT_NE(s.message().find("both zero"), std::string::npos) << s.message();
  s = ParseMocapCsv(h + row + "garbage,0,1,0.9,0,1,0,0\n", "m.csv", &m);
  EXPECT_NE(s.message().find("m.csv:3: bad time stamp"), std::string::npos) << s.message();
  s = ParseMocapCsv(h + row, "m.csv", &m);
  EXPECT_NE(s.message().find("fewer than two"), std::string::npos) << s.message();
}

TEST(UwbDataset, LayoutMatchesTheDatasetColumns) {
  const Layout layout = UwbLayout();
  EXPECT_EQ(layout.units, LengthUnit::kMeters);
  ASSERT_EQ(layout.anchors.size(), 8u);
  ASSERT_EQ(layout.attachments.size(), 3u);
  ASSERT_EQ(layout.num_transducers(), 24);
  // Column order of uwb_RUN.csv: a0-t0, a0-t1, a0-t2, a1-t0, ...
  for (int a = 0; a < 8; ++a) {
    for (int t = 0; t < 3; ++t) {
      const Transducer& tr = layout.transducers[a * 3 + t];
      EXPECT_EQ(tr.id, "a" + std::to_string(a) + "t" + std::to_string(t));
      EXPECT_EQ(layout.anchors[tr.anchor].id, "a" + std::to_string(a));
      EXPECT_EQ(layout.attachments[tr.attachment].id, "t" + std::to_string(t));
    }
  }
  // ORIGINAL_README.md tables: anchor 4 and tag 2.
  EXPECT_DOUBLE_EQ(layout.anchors[4].xyz_local.x(), 3.5674);
  EXPECT_DOUBLE_EQ(layout.anchors[4].xyz_local.y(), -3.0087);
  EXPECT_DOUBLE_EQ(layout.attachments[2].xyz_machine.x(), 0.2034);
  EXPECT_DOUBLE_EQ(layout.attachments[2].xyz_machine.y(), 0.1451);
  // Tags t1 and t2 are 28 cm apart (docs/REAL_DATA.md: what limits heading).
  EXPECT_NEAR((layout.attachments[2].xyz_machine - layout.attachments[1].xyz_machine).norm(),
              0.2785, 0.001);
}

struct ShortRun {
  Layout layout = UwbLayout();
  UwbRecords uwb;
  MocapTrack mocap;
};

ShortRun LoadShortRun() {
  ShortRun r;
  std::string text;
  Status s = ReadFileToString(SourcePath("tests/realdata/data/uwb_short.csv"), &text);
  if (s.ok()) s = ParseUwbCsv(text, "uwb_short.csv", 24, &r.uwb);
  if (s.ok()) s = ReadFileToString(SourcePath("tests/realdata/data/mocap_short.csv"), &text);
  if (s.ok()) s = ParseMocapCsv(text, "mocap_short.csv", &r.mocap);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return r;
}

// Median over all pairs and rows of (range - distance predicted from truth),
// and the RMS of the residual after removing it.
void RangeResiduals(const ShortRun& r, const UwbConversion& run, bool mirror_heading,
                    double* median, double* rms) {
  std::vector<double> e;
  for (size_t i = 0; i < run.t_s.size(); ++i) {
    Pose2 pose = run.truth[i];
    if (mirror_heading) pose.heading_rad = -pose.heading_rad;
    // The layout's tags are in the body frame: lift them by the body's
    // height at this row (the converted truth's z).
    Layout lifted = r.layout;
    for (Attachment& a : lifted.attachments) a.xyz_machine.z() += run.truth_z[i];
    Eigen::VectorXd d;
    PredictDistances(lifted, pose, &d);
    for (int j = 0; j < 24; ++j) {
      if (std::isfinite(run.readings(i, j))) e.push_back(run.readings(i, j) - d[j]);
    }
  }
  std::vector<double> sorted = e;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  *median = sorted[sorted.size() / 2];
  double ss = 0;
  int n = 0;
  for (double v : e) {
    if (std::fabs(v - *median) < 0.3) ss += (v - *median) * (v - *median), ++n;
  }
  *rms = std::sqrt(ss / n);
}

// The real excerpt (fast run, 8 s from 9:42:42.769, one dropout row): the
// converted truth explains the ranges as the dataset README says, about
// +0.17 m of bias (0.08 to 0.31 m by pair) with centimetre scatter, and the
// mirrored heading explains them much worse.
TEST(UwbDataset, ConvertedTruthExplainsTheRealRanges) {
  const ShortRun r = LoadShortRun();
  UwbConversion run;
  ASSERT_TRUE(ConvertUwbRun(r.uwb, r.mocap, r.layout, {}, &run).ok());
  EXPECT_EQ(run.num_uwb_rows, 800);
  EXPECT_EQ(run.num_rows_without_truth, 0);
  // 9:42:45.050 has its last three fields empty (the dataset's a0 dropout with
  // the row shifted left, docs/REAL_DATA.md); the converter keeps it as printed.
  EXPECT_EQ(run.num_dropouts, 3);
  EXPECT_EQ(run.epoch_stamp, "2022-08-15 9:42:42.769");
  EXPECT_DOUBLE_EQ(run.t_s.front(), 0.0);
  EXPECT_NEAR(run.t_s.back(), 7.985, 1e-9);  // 9:42:50.754 - 9:42:42.769
  double median, rms, median_mirror, rms_mirror;
  RangeResiduals(r, run, false, &median, &rms);
  RangeResiduals(r, run, true, &median_mirror, &rms_mirror);
  EXPECT_GT(median, 0.08);
  EXPECT_LT(median, 0.31);
  EXPECT_LT(rms, 0.10);
  EXPECT_GT(rms_mirror, 1.5 * rms);
}

TEST(UwbDataset, ConversionHandlesOffsetsAndRowsWithoutTruth) {
  const ShortRun r = LoadShortRun();
  UwbConversion run, shifted;
  ASSERT_TRUE(ConvertUwbRun(r.uwb, r.mocap, r.layout, {}, &run).ok());
  // The mocap excerpt spans 0.5 s either side; 0.6 s of offset leaves the
  // rows whose shifted time falls after its end without truth.
  UwbConversionOptions o;
  o.time_offset_s = 0.6;
  ASSERT_TRUE(ConvertUwbRun(r.uwb, r.mocap, r.layout, o, &shifted).ok());
  EXPECT_GT(shifted.num_rows_without_truth, 0);
  EXPECT_EQ(shifted.t_s.size() + shifted.num_rows_without_truth, 800u);
  // Surviving rows: truth is the unshifted truth 0.6 s later (same UWB t
  // grid shifted; compare against direct interpolation).
  Pose2 expect;
  ASSERT_TRUE(InterpolateMocap(r.mocap, r.uwb.stamp_ns[0] + 600000000LL, 100000000LL, &expect));
  EXPECT_DOUBLE_EQ(shifted.truth[0].x, expect.x);
  EXPECT_DOUBLE_EQ(shifted.t_s[0], 0.0);
  o.time_offset_s = 100.0;
  Status s = ConvertUwbRun(r.uwb, r.mocap, r.layout, o, &shifted);
  EXPECT_NE(s.message().find("no UWB row falls inside the mocap time span"), std::string::npos)
      << s.message();
  // A layout with a different transducer count is refused.
  Layout small = r.layout;
  small.transducers.resize(23);
  s = ConvertUwbRun(r.uwb, r.mocap, small, {}, &shifted);
  EXPECT_NE(s.message().find("24 range columns but the layout has 23"), std::string::npos)
      << s.message();
}

TEST(UwbDataset, WritesReadingsTruthAndStampsThatParseBack) {
  const ShortRun r = LoadShortRun();
  UwbConversion run;
  ASSERT_TRUE(ConvertUwbRun(r.uwb, r.mocap, r.layout, {}, &run).ok());
  const std::string readings = UwbReadingsCsv(r.layout, run);
  const std::string header = readings.substr(0, readings.find('\n'));
  ReadingsParser parser;
  ASSERT_TRUE(parser.Init(header, r.layout, "r.csv").ok());
  // Row 229 (0-based) is 9:42:45.050 with the a7 dropouts.
  EXPECT_EQ(run.stamps[229], "2022-08-15 9:42:45.050");
  CsvTable table;
  ASSERT_TRUE(ParseCsvTable(readings, "r.csv", &table).ok());
  ASSERT_EQ(table.rows.size(), 800u);
  EXPECT_EQ(table.rows[229][22], "");
  EXPECT_EQ(table.rows[229][0], "2.281000");
  CsvTable truth, stamps;
  ASSERT_TRUE(ParseCsvTable(UwbTruthCsv(run), "t.csv", &truth).ok());
  ASSERT_TRUE(ParseCsvTable(UwbStampsCsv(run), "s.csv", &stamps).ok());
  ASSERT_EQ(truth.rows.size(), 800u);
  ASSERT_EQ(stamps.rows.size(), 800u);
  EXPECT_EQ(truth.columns, (std::vector<std::string>{"t", "x", "y", "heading_deg", "fault", "z"}));
  // z: the body origin's mocap height at the row (0.953-0.986 m in the fast run).
  double z = 0;
  ASSERT_TRUE(truth.GetDouble(0, 5, &z).ok());
  EXPECT_NEAR(z, run.truth_z[0], 1e-9);  // 9 significant digits
  EXPECT_GT(z, 0.9);
  EXPECT_LT(z, 1.0);
  EXPECT_EQ(stamps.rows[229][1], "2022-08-15 9:42:45.050");
  for (int i : {0, 229, 799}) {
    EXPECT_EQ(truth.rows[i][0], table.rows[i][0]);
    EXPECT_EQ(stamps.rows[i][0], table.rows[i][0]);
    double x, h;
    ASSERT_TRUE(truth.GetDouble(i, 1, &x).ok());
    ASSERT_TRUE(truth.GetDouble(i, 3, &h).ok());
    EXPECT_NEAR(x, run.truth[i].x, 1e-8);
    EXPECT_NEAR(h, RadToDeg(run.truth[i].heading_rad), 1e-6);
  }
}

TEST(UwbDataset, LoadUwbRunNamesTheFile) {
  const Layout layout = UwbLayout();
  UwbConversion run;
  Status s = LoadUwbRun("/nonexistent/uwb.csv", SourcePath("tests/realdata/data/mocap_short.csv"),
                        layout, {}, &run);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent/uwb.csv"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace wirepose
