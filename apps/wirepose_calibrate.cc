// wirepose_calibrate: offline calibration (docs/CALIBRATION.md).
//
// Bench: fit each transducer's volts-to-length line (IC 9254 appendix B):
//   wirepose_calibrate --bench=data/calibration/ic9254_appendix_a.csv
//   --out=bench.json
//       [--bench_step_travel=3:375] [--bench_volts_column=output_v]
//       [--merge_into=LAYOUT.json [--merged_out=NEW.json] [--map=1:T1,2:T2]]
// Geometric: estimate anchors, attachments, zero lengths, scales, time offset:
//   wirepose_calibrate --layout=INITIAL.json --readings=R.csv [--truth=T.csv]
//       [--unsurveyed_readings=U.csv] [--transducer_priors=ELSEWHERE.json]
//       --solve=anchors,zero_length|auto --out=CALIBRATED.json
//       [--report_json=R.json] [--poses_out=P.csv]
//       [--estimate_sigma] [--height_from_truth]
// Plan: the poses to drive to, in driving order:
//   wirepose_calibrate --layout=L.json --solve=LIST --plan_out=POSES.csv
//       [--plan_problem=PROBLEM.json]
// Prints a table; writes every output atomically; one error line and a
// non-zero exit on bad input or when the data cannot identify the request.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>

#include "apps/internal/app_init.h"
#include "calibration/bench_calibration.h"
#include "calibration/calibration_planner.h"
#include "calibration/geometric_calibration.h"
#include "calibration/inclinometer_calibration.h"
#include "calibration/survey_log.h"
#include "calibration/transducer_priors.h"
#include "common/file_util.h"
#include "common/text_format.h"
#include "estimator/layout.h"
#include "io/readings_csv.h"
#include "layout_opt/layout_problem.h"

DEFINE_string(bench, "",
              "bench mode: CSV of "
              "transducer,step,travel_<unit>,output_v[,ideal_v,delta_mv]");
DEFINE_string(bench_step_travel, "",
              "bench: replace printed step travels, STEP:TRAVEL,... (e.g. "
              "3:375 for appendix "
              "A's misprinted step 3; docs/CALIBRATION.md)");
DEFINE_string(bench_volts_column, "output_v",
              "bench: the volts column to fit (output_v or ideal_v)");
DEFINE_string(bench_use_ideal_for, "",
              "bench: transducer ids whose volts come from the ideal_v column "
              "(5 reproduces "
              "appendix B's transducer 5 and general equations)");
DEFINE_double(bench_accuracy_pct_fs, 0.1,
              "bench: the transducers' stated accuracy, pct of full scale (the largest bench "
              "travel); a line that misses its points by more exits non-zero (IC 9254: 0.1)");
DEFINE_bool(accept_out_of_spec, false,
            "bench: write the calibration even when a line misses the stated accuracy");
DEFINE_string(merge_into, "",
              "bench: layout JSON whose transducers get the fitted `calibration` (slope "
              "converted to the layout's units); rewritten in place unless --merged_out");
DEFINE_string(merged_out, "", "bench: write the merged layout here instead of over --merge_into");
DEFINE_string(map, "",
              "bench: BENCH_ID:TRANSDUCER_ID,... for --merge_into; empty: by order (the "
              "layout's i-th transducer takes the bench data's i-th transducer)");
DEFINE_string(out, "", "bench: calibration JSON to write; geometric: calibrated layout JSON");
DEFINE_string(layout, "", "geometric mode: initial layout JSON (FORMATS.md)");
DEFINE_string(readings, "", "geometric: readings CSV (t,<transducer ids>, layout units)");
DEFINE_string(truth, "",
              "geometric: surveyed poses CSV (t,x,y,heading_deg), interpolated at the "
              "reading times; without it the poses are estimated too (self-calibration)");
DEFINE_string(transducer_priors, "",
              "geometric: a layout calibrated elsewhere (a bench, an earlier survey of the same "
              "installation): every transducer starts at its zero_length and scale, with their "
              "std devs as priors (docs/CALIBRATION.md, \"Transducer priors\")");
DEFINE_string(transducer_prior_terms, "zero_length,scale",
              "geometric --transducer_priors: the terms taken (zero_length, scale or both)");
DEFINE_string(unsurveyed_readings, "",
              "geometric, with --truth: more readings (same columns) whose poses nobody "
              "surveyed, e.g. logged while the machine worked beyond the survey; their poses "
              "are solved with the layout, so they add what the readings say there (at most "
              "--max_rows of them, 300 by default; not with time_offset)");
DEFINE_string(solve, "",
              "geometric: comma list of anchors, anchors_z, attachments, attachments_z, "
              "zero_length, scale, endpoint_zero_length, endpoint_scale (a term per anchor "
              "and per attachment, summed along each transducer), time_offset, bearing_bias (per "
              "attachment: c2 cos 2psi + s2 sin 2psi with psi the anchor's bearing in the "
              "machine frame, a tag antenna's delay); or auto: the "
              "candidate list that predicts held-out time blocks of the rows best (blocked "
              "cross-validation)");
DEFINE_string(solve_candidates, "",
              "geometric --solve=auto: the candidate lists, ';' between them, 'none' = the "
              "layout as it is (default: none and zero_length with every combination of "
              "scale, attachments, anchors; and each list with attachments again with "
              "bearing_bias where every attachment's cables reach 3 anchors or more)");
DEFINE_bool(endpoint_terms, false,
            "geometric --solve=auto: the default candidates also with endpoint_zero_length "
            "(and endpoint_scale) in place of zero_length (and scale), for transducers that are "
            "ranges between radios (UWB: a range's bias is the sum of both radios' antenna "
            "delays)");
DEFINE_int32(cv_folds, 5, "geometric --solve=auto: time blocks of the cross-validation");
DEFINE_int32(cv_max_rows, 1000, "geometric --solve=auto: rows of each block's fit at most");
DEFINE_double(max_std_dev_sigmas, 3.0,
              "geometric: refuse a calibration whose std dev (as a length) exceeds this many "
              "times the layout's median sigma (or the parameter's prior, if larger)");
DEFINE_bool(estimate_sigma, false,
            "geometric: set the calibrated layout's sigmas from the calibration rows' residuals");
DEFINE_bool(height_from_truth, false,
            "geometric: add the mean of the truth's z column (the machine frame's height) over "
            "the rows to every attachment's z");
DEFINE_string(report_json, "", "geometric: write the parameters with standard deviations (JSON)");
DEFINE_string(poses_out, "", "geometric self-calibration: write the estimated poses (CSV)");
DEFINE_int32(max_rows, 0,
             "geometric: rows used at most, evenly subsampled (0: 300 self-calibration, "
             "3000 with truth)");
DEFINE_double(huber_sigmas, 3.0, "geometric: Huber loss threshold of the robust pass (sigmas)");
DEFINE_double(outlier_sigmas, 5.0, "geometric: readings beyond this are dropped (sigmas)");
DEFINE_double(max_time_offset_s, 1.0,
              "geometric: largest time offset expected; rows this close to the "
              "ends of the "
              "truth log are not used");
DEFINE_string(initial_pose, "",
              "geometric self-calibration: x,y,heading_deg start of the first "
              "row's pose");

DEFINE_string(plan_out, "",
              "plan mode (with --layout, --solve, no --readings): write the "
              "poses to drive "
              "to (poses CSV t,x,y,heading_deg; t = pose number, usable as "
              "wirepose_simulate --maneuver)");
DEFINE_bool(plan_self_calibration, false, "plan: the poses will not be surveyed");
DEFINE_double(plan_target_std_dev, 0.02, "plan: target 1-sigma of lengths (layout units)");
DEFINE_double(plan_target_scale_std_dev, 1e-3, "plan: target 1-sigma of scales");
DEFINE_string(plan_region, "10,45,-6,6,-30,90",
              "plan: candidate region "
              "x_min,x_max,y_min,y_max,heading_min_deg,heading_max_deg");
DEFINE_int32(plan_max_poses, 60, "plan: most poses to plan");
DEFINE_string(plan_problem, "",
              "plan: layout problem JSON (the mine's free space, the machine's body and "
              "keep-out boxes, docs/LAYOUT.md): only poses the machine can take there");
DEFINE_bool(inclinometer, false,
            "inclinometer: the mounting offsets from survey rows (--layout, --readings with "
            "roll_deg,pitch_deg, --truth with roll_deg,pitch_deg, --out)");
DEFINE_string(plan_start, "", "plan: x,y,heading_deg where the machine starts the path");

namespace {

const char kUsage[] =
    "offline calibration of draw-wire transducers.\n"
    "  bench:     wirepose_calibrate --bench=FILE.csv --out=FILE.json "
    "[--bench_step_travel=3:375]\n"
    "             [--merge_into=LAYOUT.json [--merged_out=NEW.json] "
    "[--map=1:T1,...]]\n"
    "  geometric: wirepose_calibrate --layout=INITIAL.json --readings=R.csv "
    "[--truth=T.csv [--unsurveyed_readings=U.csv]]\n"
    "             [--transducer_priors=ELSEWHERE.json] --solve=anchors,zero_length,... "
    "--out=CALIBRATED.json\n"
    "             (--solve=auto: the list that predicts held-out rows best)\n"
    "  plan:      wirepose_calibrate --layout=L.json --solve=LIST "
    "--plan_out=POSES.csv\n"
    "             [--plan_problem=PROBLEM.json] [--plan_self_calibration] "
    "[--plan_target_std_dev=0.02] [--plan_region=...]\n"
    "  inclinometer: wirepose_calibrate --inclinometer --layout=L.json --readings=R.csv "
    "--truth=SURVEY.csv --out=L2.json\n"
    "             (the roll and pitch mounting offsets: mean reading - surveyed attitude)";

int Fail(const std::string& message) {
  std::cerr << "wirepose_calibrate: " << message << "\n";
  return 1;
}

// "x,y,heading_deg" into a pose.
bool ParsePoseFlag(const std::string& text, wirepose::Pose2* pose) {
  std::vector<std::string> f;
  wirepose::SplitCsvLine(text, &f);
  double v[3];
  if (f.size() != 3) return false;
  for (int k = 0; k < 3; ++k)
    if (!wirepose::ParseDouble(f[k], &v[k]) || !std::isfinite(v[k])) return false;
  *pose = wirepose::Pose2(v[0], v[1], wirepose::DegToRad(v[2]));
  return true;
}

int RunBench() {
  if (FLAGS_out.empty() && FLAGS_merge_into.empty())
    return Fail("--bench needs --out=FILE.json and/or --merge_into=LAYOUT.json");
  wirepose::BenchOptions options;
  options.volts_column = FLAGS_bench_volts_column;
  wirepose::ParseIdList(FLAGS_bench_use_ideal_for, &options.ideal_for_transducers);
  wirepose::Status s =
      wirepose::ParseStepTravelOverrides(FLAGS_bench_step_travel, &options.step_travel_overrides);
  if (!s.ok()) return Fail("--bench_step_travel: " + s.message());
  std::vector<std::pair<std::string, std::string>> mapping;
  s = wirepose::ParseBenchMapping(FLAGS_map, &mapping);
  if (!s.ok()) return Fail("--map: " + s.message());
  wirepose::BenchData data;
  s = wirepose::LoadBenchCsv(FLAGS_bench, options, &data);
  if (!s.ok()) return Fail(s.message());
  for (const std::string& w : data.warnings) std::cerr << "warning: " << w << "\n";
  if (!data.implied_step_travel.empty()) {
    std::string hint;
    for (const auto& [step, travel] : data.implied_step_travel) {
      char item[64];
      std::snprintf(item, sizeof(item), "%s%d:%g", hint.empty() ? "" : ",", step, travel);
      hint += item;
    }
    std::cerr << "hint: the ideal_v column implies other travels; --bench_step_travel=" << hint
              << " fits them (docs/CALIBRATION.md)\n";
  }
  wirepose::BenchCalibration cal;
  s = wirepose::FitBenchCalibration(data, &cal);
  if (!s.ok()) return Fail(s.message());
  s = wirepose::CheckBenchAccuracy(data, cal, FLAGS_bench_accuracy_pct_fs);
  if (!s.ok()) {
    if (!FLAGS_accept_out_of_spec) return Fail(s.message() + " (--accept_out_of_spec writes it)");
    std::cerr << "warning: " << s.message() << "\n";
  }

  // Prepare every output before writing any.
  wirepose::Layout layout;
  std::vector<std::string> merge_report;
  if (!FLAGS_merge_into.empty()) {
    s = wirepose::LoadLayout(FLAGS_merge_into, &layout);
    if (!s.ok()) return Fail(s.message());
    s = wirepose::MergeBenchCalibration(cal, mapping, &layout, &merge_report);
    if (!s.ok()) return Fail(FLAGS_merge_into + ": " + s.message());
    s = wirepose::ValidateLayout(layout, FLAGS_merge_into);
    if (!s.ok()) return Fail(s.message());
  } else if (!FLAGS_map.empty()) {
    return Fail("--map needs --merge_into");
  }
  std::cout << wirepose::BenchCalibrationTable(cal);
  if (!FLAGS_out.empty()) {
    s = wirepose::WriteFileAtomically(FLAGS_out, wirepose::BenchCalibrationToJson(cal));
    if (!s.ok()) return Fail(s.message());
  }
  if (!FLAGS_merge_into.empty()) {
    const std::string target = FLAGS_merged_out.empty() ? FLAGS_merge_into : FLAGS_merged_out;
    s = wirepose::SaveLayout(layout, target);
    if (!s.ok()) return Fail(s.message());
    for (const std::string& line : merge_report) std::cout << "merged " << line << "\n";
    std::cout << "wrote " << target << "\n";
  }
  return 0;
}

int RunPlan() {
  wirepose::CalibrationPlanOptions options;
  wirepose::Status s = wirepose::ParseCalibrationParameterSet(FLAGS_solve, &options.solve);
  if (!s.ok()) return Fail(s.message());
  std::vector<std::string> f;
  wirepose::SplitCsvLine(FLAGS_plan_region, &f);
  double v[6];
  bool ok = f.size() == 6;
  for (size_t k = 0; ok && k < 6; ++k)
    ok = wirepose::ParseDouble(f[k], &v[k]) && std::isfinite(v[k]);
  if (!ok)
    return Fail(
        "--plan_region: expected "
        "x_min,x_max,y_min,y_max,heading_min_deg,heading_max_deg");
  options.x_min = v[0];
  options.x_max = v[1];
  options.y_min = v[2];
  options.y_max = v[3];
  options.heading_min_rad = wirepose::DegToRad(v[4]);
  options.heading_max_rad = wirepose::DegToRad(v[5]);
  options.surveyed_poses = !FLAGS_plan_self_calibration;
  options.target_length_std_dev = FLAGS_plan_target_std_dev;
  options.target_scale_std_dev = FLAGS_plan_target_scale_std_dev;
  options.max_poses = FLAGS_plan_max_poses;
  if (!FLAGS_plan_start.empty()) {
    wirepose::Pose2 start;
    if (!ParsePoseFlag(FLAGS_plan_start, &start))
      return Fail("--plan_start: expected x,y,heading_deg, got '" + FLAGS_plan_start + "'");
    options.start = start;
  }
  wirepose::Layout layout;
  s = wirepose::LoadLayout(FLAGS_layout, &layout);
  if (!s.ok()) return Fail(s.message());
  wirepose::LayoutProblem problem;
  if (!FLAGS_plan_problem.empty()) {
    s = wirepose::LoadLayoutProblem(FLAGS_plan_problem, &problem);
    if (!s.ok()) return Fail(s.message());
    options.problem = &problem;
  }
  const wirepose::CalibrationPlan plan = wirepose::PlanCalibrationPoses(layout, options);
  if (plan.poses.empty()) return Fail(plan.status.ToString());
  std::ostringstream o;
  o << "t,x,y,heading_deg\n";
  o.precision(10);
  for (size_t k = 0; k < plan.poses.size(); ++k)
    o << k << "," << plan.poses[k].x << "," << plan.poses[k].y << ","
      << wirepose::RadToDeg(plan.poses[k].heading_rad) << "\n";
  if (!plan.status.ok()) return Fail(plan.status.ToString());
  s = wirepose::WriteFileAtomically(FLAGS_plan_out, o.str());
  if (!s.ok()) return Fail(s.message());
  std::cout << plan.poses.size() << " poses (" << plan.candidates_feasible << " of "
            << plan.candidates_considered << " grid poses feasible), "
            << wirepose::Fmt("%.0f", plan.drive_time_s)
            << " s of driving at the machine's limits; predicted 1-sigma at the plan:\n";
  for (const wirepose::CalibratedParameter& p : plan.predicted)
    std::printf("  %-34s %12.4g\n", p.name.c_str(), p.std_dev);
  std::cout << "wrote " << FLAGS_plan_out << "\n";
  return 0;
}

// The inclinometer's mounting offsets from survey rows into the layout.
int RunInclinometer() {
  if (FLAGS_readings.empty() || FLAGS_truth.empty() || FLAGS_out.empty())
    return Fail("--inclinometer needs --readings=R.csv, --truth=SURVEY.csv and --out=L.json");
  if (!FLAGS_solve.empty()) return Fail("--inclinometer calibrates the offsets only: no --solve");
  wirepose::Layout layout;
  wirepose::Status s = wirepose::LoadLayout(FLAGS_layout, &layout);
  if (!s.ok()) return Fail(s.message());
  wirepose::CsvTable readings, truth;
  if (!(s = wirepose::ReadCsvTable(FLAGS_readings, &readings)).ok()) return Fail(s.message());
  if (!(s = wirepose::ReadCsvTable(FLAGS_truth, &truth)).ok()) return Fail(s.message());
  wirepose::InclinometerCalibrationResult r;
  if (!(s = wirepose::CalibrateInclinometer(readings, truth, &r)).ok()) return Fail(s.message());
  wirepose::Inclinometer inc = layout.inclinometer.value_or(wirepose::Inclinometer());
  inc.roll_offset_deg = r.roll_offset_deg;
  inc.pitch_offset_deg = r.pitch_offset_deg;
  // The sensor's 1-sigma against the survey, if larger than the declared one.
  inc.sigma_deg =
      std::max(inc.sigma_deg, std::max(r.roll_residual_sd_deg, r.pitch_residual_sd_deg));
  layout.inclinometer = inc;
  if (!(s = wirepose::ValidateLayout(layout, FLAGS_out)).ok()) return Fail(s.message());
  std::printf(
      "inclinometer from %d rows: roll offset %.4f +/- %.4f deg (residual sd %.4f), "
      "pitch offset %.4f +/- %.4f deg (residual sd %.4f); sigma_deg %.4g\n",
      r.rows, r.roll_offset_deg, r.roll_offset_std_dev_deg, r.roll_residual_sd_deg,
      r.pitch_offset_deg, r.pitch_offset_std_dev_deg, r.pitch_residual_sd_deg, inc.sigma_deg);
  if (!(s = wirepose::SaveLayout(layout, FLAGS_out)).ok()) return Fail(s.message());
  std::cout << "wrote " << FLAGS_out << "\n";
  return 0;
}

int RunGeometric() {
  if (FLAGS_readings.empty()) return Fail("--layout needs --readings=R.csv (see --help)");
  if (FLAGS_solve.empty()) return Fail("--solve=LIST (or --solve=auto) is required (see --help)");
  if (FLAGS_out.empty()) return Fail("--out=CALIBRATED.json is required");
  wirepose::GeometricCalibrationOptions options;
  wirepose::Status s;
  if (FLAGS_solve == "auto") {
    options.solve_auto = true;
    if (!FLAGS_solve_candidates.empty()) {
      s = wirepose::ParseCalibrationCandidates(FLAGS_solve_candidates, &options.candidates);
      if (!s.ok()) return Fail(s.message());
    }
  } else {
    if (!FLAGS_solve_candidates.empty()) return Fail("--solve_candidates needs --solve=auto");
    s = wirepose::ParseCalibrationParameterSet(FLAGS_solve, &options.solve);
    if (!s.ok()) return Fail(s.message());
  }
  if (FLAGS_endpoint_terms && !options.solve_auto)
    return Fail("--endpoint_terms needs --solve=auto (a list names endpoint_zero_length itself)");
  if (FLAGS_endpoint_terms && !FLAGS_solve_candidates.empty())
    return Fail("--endpoint_terms adds to the default candidates: not with --solve_candidates");
  options.endpoint_candidates = FLAGS_endpoint_terms;
  if (FLAGS_cv_folds < 2) return Fail("--cv_folds must be at least 2");
  if (FLAGS_cv_max_rows < 10) return Fail("--cv_max_rows must be at least 10");
  if (!(FLAGS_max_std_dev_sigmas > 0)) return Fail("--max_std_dev_sigmas must be > 0");
  options.cv_folds = FLAGS_cv_folds;
  options.cv_max_rows = FLAGS_cv_max_rows;
  options.max_std_dev_sigmas = FLAGS_max_std_dev_sigmas;
  options.estimate_sigma = FLAGS_estimate_sigma;
  options.height_from_truth = FLAGS_height_from_truth;
  if (FLAGS_height_from_truth && FLAGS_truth.empty())
    return Fail("--height_from_truth needs --truth=T.csv with a z column");
  if (FLAGS_max_rows < 0) return Fail("--max_rows must be >= 0");
  if (FLAGS_max_rows > 0) {
    options.max_rows_self_calibration = FLAGS_max_rows;
    options.max_rows_with_truth = FLAGS_max_rows;
  }
  if (!(FLAGS_huber_sigmas > 0)) return Fail("--huber_sigmas must be > 0");
  if (!(FLAGS_outlier_sigmas > 0)) return Fail("--outlier_sigmas must be > 0");
  if (!(FLAGS_max_time_offset_s >= 0)) return Fail("--max_time_offset_s must be >= 0");
  options.huber_sigmas = FLAGS_huber_sigmas;
  options.outlier_sigmas = FLAGS_outlier_sigmas;
  options.max_time_offset_s = FLAGS_max_time_offset_s;
  if (!FLAGS_initial_pose.empty()) {
    wirepose::Pose2 start;
    if (!ParsePoseFlag(FLAGS_initial_pose, &start))
      return Fail("--initial_pose: expected x,y,heading_deg, got '" + FLAGS_initial_pose + "'");
    options.initial_pose = start;
  }

  wirepose::Layout initial;
  s = wirepose::LoadLayout(FLAGS_layout, &initial);
  if (!s.ok()) return Fail(s.message());
  std::string priors_line;
  if (!FLAGS_transducer_priors.empty()) {
    wirepose::Layout elsewhere;
    s = wirepose::LoadLayout(FLAGS_transducer_priors, &elsewhere);
    if (!s.ok()) return Fail("--transducer_priors: " + s.message());
    wirepose::TransducerPriorTerms terms;
    s = wirepose::ParseTransducerPriorTerms(FLAGS_transducer_prior_terms, &terms);
    if (!s.ok()) return Fail("--transducer_prior_terms: " + s.message());
    wirepose::TransducerPriorsSummary summary;
    s = wirepose::ApplyTransducerPriors(elsewhere, FLAGS_transducer_priors, &initial, &summary,
                                        terms);
    if (!s.ok()) return Fail("--transducer_priors: " + s.message());
    priors_line = "transducer priors from " + FLAGS_transducer_priors + ": " + summary.ToString();
  }
  wirepose::ReadingsLog readings;
  s = wirepose::LoadReadingsLog(FLAGS_readings, initial, &readings);
  if (!s.ok()) return Fail(s.message());
  wirepose::TruthLog truth;
  if (!FLAGS_truth.empty()) {
    s = wirepose::LoadTruthLog(FLAGS_truth, &truth);
    if (!s.ok()) return Fail(s.message());
  }
  wirepose::ReadingsLog unsurveyed;
  if (!FLAGS_unsurveyed_readings.empty()) {
    if (FLAGS_truth.empty())
      return Fail(
          "--unsurveyed_readings needs --truth (without surveyed rows every row is unsurveyed: "
          "pass them as --readings for a self-calibration)");
    s = wirepose::LoadReadingsLog(FLAGS_unsurveyed_readings, initial, &unsurveyed);
    if (!s.ok()) return Fail(s.message());
    options.unsurveyed = &unsurveyed;
  }
  LOG(INFO) << "calibrating " << (options.solve_auto ? "(--solve=auto)" : options.solve.ToString())
            << " from " << readings.num_rows() << " rows"
            << (FLAGS_truth.empty() ? " (self-calibration)" : " with truth poses")
            << (options.unsurveyed ? " and " + std::to_string(unsurveyed.num_rows()) +
                                         " unsurveyed rows"
                                   : std::string());
  const wirepose::GeometricCalibrationResult r = wirepose::CalibrateGeometry(
      initial, readings, FLAGS_truth.empty() ? nullptr : &truth, options);
  if (!FLAGS_report_json.empty()) {
    // Written on refusal too: it names what is unidentified and the poses to
    // add.
    s = wirepose::WriteFileAtomically(FLAGS_report_json, r.ToJson());
    if (!s.ok()) return Fail(s.message());
  }
  if (!r.status.ok()) {
    // The candidates' figures help to understand a refused model choice.
    if (!r.candidates.empty()) std::cerr << r.Report();
    return Fail(r.status.ToString());
  }
  if (!priors_line.empty()) std::cout << priors_line << "\n";
  std::cout << r.Report();
  if (!FLAGS_poses_out.empty()) {
    if (r.poses.empty())
      return Fail("--poses_out: only self-calibration or --unsurveyed_readings estimates poses");
    std::ostringstream o;
    o << "t,x,y,heading_deg\n";
    o.precision(10);
    for (size_t k = 0; k < r.poses.size(); ++k)
      o << r.pose_times[k] << "," << r.poses[k].x << "," << r.poses[k].y << ","
        << wirepose::RadToDeg(r.poses[k].heading_rad) << "\n";
    s = wirepose::WriteFileAtomically(FLAGS_poses_out, o.str());
    if (!s.ok()) return Fail(s.message());
  }
  s = wirepose::SaveLayout(r.layout, FLAGS_out);
  if (!s.ok()) return Fail(s.message());
  std::cout << "wrote " << FLAGS_out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wirepose_calibrate", kUsage, &argc, &argv, &exit_code))
    return exit_code;
  const bool bench = !FLAGS_bench.empty();
  const bool geometric = !FLAGS_layout.empty();
  if (bench && geometric) return Fail("give either --bench or --layout, not both");
  // Every output is checked before any is written (no half-done runs).
  for (const std::string* out :
       {&FLAGS_out, &FLAGS_merged_out, &FLAGS_plan_out, &FLAGS_report_json, &FLAGS_poses_out}) {
    if (out->empty()) continue;
    const wirepose::Status s = wirepose::CheckOutputPath(*out);
    if (!s.ok()) return Fail(s.message());
  }
  if (!gflags::GetCommandLineFlagInfoOrDie("transducer_prior_terms").is_default &&
      FLAGS_transducer_priors.empty())
    return Fail("--transducer_prior_terms needs --transducer_priors=ELSEWHERE.json");
  const bool geometric_run = geometric && FLAGS_plan_out.empty() && !FLAGS_inclinometer;
  if (!FLAGS_transducer_priors.empty() && !geometric_run)
    return Fail("--transducer_priors is for a geometric calibration (--layout with --readings)");
  if (bench) return RunBench();
  if (geometric && !FLAGS_plan_out.empty()) {
    if (!FLAGS_readings.empty()) return Fail("--plan_out plans a survey: give no --readings");
    if (FLAGS_solve.empty()) return Fail("--plan_out needs --solve=LIST");
    return RunPlan();
  }
  if (FLAGS_inclinometer) {
    if (!geometric) return Fail("--inclinometer needs --layout=L.json");
    return RunInclinometer();
  }
  if (geometric) return RunGeometric();
  return Fail(
      "give --bench=FILE (bench calibration) or --layout=FILE (geometric; see "
      "--help)");
}
