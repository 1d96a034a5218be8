// Simulator: synthetic draw-wire runs with the IC 9254 error budget and
// injected faults, the test bed of the estimator, calibration and error
// analysis.
//
// Given a layout, a trajectory (a reference Maneuver of SCENARIO.md, or a
// table of true poses), sample times, an error model (sensor_model.h), a fault
// list (fault_model.h) and a seed, Simulate returns per sample: the time, the
// true pose at that time, the readings (layout units), the A/D volts, and the
// transducers whose fault is active. The same inputs and seed give the same
// output on every platform.
//
//   Maneuver m;  Maneuver::Reference("advance", &m);
//   SimulationOptions options;                       // paper's error model
//   options.seed = 7;
//   options.faults.push_back({FaultKind::kStuck, 1, 10.0});
//   SimulationResult run;
//   Status s = Simulate(layout, Trajectory::FromManeuver(m), m.SampleTimes(5.0),
//                       options, &run);
//
// The sample-rate error: with SamplingError kHold / kLatency the readings of a
// sample stamped t are those of the machine at t - age (age in [0, 1/rate_hz));
// the truth is the machine at t. See sensor_model.h for the derivation of the
// paper's 0.1 ft / 0.6 deg.
//
// On a seam that is not flat (SimulationOptions::seam, seam.h) the trajectory
// gives x, y and heading and the floor under the machine's footprint gives z,
// roll and pitch: each sample's full truth is `truth3` (Pose3), and the
// readings are the 3-D cable model's (PredictReadings3) at the pose of the
// reading instant. With an inclinometer (SimulationOptions::inclinometer,
// inclinometer.h) each sample also carries roll and pitch readings, taken at
// the transducers' instant t - age. On a flat floor every number is what the
// planar model gives, bit for bit.
#ifndef WIREPOSE_SIMULATOR_SIMULATOR_H_
#define WIREPOSE_SIMULATOR_SIMULATOR_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"
#include "simulator/fault_model.h"
#include "simulator/inclinometer.h"
#include "simulator/maneuver.h"
#include "simulator/seam.h"
#include "simulator/sensor_model.h"

namespace wirepose {

// A true trajectory: a Maneuver, or poses at increasing times interpolated
// linearly (heading unwrapped between samples), held constant outside.
class Trajectory {
 public:
  static Trajectory FromManeuver(const Maneuver& maneuver);
  // Fails when the times do not increase strictly or a value is not finite.
  static Status FromSamples(const std::vector<double>& times, const std::vector<Pose2>& poses,
                            Trajectory* trajectory);
  // Reads a poses / truth CSV (columns t, x, y, heading_deg by name).
  static Status FromPosesCsv(const std::string& path, Trajectory* trajectory);

  Pose2 PoseAt(double t) const;
  double start_time() const;
  double end_time() const;
  // start, start + 1/rate, ... up to and including the last <= end.
  std::vector<double> SampleTimes(double rate_hz) const;

  // The fastest motion along the trajectory: a Maneuver's smoothstep peak
  // (1.5 times its mean rate), or the largest rate between consecutive poses
  // of a table (linear interpolation). Speed in the poses' length unit per
  // second, turn rate in deg/s, each with the time where it happens.
  struct PeakRates {
    double speed = 0.0, speed_t = 0.0;
    double turn_rate_deg_s = 0.0, turn_t = 0.0;
  };
  PeakRates Peak() const;

 private:
  bool is_maneuver_ = false;
  Maneuver maneuver_;
  std::vector<double> times_;
  std::vector<Pose2> poses_;
};

struct SimulationOptions {
  // Error sources; SensorErrorModel::None() for exact readings.
  SensorErrorModel errors = SensorErrorModel::Paper();
  std::vector<Fault> faults;
  uint64_t seed = 1;
  // The pose update rate of the sample-rate error (and of nothing else: the
  // sample times are given to Simulate).
  double rate_hz = 5.0;
  // The floor the machine drives on (seam.h): flat (planar truth) by default.
  SeamOptions seam;
  // Roll and pitch readings (inclinometer.h): off by default. Their noise
  // comes from a random stream of its own (derived from `seed`), so switching
  // the inclinometer on or off leaves the transducer readings unchanged.
  InclinometerModel inclinometer;
};

struct SimulatedSample {
  double t = 0.0;
  Pose2 truth;                 // the machine at t (x, y, heading)
  Pose3 truth3;                // the machine at t, full pose (planar on a flat floor)
  double reading_age_s = 0.0;  // the readings are of the machine at t - age
  Eigen::VectorXd readings;    // layout units; NaN = missing
  Eigen::VectorXd volts;       // A/D output; NaN = missing
  std::vector<int> faulty;     // transducers with an active fault
  // Ids of `faulty` joined by ';' (the truth CSV's `fault` column).
  std::string fault;
  // Inclinometer readings (degrees; NaN without an inclinometer).
  double roll_reading_deg = std::numeric_limits<double>::quiet_NaN();
  double pitch_reading_deg = std::numeric_limits<double>::quiet_NaN();
};

struct SimulationResult {
  std::vector<SimulatedSample> samples;
  // How the readings were sampled, as the estimator's options of the same
  // names describe it (pose_estimator.h): a hold of 1/rate is delay 1/(2 rate),
  // jitter 1/(rate sqrt 12); a latency of 1/rate is delay 1/rate. Both 0 for
  // readings taken at their row time (SamplingError::kNone).
  double reading_delay_s = 0.0;
  double reading_time_jitter_s = 0.0;
  // The floor was not flat: the truth CSV carries z, roll_deg, pitch_deg.
  bool seam = false;
  // The samples carry inclinometer readings: the readings CSV has roll_deg,
  // pitch_deg.
  bool inclinometer = false;
};

// A trajectory the machine cannot drive: its peak speed or turn rate above
// `limits` (MachineLimits: ft/s, converted to `units`) by more than 0.1 pct
// (kInvalidArgument, naming the rate, the limit and the time); Ok otherwise.
Status CheckMachineLimits(const Trajectory& trajectory, LengthUnit units,
                          const MachineLimits& limits = {});

// Fails (kInvalidArgument) on a bad layout, rate, fault, sample time, seam
// or inclinometer model, or a pose on the seam rolled or pitched beyond
// 45 deg.
Status Simulate(const Layout& layout, const Trajectory& trajectory,
                const std::vector<double>& sample_times, const SimulationOptions& options,
                SimulationResult* result);

// CSV text as in FORMATS.md: readings `t,<ids>` (volts instead of layout units
// when `volts`), and truth `t,x,y,heading_deg,fault`. With an inclinometer the
// readings gain `roll_deg,pitch_deg` right after the ids. Readings that were
// sampled and held (or taken with a latency) say so, as FORMATS.md asks: the
// columns `reading_delay_s,reading_time_jitter_s` (docs/formats.md) follow
// (after the inclinometer's, when present) with the result's values on every
// row; wirepose_estimate applies them. On a seam (result.seam) the truth
// gains `z,roll_deg,pitch_deg` after `fault`. Readers match columns by name.
std::string SimulatedReadingsCsv(const Layout& layout, const SimulationResult& result, bool volts);
std::string SimulatedTruthCsv(const SimulationResult& result);

}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_SIMULATOR_H_
