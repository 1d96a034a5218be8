// wirepose_simulate: synthetic runs of the reference scenario (SCENARIO.md).
//
//   wirepose_simulate --layout=L.json --maneuver=advance|crosscut|POSES.csv
//       --rate_hz=5 --seed=N --readings=R.csv --truth=T.csv [--volts]
//       [--errors=paper|none] [--transducer=...] [--adc=on|off] [--sampling=...]
//       [--fault=stuck:T2:10:0,jump:T1:30:0.5]
//
// Writes the readings CSV (layout units, or A/D volts with --volts) and the
// truth CSV `t,x,y,heading_deg,fault` of FORMATS.md, each atomically. With no
// error flags the IC 9254 error model is used (simulator/sensor_model.h;
// docs/ERROR_ANALYSIS.md), with its 5 Hz sample-and-hold: the readings file
// says so in its columns reading_delay_s and reading_time_jitter_s, which
// wirepose_estimate applies (docs/SIMULATOR.md). A poses CSV (t, x, y,
// heading_deg) as the maneuver is interpolated linearly and resampled at
// --rate_hz from its first time; one that moves faster than the machine can
// (SCENARIO.md: 0.54 ft/s, 3.23 deg/s) is refused unless --allow_beyond_limits.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstring>
#include <iostream>
#include <string>

#include "apps/internal/app_init.h"
#include "common/file_util.h"
#include "common/text_format.h"
#include "estimator/layout.h"
#include "simulator/fault_model.h"
#include "simulator/maneuver.h"
#include "simulator/sensor_model.h"
#include "simulator/simulator.h"

DEFINE_string(layout, "", "layout JSON file (FORMATS.md)");
DEFINE_string(maneuver, "advance",
              "advance, crosscut (SCENARIO.md) or a poses CSV with columns t,x,y,heading_deg");
DEFINE_double(rate_hz, 5.0, "sample rate (Hz); also the pose update rate of --sampling");
DEFINE_uint64(seed, 1, "random seed: the same seed gives the same files");
DEFINE_string(readings, "", "readings CSV to write (t,<transducer ids>)");
DEFINE_string(truth, "", "truth CSV to write (t,x,y,heading_deg,fault)");
DEFINE_bool(volts, false, "write A/D volts instead of layout units in --readings");
DEFINE_string(errors, "paper",
              "base error model: paper (IC 9254: typical transducer, iRCB 44/20A A/D, "
              "5 Hz hold) or none (exact cable model); the flags below override parts");
DEFINE_string(transducer, "",
              "transducer error: none, typical (+-0.05 pct FS), stated (+-0.1 pct FS), "
              "appendix (appendix A curves, B lines), appendix_general (B general line)");
DEFINE_double(linearity_pct_fs, -1,
              "non-linearity bound of typical/stated, pct of full scale (-1: from --transducer)");
DEFINE_double(transducer_noise_pct_fs, -1,
              "white transducer noise 1-sigma, pct of full scale (-1: the base model's, 0)");
DEFINE_string(adc, "", "A/D converter model: on or off (empty: the base model's)");
DEFINE_string(quantize, "", "A/D 12-bit quantisation: on or off (empty: on with the A/D)");
DEFINE_double(adc_noise_lsb, -1, "A/D noise, LSB RMS (-1: appendix C's 0.2)");
DEFINE_double(adc_accuracy_pct_fsr, -1,
              "A/D static accuracy bound, pct FSR (-1: appendix C's 0.035)");
DEFINE_string(sampling, "",
              "sample-rate error: none, hold (age uniform in [0, 1/rate)) or latency "
              "(age 1/rate); empty: the base model's (paper: hold)");
DEFINE_bool(allow_beyond_limits, false,
            "simulate a --maneuver poses file that moves faster than the machine's limits "
            "(SCENARIO.md: 0.54 ft/s, 3.23 deg/s); without it such a file is refused");
DEFINE_string(fault, "",
              "faults, comma-separated type:transducer:start_s:size[:end_s]; types stuck, "
              "jump, drift (size per s), snapped (reads size), obstructed (size > 0 "
              "long), dropout");

namespace {

const char kUsage[] =
    "synthetic draw-wire runs with the IC 9254 error model and injected faults.\n"
    "  wirepose_simulate --layout=L.json --maneuver=advance|crosscut|POSES.csv --rate_hz=5\n"
    "      --seed=N --readings=R.csv --truth=T.csv [--volts] [--fault=stuck:T2:10:0]";

int Fail(const std::string& message) {
  std::cerr << "wirepose_simulate: " << message << "\n";
  return 1;
}

bool ParseOnOff(const std::string& text, bool* value) {
  if (text == "on" || text == "true" || text == "1") {
    *value = true;
    return true;
  }
  if (text == "off" || text == "false" || text == "0") {
    *value = false;
    return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wirepose_simulate", kUsage, &argc, &argv, &exit_code))
    return exit_code;
  if (FLAGS_layout.empty()) return Fail("--layout is required (see --help)");
  if (FLAGS_readings.empty()) return Fail("--readings is required");
  if (FLAGS_truth.empty()) return Fail("--truth is required");
  if (FLAGS_readings == FLAGS_truth) return Fail("--readings and --truth name the same file");
  if (!(FLAGS_rate_hz > 0) || !(FLAGS_rate_hz <= 1e6)) {
    return Fail("--rate_hz must be a number in (0, 1e6]");
  }

  // The error model: a base, then overrides.
  wirepose::SimulationOptions options;
  options.seed = FLAGS_seed;
  options.rate_hz = FLAGS_rate_hz;
  if (FLAGS_errors == "paper") {
    options.errors = wirepose::SensorErrorModel::Paper();
  } else if (FLAGS_errors == "none") {
    options.errors = wirepose::SensorErrorModel::None();
  } else {
    return Fail("--errors=" + FLAGS_errors + ": expected paper or none");
  }
  wirepose::SensorErrorModel& errors = options.errors;
  if (!FLAGS_transducer.empty() &&
      !wirepose::ParseTransducerErrorKind(FLAGS_transducer, &errors.transducer.kind)) {
    return Fail("--transducer=" + FLAGS_transducer +
                ": expected none, typical, stated, appendix or appendix_general");
  }
  if (FLAGS_linearity_pct_fs != -1) {
    if (!(FLAGS_linearity_pct_fs > 0 && FLAGS_linearity_pct_fs < 100)) {
      return Fail("--linearity_pct_fs must be in (0, 100)");
    }
    errors.transducer.linearity_fraction_fs = FLAGS_linearity_pct_fs / 100.0;
  }
  if (FLAGS_transducer_noise_pct_fs != -1) {
    if (!(FLAGS_transducer_noise_pct_fs >= 0 && FLAGS_transducer_noise_pct_fs < 100)) {
      return Fail("--transducer_noise_pct_fs must be in [0, 100)");
    }
    errors.transducer.noise_fraction_fs = FLAGS_transducer_noise_pct_fs / 100.0;
  }
  if (!FLAGS_adc.empty() && !ParseOnOff(FLAGS_adc, &errors.adc.enabled)) {
    return Fail("--adc=" + FLAGS_adc + ": expected on or off");
  }
  if (!FLAGS_quantize.empty() && !ParseOnOff(FLAGS_quantize, &errors.adc.quantize)) {
    return Fail("--quantize=" + FLAGS_quantize + ": expected on or off");
  }
  if (FLAGS_adc_noise_lsb != -1) {
    if (!(FLAGS_adc_noise_lsb >= 0 && FLAGS_adc_noise_lsb < 4096)) {
      return Fail("--adc_noise_lsb must be in [0, 4096)");
    }
    errors.adc.noise_lsb_rms = FLAGS_adc_noise_lsb;
  }
  if (FLAGS_adc_accuracy_pct_fsr != -1) {
    if (!(FLAGS_adc_accuracy_pct_fsr >= 0 && FLAGS_adc_accuracy_pct_fsr < 100)) {
      return Fail("--adc_accuracy_pct_fsr must be in [0, 100)");
    }
    errors.adc.accuracy_fraction_fsr = FLAGS_adc_accuracy_pct_fsr / 100.0;
  }
  if (!FLAGS_sampling.empty() && !wirepose::ParseSamplingError(FLAGS_sampling, &errors.sampling)) {
    return Fail("--sampling=" + FLAGS_sampling + ": expected none, hold or latency");
  }
  if (!errors.adc.enabled &&
      (!FLAGS_quantize.empty() || FLAGS_adc_noise_lsb != -1 || FLAGS_adc_accuracy_pct_fsr != -1)) {
    return Fail("A/D flags given with the A/D off (--adc=off or --errors=none; add --adc=on)");
  }

  wirepose::Layout layout;
  wirepose::Status s = wirepose::LoadLayout(FLAGS_layout, &layout);
  if (!s.ok()) return Fail(s.message());
  if (!(s = wirepose::ParseFaultList(FLAGS_fault, layout, &options.faults)).ok()) {
    return Fail("--fault: " + s.message());
  }

  wirepose::Trajectory trajectory;
  wirepose::Maneuver maneuver;
  if (wirepose::Maneuver::Reference(FLAGS_maneuver, &maneuver)) {
    trajectory = wirepose::Trajectory::FromManeuver(maneuver);
  } else if (!(s = wirepose::Trajectory::FromPosesCsv(FLAGS_maneuver, &trajectory)).ok()) {
    return Fail("--maneuver=" + FLAGS_maneuver +
                ": not advance or crosscut, and not a readable poses CSV: " + s.message());
  }

  // The estimator's rate check and tracker assume the machine's limits: a
  // faster maneuver is a mistake unless the user says it is meant.
  s = wirepose::CheckMachineLimits(trajectory, layout.units);
  if (!s.ok()) {
    if (!FLAGS_allow_beyond_limits) {
      return Fail("--maneuver=" + FLAGS_maneuver + ": " + s.message() +
                  " (SCENARIO.md); --allow_beyond_limits simulates it anyway");
    }
    std::cerr << "wirepose_simulate: warning: --maneuver=" << FLAGS_maneuver << ": " << s.message()
              << "; simulated as asked (--allow_beyond_limits)\n";
  }

  wirepose::SimulationResult run;
  // A run of more than ten million samples is a mistake (a 1e12 s maneuver, a
  // MHz rate), not a simulation: refuse it instead of filling memory for hours.
  const double num_samples = (trajectory.end_time() - trajectory.start_time()) * FLAGS_rate_hz;
  if (!(num_samples <= 1e7)) {
    return Fail("the run would have " + std::to_string(num_samples) +
                " samples (maneuver duration x --rate_hz); at most 1e7 are simulated");
  }
  s = wirepose::Simulate(layout, trajectory, trajectory.SampleTimes(FLAGS_rate_hz), options, &run);
  if (!s.ok()) return Fail(s.message());

  // Both files or neither: write both temporaries, then commit.
  wirepose::AtomicOutputFile readings, truth;
  if (!(s = readings.Open(FLAGS_readings)).ok()) return Fail(s.message());
  if (!(s = truth.Open(FLAGS_truth)).ok()) return Fail(s.message());
  if (!(s = readings.Write(wirepose::SimulatedReadingsCsv(layout, run, FLAGS_volts))).ok()) {
    return Fail(s.message());
  }
  if (!(s = truth.Write(wirepose::SimulatedTruthCsv(run))).ok()) return Fail(s.message());
  if (!(s = readings.Commit()).ok()) return Fail(s.message());
  if (!(s = truth.Commit()).ok()) return Fail(s.message());
  std::cerr << "wirepose_simulate: " << FLAGS_maneuver << ": " << run.samples.size()
            << " samples at " << FLAGS_rate_hz << " Hz, errors transducer="
            << wirepose::TransducerErrorKindName(errors.transducer.kind)
            << " adc=" << (errors.adc.enabled ? "on" : "off")
            << " sampling=" << wirepose::SamplingErrorName(errors.sampling) << ", faults "
            << options.faults.size() << "\n";
  if (run.reading_delay_s > 0 || run.reading_time_jitter_s > 0) {
    std::cerr << "wirepose_simulate: the readings are "
              << wirepose::SamplingErrorName(errors.sampling) << " samples (taken up to "
              << wirepose::Significant(1.0 / FLAGS_rate_hz, 3)
              << " s before their row time): the file says reading_delay_s="
              << wirepose::Significant(run.reading_delay_s, 6)
              << " reading_time_jitter_s=" << wirepose::Significant(run.reading_time_jitter_s, 6)
              << " in two columns, which wirepose_estimate applies\n";
  }
  return 0;
}
