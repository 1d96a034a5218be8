// wireposed end to end, as separate processes on loopback: the A/D stand-in
// (wirepose_simulate --serve_modbus) serving a simulated crosscut, the daemon,
// a private mosquitto, and here a PLC client (libmodbus) and an MQTT
// subscriber (libmosquitto). The truth is the simulator's truth file.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/csv_table.h"
#include "io/poses_csv.h"
#include "tests/field/field_test_util.h"

namespace wirepose {
namespace {

using field_test::BinPath;
using field_test::Broker;
using field_test::FreePort;
using field_test::MonoNow;
using field_test::MqttSubscriber;
using field_test::PlcClient;
using field_test::Process;
using field_test::ReadText;
using field_test::SleepMs;
using field_test::SourcePath;
using field_test::TempDir;
using field_test::WaitFor;
using field_test::WallNow;
using json = nlohmann::json;
using field::PlcReading;

constexpr double kRateHz = 20.0;  // the stand-in's samples and the daemon's polls
constexpr int kStaleMs = 300;

struct Truth {
  std::vector<double> t, x, y, h;
  void Load(const std::string& path) {
    CsvTable table;
    ASSERT_TRUE(ParseCsvTable(ReadText(path), path, &table).ok());
    for (size_t r = 0; r < table.rows.size(); ++r) {
      double v[4];
      for (int c = 0; c < 4; ++c) ASSERT_TRUE(table.GetDouble(r, c, &v[c]).ok());
      t.push_back(v[0]);
      x.push_back(v[1]);
      y.push_back(v[2]);
      h.push_back(v[3]);
    }
  }
  // The sample the stand-in served at tau seconds after its epoch.
  int At(double tau) const {
    const long k = static_cast<long>(std::floor(tau * kRateHz));
    return static_cast<int>(std::max<long>(0, std::min<long>(k, static_cast<long>(t.size()) - 1)));
  }
};

// The whole rig; each test starts what it needs.
class Rig {
 public:
  Rig()
      : ad_port_(FreePort()),
        plc_port_(FreePort()),
        mqtt_port_(FreePort()),
        http_port_(FreePort()),
        broker_(dir_.path(), mqtt_port_),
        // 15 s into the crosscut: the machine is moving and turning.
        epoch_(WallNow() - 15.0) {}

  void WriteConfig() {
    json c = json::parse(ReadText(SourcePath("data/field/wireposed.json")));
    c["layout"] = SourcePath("data/layouts/ic9254_nominal.json");
    c["input"]["port"] = ad_port_;
    c["input"]["poll_hz"] = kRateHz;
    c["input"]["timeout_ms"] = 100;
    c["input"]["reconnect_min_ms"] = 50;
    c["input"]["reconnect_max_ms"] = 400;
    c["plc"]["port"] = plc_port_;
    c["mqtt"]["port"] = mqtt_port_;
    c["mqtt"]["topic"] = "test/machine";
    c["mqtt"]["reconnect_min_s"] = 1;
    c["mqtt"]["reconnect_max_s"] = 1;
    c["status_page"]["port"] = http_port_;
    c["log_dir"] = dir_ / "logs";
    c["stale_after_ms"] = kStaleMs;
    // No sampling delay in this simulation (--sampling=none below).
    c["estimator"] = json::object();
    field_test::WriteText(config_path(), c.dump(2));
  }

  // The stand-in serving the crosscut with the IC 9254 error budget (no
  // sample-and-hold: its readings are the machine's at their sample time).
  void StartAd(const std::string& faults = "") {
    std::vector<std::string> argv = {BinPath("wirepose_simulate"),
                                     "--layout=" + SourcePath("data/layouts/ic9254_nominal.json"),
                                     "--maneuver=crosscut",
                                     "--rate_hz=20",
                                     "--seed=5",
                                     "--sampling=none",
                                     "--truth=" + (dir_ / "truth.csv"),
                                     "--serve_modbus=127.0.0.1:" + std::to_string(ad_port_),
                                     "--serve_config=" + config_path(),
                                     "--serve_epoch=" + std::to_string(epoch_)};
    if (!faults.empty()) argv.push_back("--serve_fault=" + faults);
    ad_.Start(argv, dir_ / "ad.log");
    ASSERT_TRUE(WaitFor([this] { return field_test::PortAccepts(ad_port_); }, 10000)) << ad_.log();
    if (truth_.t.empty()) truth_.Load(dir_ / "truth.csv");
  }

  void StartDaemon() {
    daemon_.Start({BinPath("wireposed"), "--config=" + config_path()}, dir_ / "daemon.log");
    PlcClient plc(plc_port_);
    PlcReading r;
    ASSERT_TRUE(WaitFor([&] { return plc.Read(&r) && (r.status == 0 || r.status == 1); }, 10000))
        << daemon_.log();
  }

  std::string config_path() const { return dir_ / "wireposed.json"; }
  json Session() const {
    for (int k = 0; k < 100; ++k) {
      const std::string log = daemon_.log();
      const size_t at = log.find("session record ");
      if (at != std::string::npos) {
        const std::string path = log.substr(at + 15, log.find('\n', at) - at - 15);
        return json::parse(ReadText(path));
      }
      SleepMs(20);
    }
    return json();
  }

  TempDir dir_;
  int ad_port_, plc_port_, mqtt_port_, http_port_;
  Broker broker_;
  double epoch_;
  Process ad_;
  Process daemon_;
  Truth truth_;
};

struct Matched {
  PlcReading plc;
  json mqtt;
};

TEST(WireposedE2E, PlcAndMqttAgreeWithTheTruthBurnoutAndCleanStop) {
  Rig rig;
  ASSERT_TRUE(rig.broker_.Start());
  rig.WriteConfig();
  // T2 burns out from 19 to 20 s into the maneuver (4 to 5 s after start).
  ASSERT_NO_FATAL_FAILURE(rig.StartAd("burnout:T2:19:20"));
  MqttSubscriber sub(rig.mqtt_port_, "test/machine/#");
  ASSERT_NO_FATAL_FAILURE(rig.StartDaemon());
  PlcClient plc(rig.plc_port_);

  // 2 s of PLC reads, matched to the MQTT message of the same sample.
  std::vector<PlcReading> reads;
  const double until = MonoNow() + 2.0;
  while (MonoNow() < until) {
    PlcReading r;
    ASSERT_TRUE(plc.Read(&r));
    reads.push_back(r);
    SleepMs(20);
  }
  SleepMs(200);
  std::map<uint32_t, json> by_seq;
  for (const auto& m : sub.On("test/machine/pose")) {
    json j = json::parse(m.payload);
    by_seq[j["seq"].get<uint32_t>()] = j;
  }
  ASSERT_GT(by_seq.size(), 30u);
  int matched = 0;
  double worst = 0;
  for (const PlcReading& r : reads) {
    ASSERT_NE(r.status, 4) << "stale while the A/D answers";
    auto it = by_seq.find(r.sequence);
    if (it == by_seq.end()) continue;
    const json& m = it->second;
    ++matched;
    // The PLC's float32 registers are the MQTT message's doubles, rounded.
    EXPECT_EQ(r.x, static_cast<float>(m["x"].get<double>()));
    EXPECT_EQ(r.y, static_cast<float>(m["y"].get<double>()));
    EXPECT_EQ(r.heading_deg, static_cast<float>(m["heading_deg"].get<double>()));
    EXPECT_EQ(r.sigma_x, static_cast<float>(m["sigma_x"].get<double>()));
    EXPECT_NEAR(m["sigma_x"].get<double>(), std::sqrt(m["covariance"][0].get<double>()), 1e-12);
    EXPECT_LT(r.age_ms, 1000);
    // Against the truth of the sample the stand-in served at the time the
    // daemon read it; the served sample can be its neighbour within a few
    // ms of a sample boundary, which moves the machine at most 0.54 ft/s /
    // 20 Hz = 0.027 ft and 3.23 deg/s / 20 Hz = 0.16 deg (SCENARIO.md limits).
    const int k = rig.truth_.At(m["t"].get<double>() - rig.epoch_);
    const double ex = std::fabs(m["x"].get<double>() - rig.truth_.x[k]);
    const double ey = std::fabs(m["y"].get<double>() - rig.truth_.y[k]);
    const double eh = std::fabs(m["heading_deg"].get<double>() - rig.truth_.h[k]);
    EXPECT_LE(ex, 4 * m["sigma_x"].get<double>() + 0.027) << "seq " << r.sequence;
    EXPECT_LE(ey, 4 * m["sigma_y"].get<double>() + 0.027) << "seq " << r.sequence;
    EXPECT_LE(eh, 4 * m["sigma_heading_deg"].get<double>() + 0.16) << "seq " << r.sequence;
    worst = std::max(worst, ex / m["sigma_x"].get<double>());
  }
  EXPECT_GT(matched, 30);
  // The machine moved during the reads (15-17 s into the crosscut).
  EXPECT_GT(
      std::fabs(reads.back().x - reads.front().x) + std::fabs(reads.back().y - reads.front().y),
      0.3);
  // Heartbeat +1 per pose: 20 Hz.
  EXPECT_NEAR(
      static_cast<double>(static_cast<uint16_t>(reads.back().heartbeat - reads.front().heartbeat)),
      2.0 * kRateHz, 6.0);
  const auto status = sub.On("test/machine/status");
  ASSERT_FALSE(status.empty());
  EXPECT_EQ(status.back().payload, "online");

  // The burnout window (19-20 s after the epoch): T2 out with the A/D's reason.
  ASSERT_TRUE(WaitFor([&] { return WallNow() - rig.epoch_ > 19.3; }, 5000));
  PlcReading r;
  ASSERT_TRUE(plc.Read(&r));
  EXPECT_EQ(r.excluded & 0x2, 0x2) << "mask bit 1 = T2";
  EXPECT_TRUE(r.status == 1 || r.status == 2) << r.status;  // excluded (or alarm)
  SleepMs(100);
  json last = json::parse(sub.On("test/machine/pose").back().payload);
  EXPECT_EQ(last["transducers"][1]["reason"], "burnout");
  EXPECT_EQ(last["excluded"], json({"T2"}));
  // The status page lists it among the alarms.
  // (status_page_test.sh looks at the page itself in a browser.)
  // After the window T2 comes back.
  ASSERT_TRUE(
      WaitFor([&] { return plc.Read(&r) && (r.excluded & 0x2) == 0 && r.status == 0; }, 4000));

  // SIGHUP after logrotate moved the logs: new files, with headers.
  const json session = rig.Session();
  const std::string logs = rig.dir_ / "logs";
  const std::string raw = logs + "/" + session["raw_log"].get<std::string>();
  const std::string poses = logs + "/" + session["poses_log"].get<std::string>();
  ASSERT_EQ(::rename(raw.c_str(), (raw + ".1").c_str()), 0);
  ASSERT_EQ(::rename(poses.c_str(), (poses + ".1").c_str()), 0);
  rig.daemon_.Signal(SIGHUP);
  ASSERT_TRUE(WaitFor([&] { return ReadText(poses).size() > 400; }, 3000));

  // SIGTERM: exit 0 within a second, every sample logged as a whole line,
  // "offline" on the broker.
  const double t0 = MonoNow();
  rig.daemon_.Signal(SIGTERM);
  int wstatus = 0;
  ASSERT_TRUE(rig.daemon_.Wait(1000, &wstatus)) << "no exit within 1 s of SIGTERM";
  EXPECT_LT(MonoNow() - t0, 1.0);
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << rig.daemon_.log();
  ASSERT_TRUE(
      WaitFor([&] { return sub.On("test/machine/status").back().payload == "offline"; }, 2000));
  // Both segments: raw rows = pose rows, last lines complete; the rotated
  // pair plus the new pair replay (headers of later segments dropped).
  const std::string raw_all = ReadText(raw + ".1");
  const std::string raw_new = ReadText(raw);
  const std::string poses_all = ReadText(poses + ".1");
  const std::string poses_new = ReadText(poses);
  for (const std::string* text : {&raw_all, &raw_new, &poses_all, &poses_new}) {
    ASSERT_FALSE(text->empty());
    EXPECT_EQ(text->back(), '\n');
  }
  auto lines = [](const std::string& s) { return std::count(s.begin(), s.end(), '\n'); };
  EXPECT_EQ(lines(raw_all) + lines(raw_new), lines(poses_all) + lines(poses_new));
  const std::string joined_raw = raw_all + raw_new.substr(raw_new.find('\n') + 1);
  const std::string joined_poses = poses_all + poses_new.substr(poses_new.find('\n') + 1);
  field_test::WriteText(logs + "/joined_raw.csv", joined_raw);
  std::string command = "cd " + logs + " && " + BinPath("wirepose_estimate") +
                        " --layout=" + session["layout"].get<std::string>() +
                        " --readings=joined_raw.csv --poses=replayed.csv";
  for (const json& f : session["estimator_flags"]) command += " " + f.get<std::string>();
  ASSERT_EQ(std::system((command + " 2> replay.log").c_str()), 0) << ReadText(logs + "/replay.log");
  EXPECT_TRUE(ReadText(logs + "/replayed.csv") == joined_poses)
      << "the replay of the raw log differs from the logged poses";
  std::cerr << "worst |x error| / sigma_x: " << worst << "\n";
}

TEST(WireposedE2E, AdDeadIsStaleAtOnceAndRecoversBrokerDeadLeavesPlcAlone) {
  Rig rig;
  ASSERT_TRUE(rig.broker_.Start());
  rig.WriteConfig();
  ASSERT_NO_FATAL_FAILURE(rig.StartAd());
  MqttSubscriber sub(rig.mqtt_port_, "test/machine/#");
  ASSERT_NO_FATAL_FAILURE(rig.StartDaemon());
  PlcClient plc(rig.plc_port_);
  PlcReading r;

  // The A/D module dies: status 4 within stale_after_ms + one poll period.
  SleepMs(300);
  ASSERT_TRUE(plc.Read(&r));
  ASSERT_EQ(r.status, 0);
  const double killed = MonoNow();
  rig.ad_.Kill();
  double stale_after = -1;
  while (MonoNow() - killed < 3.0) {
    ASSERT_TRUE(plc.Read(&r)) << "the PLC server must keep answering";
    if (r.status == 4) {
      stale_after = MonoNow() - killed;
      break;
    }
    SleepMs(2);
  }
  ASSERT_GT(stale_after, 0) << "never stale";
  std::cerr << "status 4 after " << stale_after * 1000 << " ms\n";
  // The bound: stale_after_ms + one poll (50 ms) + this loop's own 2 ms step
  // and scheduling (10 ms).
  EXPECT_LE(stale_after, (kStaleMs + 1000.0 / kRateHz + 10.0) / 1000.0) << stale_after;
  EXPECT_TRUE(std::isnan(r.x));
  ASSERT_TRUE(WaitFor(
      [&] {
        const auto m = sub.On("test/machine/input");
        return !m.empty() && m.back().payload == "stale";
      },
      2000));

  // Back (same epoch: the machine is where it would be): recovers, no restart.
  ASSERT_NO_FATAL_FAILURE(rig.StartAd());
  ASSERT_TRUE(WaitFor([&] { return plc.Read(&r) && (r.status == 0 || r.status == 1); }, 3000))
      << "status " << r.status;
  EXPECT_TRUE(rig.daemon_.running());
  ASSERT_TRUE(WaitFor(
      [&] {
        const auto m = sub.On("test/machine/input");
        return !m.empty() && m.back().payload == "ok";
      },
      2000));

  // The broker dies: the PLC output does not notice.
  const double killed_at = field_test::WallNow();
  rig.broker_.Kill();
  PlcReading first;
  ASSERT_TRUE(plc.Read(&first));
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(plc.Read(&r));
    ASSERT_NE(r.status, 4) << "stale while the broker is down";
    ASSERT_LT(r.age_ms, 200);
    SleepMs(25);
  }
  EXPECT_NEAR(static_cast<double>(static_cast<uint16_t>(r.heartbeat - first.heartbeat)), kRateHz,
              5.0);  // one second of poses at 20 Hz
  // The broker comes back on its port: poses flow again.
  sub.Clear();
  ASSERT_TRUE(rig.broker_.Start());
  ASSERT_TRUE(WaitFor([&] { return sub.On("test/machine/pose").size() > 5; }, 6000));
  ASSERT_FALSE(sub.On("test/machine/status").empty());
  EXPECT_EQ(sub.On("test/machine/status").back().payload, "online");
  // Poses that waited for the broker longer than stale_after_ms were not
  // sent late: every pose made after the break arrives fresh. (libmosquitto
  // may resend the few QoS 1 messages unacknowledged at the break, poses of
  // before it: docs/FIELD.md; those are told by their t and not checked.)
  int after_break = 0;
  for (const auto& m : sub.On("test/machine/pose")) {
    const double t = json::parse(m.payload)["t"].get<double>();
    if (t < killed_at) continue;
    ++after_break;
    EXPECT_LT(m.wall - t, kStaleMs / 1000.0 + 0.2);
  }
  EXPECT_GT(after_break, 0);
  rig.daemon_.Signal(SIGTERM);
  EXPECT_TRUE(rig.daemon_.Wait(1000));
}

TEST(WireposedE2E, SigkillLeavesALogThatReplaysToTheSamePoses) {
  Rig rig;
  ASSERT_TRUE(rig.broker_.Start());
  rig.WriteConfig();
  ASSERT_NO_FATAL_FAILURE(rig.StartAd("burnout:T3:16:17"));
  MqttSubscriber sub(rig.mqtt_port_, "test/machine/status");
  ASSERT_NO_FATAL_FAILURE(rig.StartDaemon());
  const json session = rig.Session();
  ASSERT_TRUE(session.is_object());
  SleepMs(2500);
  rig.daemon_.Kill();  // SIGKILL
  // The last will tells the broker's clients.
  ASSERT_TRUE(WaitFor(
      [&] {
        const auto m = sub.On("test/machine/status");
        return !m.empty() && m.back().payload == "offline";
      },
      3000));
  const std::string logs = rig.dir_ / "logs";
  std::string raw = ReadText(logs + "/" + session["raw_log"].get<std::string>());
  std::string poses = ReadText(logs + "/" + session["poses_log"].get<std::string>());
  // Keep the whole lines only (at most the last one can be partial).
  raw.resize(raw.rfind('\n') + 1);
  poses.resize(poses.rfind('\n') + 1);
  field_test::WriteText(logs + "/raw_whole.csv", raw);
  std::string command = "cd " + logs + " && " + BinPath("wirepose_estimate") +
                        " --layout=" + session["layout"].get<std::string>() +
                        " --readings=raw_whole.csv --poses=replayed.csv";
  for (const json& f : session["estimator_flags"]) command += " " + f.get<std::string>();
  ASSERT_EQ(std::system((command + " 2> replay.log").c_str()), 0) << ReadText(logs + "/replay.log");
  const std::string replayed = ReadText(logs + "/replayed.csv");
  // The poses log may be one row behind the raw log (killed between the two).
  ASSERT_GE(replayed.size(), poses.size());
  EXPECT_TRUE(replayed.compare(0, poses.size(), poses) == 0)
      << "the replay differs from the logged poses";
  EXPECT_GT(std::count(poses.begin(), poses.end(), '\n'), 40);
  EXPECT_NE(poses.find(",T3,"), std::string::npos) << "the burnout is in the log";
}

}  // namespace
}  // namespace wirepose
