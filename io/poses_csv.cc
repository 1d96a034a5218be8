#include "io/poses_csv.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>

#include "common/file_util.h"
#include "estimator/pose2.h"
#include "io/readings_csv.h"

namespace wirepose {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Appends `v` with `digits` significant digits; non-finite as nan/inf/-inf.
void AppendNumber(double v, int digits, std::string* out) {
  if (std::isnan(v)) {
    out->append("nan");
    return;
  }
  if (std::isinf(v)) {
    out->append(v > 0 ? "inf" : "-inf");
    return;
  }
  // std::to_chars formats as printf's %.*g does, several times faster: the
  // online app formats some 70 numbers per sample.
  char buf[40];
  const std::to_chars_result r =
      std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, digits);
  out->append(buf, r.ec == std::errc() ? static_cast<size_t>(r.ptr - buf) : 0);
}

// Appends text that cannot break the row: ',' -> ';', line breaks -> ' '.
void AppendText(const std::string& text, std::string* out) {
  for (char c : text) {
    if (c == ',')
      c = ';';
    else if (c == '\n' || c == '\r')
      c = ' ';
    out->push_back(c);
  }
}

// Standard deviation from a variance; a negative or non-finite variance (a
// failed covariance) gives NaN rather than a made-up number.
double SigmaOf(double variance) {
  if (!std::isfinite(variance) || variance < 0) return kNan;
  return std::sqrt(variance);
}

constexpr int kDigits = 10;
constexpr int kTimeDigits = 15;

}  // namespace

const std::vector<std::string>& RequiredPosesColumns() {
  static const std::vector<std::string>* columns = new std::vector<std::string>{
      "t",      "x",       "y", "heading_deg", "sigma_x", "sigma_y", "sigma_heading_deg",
      "status", "excluded"};
  return *columns;
}

PosesCsvWriter::PosesCsvWriter(const Layout& layout) : PosesCsvWriter(layout, false) {}

PosesCsvWriter::PosesCsvWriter(const Layout& layout, bool full_pose_columns) {
  for (const std::string& c : RequiredPosesColumns()) {
    if (!header_.empty()) header_ += ',';
    header_ += c;
  }
  header_ += ",hpl,heading_pl_deg";
  full_pose_ = layout.inclinometer.has_value() || full_pose_columns;
  if (full_pose_)
    header_ += ",z,roll_deg,pitch_deg,sigma_z,sigma_roll_deg,sigma_pitch_deg,attitude";
  for (const Transducer& t : layout.transducers) {
    transducer_ids_.push_back(t.id);
    std::string id;
    AppendText(t.id, &id);
    header_ += ",res_" + id + ",nres_" + id + ",why_" + id;
  }
  write_outside_region_ = layout.calibration_region.has_value();
  if (write_outside_region_) header_ += ",outside_calibration_region";
  header_ += ",message\n";
}

void PosesCsvWriter::AppendRow(const PoseReport& report, std::string* out) const {
  // An invalid row has no pose: write nan rather than the estimator's last
  // known pose and zero sigmas, which a reader ignoring `status` would trust.
  const bool valid = report.status != PoseStatus::kInvalid;
  AppendNumber(report.t, kTimeDigits, out);
  out->push_back(',');
  AppendNumber(valid ? report.pose.x : kNan, kDigits, out);
  out->push_back(',');
  AppendNumber(valid ? report.pose.y : kNan, kDigits, out);
  out->push_back(',');
  AppendNumber(valid ? RadToDeg(report.pose.heading_rad) : kNan, kDigits, out);
  out->push_back(',');
  AppendNumber(valid ? SigmaOf(report.covariance(0, 0)) : kNan, kDigits, out);
  out->push_back(',');
  AppendNumber(valid ? SigmaOf(report.covariance(1, 1)) : kNan, kDigits, out);
  out->push_back(',');
  AppendNumber(valid ? RadToDeg(SigmaOf(report.covariance(2, 2))) : kNan, kDigits, out);
  out->push_back(',');
  out->append(PoseStatusName(report.status));
  out->push_back(',');
  AppendText(report.excluded_ids, out);
  out->push_back(',');
  AppendNumber(report.hpl, kDigits, out);
  out->push_back(',');
  AppendNumber(RadToDeg(report.heading_pl_rad), kDigits, out);
  if (full_pose_) {
    const Pose3& p = report.full_pose;
    const Eigen::Matrix<double, 6, 6>& F = report.full_covariance;
    const double values[6] = {p.z,
                              RadToDeg(p.roll_rad),
                              RadToDeg(p.pitch_rad),
                              SigmaOf(F(kPoseZ, kPoseZ)),
                              RadToDeg(SigmaOf(F(kPoseRoll, kPoseRoll))),
                              RadToDeg(SigmaOf(F(kPosePitch, kPosePitch)))};
    for (double v : values) {
      out->push_back(',');
      AppendNumber(valid ? v : kNan, kDigits, out);
    }
    out->push_back(',');
    out->append(AttitudeSourceName(report.attitude_source));
  }
  for (size_t i = 0; i < transducer_ids_.size(); ++i) {
    if (i < report.transducers.size()) {
      const TransducerReport& tr = report.transducers[i];
      out->push_back(',');
      AppendNumber(tr.residual, kDigits, out);
      out->push_back(',');
      AppendNumber(tr.normalized_residual, kDigits, out);
      out->push_back(',');
      AppendText(tr.reason, out);
    } else {
      out->append(",,,");
    }
  }
  if (write_outside_region_) {
    out->push_back(',');
    if (valid) out->push_back(report.outside_calibration_region ? '1' : '0');
  }
  out->push_back(',');
  AppendText(report.message, out);
  out->push_back('\n');
}

int PosesCsv::TransducerIndex(const std::string& id) const {
  for (size_t i = 0; i < transducer_ids.size(); ++i)
    if (transducer_ids[i] == id) return static_cast<int>(i);
  return -1;
}

Status ParsePosesCsv(const std::string& text, const std::string& source, PosesCsv* poses) {
  *poses = PosesCsv();
  poses->source = source;
  CsvTable table;
  Status s = ParseCsvTable(text, source, &table);
  if (!s.ok()) return s;
  std::vector<int> required;
  s = table.RequireColumns(RequiredPosesColumns(), &required);
  if (!s.ok()) return s;
  const int hpl_column = table.Column("hpl");
  const int heading_pl_column = table.Column("heading_pl_deg");
  const int message_column = table.Column("message");
  const char* const full_names[6] = {"z",       "roll_deg",       "pitch_deg",
                                     "sigma_z", "sigma_roll_deg", "sigma_pitch_deg"};
  int full_column[6];
  for (int k = 0; k < 6; ++k) full_column[k] = table.Column(full_names[k]);
  const int outside_column = table.Column("outside_calibration_region");
  std::vector<int> res_column, nres_column, why_column;
  for (size_t c = 0; c < table.columns.size(); ++c) {
    const std::string& name = table.columns[c];
    if (name.size() > 4 && name.compare(0, 4, "res_") == 0) {
      const std::string id = name.substr(4);
      poses->transducer_ids.push_back(id);
      res_column.push_back(static_cast<int>(c));
      nres_column.push_back(table.Column("nres_" + id));
      why_column.push_back(table.Column("why_" + id));
    }
  }
  const size_t n = poses->transducer_ids.size();
  // A number field; `allow_empty` maps an empty field to NaN (extensions).
  auto number = [&table](int row, int column, bool allow_empty, double* v) -> Status {
    if (column < 0 || (allow_empty && table.rows[row][column].empty())) {
      *v = kNan;
      return Status::Ok();
    }
    return table.GetDouble(row, column, v);
  };
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const int row = static_cast<int>(r);
    const std::vector<std::string>& f = table.rows[r];
    PosesCsvRow out;
    out.line_number = table.line_numbers[r];
    double* const required_numbers[] = {&out.t,
                                        &out.x,
                                        &out.y,
                                        &out.heading_deg,
                                        &out.sigma_x,
                                        &out.sigma_y,
                                        &out.sigma_heading_deg};
    for (int k = 0; k < 7; ++k) {
      if (!(s = number(row, required[k], false, required_numbers[k])).ok()) return s;
    }
    if (!ParsePoseStatus(f[required[7]], &out.status)) {
      return InvalidArgument(source + ":" + std::to_string(out.line_number) +
                             ": column status: \"" + f[required[7]] +
                             "\" is not one of ok, excluded, alarm, invalid");
    }
    const std::string& excluded = f[required[8]];
    size_t start = 0;
    while (start < excluded.size()) {
      size_t semi = excluded.find(';', start);
      if (semi == std::string::npos) semi = excluded.size();
      if (semi > start) out.excluded.push_back(excluded.substr(start, semi - start));
      start = semi + 1;
    }
    if (!(s = number(row, hpl_column, true, &out.hpl)).ok()) return s;
    if (!(s = number(row, heading_pl_column, true, &out.heading_pl_deg)).ok()) return s;
    double* const full_numbers[6] = {&out.z,       &out.roll_deg,       &out.pitch_deg,
                                     &out.sigma_z, &out.sigma_roll_deg, &out.sigma_pitch_deg};
    for (int k = 0; k < 6; ++k)
      if (!(s = number(row, full_column[k], true, full_numbers[k])).ok()) return s;
    out.residual.resize(n);
    out.normalized_residual.resize(n);
    out.reason.resize(n);
    for (size_t i = 0; i < n; ++i) {
      if (!(s = number(row, res_column[i], true, &out.residual[i])).ok()) return s;
      if (!(s = number(row, nres_column[i], true, &out.normalized_residual[i])).ok()) return s;
      if (why_column[i] >= 0) out.reason[i] = f[why_column[i]];
    }
    if (outside_column >= 0) {
      const std::string& v = f[outside_column];
      if (v == "1") {
        out.outside_calibration_region = 1;
      } else if (v == "0") {
        out.outside_calibration_region = 0;
      } else if (!v.empty()) {
        return InvalidArgument(source + ":" + std::to_string(out.line_number) +
                               ": column outside_calibration_region: \"" + v +
                               "\" is not 0, 1 or empty");
      }
    }
    if (message_column >= 0) out.message = f[message_column];
    poses->rows.push_back(std::move(out));
  }
  return Status::Ok();
}

Status ReadPosesCsv(const std::string& path, PosesCsv* poses) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParsePosesCsv(text, path, poses);
}

}  // namespace wirepose
