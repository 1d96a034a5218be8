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
  }
  return "?";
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
