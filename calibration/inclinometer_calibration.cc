#include "calibration/inclinometer_calibration.h"

#include <cmath>
#include <vector>

namespace wirepose {

namespace {

constexpr int kBlocks = 10;

struct Series {
  std::vector<double> t, roll, pitch;
};

// Columns t, roll_deg, pitch_deg of `table`; rows with an empty or NaN angle
// are skipped when `skip_missing`, refused otherwise.
Status ReadSeries(const CsvTable& table, bool skip_missing, bool strictly_increasing, Series* s) {
  std::vector<int> c;
  Status st = table.RequireColumns({"t", "roll_deg", "pitch_deg"}, &c);
  if (!st.ok()) return st;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const int row = static_cast<int>(r);
    double t, roll = NAN, pitch = NAN;
    if (!(st = table.GetDouble(row, c[0], &t)).ok()) return st;
    if (!std::isfinite(t))
      return InvalidArgument(CsvWhere(table.source, table.line_numbers[r], "t") +
                             ": time is not finite");
    const bool empty = table.rows[r][c[1]].empty() || table.rows[r][c[2]].empty();
    if (!empty) {
      if (!(st = table.GetDouble(row, c[1], &roll)).ok()) return st;
      if (!(st = table.GetDouble(row, c[2], &pitch)).ok()) return st;
    }
    if (!std::isfinite(roll) || !std::isfinite(pitch)) {
      if (skip_missing) continue;
      return InvalidArgument(CsvWhere(table.source, table.line_numbers[r], "roll_deg") +
                             ": the attitude must be finite numbers");
    }
    if (!s->t.empty() && (strictly_increasing ? !(t > s->t.back()) : t < s->t.back()))
      return InvalidArgument(CsvWhere(table.source, table.line_numbers[r], "t") +
                             ": time does not increase");
    s->t.push_back(t);
    s->roll.push_back(roll);
    s->pitch.push_back(pitch);
  }
  return Status::Ok();
}

// Linear interpolation of the truth at t (inside its span).
bool Interpolate(const Series& truth, double t, double* roll, double* pitch) {
  if (truth.t.empty() || t < truth.t.front() || t > truth.t.back()) return false;
  size_t hi = 1;
  while (hi < truth.t.size() && truth.t[hi] < t) ++hi;
  if (hi >= truth.t.size()) hi = truth.t.size() - 1;
  const size_t lo = hi == 0 ? 0 : hi - 1;
  const double span = truth.t[hi] - truth.t[lo];
  const double u = span > 0 ? (t - truth.t[lo]) / span : 0.0;
  *roll = truth.roll[lo] + u * (truth.roll[hi] - truth.roll[lo]);
  *pitch = truth.pitch[lo] + u * (truth.pitch[hi] - truth.pitch[lo]);
  return true;
}

void Estimate(const std::vector<double>& d, double* mean, double* standard_error, double* sd) {
  const int n = static_cast<int>(d.size());
  double sum = 0;
  for (double v : d) sum += v;
  *mean = sum / n;
  double ss = 0;
  for (double v : d) ss += (v - *mean) * (v - *mean);
  *sd = std::sqrt(ss / (n - 1));
  std::vector<double> block_mean(kBlocks, 0.0);
  std::vector<int> count(kBlocks, 0);
  for (int i = 0; i < n; ++i) {
    const int b = static_cast<int>((static_cast<long>(i) * kBlocks) / n);
    block_mean[b] += d[i];
    ++count[b];
  }
  double bs = 0;
  for (int b = 0; b < kBlocks; ++b) {
    block_mean[b] /= count[b];
    bs += (block_mean[b] - *mean) * (block_mean[b] - *mean);
  }
  // The block means' scatter, or the white-noise figure if larger (few blocks
  // can agree by chance).
  *standard_error =
      std::max(std::sqrt(bs / (kBlocks - 1) / kBlocks), *sd / std::sqrt(static_cast<double>(n)));
}

}  // namespace

Status CalibrateInclinometer(const CsvTable& readings, const CsvTable& truth,
                             InclinometerCalibrationResult* result) {
  *result = InclinometerCalibrationResult();
  Series r, s;
  Status st = ReadSeries(readings, /*skip_missing=*/true, /*strictly_increasing=*/false, &r);
  if (!st.ok()) return st;
  if (!(st = ReadSeries(truth, /*skip_missing=*/false, /*strictly_increasing=*/true, &s)).ok())
    return st;
  std::vector<double> droll, dpitch;
  for (size_t i = 0; i < r.t.size(); ++i) {
    double roll, pitch;
    if (!Interpolate(s, r.t[i], &roll, &pitch)) continue;
    droll.push_back(r.roll[i] - roll);
    dpitch.push_back(r.pitch[i] - pitch);
  }
  if (static_cast<int>(droll.size()) < kMinInclinometerRows) {
    return InvalidArgument(readings.source + ": " + std::to_string(droll.size()) +
                           " rows with an inclinometer reading inside the survey's time span (" +
                           truth.source + "); at least " + std::to_string(kMinInclinometerRows) +
                           " needed");
  }
  result->rows = static_cast<int>(droll.size());
  Estimate(droll, &result->roll_offset_deg, &result->roll_offset_std_dev_deg,
           &result->roll_residual_sd_deg);
  Estimate(dpitch, &result->pitch_offset_deg, &result->pitch_offset_std_dev_deg,
           &result->pitch_residual_sd_deg);
  return Status::Ok();
}

}  // namespace wirepose
