#include "field/input_sample.h"

#include <time.h>

namespace wirepose {
namespace field {

const char* ChannelHealthName(ChannelHealth h) {
  switch (h) {
    case ChannelHealth::kOk:
      return "ok";
    case ChannelHealth::kBurnout:
      return "burnout";
    case ChannelHealth::kOverRange:
      return "over_range";
    case ChannelHealth::kUnderRange:
      return "under_range";
    case ChannelHealth::kBadStatus:
      return "bad_status";
    case ChannelHealth::kBadValue:
      return "bad_value";
    case ChannelHealth::kNoData:
      return "no_data";
    case ChannelHealth::kBeyondLimit:
      return "beyond_limit";
  }
  return "?";
}

std::string InputSample::AttitudeProblem() const {
  if (!has_attitude) return "";
  std::string problem;
  for (int axis = 0; axis < 2; ++axis) {
    const AttitudeChannelSample& a = attitude[axis];
    if (a.health == ChannelHealth::kOk) continue;
    if (!problem.empty()) problem += "; ";
    problem += std::string(axis == 0 ? "roll_deg " : "pitch_deg ") + ChannelHealthName(a.health);
    if (a.status_code != 0) problem += " (status register " + std::to_string(a.status_code) + ")";
  }
  return problem;
}

SessionClock::SessionClock() {
  timespec wall;
  clock_gettime(CLOCK_REALTIME, &wall);
  mono_at_start_ns_ = MonotonicNs();
  wall_at_start_s_ = static_cast<double>(wall.tv_sec) + 1e-9 * static_cast<double>(wall.tv_nsec);
}

int64_t SessionClock::MonotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace field
}  // namespace wirepose
