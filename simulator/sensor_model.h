// SensorModel: how a draw-wire transducer and its A/D channel turn a true cable
// travel into the reading the estimator sees, with the error sources of the
// IC 9254 error analysis (section ERROR ANALYSIS, appendices A-C), each one
// switchable.
//
// The signal path of one transducer, per sample:
//   true travel r = (d - zero_length) / scale              (cable_model.h)
//   transducer:  r' = r + linearity(r) + noise             (Rayelco P-750A)
//   potentiometer output, the transducer's true line:
//                v = offset_v + slope_v_per_unit * r'       (or appendix A curve)
//   A/D (iRCB 44/20A, appendix C): static accuracy error, 0.2 LSB RMS noise,
//                12-bit quantisation over 0..10 V, clamped to the range
//   calibration: reading = (v_adc - offset_v) / slope_v_per_unit  (layout line)
// The sample-rate error is not a property of one reading but of time: see
// SamplingError below and simulator.h.
//
// Every parameter below names its source. SensorErrorModel::Paper() is the
// paper's model (used when an app is given no error flags); None() is exact.
//
//   SensorErrorModel model = SensorErrorModel::Paper();
//   model.adc.enabled = false;           // switch one source off
//   SensorChannel channel(layout.transducers[i], model, &rng);  // per run
//   SensorOutput out = channel.Measure(true_travel, &rng);
#ifndef WIREPOSE_SIMULATOR_SENSOR_MODEL_H_
#define WIREPOSE_SIMULATOR_SENSOR_MODEL_H_

#include <cstdint>
#include <string>

#include "common/status.h"
#include "estimator/layout.h"

namespace wirepose {

// A small, portable random source (the same numbers on every platform, so a
// seed reproduces a run anywhere): splitmix64 seeding a xoshiro256** state.
class SimRandom {
 public:
  explicit SimRandom(uint64_t seed = 1);
  uint64_t NextU64();
  double Uniform01();  // [0, 1)
  double Uniform(double lo, double hi);
  double Gaussian();  // N(0, 1), Box-Muller
 private:
  uint64_t s_[4];
  bool have_spare_ = false;
  double spare_ = 0.0;
};

// Transducer accuracy (ERROR ANALYSIS, "Linear transducers"; appendices A, B).
enum class TransducerErrorKind {
  kNone,             // exact transducer
  kTypical,          // static non-linearity within +-0.05 pct full scale ("typically")
  kStated,           // static non-linearity within +-0.1 pct full scale (stated accuracy)
  kAppendix,         // the measured transfer curves of appendix A through the
                     // per-transducer calibration lines of appendix B
  kAppendixGeneral,  // appendix A curves through the one "general" line of
                     // appendix B (Q_o = 0.02944 V + 0.012959 V/in * Q_i)
};
const char* TransducerErrorKindName(TransducerErrorKind kind);
bool ParseTransducerErrorKind(const std::string& name, TransducerErrorKind* kind);

struct TransducerErrorModel {
  TransducerErrorKind kind = TransducerErrorKind::kTypical;
  // kTypical / kStated: the non-linearity is a smooth static curve per
  // transducer and run, zero at both ends of the travel (an end-point
  // calibrated potentiometer, as the deltas of appendix A are),
  //   e(u) = bound * (c1 sin(pi u) + c2 sin(2 pi u)) / (|c1| + |c2|),
  // u = r / range, c1, c2 ~ N(0, 1) drawn per run, so |e| <= bound.
  // Bound as a fraction of full scale; 0 means "from kind" (5e-4 or 1e-3).
  double linearity_fraction_fs = 0.0;
  // White Gaussian noise per sample, 1-sigma as a fraction of full scale.
  // The paper gives none for the transducer (a wire-wound potentiometer); 0.
  double noise_fraction_fs = 0.0;
};

// A/D converter of the iRCB 44/20A at gain 1 (appendix C).
struct AdcErrorModel {
  bool enabled = true;
  int bits = 12;               // "Resolution 12 bits"
  double full_scale_v = 10.0;  // 0..10 V input (10 V excitation, appendix A)
  bool quantize = true;        // "Inherent quantizing error +-0.5 LSB"
  double noise_lsb_rms = 0.2;  // "Noise (A/D converter) 0.2 LSB RMS"
  // "System accuracy, gain = 1: to within +-0.035 pct FSR": a static error per
  // channel and run, half as offset (uniform in +-a/2) and half as gain (full
  // scale error uniform in +-a/2), so |error| <= a. This bound already covers
  // quantisation and noise in the data sheet; modelling both on top is
  // conservative by at most 0.7 LSB.
  double accuracy_fraction_fsr = 3.5e-4;
  double lsb_v() const { return full_scale_v / static_cast<double>(1 << bits); }
};

// The sample-rate error (ERROR ANALYSIS, "Sample rate"): a pose is computed
// about every 1/rate seconds from readings taken at one instant, and used until
// the next one, so the pose in use is older than the machine by an age in
// [0, 1/rate). At the Joy 16CM's 0.54 ft/s and 3.23 deg/s a 5 Hz update gives
// at most 0.54 * 0.2 = 0.108 ft and 3.23 * 0.2 = 0.646 deg: the paper's
// "0.1 ft and 0.6 deg". The simulator models it by taking the readings of a
// row stamped t at t - age (the truth row is the machine at t).
enum class SamplingError {
  kNone,     // readings taken at the row time
  kHold,     // age uniform in [0, 1/rate) per row (the pose is used at a
             // random instant of the hold interval; max = the paper's figure)
  kLatency,  // age = 1/rate on every row (the worst case, the paper's figure)
};
const char* SamplingErrorName(SamplingError kind);
bool ParseSamplingError(const std::string& name, SamplingError* kind);

struct SensorErrorModel {
  TransducerErrorModel transducer;
  AdcErrorModel adc;
  SamplingError sampling = SamplingError::kHold;

  // The paper's error model: typical transducer (0.05 pct FS), the iRCB A/D,
  // and the 5 Hz hold.
  static SensorErrorModel Paper();
  // No error at all (readings are the cable model exactly).
  static SensorErrorModel None();
};

// Appendix B per-transducer calibration lines (volts = offset + slope * in),
// for transducers 1..5 of appendix A; index 5 is the general line.
struct AppendixCalibration {
  double offset_v;
  double slope_v_per_in;
};
const AppendixCalibration& AppendixBLine(int index);
// Appendix A transfer curve of transducer k (0..4): output volts at travel
// `travel_in` (inches), piecewise linear through the five calibration steps
// (0, 187.5, 357, 562.5, 750 in), extended linearly beyond the ends.
double AppendixAVolts(int k, double travel_in);

// What one transducer channel produces for one sample.
struct SensorOutput {
  double reading = 0.0;  // layout units (NaN for a missing reading)
  double volts = 0.0;    // the A/D output in volts (NaN when missing)
};

// One transducer's channel for one run: the static errors (non-linearity
// curve, A/D offset and gain) are drawn once, at construction, from `rng`.
class SensorChannel {
 public:
  // `index` picks the appendix A curve (index mod 5) in the appendix modes.
  SensorChannel(const Transducer& transducer, LengthUnit units, int index,
                const SensorErrorModel& model, SimRandom* rng);

  // The reading for a true travel (layout units); noise drawn from `rng`.
  // A NaN travel (a dropout) gives a missing reading.
  SensorOutput Measure(double true_travel, SimRandom* rng) const;

  // Static parts, exposed for tests and reports.
  double LinearityError(double true_travel) const;  // layout units
  // The line the estimator uses to turn volts into a reading: the layout's
  // `calibration`, or (when the layout has none) the appendix B general line.
  double offset_v() const { return offset_v_; }
  double slope_v_per_unit() const { return slope_v_per_unit_; }
  double adc_offset_v() const { return adc_offset_v_; }
  double adc_gain_error() const { return adc_gain_error_; }

 private:
  double TrueVolts(double travel_with_error) const;

  Transducer transducer_;
  SensorErrorModel model_;
  double inches_per_unit_ = 12.0;
  int appendix_index_ = 0;
  double offset_v_ = 0.0;
  double slope_v_per_unit_ = 1.0;
  double linearity_bound_ = 0.0;
  double c1_ = 0.0, c2_ = 0.0;
  double adc_offset_v_ = 0.0;
  double adc_gain_error_ = 0.0;
};

}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_SENSOR_MODEL_H_
