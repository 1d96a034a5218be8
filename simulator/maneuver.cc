#include "simulator/maneuver.h"

#include <algorithm>
#include <cmath>

namespace wirepose {

Maneuver Maneuver::Smoothstep(const std::string& name, const Pose2& start, const Pose2& end,
                              const MachineLimits& limits) {
  Maneuver m;
  m.name_ = name;
  m.start_ = start;
  m.end_ = end;
  const double distance = std::hypot(end.x - start.x, end.y - start.y);
  const double turn_deg = std::abs(RadToDeg(end.heading_rad - start.heading_rad));
  m.duration_ = 1.5 * std::max(distance / limits.max_speed, turn_deg / limits.max_turn_rate_deg_s);
  return m;
}

bool Maneuver::Reference(const std::string& name, Maneuver* maneuver, const MachineLimits& limits) {
  if (name == "advance") {
    *maneuver = Smoothstep(name, Pose2(10, 0, 0), Pose2(50, 0, 0), limits);
    return true;
  }
  if (name == "crosscut") {
    *maneuver = Smoothstep(name, Pose2(14, 0, 0), Pose2(40, -4, DegToRad(90)), limits);
    return true;
  }
  return false;
}

Maneuver Maneuver::InUnits(LengthUnit units) const {
  if (units == LengthUnit::kFeet) return *this;
  const double units_per_ft = 0.3048 / MetersPerUnit(units);
  Maneuver m = *this;
  m.start_ = Pose2(start_.x * units_per_ft, start_.y * units_per_ft, start_.heading_rad);
  m.end_ = Pose2(end_.x * units_per_ft, end_.y * units_per_ft, end_.heading_rad);
  return m;
}

Pose2 Maneuver::PoseAt(double t) const {
  const double u = duration_ > 0 ? std::clamp(t / duration_, 0.0, 1.0) : 1.0;
  const double s = u * u * (3.0 - 2.0 * u);
  return Pose2(start_.x + s * (end_.x - start_.x), start_.y + s * (end_.y - start_.y),
               start_.heading_rad + s * (end_.heading_rad - start_.heading_rad));
}

Eigen::Vector3d Maneuver::RateAt(double t) const {
  if (duration_ <= 0 || t < 0 || t > duration_) return Eigen::Vector3d::Zero();
  const double u = t / duration_;
  const double ds_dt = 6.0 * u * (1.0 - u) / duration_;
  return ds_dt * (end_.ToVector() - start_.ToVector());
}

std::vector<double> Maneuver::SampleTimes(double rate_hz) const {
  std::vector<double> times;
  if (!(rate_hz > 0)) return times;
  const long n = static_cast<long>(std::floor(duration_ * rate_hz + 1e-9));
  for (long k = 0; k <= n; ++k) times.push_back(k / rate_hz);
  return times;
}

}  // namespace wirepose
