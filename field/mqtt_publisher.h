// MqttPublisher: the poses on an MQTT broker (libmosquitto), for the
// machine's other systems and the surface.
//
// Topics (FORMATS.md "Field interfaces"; TOPIC = mqtt.topic):
//   TOPIC/pose    one JSON message per pose (PoseMessageJson), QoS mqtt.qos,
//                 not retained;
//   TOPIC/status  retained "online" once connected, "offline" at a clean stop
//                 and, as the last will, when the daemon dies or the
//                 connection breaks;
//   TOPIC/input   (extension) retained "starting", "ok" or "stale": the
//                 input's state, published when it changes.
//
// A broker that is down or slow never holds the caller: PublishPose only puts
// the message into a bounded queue (mqtt.queue_max; when full the oldest is
// dropped and counted) and returns. One network thread of ours makes every
// libmosquitto call: it connects without blocking (connect_async), waits on
// the broker's socket and on an eventfd PublishPose signals, lets
// libmosquitto read, write and keep the connection alive, reconnects after
// reconnect_min_s doubling up to reconnect_max_s, and hands queued messages
// over while connected, at most 20 unacknowledged at a time. (libmosquitto
// 2.0's own thread, mosquitto_loop_start, never connects if the broker is
// down when it starts: upstream issues 1903, 2576.) Poses that waited longer
// than stale_after_ms for the broker are dropped, not sent late; after a
// reconnect libmosquitto may resend the few unacknowledged QoS 1/2 messages
// of before the break (their t and seq tell).
#ifndef WIREPOSE_FIELD_MQTT_PUBLISHER_H_
#define WIREPOSE_FIELD_MQTT_PUBLISHER_H_

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"

namespace wirepose {
namespace field {

// The TOPIC/pose payload: t, x, y, heading_deg, status, excluded (ids), hpl,
// heading_pl_deg and covariance (row-major 6 x 6 in x, y, z, roll, pitch,
// heading; layout units and radians; unknown entries 0: FORMATS.md), plus the
// extensions seq, units, sigma_x, sigma_y, sigma_heading_deg, message and
// transducers ([{"id", "used", "reason"}], the reason being the A/D module's
// when it flagged the channel: "burnout", else the estimator's). Numbers
// print with the shortest text that reads back exactly; what is not a number
// (no pose: status invalid; an infinite protection level) is null.
// With `full_pose` (FullPoseOutputs: a layout with an inclinometer, or the
// estimator's full_pose_from_cables) also (extension, the full pose): z,
// roll_deg, pitch_deg, sigma_z, sigma_roll_deg, sigma_pitch_deg (the attitude
// the fit used; null without a pose), attitude ("inclinometer",
// "level_assumed" or "cables"; null without a pose), attitude_reason (""
// unless level_assumed; then the A/D verdict per axis, "roll_deg burnout
// (status register 1)") and, for a layout with an inclinometer, inclinometer
// ([{"axis", "reading", "health"}] for roll_deg and pitch_deg, the values the
// estimator got). The three-argument form takes `full_pose` from the layout's
// inclinometer.
std::string PoseMessageJson(const PoseReport& report, const InputSample& sample,
                            const Layout& layout, bool full_pose);
std::string PoseMessageJson(const PoseReport& report, const InputSample& sample,
                            const Layout& layout);

struct MqttStats {
  bool connected = false;
  uint64_t sent = 0;       // handed to libmosquitto
  uint64_t dropped = 0;    // queue full, or waited too long for the broker
  uint64_t connects = 0;   // successful connections (1 + reconnects)
  std::string last_error;  // the last connection problem
};

class MqttPublisher {
 public:
  MqttPublisher(const MqttConfig& config, int stale_after_ms);
  ~MqttPublisher();
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  // Sets up the client (will, credentials, TLS) and starts connecting in the
  // background. Fails only on what a retry cannot fix (bad TLS files, a host
  // name that does not resolve); a broker that is not up yet is retried.
  Status Start();
  // Publishes "offline", disconnects and stops the threads (bounded: ~0.3 s).
  void Stop();

  // Never blocks on the network.
  void PublishPose(std::string payload);
  void PublishInputState(const std::string& state);  // retained TOPIC/input

  MqttStats stats() const;

  // libmosquitto callbacks (internal).
  void OnConnect(int rc);
  void OnDisconnect(int rc);
  void OnPublish(int mid);

 private:
  struct Pending {
    std::string topic;
    std::string payload;
    bool retain = false;
    int64_t queued_ns = 0;
  };
  void NetworkLoop();
  int Step(void* mosq);
  void Wake();
  void SendQueued();
  void DropStaleLocked();  // mutex_ held

  MqttConfig config_;
  int stale_after_ms_;
  void* mosq_ = nullptr;  // struct mosquitto
  std::string pose_topic_, status_topic_, input_topic_;
  std::thread network_;
  int wake_fd_ = -1;  // eventfd: a message is queued
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Pending> queue_;  // guarded by mutex_
  std::string input_state_;    // last state asked for; resent on connect
  bool stopping_ = false;      // guarded by mutex_
  bool connected_ = false;     // guarded by mutex_
  int in_flight_ = 0;          // guarded by mutex_
  MqttStats stats_;            // guarded by mutex_
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_MQTT_PUBLISHER_H_
