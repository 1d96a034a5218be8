// field_soak_report: wireposed's latency, CPU and memory under load (issue 13
// targets: loopback, 100 Hz, 4 cables: A/D register read -> PLC registers
// updated p99 <= 2 ms; CPU <= 5 pct of one core; memory flat over 10 min).
//
//   field_soak_report --duration_s=600 [--poll_hz=100] [--bin_dir=build/bin]
//
// Starts a private mosquitto, the A/D stand-in (wirepose_simulate
// --serve_modbus, the crosscut at 100 Hz, looped, IC 9254 error model) and
// wireposed with every output on (PLC server, MQTT, status page, logs), plus a
// PLC client reading the registers at 10 Hz and an MQTT subscriber. Measures:
//   - latency: the daemon's own histogram (status page latency_us: from the
//     A/D module's answer received to the PLC registers updated, per sample,
//     1 us buckets, the whole run);
//   - CPU: the daemon's utime + stime (/proc/PID/stat) over the run after a
//     warm-up, as a percentage of one core;
//   - memory: VmRSS (/proc/PID/status) after the warm-up, every
//     --sample_every_s and at the end, and VmHWM;
//   - what the outputs delivered: PLC reads that were stale, MQTT poses
//     received against samples taken.
// Prints a Markdown report on stdout (docs/PERFORMANCE.md, docs/FIELD.md).
#include <gflags/gflags.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "tests/field/field_test_util.h"

DEFINE_double(duration_s, 600, "measured run length after the warm-up (s)");
DEFINE_double(warmup_s, 5, "warm-up before the CPU and memory baselines (s)");
DEFINE_double(poll_hz, 100, "the daemon's A/D poll rate, and the stand-in's sample rate");
DEFINE_int32(sample_every_s, 60, "RSS sample period (s)");
DEFINE_string(outputs, "plc,mqtt,status_page,log_dir",
              "the daemon's outputs (a subset shows where the CPU goes; the PLC client and the "
              "MQTT subscriber run only with their output)");
DEFINE_int32(max_read_gap, 16,
             "the daemon's input.max_read_gap: 16 (the default) reads the shipped map's values "
             "(0-3) and status registers (100-103) in two requests, 100 in one");
DEFINE_string(bin_dir, "", "where wireposed and wirepose_simulate are (default: this program's)");
DEFINE_bool(inclinometer, false,
            "the nominal layout with an inclinometer (sigma 0.1 deg, SCENARIO.md) on a 5 deg "
            "gradient: the stand-in serves roll and pitch (int16 hundredths of a degree, input "
            "registers 8 and 9, status registers 108 and 109) and the daemon reads them");

namespace {

using namespace wirepose::field_test;  // NOLINT: test helpers
using json = nlohmann::json;

struct ProcStat {
  double cpu_s = 0;  // utime + stime
  long rss_kb = 0, hwm_kb = 0;
};

ProcStat Read(pid_t pid) {
  ProcStat p;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const size_t close = text.rfind(')');
  if (close != std::string::npos) {
    std::istringstream rest(text.substr(close + 2));
    std::string field;
    unsigned long utime = 0, stime = 0;
    // Fields after the name: state(3) ... utime(14) stime(15).
    for (int k = 3; k <= 15 && rest >> field; ++k) {
      if (k == 14) utime = std::stoul(field);
      if (k == 15) stime = std::stoul(field);
    }
    p.cpu_s = static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  }
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) p.rss_kb = std::stol(line.substr(6));
    if (line.rfind("VmHWM:", 0) == 0) p.hwm_kb = std::stol(line.substr(6));
  }
  return p;
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  f >> a >> b >> c;
  return a + " " + b + " " + c;
}

int Fail(const std::string& m) {
  std::cerr << "field_soak_report: " << m << "\n";
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage("wireposed latency / CPU / memory soak on loopback (docs/FIELD.md)");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  std::string bin = FLAGS_bin_dir;
  if (bin.empty()) {
    const std::string self = argv[0];
    bin = self.find('/') == std::string::npos ? "." : self.substr(0, self.rfind('/'));
  }
  const double rate = FLAGS_poll_hz;
  TempDir dir;
  const int ad_port = FreePort(), plc_port = FreePort(), mqtt_port = FreePort(),
            http_port = FreePort();
  Broker broker(dir.path(), mqtt_port);
  if (!broker.Start()) return Fail("mosquitto did not start");

  json c = json::parse(ReadText(SourcePath("data/field/wireposed.json")));
  std::string layout_path = SourcePath("data/layouts/ic9254_nominal.json");
  if (FLAGS_inclinometer) {
    // The layout as shipped plus an inclinometer; the channels as the
    // daemon's inclinometer test declares them (docs/FIELD.md).
    json layout = json::parse(ReadText(layout_path));
    layout["inclinometer"] = {{"sigma_deg", 0.1}};
    layout_path = dir / "tilt.json";
    WriteText(layout_path, layout.dump(1));
    for (const auto& [axis, reg] : {std::pair<const char*, int>{"roll_deg", 8}, {"pitch_deg", 9}}) {
      c["input"]["channels"].push_back({{"attitude", axis},
                                        {"register", reg},
                                        {"table", "input"},
                                        {"format", "int16"},
                                        {"scale", 0.01},
                                        {"offset", 0},
                                        {"quantity", "degrees"},
                                        {"status_register", 100 + reg}});
    }
  }
  c["layout"] = layout_path;
  c["input"]["port"] = ad_port;
  c["input"]["poll_hz"] = rate;
  c["input"]["timeout_ms"] = 100;
  c["input"]["max_read_gap"] = FLAGS_max_read_gap;
  c["plc"]["port"] = plc_port;
  c["mqtt"]["port"] = mqtt_port;
  c["mqtt"]["topic"] = "soak/machine";
  c["status_page"]["port"] = http_port;
  c["log_dir"] = dir / "logs";
  c["stale_after_ms"] = 200;
  // The stand-in's 100 Hz hold, as SCENARIO.md's 5 Hz one scaled.
  c["estimator"] = {{"reading_delay_s", 0.5 / rate},
                    {"reading_time_jitter_s", 1 / (rate * 3.4641)}};
  for (const char* key : {"plc", "mqtt", "status_page", "log_dir"}) {
    if (("," + FLAGS_outputs + ",").find(std::string(",") + key + ",") == std::string::npos)
      c.erase(key);
  }
  const bool with_plc = c.contains("plc"), with_mqtt = c.contains("mqtt");
  if (!c.contains("status_page")) return Fail("--outputs must include status_page (the latency)");
  WriteText(dir / "wireposed.json", c.dump(2));

  Process ad, daemon;
  char rate_flag[64];
  std::snprintf(rate_flag, sizeof(rate_flag), "--rate_hz=%g", rate);
  std::vector<std::string> ad_args = {bin + "/wirepose_simulate",
                                      "--layout=" + layout_path,
                                      "--maneuver=crosscut",
                                      rate_flag,
                                      "--seed=1",
                                      "--serve_loop",
                                      "--serve_modbus=127.0.0.1:" + std::to_string(ad_port),
                                      "--serve_config=" + (dir / "wireposed.json")};
  if (FLAGS_inclinometer) {
    for (const char* a :
         {"--seam=gradient", "--seam_slope_deg=5", "--seam_direction_deg=20", "--inclinometer"})
      ad_args.push_back(a);
  }
  ad.Start(ad_args, dir / "ad.log");
  if (!WaitFor([&] { return PortAccepts(ad_port); }, 20000)) return Fail("stand-in: " + ad.log());
  daemon.Start({bin + "/wireposed", "--config=" + (dir / "wireposed.json")}, dir / "daemon.log");
  if (!WaitFor(
          [&] {
            const std::string s = HttpGet(http_port, "/status.json");
            return !s.empty() && json::parse(s)["input"]["state"] == "ok";
          },
          20000)) {
    return Fail("wireposed: " + daemon.log());
  }
  MqttSubscriber sub(mqtt_port, "soak/machine/pose");

  // The PLC client: 10 Hz, counting what it sees.
  std::atomic<bool> stop{false};
  std::atomic<long> plc_reads{0}, plc_stale{0}, plc_failed{0};
  std::thread plc_thread([&] {
    PlcClient client(plc_port);
    while (!stop && with_plc) {
      wirepose::field::PlcReading x;
      if (!client.Read(&x)) {
        ++plc_failed;
      } else {
        ++plc_reads;
        if (x.status == 4) ++plc_stale;
      }
      SleepMs(100);
    }
  });

  SleepMs(static_cast<int>(FLAGS_warmup_s * 1000));
  const ProcStat p0 = Read(daemon.pid());
  const double w0 = MonoNow();
  const json s0 = json::parse(HttpGet(http_port, "/status.json"));
  const size_t mqtt0 = sub.Messages().size();
  std::vector<std::pair<double, long>> rss = {{0.0, p0.rss_kb}};
  std::cerr << "field_soak_report: warm-up done, RSS " << p0.rss_kb << " kB; running "
            << FLAGS_duration_s << " s\n";
  double next_sample = FLAGS_sample_every_s;
  while (MonoNow() - w0 < FLAGS_duration_s) {
    SleepMs(200);
    const double t = MonoNow() - w0;
    if (t >= next_sample) {
      rss.emplace_back(t, Read(daemon.pid()).rss_kb);
      std::cerr << "  t=" << static_cast<int>(t) << " s RSS " << rss.back().second << " kB\n";
      next_sample += FLAGS_sample_every_s;
    }
    if (!daemon.running()) return Fail("wireposed died: " + daemon.log());
  }
  const ProcStat p1 = Read(daemon.pid());
  const double w1 = MonoNow();
  const std::string status_text = HttpGet(http_port, "/status.json");
  const size_t mqtt1 = sub.Messages().size();
  stop = true;
  plc_thread.join();
  daemon.Signal(SIGTERM);
  daemon.Wait(2000);
  if (status_text.empty()) return Fail("no /status.json at the end");
  const json s1 = json::parse(status_text);
  rss.emplace_back(w1 - w0, p1.rss_kb);

  const double wall = w1 - w0;
  const long samples = s1["input"]["samples"].get<long>() - s0["input"]["samples"].get<long>();
  const json& lat = s1["latency_us"];
  char when[64];
  const time_t now = time(nullptr);
  std::strftime(when, sizeof(when), "%Y-%m-%d %H:%M UTC", gmtime(&now));
  std::printf("wireposed soak, %s, load average at the end %s\n\n", when, LoadAverage().c_str());
  std::printf("| quantity | value |\n| --- | --- |\n");
  std::printf("| run (after %.0f s warm-up) | %.0f s at poll_hz %g, 4 cables%s |\n", FLAGS_warmup_s,
              wall, rate, FLAGS_inclinometer ? " + inclinometer (5 deg gradient)" : "");
  std::printf("| samples | %ld (%.2f Hz) |\n", samples, samples / wall);
  std::printf(
      "| latency A/D answer -> PLC registers, whole run (%ld samples) | p50 %.0f us, "
      "p99 %.0f us, p99.9 %.0f us, max %.0f us |\n",
      lat["count"].get<long>(), lat["p50"].get<double>(), lat["p99"].get<double>(),
      lat["p999"].get<double>(), lat["max"].get<double>());
  std::printf("| CPU (utime + stime) | %.2f s in %.0f s = %.2f pct of one core |\n",
              p1.cpu_s - p0.cpu_s, wall, 100.0 * (p1.cpu_s - p0.cpu_s) / wall);
  std::printf("| RSS after warm-up / at the end / peak (VmHWM) | %ld kB / %ld kB / %ld kB |\n",
              p0.rss_kb, p1.rss_kb, p1.hwm_kb);
  std::string timeline;
  for (const auto& x : rss) {
    timeline += (timeline.empty() ? "" : ", ") + std::to_string(static_cast<int>(x.first)) +
                " s: " + std::to_string(x.second);
  }
  std::printf("| RSS timeline (kB) | %s |\n", timeline.c_str());
  std::printf("| outputs | %s; input.max_read_gap %d |\n", FLAGS_outputs.c_str(),
              FLAGS_max_read_gap);
  if (with_mqtt)
    std::printf("| MQTT poses received / samples | %zu / %ld |\n", mqtt1 - mqtt0, samples);
  if (with_plc) {
    std::printf("| PLC reads (10 Hz) / stale / failed | %ld / %ld / %ld |\n", plc_reads.load(),
                plc_stale.load(), plc_failed.load());
  }
  if (FLAGS_inclinometer) {
    const json& pose = s1["pose"];
    std::printf(
        "| attitude at the end (status page) | %s |\n",
        pose.is_object() && pose.contains("attitude") ? pose["attitude"].dump().c_str() : "none");
  }
  if (with_mqtt) {
    std::printf("| MQTT dropped (daemon) | %s |\n",
                s1["outputs"]["mqtt"]["dropped"].dump().c_str());
  }
  return 0;
}
