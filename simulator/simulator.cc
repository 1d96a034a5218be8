#include "simulator/simulator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "io/readings_csv.h"

namespace wirepose {
namespace {

// A truth number: 12 significant digits (%.12g), empty for NaN.
std::string FormatNumber(double v, int precision = 10) {
  return std::isnan(v) ? std::string() : Significant(v, precision);
}

}  // namespace

Trajectory Trajectory::FromManeuver(const Maneuver& maneuver) {
  Trajectory t;
  t.is_maneuver_ = true;
  t.maneuver_ = maneuver;
  return t;
}

Status Trajectory::FromSamples(const std::vector<double>& times, const std::vector<Pose2>& poses,
                               Trajectory* trajectory) {
  if (times.size() != poses.size()) {
    return InvalidArgument("trajectory: times and poses differ in number");
  }
  if (times.empty()) return InvalidArgument("trajectory: no poses");
  Trajectory t;
  for (size_t i = 0; i < times.size(); ++i) {
    const Pose2& p = poses[i];
    if (!std::isfinite(times[i]) || !std::isfinite(p.x) || !std::isfinite(p.y) ||
        !std::isfinite(p.heading_rad)) {
      return InvalidArgument("trajectory: pose " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(times[i] > times[i - 1])) {
      return InvalidArgument("trajectory: times must increase (pose " + std::to_string(i) + ")");
    }
    Pose2 q = p;
    if (i > 0) {
      // Unwrap so that interpolation turns the short way.
      const double prev = t.poses_.back().heading_rad;
      q.heading_rad = prev + WrapAngle(p.heading_rad - prev);
    }
    t.times_.push_back(times[i]);
    t.poses_.push_back(q);
  }
  *trajectory = t;
  return Status::Ok();
}

Status Trajectory::FromPosesCsv(const std::string& path, Trajectory* trajectory) {
  CsvTable table;
  Status s = ReadCsvTable(path, &table);
  if (!s.ok()) return s;
  std::vector<int> col;
  s = table.RequireColumns({"t", "x", "y", "heading_deg"}, &col);
  if (!s.ok()) return s;
  std::vector<double> times;
  std::vector<Pose2> poses;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    double v[4];
    for (int k = 0; k < 4; ++k) {
      s = table.GetDouble(static_cast<int>(r), col[k], &v[k]);
      if (!s.ok()) return s;
      if (!std::isfinite(v[k])) {
        return InvalidArgument(path + ": line " + std::to_string(table.line_numbers[r]) + ": " +
                               table.columns[col[k]] + " must be finite");
      }
    }
    if (!times.empty() && !(v[0] > times.back())) {
      return InvalidArgument(path + ": line " + std::to_string(table.line_numbers[r]) +
                             ": t must increase");
    }
    times.push_back(v[0]);
    poses.emplace_back(v[1], v[2], DegToRad(v[3]));
  }
  if (times.empty()) return InvalidArgument(path + ": no poses");
  s = FromSamples(times, poses, trajectory);
  if (!s.ok()) return InvalidArgument(path + ": " + s.message());
  return Status::Ok();
}

double Trajectory::start_time() const { return is_maneuver_ ? 0.0 : times_.front(); }
double Trajectory::end_time() const { return is_maneuver_ ? maneuver_.duration() : times_.back(); }

Pose2 Trajectory::PoseAt(double t) const {
  if (is_maneuver_) return maneuver_.PoseAt(t);
  if (t <= times_.front()) return poses_.front();
  if (t >= times_.back()) return poses_.back();
  const size_t i =
      std::upper_bound(times_.begin(), times_.end(), t) - times_.begin();  // times_[i] > t
  const double w = (t - times_[i - 1]) / (times_[i] - times_[i - 1]);
  const Eigen::Vector3d a = poses_[i - 1].ToVector(), b = poses_[i].ToVector();
  return Pose2::FromVector(a + w * (b - a));
}

std::vector<double> Trajectory::SampleTimes(double rate_hz) const {
  if (is_maneuver_) return maneuver_.SampleTimes(rate_hz);
  std::vector<double> times;
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) return times;
  const double t0 = start_time(), span = end_time() - t0;
  const long n = static_cast<long>(std::floor(span * rate_hz + 1e-9));
  for (long k = 0; k <= n; ++k) times.push_back(t0 + k / rate_hz);
  return times;
}

Trajectory::PeakRates Trajectory::Peak() const {
  PeakRates peak;
  if (is_maneuver_) {
    const double d = maneuver_.duration();
    if (!(d > 0)) return peak;
    const Pose2 a = maneuver_.PoseAt(0), b = maneuver_.PoseAt(d);
    // s(u) = 3u^2 - 2u^3 peaks at u = 1/2 with ds/dt = 1.5 / duration.
    peak.speed = 1.5 * std::hypot(b.x - a.x, b.y - a.y) / d;
    peak.turn_rate_deg_s = 1.5 * std::abs(RadToDeg(b.heading_rad - a.heading_rad)) / d;
    peak.speed_t = peak.turn_t = d / 2;
    return peak;
  }
  for (size_t i = 1; i < times_.size(); ++i) {
    const double dt = times_[i] - times_[i - 1];
    const double v = std::hypot(poses_[i].x - poses_[i - 1].x, poses_[i].y - poses_[i - 1].y) / dt;
    const double w = std::abs(RadToDeg(poses_[i].heading_rad - poses_[i - 1].heading_rad)) / dt;
    if (v > peak.speed) peak.speed = v, peak.speed_t = times_[i - 1];
    if (w > peak.turn_rate_deg_s) peak.turn_rate_deg_s = w, peak.turn_t = times_[i - 1];
  }
  return peak;
}

Status CheckMachineLimits(const Trajectory& trajectory, LengthUnit units,
                          const MachineLimits& limits) {
  const Trajectory::PeakRates peak = trajectory.Peak();
  const std::string u = LengthUnitName(units);
  const double speed_limit = limits.max_speed * 0.3048 / MetersPerUnit(units);
  const double slack = 1.001;
  if (peak.speed > speed_limit * slack) {
    return InvalidArgument("the machine would move at " + Significant(peak.speed, 4) + " " + u +
                           "/s (from t = " + FixedOrNa(peak.speed_t, 2) +
                           " s), beyond its speed limit of " + Significant(speed_limit, 4) + " " +
                           u + "/s");
  }
  if (peak.turn_rate_deg_s > limits.max_turn_rate_deg_s * slack) {
    return InvalidArgument("the machine would turn at " + Significant(peak.turn_rate_deg_s, 4) +
                           " deg/s (from t = " + FixedOrNa(peak.turn_t, 2) +
                           " s), beyond its turn-rate limit of " +
                           Significant(limits.max_turn_rate_deg_s, 4) + " deg/s");
  }
  return Status::Ok();
}

Status Simulate(const Layout& layout, const Trajectory& trajectory,
                const std::vector<double>& sample_times, const SimulationOptions& options,
                SimulationResult* result) {
  *result = SimulationResult();
  Status s = ValidateLayout(layout, "simulate: layout");
  if (!s.ok()) return s;
  if (options.errors.sampling != SamplingError::kNone &&
      !(options.rate_hz > 0 && std::isfinite(options.rate_hz))) {
    return InvalidArgument("simulate: rate_hz must be a positive number");
  }
  for (size_t i = 0; i < sample_times.size(); ++i) {
    if (!std::isfinite(sample_times[i]) || (i > 0 && !(sample_times[i] > sample_times[i - 1]))) {
      return InvalidArgument("simulate: sample times must be finite and increase (sample " +
                             std::to_string(i) + ")");
    }
  }
  for (const Fault& f : options.faults) {
    s = ValidateFault(f, layout);
    if (!s.ok()) return InvalidArgument("simulate: " + s.message());
  }
  SeamFloor floor;
  s = SeamFloor::Create(options.seam, layout.units, &floor);
  if (!s.ok()) return InvalidArgument("simulate: " + s.message());
  if (options.inclinometer.enabled) {
    s = options.inclinometer.Validate();
    if (!s.ok()) return InvalidArgument("simulate: " + s.message());
  }
  result->seam = !floor.flat();
  result->inclinometer = options.inclinometer.enabled;

  const int n = layout.num_transducers();
  SimRandom rng(options.seed);
  // Static errors first, in transducer order, so a seed fixes them whatever
  // the number of samples.
  std::vector<SensorChannel> channels;
  channels.reserve(n);
  for (int i = 0; i < n; ++i) {
    channels.emplace_back(layout.transducers[i], layout.units, i, options.errors, &rng);
  }
  const double period_s = options.rate_hz > 0 ? 1.0 / options.rate_hz : 0.0;
  switch (options.errors.sampling) {
    case SamplingError::kNone:
      break;
    case SamplingError::kHold:  // age uniform in [0, period): mean period / 2
      result->reading_delay_s = period_s / 2;
      result->reading_time_jitter_s = period_s / std::sqrt(12.0);
      break;
    case SamplingError::kLatency:
      result->reading_delay_s = period_s;
      break;
  }
  std::vector<double> stuck(options.faults.size(), 0.0);
  std::vector<bool> latched(options.faults.size(), false);
  // The inclinometer's own random stream: the transducers' draws stay as
  // they are whether it is fitted or not.
  SimRandom inclinometer_rng(options.seed ^ 0x5EA3D1A7C11A0B5Eull);
  InclinometerChannel inclinometer(options.inclinometer);

  result->samples.reserve(sample_times.size());
  Eigen::VectorXd travel;
  for (double t : sample_times) {
    SimulatedSample sample;
    sample.t = t;
    sample.truth = trajectory.PoseAt(t);
    sample.truth3 = floor.PoseOn(sample.truth);
    switch (options.errors.sampling) {
      case SamplingError::kNone:
        sample.reading_age_s = 0.0;
        break;
      case SamplingError::kHold:
        sample.reading_age_s = period_s * rng.Uniform01();
        break;
      case SamplingError::kLatency:
        sample.reading_age_s = period_s;
        break;
    }
    const double t_read = t - sample.reading_age_s;
    const Pose3 read_pose = floor.PoseOn(trajectory.PoseAt(t_read));
    for (const Pose3* p : {static_cast<const Pose3*>(&sample.truth3), &read_pose}) {
      if (!(std::abs(p->roll_rad) <= DegToRad(45.0)) ||
          !(std::abs(p->pitch_rad) <= DegToRad(45.0))) {
        return InvalidArgument("simulate: at t = " + FixedOrNa(t, 3) +
                               " s the floor tilts the "
                               "machine beyond 45 deg (roll " +
                               Significant(RadToDeg(p->roll_rad), 4) + " deg, pitch " +
                               Significant(RadToDeg(p->pitch_rad), 4) + " deg)");
      }
    }
    PredictReadings3(layout, read_pose, &travel);
    if (options.inclinometer.enabled) {
      const InclinometerOutput tilt = inclinometer.Measure(
          t_read, RadToDeg(read_pose.roll_rad), RadToDeg(read_pose.pitch_rad), &inclinometer_rng);
      sample.roll_reading_deg = tilt.roll_deg;
      sample.pitch_reading_deg = tilt.pitch_deg;
    }
    std::vector<bool> is_faulty(n, false);
    for (size_t k = 0; k < options.faults.size(); ++k) {
      const Fault& f = options.faults[k];
      if (!f.ActiveAt(t)) continue;
      if (!latched[k]) {
        stuck[k] = travel[f.transducer];
        latched[k] = true;
      }
      travel[f.transducer] = ApplyFault(f, t, travel[f.transducer], stuck[k]);
      is_faulty[f.transducer] = true;
    }
    sample.readings.resize(n);
    sample.volts.resize(n);
    for (int i = 0; i < n; ++i) {
      const SensorOutput out = channels[i].Measure(travel[i], &rng);
      sample.readings[i] = out.reading;
      sample.volts[i] = out.volts;
      if (is_faulty[i]) {
        sample.faulty.push_back(i);
        if (!sample.fault.empty()) sample.fault += ";";
        sample.fault += layout.transducers[i].id;
      }
    }
    result->samples.push_back(std::move(sample));
  }
  return Status::Ok();
}

std::string SimulatedReadingsCsv(const Layout& layout, const SimulationResult& result, bool volts) {
  const bool held = result.reading_delay_s > 0 || result.reading_time_jitter_s > 0;
  std::string out = ReadingsHeader(layout);
  if (!out.empty() && out.back() == '\n') out.pop_back();
  if (result.inclinometer) out += ",roll_deg,pitch_deg";
  if (held) out += ",reading_delay_s,reading_time_jitter_s";
  out += "\n";
  const std::string sampling = held ? "," + Significant(result.reading_delay_s, 6) + "," +
                                          Significant(result.reading_time_jitter_s, 6)
                                    : "";
  for (const SimulatedSample& s : result.samples) {
    std::string row = ReadingsRow(s.t, volts ? s.volts : s.readings);
    if (!row.empty() && row.back() == '\n') row.pop_back();
    if (result.inclinometer) {
      row +=
          "," + FormatNumber(s.roll_reading_deg, 10) + "," + FormatNumber(s.pitch_reading_deg, 10);
    }
    out += row + sampling + "\n";
  }
  return out;
}

std::string SimulatedTruthCsv(const SimulationResult& result) {
  std::string out =
      result.seam ? "t,x,y,heading_deg,fault,z,roll_deg,pitch_deg\n" : "t,x,y,heading_deg,fault\n";
  for (const SimulatedSample& s : result.samples) {
    char t_text[64];
    std::snprintf(t_text, sizeof(t_text), "%.6f", s.t);  // as in the readings rows
    out += std::string(t_text) + "," + FormatNumber(s.truth.x, 12) + "," +
           FormatNumber(s.truth.y, 12) + "," + FormatNumber(RadToDeg(s.truth.heading_rad), 12) +
           "," + s.fault;
    if (result.seam) {
      out += "," + FormatNumber(s.truth3.z, 12) + "," +
             FormatNumber(RadToDeg(s.truth3.roll_rad), 12) + "," +
             FormatNumber(RadToDeg(s.truth3.pitch_rad), 12);
    }
    out += "\n";
  }
  return out;
}

}  // namespace wirepose
