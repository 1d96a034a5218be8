#include "field/input_stream.h"

#include <chrono>
#include <cmath>
#include <fstream>

#include "common/csv_table.h"
#include "field/modbus_input.h"
#include "io/readings_csv.h"

namespace wirepose {
namespace field {
namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kStillLostEveryNs = 10000 * kMs;

class ModbusInputStream : public InputStream {
 public:
  ModbusInputStream(const DaemonConfig& config, const SessionClock* clock)
      : config_(config.input), clock_(clock), client_(config.input, config.layout) {}

  Status Open() override {
    if (config_.wait_at_start) return Status::Ok();
    Status s = client_.Connect();
    InputSample probe;
    if (s.ok()) s = client_.Poll(*clock_, &probe);
    return s;
  }

  void Run(SampleSink on_sample, EventSink on_event) override {
    const int64_t period_ns = static_cast<int64_t>(std::llround(1e9 / config_.poll_hz));
    int64_t backoff_ns = config_.reconnect_min_ms * kMs;
    int64_t next_ns = SessionClock::MonotonicNs();
    int64_t last_report_ns = 0;
    int failures = 0;
    uint32_t sequence = 0;
    InputSample sample;
    auto fail = [&](const Status& s) -> bool {
      if (stop_.stopped()) return false;  // the failure is the stop itself
      ++failures;
      const int64_t now = SessionClock::MonotonicNs();
      if (failures == 1) {
        on_event({InputEventKind::kLost, s.message(), failures});
        last_report_ns = now;
      } else if (now - last_report_ns >= kStillLostEveryNs) {
        on_event({InputEventKind::kStillLost, s.message(), failures});
        last_report_ns = now;
      }
      // A single drop is retried at once; a persistent failure backs off.
      if (failures >= 2) {
        if (!stop_.WaitUntil(now + backoff_ns)) return false;
        backoff_ns = std::min<int64_t>(2 * backoff_ns, config_.reconnect_max_ms * kMs);
      }
      return true;
    };
    while (!stop_.stopped()) {
      if (!client_.connected()) {
        const Status s = client_.Connect();
        if (!s.ok()) {
          if (!fail(s)) break;
          continue;
        }
        next_ns = std::max(next_ns, SessionClock::MonotonicNs());
      }
      if (!stop_.WaitUntil(next_ns)) break;
      const Status s = client_.Poll(*clock_, &sample);
      const int64_t now = SessionClock::MonotonicNs();
      next_ns += period_ns;
      if (next_ns <= now) next_ns += ((now - next_ns) / period_ns + 1) * period_ns;
      if (!s.ok()) {
        if (!fail(s)) break;
        continue;
      }
      if (failures > 0) {
        on_event({InputEventKind::kConnected,
                  "A/D module " + config_.host + ":" + std::to_string(config_.port) +
                      " answers again after " + std::to_string(failures) + " failed attempts",
                  0});
        failures = 0;
        backoff_ns = config_.reconnect_min_ms * kMs;
      }
      sample.sequence = ++sequence;
      on_sample(sample);
    }
    client_.Close();
  }

  void Stop() override {
    stop_.Stop();
    client_.Abort();
  }

 private:
  InputConfig config_;
  const SessionClock* clock_;
  ModbusAdClient client_;
};

class FileInputStream : public InputStream {
 public:
  FileInputStream(const DaemonConfig& config, const SessionClock* clock)
      : config_(config.input), layout_(config.layout), clock_(clock) {}

  Status Open() override {
    file_.open(config_.path, std::ios::binary);
    if (!file_) return NotFound("input: " + config_.path + ": cannot open");
    std::string line;
    while (std::getline(file_, line)) {
      ++line_number_;
      if (line_number_ == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      return parser_.Init(line, layout_, config_.path);
    }
    return InvalidArgument("input: " + config_.path + ": empty file: no header line");
  }

  void Run(SampleSink on_sample, EventSink on_event) override {
    const int n = layout_.num_transducers();
    InputSample sample;
    sample.health.assign(n, ChannelHealth::kOk);
    sample.status_code.assign(n, 0);
    Eigen::VectorXd values(n);
    std::string line;
    const int64_t start_ns = SessionClock::MonotonicNs();
    bool have_t0 = false;
    double t0 = 0;
    uint32_t sequence = 0;
    while (!stop_.stopped() && std::getline(file_, line)) {
      ++line_number_;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      double t = 0;
      AttitudeReading attitude;
      const Status s = parser_.Parse(line, line_number_, &t, &values, &attitude);
      if (!s.ok()) {
        on_event({InputEventKind::kError, "input: " + s.message(), 0});
        return;
      }
      if (config_.sampling.present && !SameSampling(line)) {
        on_event({InputEventKind::kError,
                  "input: " + CsvWhere(config_.path, line_number_, "") +
                      ": sampling columns differ from the first row's: one sampling model per run",
                  0});
        return;
      }
      if (!have_t0) {
        t0 = t;
        have_t0 = true;
      }
      if (config_.pace == FilePace::kRealtime &&
          !stop_.WaitUntil(start_ns + static_cast<int64_t>(std::llround((t - t0) * 1e9)))) {
        return;
      }
      sample.raw = values;
      sample.readings = values;
      for (int i = 0; i < n; ++i) {
        const Transducer& tr = layout_.transducers[i];
        if (std::isnan(values[i])) {
          sample.health[i] = ChannelHealth::kNoData;
          continue;
        }
        sample.health[i] = ChannelHealth::kOk;
        if (config_.file_volts) {
          // FORMATS.md: reading = (volts - offset_v) / slope_v_per_unit.
          sample.readings[i] =
              (values[i] - tr.calibration->offset_v) / tr.calibration->slope_v_per_unit;
        }
      }
      // The file's roll_deg, pitch_deg as they are (wirepose_estimate gives
      // them to the estimator the same way); health for the outputs.
      sample.has_attitude = layout_.inclinometer.has_value();
      const double angles[2] = {attitude.roll_deg, attitude.pitch_deg};
      for (int axis = 0; axis < 2; ++axis) {
        AttitudeChannelSample& a = sample.attitude[axis];
        a.value = angles[axis];
        a.raw = angles[axis];
        a.status_code = 0;
        a.health = std::isnan(a.value)                        ? ChannelHealth::kNoData
                   : !std::isfinite(a.value)                  ? ChannelHealth::kBadValue
                   : std::fabs(a.value) > kMaxInclinometerDeg ? ChannelHealth::kBeyondLimit
                                                              : ChannelHealth::kOk;
      }
      const int64_t now = SessionClock::MonotonicNs();
      sample.t = t;
      sample.taken_ns = now;
      sample.received_ns = now;
      sample.t_received = clock_->SessionTime(now);
      sample.sequence = ++sequence;
      on_sample(sample);
    }
    if (!stop_.stopped()) {
      on_event({InputEventKind::kEnded,
                "input: " + config_.path + ": end of file after " + std::to_string(sequence) +
                    " samples",
                0});
    }
  }

 private:
  // The row's sampling columns hold the first row's values (as
  // io/estimate_run.h requires: one sampling model per run).
  bool SameSampling(const std::string& line) {
    SplitCsvLine(line, &fields_);
    for (const auto& [column, first] :
         {std::pair<int, double>{config_.sampling.delay_column, config_.sampling.reading_delay_s},
          std::pair<int, double>{config_.sampling.jitter_column,
                                 config_.sampling.reading_time_jitter_s}}) {
      if (column < 0) continue;
      double v = 0;
      if (column >= static_cast<int>(fields_.size()) || !ParseDouble(fields_[column], &v) ||
          v != first) {
        return false;
      }
    }
    return true;
  }

  InputConfig config_;
  Layout layout_;
  const SessionClock* clock_;
  std::vector<std::string> fields_;
  std::ifstream file_;
  ReadingsParser parser_;
  int line_number_ = 0;
};

}  // namespace

const char* InputEventKindName(InputEventKind k) {
  switch (k) {
    case InputEventKind::kConnected:
      return "connected";
    case InputEventKind::kLost:
      return "lost";
    case InputEventKind::kStillLost:
      return "still_lost";
    case InputEventKind::kEnded:
      return "ended";
    case InputEventKind::kError:
      return "error";
  }
  return "?";
}

bool StopSignal::WaitUntil(int64_t monotonic_ns) {
  std::unique_lock<std::mutex> lock(mutex_);
  // steady_clock is CLOCK_MONOTONIC on Linux (libstdc++).
  const std::chrono::steady_clock::time_point deadline{std::chrono::nanoseconds(monotonic_ns)};
  return !cv_.wait_until(lock, deadline, [this] { return stopped_; });
}

void StopSignal::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
  }
  cv_.notify_all();
}

bool StopSignal::stopped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopped_;
}

std::unique_ptr<InputStream> CreateInputStream(const DaemonConfig& config,
                                               const SessionClock* clock) {
  if (config.input.type == InputType::kFile) {
    return std::make_unique<FileInputStream>(config, clock);
  }
  return std::make_unique<ModbusInputStream>(config, clock);
}

}  // namespace field
}  // namespace wirepose
