#include "calibration/bench_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <sstream>

#include "common/csv_table.h"
#include "common/file_util.h"
#include "common/text_format.h"

namespace wirepose {
namespace {

// Shortest text that reads back to the same double.
std::string JsonNumber(double v) { return ShortestRoundTrip(v); }

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\u%04x",
                    static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += escaped;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string LineJson(const BenchLine& l) {
  return "{\"id\": " + JsonString(l.id) + ", \"offset_v\": " + JsonNumber(l.offset_v) +
         ", \"slope_v_per_unit\": " + JsonNumber(l.slope_v_per_unit) +
         ", \"sigma\": " + JsonNumber(l.sigma) + ", \"max_error\": " + JsonNumber(l.max_error) +
         ", \"num_points\": " + std::to_string(l.num_points) +
         ", \"rms_about_pooled\": " + JsonNumber(l.rms_about_pooled) + "}";
}

bool ParseInt(const std::string& s, int* v) {
  double d;
  if (!ParseDouble(s, &d) || !std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 1e9)
    return false;
  *v = static_cast<int>(d);
  return true;
}

}  // namespace

Status ParseBenchCsv(const std::string& text, const std::string& source,
                     const BenchOptions& options, BenchData* data) {
  CsvTable table;
  Status s = ParseCsvTable(text, source, &table);
  if (!s.ok()) return s;
  *data = BenchData();
  data->source = source;
  int travel_col = -1;
  for (const char* unit : {"in", "ft", "m"}) {
    const int c = table.Column(std::string("travel_") + unit);
    if (c < 0) continue;
    if (travel_col >= 0) return InvalidArgument(source + ": more than one travel_<unit> column");
    travel_col = c;
    ParseLengthUnit(unit, &data->units);
  }
  if (travel_col < 0)
    return InvalidArgument(source + ": missing column travel_in, travel_ft or travel_m");
  std::vector<int> cols;
  s = table.RequireColumns({"transducer", options.volts_column}, &cols);
  if (!s.ok()) return s;
  const int step_col = table.Column("step");
  const int ideal_col = table.Column("ideal_v");
  const int delta_col = table.Column("delta_mv");
  if (!options.step_travel_overrides.empty() && step_col < 0)
    return InvalidArgument(source + ": step travel overrides need a `step` column");
  if (table.rows.empty()) return InvalidArgument(source + ": no data rows");

  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const std::string where = source + ":" + std::to_string(table.line_numbers[r]);
    BenchPoint p;
    p.line = table.line_numbers[r];
    p.transducer = table.rows[r][cols[0]];
    if (p.transducer.empty()) return InvalidArgument(where + ": transducer: empty id");
    if (step_col >= 0 && !ParseInt(table.rows[r][step_col], &p.step))
      return InvalidArgument(where + ": step: not an integer: '" + table.rows[r][step_col] + "'");
    double* targets[] = {&p.travel, &p.volts};
    const int target_cols[] = {travel_col, cols[1]};
    for (int k = 0; k < 2; ++k) {
      s = table.GetDouble(static_cast<int>(r), target_cols[k], targets[k]);
      if (!s.ok()) return s;
      if (!std::isfinite(*targets[k]))
        return InvalidArgument(where + ": " + table.columns[target_cols[k]] + ": must be finite");
    }
    p.ideal_v = nan;
    p.delta_mv = nan;
    if (ideal_col >= 0 && !table.rows[r][ideal_col].empty()) {
      s = table.GetDouble(static_cast<int>(r), ideal_col, &p.ideal_v);
      if (!s.ok()) return s;
    }
    if (delta_col >= 0 && !table.rows[r][delta_col].empty()) {
      s = table.GetDouble(static_cast<int>(r), delta_col, &p.delta_mv);
      if (!s.ok()) return s;
    }
    if (std::find(options.ideal_for_transducers.begin(), options.ideal_for_transducers.end(),
                  p.transducer) != options.ideal_for_transducers.end()) {
      if (!std::isfinite(p.ideal_v))
        return InvalidArgument(where + ": transducer " + p.transducer +
                               " is to use ideal_v, which is missing");
      p.volts = p.ideal_v;
    }
    if (auto it = options.step_travel_overrides.find(p.step);
        step_col >= 0 && it != options.step_travel_overrides.end()) {
      p.travel = it->second;
    }
    if (std::find(data->transducer_ids.begin(), data->transducer_ids.end(), p.transducer) ==
        data->transducer_ids.end())
      data->transducer_ids.push_back(p.transducer);
    data->points.push_back(p);
  }

  // Cross-checks (appendix A): the ideal column is the straight line through
  // each transducer's first and last points, and delta is |ideal - output|.
  // Read on the printed output column whatever column is fitted.
  const int output_col = table.Column("output_v");
  std::map<int, std::vector<double>> implied_by_step;
  for (const std::string& id : data->transducer_ids) {
    std::vector<size_t> idx;
    for (size_t k = 0; k < data->points.size(); ++k)
      if (data->points[k].transducer == id) idx.push_back(k);
    std::vector<double> output(idx.size(), nan);
    if (output_col >= 0)
      for (size_t j = 0; j < idx.size(); ++j)
        table.GetDouble(static_cast<int>(idx[j]), output_col, &output[j]);
    // Endpoints: smallest and largest travel.
    size_t lo = 0, hi = 0;
    for (size_t j = 0; j < idx.size(); ++j) {
      if (data->points[idx[j]].travel < data->points[idx[lo]].travel) lo = j;
      if (data->points[idx[j]].travel > data->points[idx[hi]].travel) hi = j;
    }
    const BenchPoint& p_lo = data->points[idx[lo]];
    const BenchPoint& p_hi = data->points[idx[hi]];
    const bool have_line = ideal_col >= 0 && std::isfinite(p_lo.ideal_v) &&
                           std::isfinite(p_hi.ideal_v) && p_hi.travel > p_lo.travel;
    for (size_t j = 0; j < idx.size(); ++j) {
      const BenchPoint& p = data->points[idx[j]];
      const std::string where = source + ":" + std::to_string(p.line) + ": transducer " + id +
                                (step_col >= 0 ? " step " + std::to_string(p.step) : "");
      if (have_line && std::isfinite(p.ideal_v)) {
        const double slope = (p_hi.ideal_v - p_lo.ideal_v) / (p_hi.travel - p_lo.travel);
        const double line_v = p_lo.ideal_v + slope * (p.travel - p_lo.travel);
        if (std::fabs(line_v - p.ideal_v) > options.ideal_tolerance_v) {
          const double implied = p_lo.travel + (p.ideal_v - p_lo.ideal_v) / slope;
          if (step_col >= 0) implied_by_step[p.step].push_back(implied);
          data->warnings.push_back(where + ": ideal_v " + Fmt("%.3f", p.ideal_v) +
                                   " is not on the endpoint line at travel " +
                                   Fmt("%.2f", p.travel) + " (" + Fmt("%.3f", line_v) +
                                   " V); it implies travel " + Fmt("%.2f", implied));
        }
      }
      if (std::isfinite(p.delta_mv) && std::isfinite(p.ideal_v) && std::isfinite(output[j])) {
        const double diff_mv = std::fabs(p.ideal_v - output[j]) * 1000.0;
        if (std::fabs(diff_mv - std::fabs(p.delta_mv)) > options.delta_tolerance_mv)
          data->warnings.push_back(where + ": delta_mv " + Fmt("%g", p.delta_mv) +
                                   " but |ideal_v - output_v| = " + Fmt("%.1f", diff_mv) + " mV");
      }
    }
  }
  for (auto& [step, travels] : implied_by_step) {
    std::sort(travels.begin(), travels.end());
    const size_t n = travels.size();
    const double median = n % 2 ? travels[n / 2] : 0.5 * (travels[n / 2 - 1] + travels[n / 2]);
    data->implied_step_travel[step] = std::round(median * 100.0) / 100.0;
  }
  return Status::Ok();
}

Status LoadBenchCsv(const std::string& path, const BenchOptions& options, BenchData* data) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseBenchCsv(text, path, options, data);
}

Status FitBenchLine(const std::vector<double>& travel, const std::vector<double>& volts,
                    const std::string& id, BenchLine* line) {
  const size_t n = travel.size();
  if (n != volts.size()) return InvalidArgument(id + ": travel and volts differ in length");
  if (n < 3)
    return InvalidArgument(id + ": " + std::to_string(n) +
                           " points; a line with an error estimate needs at least 3");
  double mean_t = 0, mean_v = 0;
  for (size_t k = 0; k < n; ++k) {
    mean_t += travel[k];
    mean_v += volts[k];
  }
  mean_t /= n;
  mean_v /= n;
  double s_tt = 0, s_tv = 0;
  for (size_t k = 0; k < n; ++k) {
    s_tt += (travel[k] - mean_t) * (travel[k] - mean_t);
    s_tv += (travel[k] - mean_t) * (volts[k] - mean_v);
  }
  if (!(s_tt > 0)) return InvalidArgument(id + ": all travels are equal; no line");
  BenchLine l;
  l.id = id;
  l.num_points = static_cast<int>(n);
  l.slope_v_per_unit = s_tv / s_tt;
  if (l.slope_v_per_unit == 0 || !std::isfinite(l.slope_v_per_unit))
    return InvalidArgument(id + ": volts do not change with travel (slope 0)");
  l.offset_v = mean_v - l.slope_v_per_unit * mean_t;
  double sse = 0;
  for (size_t k = 0; k < n; ++k) {
    const double e = (volts[k] - l.offset_v) / l.slope_v_per_unit - travel[k];
    sse += e * e;
    l.max_error = std::max(l.max_error, std::fabs(e));
  }
  l.sigma = std::sqrt(sse / (n - 2));
  *line = l;
  return Status::Ok();
}

Status FitBenchCalibration(const BenchData& data, BenchCalibration* calibration) {
  BenchCalibration out;
  out.units = data.units;
  std::vector<double> all_t, all_v;
  for (const std::string& id : data.transducer_ids) {
    std::vector<double> t, v;
    for (const BenchPoint& p : data.points) {
      if (p.transducer != id) continue;
      t.push_back(p.travel);
      v.push_back(p.volts);
    }
    all_t.insert(all_t.end(), t.begin(), t.end());
    all_v.insert(all_v.end(), v.begin(), v.end());
    BenchLine line;
    Status s = FitBenchLine(t, v, data.source + ": transducer " + id, &line);
    if (!s.ok()) return s;
    line.id = id;
    out.transducers.push_back(line);
  }
  if (out.transducers.empty()) return InvalidArgument(data.source + ": no transducers");
  Status s = FitBenchLine(all_t, all_v, data.source + ": pooled", &out.pooled);
  if (!s.ok()) return s;
  out.pooled.id = "pooled";
  // Errors of each transducer read with the pooled line (appendix B's "+-" is
  // three times their RMS).
  auto rms_about_pooled = [&](const std::string* id) {
    double sum = 0;
    int n = 0;
    for (const BenchPoint& p : data.points) {
      if (id && p.transducer != *id) continue;
      const double e = (p.volts - out.pooled.offset_v) / out.pooled.slope_v_per_unit - p.travel;
      sum += e * e;
      ++n;
    }
    return std::sqrt(sum / n);
  };
  for (BenchLine& l : out.transducers) l.rms_about_pooled = rms_about_pooled(&l.id);
  out.pooled.rms_about_pooled = rms_about_pooled(nullptr);
  *calibration = out;
  return Status::Ok();
}

Status CheckBenchAccuracy(const BenchData& data, const BenchCalibration& calibration,
                          double accuracy_pct_fs) {
  if (!(accuracy_pct_fs > 0) || !std::isfinite(accuracy_pct_fs))
    return InvalidArgument("the stated accuracy must be a percentage of full scale > 0");
  const std::string u = LengthUnitName(data.units);
  std::string beyond;
  for (const BenchLine& l : calibration.transducers) {
    double full_scale = 0.0;
    for (const BenchPoint& p : data.points)
      if (p.transducer == l.id) full_scale = std::max(full_scale, std::fabs(p.travel));
    const double accuracy = accuracy_pct_fs / 100.0 * full_scale;
    if (!(l.max_error <= accuracy))
      beyond += (beyond.empty() ? "" : ", ") + std::string("transducer ") + l.id + " " +
                Fmt("%.4g", l.max_error) + " " + u + " (stated " + Fmt("%.4g", accuracy) + " " + u +
                ")";
  }
  if (beyond.empty()) return Status::Ok();
  return InvalidArgument(data.source + ": the fitted lines miss their points by more than the " +
                         "stated accuracy (" + Fmt("%g", accuracy_pct_fs) +
                         " pct of full scale, the largest bench travel): " + beyond +
                         "; check the data (a misprinted travel?)");
}

std::string BenchCalibrationToJson(const BenchCalibration& calibration) {
  std::ostringstream o;
  o << "{\n  \"units\": \"" << LengthUnitName(calibration.units) << "\",\n  \"transducers\": [\n";
  for (size_t k = 0; k < calibration.transducers.size(); ++k)
    o << "    " << LineJson(calibration.transducers[k])
      << (k + 1 < calibration.transducers.size() ? ",\n" : "\n");
  o << "  ],\n  \"pooled\": " << LineJson(calibration.pooled) << "\n}\n";
  return o.str();
}

std::string BenchCalibrationTable(const BenchCalibration& calibration) {
  const std::string u = LengthUnitName(calibration.units);
  std::ostringstream o;
  char row[256];
  std::snprintf(row, sizeof(row), "%-12s %4s %10s %16s %12s %12s %14s\n", "transducer", "n",
                "offset_V", ("slope_V_per_" + u).c_str(), ("sigma_" + u).c_str(),
                ("max_err_" + u).c_str(), ("3rms_pooled_" + u).c_str());
  o << row;
  auto line = [&](const BenchLine& l) {
    std::snprintf(row, sizeof(row), "%-12s %4d %10.5f %16.6f %12.6f %12.6f %14.6f\n", l.id.c_str(),
                  l.num_points, l.offset_v, l.slope_v_per_unit, l.sigma, l.max_error,
                  3.0 * l.rms_about_pooled);
    o << row;
  };
  for (const BenchLine& l : calibration.transducers) line(l);
  line(calibration.pooled);
  return o.str();
}

Status MergeBenchCalibration(const BenchCalibration& calibration,
                             const std::vector<std::pair<std::string, std::string>>& mapping,
                             Layout* layout, std::vector<std::string>* report) {
  // volts per layout unit = volts per bench unit * (bench units per layout
  // unit).
  const double bench_per_layout = MetersPerUnit(layout->units) / MetersPerUnit(calibration.units);
  std::vector<std::pair<int, int>> pairs;  // (bench line, layout transducer)
  if (mapping.empty()) {
    if (calibration.transducers.size() < layout->transducers.size())
      return InvalidArgument(
          "merge by order: the layout has " + std::to_string(layout->transducers.size()) +
          " transducers but the bench data only " + std::to_string(calibration.transducers.size()) +
          "; give an explicit mapping");
    for (int k = 0; k < layout->num_transducers(); ++k) pairs.push_back({k, k});
  } else {
    for (const auto& [bench_id, layout_id] : mapping) {
      int b = -1;
      for (size_t k = 0; k < calibration.transducers.size(); ++k)
        if (calibration.transducers[k].id == bench_id) b = static_cast<int>(k);
      if (b < 0) return NotFound("mapping: bench transducer '" + bench_id + "' not in the data");
      const int t = layout->TransducerIndex(layout_id);
      if (t < 0) return NotFound("mapping: layout has no transducer '" + layout_id + "'");
      for (const auto& p : pairs)
        if (p.second == t)
          return InvalidArgument("mapping: transducer '" + layout_id + "' mapped twice");
      pairs.push_back({b, t});
    }
  }
  for (const auto& [b, t] : pairs) {
    const BenchLine& l = calibration.transducers[b];
    VoltageCalibration c;
    c.offset_v = l.offset_v;
    c.slope_v_per_unit = l.slope_v_per_unit * bench_per_layout;
    layout->transducers[t].calibration = c;
    if (report)
      report->push_back(layout->transducers[t].id + " <- bench " + l.id + ": offset_v " +
                        JsonNumber(c.offset_v) + ", slope_v_per_unit " +
                        JsonNumber(c.slope_v_per_unit) + " (V/" + LengthUnitName(layout->units) +
                        ")");
  }
  return Status::Ok();
}

Status ParseBenchMapping(const std::string& text,
                         std::vector<std::pair<std::string, std::string>>* mapping) {
  mapping->clear();
  if (text.empty()) return Status::Ok();
  std::vector<std::string> items;
  SplitCsvLine(text, &items);
  for (const std::string& item : items) {
    const size_t colon = item.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == item.size())
      return InvalidArgument("mapping: '" + item + "' is not BENCH_ID:TRANSDUCER_ID");
    mapping->push_back({item.substr(0, colon), item.substr(colon + 1)});
  }
  return Status::Ok();
}

void ParseIdList(const std::string& text, std::vector<std::string>* ids) {
  ids->clear();
  if (text.empty()) return;
  std::vector<std::string> items;
  SplitCsvLine(text, &items);
  for (const std::string& item : items)
    if (!item.empty()) ids->push_back(item);
}

Status ParseStepTravelOverrides(const std::string& text, std::map<int, double>* overrides) {
  overrides->clear();
  if (text.empty()) return Status::Ok();
  std::vector<std::string> items;
  SplitCsvLine(text, &items);
  for (const std::string& item : items) {
    const size_t colon = item.find(':');
    int step;
    double travel;
    if (colon == std::string::npos || !ParseInt(item.substr(0, colon), &step) ||
        !ParseDouble(item.substr(colon + 1), &travel) || !std::isfinite(travel))
      return InvalidArgument("step travel: '" + item + "' is not STEP:TRAVEL");
    (*overrides)[step] = travel;
  }
  return Status::Ok();
}

}  // namespace wirepose
