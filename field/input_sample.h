// InputSample: one set of readings as an input stream delivers it, and the
// clocks it is stamped with.
//
// Two clocks (SessionClock): ages and timeouts use the monotonic clock
// (CLOCK_MONOTONIC, never steps); the times written into logs, poses and
// messages are session time: the wall clock (Unix seconds) read once when the
// daemon starts, advanced by the monotonic clock, so it never goes backwards
// when NTP steps the wall clock and stays comparable with other systems'
// timestamps to within the drift since the start.
//
// Each channel carries the A/D module's verdict (ChannelHealth): anything but
// kOk makes that reading missing (NaN) for the estimator, and the outputs
// name the reason ("burnout") instead of the estimator's plain "missing".
#ifndef WIREPOSE_FIELD_INPUT_SAMPLE_H_
#define WIREPOSE_FIELD_INPUT_SAMPLE_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "estimator/pose_estimator.h"

namespace wirepose {
namespace field {

enum class ChannelHealth : uint8_t {
  kOk = 0,
  kBurnout = 1,     // status register 1: open circuit / burnout
  kOverRange = 2,   // status register 2
  kUnderRange = 3,  // status register 3
  kBadStatus,       // status register holds an undefined code
  kBadValue,        // the value is not a finite number (float32 NaN / inf)
  kNoData,          // the field is empty in a replayed file (or no channel is read)
  // An inclinometer axis reads beyond +/-45 deg (the estimator's limit): the
  // value is kept, so the estimator's message names it, and the machine is
  // taken as level.
  kBeyondLimit,
};
// "ok", "burnout", "over_range", "under_range", "bad_status", "bad_value",
// "no_data", "beyond_limit".
const char* ChannelHealthName(ChannelHealth h);

// One inclinometer axis of a sample (roll_deg or pitch_deg).
struct AttitudeChannelSample {
  // Degrees as the sensor reads them; NaN = missing (a status register not 0,
  // a non-finite value, no data). Beyond +/-45 deg it is kept, with
  // health kBeyondLimit.
  double value = std::numeric_limits<double>::quiet_NaN();
  double raw = std::numeric_limits<double>::quiet_NaN();  // register value / file value
  ChannelHealth health = ChannelHealth::kNoData;
  uint16_t status_code = 0;  // the status register (0 if none)
};

struct InputSample {
  uint32_t sequence = 0;     // 1, 2, ... per sample delivered in this session
  double t = 0.0;            // session time the readings were taken (s)
  double t_received = 0.0;   // session time they arrived (s)
  int64_t taken_ns = 0;      // monotonic time of t (ns)
  int64_t received_ns = 0;   // monotonic time of t_received (ns)
  Eigen::VectorXd readings;  // layout units, layout order, NaN = missing
  Eigen::VectorXd raw;       // per transducer: the register value as decoded (counts) / file value
  std::vector<ChannelHealth> health;  // per transducer
  std::vector<uint16_t> status_code;  // per transducer: the status register (0 if none)
  // The layout declares an inclinometer: `attitude` holds this sample's roll
  // and pitch, read in the same poll (or file row) as the cables; never a
  // value of an earlier sample.
  bool has_attitude = false;
  AttitudeChannelSample attitude[2];  // roll_deg, pitch_deg
  // What the estimator gets (NaN, NaN without an inclinometer).
  AttitudeReading EstimatorAttitude() const {
    AttitudeReading a;
    if (has_attitude) {
      a.roll_deg = attitude[0].value;
      a.pitch_deg = attitude[1].value;
    }
    return a;
  }
  // "" when both axes are usable; else why not, per axis ("roll_deg burnout
  // (status register 1)"), joined by "; ". Empty without an inclinometer.
  std::string AttitudeProblem() const;
};

// Monotonic time (ns) and the session clock anchored to the wall clock.
class SessionClock {
 public:
  SessionClock();  // anchors now
  static int64_t MonotonicNs();
  // Session seconds at monotonic time `ns`.
  double SessionTime(int64_t ns) const {
    return wall_at_start_s_ + 1e-9 * static_cast<double>(ns - mono_at_start_ns_);
  }
  double Now() const { return SessionTime(MonotonicNs()); }

 private:
  double wall_at_start_s_;
  int64_t mono_at_start_ns_;
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_INPUT_SAMPLE_H_
