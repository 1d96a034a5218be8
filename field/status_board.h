// StatusBoard: what the daemon knows about itself right now, for the status
// page, the MQTT input state and the shutdown summary.
//
// The input thread writes every sample and pose (OnSample) and every input
// event; readers (the HTTP threads, the watchdog) take a consistent copy as
// JSON (Json) under the same mutex. The board also keeps:
//   - the last events ("alarms"): pose status changes with the estimator's
//     message, a transducer left out or taken back with its reason (the A/D
//     module's, e.g. "burnout", when it flagged the channel), the attitude
//     taken as level (with the inclinometer axis's A/D verdict) or measured
//     again (a layout with an inclinometer), input lost /
//     back / stale, output problems; newest first, status_page.alarms_kept;
//   - the latency of every sample from the A/D answer to the PLC registers
//     updated, in a 1 us histogram (0-20 ms, then an overflow count), whose
//     percentiles the page and the benchmark read.
// InputState is computed at the moment of asking: "starting" before the
// first sample, "stale" when the last one was taken more than stale_after_ms
// ago, else "ok".
#ifndef WIREPOSE_FIELD_STATUS_BOARD_H_
#define WIREPOSE_FIELD_STATUS_BOARD_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "estimator/pose_estimator.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"
#include "field/input_stream.h"

namespace wirepose {
namespace field {

class LatencyHistogram {
 public:
  static constexpr int kBuckets = 20000;  // 1 us each
  void Add(int64_t ns);
  uint64_t count() const { return count_; }
  // The smallest bucket bound (us) below which at least fraction q of the
  // samples fall; the overflow counts as +inf. NaN without samples.
  double QuantileUs(double q) const;
  double MaxUs() const { return max_ns_ / 1000.0; }

 private:
  std::vector<uint32_t> buckets_ = std::vector<uint32_t>(kBuckets, 0);
  uint64_t overflow_ = 0;
  uint64_t count_ = 0;
  int64_t max_ns_ = 0;
};

class StatusBoard {
 public:
  StatusBoard(const DaemonConfig& config, const SessionClock* clock);

  // Input thread: one sample, its pose, and its latency (A/D answer -> PLC).
  void OnSample(const InputSample& sample, const PoseReport& report, int64_t latency_ns);
  void OnInputEvent(const InputEvent& event);
  // Any thread.
  void AddEvent(const std::string& text);
  // "starting", "ok", "stale" at monotonic time now_ns.
  std::string InputState(int64_t now_ns) const;
  // The page's data at now_ns; `outputs` (if set) adds the outputs' counters.
  nlohmann::json Json(int64_t now_ns) const;
  void set_outputs(std::function<nlohmann::json()> outputs) { outputs_ = std::move(outputs); }

  struct Summary {
    uint64_t samples = 0;
    uint64_t by_status[4] = {0, 0, 0, 0};  // ok, excluded, alarm, invalid
    uint64_t latency_count = 0;
    double latency_p50_us = 0, latency_p99_us = 0, latency_max_us = 0;
  };
  Summary summary() const;

 private:
  void AddEventLocked(double t, const std::string& text);

  const DaemonConfig& config_;
  const SessionClock* clock_;
  nlohmann::json layout_json_;  // static
  std::function<nlohmann::json()> outputs_;
  mutable std::mutex mutex_;
  // Guarded by mutex_:
  bool have_sample_ = false;
  InputSample sample_;
  PoseReport report_;
  std::vector<std::string> reasons_;  // per transducer, the last reason shown ("" = used)
  std::string attitude_state_;        // the last attitude source shown, with its reason
  PoseStatus last_status_ = PoseStatus::kOk;
  bool have_status_ = false;
  std::deque<std::pair<double, std::string>> events_;
  LatencyHistogram latency_;
  uint64_t by_status_[4] = {0, 0, 0, 0};
  uint64_t input_failures_ = 0;
  std::string input_error_;
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_STATUS_BOARD_H_
