#include "field/mqtt_publisher.h"

#include <mosquitto.h>
#include <netdb.h>
#include <poll.h>
#include <pthread.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "estimator/pose2.h"
#include "field/internal/number_text.h"

namespace wirepose {
namespace field {
namespace {

constexpr int kMaxInFlight = 20;
constexpr int64_t kMs = 1000000;

mosquitto* Mosq(void* p) { return static_cast<mosquitto*>(p); }

void AppendNumber(double v, std::string* out) { internal::AppendShortest(v, out, "null"); }

// A JSON string: quotes, backslash and control characters escaped.
void AppendString(const std::string& s, std::string* out) {
  out->push_back('"');
  for (const char c : s) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out->push_back('\\');
      out->push_back(c);
    } else if (u < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", u);
      out->append(buf);
    } else {
      out->push_back(c);
    }
  }
  out->push_back('"');
}

void AppendKey(const char* key, std::string* out) {
  out->push_back('"');
  out->append(key);
  out->append("\":");
}

}  // namespace

std::string PoseMessageJson(const PoseReport& report, const InputSample& sample,
                            const Layout& layout) {
  return PoseMessageJson(report, sample, layout, layout.inclinometer.has_value());
}

std::string PoseMessageJson(const PoseReport& report, const InputSample& sample,
                            const Layout& layout, bool full_pose) {
  const bool valid = report.status != PoseStatus::kInvalid;
  const double nan = std::nan("");
  std::string out;
  out.reserve(1024);
  out.push_back('{');
  AppendKey("t", &out);
  AppendNumber(report.t, &out);
  out.push_back(',');
  AppendKey("x", &out);
  AppendNumber(valid ? report.pose.x : nan, &out);
  out.push_back(',');
  AppendKey("y", &out);
  AppendNumber(valid ? report.pose.y : nan, &out);
  out.push_back(',');
  AppendKey("heading_deg", &out);
  AppendNumber(valid ? RadToDeg(report.pose.heading_rad) : nan, &out);
  out.push_back(',');
  AppendKey("status", &out);
  AppendString(PoseStatusName(report.status), &out);
  out.push_back(',');
  AppendKey("excluded", &out);
  out.push_back('[');
  bool first = true;
  for (size_t i = 0; i < report.transducers.size() && i < layout.transducers.size(); ++i) {
    if (report.transducers[i].used) continue;
    if (!first) out.push_back(',');
    first = false;
    AppendString(layout.transducers[i].id, &out);
  }
  out.append("],");
  AppendKey("hpl", &out);
  AppendNumber(report.hpl, &out);
  out.push_back(',');
  AppendKey("heading_pl_deg", &out);
  AppendNumber(RadToDeg(report.heading_pl_rad), &out);
  out.push_back(',');
  // Row-major 6 x 6 in (x, y, z, roll, pitch, heading): the planar pose's
  // (x, y, heading) covariance at indices 0, 1, 5; unknown entries 0. With a
  // modelled attitude (an inclinometer) the full covariance of the report.
  AppendKey("covariance", &out);
  out.push_back('[');
  const int index[6] = {0, 1, -1, -1, -1, 2};
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) {
      if (r + c > 0) out.push_back(',');
      const double v =
          !valid ? 0.0
          : report.attitude_source != AttitudeSource::kPlanar
              ? report.full_covariance(r, c)
              : (index[r] >= 0 && index[c] >= 0 ? report.covariance(index[r], index[c]) : 0.0);
      AppendNumber(v, &out);
    }
  }
  out.append("],");
  AppendKey("seq", &out);
  out.append(std::to_string(sample.sequence));
  out.push_back(',');
  AppendKey("units", &out);
  AppendString(LengthUnitName(layout.units), &out);
  out.push_back(',');
  AppendKey("sigma_x", &out);
  AppendNumber(valid ? std::sqrt(report.covariance(0, 0)) : nan, &out);
  out.push_back(',');
  AppendKey("sigma_y", &out);
  AppendNumber(valid ? std::sqrt(report.covariance(1, 1)) : nan, &out);
  out.push_back(',');
  AppendKey("sigma_heading_deg", &out);
  AppendNumber(valid ? RadToDeg(std::sqrt(report.covariance(2, 2))) : nan, &out);
  out.push_back(',');
  if (full_pose) {
    // The full pose: the attitude the fit used (the covariance above holds
    // its uncertainty), where it came from and, when the machine was taken
    // as level, why (the A/D module's verdict per axis).
    const bool modelled = valid && report.attitude_source != AttitudeSource::kPlanar;
    const Eigen::Matrix<double, 6, 6>& F = report.full_covariance;
    AppendKey("z", &out);
    AppendNumber(modelled ? report.full_pose.z : nan, &out);
    out.push_back(',');
    AppendKey("roll_deg", &out);
    AppendNumber(modelled ? RadToDeg(report.full_pose.roll_rad) : nan, &out);
    out.push_back(',');
    AppendKey("pitch_deg", &out);
    AppendNumber(modelled ? RadToDeg(report.full_pose.pitch_rad) : nan, &out);
    out.push_back(',');
    AppendKey("sigma_z", &out);
    AppendNumber(modelled ? std::sqrt(F(2, 2)) : nan, &out);
    out.push_back(',');
    AppendKey("sigma_roll_deg", &out);
    AppendNumber(modelled ? RadToDeg(std::sqrt(F(3, 3))) : nan, &out);
    out.push_back(',');
    AppendKey("sigma_pitch_deg", &out);
    AppendNumber(modelled ? RadToDeg(std::sqrt(F(4, 4))) : nan, &out);
    out.push_back(',');
    AppendKey("attitude", &out);
    if (modelled) {
      AppendString(AttitudeSourceName(report.attitude_source), &out);
    } else {
      out.append("null");
    }
    out.push_back(',');
    AppendKey("attitude_reason", &out);
    AppendString(
        report.attitude_source == AttitudeSource::kLevelAssumed ? sample.AttitudeProblem() : "",
        &out);
    out.push_back(',');
  }
  if (full_pose && layout.inclinometer) {
    AppendKey("inclinometer", &out);
    out.push_back('[');
    for (int axis = 0; axis < kNumAttitudeAxes; ++axis) {
      const AttitudeChannelSample& a = sample.attitude[axis];
      if (axis > 0) out.push_back(',');
      out.append("{\"axis\":");
      AppendString(AttitudeAxisName(axis), &out);
      out.append(",\"reading\":");
      AppendNumber(a.value, &out);
      out.append(",\"health\":");
      AppendString(ChannelHealthName(a.health), &out);
      out.push_back('}');
    }
    out.append("],");
  }
  AppendKey("message", &out);
  AppendString(report.message, &out);
  out.push_back(',');
  AppendKey("transducers", &out);
  out.push_back('[');
  for (size_t i = 0; i < layout.transducers.size(); ++i) {
    if (i > 0) out.push_back(',');
    const bool have = i < report.transducers.size();
    const bool used = have && report.transducers[i].used;
    std::string reason = have ? report.transducers[i].reason : "missing";
    if (i < sample.health.size() && sample.health[i] != ChannelHealth::kOk) {
      reason = ChannelHealthName(sample.health[i]);
    }
    out.append("{\"id\":");
    AppendString(layout.transducers[i].id, &out);
    out.append(used ? ",\"used\":true,\"reason\":" : ",\"used\":false,\"reason\":");
    AppendString(reason, &out);
    out.push_back('}');
  }
  out.append("]}");
  return out;
}

MqttPublisher::MqttPublisher(const MqttConfig& config, int stale_after_ms)
    : config_(config),
      stale_after_ms_(stale_after_ms),
      pose_topic_(config.topic + "/pose"),
      status_topic_(config.topic + "/status"),
      input_topic_(config.topic + "/input") {}

MqttPublisher::~MqttPublisher() { Stop(); }

Status MqttPublisher::Start() {
  static const int init = mosquitto_lib_init();
  (void)init;
  const std::string where = "mqtt " + config_.host + ":" + std::to_string(config_.port);
  // A name that does not resolve will not resolve later either.
  addrinfo hints;
  std::memset(&hints, 0, sizeof(hints));
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int gai = getaddrinfo(config_.host.c_str(), nullptr, &hints, &found);
  if (found != nullptr) freeaddrinfo(found);
  if (gai != 0) return NotFound(where + ": cannot resolve the host name: " + gai_strerror(gai));
  std::string id = config_.client_id;
  if (id.empty()) {
    char host[64] = "host";
    gethostname(host, sizeof(host) - 1);
    id = "wireposed-" + std::string(host) + "-" + std::to_string(getpid());
  }
  mosquitto* m = mosquitto_new(id.c_str(), true, this);
  if (m == nullptr) return IoError(where + ": cannot create the MQTT client");
  mosq_ = m;
  mosquitto_connect_callback_set(
      m, [](mosquitto*, void* self, int rc) { static_cast<MqttPublisher*>(self)->OnConnect(rc); });
  mosquitto_disconnect_callback_set(m, [](mosquitto*, void* self, int rc) {
    static_cast<MqttPublisher*>(self)->OnDisconnect(rc);
  });
  mosquitto_publish_callback_set(m, [](mosquitto*, void* self, int mid) {
    static_cast<MqttPublisher*>(self)->OnPublish(mid);
  });
  int rc = mosquitto_will_set(m, status_topic_.c_str(), 7, "offline", 1, true);
  if (rc != MOSQ_ERR_SUCCESS) return IoError(where + ": will: " + mosquitto_strerror(rc));
  if (!config_.username.empty()) {
    rc = mosquitto_username_pw_set(m, config_.username.c_str(),
                                   config_.password.empty() ? nullptr : config_.password.c_str());
    if (rc != MOSQ_ERR_SUCCESS) return IoError(where + ": username: " + mosquitto_strerror(rc));
  }
  if (config_.tls.enabled) {
    const MqttTlsConfig& t = config_.tls;
    auto opt = [](const std::string& s) { return s.empty() ? nullptr : s.c_str(); };
    rc = mosquitto_tls_set(m, opt(t.cafile), opt(t.capath), opt(t.certfile), opt(t.keyfile),
                           nullptr);
    if (rc != MOSQ_ERR_SUCCESS) return InvalidArgument(where + ": tls: " + mosquitto_strerror(rc));
    rc = mosquitto_tls_opts_set(m, 1, opt(t.version), nullptr);
    if (rc != MOSQ_ERR_SUCCESS)
      return InvalidArgument(where + ": tls options: " + mosquitto_strerror(rc));
    if (t.insecure) mosquitto_tls_insecure_set(m, true);
  }
  mosquitto_max_inflight_messages_set(m, kMaxInFlight);
  mosquitto_int_option(m, MOSQ_OPT_TCP_NODELAY, 1);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = false;
  }
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) return IoError(where + ": eventfd: " + std::strerror(errno));
  network_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "wp-mqtt");
    NetworkLoop();
  });
  return Status::Ok();
}

void MqttPublisher::OnConnect(int rc) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (rc != 0) {
    stats_.last_error =
        std::string("broker refused the connection: ") + mosquitto_connack_string(rc);
    return;
  }
  connected_ = true;
  in_flight_ = 0;
  ++stats_.connects;
  stats_.last_error.clear();
  // The retained state first, before any pose.
  const int64_t now = SessionClock::MonotonicNs();
  if (!input_state_.empty()) queue_.push_front({input_topic_, input_state_, true, now});
  queue_.push_front({status_topic_, "online", true, now});
}

void MqttPublisher::OnDisconnect(int rc) {
  std::lock_guard<std::mutex> lock(mutex_);
  connected_ = false;
  if (rc != 0 && stats_.last_error.empty())
    stats_.last_error = std::string("connection lost: ") + mosquitto_strerror(rc);
}

void MqttPublisher::OnPublish(int /*mid*/) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (in_flight_ > 0) --in_flight_;
}

void MqttPublisher::PublishPose(std::string payload) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_) return;
  if (static_cast<int>(queue_.size()) >= config_.queue_max) {
    // The oldest pose goes (retained state messages stay).
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      if (!it->retain) {
        queue_.erase(it);
        ++stats_.dropped;
        break;
      }
    }
  }
  queue_.push_back({pose_topic_, std::move(payload), false, SessionClock::MonotonicNs()});
  Wake();
}

void MqttPublisher::Wake() {
  const uint64_t one = 1;
  if (wake_fd_ >= 0 && ::write(wake_fd_, &one, sizeof(one)) < 0) {
    // The counter is saturated: the network thread is awake anyway.
  }
}

void MqttPublisher::PublishInputState(const std::string& state) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_ || state == input_state_) return;
  input_state_ = state;
  queue_.push_back({input_topic_, state, true, SessionClock::MonotonicNs()});
  Wake();
}

// One network step: waits (at most 100 ms) for the broker's socket or a
// queued message (the eventfd PublishPose writes), then lets libmosquitto
// read, write and keep the connection alive. mosquitto_loop would wake on a
// timer instead: 100 wakeups a second for a 10 ms publishing delay.
int MqttPublisher::Step(void* mosq) {
  mosquitto* m = Mosq(mosq);
  const int sock = mosquitto_socket(m);
  pollfd fds[2] = {{wake_fd_, POLLIN, 0}, {sock, POLLIN, 0}};
  if (mosquitto_want_write(m)) fds[1].events |= POLLOUT;
  const int n = ::poll(fds, sock >= 0 ? 2 : 1, 100);
  if (n > 0 && (fds[0].revents & POLLIN)) {
    uint64_t count;
    if (::read(wake_fd_, &count, sizeof(count)) < 0) {
      // Nothing to read after all.
    }
  }
  int rc = MOSQ_ERR_SUCCESS;
  if (sock >= 0 && n > 0 && (fds[1].revents & (POLLIN | POLLHUP | POLLERR))) {
    rc = mosquitto_loop_read(m, 1);
  }
  if (rc == MOSQ_ERR_SUCCESS && sock >= 0 && mosquitto_socket(m) >= 0 && mosquitto_want_write(m)) {
    rc = mosquitto_loop_write(m, 1);
  }
  if (rc == MOSQ_ERR_SUCCESS) rc = mosquitto_loop_misc(m);
  return rc;
}

// One thread does every libmosquitto call (its callbacks run inside Step,
// here): connects without blocking (connect_async), runs the
// network (Step), reconnects with backoff, hands queued messages over.
// libmosquitto's own reconnecting thread is not used: in 2.0 it never
// connects if the broker is down when it starts (upstream issues 1903, 2576),
// and stopping it can hang in a blocking connect (2331).
void MqttPublisher::NetworkLoop() {
  mosquitto* m = Mosq(mosq_);
  enum class Net { kIdle, kConnecting, kConnected } net = Net::kIdle;
  const int64_t min_backoff = int64_t{config_.reconnect_min_s} * 1000 * kMs;
  const int64_t max_backoff = int64_t{config_.reconnect_max_s} * 1000 * kMs;
  int64_t backoff = min_backoff;
  int64_t next_attempt = 0;
  int64_t connecting_since = 0;
  auto lost = [&](const std::string& why) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (connected_ || stats_.last_error.empty()) stats_.last_error = why;
    connected_ = false;
    net = Net::kIdle;
    next_attempt = SessionClock::MonotonicNs() + backoff;
    backoff = std::min(2 * backoff, max_backoff);
  };
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (stopping_) break;
      if (net == Net::kIdle) {
        const int64_t now = SessionClock::MonotonicNs();
        if (now < next_attempt) {
          cv_.wait_until(lock, std::chrono::steady_clock::time_point(std::chrono::nanoseconds(
                                   std::min(next_attempt, now + 100 * kMs))));
          DropStaleLocked();
          continue;
        }
      }
    }
    if (net == Net::kIdle) {
      const int rc =
          mosquitto_connect_async(m, config_.host.c_str(), config_.port, config_.keepalive_s);
      if (rc != MOSQ_ERR_SUCCESS) {
        lost(std::string("connect: ") +
             (rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc)));
        continue;
      }
      net = Net::kConnecting;
      connecting_since = SessionClock::MonotonicNs();
    }
    const int rc = Step(m);
    if (rc != MOSQ_ERR_SUCCESS) {
      lost(std::string("connection: ") +
           (rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc)));
      continue;
    }
    bool connected;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      connected = connected_;
    }
    if (net == Net::kConnecting) {
      if (connected) {
        net = Net::kConnected;
        backoff = min_backoff;
      } else if (SessionClock::MonotonicNs() - connecting_since >
                 int64_t{config_.keepalive_s} * 1000 * kMs) {
        mosquitto_disconnect(m);
        lost("connect: no answer from the broker within keepalive_s");
        continue;
      }
    } else if (net == Net::kConnected && !connected) {
      lost("connection lost");
      continue;
    }
    if (net == Net::kConnected) SendQueued();
    std::lock_guard<std::mutex> lock(mutex_);
    DropStaleLocked();
  }
}

void MqttPublisher::DropStaleLocked() {
  // Poses that waited too long for the broker are no longer news.
  const int64_t now = SessionClock::MonotonicNs();
  for (auto it = queue_.begin(); it != queue_.end();) {
    if (!it->retain && now - it->queued_ns > int64_t{stale_after_ms_} * kMs) {
      it = queue_.erase(it);
      ++stats_.dropped;
    } else {
      ++it;
    }
  }
}

void MqttPublisher::SendQueued() {
  mosquitto* m = Mosq(mosq_);
  for (int k = 0; k < kMaxInFlight; ++k) {
    Pending p;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      DropStaleLocked();
      if (queue_.empty() || in_flight_ >= kMaxInFlight) return;
      p = std::move(queue_.front());
      queue_.pop_front();
      ++in_flight_;
    }
    const int rc =
        mosquitto_publish(m, nullptr, p.topic.c_str(), static_cast<int>(p.payload.size()),
                          p.payload.data(), p.retain ? 1 : config_.qos, p.retain);
    std::lock_guard<std::mutex> lock(mutex_);
    if (rc == MOSQ_ERR_SUCCESS) {
      ++stats_.sent;
    } else {
      if (in_flight_ > 0) --in_flight_;
      ++stats_.dropped;
      stats_.last_error = std::string("publish: ") + mosquitto_strerror(rc);
    }
  }
}

void MqttPublisher::Stop() {
  if (mosq_ == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  Wake();
  if (network_.joinable()) network_.join();
  mosquitto* m = Mosq(mosq_);
  bool connected;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    connected = connected_;
    if (connected) ++in_flight_;
  }
  if (connected) {
    // "offline" (retained) and a clean disconnect, within 300 ms; the will
    // says the same if the broker does not hear it.
    mosquitto_publish(m, nullptr, status_topic_.c_str(), 7, "offline", 1, true);
    const int64_t deadline = SessionClock::MonotonicNs() + 300 * kMs;
    while (SessionClock::MonotonicNs() < deadline) {
      if (mosquitto_loop(m, 10, 1) != MOSQ_ERR_SUCCESS) break;
      std::lock_guard<std::mutex> lock(mutex_);
      if (in_flight_ == 0 || !connected_) break;
    }
    mosquitto_disconnect(m);
    for (int i = 0; i < 3 && mosquitto_loop(m, 10, 1) == MOSQ_ERR_SUCCESS; ++i) {
    }
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    connected_ = false;
  }
  mosquitto_destroy(m);
  mosq_ = nullptr;
  if (wake_fd_ >= 0) ::close(wake_fd_);
  wake_fd_ = -1;
}

MqttStats MqttPublisher::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  MqttStats s = stats_;
  s.connected = connected_;
  return s;
}

}  // namespace field
}  // namespace wirepose
