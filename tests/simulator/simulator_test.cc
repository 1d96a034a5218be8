#include "simulator/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "estimator/cable_model.h"
#include "io/readings_csv.h"
#include "simulator/fault_model.h"
#include "simulator/sensor_model.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

Maneuver Reference(const std::string& name) {
  Maneuver m;
  EXPECT_TRUE(Maneuver::Reference(name, &m));
  return m;
}

SimulationResult RunManeuver(const Layout& layout, const std::string& maneuver,
                             const SimulationOptions& options) {
  const Maneuver m = Reference(maneuver);
  SimulationResult run;
  const Status s = Simulate(layout, Trajectory::FromManeuver(m), m.SampleTimes(5.0), options, &run);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return run;
}

// Only the A/D: no transducer error, no sampling error.
SensorErrorModel AdcOnly() {
  SensorErrorModel m = SensorErrorModel::None();
  m.adc.enabled = true;
  return m;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}
double StdDev(const std::vector<double>& v) {
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

// SCENARIO.md durations, recomputed by hand:
//   advance 40 ft: 1.5 * 40 / 0.54 = 111.111 s (turn 0);
//   crosscut: distance sqrt(26^2 + 4^2) = 26.3059 ft -> 1.5 * 26.3059 / 0.54
//   = 73.0719 s, turn 1.5 * 90 / 3.23 = 41.80 s, so the speed limit governs.
// At 5 Hz the samples are k / 5 up to the last <= duration.
TEST(Simulator, SampleTimesFollowScenarioDurations) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  const SimulationResult advance = RunManeuver(layout, "advance", options);
  EXPECT_NEAR(Reference("advance").duration(), 111.1111111, 1e-6);
  ASSERT_EQ(advance.samples.size(), 556u);  // 0 .. 111.0 s
  EXPECT_DOUBLE_EQ(advance.samples.back().t, 111.0);
  EXPECT_NEAR(advance.samples[1].t - advance.samples[0].t, 0.2, 1e-12);
  const SimulationResult crosscut = RunManeuver(layout, "crosscut", options);
  EXPECT_NEAR(Reference("crosscut").duration(), 1.5 * std::sqrt(692.0) / 0.54, 1e-9);
  EXPECT_NEAR(Reference("crosscut").duration(), 73.0719, 1e-4);
  ASSERT_EQ(crosscut.samples.size(), 366u);  // 0 .. 73.0 s
  EXPECT_DOUBLE_EQ(crosscut.samples.back().t, 73.0);
  // End poses of SCENARIO.md (the last sample is 0.07 s before the end).
  EXPECT_NEAR(crosscut.samples.back().truth.x, 40.0, 1e-3);
  EXPECT_NEAR(RadToDeg(crosscut.samples.back().truth.heading_rad), 90.0, 1e-2);
}

// With no error source the readings are the cable model at the true pose, to
// the bit, and the truth is the maneuver.
TEST(Simulator, NoiseFreeReproducesCableModelExactly) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  for (const std::string name : {"advance", "crosscut"}) {
    const Maneuver m = Reference(name);
    const SimulationResult run = RunManeuver(layout, name, options);
    for (const SimulatedSample& s : run.samples) {
      const Pose2 p = m.PoseAt(s.t);
      EXPECT_EQ(s.truth.x, p.x);
      EXPECT_EQ(s.truth.heading_rad, p.heading_rad);
      Eigen::VectorXd expected;
      PredictReadings(layout, p, &expected);
      for (int i = 0; i < 4; ++i) EXPECT_EQ(s.readings[i], expected[i]) << name << " " << s.t;
      EXPECT_TRUE(s.fault.empty());
      EXPECT_EQ(s.reading_age_s, 0.0);
    }
  }
}

// Appendix C: 12 bits over 10 V, LSB = 10 / 4096 = 2.441 mV; quantising error
// within +-0.5 LSB, uniform, so its standard deviation is LSB / sqrt(12).
TEST(SensorModel, QuantisationErrorUniformWithinHalfLsb) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = AdcOnly();
  options.errors.adc.noise_lsb_rms = 0.0;
  options.errors.adc.accuracy_fraction_fsr = 0.0;
  const double lsb = 10.0 / 4096.0;
  EXPECT_DOUBLE_EQ(options.errors.adc.lsb_v(), lsb);
  std::vector<double> error_lsb;
  for (const std::string name : {"advance", "crosscut"}) {
    const SimulationResult run = RunManeuver(layout, name, options);
    for (const SimulatedSample& s : run.samples) {
      Eigen::VectorXd exact;
      PredictReadings(layout, s.truth, &exact);
      for (int i = 0; i < 4; ++i) {
        const VoltageCalibration& c = *layout.transducers[i].calibration;
        // The volts are a whole number of LSB.
        EXPECT_NEAR(s.volts[i] / lsb, std::round(s.volts[i] / lsb), 1e-6);
        // The reading is the volts through the layout's line.
        EXPECT_NEAR(s.readings[i], (s.volts[i] - c.offset_v) / c.slope_v_per_unit, 1e-12);
        const double e = (s.volts[i] - (c.offset_v + c.slope_v_per_unit * exact[i])) / lsb;
        EXPECT_LE(std::abs(e), 0.5 + 1e-9);
        error_lsb.push_back(e);
      }
    }
  }
  ASSERT_EQ(error_lsb.size(), 4u * (556 + 366));
  // Uniform on [-0.5, 0.5): mean 0, sd 0.2887; n = 3688 gives a standard error
  // of the sd of about 0.2887 * 0.45 / sqrt(n) = 0.002, of the mean 0.005.
  EXPECT_NEAR(Mean(error_lsb), 0.0, 0.025);
  EXPECT_NEAR(StdDev(error_lsb), 1.0 / std::sqrt(12.0), 0.012);
  // And it fills the interval: every tenth of it is used.
  std::vector<int> bins(10, 0);
  for (double e : error_lsb) bins[std::min(9, static_cast<int>((e + 0.5) * 10))]++;
  for (int b : bins) EXPECT_GT(b, 0.1 * error_lsb.size() / 2);
}

// Appendix C: A/D noise 0.2 LSB RMS (quantisation and static error off).
TEST(SensorModel, AdcNoiseHasStatedRms) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = AdcOnly();
  options.errors.adc.quantize = false;
  options.errors.adc.accuracy_fraction_fsr = 0.0;
  const double lsb = 10.0 / 4096.0;
  std::vector<double> error_lsb;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    options.seed = seed;
    const SimulationResult run = RunManeuver(layout, "advance", options);
    for (const SimulatedSample& s : run.samples) {
      Eigen::VectorXd exact;
      PredictReadings(layout, s.truth, &exact);
      for (int i = 0; i < 4; ++i) {
        const VoltageCalibration& c = *layout.transducers[i].calibration;
        error_lsb.push_back((s.volts[i] - (c.offset_v + c.slope_v_per_unit * exact[i])) / lsb);
      }
    }
  }
  // n = 11120 Gaussian draws: the sd's standard error is 0.2 / sqrt(2n) = 0.0013.
  EXPECT_NEAR(StdDev(error_lsb), 0.2, 0.006);
  EXPECT_NEAR(Mean(error_lsb), 0.0, 0.01);
}

// Appendix C: system accuracy +-0.035 pct FSR = +-3.5 mV at gain 1, a static
// error per channel and run: the same at every sample of a run for the same
// volts, within the bound, different between channels and seeds.
TEST(SensorModel, AdcAccuracyIsStaticWithinBound) {
  Transducer t = testing_util::NominalLayout().transducers[0];
  SensorErrorModel model = AdcOnly();
  model.adc.quantize = false;
  model.adc.noise_lsb_rms = 0.0;
  double worst_v = 0;
  for (uint64_t seed = 1; seed <= 200; ++seed) {
    SimRandom rng(seed);
    SensorChannel channel(t, LengthUnit::kFeet, 0, model, &rng);
    for (double travel : {0.0, 20.0, 62.5}) {
      const double ideal = t.calibration->offset_v + t.calibration->slope_v_per_unit * travel;
      const SensorOutput a = channel.Measure(travel, &rng);
      const SensorOutput b = channel.Measure(travel, &rng);
      EXPECT_EQ(a.volts, b.volts);  // static
      worst_v = std::max(worst_v, std::abs(a.volts - ideal));
    }
  }
  EXPECT_LE(worst_v, 0.0035 + 1e-12);
  EXPECT_GT(worst_v, 0.0020);  // 200 draws reach well into the band
}

// Transducer non-linearity: typical +-0.05 pct of 62.5 ft = +-0.03125 ft,
// stated +-0.1 pct = +-0.0625 ft, zero at both ends (end-point calibration, as
// the deltas of appendix A), static over a run.
TEST(SensorModel, TransducerLinearityWithinStatedBand) {
  Transducer t = testing_util::NominalLayout().transducers[0];
  for (TransducerErrorKind kind : {TransducerErrorKind::kTypical, TransducerErrorKind::kStated}) {
    const double bound = kind == TransducerErrorKind::kTypical ? 0.03125 : 0.0625;
    SensorErrorModel model = SensorErrorModel::None();
    model.transducer.kind = kind;
    double worst = 0;
    for (uint64_t seed = 1; seed <= 100; ++seed) {
      SimRandom rng(seed);
      SensorChannel channel(t, LengthUnit::kFeet, 0, model, &rng);
      EXPECT_NEAR(channel.LinearityError(0.0), 0.0, 1e-15);
      EXPECT_NEAR(channel.LinearityError(62.5), 0.0, 1e-15);
      for (double travel = 0; travel <= 62.5; travel += 0.5) {
        const double e = channel.LinearityError(travel);
        EXPECT_LE(std::abs(e), bound + 1e-12);
        worst = std::max(worst, std::abs(e));
        EXPECT_NEAR(channel.Measure(travel, &rng).reading, travel + e, 1e-12);
      }
    }
    EXPECT_GT(worst, 0.7 * bound);
  }
}

TEST(SensorModel, TransducerNoiseHasStatedSigma) {
  Transducer t = testing_util::NominalLayout().transducers[0];
  SensorErrorModel model = SensorErrorModel::None();
  model.transducer.noise_fraction_fs = 4e-4;  // 0.025 ft
  SimRandom rng(3);
  SensorChannel channel(t, LengthUnit::kFeet, 0, model, &rng);
  std::vector<double> e;
  for (int i = 0; i < 20000; ++i) e.push_back(channel.Measure(30.0, &rng).reading - 30.0);
  // sd standard error 0.025 / sqrt(40000) = 1.25e-4.
  EXPECT_NEAR(StdDev(e), 0.025, 6e-4);
}

// Appendix A / B: the transfer curve at the calibration steps is the table
// (third step 375 in, see sensor_model.cc), and through the appendix B line of
// transducer 1 the error at 562.5 in is (7.314 - 0.0346) / 0.012947 - 562.5 =
// -0.2539 in (computed by hand; appendix B prints max error 0.239 in).
TEST(SensorModel, AppendixCurvesThroughCalibrationLines) {
  EXPECT_DOUBLE_EQ(AppendixAVolts(0, 0.0), 0.035);
  EXPECT_DOUBLE_EQ(AppendixAVolts(0, 562.5), 7.314);
  EXPECT_DOUBLE_EQ(AppendixAVolts(3, 750.0), 9.771);
  EXPECT_NEAR(AppendixAVolts(0, 281.25), 0.5 * (2.463 + 4.889), 1e-12);
  // A least-squares line through the five steps of each of transducers 1-4
  // reproduces the printed appendix B offset and slope when the third step is
  // 375 in, and misses them by far when it is the printed 357 in.
  for (double third : {375.0, 357.0}) {
    const double x[5] = {0.0, 187.5, third, 562.5, 750.0};
    for (int k = 0; k < 4; ++k) {
      double mx = 0, my = 0, sxy = 0, sxx = 0;
      for (int i = 0; i < 5; ++i) {
        mx += x[i] / 5;
        my += AppendixAVolts(k, x[i] == third ? 375.0 : x[i]) / 5;
      }
      for (int i = 0; i < 5; ++i) {
        const double y = AppendixAVolts(k, x[i] == third ? 375.0 : x[i]);
        sxy += (x[i] - mx) * (y - my);
        sxx += (x[i] - mx) * (x[i] - mx);
      }
      const double slope = sxy / sxx, offset = my - slope * mx;
      const AppendixCalibration& b = AppendixBLine(k);
      if (third == 375.0) {
        EXPECT_NEAR(offset, b.offset_v, 5e-5) << k;
        EXPECT_NEAR(slope, b.slope_v_per_in, 5e-7) << k;
      } else {
        EXPECT_GT(std::abs(offset - b.offset_v), 1e-2) << k;
      }
    }
  }
  const Layout layout = testing_util::NominalLayout();
  SensorErrorModel model = SensorErrorModel::None();
  model.transducer.kind = TransducerErrorKind::kAppendix;
  SimRandom rng(1);
  SensorChannel channel(layout.transducers[0], LengthUnit::kFeet, 0, model, &rng);
  const double travel_ft = 562.5 / 12.0;
  const double error_in = (channel.Measure(travel_ft, &rng).reading - travel_ft) * 12.0;
  EXPECT_NEAR(error_in, (7.314 - 0.0346) / 0.012947 - 562.5, 1e-3);
  EXPECT_NEAR(error_in, -0.2539, 1e-3);
  // The general line: (7.314 - 0.02944) / 0.012959 - 562.5 = -0.3582 in.
  model.transducer.kind = TransducerErrorKind::kAppendixGeneral;
  SensorChannel general(layout.transducers[0], LengthUnit::kFeet, 0, model, &rng);
  EXPECT_NEAR((general.Measure(travel_ft, &rng).reading - travel_ft) * 12.0,
              (7.314 - 0.02944) / 0.012959 - 562.5, 1e-3);
}

// Volts round trip through the layout's calibration: reading = (volts -
// offset_v) / slope_v_per_unit for every sample of the paper's model, and the
// paper model's reading error stays inside the budget (0.03125 ft non-linearity
// + 3.5 mV / 0.155 V/ft = 0.0225 ft accuracy + 0.5 LSB + noise).
TEST(Simulator, VoltsRoundTripThroughCalibration) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::Paper();
  options.errors.sampling = SamplingError::kNone;
  options.seed = 11;
  const SimulationResult run = RunManeuver(layout, "crosscut", options);
  for (const SimulatedSample& s : run.samples) {
    Eigen::VectorXd exact;
    PredictReadings(layout, s.truth, &exact);
    for (int i = 0; i < 4; ++i) {
      const VoltageCalibration& c = *layout.transducers[i].calibration;
      EXPECT_NEAR(s.readings[i], (s.volts[i] - c.offset_v) / c.slope_v_per_unit, 1e-12);
      EXPECT_LE(std::abs(s.readings[i] - exact[i]), 0.03125 + 0.0226 + 0.0079 + 0.02);
    }
  }
}

// The sample-rate error: at 5 Hz a pose is up to 0.2 s old. With kLatency the
// readings are exactly those of the machine 0.2 s earlier; the largest pose
// change over 0.2 s along the advance is 0.54 ft/s * 0.2 s = 0.108 ft at the
// smoothstep's peak speed (1.5 * 40 / 111.11 = 0.54 ft/s), the paper's 0.1 ft.
TEST(Simulator, SamplingErrorIsTheMotionOverOnePeriod) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  options.errors.sampling = SamplingError::kLatency;
  const Maneuver m = Reference("advance");
  const SimulationResult run = RunManeuver(layout, "advance", options);
  double worst_ft = 0;
  for (const SimulatedSample& s : run.samples) {
    EXPECT_DOUBLE_EQ(s.reading_age_s, 0.2);
    Eigen::VectorXd expected;
    PredictReadings(layout, m.PoseAt(s.t - 0.2), &expected);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(s.readings[i], expected[i]);
    const Pose2 old = m.PoseAt(s.t - 0.2);
    worst_ft = std::max(worst_ft, std::hypot(s.truth.x - old.x, s.truth.y - old.y));
  }
  EXPECT_NEAR(worst_ft, 0.108, 2e-4);
  // kHold: age uniform in [0, 0.2): mean 0.1, sd 0.2 / sqrt(12) = 0.0577.
  options.errors.sampling = SamplingError::kHold;
  const SimulationResult hold = RunManeuver(layout, "advance", options);
  std::vector<double> ages;
  for (const SimulatedSample& s : hold.samples) {
    EXPECT_GE(s.reading_age_s, 0.0);
    EXPECT_LT(s.reading_age_s, 0.2);
    ages.push_back(s.reading_age_s);
  }
  EXPECT_NEAR(Mean(ages), 0.1, 0.008);  // 3.3 standard errors (0.0577 / sqrt(556))
  EXPECT_NEAR(StdDev(ages), 0.2 / std::sqrt(12.0), 0.006);
}

// Each fault kind on an exact sensor: the reading is what fault_model.h says,
// only while active and only on its transducer; the truth names it.
TEST(Simulator, FaultsBehaveAsSpecified) {
  const Layout layout = testing_util::NominalLayout();
  const Maneuver m = Reference("advance");
  struct Case {
    const char* text;
    FaultKind kind;
  };
  for (const Case& c :
       {Case{"stuck:T2:10:0", FaultKind::kStuck}, Case{"stuck:T2:10:0.3", FaultKind::kStuck},
        Case{"jump:T2:10:0.5", FaultKind::kJump}, Case{"jump:T2:10:-0.25:50", FaultKind::kJump},
        Case{"drift:T2:10:0.01", FaultKind::kDrift},
        Case{"snapped:T2:10:0.05", FaultKind::kSnapped},
        Case{"obstructed:T2:10:1.5", FaultKind::kObstructed},
        Case{"dropout:T2:10:0:20", FaultKind::kDropout}}) {
    SCOPED_TRACE(c.text);
    Fault f;
    ASSERT_TRUE(ParseFault(c.text, layout, &f).ok());
    EXPECT_EQ(f.kind, c.kind);
    EXPECT_EQ(f.transducer, 1);
    EXPECT_EQ(FaultToString(f, layout), c.text);
    SimulationOptions options;
    options.errors = SensorErrorModel::None();
    options.faults = {f};
    const SimulationResult run = RunManeuver(layout, "advance", options);
    Eigen::VectorXd at_start;
    PredictReadings(layout, m.PoseAt(10.0), &at_start);  // 10.0 is a sample time
    for (const SimulatedSample& s : run.samples) {
      Eigen::VectorXd exact;
      PredictReadings(layout, s.truth, &exact);
      for (int i : {0, 2, 3}) EXPECT_EQ(s.readings[i], exact[i]);
      const bool active = s.t >= 10.0 && s.t < f.end_s;
      EXPECT_EQ(s.fault, active ? "T2" : "");
      const double r = s.readings[1];
      if (!active) {
        EXPECT_EQ(r, exact[1]);
        continue;
      }
      switch (c.kind) {
        case FaultKind::kStuck:
          EXPECT_DOUBLE_EQ(r, at_start[1] + f.size);
          break;
        case FaultKind::kJump:
          EXPECT_DOUBLE_EQ(r, exact[1] + f.size);
          break;
        case FaultKind::kDrift:
          EXPECT_NEAR(r, exact[1] + 0.01 * (s.t - 10.0), 1e-12);
          break;
        case FaultKind::kSnapped:
          EXPECT_EQ(r, 0.05);
          break;
        case FaultKind::kObstructed:
          EXPECT_DOUBLE_EQ(r, exact[1] + 1.5);
          break;
        case FaultKind::kDropout:
          EXPECT_TRUE(std::isnan(r));
          break;
      }
    }
  }
}

// A snapped cable through the A/D reads near 0 (the line's offset), an
// obstructed one beyond full scale saturates at code 4095.
TEST(Simulator, FaultsThroughTheAdcStayInItsRange) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::Paper();
  std::vector<Fault> faults;
  ASSERT_TRUE(ParseFaultList("snapped:T1:5:0, obstructed:T4:5:100", layout, &faults).ok());
  options.faults = faults;
  const SimulationResult run = RunManeuver(layout, "advance", options);
  const double lsb = 10.0 / 4096.0;
  for (const SimulatedSample& s : run.samples) {
    if (s.t < 5.0) continue;
    EXPECT_EQ(s.fault, "T1;T4");
    EXPECT_LT(std::abs(s.readings[0]), 0.06);
    EXPECT_NEAR(s.volts[3], 4095 * lsb, 1e-12);
  }
}

TEST(FaultModel, BadFaultTextIsAnError) {
  const Layout layout = testing_util::NominalLayout();
  Fault f;
  for (const char* bad :
       {"", "stuck", "stuck:T2:10", "melt:T2:10:0", "stuck:T9:10:0", "stuck:T2:x:0",
        "jump:T2:10:nan", "jump:T2:10:inf", "obstructed:T2:10:0", "obstructed:T2:10:-1",
        "snapped:T2:10:-0.1", "jump:T2:10:1:5", "jump:T2:10:1:20:30"}) {
    const Status s = ParseFault(bad, layout, &f);
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad;
  }
  std::vector<Fault> faults;
  EXPECT_TRUE(ParseFaultList("", layout, &faults).ok());
  EXPECT_TRUE(faults.empty());
  EXPECT_FALSE(ParseFaultList("jump:T1:1:1,,drift:T2:1:1", layout, &faults).ok());
  ASSERT_TRUE(ParseFaultList("jump:T1:1:1,drift:T3:2:0.1", layout, &faults).ok());
  EXPECT_EQ(faults.size(), 2u);
  // Simulate rejects a bad fault built in code.
  SimulationOptions options;
  options.faults = {Fault{FaultKind::kJump, 7, 0.0}};
  SimulationResult run;
  const Maneuver m = Reference("advance");
  EXPECT_FALSE(Simulate(layout, Trajectory::FromManeuver(m), m.SampleTimes(5), options, &run).ok());
}

TEST(Simulator, SameSeedSameOutputDifferentSeedDifferent) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;  // paper model: every random source on
  options.seed = 42;
  const std::string a =
      SimulatedReadingsCsv(layout, RunManeuver(layout, "crosscut", options), false);
  const std::string b =
      SimulatedReadingsCsv(layout, RunManeuver(layout, "crosscut", options), false);
  options.seed = 43;
  const std::string c =
      SimulatedReadingsCsv(layout, RunManeuver(layout, "crosscut", options), false);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(Simulator, CsvOutputsFollowFormats) {
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.errors = SensorErrorModel::None();
  std::vector<Fault> faults;
  ASSERT_TRUE(ParseFaultList("dropout:T3:0.4:0:0.6", layout, &faults).ok());
  options.faults = faults;
  const SimulationResult run = RunManeuver(layout, "crosscut", options);
  const std::string truth = SimulatedTruthCsv(run);
  std::istringstream lines(truth);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "t,x,y,heading_deg,fault");
  std::getline(lines, line);
  EXPECT_EQ(line, "0.000000,14,0,0,");
  std::getline(lines, line);
  std::getline(lines, line);
  std::getline(lines, line);
  EXPECT_EQ(line.substr(0, 9), "0.600000,");
  EXPECT_EQ(line.back(), ',');  // fault over at 0.6
  CsvTable table;
  ASSERT_TRUE(ParseCsvTable(truth, "truth", &table).ok());
  EXPECT_EQ(table.rows.size(), 366u);
  EXPECT_EQ(table.rows[2][4], "T3");
  // The readings parse back with the project's parser, the dropout as NaN.
  const std::string readings = SimulatedReadingsCsv(layout, run, false);
  std::istringstream rl(readings);
  std::getline(rl, line);
  ReadingsParser parser;
  ASSERT_TRUE(parser.Init(line, layout, "readings").ok());
  int n = 0;
  while (std::getline(rl, line)) {
    double t;
    Eigen::VectorXd r;
    ASSERT_TRUE(parser.Parse(line, n + 2, &t, &r).ok()) << line;
    EXPECT_EQ(std::isnan(r[2]), n == 2) << n;
    if (n == 100) {
      EXPECT_NEAR(r[0], run.samples[100].readings[0], 1e-8);
    }
    ++n;
  }
  EXPECT_EQ(n, 366);
}

TEST(Simulator, HeldReadingsSaySoInTheirColumns) {
  // FORMATS.md: a tool that writes held readings says so in its output. A
  // hold of 1/rate is a delay of 1/(2 rate) and a jitter of 1/(rate sqrt 12)
  // (age uniform over the period); a latency of 1/rate a delay of 1/rate.
  const Layout layout = testing_util::NominalLayout();
  SimulationOptions options;
  options.rate_hz = 4.0;
  SimulationResult run = RunManeuver(layout, "advance", options);
  EXPECT_DOUBLE_EQ(run.reading_delay_s, 0.125);
  EXPECT_DOUBLE_EQ(run.reading_time_jitter_s, 0.25 / std::sqrt(12.0));
  std::string csv = SimulatedReadingsCsv(layout, run, false);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,T1,T2,T3,T4,reading_delay_s,reading_time_jitter_s");
  const std::string row1 = csv.substr(csv.find('\n') + 1, csv.find('\n', csv.find('\n') + 1));
  EXPECT_NE(row1.find(",0.125,0.0721688\n"), std::string::npos) << row1;
  options.errors.sampling = SamplingError::kLatency;
  run = RunManeuver(layout, "advance", options);
  EXPECT_DOUBLE_EQ(run.reading_delay_s, 0.25);
  EXPECT_EQ(run.reading_time_jitter_s, 0.0);
  options.errors.sampling = SamplingError::kNone;
  run = RunManeuver(layout, "advance", options);
  csv = SimulatedReadingsCsv(layout, run, false);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t,T1,T2,T3,T4");
}

TEST(Trajectory, MachineLimitsAreChecked) {
  // SCENARIO.md's maneuvers are at the limits exactly (their duration is the
  // shortest that keeps both): accepted.
  for (const char* name : {"advance", "crosscut"}) {
    Maneuver m;
    ASSERT_TRUE(Maneuver::Reference(name, &m));
    const Trajectory t = Trajectory::FromManeuver(m);
    EXPECT_TRUE(CheckMachineLimits(t, LengthUnit::kFeet).ok()) << name;
  }
  Maneuver advance;
  Maneuver::Reference("advance", &advance);
  EXPECT_NEAR(Trajectory::FromManeuver(advance).Peak().speed, 0.54, 1e-12);
  // A table: 10 ft in 2 s between its second and third rows.
  Trajectory fast;
  ASSERT_TRUE(Trajectory::FromSamples({0, 1, 3},
                                      {Pose2(0, 0, 0), Pose2(0.5, 0, 0), Pose2(10.5, 0, 0)}, &fast)
                  .ok());
  EXPECT_DOUBLE_EQ(fast.Peak().speed, 5.0);
  EXPECT_DOUBLE_EQ(fast.Peak().speed_t, 1.0);
  Status s = CheckMachineLimits(fast, LengthUnit::kFeet);
  EXPECT_EQ(s.message(),
            "the machine would move at 5 ft/s (from t = 1.00 s), beyond its speed limit of 0.54 "
            "ft/s");
  // In metres the same table is 5 m/s against 0.1646 m/s.
  s = CheckMachineLimits(fast, LengthUnit::kMeters);
  EXPECT_NE(s.message().find("limit of 0.1646 m/s"), std::string::npos) << s.message();
  // 0.5 ft/s passes; 3.3 deg/s does not (limit 3.23).
  Trajectory slow, turning;
  ASSERT_TRUE(Trajectory::FromSamples({0, 2}, {Pose2(0, 0, 0), Pose2(1, 0, 0)}, &slow).ok());
  EXPECT_TRUE(CheckMachineLimits(slow, LengthUnit::kFeet).ok());
  ASSERT_TRUE(
      Trajectory::FromSamples({0, 10}, {Pose2(0, 0, 0), Pose2(0, 0, DegToRad(33))}, &turning).ok());
  s = CheckMachineLimits(turning, LengthUnit::kFeet);
  EXPECT_NE(s.message().find("turn at 3.3 deg/s"), std::string::npos) << s.message();
}

TEST(Trajectory, InterpolatesPoseTablesTheShortWay) {
  Trajectory t;
  ASSERT_TRUE(Trajectory::FromSamples({0.0, 2.0},
                                      {Pose2(0, 0, DegToRad(170)), Pose2(4, 2, DegToRad(-170))}, &t)
                  .ok());
  const Pose2 mid = t.PoseAt(1.0);
  EXPECT_NEAR(mid.x, 2.0, 1e-12);
  EXPECT_NEAR(mid.y, 1.0, 1e-12);
  EXPECT_NEAR(std::abs(RadToDeg(WrapAngle(mid.heading_rad))), 180.0, 1e-9);
  EXPECT_NEAR(t.PoseAt(-5).x, 0.0, 1e-12);
  EXPECT_NEAR(t.PoseAt(9).x, 4.0, 1e-12);
  EXPECT_EQ(t.SampleTimes(5.0).size(), 11u);
  EXPECT_FALSE(Trajectory::FromSamples({0.0, 0.0}, {Pose2(), Pose2()}, &t).ok());
  EXPECT_FALSE(Trajectory::FromSamples({0.0, 1.0}, {Pose2(), Pose2(NAN, 0, 0)}, &t).ok());
  EXPECT_FALSE(Trajectory::FromSamples({}, {}, &t).ok());
}

}  // namespace
}  // namespace wirepose
