// Daemon: wireposed's streams around the estimator.
//
//   input stream (input_stream.h) --sample--> PoseEstimator::Update
//       --> PLC registers (plc_server.h) --> raw log, pose log (run_log.h)
//       --> status board --> MQTT queue (mqtt_publisher.h)
//
// Threads: one input thread runs the input stream and, per sample, the
// estimator and the hand-over to every output (a mutex-protected latest value
// for the PLC and the status board, a bounded queue for MQTT, one write(2) per
// log row). Each output has its own thread(s) for its network side: the PLC
// server, the HTTP workers, libmosquitto's loop and the MQTT sender. None of
// them waits on another: a dead broker or a slow browser cannot delay a pose,
// and a dead input cannot stop the PLC from answering (with status 4, stale).
// The caller's thread runs a watchdog (Tick, ~20 Hz): it turns the input's
// age into the "stale" state for the status board and MQTT at once.
//
// Start() does every check that can fail before anything runs (listeners
// bound, logs opened, the input answering): a failure is one Status with one
// line ("plc: cannot listen on 127.0.0.1:1503: Address already in use") and
// nothing left running. Stop() ends everything within a second: a request to
// the A/D module in progress is aborted (a connect attempt can take its
// timeout, at most 800 ms), the broker gets at most 300 ms for "offline".
//
// RunDaemon is the whole program: Start, then wait for signals (SIGTERM /
// SIGINT: stop, SIGHUP: reopen the logs), then Stop.
#ifndef WIREPOSE_FIELD_DAEMON_H_
#define WIREPOSE_FIELD_DAEMON_H_

#include <atomic>
#include <functional>
#include <memory>
#include <ostream>
#include <string>
#include <thread>

#include "common/status.h"
#include "estimator/pose_estimator.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"
#include "field/input_stream.h"
#include "field/mqtt_publisher.h"
#include "field/plc_server.h"
#include "field/run_log.h"
#include "field/status_board.h"
#include "field/status_page.h"

namespace wirepose {
namespace field {

// The checks of the config that need the machine: host names resolve,
// log_dir can be created and written. One message per problem.
bool CheckDaemonEnvironment(const DaemonConfig& config, ConfigErrors* errors);

// A one-paragraph description of what the config runs (the check mode's
// "config ok" report).
std::string DescribeConfig(const DaemonConfig& config);

// Where the daemon reports progress and problems (the app sends it to glog);
// severity 0 info, 1 warning, 2 error. Called from any thread.
using DaemonLog = std::function<void(int severity, const std::string& message)>;

class Daemon {
 public:
  // `log` empty: messages go to stderr.
  explicit Daemon(DaemonConfig config, DaemonLog log = nullptr);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  Status Start();
  void Stop();
  // SIGHUP: the logs reopen by name.
  Status ReopenLogs();
  // Watchdog: input state changes (ok / stale) to the board and MQTT.
  void Tick();
  // True once a file input has ended and input.exit_at_end is set.
  bool finished() const { return finished_; }
  // True once a file input stopped on a malformed line.
  bool input_failed() const { return input_failed_; }

  const StatusBoard& board() const { return *board_; }
  const RunLogs* logs() const { return logs_.get(); }
  // "1234 samples: 1200 ok, ...; latency p50 40 us, p99 90 us, max 300 us".
  std::string SummaryLine() const;

 private:
  void OnSample(InputSample& sample);
  void OnInputEvent(const InputEvent& event);

  DaemonConfig config_;
  DaemonLog log_;
  SessionClock clock_;
  std::unique_ptr<PoseEstimator> estimator_;
  std::unique_ptr<StatusBoard> board_;
  std::unique_ptr<RunLogs> logs_;
  std::unique_ptr<PlcServer> plc_;
  std::unique_ptr<MqttPublisher> mqtt_;
  std::unique_ptr<StatusPage> page_;
  std::unique_ptr<InputStream> input_;
  std::thread input_thread_;
  std::atomic<bool> finished_{false};
  std::atomic<bool> input_failed_{false};
  std::string input_state_;  // watchdog thread only
  bool started_ = false;
};

// The program: runs `config` until SIGTERM or SIGINT (or the end of a file
// input with exit_at_end), reopens the logs on SIGHUP; progress and problems
// go to `log`. Returns the exit code: 0 after a clean stop, 1 when Start
// failed (its one line on `err`).
int RunDaemon(const DaemonConfig& config, const DaemonLog& log, std::ostream& err);

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_DAEMON_H_
