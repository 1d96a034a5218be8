#include "field/daemon.h"

#include <netdb.h>
#include <pthread.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>

#include "common/text_format.h"

namespace wirepose {
namespace field {
namespace {

using json = nlohmann::json;

Status CheckResolves(const std::string& what, const std::string& host) {
  addrinfo hints;
  std::memset(&hints, 0, sizeof(hints));
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* result = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &result);
  if (result != nullptr) freeaddrinfo(result);
  if (rc != 0) {
    return NotFound(what + ": cannot resolve host \"" + host + "\": " + gai_strerror(rc));
  }
  return Status::Ok();
}

// log_dir exists and is writable, or can be created (its nearest existing
// ancestor is a writable directory).
Status CheckLogDir(const std::string& dir) {
  std::string d = dir;
  for (;;) {
    struct stat st;
    if (::stat(d.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode)) return IoError("log_dir " + dir + ": " + d + " is not a directory");
      if (::access(d.c_str(), W_OK | X_OK) != 0) {
        return IoError("log_dir " + dir + ": " + d + " is not writable: " + std::strerror(errno));
      }
      return Status::Ok();
    }
    const size_t slash = d.find_last_of('/');
    if (slash == std::string::npos) {
      d = ".";
    } else if (slash == 0) {
      d = "/";
    } else {
      d = d.substr(0, slash);
    }
  }
}

void DefaultLog(int severity, const std::string& message) {
  static const char* const kNames[] = {"I", "W", "E"};
  std::cerr << "wireposed "
            << kNames[severity < 0   ? 0
                      : severity > 2 ? 2
                                     : severity]
            << ": " << message << "\n";
}

}  // namespace

bool CheckDaemonEnvironment(const DaemonConfig& config, ConfigErrors* errors) {
  const size_t before = errors->messages.size();
  auto add = [&](const Status& s) {
    if (!s.ok()) errors->messages.push_back(config.source + ": " + s.message());
  };
  if (config.input.type == InputType::kModbusTcp)
    add(CheckResolves("input.host", config.input.host));
  if (config.mqtt.enabled) add(CheckResolves("mqtt.host", config.mqtt.host));
  if (!config.log_dir.empty()) add(CheckLogDir(config.log_dir));
  if (config.input.type == InputType::kFile && ::access(config.input.path.c_str(), R_OK) != 0) {
    add(NotFound("input.path: " + config.input.path + ": " + std::strerror(errno)));
  }
  return errors->messages.size() == before;
}

std::string DescribeConfig(const DaemonConfig& c) {
  std::string d = "layout " + c.layout_path + " (" + std::to_string(c.layout.num_transducers()) +
                  " transducers, " + LengthUnitName(c.layout.units) + "); input ";
  if (c.input.type == InputType::kFile) {
    d += "file " + c.input.path + (c.input.pace == FilePace::kFast ? " (fast)" : " (realtime)");
  } else {
    d += "modbus_tcp " + c.input.host + ":" + std::to_string(c.input.port) + " unit " +
         std::to_string(c.input.unit) + " at " + Significant(c.input.poll_hz, 6) + " Hz, " +
         std::to_string(c.input.channels.size()) + " channels" +
         (c.input.attitude_channels.empty() ? "" : " + inclinometer roll_deg, pitch_deg") +
         ", timeout " + std::to_string(c.input.timeout_ms) + " ms";
  }
  if (c.plc.enabled)
    d += "; plc on " + c.plc.host + ":" + std::to_string(c.plc.port) + " unit " +
         std::to_string(c.plc.unit);
  if (c.mqtt.enabled) {
    d += "; mqtt " + c.mqtt.host + ":" + std::to_string(c.mqtt.port) + " topic " + c.mqtt.topic +
         " qos " + std::to_string(c.mqtt.qos);
    if (c.mqtt.tls.enabled) d += " tls";
    if (!c.mqtt.username.empty()) d += " user " + c.mqtt.username;
  }
  if (c.status_page.enabled)
    d += "; status page http://" + c.status_page.host + ":" + std::to_string(c.status_page.port) +
         "/";
  if (!c.log_dir.empty()) d += "; logs in " + c.log_dir;
  d += "; stale after " + std::to_string(c.stale_after_ms) + " ms";
  return d;
}

Daemon::Daemon(DaemonConfig config, DaemonLog log)
    : config_(std::move(config)), log_(log ? std::move(log) : DaemonLog(DefaultLog)) {}

Daemon::~Daemon() { Stop(); }

Status Daemon::Start() {
  estimator_ = std::make_unique<PoseEstimator>(config_.layout, config_.estimator);
  if (!estimator_->status().ok())
    return InvalidArgument("estimator: " + estimator_->status().message());
  board_ = std::make_unique<StatusBoard>(config_, &clock_);
  Status s;
  auto fail = [this](const Status& s) {
    Stop();
    return s;
  };
  if (!config_.log_dir.empty()) {
    logs_ = std::make_unique<RunLogs>(config_.layout, config_.estimator.full_pose_from_cables);
    if (!(s = logs_->Open(config_, clock_.Now())).ok()) return fail(s);
  }
  if (config_.plc.enabled) {
    plc_ = std::make_unique<PlcServer>(config_.plc, config_.stale_after_ms,
                                       PlcRegisterCountFor(FullPoseOutputs(config_)));
    if (!(s = plc_->Start()).ok()) return fail(s);
  }
  if (config_.status_page.enabled) {
    page_ = std::make_unique<StatusPage>(config_.status_page, board_.get());
    if (!(s = page_->Start()).ok()) return fail(s);
  }
  input_ = CreateInputStream(config_, &clock_);
  if (!(s = input_->Open()).ok()) {
    return fail(Status(s.code(),
                       s.message().rfind("input", 0) == 0 ? s.message() : "input: " + s.message()));
  }
  if (config_.mqtt.enabled) {
    mqtt_ = std::make_unique<MqttPublisher>(config_.mqtt, config_.stale_after_ms);
    if (!(s = mqtt_->Start()).ok()) return fail(s);
    mqtt_->PublishInputState("starting");
  }
  board_->set_outputs([this]() {
    json o = json::object();
    if (plc_) {
      const PlcStats p = plc_->stats();
      o["plc"] = {{"listen", config_.plc.host + ":" + std::to_string(config_.plc.port)},
                  {"clients", p.clients},
                  {"requests", p.requests},
                  {"published", p.published}};
    }
    if (mqtt_) {
      const MqttStats m = mqtt_->stats();
      o["mqtt"] = {{"broker", config_.mqtt.host + ":" + std::to_string(config_.mqtt.port)},
                   {"connected", m.connected},
                   {"sent", m.sent},
                   {"dropped", m.dropped},
                   {"connects", m.connects},
                   {"last_error", m.last_error}};
    }
    if (logs_) {
      const RunLogStats l = logs_->stats();
      o["logs"] = {{"raw", logs_->raw_path()},
                   {"poses", logs_->poses_path()},
                   {"rows", l.pose_rows},
                   {"write_errors", l.write_errors},
                   {"last_error", l.last_error}};
    }
    return o;
  });
  input_state_ = "starting";
  input_thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "wp-input");
    input_->Run([this](InputSample& sample) { OnSample(sample); },
                [this](const InputEvent& event) { OnInputEvent(event); });
    if (config_.input.type == InputType::kFile && config_.input.exit_at_end) finished_ = true;
  });
  started_ = true;
  return Status::Ok();
}

void Daemon::OnSample(InputSample& sample) {
  // The PLC first: the disk is not on the controller's path (a slow write
  // delays the logs, not the registers). The raw row does not depend on the
  // order, so the replay is the same.
  const PoseReport& report =
      estimator_->Update(sample.t, sample.readings, sample.EstimatorAttitude());
  if (plc_) plc_->Publish(PlcPoseFromReport(report, sample.sequence, sample.taken_ns));
  const int64_t latency_ns = SessionClock::MonotonicNs() - sample.received_ns;
  if (logs_) {
    logs_->AppendRaw(sample);
    logs_->AppendPose(report);
  }
  board_->OnSample(sample, report, latency_ns);
  if (mqtt_) {
    mqtt_->PublishPose(PoseMessageJson(report, sample, config_.layout, FullPoseOutputs(config_)));
  }
}

void Daemon::OnInputEvent(const InputEvent& event) {
  int severity = 0;
  switch (event.kind) {
    case InputEventKind::kLost:
    case InputEventKind::kStillLost:
      severity = 1;
      break;
    case InputEventKind::kError:
      severity = 2;
      input_failed_ = true;
      break;
    default:
      break;
  }
  std::string text = "input " + std::string(InputEventKindName(event.kind)) + ": " + event.message;
  if (event.kind == InputEventKind::kStillLost)
    text += " (" + std::to_string(event.failures) + " failed attempts so far)";
  log_(severity, text);
  board_->OnInputEvent(event);
}

void Daemon::Tick() {
  if (!started_) return;
  const std::string state = board_->InputState(SessionClock::MonotonicNs());
  if (state == input_state_) return;
  if (state == "stale") {
    const std::string text = "input stale: no sample for more than " +
                             std::to_string(config_.stale_after_ms) + " ms; the PLC reads status 4";
    log_(1, text);
    board_->AddEvent(text);
  } else if (state == "ok") {
    log_(0, input_state_ == "starting" ? "input ok: first sample" : "input ok again");
    if (input_state_ != "starting") board_->AddEvent("input ok again");
  }
  input_state_ = state;
  if (mqtt_) mqtt_->PublishInputState(state);
}

Status Daemon::ReopenLogs() {
  if (!logs_) return Status::Ok();
  return logs_->Reopen();
}

void Daemon::Stop() {
  if (page_) page_->RequestStop();  // its workers drain while the rest stops
  if (input_) input_->Stop();
  if (input_thread_.joinable()) input_thread_.join();
  if (mqtt_) mqtt_->Stop();
  if (page_) page_->Stop();
  if (plc_) plc_->Stop();
  if (logs_) logs_->Close();
  started_ = false;
}

std::string Daemon::SummaryLine() const {
  if (!board_) return "not started";
  const StatusBoard::Summary s = board_->summary();
  std::string line = std::to_string(s.samples) + " samples: " + std::to_string(s.by_status[0]) +
                     " ok, " + std::to_string(s.by_status[1]) + " excluded, " +
                     std::to_string(s.by_status[2]) + " alarm, " + std::to_string(s.by_status[3]) +
                     " invalid";
  if (s.latency_count > 0) {
    line += "; A/D answer to PLC registers: p50 " + FixedOrNa(s.latency_p50_us, 0) + " us, p99 " +
            FixedOrNa(s.latency_p99_us, 0) + " us, max " + FixedOrNa(s.latency_max_us, 0) + " us";
  }
  if (logs_) line += "; logs " + logs_->session_path();
  return line;
}

int RunDaemon(const DaemonConfig& config, const DaemonLog& log, std::ostream& err) {
  // Every thread the daemon starts inherits this mask: the signals come to
  // sigtimedwait below, never to a library's thread.
  sigset_t set, old;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, &old);
  ::signal(SIGPIPE, SIG_IGN);
  const DaemonLog say = log ? log : DaemonLog(DefaultLog);
  int code = 0;
  {
    Daemon daemon(config, say);
    const Status s = daemon.Start();
    if (!s.ok()) {
      err << "wireposed: " << s.message() << "\n";
      code = 1;
    } else {
      say(0, "running: " + DescribeConfig(config));
      if (daemon.logs() != nullptr) say(0, "session record " + daemon.logs()->session_path());
      const FileSampling& sampling = config.input.sampling;
      if (config.input.type == InputType::kFile && sampling.present) {
        say(0, "input: " + config.input.path + ": the readings say reading_delay_s=" +
                   ShortestRoundTrip(sampling.reading_delay_s) +
                   " reading_time_jitter_s=" + ShortestRoundTrip(sampling.reading_time_jitter_s) +
                   (sampling.applied ? " (sampled and held): applied to the estimator"
                                     : ": not applied (the config's estimator section gives the "
                                       "sampling)"));
      }
      if (config.layout.inclinometer && config.input.type == InputType::kModbusTcp &&
          config.input.attitude_channels.empty()) {
        say(1,
            "the layout declares an inclinometer but input.channels reads none (\"attitude\": "
            "\"roll_deg\" / \"pitch_deg\"): every pose takes the machine as level "
            "(level_assumed)");
      }
      for (const std::string& o : config.estimator_not_in_flags) {
        say(1, "estimator option " + o +
                   " has no wirepose_estimate flag: the session's replay command does not "
                   "reproduce it");
      }
      for (;;) {
        timespec wait = {0, 50 * 1000 * 1000};
        const int sig = sigtimedwait(&set, nullptr, &wait);
        if (sig == SIGHUP) {
          const Status r = daemon.ReopenLogs();
          say(r.ok() ? 0 : 2, r.ok() ? "SIGHUP: logs reopened" : "SIGHUP: " + r.message());
        } else if (sig == SIGTERM || sig == SIGINT) {
          say(0, std::string(sig == SIGTERM ? "SIGTERM" : "SIGINT") + ": stopping");
          break;
        }
        daemon.Tick();
        if (daemon.finished()) {
          say(daemon.input_failed() ? 2 : 0, "input ended: stopping");
          if (daemon.input_failed()) code = 1;
          break;
        }
      }
      daemon.Stop();
      say(0, "stopped: " + daemon.SummaryLine());
    }
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  return code;
}

}  // namespace field
}  // namespace wirepose
