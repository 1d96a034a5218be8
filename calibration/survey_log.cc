#include "calibration/survey_log.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "common/file_util.h"
#include "io/readings_csv.h"

namespace wirepose {

Status ParseReadingsLog(const std::string& text, const std::string& source, const Layout& layout,
                        ReadingsLog* log) {
  *log = ReadingsLog();
  log->source = source;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  ReadingsParser parser;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++line_number;
    if (IsBlankLine(line)) continue;
    if (!have_header) {
      Status s = parser.Init(line, layout, source);
      if (!s.ok()) return s;
      have_header = true;
      continue;
    }
    double t;
    Eigen::VectorXd r;
    Status s = parser.Parse(line, line_number, &t, &r);
    if (!s.ok()) return s;
    log->t.push_back(t);
    log->readings.push_back(r);
  }
  if (!have_header) return InvalidArgument(source + ": empty readings file (no header)");
  if (log->t.empty()) return InvalidArgument(source + ": no readings rows");
  return Status::Ok();
}

Status LoadReadingsLog(const std::string& path, const Layout& layout, ReadingsLog* log) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseReadingsLog(text, path, layout, log);
}

Status ParseTruthLog(const std::string& text, const std::string& source, TruthLog* log) {
  *log = TruthLog();
  log->source = source;
  CsvTable table;
  Status s = ParseCsvTable(text, source, &table);
  if (!s.ok()) return s;
  std::vector<int> cols;
  s = table.RequireColumns({"t", "x", "y", "heading_deg"}, &cols);
  if (!s.ok()) return s;
  int z_col = -1;
  for (size_t c = 0; c < table.columns.size(); ++c)
    if (table.columns[c] == "z") z_col = static_cast<int>(c);
  double previous_heading = 0.0;
  for (int r = 0; r < static_cast<int>(table.rows.size()); ++r) {
    double v[4];
    for (int k = 0; k < 4; ++k) {
      s = table.GetDouble(r, cols[k], &v[k]);
      if (!s.ok()) return s;
      if (!std::isfinite(v[k]))
        return InvalidArgument(source + ":" + std::to_string(table.line_numbers[r]) + ": " +
                               table.columns[cols[k]] + ": must be finite");
    }
    if (!log->t.empty() && !(v[0] > log->t.back()))
      return InvalidArgument(source + ":" + std::to_string(table.line_numbers[r]) +
                             ": t must increase strictly");
    double heading = DegToRad(v[3]);
    if (!log->t.empty()) heading = previous_heading + WrapAngle(heading - previous_heading);
    previous_heading = heading;
    log->t.push_back(v[0]);
    log->poses.emplace_back(v[1], v[2], heading);
    if (z_col >= 0) {
      double z = 0.0;
      s = table.GetDouble(r, z_col, &z);
      if (!s.ok()) return s;
      if (!std::isfinite(z))
        return InvalidArgument(source + ":" + std::to_string(table.line_numbers[r]) +
                               ": z: must be finite");
      log->z.push_back(z);
    }
  }
  if (log->t.empty()) return InvalidArgument(source + ": no truth rows");
  return Status::Ok();
}

Status LoadTruthLog(const std::string& path, TruthLog* log) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseTruthLog(text, path, log);
}

bool InterpolateTruth(const TruthLog& truth, double t, Pose2* pose, double* z) {
  if (z != nullptr) *z = std::numeric_limits<double>::quiet_NaN();
  if (truth.t.empty() || !(t >= truth.t.front()) || !(t <= truth.t.back())) return false;
  const bool has_z = truth.z.size() == truth.t.size();
  if (truth.t.size() == 1) {
    *pose = truth.poses[0];
    if (z != nullptr && has_z) *z = truth.z[0];
    return true;
  }
  size_t k = std::upper_bound(truth.t.begin(), truth.t.end(), t) - truth.t.begin();
  if (k == 0) k = 1;
  if (k >= truth.t.size()) k = truth.t.size() - 1;
  const double u = (t - truth.t[k - 1]) / (truth.t[k] - truth.t[k - 1]);
  const Pose2& a = truth.poses[k - 1];
  const Pose2& b = truth.poses[k];
  *pose = Pose2(a.x + u * (b.x - a.x), a.y + u * (b.y - a.y),
                a.heading_rad + u * (b.heading_rad - a.heading_rad));
  if (z != nullptr && has_z) *z = truth.z[k - 1] + u * (truth.z[k] - truth.z[k - 1]);
  return true;
}

}  // namespace wirepose
