// The daemon in-process on a file input (the test bed), against the
// estimator's offline pipeline (io/estimate_run.h, what wirepose_estimate
// runs): the poses it logs are those of the offline run on the same readings,
// bit for bit, and the offline run on its raw log gives them again.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "field/daemon.h"
#include "io/estimate_run.h"
#include "simulator/simulator.h"
#include "tests/field/field_test_util.h"

namespace wirepose {
namespace field {
namespace {

using field_test::ReadText;
using field_test::SourcePath;
using field_test::TempDir;
using json = nlohmann::json;

std::string Offline(const DaemonConfig& config, const std::string& readings_path, bool volts) {
  std::ifstream in(readings_path, std::ios::binary);
  StringSink sink;
  EstimateRunOptions options;
  options.volts = volts;
  options.estimator = config.estimator;
  const Status s = RunEstimation(config.layout, in, readings_path, &sink, options);
  EXPECT_TRUE(s.ok()) << s.message();
  return sink.text();
}

// Runs the daemon on `readings_path` until the file ends.
void RunOnFile(const TempDir& dir, const std::string& readings_path, bool volts,
               DaemonConfig* config, std::string* poses_path, std::string* raw_path) {
  json c = {
      {"layout", SourcePath("data/layouts/ic9254_nominal.json")},
      {"input",
       {{"type", "file"},
        {"path", readings_path},
        {"pace", "fast"},
        {"quantity", volts ? "volts" : "length"},
        {"exit_at_end", true}}},
      {"log_dir", dir / "logs"},
      {"estimator",
       {{"reading_delay_s", 0.1}, {"reading_time_jitter_s", 0.0577}, {"recovery_samples", 8}}}};
  ConfigErrors errors;
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), config, &errors))
      << errors.messages[0];
  std::vector<std::string> log;
  Daemon daemon(*config, [&log](int, const std::string& m) { log.push_back(m); });
  ASSERT_TRUE(daemon.Start().ok());
  ASSERT_TRUE(field_test::WaitFor([&] { return daemon.finished(); }, 20000));
  daemon.Stop();
  *poses_path = daemon.logs()->poses_path();
  *raw_path = daemon.logs()->raw_path();
  EXPECT_FALSE(daemon.input_failed());
}

void Simulated(const std::string& path, bool volts, const std::string& fault) {
  Layout layout;
  ASSERT_TRUE(LoadLayout(SourcePath("data/layouts/ic9254_nominal.json"), &layout).ok());
  Maneuver m;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &m));
  SimulationOptions options;
  options.seed = 4;
  ASSERT_TRUE(ParseFaultList(fault, layout, &options.faults).ok());
  SimulationResult run;
  const Trajectory traj = Trajectory::FromManeuver(m);
  ASSERT_TRUE(Simulate(layout, traj, traj.SampleTimes(5.0), options, &run).ok());
  field_test::WriteText(path, SimulatedReadingsCsv(layout, run, volts));
}

TEST(DaemonReplay, FileInputGivesTheOfflinePosesBitForBit) {
  TempDir dir;
  const std::string readings = dir / "crosscut.csv";
  Simulated(readings, false, "snapped:T2:30:0.5");
  DaemonConfig config;
  std::string poses_path, raw_path;
  RunOnFile(dir, readings, false, &config, &poses_path, &raw_path);
  const std::string logged = ReadText(poses_path);
  const std::string offline = Offline(config, readings, false);
  EXPECT_GT(std::count(logged.begin(), logged.end(), '\n'), 300);
  EXPECT_TRUE(logged == offline) << "the daemon's poses differ from the offline run";
  // And the offline run on the daemon's raw log gives them again.
  EXPECT_TRUE(Offline(config, raw_path, false) == logged);
  // The fault was seen (the snapped cable left out).
  EXPECT_NE(logged.find(",excluded,T2,"), std::string::npos);
}

TEST(DaemonReplay, VoltsFileThroughTheCalibration) {
  TempDir dir;
  const std::string readings = dir / "volts.csv";
  Simulated(readings, true, "");
  DaemonConfig config;
  std::string poses_path, raw_path;
  RunOnFile(dir, readings, true, &config, &poses_path, &raw_path);
  const std::string logged = ReadText(poses_path);
  EXPECT_TRUE(logged == Offline(config, readings, true));
  // The raw log holds readings in layout units: its replay needs no --volts.
  EXPECT_TRUE(Offline(config, raw_path, false) == logged);
}

TEST(DaemonReplay, RealtimePaceFollowsTheFilesTimes) {
  TempDir dir;
  const std::string readings = dir / "paced.csv";
  // Six rows 0.1 s apart; the readings do not matter here, the pace does.
  std::string text = "t,T1,T2,T3,T4\n";
  for (int k = 0; k < 6; ++k) text += std::to_string(100.0 + 0.1 * k) + ",20.4,20.0,20.0,20.4\n";
  field_test::WriteText(readings, text);
  json c = {{"layout", SourcePath("data/layouts/ic9254_nominal.json")},
            {"input",
             {{"type", "file"}, {"path", readings}, {"pace", "realtime"}, {"exit_at_end", true}}},
            {"log_dir", dir / "logs"}};
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &config, &errors));
  Daemon daemon(config, [](int, const std::string&) {});
  const double start = field_test::MonoNow();
  ASSERT_TRUE(daemon.Start().ok());
  ASSERT_TRUE(field_test::WaitFor([&] { return daemon.finished(); }, 5000));
  const double took = field_test::MonoNow() - start;
  daemon.Stop();
  EXPECT_GE(took, 0.5);  // the last row 0.5 s after the first
  EXPECT_LT(took, 1.5);
  // t_received follows the same pace (session clock), t is the file's.
  auto split = [](const std::string& line) {
    std::vector<std::string> f;
    std::istringstream fields(line);
    std::string v;
    while (std::getline(fields, v, ',')) f.push_back(v);
    return f;
  };
  std::istringstream raw(ReadText(daemon.logs()->raw_path()));
  std::string line;
  ASSERT_TRUE(std::getline(raw, line));
  const std::vector<std::string> header = split(line);
  const size_t at = std::find(header.begin(), header.end(), "t_received") - header.begin();
  ASSERT_LT(at, header.size()) << line;
  std::vector<double> received;
  while (std::getline(raw, line)) {
    const std::vector<std::string> f = split(line);
    ASSERT_EQ(f.size(), header.size()) << line;
    received.push_back(std::stod(f[at]));
    EXPECT_NEAR(std::stod(f[0]), 100.0 + 0.1 * static_cast<double>(received.size() - 1), 1e-9);
  }
  ASSERT_EQ(received.size(), 6u);
  EXPECT_NEAR(received.back() - received.front(), 0.5, 0.1);
}

TEST(DaemonReplay, MalformedFileStopsWithTheLineAndFails) {
  TempDir dir;
  const std::string readings = dir / "bad.csv";
  field_test::WriteText(readings, "t,T1,T2,T3,T4\n0,10,12,12,10\n0.2,10,x,12,10\n");
  json c = {{"layout", SourcePath("data/layouts/ic9254_nominal.json")},
            {"input",
             {{"type", "file"}, {"path", readings}, {"pace", "realtime"}, {"exit_at_end", true}}},
            {"log_dir", dir / "logs"}};
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &config, &errors));
  std::vector<std::string> log;
  std::mutex mutex;
  Daemon daemon(config, [&](int, const std::string& m) {
    std::lock_guard<std::mutex> lock(mutex);
    log.push_back(m);
  });
  ASSERT_TRUE(daemon.Start().ok());
  ASSERT_TRUE(field_test::WaitFor([&] { return daemon.finished(); }, 5000));
  daemon.Stop();
  EXPECT_TRUE(daemon.input_failed());
  std::string all;
  for (const std::string& m : log) all += m + "\n";
  EXPECT_NE(all.find("bad.csv:3"), std::string::npos) << all;
  // The good row was logged and estimated.
  EXPECT_EQ(daemon.logs()->stats().pose_rows, 1u);
}

}  // namespace
}  // namespace field
}  // namespace wirepose
