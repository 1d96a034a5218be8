// wirepose_estimate: the online estimator over a readings CSV (FORMATS.md).
//
//   wirepose_estimate --layout=L.json --readings=R.csv --poses=P.csv [--volts] [--strict]
//
// `-` for --readings is standard input, for --poses standard output; one
// poses row per readings row, flushed per row. A malformed data row (a wrong
// field count, "12.3.4", a time that goes backwards or is not finite) becomes
// an `invalid` row with the reason in its message and the run goes on; with
// --strict it stops the run instead: one error line on stderr naming the line,
// exit 1, and no output file (the rows go to a temporary file renamed over
// --poses only at the end). Header and layout errors always stop. At the end
// a summary goes to stderr: when the alarms and invalid rows happened, each
// transducer that was out of the fit, when and why (io/run_summary.h), and
// last the line "SOURCE: N rows: A ok, B excluded, C alarm, D invalid".
//
// Lengths and speeds on the command line are in the layout's units
// (--max_speed, --horizontal_alert_limit, --accel_sigma) or, as before, in
// metres (the *_m_per_s, *_m, *_m_per_s2 flags); giving both of a pair is an
// error. A readings file that carries its sampling model (the columns
// reading_delay_s, reading_time_jitter_s: wirepose_simulate writes them) has it
// applied unless --reading_delay_s or --reading_time_jitter_s is given.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>

#include "apps/internal/app_init.h"
#include "common/file_util.h"
#include "common/text_format.h"
#include "estimator/layout.h"
#include "io/estimate_run.h"
#include "io/estimator_options.h"

DEFINE_string(layout, "", "layout JSON file (FORMATS.md)");
DEFINE_string(readings, "-", "readings CSV file, or - for standard input");
DEFINE_string(poses, "-", "poses CSV file to write, or - for standard output");
DEFINE_bool(volts, false,
            "readings are volts: convert each through its transducer's calibration "
            "(reading = (volts - offset_v) / slope_v_per_unit)");
DEFINE_bool(strict, false,
            "stop at the first malformed data row (exit 1, no poses file) instead of writing "
            "it as an invalid row and going on");
DEFINE_string(loss, "huber", "robust loss of the cable fit: none, huber or cauchy");
DEFINE_double(loss_scale, 3.0, "robust loss scale, in sigmas of each transducer");
DEFINE_double(false_alarm_probability, 1e-4,
              "false-alarm probability per sample of the consistency tests");
DEFINE_double(integrity_risk, 1e-7, "integrity risk per sample for the protection level hpl");
DEFINE_double(range_tolerance_sigmas, 5.0,
              "a reading more than this many sigmas outside [0, range] is out of range");
DEFINE_bool(check_rate, true,
            "reject readings whose rate of change the machine's speed limits cannot explain");
DEFINE_int32(recovery_samples, 10,
             "consistent samples before an excluded transducer is taken back");
DEFINE_double(max_gap_s, 1.0, "a gap between samples longer than this restarts the tracker");
// The machine's dynamics; defaults are the Joy 16CM's (SCENARIO.md). Another
// vehicle (e.g. the UWB dataset's trolley, docs/REAL_DATA.md) sets its own.
DEFINE_double(max_speed_m_per_s, 0.164592,
              "machine speed limit for the rate check (m/s; 0.54 ft/s = 0.164592 m/s); or "
              "--max_speed in layout units");
DEFINE_double(max_speed, 0,
              "machine speed limit for the rate check in layout units per second (0.54 for the "
              "Joy 16CM in a layout in ft); default: --max_speed_m_per_s");
DEFINE_double(max_yaw_rate_deg_per_s, 3.23, "machine turn-rate limit for the rate check (deg/s)");
DEFINE_double(accel_sigma_m_per_s2, 0.02,
              "tracker process noise: 1-sigma linear acceleration (m/s^2); or --accel_sigma");
DEFINE_double(accel_sigma, 0,
              "tracker process noise: 1-sigma linear acceleration in layout units per s^2; "
              "default: --accel_sigma_m_per_s2");
DEFINE_double(bias_ewma_lambda, 0.1,
              "persistent-bias test: EWMA weight per sample of each cable's standardised "
              "residual (0 disables it; it assumes white reading errors)");
DEFINE_double(angular_accel_sigma_deg_per_s2, 0.3,
              "tracker process noise: 1-sigma angular acceleration (deg/s^2)");
DEFINE_double(white_error_fraction, 0.0,
              "fraction of each transducer's sigma^2 that is white noise (the rest static: "
              "non-linearity, A/D offset and gain); scales the persistent-bias test's threshold "
              "(0: IC 9254's static error budget; 1: white noise)");
DEFINE_double(alarm_release_max_undetected_sigmas, 12.0,
              "an unresolved alarm is held until recovery_samples consistent samples in a "
              "geometry where an undetected single-cable fault moves the pose at most this many "
              "sigmas (inf: release on consistency alone)");
DEFINE_double(reading_delay_s, 0.0,
              "the readings of a row stamped t were taken at t - reading_delay_s: the pose is "
              "carried forward to t (a 5 Hz hold: 0.1)");
DEFINE_double(reading_time_jitter_s, 0.0,
              "1-sigma jitter of the readings' sampling time (a 5 Hz hold: 0.0577)");
DEFINE_double(horizontal_alert_limit_m, std::numeric_limits<double>::infinity(),
              "a pose whose horizontal protection level hpl exceeds this (m) is an alarm "
              "(default: no limit); or --horizontal_alert_limit");
DEFINE_double(horizontal_alert_limit, std::numeric_limits<double>::infinity(),
              "a pose whose horizontal protection level hpl exceeds this (layout units, as hpl "
              "in the poses file) is an alarm; default: --horizontal_alert_limit_m");
DEFINE_double(heading_alert_limit_deg, std::numeric_limits<double>::infinity(),
              "a pose whose heading protection level exceeds this (deg) is an alarm");
DEFINE_bool(full_pose_from_cables, false,
            "fit the full pose (x, y, z, roll, pitch, heading) to the cables alone: six or more "
            "cables whose geometry determines it (docs/ESTIMATOR.md); adds the full-pose columns");
DEFINE_double(full_pose_max_angle_sigma_deg, 2.5,
              "with --full_pose_from_cables: refuse (invalid) a pose whose roll, pitch or heading "
              "1-sigma exceeds this (deg)");
DEFINE_double(surveyed_start_height, 0,
              "the machine frame origin's surveyed height above the anchors' foot at the first "
              "located row (layout units), for the floor model (an inclinometer); with "
              "--surveyed_start_height_sigma");
DEFINE_double(surveyed_start_height_m, 0, "--surveyed_start_height in metres");
DEFINE_double(surveyed_start_height_sigma, std::numeric_limits<double>::infinity(),
              "1-sigma of --surveyed_start_height (layout units); inf: not surveyed");
DEFINE_double(surveyed_start_height_sigma_m, std::numeric_limits<double>::infinity(),
              "--surveyed_start_height_sigma in metres");
DEFINE_string(surveyed_start_position, "",
              "\"x,y\" (layout units): where the machine frame origin stood when its start height "
              "was surveyed; with --surveyed_start_radius the survey is used only if the first "
              "located pose is that close (else the report says it was not used)");
DEFINE_double(surveyed_start_radius, std::numeric_limits<double>::infinity(),
              "see --surveyed_start_position (layout units; inf: not checked)");
DEFINE_bool(report_fused, false,
            "report the tracker's fused pose and covariance instead of the snapshot fit's "
            "(honest for white reading errors only)");

namespace {

const char kUsage[] =
    "online pose estimator: one poses row per readings row.\n"
    "  wirepose_estimate --layout=L.json --readings=R.csv --poses=P.csv [--volts] [--strict]\n"
    "  --readings=- reads standard input, --poses=- writes standard output.";

int Fail(const std::string& message) {
  std::cerr << "wirepose_estimate: " << message << "\n";
  return 1;
}

bool Given(const char* flag) { return !gflags::GetCommandLineFlagInfoOrDie(flag).is_default; }

// A length (or speed, acceleration) flag pair: the value in metres from
// whichever was given; both given is an error.
bool MetricValue(const char* layout_flag, double layout_value, const char* metric_flag,
                 double metric_value, double meters_per_unit, double* out, std::string* error) {
  if (Given(layout_flag) && Given(metric_flag)) {
    *error = std::string("--") + layout_flag + " and --" + metric_flag +
             " give the same value twice (one is in layout units, the other in metres): give one";
    return false;
  }
  *out = Given(layout_flag) ? layout_value * meters_per_unit : metric_value;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wirepose_estimate", kUsage, &argc, &argv, &exit_code))
    return exit_code;
  if (FLAGS_layout.empty()) return Fail("--layout is required (see --help)");
  if (FLAGS_readings.empty()) return Fail("--readings is empty (use - for standard input)");
  if (FLAGS_poses.empty()) return Fail("--poses is empty (use - for standard output)");

  wirepose::EstimateRunOptions options;
  options.volts = FLAGS_volts;
  wirepose::PoseEstimatorOptions& est = options.estimator;
  if (!wirepose::ParseRobustLoss(FLAGS_loss, &est.loss)) {
    return Fail("--loss=" + FLAGS_loss + ": expected none, huber or cauchy");
  }
  est.loss_scale_sigmas = FLAGS_loss_scale;
  est.false_alarm_probability = FLAGS_false_alarm_probability;
  est.integrity_risk = FLAGS_integrity_risk;
  est.range_tolerance_sigmas = FLAGS_range_tolerance_sigmas;
  est.check_rate = FLAGS_check_rate;
  est.recovery_samples = FLAGS_recovery_samples;
  est.max_gap_s = FLAGS_max_gap_s;
  est.max_yaw_rate_deg_per_s = FLAGS_max_yaw_rate_deg_per_s;
  est.bias_ewma_lambda = FLAGS_bias_ewma_lambda;
  est.angular_accel_sigma_deg_per_s2 = FLAGS_angular_accel_sigma_deg_per_s2;
  est.white_error_fraction = FLAGS_white_error_fraction;
  est.alarm_release_max_undetected_sigmas = FLAGS_alarm_release_max_undetected_sigmas;
  est.reading_delay_s = FLAGS_reading_delay_s;
  est.reading_time_jitter_s = FLAGS_reading_time_jitter_s;
  est.report_fused = FLAGS_report_fused;
  est.full_pose_from_cables = FLAGS_full_pose_from_cables;
  est.full_pose_max_angle_sigma_deg = FLAGS_full_pose_max_angle_sigma_deg;
  est.heading_alert_limit_deg = FLAGS_heading_alert_limit_deg;
  options.strict = FLAGS_strict;
  // Explicit sampling flags win over the readings' own sampling columns.
  options.sampling_from_readings = !Given("reading_delay_s") && !Given("reading_time_jitter_s");

  wirepose::Layout layout;
  wirepose::Status s = wirepose::LoadLayout(FLAGS_layout, &layout);
  if (!s.ok()) return Fail(s.message());
  const double m_per_unit = wirepose::MetersPerUnit(layout.units);
  std::string error;
  if (!MetricValue("max_speed", FLAGS_max_speed, "max_speed_m_per_s", FLAGS_max_speed_m_per_s,
                   m_per_unit, &est.max_speed_m_per_s, &error) ||
      !MetricValue("accel_sigma", FLAGS_accel_sigma, "accel_sigma_m_per_s2",
                   FLAGS_accel_sigma_m_per_s2, m_per_unit, &est.accel_sigma_m_per_s2, &error) ||
      !MetricValue("horizontal_alert_limit", FLAGS_horizontal_alert_limit,
                   "horizontal_alert_limit_m", FLAGS_horizontal_alert_limit_m, m_per_unit,
                   &est.horizontal_alert_limit_m, &error) ||
      !MetricValue("surveyed_start_height", FLAGS_surveyed_start_height, "surveyed_start_height_m",
                   FLAGS_surveyed_start_height_m, m_per_unit, &est.surveyed_start_height_m,
                   &error) ||
      !MetricValue("surveyed_start_height_sigma", FLAGS_surveyed_start_height_sigma,
                   "surveyed_start_height_sigma_m", FLAGS_surveyed_start_height_sigma_m, m_per_unit,
                   &est.surveyed_start_height_sigma_m, &error)) {
    return Fail(error);
  }
  if (!FLAGS_surveyed_start_position.empty()) {
    // The option table's "x,y" parse, then layout units to metres (the
    // estimator's checks refuse what is not finite).
    const wirepose::Status p = wirepose::SetEstimatorOption(
        "surveyed_start_position_m", wirepose::OptionValue::Text(FLAGS_surveyed_start_position),
        &est);
    if (!p.ok()) return Fail("--surveyed_start_position (layout units): " + p.message());
    est.surveyed_start_position_m *= m_per_unit;
  }
  est.surveyed_start_radius_m = FLAGS_surveyed_start_radius * m_per_unit;
  // Notes while the rows stream (malformed rows, sampling, column typos): the
  // first 20, then a count in the summary.
  int notes = 0;
  options.note = [&notes](const std::string& text) {
    if (++notes <= 20) {
      std::cerr << "wirepose_estimate: " << text << "\n";
    } else if (notes == 21) {
      std::cerr << "wirepose_estimate: further notes not shown (the summary counts them)\n";
    }
  };

  std::ios::sync_with_stdio(false);
  std::ifstream file;
  std::istream* in = &std::cin;
  std::string source = "<stdin>";
  if (FLAGS_readings != "-") {
    file.open(FLAGS_readings, std::ios::binary);
    if (!file) return Fail(FLAGS_readings + ": cannot open");
    in = &file;
    source = FLAGS_readings;
  }

  wirepose::AtomicOutputFile out;
  if (!(s = out.Open(FLAGS_poses)).ok()) return Fail(s.message());
  wirepose::AtomicFileSink sink(&out);
  wirepose::EstimateRunSummary summary;
  s = wirepose::RunEstimation(layout, *in, source, &sink, options, &summary);
  if (!s.ok()) {
    out.Abandon();  // no half-written poses file
    const std::string done = std::to_string(summary.rows) + " rows done";
    return Fail(s.message() + " (" + done +
                (FLAGS_poses == "-" ? " on standard output)" : "; no poses file written)"));
  }
  if (!(s = out.Commit()).ok()) return Fail(s.message());
  // The details first, the counts last (the line scripts have read with
  // `tail -n 1` since before the details existed).
  const std::vector<std::string> lines = summary.Lines();
  for (size_t i = 1; i < lines.size(); ++i)
    std::cerr << "wirepose_estimate:   " << lines[i] << "\n";
  std::cerr << "wirepose_estimate: " << source << ": " << lines[0] << "\n";
  return 0;
}
