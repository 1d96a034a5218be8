// The offline tools in the Python binding: simulate (simulator/), bench and
// geometric calibration (calibration/), layout design (layout_opt/). Each
// takes the arguments the matching app takes as flags, checks them as the
// app does, runs with the GIL released and returns a dict.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "calibration/bench_calibration.h"
#include "calibration/geometric_calibration.h"
#include "calibration/survey_log.h"
#include "calibration/transducer_priors.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "layout_opt/layout_problem.h"
#include "layout_opt/layout_report.h"
#include "layout_opt/layout_search.h"
#include "layout_opt/layout_verify.h"
#include "python/binding.h"
#include "simulator/fault_model.h"
#include "simulator/maneuver.h"
#include "simulator/sensor_model.h"
#include "simulator/simulator.h"

namespace wirepose {
namespace python {
namespace {

// %.17g: reads back to the same double (finite values).
std::string Exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

// Truth poses from a path or a dict of arrays t, x, y, heading_deg (through
// the same parser as a file, so headings are unwrapped the same way).
Status TruthFrom(py::handle obj, TruthLog* truth) {
  if (IsPathLike(obj)) return LoadTruthLog(PathString(obj, "truth"), truth);
  if (!py::isinstance<py::dict>(obj))
    ThrowTypeError("truth: expected a path or a dict with arrays t, x, y, heading_deg");
  py::dict d = py::reinterpret_borrow<py::dict>(obj);
  std::vector<py::array_t<double, py::array::c_style>> cols;
  for (const char* key : {"t", "x", "y", "heading_deg"}) {
    if (!d.contains(key)) ThrowValueError(std::string("truth: no key '") + key + "'");
    cols.push_back(DoubleArray(d[key], (std::string("truth['") + key + "']").c_str(), 1));
    if (cols.back().shape(0) != cols[0].shape(0))
      ThrowValueError("truth: arrays t, x, y, heading_deg must have the same length");
  }
  std::string text = "t,x,y,heading_deg\n";
  for (py::ssize_t i = 0; i < cols[0].shape(0); ++i)
    text += Exact(cols[0].at(i)) + "," + Exact(cols[1].at(i)) + "," + Exact(cols[2].at(i)) + "," +
            Exact(cols[3].at(i)) + "\n";
  return ParseTruthLog(text, "<truth>", truth);
}

py::array_t<double> Column(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) a.mutable_at(i) = v[i];
  return a;
}

py::array_t<double> PosesArray(const std::vector<Pose2>& poses) {
  py::array_t<double> a({static_cast<py::ssize_t>(poses.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < poses.size(); ++i) {
    m(i, 0) = poses[i].x;
    m(i, 1) = poses[i].y;
    m(i, 2) = RadToDeg(poses[i].heading_rad);
  }
  return a;
}

// ---------------------------------------------------------------- simulate

py::dict Simulate(const Layout& layout, py::object maneuver, double rate_hz, uint64_t seed,
                  py::object faults, const std::string& errors_name, const std::string& transducer,
                  double linearity_pct_fs, double transducer_noise_pct_fs, py::object adc,
                  py::object quantize, double adc_noise_lsb, double adc_accuracy_pct_fsr,
                  const std::string& sampling) {
  // The checks of apps/wirepose_simulate.cc, in its order.
  if (!(rate_hz > 0) || !(rate_hz <= 1e6)) ThrowValueError("rate_hz must be a number in (0, 1e6]");
  SimulationOptions options;
  options.seed = seed;
  options.rate_hz = rate_hz;
  if (errors_name == "paper")
    options.errors = SensorErrorModel::Paper();
  else if (errors_name == "none")
    options.errors = SensorErrorModel::None();
  else
    ThrowValueError("errors='" + errors_name + "': expected 'paper' or 'none'");
  SensorErrorModel& errors = options.errors;
  if (!transducer.empty() && !ParseTransducerErrorKind(transducer, &errors.transducer.kind))
    ThrowValueError("transducer='" + transducer +
                    "': expected none, typical, stated, appendix or appendix_general");
  if (!std::isnan(linearity_pct_fs)) {
    if (!(linearity_pct_fs > 0 && linearity_pct_fs < 100))
      ThrowValueError("linearity_pct_fs must be in (0, 100)");
    errors.transducer.linearity_fraction_fs = linearity_pct_fs / 100.0;
  }
  if (!std::isnan(transducer_noise_pct_fs)) {
    if (!(transducer_noise_pct_fs >= 0 && transducer_noise_pct_fs < 100))
      ThrowValueError("transducer_noise_pct_fs must be in [0, 100)");
    errors.transducer.noise_fraction_fs = transducer_noise_pct_fs / 100.0;
  }
  if (!adc.is_none()) errors.adc.enabled = adc.cast<bool>();
  if (!quantize.is_none()) errors.adc.quantize = quantize.cast<bool>();
  if (!std::isnan(adc_noise_lsb)) {
    if (!(adc_noise_lsb >= 0 && adc_noise_lsb < 4096))
      ThrowValueError("adc_noise_lsb must be in [0, 4096)");
    errors.adc.noise_lsb_rms = adc_noise_lsb;
  }
  if (!std::isnan(adc_accuracy_pct_fsr)) {
    if (!(adc_accuracy_pct_fsr >= 0 && adc_accuracy_pct_fsr < 100))
      ThrowValueError("adc_accuracy_pct_fsr must be in [0, 100)");
    errors.adc.accuracy_fraction_fsr = adc_accuracy_pct_fsr / 100.0;
  }
  if (!sampling.empty() && !ParseSamplingError(sampling, &errors.sampling))
    ThrowValueError("sampling='" + sampling + "': expected none, hold or latency");
  if (!errors.adc.enabled &&
      (!quantize.is_none() || !std::isnan(adc_noise_lsb) || !std::isnan(adc_accuracy_pct_fsr)))
    ThrowValueError("A/D arguments given with the A/D off (adc=False or errors='none')");

  ThrowIfError(ValidateLayout(layout, "layout"));
  std::string fault_text;
  if (py::isinstance<py::str>(faults)) {
    fault_text = faults.cast<std::string>();
  } else if (!faults.is_none()) {
    for (py::handle f : faults) {
      if (!py::isinstance<py::str>(f))
        ThrowTypeError("faults: expected 'type:transducer:start_s:size[:end_s]' strings");
      if (!fault_text.empty()) fault_text += ",";
      fault_text += f.cast<std::string>();
    }
  }
  Status s = ParseFaultList(fault_text, layout, &options.faults);
  if (!s.ok()) ThrowIfError(Status(s.code(), "faults: " + s.message()));

  Trajectory trajectory;
  Maneuver reference;
  if (py::isinstance<py::str>(maneuver) &&
      Maneuver::Reference(maneuver.cast<std::string>(), &reference)) {
    trajectory = Trajectory::FromManeuver(reference);
  } else if (py::isinstance<py::dict>(maneuver)) {
    TruthLog poses;
    ThrowIfError(TruthFrom(maneuver, &poses));
    ThrowIfError(Trajectory::FromSamples(poses.t, poses.poses, &trajectory));
  } else if (IsPathLike(maneuver)) {
    const std::string path = PathString(maneuver, "maneuver");
    s = Trajectory::FromPosesCsv(path, &trajectory);
    if (!s.ok())
      ThrowIfError(Status(s.code(), "maneuver='" + path +
                                        "': not advance or crosscut, and not a readable poses "
                                        "CSV: " +
                                        s.message()));
  } else {
    ThrowTypeError(
        "maneuver: expected 'advance', 'crosscut', a poses CSV path or a dict of arrays t, x, "
        "y, heading_deg");
  }
  const double num_samples = (trajectory.end_time() - trajectory.start_time()) * rate_hz;
  if (!(num_samples <= 1e7))
    ThrowValueError("the run would have " + std::to_string(num_samples) +
                    " samples (maneuver duration x rate_hz); at most 1e7 are simulated");

  SimulationResult run;
  {
    py::gil_scoped_release release;
    s = Simulate(layout, trajectory, trajectory.SampleTimes(rate_hz), options, &run);
  }
  ThrowIfError(s);

  const py::ssize_t n = static_cast<py::ssize_t>(run.samples.size());
  const py::ssize_t m = layout.num_transducers();
  py::array_t<double> t(n), x(n), y(n), heading(n), age(n), readings({n, m}), volts({n, m});
  StringColumn fault;
  auto r = readings.mutable_unchecked<2>();
  auto v = volts.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const SimulatedSample& sample = run.samples[i];
    t.mutable_at(i) = sample.t;
    x.mutable_at(i) = sample.truth.x;
    y.mutable_at(i) = sample.truth.y;
    heading.mutable_at(i) = RadToDeg(sample.truth.heading_rad);
    age.mutable_at(i) = sample.reading_age_s;
    for (py::ssize_t j = 0; j < m; ++j) {
      r(i, j) = sample.readings[j];
      v(i, j) = sample.volts[j];
    }
    fault.Add(sample.fault);
  }
  py::dict out;
  out["t"] = t;
  out["x"] = x;
  out["y"] = y;
  out["heading_deg"] = heading;
  out["fault"] = fault.ToNumpy();
  out["readings"] = readings;
  out["volts"] = volts;
  out["reading_age_s"] = age;
  return out;
}

// ---------------------------------------------------------------- bench calibration

py::dict LineDict(const BenchLine& l) {
  py::dict d;
  d["id"] = l.id;
  d["num_points"] = l.num_points;
  d["offset_v"] = l.offset_v;
  d["slope_v_per_unit"] = l.slope_v_per_unit;
  d["sigma"] = l.sigma;
  d["max_error"] = l.max_error;
  d["rms_about_pooled"] = l.rms_about_pooled;
  return d;
}

std::string JoinText(py::handle obj, const char* what, bool pairs) {
  if (obj.is_none()) return "";
  if (py::isinstance<py::str>(obj)) return obj.cast<std::string>();
  std::string text;
  auto item = [&](py::handle k, py::handle v) {
    if (!text.empty()) text += ",";
    text += std::string(py::str(k)) + ":" + std::string(py::str(v));
  };
  if (pairs && py::isinstance<py::dict>(obj)) {
    for (auto kv : py::reinterpret_borrow<py::dict>(obj)) {
      // Numbers keep every digit (repr), as the text parser reads them back.
      item(kv.first,
           py::isinstance<py::float_>(kv.second) ? py::repr(kv.second) : py::str(kv.second));
    }
    return text;
  }
  if (pairs) {
    for (py::handle p : obj) {
      py::tuple tp = py::reinterpret_borrow<py::object>(p).cast<py::tuple>();
      if (tp.size() != 2) ThrowValueError(std::string(what) + ": expected pairs");
      item(tp[0], tp[1]);
    }
    return text;
  }
  for (py::handle p : obj) {
    if (!text.empty()) text += ",";
    text += std::string(py::str(p));
  }
  return text;
}

py::dict CalibrateBench(py::object bench, py::object step_travel, const std::string& volts_column,
                        py::object use_ideal_for, py::object merge_into, py::object map) {
  // The steps of apps/wirepose_calibrate.cc RunBench.
  BenchOptions options;
  options.volts_column = volts_column;
  ParseIdList(JoinText(use_ideal_for, "use_ideal_for", false), &options.ideal_for_transducers);
  Status s = ParseStepTravelOverrides(JoinText(step_travel, "step_travel", true),
                                      &options.step_travel_overrides);
  if (!s.ok()) ThrowIfError(Status(s.code(), "step_travel: " + s.message()));
  std::vector<std::pair<std::string, std::string>> mapping;
  s = ParseBenchMapping(JoinText(map, "map", true), &mapping);
  if (!s.ok()) ThrowIfError(Status(s.code(), "map: " + s.message()));
  if (merge_into.is_none() && !mapping.empty()) ThrowValueError("map needs merge_into");
  const std::string path = PathString(bench, "bench");
  BenchData data;
  BenchCalibration cal;
  {
    py::gil_scoped_release release;
    s = LoadBenchCsv(path, options, &data);
    if (s.ok()) s = FitBenchCalibration(data, &cal);
  }
  ThrowIfError(s);
  py::dict out;
  out["units"] = LengthUnitName(cal.units);
  py::list lines;
  for (const BenchLine& l : cal.transducers) lines.append(LineDict(l));
  out["transducers"] = lines;
  out["pooled"] = LineDict(cal.pooled);
  out["warnings"] = data.warnings;
  out["implied_step_travel"] = data.implied_step_travel;
  out["json"] = BenchCalibrationToJson(cal);
  out["table"] = BenchCalibrationTable(cal);
  if (!merge_into.is_none()) {
    Layout layout = merge_into.cast<Layout>();
    std::vector<std::string> report;
    s = MergeBenchCalibration(cal, mapping, &layout, &report);
    if (!s.ok()) ThrowIfError(Status(s.code(), "merge_into: " + s.message()));
    ThrowIfError(ValidateLayout(layout, "merge_into"));
    out["layout"] = layout;
    out["merge_report"] = report;
  }
  return out;
}

// ---------------------------------------------------------------- geometric calibration

py::dict ApplyPriors(const Layout& elsewhere, const Layout& layout, const std::string& terms) {
  // As wirepose_calibrate --transducer_priors --transducer_prior_terms.
  TransducerPriorTerms t;
  ThrowIfError(ParseTransducerPriorTerms(terms, &t));
  Layout out = layout;
  TransducerPriorsSummary summary;
  ThrowIfError(ApplyTransducerPriors(elsewhere, "elsewhere", &out, &summary, t));
  py::dict d;
  d["layout"] = out;
  d["zero_length_priors"] = summary.zero_length_priors;
  d["scale_priors"] = summary.scale_priors;
  d["values_only"] = summary.values_only;
  d["inflation"] = summary.inflation;
  d["summary"] = summary.ToString();
  return d;
}

py::dict CalibrateGeometric(const Layout& initial, py::object readings, py::object t,
                            py::object truth, const std::string& solve, int max_rows,
                            double huber_sigmas, double outlier_sigmas, double max_time_offset_s,
                            py::object initial_pose, double max_std_dev_sigmas) {
  // The checks of apps/wirepose_calibrate.cc RunGeometric.
  GeometricCalibrationOptions options;
  ThrowIfError(ParseCalibrationParameterSet(solve, &options.solve));
  if (max_rows < 0) ThrowValueError("max_rows must be >= 0");
  if (max_rows > 0) {
    options.max_rows_self_calibration = max_rows;
    options.max_rows_with_truth = max_rows;
  }
  if (!(huber_sigmas > 0)) ThrowValueError("huber_sigmas must be > 0");
  if (!(outlier_sigmas > 0)) ThrowValueError("outlier_sigmas must be > 0");
  if (!(max_time_offset_s >= 0)) ThrowValueError("max_time_offset_s must be >= 0");
  if (!(max_std_dev_sigmas > 0)) ThrowValueError("max_std_dev_sigmas must be > 0");
  options.max_std_dev_sigmas = max_std_dev_sigmas;
  options.huber_sigmas = huber_sigmas;
  options.outlier_sigmas = outlier_sigmas;
  options.max_time_offset_s = max_time_offset_s;
  if (!initial_pose.is_none()) {
    auto p = DoubleArray(initial_pose, "initial_pose", 1);
    if (p.shape(0) != 3 || !std::isfinite(p.at(0)) || !std::isfinite(p.at(1)) ||
        !std::isfinite(p.at(2)))
      ThrowValueError("initial_pose: expected finite (x, y, heading_deg)");
    options.initial_pose = Pose2(p.at(0), p.at(1), DegToRad(p.at(2)));
  }
  ThrowIfError(ValidateLayout(initial, "layout"));
  ReadingsLog log;
  if (IsPathLike(readings)) {
    if (!t.is_none()) ThrowValueError("t: give it only with a readings array, not a file");
    ThrowIfError(LoadReadingsLog(PathString(readings, "readings"), initial, &log));
  } else {
    if (t.is_none()) ThrowValueError("t: required with a readings array");
    auto ta = DoubleArray(t, "t", 1);
    auto ra = DoubleArray(readings, "readings", 2);
    const py::ssize_t n = ta.shape(0), m = initial.num_transducers();
    if (ra.shape(0) != n || ra.shape(1) != m)
      ThrowValueError("readings: expected shape (" + std::to_string(n) + ", " + std::to_string(m) +
                      ")");
    if (n == 0) ThrowValueError("readings: no rows");
    log.source = "<readings>";
    for (py::ssize_t i = 0; i < n; ++i) {
      const double ti = ta.at(i);
      if (!std::isfinite(ti)) ThrowValueError("t[" + std::to_string(i) + "] is not finite");
      if (i > 0 && ti < ta.at(i - 1))
        ThrowValueError("t[" + std::to_string(i) + "]: time goes backwards");
      log.t.push_back(ti);
      log.readings.emplace_back(Eigen::Map<const Eigen::VectorXd>(ra.data(i, 0), m));
    }
  }
  TruthLog truth_log;
  const bool with_truth = !truth.is_none();
  if (with_truth) ThrowIfError(TruthFrom(truth, &truth_log));
  GeometricCalibrationResult r;
  {
    py::gil_scoped_release release;
    r = CalibrateGeometry(initial, log, with_truth ? &truth_log : nullptr, options);
  }
  if (!r.status.ok()) {
    // A refusal names the unidentified parameters and the poses to add.
    ThrowIfError(Status(r.status.code(), r.status.ToString()));
  }
  py::dict out;
  out["layout"] = r.layout;
  py::list params;
  for (const CalibratedParameter& p : r.parameters) {
    py::dict d;
    d["name"] = p.name;
    d["initial"] = p.initial;
    d["value"] = p.value;
    d["std_dev"] = p.std_dev;
    params.append(d);
  }
  out["parameters"] = params;
  out["gauge"] = r.gauge;
  out["rows_in_log"] = r.rows_in_log;
  out["rows_used"] = r.rows_used;
  out["readings_used"] = r.readings_used;
  out["outliers"] = r.outliers;
  out["rms_normalized_residual"] = r.rms_normalized_residual;
  out["variance_factor"] = r.variance_factor;
  out["pose_times"] = Column(r.pose_times);
  out["poses"] = PosesArray(r.poses);
  out["report"] = r.Report();
  out["json"] = r.ToJson();
  return out;
}

// ---------------------------------------------------------------- layout design

py::dict EvaluationDict(const LayoutEvaluation& e, double tolerance) {
  py::dict d;
  d["worst_score"] = e.worst_score;
  d["worst_position"] = e.worst_position;
  d["worst_heading_deg"] = RadToDeg(e.worst_heading_rad);
  d["worst_guaranteed_position"] = e.worst_guaranteed_position;
  d["worst_guaranteed_heading_deg"] = RadToDeg(e.worst_guaranteed_heading_rad);
  d["worst_min_detectable_fault"] = e.worst_min_detectable_fault;
  d["constraints_violated"] = e.constraints.Describe(tolerance);
  return d;
}

py::dict FiguresDict(const VerifyFigures& f) {
  py::dict d;
  d["mc_position_2sigma"] = f.mc_position_2sigma;
  d["mc_heading_2sigma_deg"] = RadToDeg(f.mc_heading_2sigma_rad);
  d["mc_mean_ratio_position"] = f.mc_mean_ratio_position;
  d["mc_mean_ratio_heading"] = f.mc_mean_ratio_heading;
  d["mc_max_position_error"] = f.mc_max_position_error;
  d["mc_max_heading_error_deg"] = RadToDeg(f.mc_max_heading_error_rad);
  d["vertex_position"] = f.vertex_position;
  d["vertex_heading_deg"] = RadToDeg(f.vertex_heading_rad);
  d["non_ok"] = f.non_ok;
  d["samples"] = f.samples;
  return d;
}

py::dict DesignLayout(py::object problem_obj, uint32_t seed, int max_evals,
                      const std::string& global_algorithm, int search_poses, int dense_poses,
                      bool verify, int mc_draws, int estimator_draws, bool report,
                      py::object base_dir) {
  // The checks of apps/wirepose_layout.cc.
  if (max_evals < 10) ThrowValueError("max_evals must be >= 10");
  if (search_poses < 2 || dense_poses < 2)
    ThrowValueError("search_poses and dense_poses must be >= 2");
  if (mc_draws < 2 || estimator_draws < 0)
    ThrowValueError("mc_draws must be >= 2 and estimator_draws >= 0");
  LayoutProblem problem;
  if (py::isinstance<py::dict>(problem_obj)) {
    const std::string text =
        py::module_::import("json").attr("dumps")(problem_obj).cast<std::string>();
    const std::string dir = base_dir.is_none()
                                ? py::module_::import("os").attr("getcwd")().cast<std::string>()
                                : PathString(base_dir, "base_dir");
    ThrowIfError(ParseLayoutProblemJson(text, "<dict>", dir, &problem));
  } else {
    if (!base_dir.is_none()) ThrowValueError("base_dir: only with a problem dict");
    ThrowIfError(LoadLayoutProblem(PathString(problem_obj, "problem"), &problem));
  }
  LayoutSearchOptions options;
  options.seed = seed;
  options.max_evals = max_evals;
  options.global_algorithm = global_algorithm;
  options.search_poses_per_maneuver = search_poses;
  options.dense_poses_per_maneuver = dense_poses;
  LayoutSearchResult result;
  VerifyResult verified;
  std::string svg;
  Status s;
  {
    py::gil_scoped_release release;
    result = SearchLayout(problem, options);
    s = result.status;
    if (s.ok() && verify) {
      VerifyOptions vo;
      vo.rate_hz = problem.objective.sample_rate_hz;
      vo.draws = mc_draws;
      vo.estimator_draws = estimator_draws;
      vo.estimator_vertices = estimator_draws > 0;
      vo.seed = seed;
      verified = VerifyLayout(problem, result.layout, vo);
      if (!verified.status.ok())
        s = Status(verified.status.code(), "verification: " + verified.status.message());
    }
    if (s.ok() && report) svg = LayoutReportSvg(problem, result, verify ? &verified : nullptr);
  }
  ThrowIfError(s);
  py::dict out;
  out["layout"] = result.layout;
  out["initial_layout"] = result.initial_layout;
  out["units"] = LengthUnitName(problem.units);
  out["worst_position"] = result.dense.worst_position;
  out["worst_heading_deg"] = RadToDeg(result.dense.worst_heading_rad);
  out["dense"] = EvaluationDict(result.dense, options.constraint_tolerance);
  out["searched"] = EvaluationDict(result.searched, options.constraint_tolerance);
  out["initial_dense"] = EvaluationDict(result.initial_dense, options.constraint_tolerance);
  out["feasible"] = result.feasible;
  out["dense_agrees"] = result.dense_agrees;
  out["evaluations"] = result.evaluations;
  out["global_evaluations"] = result.global_evaluations;
  out["refinement_rounds"] = result.refinement_rounds;
  out["seconds"] = result.seconds;
  out["global_result"] = result.global_result;
  out["local_result"] = result.local_result;
  out["x"] = result.x;
  if (verify) {
    py::dict v;
    v["poses"] = verified.poses;
    v["predicted_position_2sigma"] = verified.predicted_position_2sigma;
    v["predicted_heading_2sigma_deg"] = RadToDeg(verified.predicted_heading_2sigma_rad);
    v["predicted_guaranteed_position"] = verified.predicted_guaranteed_position;
    v["predicted_guaranteed_heading_deg"] = RadToDeg(verified.predicted_guaranteed_heading_rad);
    v["gauss_newton"] = FiguresDict(verified.gauss_newton);
    v["estimator"] = verified.estimator_run ? py::object(FiguresDict(verified.estimator))
                                            : py::object(py::none());
    out["verify"] = v;
  } else {
    out["verify"] = py::none();
  }
  out["svg"] = report ? py::object(py::str(svg)) : py::object(py::none());
  return out;
}

}  // namespace

void BindTools(py::module_& m) {
  const double nan = std::nan("");
  m.def("simulate", &Simulate, py::arg("layout"), py::arg("maneuver") = "advance",
        py::arg("rate_hz") = 5.0, py::arg("seed") = 1, py::kw_only(), py::arg("faults") = "",
        py::arg("errors") = "paper", py::arg("transducer") = "", py::arg("linearity_pct_fs") = nan,
        py::arg("transducer_noise_pct_fs") = nan, py::arg("adc") = py::none(),
        py::arg("quantize") = py::none(), py::arg("adc_noise_lsb") = nan,
        py::arg("adc_accuracy_pct_fsr") = nan, py::arg("sampling") = "",
        R"doc(
A synthetic run, as wirepose_simulate (same arguments as its flags, same
numbers for the same seed).

maneuver: 'advance', 'crosscut' (SCENARIO.md), a poses CSV path (t, x, y,
heading_deg) or a dict of such arrays, resampled at rate_hz from its first
time. faults: 'type:transducer:start_s:size[:end_s]' (several joined by ',',
or a list of such strings): stuck, jump, drift, snapped, obstructed, dropout.
errors: 'paper' (IC 9254's budget) or 'none'; transducer ('none', 'typical',
'stated', 'appendix', 'appendix_general'), linearity_pct_fs,
transducer_noise_pct_fs, adc (bool), quantize (bool), adc_noise_lsb,
adc_accuracy_pct_fsr and sampling ('none', 'hold', 'latency') override parts
of it (NaN / '' / None: the base model's).

Returns a dict: t, x, y, heading_deg (the truth), fault (str array: ids of
the transducers with an active fault, ';'-joined), readings and volts (n x m;
NaN = missing), reading_age_s.
)doc");
  m.def("calibrate_bench", &CalibrateBench, py::arg("bench"), py::kw_only(),
        py::arg("step_travel") = py::none(), py::arg("volts_column") = "output_v",
        py::arg("use_ideal_for") = py::none(), py::arg("merge_into") = py::none(),
        py::arg("map") = py::none(),
        R"doc(
Bench calibration (IC 9254 appendix B), as wirepose_calibrate --bench.

bench: the bench CSV path. step_travel: {step: travel} or '3:375' (appendix
A's misprinted step); volts_column: 'output_v' or 'ideal_v'; use_ideal_for:
transducer ids whose volts come from ideal_v; merge_into: a Layout whose
transducers get the fitted lines (map: {bench_id: transducer_id} or
'1:T1,2:T2'; default by order).

Returns a dict: units, transducers (one dict per line: id, num_points,
offset_v, slope_v_per_unit, sigma, max_error, rms_about_pooled), pooled,
warnings, implied_step_travel, json (the app's --out file), table (what it
prints), and with merge_into: layout (the merged copy) and merge_report.
)doc");
  m.def("calibrate_geometry", &CalibrateGeometric, py::arg("layout"), py::arg("readings"),
        py::kw_only(), py::arg("t") = py::none(), py::arg("truth") = py::none(),
        py::arg("solve") = "zero_length", py::arg("max_rows") = 0, py::arg("huber_sigmas") = 3.0,
        py::arg("outlier_sigmas") = 5.0, py::arg("max_time_offset_s") = 1.0,
        py::arg("initial_pose") = py::none(), py::arg("max_std_dev_sigmas") = 3.0,
        R"doc(
Geometric calibration, as wirepose_calibrate --layout --readings.

readings: a readings CSV path, or an n x m array with t=(n,) times. truth: a
truth CSV path or a dict of arrays t, x, y, heading_deg (None:
self-calibration, the poses are estimated too). solve: comma list of anchors,
anchors_z, attachments, attachments_z, zero_length, scale, time_offset.
initial_pose: (x, y, heading_deg) start of the first row's pose
(self-calibration). max_std_dev_sigmas: as --max_std_dev_sigmas, a std dev
above this many times the layout's median sigma (as a length) or above the
parameter's prior is refused.

Returns a dict: layout (calibrated), parameters (dicts name, initial, value,
std_dev), gauge, rows_in_log, rows_used, readings_used, outliers,
rms_normalized_residual, variance_factor, pose_times and poses (n x 3: x, y,
heading_deg; self-calibration), report (the app's table), json (its
--report_json). When the data cannot identify the request: RuntimeError
naming the parameters and the poses that would add the information.
)doc");
  m.def("apply_transducer_priors", &ApplyPriors, py::arg("elsewhere"), py::arg("layout"),
        py::kw_only(), py::arg("terms") = "zero_length,scale",
        R"doc(
Transducer priors from a layout calibrated elsewhere, as wirepose_calibrate
--transducer_priors (docs/CALIBRATION.md, "Transducer priors").

elsewhere: the calibrated Layout (its calibration_covariance gives the std
devs); layout: the Layout to start a calibration from (not changed); terms:
'zero_length,scale', 'zero_length' or 'scale'.

Returns a dict: layout (a copy with each transducer's zero_length / scale and
their std devs, times inflation, as zero_length_sigma / scale_sigma),
zero_length_priors, scale_priors, values_only, inflation (sqrt of the largest
eigenvalue of the terms' correlation matrix) and summary (the app's line).
ValueError on other units, a missing or rewired transducer, a bad variance.
)doc");
  m.def("design_layout", &DesignLayout, py::arg("problem"), py::kw_only(), py::arg("seed") = 1,
        py::arg("max_evals") = 20000, py::arg("global_algorithm") = "crs2",
        py::arg("search_poses") = 40, py::arg("dense_poses") = 1000, py::arg("verify") = true,
        py::arg("mc_draws") = 200, py::arg("estimator_draws") = 20, py::arg("report") = false,
        py::arg("base_dir") = py::none(),
        R"doc(
Layout design, as wirepose_layout: the anchor and attachment positions with
the smallest worst-case pose error along the problem's maneuvers.

problem: a layout problem JSON path (docs/LAYOUT.md) or a dict of the same
shape (relative pose file paths resolved against base_dir, default the
current directory). seed, max_evals, global_algorithm ('crs2', 'direct',
'isres', 'none'), search_poses, dense_poses: the search; verify, mc_draws,
estimator_draws: the Monte Carlo check; report=True also returns the SVG.

Returns a dict: layout, initial_layout, units, worst_position and
worst_heading_deg (the dense grid's 2-sigma bounds: the app's last line, in
layout units), dense / searched / initial_dense evaluations, feasible,
dense_agrees, evaluations, global_evaluations, refinement_rounds, seconds,
global_result, local_result, x, verify (None without), svg (None without).
)doc");
}

}  // namespace python
}  // namespace wirepose
