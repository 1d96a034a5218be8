// Corpus replay: every seed file of the fuzzers (tests/fuzz/corpus/) goes
// through the fuzzers' bodies (tests/fuzz/fuzz_bodies.h: no crash, and the
// properties listed there), so the normal suite checks what the fuzzers check
// on the seeds and on every reproducer added to the corpus. Files named bad_*
// must be refused, odd_* may go either way, the others must be accepted. Then
// hand-written malformed inputs with the messages they must give.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "common/file_util.h"
#include "estimator/layout.h"
#include "io/estimate_run.h"
#include "tests/estimator/test_util.h"
#include "tests/fuzz/fuzz_bodies.h"

namespace wirepose {
namespace {

std::vector<std::string> CorpusFiles(const std::string& kind) {
  std::vector<std::string> files;
  const std::string dir = testing_util::SourcePath("tests/fuzz/corpus/" + kind);
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.is_regular_file()) files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// bad_*: must be refused; odd_*: legal but unusual, either way (only the fuzz
// properties); any other name: must be accepted.
bool IsBad(const std::string& path) {
  return std::filesystem::path(path).filename().string().compare(0, 4, "bad_") == 0;
}
bool IsOdd(const std::string& path) {
  return std::filesystem::path(path).filename().string().compare(0, 4, "odd_") == 0;
}

std::string Read(const std::string& path) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) ADD_FAILURE() << s.message();
  return text;
}

Layout EmbeddedLayout(bool five) {
  Layout layout;
  Status s = ParseLayoutJson(five ? fuzz::FiveTransducerLayoutJson() : fuzz::NominalLayoutJson(),
                             "embedded", &layout);
  if (!s.ok()) ADD_FAILURE() << s.message();
  return layout;
}

// Strict by default: a malformed data row stops the run (its message is
// checked below); the surviving, non-strict run is checked on its own.
Status RunText(const Layout& layout, const std::string& text, bool volts = false,
               std::string* output = nullptr, EstimateRunSummary* summary = nullptr,
               bool strict = true) {
  std::istringstream in(text);
  StringSink sink;
  EstimateRunOptions options;
  options.volts = volts;
  options.strict = strict;
  Status s = RunEstimation(layout, in, "in.csv", &sink, options, summary);
  if (output != nullptr) *output = sink.text();
  return s;
}

TEST(ParserCorpus, LayoutCorpusHoldsTheFuzzProperties) {
  const std::vector<std::string> files = CorpusFiles("layout");
  ASSERT_GE(files.size(), 10u);
  for (const std::string& path : files) {
    const std::string text = Read(path);
    EXPECT_EQ(fuzz::FuzzLayout(text), "") << path;
    Layout layout;
    Status s = ParseLayoutJson(text, "corpus.json", &layout);
    if (IsBad(path)) {
      EXPECT_FALSE(s.ok()) << path << " was accepted";
      // "corpus.json: ..." or "corpus.json:LINE:COLUMN: ..." (syntax errors).
      EXPECT_EQ(s.message().compare(0, 12, "corpus.json:"), 0) << s.message();
    } else if (!IsOdd(path)) {
      EXPECT_TRUE(s.ok()) << path << ": " << s.message();
    }
  }
}

TEST(ParserCorpus, ReadingsCorpusHoldsTheFuzzProperties) {
  const std::vector<std::string> files = CorpusFiles("readings");
  ASSERT_GE(files.size(), 10u);
  for (const std::string& path : files) {
    const std::string text = Read(path);
    EXPECT_EQ(fuzz::FuzzReadings(text), "") << path;
    const bool five = text.substr(0, text.find('\n')).find("T5") != std::string::npos;
    std::string output;
    EstimateRunSummary summary;
    Status s = RunText(EmbeddedLayout(five), text, false, &output, &summary);
    if (IsBad(path)) {
      EXPECT_FALSE(s.ok()) << path << " was accepted";
      EXPECT_NE(s.message().find("in.csv"), std::string::npos) << s.message();
      // Not strict: a header error still stops the run; a bad data row
      // becomes an invalid row and the run goes on, one row out per row in.
      std::string survived;
      EstimateRunSummary kept;
      const Status run = RunText(EmbeddedLayout(five), text, false, &survived, &kept, false);
      if (run.ok()) {
        EXPECT_GE(kept.malformed, 1) << path;
        std::istringstream lines(text);
        std::string line;
        int data_rows = -1;
        while (std::getline(lines, line)) data_rows += !IsBlankLine(line);
        EXPECT_EQ(kept.rows, data_rows) << path;
        EXPECT_EQ(std::count(survived.begin(), survived.end(), '\n'), data_rows + 1) << path;
      } else {
        EXPECT_EQ(run.message(), s.message()) << path;  // the same header error
      }
    } else if (!IsOdd(path) || s.ok()) {
      ASSERT_TRUE(s.ok()) << path << ": " << s.message();
      // One poses row per data row (non-blank lines after the header).
      std::istringstream in(text);
      std::string line;
      int data_rows = -1;
      while (std::getline(in, line)) {
        if (!IsBlankLine(line)) ++data_rows;
      }
      EXPECT_EQ(summary.rows, data_rows) << path;
      EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), data_rows + 1) << path;
    }
  }
}

void ExpectRunError(const std::string& text, const std::string& needle, bool volts = false,
                    bool five = false) {
  Status s = RunText(EmbeddedLayout(five), text, volts);
  EXPECT_FALSE(s.ok()) << text;
  EXPECT_NE(s.message().find(needle), std::string::npos)
      << "message: " << s.message() << "\nexpected to contain: " << needle;
}

TEST(ParserCorpus, MalformedReadingsGiveMessagesNamingTheLine) {
  const std::string h = "t,T1,T2,T3,T4\n";
  ExpectRunError("", "in.csv: empty input: no header line");
  ExpectRunError("\n\n", "in.csv: empty input");
  ExpectRunError("t,T1,T2,T3\n0,1,2,3\n", "in.csv:1: no column for transducer \"T4\"");
  ExpectRunError("x,T1,T2,T3,T4\n", "in.csv:1: header has no column \"t\"");
  ExpectRunError("t,T1,T1,T2,T3,T4\n", "in.csv:1: column T1: duplicate column");
  ExpectRunError(std::string("t,T1\0,T2", 9), "in.csv:1: byte 0x00 at column 5: not a CSV");
  ExpectRunError(h + "0,10,12,12,10\n0.2,10,12\x01,12,10\n", "in.csv:3: byte 0x01");
  ExpectRunError(h + "0,10,12,12,10\n\nlater,10,12,12,10\n",
                 "in.csv:4: column t: time \"later\" is not a finite number");
  ExpectRunError(h + "0.4,10,12,12,10\n0.2,10,12,12,10\n",
                 "in.csv:3: column t: time goes backwards");
  ExpectRunError(h + "0,10,12,12,ten\n", "in.csv:2: column T4: reading \"ten\" is not a number");
  ExpectRunError(h + "0,10,12,12\n", "in.csv:2: 4 fields, header has 5");
  // --volts needs every transducer's calibration (T5 of the five layout has none).
  ExpectRunError("t,T1,T2,T3,T4,T5\n0,2,2,2,2,2\n", "transducer \"T5\" has no calibration", true,
                 true);
}

TEST(ParserCorpus, VoltsConvertThroughEachCalibration) {
  // FORMATS.md: reading = (volts - offset_v) / slope_v_per_unit; T1 of the
  // nominal layout: offset 0.03460 V, slope 0.155364 V/ft (appendix B).
  const Layout layout = EmbeddedLayout(false);
  Eigen::VectorXd v(4);
  v << 0.03460 + 0.155364 * 12.5, 0.02820, std::nan(""), 0.02780 + 0.155904 * 40.0;
  ASSERT_TRUE(VoltsToReadings(layout, &v).ok());
  EXPECT_NEAR(v[0], 12.5, 1e-12);
  EXPECT_NEAR(v[1], 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(v[2]));  // a missing reading stays missing
  EXPECT_NEAR(v[3], 40.0, 1e-12);
  Eigen::VectorXd wrong_size(3);
  EXPECT_FALSE(VoltsToReadings(layout, &wrong_size).ok());
}

TEST(ParserCorpus, RowsBeforeAnErrorAreWrittenAndCounted) {
  std::string output;
  EstimateRunSummary summary;
  Status s = RunText(EmbeddedLayout(false),
                     "t,T1,T2,T3,T4\n0,12.8,10.0,10.0,12.8\n0.2,12.8,10.0,10.0,12.8\n0.1,1,1,1,1\n",
                     false, &output, &summary);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(summary.rows, 2);
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 3);  // header + 2 rows
  // Not strict: the third row is an invalid row and the run completes.
  s = RunText(EmbeddedLayout(false),
              "t,T1,T2,T3,T4\n0,12.8,10.0,10.0,12.8\n0.2,12.8,10.0,10.0,12.8\n0.1,1,1,1,1\n", false,
              &output, &summary, /*strict=*/false);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(summary.rows, 3);
  EXPECT_EQ(summary.malformed, 1);
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 4);
}

TEST(ParserCorpus, MalformedLayoutsGiveMessagesNamingTheKey) {
  auto expect = [](const std::string& text, const std::string& needle) {
    Layout layout;
    Status s = ParseLayoutJson(text, "x.json", &layout);
    EXPECT_FALSE(s.ok()) << text;
    EXPECT_NE(s.message().find(needle), std::string::npos)
        << "message: " << s.message() << "\nexpected to contain: " << needle;
  };
  expect("", "x.json:1:1: not valid JSON");
  expect("{", "x.json:1:2: not valid JSON");
  expect("[1]", "x.json: top level must be a JSON object");
  expect(R"({"anchors": []})", "x.json: units: missing");
  expect(R"({"units": "ft", "attachments": [], "transducers": []})", "x.json: anchors: missing");
  expect(R"({"units": "ft", "anchors": {}, "attachments": [], "transducers": []})",
         "x.json: anchors: must be an array");
  expect(R"({"units": "ft", "anchors": [{"id": "A", "xyz": [0, "1", 0]}],
             "attachments": [], "transducers": []})",
         "x.json: anchors[0].xyz[1]: must be a number");
  expect(R"({"units": "ft", "anchors": [], "attachments": [], "transducers": []})",
         "at least 3 are needed");
}

}  // namespace
}  // namespace wirepose
