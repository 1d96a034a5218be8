// wireposed on a seam that is not flat, end to end as separate processes on
// loopback: the A/D stand-in (wirepose_simulate --serve_modbus) serves a
// crosscut on a 5 deg gradient with an inclinometer (int16 hundredths of a
// degree in input registers 8 and 9, status registers 108 and 109); the
// daemon reads it; a private mosquitto, a PLC client (the 38 registers of the
// full-pose extension) and an MQTT subscriber read the poses back. The roll
// axis reads open circuit for a second: level_assumed with the reason, then
// measured again. At the end the session's replay command on the raw log
// reproduces the logged poses bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "common/csv_table.h"
#include "estimator/pose2.h"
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
using field::kPlcFullPoseRegisterCount;
using field::PlcReading;

constexpr double kRateHz = 20.0;

// The simulator's truth with the seam's columns, by name.
struct Truth {
  std::vector<double> x, y, roll, pitch;
  void Load(const std::string& path) {
    CsvTable table;
    ASSERT_TRUE(ParseCsvTable(ReadText(path), path, &table).ok());
    std::vector<int> c;
    ASSERT_TRUE(table.RequireColumns({"x", "y", "roll_deg", "pitch_deg"}, &c).ok());
    for (size_t r = 0; r < table.rows.size(); ++r) {
      double v[4];
      for (int k = 0; k < 4; ++k) ASSERT_TRUE(table.GetDouble(r, c[k], &v[k]).ok());
      x.push_back(v[0]);
      y.push_back(v[1]);
      roll.push_back(v[2]);
      pitch.push_back(v[3]);
    }
  }
  int At(double tau) const {
    const long k = static_cast<long>(std::floor(tau * kRateHz));
    return static_cast<int>(std::max<long>(0, std::min<long>(k, static_cast<long>(x.size()) - 1)));
  }
};

TEST(WireposedInclinometer, TiltedMachineLevelAssumedOnBurnoutAndReplay) {
  TempDir dir;
  const int ad_port = FreePort(), plc_port = FreePort(), mqtt_port = FreePort(),
            http_port = FreePort();
  Broker broker(dir.path(), mqtt_port);
  ASSERT_TRUE(broker.Start());
  // 15 s into the crosscut: the machine moves and turns.
  const double epoch = WallNow() - 15.0;

  json layout = json::parse(ReadText(SourcePath("data/layouts/ic9254_nominal.json")));
  layout["inclinometer"] = {{"sigma_deg", 0.1}};
  field_test::WriteText(dir / "tilt.json", layout.dump(2));
  json c = json::parse(ReadText(SourcePath("data/field/wireposed.json")));
  c["layout"] = dir / "tilt.json";
  c["input"]["port"] = ad_port;
  c["input"]["poll_hz"] = kRateHz;
  c["input"]["timeout_ms"] = 100;
  c["input"]["channels"].push_back({{"attitude", "roll_deg"},
                                    {"register", 8},
                                    {"table", "input"},
                                    {"format", "int16"},
                                    {"scale", 0.01},
                                    {"offset", 0},
                                    {"quantity", "degrees"},
                                    {"status_register", 108}});
  c["input"]["channels"].push_back({{"attitude", "pitch_deg"},
                                    {"register", 9},
                                    {"table", "input"},
                                    {"format", "int16"},
                                    {"scale", 0.01},
                                    {"offset", 0},
                                    {"quantity", "degrees"},
                                    {"status_register", 109}});
  c["plc"]["port"] = plc_port;
  c["mqtt"]["port"] = mqtt_port;
  c["mqtt"]["topic"] = "test/tilt";
  c["mqtt"]["reconnect_min_s"] = 1;
  c["mqtt"]["reconnect_max_s"] = 1;
  c["status_page"]["port"] = http_port;
  c["log_dir"] = dir / "logs";
  c["stale_after_ms"] = 300;
  c["estimator"] = json::object();  // no sample-and-hold in this simulation
  const std::string config = dir / "wireposed.json";
  field_test::WriteText(config, c.dump(2));

  // The roll axis reads open circuit 19-20 s after the epoch.
  Process ad;
  ad.Start({BinPath("wirepose_simulate"), "--layout=" + (dir / "tilt.json"), "--maneuver=crosscut",
            "--rate_hz=20", "--seed=7", "--sampling=none", "--seam=gradient", "--seam_slope_deg=5",
            "--seam_direction_deg=20", "--inclinometer", "--truth=" + (dir / "truth.csv"),
            "--serve_modbus=127.0.0.1:" + std::to_string(ad_port), "--serve_config=" + config,
            "--serve_epoch=" + std::to_string(epoch), "--serve_fault=burnout:roll_deg:19:20"},
           dir / "ad.log");
  ASSERT_TRUE(WaitFor([&] { return field_test::PortAccepts(ad_port); }, 10000)) << ad.log();
  Truth truth;
  ASSERT_NO_FATAL_FAILURE(truth.Load(dir / "truth.csv"));
  MqttSubscriber sub(mqtt_port, "test/tilt/#");
  Process daemon;
  daemon.Start({BinPath("wireposed"), "--config=" + config}, dir / "daemon.log");
  PlcClient plc(plc_port);
  PlcReading r;
  ASSERT_TRUE(WaitFor(
      [&] {
        return plc.ReadCount(kPlcFullPoseRegisterCount, &r) && (r.status == 0 || r.status == 1);
      },
      10000))
      << daemon.log();

  // 1.5 s of PLC reads (before the burnout), matched to MQTT by sequence.
  std::vector<PlcReading> reads;
  const double until = MonoNow() + 1.5;
  while (MonoNow() < until && WallNow() - epoch < 18.9) {
    ASSERT_TRUE(plc.ReadCount(kPlcFullPoseRegisterCount, &r));
    reads.push_back(r);
    SleepMs(20);
  }
  SleepMs(200);
  std::map<uint32_t, json> by_seq;
  for (const auto& m : sub.On("test/tilt/pose")) {
    json j = json::parse(m.payload);
    by_seq[j["seq"].get<uint32_t>()] = j;
  }
  ASSERT_GT(by_seq.size(), 20u);
  int matched = 0;
  double max_tilt = 0;
  for (const PlcReading& p : reads) {
    auto it = by_seq.find(p.sequence);
    if (it == by_seq.end()) continue;
    const json& m = it->second;
    if (m["t"].get<double>() - epoch >= 19.0) continue;  // the burnout window
    ++matched;
    ASSERT_EQ(m["attitude"], "inclinometer") << m.dump();
    EXPECT_EQ(m["attitude_reason"], "");
    EXPECT_EQ(p.attitude_source, 1);
    // The PLC's float32 registers are the MQTT message's doubles, rounded.
    for (const auto& [reg, key] :
         std::vector<std::pair<float, const char*>>{{p.x, "x"},
                                                    {p.y, "y"},
                                                    {p.z, "z"},
                                                    {p.roll_deg, "roll_deg"},
                                                    {p.pitch_deg, "pitch_deg"},
                                                    {p.sigma_z, "sigma_z"},
                                                    {p.sigma_roll_deg, "sigma_roll_deg"},
                                                    {p.sigma_pitch_deg, "sigma_pitch_deg"}}) {
      EXPECT_EQ(reg, static_cast<float>(m[key].get<double>())) << key << " seq " << p.sequence;
    }
    // The roll and pitch are the inclinometer's hundredths, as read.
    EXPECT_NEAR(m["roll_deg"].get<double>(), m["inclinometer"][0]["reading"].get<double>(), 1e-12);
    EXPECT_NEAR(m["pitch_deg"].get<double>(), m["inclinometer"][1]["reading"].get<double>(), 1e-12);
    const double hundredths = m["inclinometer"][0]["reading"].get<double>() / 0.01;
    EXPECT_NEAR(hundredths, std::round(hundredths), 1e-6);
    // The 6 x 6 covariance carries the attitude: its roll, pitch, z diagonal
    // is the sigmas' squares (radians), its heading entry the planar one.
    const json& cov = m["covariance"];
    EXPECT_NEAR(std::sqrt(cov[21].get<double>()), DegToRad(m["sigma_roll_deg"].get<double>()),
                1e-15);
    EXPECT_NEAR(std::sqrt(cov[28].get<double>()), DegToRad(m["sigma_pitch_deg"].get<double>()),
                1e-15);
    EXPECT_NEAR(std::sqrt(cov[14].get<double>()), m["sigma_z"].get<double>(), 1e-15);
    EXPECT_NEAR(std::sqrt(cov[35].get<double>()), DegToRad(m["sigma_heading_deg"].get<double>()),
                1e-15);
    EXPECT_NEAR(m["sigma_roll_deg"].get<double>(), 0.1, 1e-9);
    // Against the truth of the sample served when the daemon read it (or its
    // neighbour near a boundary: 0.027 ft, 0.16 deg of heading; the attitude
    // moves less than 5 deg x 3.23 deg/s in rad / 20 Hz = 0.014 deg), plus
    // the int16 rounding of 0.005 deg.
    const int k = truth.At(m["t"].get<double>() - epoch);
    EXPECT_LE(std::fabs(m["roll_deg"].get<double>() - truth.roll[k]),
              4 * m["sigma_roll_deg"].get<double>() + 0.014 + 0.005)
        << "seq " << p.sequence;
    EXPECT_LE(std::fabs(m["pitch_deg"].get<double>() - truth.pitch[k]),
              4 * m["sigma_pitch_deg"].get<double>() + 0.014 + 0.005)
        << "seq " << p.sequence;
    EXPECT_LE(std::fabs(m["x"].get<double>() - truth.x[k]), 4 * m["sigma_x"].get<double>() + 0.027)
        << "seq " << p.sequence;
    EXPECT_LE(std::fabs(m["y"].get<double>() - truth.y[k]), 4 * m["sigma_y"].get<double>() + 0.027)
        << "seq " << p.sequence;
    max_tilt = std::max(max_tilt, std::fabs(truth.roll[k]) + std::fabs(truth.pitch[k]));
  }
  std::cerr << matched << " PLC reads matched to MQTT; largest |roll| + |pitch| of the truth "
            << max_tilt << " deg\n";
  EXPECT_GT(matched, 15);
  EXPECT_GT(max_tilt, 2.0) << "the machine was not tilted: the test shows nothing";

  // The status page shows the attitude.
  const json page = json::parse(field_test::HttpGet(http_port, "/status.json"));
  EXPECT_EQ(page["pose"]["attitude"], "inclinometer");
  ASSERT_EQ(page["inclinometer"].size(), 2u);
  EXPECT_EQ(page["inclinometer"][0]["axis"], "roll_deg");
  EXPECT_EQ(page["inclinometer"][0]["health"], "ok");

  // The roll axis open circuit (19-20 s): level assumed, 2.5 deg carried,
  // the A/D module's reason; the PLC says source 2.
  ASSERT_TRUE(WaitFor([&] { return WallNow() - epoch > 19.3; }, 6000));
  ASSERT_TRUE(plc.ReadCount(kPlcFullPoseRegisterCount, &r));
  EXPECT_EQ(r.attitude_source, 2);
  EXPECT_EQ(r.roll_deg, 0.0f);
  EXPECT_EQ(r.pitch_deg, 0.0f);
  EXPECT_NEAR(r.sigma_roll_deg, 2.5f, 1e-5);
  SleepMs(100);
  const json level = json::parse(sub.On("test/tilt/pose").back().payload);
  EXPECT_EQ(level["attitude"], "level_assumed");
  EXPECT_EQ(level["attitude_reason"], "roll_deg burnout (status register 1)");
  EXPECT_NE(level["message"].get<std::string>().find("machine taken as level"), std::string::npos)
      << level["message"];
  EXPECT_EQ(level["inclinometer"][0]["health"], "burnout");
  EXPECT_TRUE(level["inclinometer"][0]["reading"].is_null());
  const json page2 = json::parse(field_test::HttpGet(http_port, "/status.json"));
  EXPECT_EQ(page2["pose"]["attitude"], "level_assumed");
  EXPECT_EQ(page2["pose"]["attitude_reason"], "roll_deg burnout (status register 1)");
  bool listed = false;
  for (const json& a : page2["alarms"]) {
    listed = listed || a["text"].get<std::string>().find(
                           "attitude level_assumed: roll_deg burnout") != std::string::npos;
  }
  EXPECT_TRUE(listed) << page2["alarms"].dump();
  // After the window the inclinometer is used again.
  ASSERT_TRUE(WaitFor(
      [&] { return plc.ReadCount(kPlcFullPoseRegisterCount, &r) && r.attitude_source == 1; },
      4000));

  // SIGTERM, then the session's replay command on the raw log (which carries
  // roll_deg, pitch_deg) reproduces the logged poses bit for bit.
  daemon.Signal(SIGTERM);
  int wstatus = 0;
  ASSERT_TRUE(daemon.Wait(1000, &wstatus));
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << daemon.log();
  const std::string log = daemon.log();
  const size_t at = log.find("session record ");
  ASSERT_NE(at, std::string::npos) << log;
  const json session = json::parse(ReadText(log.substr(at + 15, log.find('\n', at) - at - 15)));
  const std::string logs = dir / "logs";
  const std::string raw = ReadText(logs + "/" + session["raw_log"].get<std::string>());
  EXPECT_NE(raw.substr(0, raw.find('\n')).find("T4,roll_deg,pitch_deg,t_received"),
            std::string::npos);
  EXPECT_NE(raw.find(",burnout,ok\n"), std::string::npos);  // ad_roll_deg, ad_pitch_deg
  ASSERT_EQ(std::system(("cd " + logs + " && " + BinPath("") +
                         session["replay"].get<std::string>() + " 2> replay.log")
                            .c_str()),
            0)
      << ReadText(logs + "/replay.log");
  const std::string replayed =
      ReadText(logs + "/replayed-" + session["session"].get<std::string>() + ".csv");
  const std::string poses = ReadText(logs + "/" + session["poses_log"].get<std::string>());
  EXPECT_GT(std::count(poses.begin(), poses.end(), '\n'), 40);
  EXPECT_TRUE(replayed == poses) << "the replay of the raw log differs from the logged poses";
  EXPECT_NE(poses.find(",level_assumed,"), std::string::npos);
}

}  // namespace
}  // namespace wirepose
