#include "realdata/uwb_dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "common/file_util.h"
#include "io/readings_csv.h"

namespace wirepose {
namespace {

constexpr int64_t kNsPerSecond = 1000000000;

// Days from 1970-01-01 to y-m-d in the proleptic Gregorian calendar
// (H. Hinnant, "chrono-Compatible Low-Level Date Algorithms", days_from_civil).
int64_t DaysFromCivil(int64_t y, int64_t m, int64_t d) {
  y -= m <= 2;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

bool IsLeap(int64_t y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

// Reads 1..max_digits decimal digits from s[*pos]; false if none.
bool ReadDigits(const std::string& s, size_t* pos, int min_digits, int max_digits, int64_t* value) {
  int n = 0;
  int64_t v = 0;
  while (*pos < s.size() && n < max_digits && s[*pos] >= '0' && s[*pos] <= '9') {
    v = v * 10 + (s[*pos] - '0');
    ++*pos;
    ++n;
  }
  *value = v;
  return n >= min_digits;
}

bool Expect(const std::string& s, size_t* pos, char c) {
  if (*pos >= s.size() || s[*pos] != c) return false;
  ++*pos;
  return true;
}

std::string Where(const std::string& source, int line) {
  return source + ":" + std::to_string(line);
}

// Times as ReadingsRow prints them, so the three tables match textually.
std::string Seconds(double t) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6f", t);
  return buf;
}

std::string Num(double v, int precision) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

// Seconds of (a - b) nanoseconds, exact to the nanosecond for spans of days.
double SecondsBetween(int64_t a_ns, int64_t b_ns) {
  const int64_t d = a_ns - b_ns;
  return static_cast<double>(d / kNsPerSecond) + static_cast<double>(d % kNsPerSecond) * 1e-9;
}

}  // namespace

Status ParseWallClockStamp(const std::string& stamp, int64_t* ns_since_1970) {
  const std::string bad = "bad time stamp '" + stamp + "' (want YYYY-MM-DD H:MM:SS.fff)";
  size_t pos = 0;
  int64_t year, month, day, hour, minute, second;
  if (!ReadDigits(stamp, &pos, 4, 4, &year) || !Expect(stamp, &pos, '-') ||
      !ReadDigits(stamp, &pos, 1, 2, &month) || !Expect(stamp, &pos, '-') ||
      !ReadDigits(stamp, &pos, 1, 2, &day) || !Expect(stamp, &pos, ' ') ||
      !ReadDigits(stamp, &pos, 1, 2, &hour) || !Expect(stamp, &pos, ':') ||
      !ReadDigits(stamp, &pos, 2, 2, &minute) || !Expect(stamp, &pos, ':') ||
      !ReadDigits(stamp, &pos, 2, 2, &second)) {
    return InvalidArgument(bad);
  }
  int64_t fraction_ns = 0;
  if (pos < stamp.size() && stamp[pos] == '.') {
    ++pos;
    const size_t start = pos;
    int64_t digits;
    if (!ReadDigits(stamp, &pos, 1, 9, &digits)) return InvalidArgument(bad);
    fraction_ns = digits;
    for (size_t n = pos - start; n < 9; ++n) fraction_ns *= 10;
  }
  if (pos != stamp.size()) return InvalidArgument(bad);
  static const int kDaysIn[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12) return InvalidArgument(bad + ": month out of range");
  const int days_in_month = kDaysIn[month - 1] + (month == 2 && IsLeap(year) ? 1 : 0);
  if (day < 1 || day > days_in_month) return InvalidArgument(bad + ": day out of range");
  if (hour > 23 || minute > 59 || second > 59) {
    return InvalidArgument(bad + ": time of day out of range");
  }
  const int64_t seconds =
      DaysFromCivil(year, month, day) * 86400 + hour * 3600 + minute * 60 + second;
  *ns_since_1970 = seconds * kNsPerSecond + fraction_ns;
  return Status::Ok();
}

double MocapHeadingRad(double rotation_col6, double rotation_col7) {
  return WrapAngle(2.0 * std::atan2(rotation_col7, rotation_col6));
}

Status ParseUwbCsv(const std::string& text, const std::string& source, int num_ranges,
                   UwbRecords* records) {
  *records = UwbRecords();
  if (num_ranges < 1) return InvalidArgument(source + ": no range columns expected");
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> fields;
  std::vector<double> values;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (IsBlankLine(line)) continue;
    SplitCsvLine(line, &fields);
    const std::string where = Where(source, line_number);
    if (static_cast<int>(fields.size()) != num_ranges + 1) {
      return InvalidArgument(where + ": expected a stamp and " + std::to_string(num_ranges) +
                             " ranges, found " + std::to_string(fields.size()) + " fields");
    }
    int64_t ns;
    Status s = ParseWallClockStamp(fields[0], &ns);
    if (!s.ok()) return InvalidArgument(where + ": " + s.message());
    if (!records->stamp_ns.empty() && ns < records->stamp_ns.back()) {
      return InvalidArgument(where + ": time goes backwards ('" + fields[0] + "' after '" +
                             records->stamps.back() + "')");
    }
    for (int j = 0; j < num_ranges; ++j) {
      const std::string& f = fields[j + 1];
      double v = std::numeric_limits<double>::quiet_NaN();
      if (!f.empty() && f != "nan" && f != "NaN") {
        if (!ParseDouble(f, &v) || !std::isfinite(v) || v < 0) {
          return InvalidArgument(where + ": range " + std::to_string(j + 1) + " '" + f +
                                 "' is not a finite non-negative number");
        }
      }
      values.push_back(v);
    }
    records->stamps.push_back(fields[0]);
    records->stamp_ns.push_back(ns);
    records->line_numbers.push_back(line_number);
  }
  const int rows = static_cast<int>(records->stamps.size());
  if (rows == 0) return InvalidArgument(source + ": no UWB rows");
  records->ranges.resize(rows, num_ranges);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < num_ranges; ++j) records->ranges(i, j) = values[i * num_ranges + j];
  }
  return Status::Ok();
}

Status ParseMocapCsv(const std::string& text, const std::string& source, MocapTrack* track) {
  *track = MocapTrack();
  std::istringstream in(text);
  std::string line;
  std::vector<std::string> fields;
  int line_number = 0;
  bool first = true;
  double previous[7] = {0, 0, 0, 0, 0, 0, 0};  // the last row's values (a kept row's or its repeat)
  while (std::getline(in, line)) {
    ++line_number;
    if (IsBlankLine(line)) continue;
    SplitCsvLine(line, &fields);
    const std::string where = Where(source, line_number);
    int64_t ns;
    Status s = ParseWallClockStamp(fields[0], &ns);
    if (!s.ok()) {
      if (first) {  // the header line
        first = false;
        continue;
      }
      return InvalidArgument(where + ": " + s.message());
    }
    first = false;
    if (fields.size() < 8) {
      return InvalidArgument(where + ": expected time, x, y, z and four rotation columns, found " +
                             std::to_string(fields.size()) + " fields");
    }
    double v[7];
    for (int j = 0; j < 7; ++j) {
      if (!ParseDouble(fields[j + 1], &v[j]) || !std::isfinite(v[j])) {
        return InvalidArgument(where + ": column " + std::to_string(j + 2) + " '" + fields[j + 1] +
                               "' is not a finite number");
      }
    }
    if (v[4] == 0.0 && v[5] == 0.0) {
      return InvalidArgument(where + ": rotation columns 6 and 7 are both zero (no heading)");
    }
    if (!track->stamp_ns.empty() && ns < track->stamp_ns.back()) {
      return InvalidArgument(where + ": time goes backwards");
    }
    const bool held = !track->stamp_ns.empty() && std::equal(v, v + 7, previous);
    std::copy(v, v + 7, previous);
    if (held) {
      ++track->num_held;
      continue;
    }
    track->stamp_ns.push_back(ns);
    track->x.push_back(v[0]);
    track->y.push_back(v[1]);
    track->z.push_back(v[2]);
    // v[4], v[5] are file columns 6 and 7 (time is column 1).
    track->heading_rad.push_back(MocapHeadingRad(v[4], v[5]));
  }
  if (track->stamp_ns.size() < 2) return InvalidArgument(source + ": fewer than two mocap rows");
  return Status::Ok();
}

bool InterpolateMocap(const MocapTrack& track, int64_t t_ns, int64_t max_gap_ns,
                      Pose2* local_T_body, double* z) {
  const auto& ts = track.stamp_ns;
  if (ts.size() < 2 || t_ns < ts.front() || t_ns > ts.back()) return false;
  // First sample strictly after t (or the last one), and the one before it:
  // a repeated stamp never becomes a zero-length interval.
  size_t hi = std::upper_bound(ts.begin(), ts.end(), t_ns) - ts.begin();
  if (hi == ts.size()) {
    hi = ts.size() - 1;
    while (hi > 0 && ts[hi - 1] == ts[hi]) --hi;  // t == last stamp
    if (hi == 0) return false;
  }
  const size_t lo = hi - 1;
  const int64_t span = ts[hi] - ts[lo];
  if (span <= 0 || span > max_gap_ns) return false;
  const double a = static_cast<double>(t_ns - ts[lo]) / static_cast<double>(span);
  local_T_body->x = track.x[lo] + a * (track.x[hi] - track.x[lo]);
  local_T_body->y = track.y[lo] + a * (track.y[hi] - track.y[lo]);
  const double dh = WrapAngle(track.heading_rad[hi] - track.heading_rad[lo]);
  local_T_body->heading_rad = WrapAngle(track.heading_rad[lo] + a * dh);
  if (z != nullptr) *z = track.z[lo] + a * (track.z[hi] - track.z[lo]);
  return true;
}

Status ConvertUwbRun(const UwbRecords& uwb, const MocapTrack& mocap, const Layout& layout,
                     const UwbConversionOptions& options, UwbConversion* run) {
  *run = UwbConversion();
  const int rows = static_cast<int>(uwb.stamps.size());
  if (rows == 0) return InvalidArgument("UWB run: no rows");
  if (uwb.ranges.cols() != layout.num_transducers()) {
    return InvalidArgument("UWB run has " + std::to_string(uwb.ranges.cols()) +
                           " range columns but the layout has " +
                           std::to_string(layout.num_transducers()) + " transducers");
  }
  if (!std::isfinite(options.time_offset_s) || std::fabs(options.time_offset_s) > 3600) {
    return InvalidArgument("time offset must be finite and within an hour");
  }
  if (!(options.max_truth_gap_s > 0) || !std::isfinite(options.max_truth_gap_s)) {
    return InvalidArgument("max truth gap must be > 0");
  }
  const int64_t offset_ns = std::llround(options.time_offset_s * 1e9);
  // Clamped to 1e9 s (31 years) so the nanosecond count cannot overflow.
  const int64_t max_gap_ns = std::llround(std::min(options.max_truth_gap_s, 1e9) * 1e9);
  const int64_t epoch_ns = uwb.stamp_ns.front();
  run->epoch_stamp = uwb.stamps.front();
  run->num_uwb_rows = rows;
  run->num_held_mocap_rows = mocap.num_held;
  std::vector<int> kept;
  for (int i = 0; i < rows; ++i) {
    Pose2 pose;
    double z = 0.0;
    if (!InterpolateMocap(mocap, uwb.stamp_ns[i] + offset_ns, max_gap_ns, &pose, &z)) {
      ++run->num_rows_without_truth;
      continue;
    }
    kept.push_back(i);
    run->t_s.push_back(SecondsBetween(uwb.stamp_ns[i], epoch_ns));
    run->stamps.push_back(uwb.stamps[i]);
    run->truth.push_back(pose);
    run->truth_z.push_back(z);
  }
  if (kept.empty()) {
    return InvalidArgument(
        "no UWB row falls inside the mocap time span (check the files "
        "belong to the same run, and the time offset)");
  }
  run->readings.resize(static_cast<int>(kept.size()), uwb.ranges.cols());
  for (int k = 0; k < static_cast<int>(kept.size()); ++k) {
    run->readings.row(k) = uwb.ranges.row(kept[k]);
    for (int j = 0; j < uwb.ranges.cols(); ++j) {
      if (std::isnan(run->readings(k, j))) ++run->num_dropouts;
    }
  }
  return Status::Ok();
}

Status LoadUwbRun(const std::string& uwb_path, const std::string& mocap_path, const Layout& layout,
                  const UwbConversionOptions& options, UwbConversion* run) {
  std::string text;
  Status s = ReadFileToString(uwb_path, &text);
  if (!s.ok()) return s;
  UwbRecords uwb;
  s = ParseUwbCsv(text, uwb_path, layout.num_transducers(), &uwb);
  if (!s.ok()) return s;
  s = ReadFileToString(mocap_path, &text);
  if (!s.ok()) return s;
  MocapTrack mocap;
  s = ParseMocapCsv(text, mocap_path, &mocap);
  if (!s.ok()) return s;
  s = ConvertUwbRun(uwb, mocap, layout, options, run);
  if (!s.ok()) return Status(s.code(), uwb_path + " + " + mocap_path + ": " + s.message());
  return Status::Ok();
}

std::string UwbReadingsCsv(const Layout& layout, const UwbConversion& run) {
  std::string out = ReadingsHeader(layout);
  for (size_t i = 0; i < run.t_s.size(); ++i) {
    out += ReadingsRow(run.t_s[i], run.readings.row(static_cast<int>(i)).transpose());
  }
  return out;
}

std::string UwbTruthCsv(const UwbConversion& run) {
  std::string out = "t,x,y,heading_deg,fault,z\n";
  for (size_t i = 0; i < run.t_s.size(); ++i) {
    out += Seconds(run.t_s[i]) + "," + Num(run.truth[i].x, 9) + "," + Num(run.truth[i].y, 9) + "," +
           Num(RadToDeg(run.truth[i].heading_rad), 9) + ",," +
           Num(i < run.truth_z.size() ? run.truth_z[i] : 0.0, 9) + "\n";
  }
  return out;
}

std::string UwbStampsCsv(const UwbConversion& run) {
  std::string out = "t,stamp\n";
  for (size_t i = 0; i < run.t_s.size(); ++i) {
    out += Seconds(run.t_s[i]) + "," + run.stamps[i] + "\n";
  }
  return out;
}

}  // namespace wirepose
