// The bodies of the parser fuzzers, shared by the libFuzzer entry points
// (tests/fuzz/*_fuzz.cc) and the corpus replay test of the normal suite
// (tests/io/parser_corpus_test.cc).
//
// Each body feeds one input through a parser and the code behind it and
// checks properties that must hold for ANY input; it returns "" when they
// hold, else a description of the first violation (the fuzzer aborts on it,
// the replay test fails with it). Crashes, leaks and undefined behaviour are
// the sanitizers' business.
//
// FuzzLayout(text): ParseLayoutJson either refuses with a message prefixed by
//   the source ("fuzz.json: ", or "fuzz.json:LINE:COLUMN: " for a syntax
//   error), or gives a layout that ValidateLayout accepts, whose LayoutToJson
//   text parses back to the same JSON text; the estimator then runs on it
//   (readings predicted at one pose, then all missing) and reports a finite
//   pose for every ok / excluded status.
// FuzzReadings(text): for the nominal layout (or a 5-transducer layout when
//   the header names T5), ReadingsParser either refuses a line with a message
//   naming the source and the line, or gives one reading per transducer, a
//   finite time that never goes backwards; RunEstimation (readings, then
//   volts) either fails naming the source, or writes one poses row per data
//   row that ParsePosesCsv reads back, with a finite pose for every ok /
//   excluded row. An input whose header is refused also runs behind a valid
//   header, so that mutated rows reach the estimator.
#ifndef WIREPOSE_TESTS_FUZZ_FUZZ_BODIES_H_
#define WIREPOSE_TESTS_FUZZ_FUZZ_BODIES_H_

#include <Eigen/Core>
#include <cmath>
#include <sstream>
#include <string>

#include "estimator/cable_model.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "io/estimate_run.h"
#include "io/poses_csv.h"
#include "io/readings_csv.h"

namespace wirepose {
namespace fuzz {

// data/layouts/ic9254_nominal.json (SCENARIO.md), embedded so that a fuzzer
// binary runs anywhere.
inline const char* NominalLayoutJson() {
  return R"({"name": "ic9254-nominal", "units": "ft",
  "anchors": [{"id": "A1", "xyz": [0.0, -4.0, 4.0]}, {"id": "A2", "xyz": [0.0, 4.0, 4.0]}],
  "attachments": [{"id": "M9", "xyz": [0.0, 4.0, 3.5]}, {"id": "M10", "xyz": [0.0, -4.0, 3.5]}],
  "transducers": [
    {"id": "T1", "anchor": "A1", "attachment": "M9", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.03460, "slope_v_per_unit": 0.155364}},
    {"id": "T2", "anchor": "A1", "attachment": "M10", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.02820, "slope_v_per_unit": 0.15564}},
    {"id": "T3", "anchor": "A2", "attachment": "M9", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.03080, "slope_v_per_unit": 0.155376}},
    {"id": "T4", "anchor": "A2", "attachment": "M10", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.02780, "slope_v_per_unit": 0.155904}}]})";
}

// Five transducers, a third anchor low on the floor and a third attachment
// forward on the body; T5 has no calibration (so --volts is refused).
inline const char* FiveTransducerLayoutJson() {
  return R"({"name": "five", "units": "ft",
  "anchors": [{"id": "A1", "xyz": [0, -4, 4]}, {"id": "A2", "xyz": [0, 4, 4]},
              {"id": "A3", "xyz": [-2, 0, 1]}],
  "attachments": [{"id": "M1", "xyz": [0, 4, 3.5]}, {"id": "M2", "xyz": [0, -4, 3.5]},
                  {"id": "M3", "xyz": [10, 0, 2]}],
  "transducers": [
    {"id": "T1", "anchor": "A1", "attachment": "M1", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.0346, "slope_v_per_unit": 0.155364}},
    {"id": "T2", "anchor": "A1", "attachment": "M2", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.0282, "slope_v_per_unit": 0.15564}},
    {"id": "T3", "anchor": "A2", "attachment": "M1", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.0308, "slope_v_per_unit": 0.155376}},
    {"id": "T4", "anchor": "A2", "attachment": "M2", "range": 62.5, "sigma": 0.0208,
     "calibration": {"offset_v": 0.0278, "slope_v_per_unit": 0.155904}},
    {"id": "T5", "anchor": "A3", "attachment": "M3", "range": 62.5, "sigma": 0.0208}]})";
}

// Bounds on the work one input may cause (the fuzzer flags slow inputs).
constexpr int kMaxRows = 64;
constexpr int kMaxLayoutTransducers = 32;

inline bool PoseFinite(const PoseReport& r) {
  return std::isfinite(r.pose.x) && std::isfinite(r.pose.y) && std::isfinite(r.pose.heading_rad);
}

inline std::string CheckReport(const PoseReport& r, int num_transducers) {
  if (static_cast<int>(r.transducers.size()) != num_transducers) {
    return "report has " + std::to_string(r.transducers.size()) + " transducers for " +
           std::to_string(num_transducers);
  }
  if ((r.status == PoseStatus::kOk || r.status == PoseStatus::kExcluded) && !PoseFinite(r)) {
    return std::string("status ") + PoseStatusName(r.status) + " with a non-finite pose";
  }
  return "";
}

inline std::string FuzzLayout(const std::string& text) {
  Layout layout;
  Status s = ParseLayoutJson(text, "fuzz.json", &layout);
  if (!s.ok()) {
    // "fuzz.json: ..." or, for a syntax error, "fuzz.json:LINE:COLUMN: ...".
    if (s.message().compare(0, 10, "fuzz.json:") != 0) {
      return "refusal without the source prefix: " + s.message();
    }
    return "";
  }
  Status v = ValidateLayout(layout, "fuzz.json");
  if (!v.ok()) return "parsed layout fails ValidateLayout: " + v.message();
  const std::string json = LayoutToJson(layout);
  Layout again;
  s = ParseLayoutJson(json, "again.json", &again);
  if (!s.ok()) return "LayoutToJson text does not parse back: " + s.message() + "\n" + json;
  if (LayoutToJson(again) != json) return "LayoutToJson is not a fixed point:\n" + json;
  if (layout.num_transducers() > kMaxLayoutTransducers) return "";

  PoseEstimator estimator(layout);
  if (!estimator.status().ok()) return "";
  Eigen::VectorXd readings;
  PredictReadings(layout, Pose2(10.0, 1.0, 0.1), &readings);
  std::string problem = CheckReport(estimator.Update(0.0, readings), layout.num_transducers());
  if (!problem.empty()) return "predicted readings: " + problem;
  readings.setConstant(std::nan(""));
  problem = CheckReport(estimator.Update(0.2, readings), layout.num_transducers());
  if (!problem.empty()) return "missing readings: " + problem;
  return "";
}

inline std::string CheckRun(const Layout& layout, const std::string& text, bool volts) {
  std::istringstream in(text);
  StringSink sink;
  EstimateRunOptions options;
  options.volts = volts;
  options.max_rows = kMaxRows;
  EstimateRunSummary summary;
  Status s = RunEstimation(layout, in, "fuzz.csv", &sink, options, &summary);
  if (!s.ok()) {
    if (s.message().find("fuzz.csv") == std::string::npos &&
        s.message().find("calibration") == std::string::npos) {
      return "run failed without naming the source: " + s.message();
    }
    return "";
  }
  PosesCsv poses;
  s = ParsePosesCsv(sink.text(), "out.csv", &poses);
  if (!s.ok()) return "poses output does not parse back: " + s.message();
  if (static_cast<int>(poses.rows.size()) != summary.rows) {
    return std::to_string(poses.rows.size()) + " poses rows for " + std::to_string(summary.rows) +
           " data rows";
  }
  if (summary.ok + summary.excluded + summary.alarm + summary.invalid != summary.rows) {
    return "summary counts do not add up: " + summary.ToString();
  }
  for (const PosesCsvRow& row : poses.rows) {
    if ((row.status == PoseStatus::kOk || row.status == PoseStatus::kExcluded) &&
        !(std::isfinite(row.x) && std::isfinite(row.y) && std::isfinite(row.heading_deg))) {
      return "out.csv:" + std::to_string(row.line_number) + ": non-finite pose with status " +
             PoseStatusName(row.status);
    }
  }
  return "";
}

inline std::string FuzzReadings(const std::string& text) {
  const std::string first_line = text.substr(0, text.find('\n'));
  const bool five = first_line.find("T5") != std::string::npos;
  Layout layout;
  Status s =
      ParseLayoutJson(five ? FiveTransducerLayoutJson() : NominalLayoutJson(), "embedded", &layout);
  if (!s.ok()) return "embedded layout: " + s.message();

  // The parser alone, line by line.
  std::istringstream in(text);
  std::string line;
  ReadingsParser parser;
  int line_number = 0;
  bool have_header = false;
  bool have_t = false;
  double previous_t = 0.0;
  int rows = 0;
  bool header_ok = false;
  while (std::getline(in, line) && rows < 4 * kMaxRows) {
    ++line_number;
    if (!have_header) {
      have_header = true;
      s = parser.Init(line, layout, "fuzz.csv");
      if (!s.ok()) {
        if (s.message().compare(0, 11, "fuzz.csv:1:") != 0) {
          return "header refusal does not name fuzz.csv:1: " + s.message();
        }
        break;
      }
      header_ok = true;
      if (parser.num_transducers() != layout.num_transducers()) {
        return "parser has " + std::to_string(parser.num_transducers()) + " transducers";
      }
      continue;
    }
    double t = 0.0;
    Eigen::VectorXd readings;
    ++rows;
    s = parser.Parse(line, line_number, &t, &readings);
    if (!s.ok()) {
      const std::string where = "fuzz.csv:" + std::to_string(line_number) + ":";
      if (s.message().compare(0, where.size(), where) != 0) {
        return "line refusal does not name " + where + " " + s.message();
      }
      continue;  // the parser may go on after a bad line
    }
    if (readings.size() != layout.num_transducers()) return "wrong readings size";
    if (!std::isfinite(t)) return "non-finite time accepted";
    if (have_t && t < previous_t) return "time going backwards accepted";
    have_t = true;
    previous_t = t;
  }

  // The whole pipeline, readings then volts.
  std::string problem = CheckRun(layout, text, false);
  if (!problem.empty()) return problem;
  problem = CheckRun(layout, text, true);
  if (!problem.empty()) return "--volts: " + problem;
  // Most mutated headers are refused; to reach the estimator with mutated
  // rows as well, such inputs also run behind a valid header.
  if (!header_ok) {
    problem = CheckRun(layout, ReadingsHeader(layout) + text, false);
    if (!problem.empty()) return "behind a valid header: " + problem;
  }
  return "";
}

}  // namespace fuzz
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_FUZZ_FUZZ_BODIES_H_
