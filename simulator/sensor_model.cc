#include "simulator/sensor_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "estimator/pose2.h"

namespace wirepose {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

uint64_t SplitMix64(uint64_t* x) {
  uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

inline uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

// Appendix A, "Travel, in": the paper prints the third step as 357.00 in, but
// its "Ideal, V" column (e.g. transducer 1: 0.035 + 0.012947 * 375 = 4.890 V,
// printed 4.891) and the appendix B lines (a least-squares fit through 375 in
// reproduces the offsets and slopes of transducers 1-4 to every printed digit)
// show the step is 375 in, a quarter of the range like the others.
constexpr double kAppendixTravelIn[5] = {0.0, 187.5, 375.0, 562.5, 750.0};
// Appendix A, "Output, V", transducers 1-5.
constexpr double kAppendixVolts[5][5] = {
    {0.035, 2.463, 4.889, 7.314, 9.747}, {0.028, 2.462, 4.891, 7.321, 9.758},
    {0.034, 2.454, 4.887, 7.314, 9.743}, {0.030, 2.461, 4.898, 7.339, 9.771},
    {0.026, 2.448, 4.877, 7.298, 9.731},
};
// Appendix B: Q_i = (Q_o - offset) / slope, transducers 1-5, then "general".
constexpr AppendixCalibration kAppendixB[6] = {
    {0.03460, 0.012947}, {0.02820, 0.012970}, {0.03080, 0.012948},
    {0.02780, 0.012992}, {0.02580, 0.012940}, {0.02944, 0.012959},
};

}  // namespace

SimRandom::SimRandom(uint64_t seed) {
  uint64_t x = seed;
  for (auto& s : s_) s = SplitMix64(&x);
}

uint64_t SimRandom::NextU64() {  // xoshiro256** (Blackman and Vigna)
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

double SimRandom::Uniform01() { return (NextU64() >> 11) * 0x1.0p-53; }

double SimRandom::Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform01(); }

double SimRandom::Gaussian() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  double u1 = Uniform01();
  while (u1 <= 0.0) u1 = Uniform01();
  const double u2 = Uniform01();
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2.0 * kPi * u2);
  have_spare_ = true;
  return r * std::cos(2.0 * kPi * u2);
}

const char* TransducerErrorKindName(TransducerErrorKind kind) {
  switch (kind) {
    case TransducerErrorKind::kNone:
      return "none";
    case TransducerErrorKind::kTypical:
      return "typical";
    case TransducerErrorKind::kStated:
      return "stated";
    case TransducerErrorKind::kAppendix:
      return "appendix";
    case TransducerErrorKind::kAppendixGeneral:
      return "appendix_general";
  }
  return "?";
}

bool ParseTransducerErrorKind(const std::string& name, TransducerErrorKind* kind) {
  for (TransducerErrorKind k :
       {TransducerErrorKind::kNone, TransducerErrorKind::kTypical, TransducerErrorKind::kStated,
        TransducerErrorKind::kAppendix, TransducerErrorKind::kAppendixGeneral}) {
    if (name == TransducerErrorKindName(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

const char* SamplingErrorName(SamplingError kind) {
  switch (kind) {
    case SamplingError::kNone:
      return "none";
    case SamplingError::kHold:
      return "hold";
    case SamplingError::kLatency:
      return "latency";
  }
  return "?";
}

bool ParseSamplingError(const std::string& name, SamplingError* kind) {
  for (SamplingError k : {SamplingError::kNone, SamplingError::kHold, SamplingError::kLatency}) {
    if (name == SamplingErrorName(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

SensorErrorModel SensorErrorModel::Paper() { return SensorErrorModel(); }

SensorErrorModel SensorErrorModel::None() {
  SensorErrorModel m;
  m.transducer.kind = TransducerErrorKind::kNone;
  m.transducer.noise_fraction_fs = 0.0;
  m.adc.enabled = false;
  m.sampling = SamplingError::kNone;
  return m;
}

const AppendixCalibration& AppendixBLine(int index) { return kAppendixB[std::clamp(index, 0, 5)]; }

double AppendixAVolts(int k, double travel_in) {
  const double* v = kAppendixVolts[((k % 5) + 5) % 5];
  int i = 0;
  if (travel_in >= kAppendixTravelIn[3]) {
    i = 3;
  } else {
    while (i < 3 && travel_in >= kAppendixTravelIn[i + 1]) ++i;
  }
  const double x0 = kAppendixTravelIn[i], x1 = kAppendixTravelIn[i + 1];
  return v[i] + (v[i + 1] - v[i]) * (travel_in - x0) / (x1 - x0);
}

SensorChannel::SensorChannel(const Transducer& transducer, LengthUnit units, int index,
                             const SensorErrorModel& model, SimRandom* rng)
    : transducer_(transducer), model_(model), appendix_index_(((index % 5) + 5) % 5) {
  inches_per_unit_ = MetersPerUnit(units) / 0.0254;
  const TransducerErrorKind kind = model_.transducer.kind;
  if (kind == TransducerErrorKind::kAppendixGeneral) {
    // The one line of appendix B for all five transducers.
    offset_v_ = kAppendixB[5].offset_v;
    slope_v_per_unit_ = kAppendixB[5].slope_v_per_in * inches_per_unit_;
  } else if (transducer_.calibration) {
    offset_v_ = transducer_.calibration->offset_v;
    slope_v_per_unit_ = transducer_.calibration->slope_v_per_unit;
  } else {
    // No calibration in the layout: the potentiometer still has a line; use
    // the appendix B general line (it only matters through the A/D).
    offset_v_ = kAppendixB[5].offset_v;
    slope_v_per_unit_ = kAppendixB[5].slope_v_per_in * inches_per_unit_;
  }
  if (kind == TransducerErrorKind::kTypical || kind == TransducerErrorKind::kStated) {
    double fraction = model_.transducer.linearity_fraction_fs;
    if (!(fraction > 0)) fraction = kind == TransducerErrorKind::kTypical ? 5e-4 : 1e-3;
    linearity_bound_ = fraction * transducer_.range;
    c1_ = rng->Gaussian();
    c2_ = rng->Gaussian();
  }
  if (model_.adc.enabled && model_.adc.accuracy_fraction_fsr > 0) {
    const double a_v = model_.adc.accuracy_fraction_fsr * model_.adc.full_scale_v;
    adc_offset_v_ = rng->Uniform(-0.5 * a_v, 0.5 * a_v);
    // Full-scale error in +-a/2: gain error = that / full scale.
    adc_gain_error_ = rng->Uniform(-0.5 * a_v, 0.5 * a_v) / model_.adc.full_scale_v;
  }
}

double SensorChannel::LinearityError(double true_travel) const {
  if (linearity_bound_ <= 0 || !(transducer_.range > 0)) return 0.0;
  const double norm = std::abs(c1_) + std::abs(c2_);
  if (!(norm > 0)) return 0.0;
  const double u = std::clamp(true_travel / transducer_.range, 0.0, 1.0);
  return linearity_bound_ * (c1_ * std::sin(kPi * u) + c2_ * std::sin(2.0 * kPi * u)) / norm;
}

double SensorChannel::TrueVolts(double travel) const {
  const TransducerErrorKind kind = model_.transducer.kind;
  if (kind == TransducerErrorKind::kAppendix || kind == TransducerErrorKind::kAppendixGeneral) {
    return AppendixAVolts(appendix_index_, travel * inches_per_unit_);
  }
  return offset_v_ + slope_v_per_unit_ * travel;
}

SensorOutput SensorChannel::Measure(double true_travel, SimRandom* rng) const {
  SensorOutput out;
  if (!std::isfinite(true_travel)) {
    out.reading = kNaN;
    out.volts = kNaN;
    return out;
  }
  double travel = true_travel + LinearityError(true_travel);
  if (model_.transducer.noise_fraction_fs > 0) {
    travel += model_.transducer.noise_fraction_fs * transducer_.range * rng->Gaussian();
  }
  double volts = TrueVolts(travel);
  const AdcErrorModel& adc = model_.adc;
  if (adc.enabled) {
    const double lsb = adc.lsb_v();
    volts = volts * (1.0 + adc_gain_error_) + adc_offset_v_;
    if (adc.noise_lsb_rms > 0) volts += adc.noise_lsb_rms * lsb * rng->Gaussian();
    const double max_code = static_cast<double>((1 << adc.bits) - 1);
    if (adc.quantize) {
      // Mid-tread quantiser: code k stands for volts k * LSB, so the error is
      // within +-0.5 LSB inside the range.
      const double code = std::clamp(std::round(volts / lsb), 0.0, max_code);
      volts = code * lsb;
    } else {
      volts = std::clamp(volts, 0.0, max_code * lsb);
    }
  }
  out.volts = volts;
  const bool appendix = model_.transducer.kind == TransducerErrorKind::kAppendix ||
                        model_.transducer.kind == TransducerErrorKind::kAppendixGeneral;
  // Without an A/D and on the calibration line itself the round trip through
  // volts is the identity: skip it so an exact model is exact to the bit.
  out.reading = (!adc.enabled && !appendix) ? travel : (volts - offset_v_) / slope_v_per_unit_;
  return out;
}

}  // namespace wirepose
