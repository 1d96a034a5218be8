// The MQTT output: the pose message of FORMATS.md (covariance order of ROS
// PoseWithCovariance), and the publisher against a private mosquitto: retained
// online/offline, a broker that is down never blocks, bounded queue, no stale
// poses sent late, username/password over TLS.
#include "field/mqtt_publisher.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "estimator/pose2.h"
#include "estimator/pose3.h"
#include "tests/field/field_test_util.h"

namespace wirepose {
namespace field {
namespace {

using field_test::Broker;
using field_test::FreePort;
using field_test::MqttSubscriber;
using field_test::TempDir;
using field_test::WaitFor;
using json = nlohmann::json;

Layout Nominal() {
  Layout layout;
  EXPECT_TRUE(LoadLayout(field_test::SourcePath("data/layouts/ic9254_nominal.json"), &layout).ok());
  return layout;
}

PoseReport AReport() {
  PoseReport r;
  r.t = 1797295390.25;
  r.status = PoseStatus::kExcluded;
  r.pose = Pose2(20.5, -1.25, DegToRad(30));
  r.covariance << 1, 2, 3, 2, 4, 5, 3, 5, 6;
  r.hpl = 0.75;
  r.heading_pl_rad = DegToRad(2);
  r.transducers.resize(4);
  for (auto& t : r.transducers) t.used = true;
  r.transducers[1].used = false;
  r.transducers[1].reason = "missing";
  r.message = "T2 left out";
  return r;
}

InputSample ASample() {
  InputSample s;
  s.sequence = 17;
  s.health.assign(4, ChannelHealth::kOk);
  s.health[1] = ChannelHealth::kBurnout;
  return s;
}

TEST(PoseMessageJson, FieldsAndCovarianceOrder) {
  const Layout layout = Nominal();
  const json m = json::parse(PoseMessageJson(AReport(), ASample(), layout));
  EXPECT_EQ(m["t"], 1797295390.25);
  EXPECT_EQ(m["x"], 20.5);
  EXPECT_EQ(m["y"], -1.25);
  EXPECT_NEAR(m["heading_deg"].get<double>(), 30.0, 1e-12);
  EXPECT_EQ(m["status"], "excluded");
  EXPECT_EQ(m["excluded"], json({"T2"}));
  EXPECT_EQ(m["hpl"], 0.75);
  EXPECT_NEAR(m["heading_pl_deg"].get<double>(), 2.0, 1e-12);
  EXPECT_EQ(m["seq"], 17);
  EXPECT_EQ(m["units"], "ft");
  // Row-major 6 x 6 in (x, y, z, roll, pitch, heading): (x, y, heading) of
  // the 3 x 3 at rows / columns 0, 1, 5; everything else 0.
  const json& c = m["covariance"];
  ASSERT_EQ(c.size(), 36u);
  const double expected[36] = {1, 2, 0, 0, 0, 3,  //
                               2, 4, 0, 0, 0, 5,  //
                               0, 0, 0, 0, 0, 0,  //
                               0, 0, 0, 0, 0, 0,  //
                               0, 0, 0, 0, 0, 0,  //
                               3, 5, 0, 0, 0, 6};
  for (int k = 0; k < 36; ++k) EXPECT_EQ(c[k].get<double>(), expected[k]) << k;
  EXPECT_EQ(m["sigma_x"], 1.0);
  EXPECT_EQ(m["sigma_y"], 2.0);
  // The reason the A/D module gave, not the estimator's "missing".
  EXPECT_EQ(m["transducers"][1], json({{"id", "T2"}, {"used", false}, {"reason", "burnout"}}));
  EXPECT_EQ(m["transducers"][0]["used"], true);
}

TEST(PoseMessageJson, NoPoseAndInfiniteLevelsAreNull) {
  const Layout layout = Nominal();
  PoseReport r = AReport();
  r.status = PoseStatus::kInvalid;
  r.hpl = std::numeric_limits<double>::quiet_NaN();
  json m = json::parse(PoseMessageJson(r, ASample(), layout));
  EXPECT_TRUE(m["x"].is_null());
  EXPECT_TRUE(m["heading_deg"].is_null());
  EXPECT_TRUE(m["hpl"].is_null());
  for (const json& v : m["covariance"]) EXPECT_EQ(v.get<double>(), 0.0);
  r = AReport();
  r.message = "a \"quoted\" word,\tback\\slash\nnew line";
  m = json::parse(PoseMessageJson(r, ASample(), layout));  // escaped: still JSON
  EXPECT_EQ(m["message"], r.message);
  r.hpl = std::numeric_limits<double>::infinity();
  m = json::parse(PoseMessageJson(r, ASample(), layout));
  EXPECT_TRUE(m["hpl"].is_null());
  EXPECT_EQ(m["x"], 20.5);
}

MqttConfig ConfigOn(int port) {
  MqttConfig c;
  c.enabled = true;
  c.host = "127.0.0.1";
  c.port = port;
  c.topic = "test/m1";
  c.qos = 1;
  c.reconnect_min_s = 1;
  c.reconnect_max_s = 1;
  c.queue_max = 50;
  return c;
}

TEST(MqttPublisher, PosesAndRetainedOnlineOffline) {
  TempDir dir;
  Broker broker(dir.path(), FreePort());
  ASSERT_TRUE(broker.Start());
  MqttSubscriber sub(broker.port(), "test/m1/#");
  MqttPublisher pub(ConfigOn(broker.port()), 1000);
  ASSERT_TRUE(pub.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return pub.stats().connected; }, 5000));
  pub.PublishInputState("ok");
  ASSERT_TRUE(WaitFor([&] { return !sub.On("test/m1/status").empty(); }, 5000));
  for (int i = 0; i < 5; ++i) pub.PublishPose("{\"i\":" + std::to_string(i) + "}");
  ASSERT_TRUE(WaitFor([&] { return sub.On("test/m1/pose").size() == 5; }, 5000));
  const auto poses = sub.On("test/m1/pose");
  for (int i = 0; i < 5; ++i) EXPECT_EQ(poses[i].payload, "{\"i\":" + std::to_string(i) + "}");
  EXPECT_EQ(sub.On("test/m1/status").back().payload, "online");
  ASSERT_TRUE(WaitFor([&] { return !sub.On("test/m1/input").empty(); }, 5000));
  EXPECT_EQ(sub.On("test/m1/input").back().payload, "ok");
  pub.Stop();
  ASSERT_TRUE(WaitFor([&] { return sub.On("test/m1/status").back().payload == "offline"; }, 5000));
  // Retained: a new subscriber is told at once.
  MqttSubscriber late(broker.port(), "test/m1/status");
  ASSERT_TRUE(WaitFor([&] { return !late.Messages().empty(); }, 5000));
  EXPECT_EQ(late.Messages()[0].payload, "offline");
  EXPECT_TRUE(late.Messages()[0].retained);
}

TEST(MqttPublisher, BrokerDownNeverBlocksAndStaleQueueIsDropped) {
  TempDir dir;
  const int port = FreePort();
  MqttPublisher pub(ConfigOn(port), 200);
  ASSERT_TRUE(pub.Start().ok());  // nobody listens: retried in the background
  const double start = field_test::MonoNow();
  for (int i = 0; i < 10000; ++i) pub.PublishPose("{\"old\":" + std::to_string(i) + "}");
  EXPECT_LT(field_test::MonoNow() - start, 0.5);  // 10000 calls, no wait on the network
  EXPECT_GE(pub.stats().dropped, 10000u - 50u);   // the queue holds 50
  EXPECT_FALSE(pub.stats().connected);
  field_test::SleepMs(300);  // the queued ones are now older than 200 ms
  Broker broker(dir.path(), port);
  ASSERT_TRUE(broker.Start());
  MqttSubscriber sub(port, "test/m1/#");
  ASSERT_TRUE(WaitFor([&] { return pub.stats().connected; }, 5000));
  ASSERT_TRUE(WaitFor([&] { return !sub.On("test/m1/status").empty(); }, 5000));
  pub.PublishPose("{\"new\":1}");
  ASSERT_TRUE(WaitFor([&] { return !sub.On("test/m1/pose").empty(); }, 5000));
  field_test::SleepMs(100);
  const auto poses = sub.On("test/m1/pose");
  ASSERT_EQ(poses.size(), 1u);  // nothing of before the broker came up
  EXPECT_EQ(poses[0].payload, "{\"new\":1}");

  // The broker dies: publishing still returns at once, and Stop is quick.
  broker.Kill();
  ASSERT_TRUE(WaitFor([&] { return !pub.stats().connected; }, 5000));
  const double t0 = field_test::MonoNow();
  for (int i = 0; i < 1000; ++i) pub.PublishPose("{}");
  pub.Stop();
  EXPECT_LT(field_test::MonoNow() - t0, 1.0);
}

TEST(MqttPublisher, UsernamePasswordOverTls) {
  ASSERT_EQ(::access("/usr/bin/openssl", X_OK), 0)
      << "openssl is needed to make the test certificates (scripts/common.sh installs it)";
  ASSERT_EQ(::access("/usr/bin/mosquitto_passwd", X_OK), 0) << "mosquitto_passwd missing";
  TempDir dir;
  const std::string d = dir.path();
  const std::string make =
      "cd " + d +
      " && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes "
      "-keyout ca.key -out ca.crt -days 2 -subj /CN=wirepose-test-ca"
      " && openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout server.key"
      " -out server.csr -subj /CN=localhost"
      " && printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > ext.cnf"
      " && openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key -CAcreateserial"
      " -out server.crt -days 2 -extfile ext.cnf"
      " && mosquitto_passwd -b -c pw machine s3cret"
      // mosquitto started as root runs as user mosquitto: it must reach them.
      " && chmod 0755 . && chmod 0644 server.key pw";
  ASSERT_EQ(std::system((make + " > openssl.log 2>&1").c_str()), 0)
      << field_test::ReadText(d + "/openssl.log");
  const int port = FreePort();
  Broker broker(d, port);
  // mosquitto 2.0: listener settings after the listener line; anonymous off.
  ASSERT_TRUE(broker.Start("cafile " + d + "/ca.crt\ncertfile " + d + "/server.crt\nkeyfile " + d +
                           "/server.key\npassword_file " + d + "/pw\nallow_anonymous false\n"));
  MqttSubscriber sub(port, "test/m1/#", d + "/ca.crt", "machine", "s3cret");
  MqttConfig config = ConfigOn(port);
  config.username = "machine";
  config.password = "s3cret";
  config.tls.enabled = true;
  config.tls.cafile = d + "/ca.crt";
  MqttPublisher pub(config, 1000);
  ASSERT_TRUE(pub.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return pub.stats().connected; }, 5000)) << pub.stats().last_error;
  // The subscriber has subscribed once it holds the retained status: a pose
  // published before that would reach nobody (seen under load in CI).
  ASSERT_TRUE(WaitFor([&] { return !sub.On("test/m1/status").empty(); }, 5000));
  pub.PublishPose("{\"tls\":true}");
  ASSERT_TRUE(WaitFor([&] { return !sub.On("test/m1/pose").empty(); }, 5000));
  pub.Stop();

  // A wrong password: refused, and said so.
  config.password = "wrong";
  MqttPublisher bad(config, 1000);
  ASSERT_TRUE(bad.Start().ok());
  ASSERT_TRUE(WaitFor([&] { return !bad.stats().last_error.empty(); }, 5000));
  EXPECT_FALSE(bad.stats().connected);
  EXPECT_NE(bad.stats().last_error.find("refused"), std::string::npos) << bad.stats().last_error;
  bad.Stop();
}

TEST(MqttPublisher, UnresolvableHostIsAnError) {
  MqttConfig config = ConfigOn(1883);
  config.host = "no-such-host.invalid";
  MqttPublisher pub(config, 1000);
  const Status s = pub.Start();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot resolve"), std::string::npos) << s.message();
}

TEST(PoseMessageJson, PlanarLayoutHasNoAttitudeKeys) {
  const json m = json::parse(PoseMessageJson(AReport(), ASample(), Nominal()));
  for (const char* key :
       {"z", "roll_deg", "pitch_deg", "sigma_z", "attitude", "attitude_reason", "inclinometer"}) {
    EXPECT_FALSE(m.contains(key)) << key;
  }
}

// A real estimator report on a tilted machine: the message's attitude is the
// report's, and its 6 x 6 covariance is the report's full covariance, whose
// (x, y, heading) block is the planar covariance the sigmas come from.
TEST(PoseMessageJson, FullPoseFromTheEstimator) {
  Layout layout = Nominal();
  layout.inclinometer = Inclinometer();  // sigma 0.1 deg
  Pose3 truth(20.0, 1.0, 0.0, DegToRad(3.0), DegToRad(-4.0), DegToRad(30.0));
  // On the plane floor through the anchors' foot (the local origin, z = 0),
  // normal R e_z: the floor model's height for a first pose.
  const Eigen::Vector3d n = truth.Rotation().col(2);
  truth.z = -(n[0] * truth.x + n[1] * truth.y) / n[2];
  Eigen::VectorXd readings(4);
  for (int i = 0; i < 4; ++i) {
    const Transducer& t = layout.transducers[i];
    const Eigen::Vector3d b = layout.attachments[t.attachment].xyz_machine;
    const Eigen::Vector3d a = layout.anchors[t.anchor].xyz_local;
    const Eigen::Vector3d p =
        Eigen::Vector3d(truth.x, truth.y, truth.z) +
        Eigen::AngleAxisd(truth.heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
            TiltAttachment(b, truth.roll_rad, truth.pitch_rad);
    readings[i] = (p - a).norm() - t.zero_length;
  }
  PoseEstimator estimator(layout);
  ASSERT_TRUE(estimator.status().ok()) << estimator.status().message();
  InputSample sample;
  sample.sequence = 1;
  sample.health.assign(4, ChannelHealth::kOk);
  sample.has_attitude = true;
  sample.attitude[0] = {3.0, 300.0, ChannelHealth::kOk, 0};
  sample.attitude[1] = {-4.0, -400.0, ChannelHealth::kOk, 0};
  const PoseReport& report = estimator.Update(1.0, readings, sample.EstimatorAttitude());
  ASSERT_NE(report.status, PoseStatus::kInvalid) << report.message;
  ASSERT_EQ(report.attitude_source, AttitudeSource::kInclinometer);
  const json m = json::parse(PoseMessageJson(report, sample, layout));
  EXPECT_EQ(m["attitude"], "inclinometer");
  EXPECT_EQ(m["attitude_reason"], "");
  EXPECT_NEAR(m["roll_deg"].get<double>(), 3.0, 1e-9);
  EXPECT_NEAR(m["pitch_deg"].get<double>(), -4.0, 1e-9);
  EXPECT_EQ(m["z"].get<double>(), report.full_pose.z);
  // The tilt is modelled: the position is the truth's (exact readings; the
  // floor is located once, at the first fit's pose, which z = 0 had moved by
  // 4e-3 ft: what is left is about 1e-2 of that).
  EXPECT_NEAR(m["x"].get<double>(), truth.x, 1e-4);
  EXPECT_NEAR(m["y"].get<double>(), truth.y, 1e-4);
  const json& c = m["covariance"];
  ASSERT_EQ(c.size(), 36u);
  const int planar[3] = {0, 1, 5};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(c[6 * planar[r] + planar[k]].get<double>(), report.covariance(r, k)) << r << k;
  for (int r = 0; r < 6; ++r)
    for (int k = 0; k < 6; ++k)
      EXPECT_EQ(c[6 * r + k].get<double>(), report.full_covariance(r, k)) << r << k;
  EXPECT_NEAR(m["sigma_roll_deg"].get<double>(), RadToDeg(std::sqrt(c[21].get<double>())), 1e-12);
  EXPECT_NEAR(m["sigma_pitch_deg"].get<double>(), RadToDeg(std::sqrt(c[28].get<double>())), 1e-12);
  EXPECT_NEAR(m["sigma_z"].get<double>(), std::sqrt(c[14].get<double>()), 1e-12);
  // The roll and pitch sigmas are the inclinometer's (no cable observes them).
  EXPECT_NEAR(m["sigma_roll_deg"].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(m["sigma_pitch_deg"].get<double>(), 0.1, 1e-9);
  EXPECT_GT(m["sigma_z"].get<double>(), 0.0);
  EXPECT_EQ(m["inclinometer"][0], json({{"axis", "roll_deg"}, {"reading", 3.0}, {"health", "ok"}}));

  // The roll axis open circuit: level assumed, 2.5 deg carried, the reason.
  sample.attitude[0] = {std::nan(""), 0.0, ChannelHealth::kBurnout, 1};
  const PoseReport& level = estimator.Update(1.2, readings, sample.EstimatorAttitude());
  ASSERT_EQ(level.attitude_source, AttitudeSource::kLevelAssumed) << level.message;
  const json l = json::parse(PoseMessageJson(level, sample, layout));
  EXPECT_EQ(l["attitude"], "level_assumed");
  EXPECT_EQ(l["attitude_reason"], "roll_deg burnout (status register 1)");
  EXPECT_NE(l["message"].get<std::string>().find("machine taken as level"), std::string::npos)
      << l["message"];
  EXPECT_EQ(l["roll_deg"], 0.0);
  EXPECT_NEAR(l["sigma_roll_deg"].get<double>(), 2.5, 1e-9);
  EXPECT_TRUE(l["inclinometer"][0]["reading"].is_null());
  EXPECT_EQ(l["inclinometer"][0]["health"], "burnout");
}

TEST(PoseMessageJson, FullPoseFromTheCables) {
  PoseReport r = AReport();
  r.attitude_source = AttitudeSource::kCables;
  r.full_pose = Pose3(20.5, -1.25, -1.5, DegToRad(1), DegToRad(5), DegToRad(30));
  r.full_covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  const json m = json::parse(PoseMessageJson(r, ASample(), Nominal(), true));
  EXPECT_EQ(m["attitude"], "cables");
  EXPECT_EQ(m["z"], -1.5);
  EXPECT_NEAR(m["pitch_deg"].get<double>(), 5.0, 1e-12);
  EXPECT_EQ(m["attitude_reason"], "");
  EXPECT_FALSE(m.contains("inclinometer"));  // no inclinometer in the layout
  EXPECT_EQ(m["covariance"][14].get<double>(), 1e-4);
  // The three-argument form follows the layout: planar here.
  EXPECT_FALSE(json::parse(PoseMessageJson(r, ASample(), Nominal())).contains("attitude"));
}

}  // namespace
}  // namespace field
}  // namespace wirepose
