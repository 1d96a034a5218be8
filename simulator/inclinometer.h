// Inclinometer: the simulated roll and pitch sensor of a machine on a seam
// (SCENARIO.md "Seam (3-D)": 1-sigma 0.1 deg, mounting offsets to calibrate;
// FORMATS.md readings columns `roll_deg`, `pitch_deg`).
//
// Per axis, for a sample whose readings are of the machine at time t (the
// transducers' sampling instant, simulator.h):
//   reading(t) = y(t) + n(t) + mounting offset + bias
// - y is the true attitude (degrees) through a first-order lag of time
//   constant lag_s, tau dy/dt = attitude - y; the attitude is taken as linear
//   between consecutive samples, for which the update is exact:
//     y2 = u2 - tau s + a (y1 - u1 + tau s),  a = exp(-dt / tau),
//     s = (u2 - u1) / dt;
//   y starts settled (y = attitude at the first sample). lag_s = 0: y = u.
// - n is white noise through the same lag, scaled so that its stationary
//   1-sigma is sigma_deg (the figure a data sheet or the layout's
//   `inclinometer.sigma_deg` states for the reading): an Ornstein-Uhlenbeck
//   process, exact for any dt,
//     n2 = a n1 + sigma sqrt(1 - a^2) w,  w ~ N(0, 1),  n at start ~ N(0, sigma^2);
//   with lag_s = 0 it is white, N(0, sigma^2) per sample.
// - mounting offset (per axis) and bias (per axis) are constants: the offset
//   is the sensor's misalignment on the body (what calibration estimates), the
//   bias the sensor's own zero error. Positive values read high.
//
//   InclinometerModel model;  model.enabled = true;  model.lag_s = 0.5;
//   InclinometerChannel channel(model);            // one run
//   InclinometerOutput out = channel.Measure(t, roll_deg, pitch_deg, &rng);
#ifndef WIREPOSE_SIMULATOR_INCLINOMETER_H_
#define WIREPOSE_SIMULATOR_INCLINOMETER_H_

#include "common/status.h"
#include "simulator/sensor_model.h"

namespace wirepose {

struct InclinometerModel {
  bool enabled = false;          // write roll_deg, pitch_deg readings
  double sigma_deg = 0.1;        // 1-sigma noise of a reading (SCENARIO.md)
  double lag_s = 0.0;            // first-order lag time constant; 0 = none
  double roll_offset_deg = 0.0;  // mounting offsets
  double pitch_offset_deg = 0.0;
  double roll_bias_deg = 0.0;  // constant sensor biases
  double pitch_bias_deg = 0.0;
  // kInvalidArgument for a NaN or infinite number, sigma or lag < 0 (or
  // beyond 10 deg, 1e4 s), an offset or bias beyond +-45 deg.
  Status Validate() const;
};

struct InclinometerOutput {
  double roll_deg = 0.0;
  double pitch_deg = 0.0;
};

// One run of one inclinometer (both axes); the state is the lag's and the
// noise's. Measure in order of increasing t (a t not after the previous one
// is taken as dt = 0: the state is kept, fresh noise is not drawn).
class InclinometerChannel {
 public:
  explicit InclinometerChannel(const InclinometerModel& model) : model_(model) {}
  // True attitude (degrees) at t; noise from `rng`.
  InclinometerOutput Measure(double t, double roll_deg, double pitch_deg, SimRandom* rng);

 private:
  struct Axis {
    double u = 0.0;      // last input
    double y = 0.0;      // lagged attitude
    double noise = 0.0;  // lagged noise
  };
  double Step(Axis* axis, double u, double dt, SimRandom* rng) const;

  InclinometerModel model_;
  bool started_ = false;
  double t_ = 0.0;
  Axis roll_, pitch_;
};

}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_INCLINOMETER_H_
