#include "io/estimate_run.h"

#include <cmath>
#include <cstdio>
#include <vector>

#include "io/poses_csv.h"
#include "io/readings_csv.h"

namespace wirepose {
namespace {

// A byte that has no place in a CSV text file (tab and CR are tolerated).
// Returns its offset, or -1.
int FindControlByte(const std::string& line) {
  for (size_t i = 0; i < line.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(line[i]);
    if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7f) return static_cast<int>(i);
  }
  return -1;
}

// IsBlankLine without its copy of the line (this runs on every row).
bool Blank(const std::string& line) {
  for (char c : line) {
    if (c != ' ' && c != '\t' && c != '\r' && c != '\n') return false;
  }
  return true;
}

Status NotText(const std::string& source, int line_number, const std::string& line, int offset) {
  char byte[8];
  std::snprintf(byte, sizeof(byte), "0x%02x",
                static_cast<unsigned>(static_cast<unsigned char>(line[offset])));
  return InvalidArgument(source + ":" + std::to_string(line_number) + ": byte " + byte +
                         " at column " + std::to_string(offset + 1) + ": not a CSV text file");
}

}  // namespace

std::string EstimateRunSummary::ToString() const {
  return std::to_string(rows) + " rows: " + std::to_string(ok) + " ok, " +
         std::to_string(excluded) + " excluded, " + std::to_string(alarm) + " alarm, " +
         std::to_string(invalid) + " invalid";
}

Status VoltsToReadings(const Layout& layout, Eigen::VectorXd* values) {
  if (values->size() != layout.num_transducers()) {
    return InvalidArgument("volts: " + std::to_string(values->size()) + " values for " +
                           std::to_string(layout.num_transducers()) + " transducers");
  }
  for (int i = 0; i < layout.num_transducers(); ++i) {
    const Transducer& t = layout.transducers[i];
    if (!t.calibration) {
      return InvalidArgument("transducer \"" + t.id +
                             "\" has no calibration: readings in volts cannot be converted");
    }
    // FORMATS.md: reading = (volts - offset_v) / slope_v_per_unit.
    (*values)[i] = ((*values)[i] - t.calibration->offset_v) / t.calibration->slope_v_per_unit;
  }
  return Status::Ok();
}

Status RunEstimation(const Layout& layout, std::istream& readings, const std::string& source,
                     TextSink* sink, const EstimateRunOptions& options,
                     EstimateRunSummary* summary) {
  EstimateRunSummary local_summary;
  if (summary == nullptr) summary = &local_summary;
  *summary = EstimateRunSummary();

  Status s = ValidateLayout(layout, "layout");
  if (!s.ok()) return s;
  if (options.volts) {
    for (const Transducer& t : layout.transducers) {
      if (!t.calibration) {
        return InvalidArgument("--volts: transducer \"" + t.id +
                               "\" has no calibration in the layout (calibration.offset_v, "
                               "calibration.slope_v_per_unit)");
      }
    }
  }

  PoseEstimator estimator(layout, options.estimator);
  if (!estimator.status().ok()) return estimator.status();

  // Header: the first line that is not blank.
  std::string line;
  line.reserve(1024);  // grows once for longer lines, then reused
  int line_number = 0;
  bool have_header = false;
  while (std::getline(readings, line)) {
    ++line_number;
    if (line_number == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
    const int bad = FindControlByte(line);
    if (bad >= 0) return NotText(source, line_number, line, bad);
    if (Blank(line)) continue;
    have_header = true;
    break;
  }
  if (!have_header) {
    return InvalidArgument(
        source + ": empty input: no header line (expected t," +
        (layout.transducers.empty() ? std::string("...") : layout.transducers[0].id) + ",...)");
  }
  ReadingsParser parser;
  s = parser.Init(line, layout, source);
  if (!s.ok()) return s;

  PosesCsvWriter writer(layout);
  if (!(s = sink->Write(writer.Header())).ok()) return s;
  if (options.flush_every_row && !(s = sink->Flush()).ok()) return s;

  Eigen::VectorXd values(layout.num_transducers());
  std::string row;
  row.reserve(256 + 64 * layout.num_transducers());
  double t = 0.0;
  while (std::getline(readings, line)) {
    ++line_number;
    const int bad = FindControlByte(line);
    if (bad >= 0) return NotText(source, line_number, line, bad);
    if (Blank(line)) continue;
    if (options.max_rows > 0 && summary->rows >= options.max_rows) break;
    if (!(s = parser.Parse(line, line_number, &t, &values)).ok()) return s;
    if (options.volts && !(s = VoltsToReadings(layout, &values)).ok()) {
      return InvalidArgument(source + ":" + std::to_string(line_number) + ": " + s.message());
    }
    const PoseReport& report = estimator.Update(t, values);
    row.clear();
    writer.AppendRow(report, &row);
    if (!(s = sink->Write(row)).ok()) return s;
    if (options.flush_every_row && !(s = sink->Flush()).ok()) return s;
    ++summary->rows;
    switch (report.status) {
      case PoseStatus::kOk:
        ++summary->ok;
        break;
      case PoseStatus::kExcluded:
        ++summary->excluded;
        break;
      case PoseStatus::kAlarm:
        ++summary->alarm;
        break;
      case PoseStatus::kInvalid:
        ++summary->invalid;
        break;
    }
  }
  if (readings.bad()) return IoError(source + ":" + std::to_string(line_number) + ": read failed");
  return sink->Flush();
}

}  // namespace wirepose
