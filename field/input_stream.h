// InputStream: where the daemon's samples come from, with its own timing,
// timeout and reconnect (RTKLIB's stream idea: the daemon only sees samples
// and events).
//
//   modbus_tcp  polls the A/D module (modbus_input.h) every 1 / poll_hz on the
//               monotonic clock (a late poll does not shift the grid; missed
//               slots are skipped). A failed connect or poll closes the
//               connection and retries after reconnect_min_ms, doubling per
//               consecutive failure up to reconnect_max_ms; the first good
//               poll resets the backoff. No sample is made up while the module
//               is away: the outputs see the input age and go stale.
//   file        replays a readings CSV (FORMATS.md; layout units, or volts
//               with "quantity": "volts") with the file's t as sample time:
//               at the recorded pace (row k is delivered at start + t_k - t_0)
//               or as fast as the consumer takes them.
// With a layout that declares an inclinometer every sample also carries the
// roll and pitch of the same poll (the config's "attitude" channels) or file
// row (its roll_deg, pitch_deg columns): InputSample::attitude.
//
// Open() is the start check (connect and one poll; open the file and read its
// header); Run() loops on the caller's thread until Stop() or the end of the
// file, calling the sink with every sample and the event sink with every
// change of state. Stop() may be called from any thread and returns at once;
// Run() returns at once (a request in progress is aborted), or within the
// connect timeout (timeout_ms) when a connect is in progress.
#ifndef WIREPOSE_FIELD_INPUT_STREAM_H_
#define WIREPOSE_FIELD_INPUT_STREAM_H_

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "common/status.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"

namespace wirepose {
namespace field {

enum class InputEventKind {
  kConnected,  // the module answers (again)
  kLost,       // a connect or poll failed: the first failure of an outage
  kStillLost,  // the outage goes on (every 10 s)
  kEnded,      // the file is at its end
  kError,      // the file is malformed (the stream stops)
};
const char* InputEventKindName(InputEventKind k);

struct InputEvent {
  InputEventKind kind;
  std::string message;
  int failures = 0;  // consecutive failures so far (kLost, kStillLost)
};

// An interruptible wait on the monotonic clock, shared by a stream's loop and
// whoever stops it.
class StopSignal {
 public:
  // False when stopped (at once or during the wait).
  bool WaitUntil(int64_t monotonic_ns);
  void Stop();
  bool stopped() const;

 private:
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stopped_ = false;
};

class InputStream {
 public:
  using SampleSink = std::function<void(InputSample& sample)>;
  using EventSink = std::function<void(const InputEvent& event)>;

  virtual ~InputStream() = default;
  virtual Status Open() = 0;
  virtual void Run(SampleSink on_sample, EventSink on_event) = 0;
  virtual void Stop() { stop_.Stop(); }

 protected:
  StopSignal stop_;
};

// The stream `config.input` describes, with session times from `clock` (which
// must outlive it).
std::unique_ptr<InputStream> CreateInputStream(const DaemonConfig& config,
                                               const SessionClock* clock);

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_INPUT_STREAM_H_
