// Helpers for the field tests (and bench/field_soak_report.cc): free loopback
// ports, temporary directories, child processes that are always reaped, a
// private mosquitto broker, and minimal PLC (Modbus) and MQTT clients.
// Everything binds to 127.0.0.1 and every wait is bounded.
#ifndef WIREPOSE_TESTS_FIELD_FIELD_TEST_UTIL_H_
#define WIREPOSE_TESTS_FIELD_FIELD_TEST_UTIL_H_

#include <arpa/inet.h>
#include <fcntl.h>
#include <ftw.h>
#include <modbus/modbus.h>
#include <mosquitto.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "field/plc_registers.h"

namespace wirepose {
namespace field_test {

inline std::string BinPath(const std::string& name) {
#ifdef WIREPOSE_BIN_DIR
  return std::string(WIREPOSE_BIN_DIR) + "/" + name;
#else
  return name;
#endif
}

inline std::string SourcePath(const std::string& relative) {
  return std::string(WIREPOSE_SOURCE_DIR) + "/" + relative;
}

inline double WallNow() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

inline double MonoNow() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

inline void SleepMs(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

// Polls `done` every `step_ms` until it holds or `timeout_ms` passes.
inline bool WaitFor(const std::function<bool()>& done, int timeout_ms, int step_ms = 10) {
  const double end = MonoNow() + timeout_ms / 1000.0;
  for (;;) {
    if (done()) return true;
    if (MonoNow() > end) return false;
    SleepMs(step_ms);
  }
}

// A loopback port nobody listens on right now (the kernel's choice).
inline int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(fd);
    throw std::runtime_error("FreePort: bind failed");
  }
  ::close(fd);
  return ntohs(a.sin_port);
}

inline bool PortAccepts(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
  ::close(fd);
  return ok;
}

// GET http://127.0.0.1:port/path; the body, or "" on any failure (2 s limit).
inline std::string HttpGet(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval tv{2, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  std::string response;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
    const std::string request =
        "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    if (::send(fd, request.data(), request.size(), 0) == static_cast<ssize_t>(request.size())) {
      char buf[65536];
      ssize_t n;
      while ((n = ::recv(fd, buf, sizeof(buf), 0)) > 0)
        response.append(buf, static_cast<size_t>(n));
    }
  }
  ::close(fd);
  const size_t body = response.find("\r\n\r\n");
  if (response.rfind("HTTP/1.1 200", 0) != 0 || body == std::string::npos) return "";
  return response.substr(body + 4);
}

class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/wirepose-field-test.XXXXXX";
    if (mkdtemp(pattern) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    nftw(
        path_.c_str(),
        [](const char* p, const struct stat*, int, struct FTW*) { return ::remove(p); }, 16,
        FTW_DEPTH | FTW_PHYS);
  }
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

inline std::string ReadText(const std::string& path) {
  std::string text;
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    char buf[65536];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) text.append(buf, n);
    std::fclose(f);
  }
  return text;
}

inline void WriteText(const std::string& path, const std::string& text) {
  FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error("cannot write " + path);
  std::fwrite(text.data(), 1, text.size(), f);
  std::fclose(f);
}

// A child process; stdout and stderr go to `log_path`. Killed (SIGKILL) and
// reaped on destruction if still running.
class Process {
 public:
  Process() = default;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() { Kill(); }

  void Start(const std::vector<std::string>& argv, const std::string& log_path) {
    Kill();
    log_path_ = log_path;
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      const int null_fd = ::open("/dev/null", O_RDONLY);
      if (null_fd >= 0) ::dup2(null_fd, 0);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      // Signals blocked by the test runner must not stay blocked in the child.
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      ::execv(args[0], args.data());
      std::perror("execv");
      ::_exit(127);
    }
    running_ = true;
  }

  void Signal(int sig) {
    if (running_) ::kill(pid_, sig);
  }
  // True when the process exited within timeout_ms; *status as waitpid's.
  bool Wait(int timeout_ms, int* status = nullptr) {
    if (!running_) {
      if (status != nullptr) *status = status_;
      return true;
    }
    const bool done = WaitFor(
        [this] {
          const pid_t r = ::waitpid(pid_, &status_, WNOHANG);
          return r == pid_;
        },
        timeout_ms, 5);
    if (done) running_ = false;
    if (status != nullptr) *status = status_;
    return done;
  }
  void Kill() {
    if (!running_) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status_, 0);
    running_ = false;
  }
  bool running() {
    if (!running_) return false;
    if (::waitpid(pid_, &status_, WNOHANG) == pid_) running_ = false;
    return running_;
  }
  pid_t pid() const { return pid_; }
  std::string log() const { return ReadText(log_path_); }

 private:
  pid_t pid_ = -1;
  bool running_ = false;
  int status_ = 0;
  std::string log_path_;
};

// A private mosquitto on 127.0.0.1:port (anonymous, no persistence).
class Broker {
 public:
  Broker(const std::string& dir, int port) : dir_(dir), port_(port) {}
  bool Start(const std::string& extra_config = "") {
    const std::string conf = dir_ + "/mosquitto-" + std::to_string(port_) + ".conf";
    WriteText(conf, "listener " + std::to_string(port_) +
                        " 127.0.0.1\nallow_anonymous true\npersistence false\n" + extra_config);
    process_.Start({"/usr/sbin/mosquitto", "-c", conf}, dir_ + "/mosquitto.log");
    return WaitFor([this] { return PortAccepts(port_); }, 5000);
  }
  void Kill() { process_.Kill(); }
  int port() const { return port_; }
  Process& process() { return process_; }

 private:
  std::string dir_;
  int port_;
  Process process_;
};

// Reads the PLC registers (plc_registers.h) like a controller would.
class PlcClient {
 public:
  explicit PlcClient(int port, int unit = 1) : port_(port), unit_(unit) {}
  ~PlcClient() { Close(); }
  void Close() {
    if (ctx_ != nullptr) {
      modbus_close(ctx_);
      modbus_free(ctx_);
      ctx_ = nullptr;
    }
  }
  // Connects if needed; false when the server does not answer.
  bool Read(field::PlcReading* reading, uint16_t* raw = nullptr) {
    if (ctx_ == nullptr) {
      ctx_ = modbus_new_tcp("127.0.0.1", port_);
      modbus_set_slave(ctx_, unit_);
      modbus_set_response_timeout(ctx_, 0, 500000);
      if (modbus_connect(ctx_) != 0) {
        Close();
        return false;
      }
    }
    uint16_t regs[field::kPlcRegisterCount];
    if (modbus_read_registers(ctx_, 0, field::kPlcRegisterCount, regs) !=
        field::kPlcRegisterCount) {
      Close();
      return false;
    }
    if (raw != nullptr) std::copy(regs, regs + field::kPlcRegisterCount, raw);
    *reading = field::DecodePlcRegisters(regs);
    return true;
  }
  // Reads `count` registers from 0 (kPlcFullPoseRegisterCount for the
  // full-pose extension) into *reading and, if given, raw; false when the
  // server does not answer or refuses the range (the connection is kept).
  bool ReadCount(int count, field::PlcReading* reading, uint16_t* raw = nullptr) {
    if (ctx_ == nullptr) {
      field::PlcReading ignored;
      if (!Read(&ignored)) return false;
    }
    uint16_t regs[field::kPlcFullPoseRegisterCount + 1] = {};
    if (count > field::kPlcFullPoseRegisterCount + 1 ||
        modbus_read_registers(ctx_, 0, count, regs) != count) {
      return false;
    }
    if (raw != nullptr) std::copy(regs, regs + count, raw);
    *reading = field::DecodePlcRegisters(regs, count);
    return true;
  }
  modbus_t* ctx() { return ctx_; }

 private:
  int port_;
  int unit_;
  modbus_t* ctx_ = nullptr;
};

// Subscribes to `pattern` and keeps every message; reconnects by itself.
class MqttSubscriber {
 public:
  struct Message {
    std::string topic;
    std::string payload;
    bool retained;
    double wall;  // when it arrived
  };
  // `cafile` (optional) turns TLS on; `username` (optional) logs in.
  MqttSubscriber(int port, std::string pattern, const std::string& cafile = "",
                 const std::string& username = "", const std::string& password = "")
      : port_(port), pattern_(std::move(pattern)) {
    mosquitto_lib_init();
    mosq_ = mosquitto_new(nullptr, true, this);
    if (!cafile.empty())
      mosquitto_tls_set(mosq_, cafile.c_str(), nullptr, nullptr, nullptr, nullptr);
    if (!username.empty()) mosquitto_username_pw_set(mosq_, username.c_str(), password.c_str());
    mosquitto_connect_callback_set(mosq_, [](mosquitto* m, void* self, int rc) {
      if (rc == 0)
        mosquitto_subscribe(m, nullptr, static_cast<MqttSubscriber*>(self)->pattern_.c_str(), 1);
    });
    mosquitto_message_callback_set(mosq_, [](mosquitto*, void* self, const mosquitto_message* msg) {
      auto* s = static_cast<MqttSubscriber*>(self);
      std::lock_guard<std::mutex> lock(s->mutex_);
      s->messages_.push_back({msg->topic,
                              std::string(static_cast<const char*>(msg->payload),
                                          static_cast<size_t>(msg->payloadlen)),
                              msg->retain, WallNow()});
    });
    mosquitto_reconnect_delay_set(mosq_, 1, 1, false);
    mosquitto_connect_async(mosq_, "127.0.0.1", port_, 5);
    mosquitto_loop_start(mosq_);
  }
  ~MqttSubscriber() {
    mosquitto_disconnect(mosq_);
    mosquitto_loop_stop(mosq_, true);
    mosquitto_destroy(mosq_);
  }
  std::vector<Message> Messages() {
    std::lock_guard<std::mutex> lock(mutex_);
    return messages_;
  }
  std::vector<Message> On(const std::string& topic) {
    std::vector<Message> out;
    for (const Message& m : Messages())
      if (m.topic == topic) out.push_back(m);
    return out;
  }
  void Clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    messages_.clear();
  }

 private:
  int port_;
  std::string pattern_;
  mosquitto* mosq_ = nullptr;
  std::mutex mutex_;
  std::vector<Message> messages_;
};

}  // namespace field_test
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_FIELD_FIELD_TEST_UTIL_H_
