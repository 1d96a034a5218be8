// BenchCalibration: the volts-to-length line of each draw-wire transducer,
// fitted to bench data (volts measured at known cable travels), as IC 9254
// appendix B does with the factory data of appendix A.
//
// For each transducer, and for all transducers pooled, an ordinary
// least-squares line  volts = offset_v + slope_v_per_unit * travel  is fitted.
// Its errors are reported in the data's length unit, as appendix B does: the
// error of a point is the travel the line would infer minus the true travel,
//   e_k = (volts_k - offset_v) / slope_v_per_unit - travel_k,
// `max_error` is max |e_k| and `sigma` the residual standard deviation
// sqrt(sum e_k^2 / (n - 2)) (two fitted parameters).
//
// Bench data are a CSV with columns `transducer`, `step` (optional),
// `travel_<unit>` (`travel_in`, `travel_ft` or `travel_m`: the unit of the
// data), `output_v` and optionally `ideal_v`, `delta_mv` (appendix A's
// columns), which are cross-checked and any disagreement reported as a warning.
//
//   wirepose::BenchData data;
//   wirepose::Status s =
//   wirepose::LoadBenchCsv("data/calibration/ic9254_appendix_a.csv",
//                                               wirepose::BenchOptions(),
//                                               &data);
//   wirepose::BenchCalibration cal;
//   if (s.ok()) s = wirepose::FitBenchCalibration(data, &cal);
//   if (s.ok()) s = wirepose::MergeBenchCalibration(cal, {}, &layout);
//
// See docs/CALIBRATION.md for appendix A's misprints and what they imply.
#ifndef WIREPOSE_CALIBRATION_BENCH_CALIBRATION_H_
#define WIREPOSE_CALIBRATION_BENCH_CALIBRATION_H_

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"

namespace wirepose {

struct BenchOptions {
  // Which column holds the volts to fit: "output_v" (measured, the default)
  // or "ideal_v" (appendix A's endpoint line).
  std::string volts_column = "output_v";
  // Replace the printed travel of a calibration step (step number -> travel,
  // data units) in every transducer, e.g. {3: 375.0} for appendix A's step 3
  // (docs/CALIBRATION.md). Needs the `step` column.
  std::map<int, double> step_travel_overrides;
  // Transducer ids whose volts are taken from `ideal_v` whatever
  // volts_column says (appendix B fitted transducer 5's ideal column;
  // docs/CALIBRATION.md).
  std::vector<std::string> ideal_for_transducers;
  // Tolerances of the cross-checks (warnings only): ideal_v against the line
  // through the transducer's first and last points (volts), and delta_mv
  // against |ideal_v - output_v| (millivolts).
  double ideal_tolerance_v = 0.0015;
  double delta_tolerance_mv = 0.5;
};

struct BenchPoint {
  std::string transducer;
  int step = 0;
  double travel = 0.0;    // data units
  double volts = 0.0;     // the fitted column
  double ideal_v = 0.0;   // NaN when absent
  double delta_mv = 0.0;  // NaN when absent
  int line = 0;           // line in the file
};

struct BenchData {
  std::string source;
  LengthUnit units = LengthUnit::kInches;
  std::vector<BenchPoint> points;
  // Transducer ids in order of first appearance.
  std::vector<std::string> transducer_ids;
  // Cross-check findings, one line each ("line 4: transducer 1 step 3: ...").
  std::vector<std::string> warnings;
  // For steps whose ideal_v is off the endpoint line: the median over the
  // transducers of the travel the ideal column implies, rounded to 0.01 (what
  // BenchOptions::step_travel_overrides would take; appendix A: {3: 375}).
  std::map<int, double> implied_step_travel;
};

Status ParseBenchCsv(const std::string& text, const std::string& source,
                     const BenchOptions& options, BenchData* data);
Status LoadBenchCsv(const std::string& path, const BenchOptions& options, BenchData* data);

// One fitted line. Errors in data units (see the header comment).
struct BenchLine {
  std::string id;  // transducer id; "pooled" for all together
  int num_points = 0;
  double offset_v = 0.0;
  double slope_v_per_unit = 0.0;
  double sigma = 0.0;      // residual standard deviation, n - 2 degrees of freedom
  double max_error = 0.0;  // max |e_k|
  // RMS (divisor n) of this transducer's errors when read with the pooled
  // line instead of its own, data units. Three times it is appendix B's "+-"
  // (docs/CALIBRATION.md); for the pooled line, its own RMS.
  double rms_about_pooled = 0.0;
};

struct BenchCalibration {
  LengthUnit units = LengthUnit::kInches;
  std::vector<BenchLine> transducers;  // in BenchData::transducer_ids order
  BenchLine pooled;
};

// Least-squares line of (travel, volts) points; fails when fewer than three
// points or all travels equal. `id` names the line in messages.
Status FitBenchLine(const std::vector<double>& travel, const std::vector<double>& volts,
                    const std::string& id, BenchLine* line);
// Every transducer's line and the pooled line.
Status FitBenchCalibration(const BenchData& data, BenchCalibration* calibration);

// Each transducer's own line must read its bench points within the
// transducer's stated accuracy, `accuracy_pct_fs` percent of its full scale
// (taken as its largest bench travel; IC 9254 states 0.1 pct: 0.75 in of a
// 750 in range). Fails naming every transducer beyond it, with its largest
// error (appendix A with its misprinted step 3: about 14 in).
Status CheckBenchAccuracy(const BenchData& data, const BenchCalibration& calibration,
                          double accuracy_pct_fs);

// {"units": "in", "transducers": [{"id": ..., "offset_v": ...,
// "slope_v_per_unit": ...,
//  "sigma": ..., "max_error": ..., "num_points": ..., "rms_about_pooled":
//  ...}], "pooled": {...}}
std::string BenchCalibrationToJson(const BenchCalibration& calibration);
// A fixed-width table for people.
std::string BenchCalibrationTable(const BenchCalibration& calibration);

// Sets `calibration` of layout transducers from the bench lines, converting
// the slope from volts per bench unit to volts per layout unit.
// `mapping` lists (bench id, layout transducer id) pairs; when empty, the
// layout's transducers take the bench transducers in order (the first layout
// transducer the first bench transducer, ...), which needs at least as many
// bench transducers as layout transducers (extra bench ones are left unused).
// `report` (optional) receives one line per transducer set.
Status MergeBenchCalibration(const BenchCalibration& calibration,
                             const std::vector<std::pair<std::string, std::string>>& mapping,
                             Layout* layout, std::vector<std::string>* report = nullptr);

// Parses "1:T1,2:T2" into pairs; an empty string gives an empty list.
Status ParseBenchMapping(const std::string& text,
                         std::vector<std::pair<std::string, std::string>>* mapping);
// Parses "5,6" into a list of ids (empty string: empty list).
void ParseIdList(const std::string& text, std::vector<std::string>* ids);
// Parses "3:375,4:562.5" into step -> travel.
Status ParseStepTravelOverrides(const std::string& text, std::map<int, double>* overrides);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_BENCH_CALIBRATION_H_
