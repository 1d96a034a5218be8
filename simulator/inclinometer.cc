#include "simulator/inclinometer.h"

#include <cmath>
#include <string>

#include "common/text_format.h"

namespace wirepose {
namespace {

Status CheckRange(double v, double lo, double hi, const std::string& name) {
  if (!std::isfinite(v) || !(v >= lo && v <= hi)) {
    return InvalidArgument("inclinometer: " + name + " = " + Significant(v, 6) + ": expected " +
                           Significant(lo, 6) + " to " + Significant(hi, 6));
  }
  return Status::Ok();
}

}  // namespace

Status InclinometerModel::Validate() const {
  Status s;
  if (!(s = CheckRange(sigma_deg, 0.0, 10.0, "sigma_deg")).ok()) return s;
  if (!(s = CheckRange(lag_s, 0.0, 1e4, "lag_s")).ok()) return s;
  if (!(s = CheckRange(roll_offset_deg, -45.0, 45.0, "roll_offset_deg")).ok()) return s;
  if (!(s = CheckRange(pitch_offset_deg, -45.0, 45.0, "pitch_offset_deg")).ok()) return s;
  if (!(s = CheckRange(roll_bias_deg, -45.0, 45.0, "roll_bias_deg")).ok()) return s;
  if (!(s = CheckRange(pitch_bias_deg, -45.0, 45.0, "pitch_bias_deg")).ok()) return s;
  return Status::Ok();
}

double InclinometerChannel::Step(Axis* axis, double u, double dt, SimRandom* rng) const {
  const double tau = model_.lag_s;
  const double sigma = model_.sigma_deg;
  if (!started_) {
    axis->u = u;
    axis->y = u;
    axis->noise = sigma * rng->Gaussian();
    return axis->y + axis->noise;
  }
  if (!(dt > 0)) {  // same instant again: the state holds
    return axis->y + axis->noise;
  }
  if (tau == 0.0) {
    axis->y = u;
    axis->noise = sigma * rng->Gaussian();
  } else {
    const double a = std::exp(-dt / tau);
    const double slope = (u - axis->u) / dt;
    axis->y = u - tau * slope + a * (axis->y - axis->u + tau * slope);
    axis->noise = a * axis->noise + sigma * std::sqrt(1.0 - a * a) * rng->Gaussian();
  }
  axis->u = u;
  return axis->y + axis->noise;
}

InclinometerOutput InclinometerChannel::Measure(double t, double roll_deg, double pitch_deg,
                                                SimRandom* rng) {
  const double dt = started_ ? t - t_ : 0.0;
  InclinometerOutput out;
  out.roll_deg = Step(&roll_, roll_deg, dt, rng) + model_.roll_offset_deg + model_.roll_bias_deg;
  out.pitch_deg =
      Step(&pitch_, pitch_deg, dt, rng) + model_.pitch_offset_deg + model_.pitch_bias_deg;
  if (!started_ || dt > 0) t_ = t;
  started_ = true;
  return out;
}

}  // namespace wirepose
