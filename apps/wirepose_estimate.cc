// wirepose_estimate: the online estimator over a readings CSV (FORMATS.md).
//
//   wirepose_estimate --layout=L.json --readings=R.csv --poses=P.csv [--volts]
//
// `-` for --readings is standard input, for --poses standard output; one
// poses row per readings row, flushed per row. On bad input: one error line on
// stderr naming the line, exit 1, and no output file (the rows go to a
// temporary file renamed over --poses only at the end). A summary line (rows,
// counts by status) goes to stderr at the end.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>

#include "apps/internal/app_init.h"
#include "common/file_util.h"
#include "estimator/layout.h"
#include "io/estimate_run.h"

DEFINE_string(layout, "", "layout JSON file (FORMATS.md)");
DEFINE_string(readings, "-", "readings CSV file, or - for standard input");
DEFINE_string(poses, "-", "poses CSV file to write, or - for standard output");
DEFINE_bool(volts, false,
            "readings are volts: convert each through its transducer's calibration "
            "(reading = (volts - offset_v) / slope_v_per_unit)");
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
              "machine speed limit for the rate check (m/s; 0.54 ft/s = 0.164592 m/s)");
DEFINE_double(max_yaw_rate_deg_per_s, 3.23, "machine turn-rate limit for the rate check (deg/s)");
DEFINE_double(accel_sigma_m_per_s2, 0.02,
              "tracker process noise: 1-sigma linear acceleration (m/s^2)");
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
              "(default: no limit)");
DEFINE_double(heading_alert_limit_deg, std::numeric_limits<double>::infinity(),
              "a pose whose heading protection level exceeds this (deg) is an alarm");
DEFINE_bool(report_fused, false,
            "report the tracker's fused pose and covariance instead of the snapshot fit's "
            "(honest for white reading errors only)");

namespace {

const char kUsage[] =
    "online pose estimator: one poses row per readings row.\n"
    "  wirepose_estimate --layout=L.json --readings=R.csv --poses=P.csv [--volts]\n"
    "  --readings=- reads standard input, --poses=- writes standard output.";

int Fail(const std::string& message) {
  std::cerr << "wirepose_estimate: " << message << "\n";
  return 1;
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
  est.max_speed_m_per_s = FLAGS_max_speed_m_per_s;
  est.max_yaw_rate_deg_per_s = FLAGS_max_yaw_rate_deg_per_s;
  est.accel_sigma_m_per_s2 = FLAGS_accel_sigma_m_per_s2;
  est.bias_ewma_lambda = FLAGS_bias_ewma_lambda;
  est.angular_accel_sigma_deg_per_s2 = FLAGS_angular_accel_sigma_deg_per_s2;
  est.white_error_fraction = FLAGS_white_error_fraction;
  est.alarm_release_max_undetected_sigmas = FLAGS_alarm_release_max_undetected_sigmas;
  est.reading_delay_s = FLAGS_reading_delay_s;
  est.reading_time_jitter_s = FLAGS_reading_time_jitter_s;
  est.report_fused = FLAGS_report_fused;
  est.horizontal_alert_limit_m = FLAGS_horizontal_alert_limit_m;
  est.heading_alert_limit_deg = FLAGS_heading_alert_limit_deg;

  wirepose::Layout layout;
  wirepose::Status s = wirepose::LoadLayout(FLAGS_layout, &layout);
  if (!s.ok()) return Fail(s.message());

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
  std::cerr << "wirepose_estimate: " << source << ": " << summary.ToString() << "\n";
  return 0;
}
