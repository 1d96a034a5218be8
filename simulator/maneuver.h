// Maneuver: a reference trajectory of the machine-frame origin over time.
//
// SCENARIO.md: between a start and an end pose, position and heading follow
// the smoothstep s(u) = 3u^2 - 2u^3, over the shortest duration that keeps both
// speed limits; the smoothstep's peak rate is 1.5 times its mean, so
//   duration = 1.5 * max(distance / v_max, |heading change| / omega_max).
// Maneuver also gives the pose's time derivative (for the sample-rate error and
// for tests of motion models).
#ifndef WIREPOSE_SIMULATOR_MANEUVER_H_
#define WIREPOSE_SIMULATOR_MANEUVER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

struct MachineLimits {
  double max_speed = 0.54;            // ft/s, Joy 16CM (SCENARIO.md)
  double max_turn_rate_deg_s = 3.23;  // deg/s
};

class Maneuver {
 public:
  // Smoothstep from `start` to `end` (heading change taken as end - start,
  // not wrapped, so a 90 deg turn is 90 deg).
  static Maneuver Smoothstep(const std::string& name, const Pose2& start, const Pose2& end,
                             const MachineLimits& limits = {});
  // SCENARIO.md: "advance" (10,0,0) -> (50,0,0); "crosscut" (14,0,0) ->
  // (40,-4,90 deg). Returns false for another name.
  static bool Reference(const std::string& name, Maneuver* maneuver,
                        const MachineLimits& limits = {});

  // A Maneuver's positions are in feet (SCENARIO.md; the limits are ft/s).
  // The same motion, same duration and times, with positions in `units`;
  // apply once, to a maneuver in feet.
  Maneuver InUnits(LengthUnit units) const;

  const std::string& name() const { return name_; }
  double duration() const { return duration_; }
  // Pose at time t (clamped to [0, duration]).
  Pose2 PoseAt(double t) const;
  // d pose / dt at time t: (x_dot, y_dot, heading_rate_rad_s).
  Eigen::Vector3d RateAt(double t) const;
  // Sample times 0, 1/rate, ..., up to and including the last one <= duration.
  std::vector<double> SampleTimes(double rate_hz) const;

 private:
  std::string name_;
  Pose2 start_, end_;
  double duration_ = 0.0;
};

}  // namespace wirepose

#endif  // WIREPOSE_SIMULATOR_MANEUVER_H_
