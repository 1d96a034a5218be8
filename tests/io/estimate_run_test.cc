// RunEstimation (the wirepose_estimate pipeline) on readings made from known
// poses with the cable model (pose -> lengths -> pose), and the allocation
// budget of its per-row work.
#include "io/estimate_run.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "estimator/cable_model.h"
#include "io/poses_csv.h"
#include "io/readings_csv.h"
#include "tests/allocation_counter.h"
#include "tests/estimator/test_util.h"
#include "tests/fuzz/fuzz_bodies.h"

namespace wirepose {
namespace {

// A smooth path inside the SCENARIO.md speed limits (0.54 ft/s, 3.23 deg/s)
// at 5 Hz: 0.08 ft and 0.4 deg per sample.
std::vector<Pose2> Path(int n) {
  std::vector<Pose2> poses;
  for (int i = 0; i < n; ++i) {
    poses.emplace_back(12.0 + 0.08 * i, -1.0 + 0.03 * i, DegToRad(-5.0 + 0.4 * i));
  }
  return poses;
}

// Readings CSV text (FORMATS.md) for `poses`, in layout units or volts.
std::string ReadingsText(const Layout& layout, const std::vector<Pose2>& poses, bool volts,
                         int precision = 15) {
  std::string text = ReadingsHeader(layout);
  Eigen::VectorXd r;
  for (size_t i = 0; i < poses.size(); ++i) {
    PredictReadings(layout, poses[i], &r);
    if (volts) {
      for (int k = 0; k < r.size(); ++k) {
        const VoltageCalibration& c = *layout.transducers[k].calibration;
        r[k] = c.offset_v + c.slope_v_per_unit * r[k];  // inverse of FORMATS.md
      }
    }
    text += ReadingsRow(0.2 * static_cast<double>(i), r, precision);
  }
  return text;
}

void ExpectTruePoses(const Layout& layout, bool volts) {
  const std::vector<Pose2> truth = Path(25);
  std::istringstream in(ReadingsText(layout, truth, volts));
  StringSink sink;
  EstimateRunOptions options;
  options.volts = volts;
  EstimateRunSummary summary;
  Status s = RunEstimation(layout, in, "r.csv", &sink, options, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.rows, 25);
  EXPECT_EQ(summary.ok, 25) << summary.ToString();
  PosesCsv poses;
  s = ParsePosesCsv(sink.text(), "p.csv", &poses);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(poses.rows.size(), truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    const PosesCsvRow& row = poses.rows[i];
    EXPECT_NEAR(row.t, 0.2 * static_cast<double>(i), 1e-9);
    EXPECT_EQ(row.status, PoseStatus::kOk) << "row " << i << ": " << row.message;
    // Noise-free readings with 15 digits: the fit returns the pose they came
    // from; the file keeps 10 digits (5e-10 relative).
    EXPECT_NEAR(row.x, truth[i].x, 1e-6) << i;
    EXPECT_NEAR(row.y, truth[i].y, 1e-6) << i;
    EXPECT_NEAR(row.heading_deg, RadToDeg(truth[i].heading_rad), 1e-6) << i;
    EXPECT_GT(row.sigma_x, 0.0);
    EXPECT_TRUE(row.excluded.empty());
  }
}

Layout FiveLayout() {
  Layout layout;
  Status s = ParseLayoutJson(fuzz::FiveTransducerLayoutJson(), "five", &layout);
  if (!s.ok()) ADD_FAILURE() << s.message();
  return layout;
}

TEST(EstimateApp, NominalLayoutGivesTheTruePoses) {
  ExpectTruePoses(testing_util::NominalLayout(), false);
}

TEST(EstimateApp, VoltsGiveTheTruePoses) { ExpectTruePoses(testing_util::NominalLayout(), true); }

TEST(EstimateApp, FiveTransducersGiveTheTruePoses) { ExpectTruePoses(FiveLayout(), false); }

TEST(EstimateApp, ColumnsMatchedByIdInAnyOrder) {
  // FORMATS.md: readings columns in any order, matched by id; extra ignored.
  const Layout layout = testing_util::NominalLayout();
  Eigen::VectorXd r;
  PredictReadings(layout, Pose2(15.0, 0.5, DegToRad(10.0)), &r);
  char line[256];
  std::snprintf(line, sizeof(line), "T3,note,T1,t,T4,T2\n%.12f,x,%.12f,0.0,%.12f,%.12f\n", r[2],
                r[0], r[3], r[1]);
  std::istringstream in(line);
  StringSink sink;
  Status s = RunEstimation(layout, in, "r.csv", &sink, EstimateRunOptions());
  ASSERT_TRUE(s.ok()) << s.message();
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(sink.text(), "p.csv", &poses).ok());
  ASSERT_EQ(poses.rows.size(), 1u);
  EXPECT_EQ(poses.rows[0].status, PoseStatus::kOk) << poses.rows[0].message;
  EXPECT_NEAR(poses.rows[0].x, 15.0, 1e-6);
  EXPECT_NEAR(poses.rows[0].heading_deg, 10.0, 1e-6);
}

TEST(EstimateApp, RejectedOptionsAreAnError) {
  EstimateRunOptions options;
  options.estimator.false_alarm_probability = -1.0;
  std::istringstream in("t,T1,T2,T3,T4\n");
  StringSink sink;
  Status s = RunEstimation(testing_util::NominalLayout(), in, "r.csv", &sink, options);
  EXPECT_FALSE(s.ok());
  EXPECT_TRUE(sink.text().empty());
}

TEST(EstimateApp, ParsingAndFormattingAllocateNothingPerRow) {
  // The app's own per-row work (ReadingsParser::Parse, PosesCsvWriter) must
  // not touch the heap once its buffers have grown: ~13,000 rows of 24
  // transducers per run. (The estimator's own budget is measured in bench/.)
  // Readings with ReadingsRow's default 10 digits, as the simulator writes
  // them: fields of up to 15 characters (longer ones allocate nothing either
  // once the parser's buffers have grown: docs/FUZZING.md).
  const Layout layout = testing_util::NominalLayout();
  const std::string text = ReadingsText(layout, Path(200), false, 10);
  std::istringstream in(text);
  std::string line;
  line.reserve(1024);  // as RunEstimation does
  std::getline(in, line);
  ReadingsParser parser;
  ASSERT_TRUE(parser.Init(line, layout, "r.csv").ok());
  PosesCsvWriter writer(layout);
  PoseReport report;
  report.status = PoseStatus::kOk;
  report.transducers.resize(4);
  report.transducers[1].reason = "isolated";
  report.message = "a message longer than the small-string buffer of std::string";
  report.excluded_ids = "T2";
  Eigen::VectorXd readings(4);
  std::string row;
  row.reserve(1024);
  double t;
  int line_number = 1;
  long allocations_after_warmup = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line_number == 10) allocations_after_warmup = g_allocations.load();
    ASSERT_TRUE(parser.Parse(line, line_number, &t, &readings).ok());
    report.t = t;
    row.clear();
    writer.AppendRow(report, &row);
  }
  ASSERT_EQ(line_number, 201);
  EXPECT_EQ(g_allocations.load() - allocations_after_warmup, 0) << "heap allocations in 191 rows";
}

}  // namespace
}  // namespace wirepose

namespace wirepose {
namespace {

class NullSink : public TextSink {
 public:
  Status Write(const std::string&) override { return Status::Ok(); }
  Status Flush() override { return Status::Ok(); }
};

long RunAllocations(const Layout& layout, int rows) {
  const std::string text = ReadingsText(layout, Path(rows), false, 10);
  std::istringstream in(text);
  NullSink sink;
  const long before = g_allocations.load();
  Status s = RunEstimation(layout, in, "r.csv", &sink, EstimateRunOptions());
  const long after = g_allocations.load();
  EXPECT_TRUE(s.ok()) << s.message();
  return after - before;
}

TEST(EstimateApp, WholeRunAllocatesNothingPerRow) {
  // RunEstimation with the estimator (whose header promises no allocation per
  // Update in steady state): 200 more rows must not mean more allocations
  // (one per row would add 200; a few may come from buffers growing).
  for (const Layout& layout : {testing_util::NominalLayout(), FiveLayout()}) {
    const long short_run = RunAllocations(layout, 30);
    const long long_run = RunAllocations(layout, 230);
    EXPECT_LT(long_run - short_run, 20) << layout.num_transducers() << " transducers: " << short_run
                                        << " allocations for 30 rows, " << long_run << " for 230";
  }
}

}  // namespace
}  // namespace wirepose

namespace wirepose {
namespace {

// The data rows of a poses CSV text (header dropped), one string each.
std::vector<std::string> DataRows(const std::string& text) {
  std::vector<std::string> rows;
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) rows.push_back(line);
  return rows;
}

// Readings text of Path(n) with `bad` lines inserted before data row k (0-based).
std::string WithBadLines(const Layout& layout, int n,
                         const std::vector<std::pair<int, std::string>>& bad) {
  const std::string clean = ReadingsText(layout, Path(n), false);
  std::istringstream in(clean);
  std::string line, out;
  std::getline(in, line);
  out = line + "\n";
  int k = 0;
  while (std::getline(in, line)) {
    for (const auto& b : bad)
      if (b.first == k) out += b.second + "\n";
    out += line + "\n";
    ++k;
  }
  return out;
}

TEST(EstimateApp, MalformedRowsBecomeInvalidRowsAndTheStreamGoesOn) {
  // issue 17: one garbled line ended the online stream. Each bad line gives
  // one `invalid` row naming the reason; every good row gives exactly the
  // row a clean run gives (the estimator's state is kept across bad lines).
  const Layout layout = testing_util::NominalLayout();
  const int n = 30;
  const std::vector<std::pair<int, std::string>> bad = {
      {5, "1.0,12.3.4,10.0,10.0,12.8"},      // "12.3.4"
      {8, "1.5,12.8,10.0,10.0"},             // a field short
      {10, "0.4,12.8,10.0,10.0,12.8"},       // time backwards (row 10 is t = 2.0)
      {12, "nan,12.8,10.0,10.0,12.8"},       // time not finite
      {12, "inf,12.8,10.0,10.0,12.8"},       //
      {20, "4.0,12.8,\x01,10.0,12.8"},       // a control byte
      {25, "5.0,12.8,10.0,10.0,12.8,9.9"}};  // a field too many
  std::istringstream in(WithBadLines(layout, n, bad));
  StringSink sink;
  EstimateRunSummary summary;
  std::vector<std::string> notes;
  EstimateRunOptions options;
  options.note = [&notes](const std::string& text) { notes.push_back(text); };
  Status s = RunEstimation(layout, in, "r.csv", &sink, options, &summary);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.rows, n + static_cast<int>(bad.size()));
  EXPECT_EQ(summary.malformed, static_cast<int>(bad.size()));
  EXPECT_EQ(summary.invalid, static_cast<int>(bad.size()));
  EXPECT_EQ(summary.ok, n) << summary.ToString();
  EXPECT_EQ(notes.size(), bad.size());

  std::istringstream clean_in(ReadingsText(layout, Path(n), false));
  StringSink clean;
  ASSERT_TRUE(RunEstimation(layout, clean_in, "r.csv", &clean, EstimateRunOptions()).ok());
  const std::vector<std::string> got = DataRows(sink.text()), want = DataRows(clean.text());
  ASSERT_EQ(got.size(), want.size() + bad.size());
  PosesCsv poses;
  ASSERT_TRUE(ParsePosesCsv(sink.text(), "p.csv", &poses).ok());
  const char* reasons[] = {"reading \"12.3.4\" is not a number",
                           "4 fields; header has 5",  // the row message has no commas
                           "time goes backwards",
                           "time \"nan\" is not a finite number",
                           "time \"inf\" is not a finite number",
                           "byte 0x01",
                           "6 fields; header has 5"};
  size_t g = 0, w = 0, b = 0;
  for (int k = 0; k < n; ++k) {
    while (b < bad.size() && bad[b].first == k) {
      const PosesCsvRow& row = poses.rows[g];
      EXPECT_EQ(row.status, PoseStatus::kInvalid) << got[g];
      EXPECT_NE(row.message.find(reasons[b]), std::string::npos) << row.message;
      EXPECT_NE(row.message.find("r.csv:"), std::string::npos) << row.message;
      EXPECT_TRUE(std::isnan(row.x));
      ++g, ++b;
    }
    EXPECT_EQ(got[g], want[w]) << "data row " << k;
    ++g, ++w;
  }
  // Times: known when the t field is a finite number (the backwards row),
  // else nan.
  EXPECT_DOUBLE_EQ(poses.rows[10 + 2].t, 0.4);
  EXPECT_TRUE(std::isnan(poses.rows[12 + 3].t));
}

TEST(EstimateApp, StrictStopsAtTheFirstMalformedRow) {
  const Layout layout = testing_util::NominalLayout();
  std::istringstream in(WithBadLines(layout, 10, {{4, "0.8,12.3.4,10.0,10.0,12.8"}}));
  StringSink sink;
  EstimateRunOptions options;
  options.strict = true;
  EstimateRunSummary summary;
  Status s = RunEstimation(layout, in, "r.csv", &sink, options, &summary);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "r.csv:6: column T1: reading \"12.3.4\" is not a number");
  EXPECT_EQ(summary.rows, 4);
  EXPECT_EQ(DataRows(sink.text()).size(), 4u);
}

TEST(EstimateApp, HeaderErrorsStillStop) {
  const Layout layout = testing_util::NominalLayout();
  std::istringstream in("t,T1,T2,T4\n0,1,2,3\n");
  StringSink sink;
  Status s = RunEstimation(layout, in, "r.csv", &sink, EstimateRunOptions());
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no column for transducer \"T3\""), std::string::npos);
}

// Readings with the sampling columns (docs/formats.md) on every row.
std::string WithSampling(const std::string& text, const std::string& delay,
                         const std::string& jitter, int change_at = -1) {
  std::istringstream in(text);
  std::string line, out;
  std::getline(in, line);
  out = line + ",reading_delay_s,reading_time_jitter_s\n";
  int k = 0;
  while (std::getline(in, line)) {
    out += line + "," + (k == change_at ? "0.2" : delay) + "," + jitter + "\n";
    ++k;
  }
  return out;
}

TEST(EstimateApp, ReadingsSamplingColumnsSetTheEstimatorsSampling) {
  const Layout layout = testing_util::NominalLayout();
  const std::string plain = ReadingsText(layout, Path(40), false, 10);
  // Reference: the options given directly.
  EstimateRunOptions told;
  told.estimator.reading_delay_s = 0.1;
  told.estimator.reading_time_jitter_s = 0.0577;
  std::istringstream a(plain);
  StringSink want;
  ASSERT_TRUE(RunEstimation(layout, a, "r.csv", &want, told).ok());
  // The same through the columns.
  std::istringstream b(WithSampling(plain, "0.1", "0.0577"));
  StringSink got;
  EstimateRunSummary summary;
  ASSERT_TRUE(RunEstimation(layout, b, "r.csv", &got, EstimateRunOptions(), &summary).ok());
  EXPECT_TRUE(summary.sampling_columns);
  EXPECT_TRUE(summary.sampling_applied);
  EXPECT_EQ(summary.reading_delay_s, 0.1);
  EXPECT_EQ(got.text(), want.text());
  // Ignored when the caller says so: the same as no columns at all.
  std::istringstream c(WithSampling(plain, "0.1", "0.0577"));
  StringSink ignored;
  EstimateRunOptions not_from_file;
  not_from_file.sampling_from_readings = false;
  ASSERT_TRUE(RunEstimation(layout, c, "r.csv", &ignored, not_from_file, &summary).ok());
  EXPECT_FALSE(summary.sampling_applied);
  std::istringstream d(plain);
  StringSink none;
  ASSERT_TRUE(RunEstimation(layout, d, "r.csv", &none, EstimateRunOptions()).ok());
  EXPECT_EQ(ignored.text(), none.text());
  EXPECT_NE(none.text(), want.text());  // the sampling model changes the poses
  // A row whose sampling differs from the first row's is malformed.
  std::istringstream e(WithSampling(plain, "0.1", "0.0577", 7));
  StringSink changed;
  ASSERT_TRUE(RunEstimation(layout, e, "r.csv", &changed, EstimateRunOptions(), &summary).ok());
  EXPECT_EQ(summary.malformed, 1);
  EXPECT_NE(DataRows(changed.text())[7].find("one sampling model per run"), std::string::npos);
}

TEST(EstimateApp, ACloseMisspellingOfAColumnIsNoted) {
  const Layout layout = testing_util::NominalLayout();
  std::string text = ReadingsText(layout, Path(3), false);
  text.replace(0, text.find('\n'), "t,T1,T2,T3,T4,readng_delay_s,stamp");
  std::string rows;
  std::istringstream in0(text);
  std::string line;
  std::getline(in0, line);
  rows = line + "\n";
  while (std::getline(in0, line)) rows += line + ",0.1,a\n";
  std::istringstream in(rows);
  StringSink sink;
  std::vector<std::string> notes;
  EstimateRunOptions options;
  options.note = [&notes](const std::string& t) { notes.push_back(t); };
  ASSERT_TRUE(RunEstimation(layout, in, "r.csv", &sink, options).ok());
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_EQ(notes[0],
            "r.csv:1: column readng_delay_s: column not read (did you mean \"reading_delay_s\"?)");
}

}  // namespace
}  // namespace wirepose
