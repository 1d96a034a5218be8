#include "io/estimate_run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "common/csv_table.h"
#include "common/strict_json.h"
#include "common/text_format.h"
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
  std::string s = std::to_string(rows) + " rows: " + std::to_string(ok) + " ok, " +
                  std::to_string(excluded) + " excluded, " + std::to_string(alarm) + " alarm, " +
                  std::to_string(invalid) + " invalid";
  if (malformed > 0) s += " (" + std::to_string(malformed) + " of them malformed input rows)";
  return s;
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

namespace {

// The optional sampling columns (docs/formats.md).
constexpr char kDelayColumn[] = "reading_delay_s";
constexpr char kJitterColumn[] = "reading_time_jitter_s";

// The time of a row that did not parse, when its t field is still a finite
// number (a time going backwards, a bad reading); NaN otherwise.
double RowTime(const std::string& line, int t_column) {
  std::vector<std::string> fields;
  SplitCsvLine(line, &fields);
  double t = std::numeric_limits<double>::quiet_NaN();
  if (t_column >= 0 && t_column < static_cast<int>(fields.size()) &&
      ParseDouble(fields[t_column], &t) && std::isfinite(t))
    return t;
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

Status RunEstimation(const Layout& layout, std::istream& readings, const std::string& source,
                     TextSink* sink, const EstimateRunOptions& options,
                     EstimateRunSummary* summary) {
  EstimateRunSummary local_summary;
  if (summary == nullptr) summary = &local_summary;
  *summary = EstimateRunSummary();
  auto note = [&](const std::string& text) {
    if (options.note) options.note(text);
  };

  Status s = ValidateLayout(layout, "layout");
  if (!s.ok()) return s;
  std::vector<std::string> ids;
  for (const Transducer& t : layout.transducers) ids.push_back(t.id);
  summary->details = RunSummary(ids);
  if (options.volts) {
    for (const Transducer& t : layout.transducers) {
      if (!t.calibration) {
        return InvalidArgument("--volts: transducer \"" + t.id +
                               "\" has no calibration in the layout (calibration.offset_v, "
                               "calibration.slope_v_per_unit)");
      }
    }
  }

  PoseEstimatorOptions estimator_options = options.estimator;
  PoseEstimator estimator(layout, estimator_options);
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

  // The header's other columns: the sampling ones, and a note for a name
  // close to one that is read (a typo would otherwise be ignored silently).
  std::vector<std::string> header;
  SplitCsvLine(line, &header);
  std::vector<std::string> known = ids;
  for (const char* name : {"t", kDelayColumn, kJitterColumn, "roll_deg", "pitch_deg"})
    known.emplace_back(name);
  int t_column = -1, delay_column = -1, jitter_column = -1;
  for (int i = 0; i < static_cast<int>(header.size()); ++i) {
    const std::string& name = header[i];
    if (name == "t") t_column = i;
    if (name == kDelayColumn) delay_column = i;
    if (name == kJitterColumn) jitter_column = i;
    if (std::find(known.begin(), known.end(), name) != known.end()) continue;
    // Only when the name it resembles is not there itself (T5 beside T1 is
    // another transducer, not a typo).
    const std::string near = ClosestName(name, known);
    if (!near.empty() && std::find(header.begin(), header.end(), near) == header.end()) {
      note(CsvWhere(source, line_number, name) + ": column not read (did you mean \"" + near +
           "\"?)");
    }
  }
  const bool sampling_columns = delay_column >= 0 || jitter_column >= 0;
  summary->sampling_columns = sampling_columns;

  PosesCsvWriter writer(layout, options.estimator.full_pose_from_cables);
  if (!(s = sink->Write(writer.Header())).ok()) return s;
  if (options.flush_every_row && !(s = sink->Flush()).ok()) return s;

  Eigen::VectorXd values(layout.num_transducers());
  std::string row;
  row.reserve(256 + 64 * layout.num_transducers());
  std::vector<std::string> fields;
  double t = 0.0;
  // A malformed row: one `invalid` row with the reason, the estimator not
  // called; or, strict, the end of the run.
  PoseReport invalid;
  invalid.status = PoseStatus::kInvalid;
  invalid.transducers.resize(layout.num_transducers());
  for (TransducerReport& tr : invalid.transducers) tr.reason = "unused";
  auto malformed = [&](double row_t, const std::string& reason) -> Status {
    if (options.strict) return InvalidArgument(reason);
    invalid.t = row_t;
    invalid.message = reason + " (row not used; the estimator's state is kept)";
    row.clear();
    writer.AppendRow(invalid, &row);
    Status w = sink->Write(row);
    if (w.ok() && options.flush_every_row) w = sink->Flush();
    if (!w.ok()) return w;
    ++summary->rows;
    ++summary->invalid;
    ++summary->malformed;
    summary->details.AddMalformed(row_t, reason);
    note(reason + ": written as an invalid row, the run goes on");
    return Status::Ok();
  };
  AttitudeReading attitude;
  bool sampling_known = false;
  double delay = 0.0, jitter = 0.0;
  auto sampling_value = [&](int column, double fallback, double* value) -> std::string {
    *value = fallback;
    if (column < 0) return "";
    const std::string& f = column < static_cast<int>(fields.size()) ? fields[column] : "";
    if (!ParseDouble(f, value) || !std::isfinite(*value) || *value < 0) {
      return CsvWhere(source, line_number, header[column]) + ": \"" + f +
             "\" is not a finite number >= 0 (seconds)";
    }
    return "";
  };
  while (std::getline(readings, line)) {
    ++line_number;
    if (Blank(line)) continue;
    if (options.max_rows > 0 && summary->rows >= options.max_rows) break;
    const int bad = FindControlByte(line);
    if (bad >= 0) {
      if (!(s = malformed(std::numeric_limits<double>::quiet_NaN(),
                          NotText(source, line_number, line, bad).message()))
               .ok())
        return s;
      continue;
    }
    if (!(s = parser.Parse(line, line_number, &t, &values, &attitude)).ok()) {
      if (!(s = malformed(RowTime(line, t_column), s.message())).ok()) return s;
      continue;
    }
    if (sampling_columns) {
      SplitCsvLine(line, &fields);
      double d = 0, j = 0;
      std::string why = sampling_value(delay_column, estimator_options.reading_delay_s, &d);
      if (why.empty())
        why = sampling_value(jitter_column, estimator_options.reading_time_jitter_s, &j);
      if (why.empty() && sampling_known && (d != delay || j != jitter)) {
        why = CsvWhere(source, line_number, "") + ": sampling columns " + kDelayColumn + "=" +
              fields[delay_column >= 0 ? delay_column : jitter_column] +
              " etc. differ from the first row's: one sampling model per run";
      }
      if (!why.empty()) {
        if (!(s = malformed(t, why)).ok()) return s;
        continue;
      }
      if (!sampling_known) {
        sampling_known = true;
        delay = d;
        jitter = j;
        summary->reading_delay_s = d;
        summary->reading_time_jitter_s = j;
        const std::string said = source +
                                 ": the readings say reading_delay_s=" + ShortestRoundTrip(d) +
                                 " reading_time_jitter_s=" + ShortestRoundTrip(j);
        if (options.sampling_from_readings) {
          estimator_options.reading_delay_s = d;
          estimator_options.reading_time_jitter_s = j;
          estimator = PoseEstimator(layout, estimator_options);
          if (!estimator.status().ok())
            return InvalidArgument(said + ": " + estimator.status().message());
          summary->sampling_applied = true;
          note(said + " (sampled and held): applied to the estimator");
        } else {
          note(said + ": not applied (the sampling was given on the command line)");
        }
      }
    }
    if (options.volts && !(s = VoltsToReadings(layout, &values)).ok()) {
      return InvalidArgument(source + ":" + std::to_string(line_number) + ": " + s.message());
    }
    const PoseReport& report = estimator.Update(t, values, attitude);
    row.clear();
    writer.AppendRow(report, &row);
    if (!(s = sink->Write(row)).ok()) return s;
    if (options.flush_every_row && !(s = sink->Flush()).ok()) return s;
    ++summary->rows;
    summary->details.AddReport(report);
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
