// wirepose_simulate: synthetic runs of the reference scenario (SCENARIO.md).
//
//   wirepose_simulate --layout=L.json --maneuver=advance|crosscut|POSES.csv
//       --rate_hz=5 --seed=N --readings=R.csv --truth=T.csv [--volts]
//       [--errors=paper|none] [--transducer=...] [--adc=on|off] [--sampling=...]
//       [--fault=stuck:T2:10:0,jump:T1:30:0.5]
//       [--seam=flat|gradient|rolls|gradient+rolls --seam_slope_deg=5 ...]
//       [--inclinometer --inclinometer_sigma_deg=0.1 ...]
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
// The reference maneuvers (SCENARIO.md, feet) are converted to the layout's
// units. On a seam (simulator/seam.h) the floor gives z, roll and pitch and the
// truth gains z,roll_deg,pitch_deg; --inclinometer adds roll_deg,pitch_deg
// readings (simulator/inclinometer.h). docs/SIMULATOR.md has the details.
//
// The A/D stand-in (docs/FIELD.md): with --serve_modbus=HOST:PORT the run is
// served in real time as a Modbus TCP A/D module (raw counts and status
// registers, field/ad_standin.h) until SIGTERM, with --serve_fault faults;
// --readings / --truth are then optional (written first when given).
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>

#include "apps/internal/app_init.h"
#include "common/csv_table.h"
#include "common/file_util.h"
#include "common/text_format.h"
#include "estimator/layout.h"
#include "field/ad_standin.h"
#include "field/daemon_config.h"
#include "simulator/fault_model.h"
#include "simulator/inclinometer.h"
#include "simulator/maneuver.h"
#include "simulator/seam.h"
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

DEFINE_string(seam, "flat",
              "the floor (simulator/seam.h): flat, gradient (constant slope), rolls "
              "(undulations, IC 9254: up to 5 deg over rolls 20-50 ft wide) or gradient+rolls");
DEFINE_double(seam_slope_deg, 5.0, "gradient: the floor's slope, degrees (0 to 45)");
DEFINE_double(seam_direction_deg, 0.0,
              "gradient: the direction the floor falls towards, degrees counter-clockwise from "
              "local +x (0: downhill towards the face)");
DEFINE_double(seam_roll_slope_deg, 5.0,
              "rolls: the largest slope of the rolls, degrees (0 to 45; IC 9254: up to 5)");
DEFINE_string(seam_wavelength, "",
              "rolls: wavelength(s) in LAYOUT UNITS, comma-separated, one to four sinusoids "
              "(IC 9254: 20-50 ft; e.g. 30 in a ft layout, 360 in an inch one); required with "
              "rolls");
DEFINE_string(seam_roll_direction, "x",
              "rolls: the direction along which the floor undulates: x (along the entry, crests "
              "across it), y, or degrees counter-clockwise from local +x");
DEFINE_bool(inclinometer, false,
            "fit an inclinometer: the readings gain roll_deg,pitch_deg after the transducer ids "
            "(simulator/inclinometer.h)");
DEFINE_double(inclinometer_sigma_deg, 0.1,
              "inclinometer: 1-sigma noise of a reading, degrees (SCENARIO.md: 0.1)");
DEFINE_double(inclinometer_bias_deg, 0.0, "inclinometer: constant bias on both axes, degrees");
DEFINE_double(inclinometer_lag_s, 0.0,
              "inclinometer: first-order lag time constant, seconds (0: none)");
DEFINE_double(inclinometer_roll_offset_deg, 0.0, "inclinometer: roll mounting offset, degrees");
DEFINE_double(inclinometer_pitch_offset_deg, 0.0, "inclinometer: pitch mounting offset, degrees");
DEFINE_string(serve_modbus, "",
              "HOST:PORT: serve the run as a Modbus TCP A/D module (the A/D stand-in) instead "
              "of only writing files");
DEFINE_string(serve_config, "",
              "a wireposed config whose input.channels give the register map served (default: "
              "channel i at input register i, uint16 0-10 V, status register 100 + i)");
DEFINE_double(serve_epoch, 0,
              "Unix time of the run's first sample (0: now); a restarted stand-in given the same "
              "epoch goes on where the machine would be");
DEFINE_string(serve_fault, "",
              "A/D faults, comma-separated: burnout|over_range|under_range:T:START_S[:END_S], "
              "silent:START_S[:END_S], disconnect:START_S[:END_S] (seconds since the epoch)");
DEFINE_bool(serve_loop, false, "start the run again at its end (else the last sample is held)");
DEFINE_double(serve_seconds, 0, "stop serving after this many seconds (0: at SIGTERM / SIGINT)");

namespace {

const char kUsage[] =
    "synthetic draw-wire runs with the IC 9254 error model and injected faults.\n"
    "  wirepose_simulate --layout=L.json --maneuver=advance|crosscut|POSES.csv --rate_hz=5\n"
    "      --seed=N --readings=R.csv --truth=T.csv [--volts] [--fault=stuck:T2:10:0]\n"
    "      [--seam=gradient+rolls --seam_slope_deg=3 --seam_wavelength=30] [--inclinometer]\n"
    "  A/D stand-in: add --serve_modbus=127.0.0.1:1502 [--serve_fault=burnout:T2:5:8]";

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

bool Given(const char* flag) {
  gflags::CommandLineFlagInfo info;
  return gflags::GetCommandLineFlagInfo(flag, &info) && !info.is_default;
}

// A number in degrees or layout units: all of the text, finite.
bool ParseFinite(const std::string& text, double* value) {
  return wirepose::ParseDouble(text, value) && std::isfinite(*value);
}

// --seam and its flags into `seam` (lengths in `units`); "" or the error.
std::string SeamFromFlags(wirepose::LengthUnit units, wirepose::SeamOptions* seam) {
  if (!wirepose::ParseSeamKind(FLAGS_seam, &seam->kind)) {
    return "--seam=" + FLAGS_seam + ": expected flat, gradient, rolls or gradient+rolls";
  }
  const std::string u = wirepose::LengthUnitName(units);
  if (!seam->has_gradient()) {
    for (const char* f : {"seam_slope_deg", "seam_direction_deg"}) {
      if (Given(f))
        return std::string("--") + f +
               " given without a gradient (--seam=gradient or gradient+rolls)";
    }
  }
  if (!seam->has_rolls()) {
    for (const char* f : {"seam_roll_slope_deg", "seam_wavelength", "seam_roll_direction"}) {
      if (Given(f))
        return std::string("--") + f + " given without rolls (--seam=rolls or gradient+rolls)";
    }
  }
  if (seam->has_gradient()) {
    seam->slope_deg = FLAGS_seam_slope_deg;
    seam->direction_deg = FLAGS_seam_direction_deg;
    if (!std::isfinite(seam->direction_deg)) return "--seam_direction_deg must be a finite number";
    if (!(seam->slope_deg >= 0 && seam->slope_deg <= 45)) {
      return "--seam_slope_deg=" + wirepose::Significant(seam->slope_deg, 6) +
             ": expected 0 to 45 deg";
    }
  }
  if (seam->has_rolls()) {
    seam->roll_slope_deg = FLAGS_seam_roll_slope_deg;
    if (!(seam->roll_slope_deg >= 0 && seam->roll_slope_deg <= 45)) {
      return "--seam_roll_slope_deg=" + wirepose::Significant(seam->roll_slope_deg, 6) +
             ": expected 0 to 45 deg";
    }
    if (FLAGS_seam_wavelength.empty()) {
      return "--seam=" + FLAGS_seam + " needs --seam_wavelength (" + u +
             ", the layout's units; IC 9254: rolls 20-50 ft wide)";
    }
    std::string text = FLAGS_seam_wavelength;
    size_t start = 0;
    while (true) {
      const size_t comma = text.find(',', start);
      const std::string part =
          text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      double w = 0;
      if (!ParseFinite(part, &w) || !(w > 0)) {
        return "--seam_wavelength=" + FLAGS_seam_wavelength + ": \"" + part +
               "\" is not a wavelength > 0 (" + u + ")";
      }
      seam->wavelengths.push_back(w);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (seam->wavelengths.size() > 4) {
      return "--seam_wavelength=" + FLAGS_seam_wavelength + ": at most four wavelengths";
    }
    if (FLAGS_seam_roll_direction == "x") {
      seam->roll_direction_deg = 0.0;
    } else if (FLAGS_seam_roll_direction == "y") {
      seam->roll_direction_deg = 90.0;
    } else if (!ParseFinite(FLAGS_seam_roll_direction, &seam->roll_direction_deg)) {
      return "--seam_roll_direction=" + FLAGS_seam_roll_direction + ": expected x, y or degrees";
    }
  }
  const wirepose::Status s = seam->Validate();
  if (!s.ok()) return "--seam: " + s.message();
  return "";
}

// --inclinometer and its flags; "" or the error.
std::string InclinometerFromFlags(wirepose::InclinometerModel* model) {
  const char* flags[] = {"inclinometer_sigma_deg", "inclinometer_bias_deg", "inclinometer_lag_s",
                         "inclinometer_roll_offset_deg", "inclinometer_pitch_offset_deg"};
  if (!FLAGS_inclinometer) {
    for (const char* f : flags) {
      if (Given(f)) return std::string("--") + f + " given without --inclinometer";
    }
    return "";
  }
  model->enabled = true;
  model->sigma_deg = FLAGS_inclinometer_sigma_deg;
  model->lag_s = FLAGS_inclinometer_lag_s;
  model->roll_bias_deg = model->pitch_bias_deg = FLAGS_inclinometer_bias_deg;
  model->roll_offset_deg = FLAGS_inclinometer_roll_offset_deg;
  model->pitch_offset_deg = FLAGS_inclinometer_pitch_offset_deg;
  const wirepose::Status s = model->Validate();
  if (!s.ok()) return "--" + s.message();
  return "";
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wirepose_simulate", kUsage, &argc, &argv, &exit_code))
    return exit_code;
  if (FLAGS_layout.empty()) return Fail("--layout is required (see --help)");
  const bool serve = !FLAGS_serve_modbus.empty();
  if (!serve && FLAGS_readings.empty()) return Fail("--readings is required");
  if (!serve && FLAGS_truth.empty()) return Fail("--truth is required");
  if (FLAGS_readings == FLAGS_truth && !FLAGS_readings.empty()) {
    return Fail("--readings and --truth name the same file");
  }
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

  std::string seam_error = SeamFromFlags(layout.units, &options.seam);
  if (!seam_error.empty()) return Fail(seam_error);
  std::string inclinometer_error = InclinometerFromFlags(&options.inclinometer);
  if (!inclinometer_error.empty()) return Fail(inclinometer_error);

  wirepose::Trajectory trajectory;
  wirepose::Maneuver maneuver;
  if (wirepose::Maneuver::Reference(FLAGS_maneuver, &maneuver)) {
    // SCENARIO.md's maneuvers are in feet; the run is in the layout's units.
    trajectory = wirepose::Trajectory::FromManeuver(maneuver.InUnits(layout.units));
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
  // The stand-in's setup is checked before the (possibly long) simulation.
  wirepose::field::AdStandInOptions serve_options;
  if (serve) {
    const std::string& hp = FLAGS_serve_modbus;
    const size_t colon = hp.rfind(':');
    char* end = nullptr;
    const long port = colon == std::string::npos ? 0 : std::strtol(hp.c_str() + colon + 1, &end, 10);
    if (colon == std::string::npos || colon == 0 || end == nullptr || *end != '\0' || port < 1 ||
        port > 65535) {
      return Fail("--serve_modbus=" + hp + ": expected HOST:PORT (e.g. 127.0.0.1:1502)");
    }
    serve_options.host = hp.substr(0, colon);
    serve_options.port = static_cast<int>(port);
    if (FLAGS_serve_epoch != 0) serve_options.epoch_unix_s = FLAGS_serve_epoch;
    serve_options.loop = FLAGS_serve_loop;
    if (!(s = wirepose::field::ParseAdFaults(FLAGS_serve_fault, layout, &serve_options.faults))
             .ok()) {
      return Fail("--serve_fault: " + s.message());
    }
    if (!FLAGS_serve_config.empty()) {
      wirepose::field::DaemonConfig config;
      wirepose::field::ConfigErrors errors;
      if (!wirepose::field::LoadDaemonConfig(FLAGS_serve_config, &config, &errors)) {
        return Fail("--serve_config: " + errors.messages.front());
      }
      if (config.input.type != wirepose::field::InputType::kModbusTcp) {
        return Fail("--serve_config: " + FLAGS_serve_config + ": input.type is not modbus_tcp");
      }
      for (wirepose::field::ChannelConfig c : config.input.channels) {
        c.transducer = layout.TransducerIndex(c.transducer_id);
        if (c.transducer < 0) {
          return Fail("--serve_config: channel \"" + c.transducer_id +
                      "\" is not a transducer of --layout");
        }
        serve_options.channels.push_back(c);
      }
      // Inclinometer channels serve the run's roll and pitch readings
      // (--inclinometer; without it they read status 1, no reading).
      serve_options.attitude_channels = config.input.attitude_channels;
    }
  }

  s = wirepose::Simulate(layout, trajectory, trajectory.SampleTimes(FLAGS_rate_hz), options, &run);
  if (!s.ok()) return Fail(s.message());

  if (serve) {
    // Files first (each optional), then serve until SIGTERM.
    for (const auto& out : {std::make_pair(FLAGS_readings, true), std::make_pair(FLAGS_truth, false)}) {
      if (out.first.empty()) continue;
      const std::string text = out.second
                                   ? wirepose::SimulatedReadingsCsv(layout, run, FLAGS_volts)
                                   : wirepose::SimulatedTruthCsv(run);
      if (!(s = wirepose::WriteFileAtomically(out.first, text)).ok()) return Fail(s.message());
    }
    return wirepose::field::ServeAdStandIn(layout, std::move(run), FLAGS_rate_hz, serve_options,
                                           FLAGS_serve_seconds, std::cerr);
  }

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
  if (run.seam || run.inclinometer) {
    std::cerr << "wirepose_simulate: seam " << wirepose::SeamKindName(options.seam.kind)
              << (run.seam ? " (truth has z,roll_deg,pitch_deg)" : "") << ", inclinometer "
              << (run.inclinometer ? "on (readings have roll_deg,pitch_deg)" : "off") << "\n";
  }
  if (options.seam.has_gradient() && options.seam.slope_deg > 5.0) {
    std::cerr << "wirepose_simulate: note: --seam_slope_deg beyond IC 9254's typical 5 deg\n";
  }
  if (options.seam.has_rolls()) {
    const double ft_per_unit = wirepose::MetersPerUnit(layout.units) / 0.3048;
    for (double w : options.seam.wavelengths) {
      if (w * ft_per_unit < 20.0 - 1e-9 || w * ft_per_unit > 50.0 + 1e-9) {
        std::cerr << "wirepose_simulate: note: roll wavelength " << wirepose::Significant(w, 6)
                  << " " << wirepose::LengthUnitName(layout.units)
                  << " outside IC 9254's 20-50 ft\n";
      }
    }
    if (options.seam.roll_slope_deg > 5.0) {
      std::cerr << "wirepose_simulate: note: --seam_roll_slope_deg beyond IC 9254's 5 deg\n";
    }
  }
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
