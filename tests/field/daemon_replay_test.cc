// The daemon in-process on a file input (the test bed), against the
// estimator's offline pipeline (io/estimate_run.h, what wirepose_estimate
// runs): the poses it logs are those of the offline run on the same readings,
// bit for bit, and the offline run on its raw log gives them again.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/csv_table.h"
#include "common/text_format.h"
#include "estimator/cable_model.h"
#include "estimator/pose2.h"
#include "estimator/pose3.h"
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

// RunEstimation with the daemon's estimator options; `sampling_from_readings`
// as wirepose_estimate without (true) or with (false) its sampling flags.
std::string Offline(const DaemonConfig& config, const std::string& readings_path, bool volts,
                    bool sampling_from_readings = true) {
  std::ifstream in(readings_path, std::ios::binary);
  StringSink sink;
  EstimateRunOptions options;
  options.volts = volts;
  options.sampling_from_readings = sampling_from_readings;
  options.estimator = config.estimator;
  const Status s = RunEstimation(config.layout, in, readings_path, &sink, options);
  EXPECT_TRUE(s.ok()) << s.message();
  return sink.text();
}

const json kEstimator = {
    {"reading_delay_s", 0.1}, {"reading_time_jitter_s", 0.0577}, {"recovery_samples", 8}};

// Runs the daemon on `readings_path` until the file ends.
void RunOnFile(const TempDir& dir, const std::string& readings_path, bool volts,
               DaemonConfig* config, std::string* poses_path, std::string* raw_path,
               const json& estimator = kEstimator) {
  json c = {{"layout", SourcePath("data/layouts/ic9254_nominal.json")},
            {"input",
             {{"type", "file"},
              {"path", readings_path},
              {"pace", "fast"},
              {"quantity", volts ? "volts" : "length"},
              {"exit_at_end", true}}},
            {"log_dir", dir / "logs"}};
  if (!estimator.is_null()) c["estimator"] = estimator;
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
  // The config gives the sampling: wirepose_estimate with its sampling flags.
  const std::string offline = Offline(config, readings, false, false);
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
  EXPECT_TRUE(logged == Offline(config, readings, true, false));
  // The raw log holds readings in layout units: its replay needs no --volts.
  EXPECT_TRUE(Offline(config, raw_path, false) == logged);
}

TEST(DaemonReplay, TheFilesSamplingColumnsAreAppliedAsOffline) {
  // wirepose_simulate's readings say how they were sampled (the paper's 5 Hz
  // sample-and-hold); with no sampling in the config the daemon applies them
  // as wirepose_estimate does without its sampling flags.
  TempDir dir;
  const std::string readings = dir / "held.csv";
  Simulated(readings, false, "");
  const std::string text = ReadText(readings);
  ASSERT_NE(text.substr(0, text.find('\n')).find(",reading_delay_s,reading_time_jitter_s"),
            std::string::npos);
  DaemonConfig config;
  std::string poses_path, raw_path;
  RunOnFile(dir, readings, false, &config, &poses_path, &raw_path, json({{"recovery_samples", 8}}));
  ASSERT_TRUE(config.input.sampling.present);
  EXPECT_TRUE(config.input.sampling.applied);
  // The simulator's hold at 5 Hz: delay half a period (docs/SIMULATOR.md).
  EXPECT_EQ(config.estimator.reading_delay_s, 0.1);
  EXPECT_GT(config.estimator.reading_time_jitter_s, 0.0);
  const std::string logged = ReadText(poses_path);
  EXPECT_TRUE(logged == Offline(config, readings, false));
  // The columns change the poses: ignoring them would not pass the check above.
  DaemonConfig ignoring = config;
  ignoring.estimator = PoseEstimatorOptions();
  ignoring.estimator.recovery_samples = 8;
  EXPECT_FALSE(logged == Offline(ignoring, readings, false, false));
  // The session's options (the applied sampling among them) replay the raw log.
  EXPECT_TRUE(Offline(config, raw_path, false) == logged);
  bool recorded = false;
  for (const auto& [name, value] : config.estimator_options)
    if (name == "reading_delay_s") recorded = value == "0.1";
  EXPECT_TRUE(recorded);

  // The config's own sampling wins over the file's.
  TempDir dir2;
  DaemonConfig given;
  RunOnFile(dir2, readings, false, &given, &poses_path, &raw_path,
            json({{"reading_delay_s", 0.0}, {"recovery_samples", 8}}));
  EXPECT_FALSE(given.input.sampling.applied);
  EXPECT_EQ(given.estimator.reading_delay_s, 0.0);
  EXPECT_TRUE(ReadText(poses_path) == Offline(given, readings, false, false));
}

TEST(DaemonReplay, SamplingColumnsThatChangeStopTheFile) {
  TempDir dir;
  const std::string readings = dir / "changing.csv";
  field_test::WriteText(readings,
                        "t,T1,T2,T3,T4,reading_delay_s,reading_time_jitter_s\n"
                        "0,20.4,20.0,20.0,20.4,0.1,0.05\n"
                        "0.2,20.4,20.0,20.0,20.4,0.2,0.05\n");
  json c = {
      {"layout", SourcePath("data/layouts/ic9254_nominal.json")},
      {"input", {{"type", "file"}, {"path", readings}, {"pace", "fast"}, {"exit_at_end", true}}},
      {"log_dir", dir / "logs"}};
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &config, &errors));
  EXPECT_EQ(config.estimator.reading_delay_s, 0.1);
  EXPECT_EQ(config.estimator.reading_time_jitter_s, 0.05);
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
  EXPECT_NE(all.find("changing.csv:3: sampling columns differ from the first row's"),
            std::string::npos)
      << all;
  EXPECT_EQ(daemon.logs()->stats().pose_rows, 1u);

  // A sampling value that is not a time is a config error naming the file.
  field_test::WriteText(readings, "t,T1,T2,T3,T4,reading_delay_s\n\n0,20.4,20.0,20.0,20.4,-1\n");
  DaemonConfig bad;
  ConfigErrors bad_errors;
  EXPECT_FALSE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &bad, &bad_errors));
  ASSERT_EQ(bad_errors.messages.size(), 1u);
  EXPECT_NE(bad_errors.messages[0].find(
                "c.json: input.path: " + readings +
                ":3: column reading_delay_s: \"-1\" is not a finite number >= 0 (seconds)"),
            std::string::npos)
      << bad_errors.messages[0];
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

// A tilted machine replayed from a file with inclinometer columns: the daemon
// gives the offline poses (full-pose columns included) bit for bit, and its
// raw log, which carries roll_deg and pitch_deg, replays to them again. Rows
// with an unusable attitude (empty, beyond 45 deg, infinite) are level_assumed
// both ways.
TEST(DaemonReplay, InclinometerFileAndItsRawLogReplayBitForBit) {
  TempDir dir;
  json layout_json = json::parse(ReadText(SourcePath("data/layouts/ic9254_nominal.json")));
  layout_json["inclinometer"] = {{"sigma_deg", 0.1}, {"roll_offset_deg", 0.3}};
  const std::string layout_path = dir / "tilt.json";
  field_test::WriteText(layout_path, layout_json.dump());
  Layout layout;
  ASSERT_TRUE(LoadLayout(layout_path, &layout).ok());
  Maneuver m;
  ASSERT_TRUE(Maneuver::Reference("crosscut", &m));
  SimulationOptions options;
  options.seed = 6;
  options.seam.kind = SeamKind::kGradient;
  options.seam.slope_deg = 5.0;
  options.seam.direction_deg = 20.0;
  options.inclinometer.enabled = true;
  options.inclinometer.roll_offset_deg = 0.3;
  SimulationResult run;
  const Trajectory traj = Trajectory::FromManeuver(m);
  ASSERT_TRUE(Simulate(layout, traj, traj.SampleTimes(5.0), options, &run).ok());
  // Unusable attitudes on three rows (data rows 40, 41, 42).
  std::istringstream in(SimulatedReadingsCsv(layout, run, false));
  std::string line, text;
  std::getline(in, line);
  ASSERT_NE(line.find(",roll_deg,pitch_deg"), std::string::npos) << line;
  text = line + "\n";
  for (int row = 0; std::getline(in, line); ++row) {
    std::vector<std::string> f;
    std::istringstream fields(line);
    std::string v;
    while (std::getline(fields, v, ',')) f.push_back(v);
    if (row == 40) f[5] = "";     // roll missing
    if (row == 41) f[6] = "50";   // pitch beyond 45 deg
    if (row == 42) f[5] = "inf";  // not finite
    std::string joined;
    for (size_t k = 0; k < f.size(); ++k) joined += (k ? "," : "") + f[k];
    // A trailing empty field is dropped by getline: keep the column count.
    text += joined + (line.back() == ',' ? "," : "") + "\n";
  }
  const std::string readings = dir / "tilted.csv";
  field_test::WriteText(readings, text);

  json c = {
      {"layout", layout_path},
      {"input", {{"type", "file"}, {"path", readings}, {"pace", "fast"}, {"exit_at_end", true}}},
      {"log_dir", dir / "logs"},
      {"estimator", {{"recovery_samples", 8}}}};
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &config, &errors))
      << errors.messages[0];
  Daemon daemon(config, [](int, const std::string&) {});
  ASSERT_TRUE(daemon.Start().ok());
  ASSERT_TRUE(field_test::WaitFor([&] { return daemon.finished(); }, 20000));
  daemon.Stop();
  ASSERT_FALSE(daemon.input_failed());
  const std::string logged = ReadText(daemon.logs()->poses_path());
  const std::string raw = ReadText(daemon.logs()->raw_path());
  EXPECT_GT(std::count(logged.begin(), logged.end(), '\n'), 300);
  // The full-pose columns, and the raw log's inclinometer columns.
  EXPECT_NE(logged.substr(0, logged.find('\n')).find(",z,roll_deg,pitch_deg,"), std::string::npos);
  const std::string raw_header = raw.substr(0, raw.find('\n'));
  EXPECT_EQ(raw_header,
            "t,T1,T2,T3,T4,roll_deg,pitch_deg,t_received,raw_T1,raw_T2,raw_T3,raw_T4,"
            "raw_roll_deg,raw_pitch_deg,ad_T1,ad_T2,ad_T3,ad_T4,ad_roll_deg,ad_pitch_deg");
  EXPECT_TRUE(logged == Offline(config, readings, false))
      << "the daemon's poses differ from the offline run";
  EXPECT_TRUE(Offline(config, daemon.logs()->raw_path(), false) == logged)
      << "the raw log does not replay to the logged poses";
  // The attitude was measured (and not level) on most rows, taken as level
  // on the three bad ones.
  CsvTable table;
  ASSERT_TRUE(ParseCsvTable(logged, "poses", &table).ok());
  const int attitude = table.Column("attitude"), roll = table.Column("roll_deg"),
            pitch = table.Column("pitch_deg"), message = table.Column("message");
  ASSERT_GE(attitude, 0);
  int inclinometer = 0, tilted = 0;
  const int n = static_cast<int>(table.rows.size());
  for (int r = 0; r < n; ++r) {
    if (table.rows[r][attitude] != "inclinometer") continue;
    ++inclinometer;
    double a = 0, b = 0;
    ASSERT_TRUE(table.GetDouble(r, roll, &a).ok());
    ASSERT_TRUE(table.GetDouble(r, pitch, &b).ok());
    if (std::fabs(a) + std::fabs(b) > 1.0) ++tilted;
  }
  EXPECT_EQ(inclinometer, n - 3);
  EXPECT_GT(tilted, n / 2);
  for (int row : {40, 41, 42}) {
    EXPECT_EQ(table.rows[row][attitude], "level_assumed") << row;
    EXPECT_NE(table.rows[row][message].find("machine taken as level"), std::string::npos)
        << table.rows[row][message];
  }
  // The raw log says why, per axis.
  EXPECT_NE(raw.find(",no_data,ok\n"), std::string::npos);       // row 40: roll empty
  EXPECT_NE(raw.find(",ok,beyond_limit\n"), std::string::npos);  // row 41
  EXPECT_NE(raw.find(",bad_value,ok\n"), std::string::npos);     // row 42
}

// The estimator's full pose from the cables (no inclinometer; main's
// full_pose_from_cables on a 3-D layout): the daemon's poses log has the
// full-pose columns as wirepose_estimate writes them, and the session's flags
// carry the option, so the raw log replays bit for bit.
TEST(DaemonReplay, FullPoseFromTheCablesReplaysBitForBit) {
  TempDir dir;
  const std::string layout_path = SourcePath("data/layouts/ic9254_ten_3d.json");
  Layout layout;
  ASSERT_TRUE(LoadLayout(layout_path, &layout).ok());
  // Down a 5 deg gradient along +x, rolling gently (5 Hz), exact readings.
  std::string text = "t";
  for (const Transducer& t : layout.transducers) text += "," + t.id;
  text += "\n";
  for (int k = 0; k < 60; ++k) {
    const double t = 0.2 * k, x = 12 + 0.5 * t;
    const Pose3 truth(x, 0.3 * std::sin(0.1 * t), -std::tan(DegToRad(5)) * x,
                      DegToRad(2 * std::sin(0.2 * t)), DegToRad(5),
                      DegToRad(5 * std::sin(0.05 * t)));
    Eigen::VectorXd r;
    PredictReadings3(layout, truth, &r);
    text += ShortestRoundTrip(t);
    for (int i = 0; i < r.size(); ++i) text += "," + ShortestRoundTrip(r[i]);
    text += "\n";
  }
  const std::string readings = dir / "seam.csv";
  field_test::WriteText(readings, text);
  json c = {
      {"layout", layout_path},
      {"input", {{"type", "file"}, {"path", readings}, {"pace", "fast"}, {"exit_at_end", true}}},
      {"log_dir", dir / "logs"},
      {"estimator", {{"full_pose_from_cables", true}}}};
  DaemonConfig config;
  ConfigErrors errors;
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &config, &errors))
      << errors.messages[0];
  EXPECT_TRUE(config.estimator_not_in_flags.empty());
  EXPECT_NE(std::find(config.estimator_flags.begin(), config.estimator_flags.end(),
                      "--full_pose_from_cables=true"),
            config.estimator_flags.end());
  EXPECT_TRUE(FullPoseOutputs(config));
  Daemon daemon(config, [](int, const std::string&) {});
  ASSERT_TRUE(daemon.Start().ok());
  ASSERT_TRUE(field_test::WaitFor([&] { return daemon.finished(); }, 20000));
  daemon.Stop();
  const std::string logged = ReadText(daemon.logs()->poses_path());
  EXPECT_NE(logged.substr(0, logged.find('\n')).find(",z,roll_deg,pitch_deg,"), std::string::npos);
  EXPECT_GT(std::count(logged.begin(), logged.end(), '\n'), 50);
  EXPECT_NE(logged.find(",cables,"), std::string::npos);
  EXPECT_TRUE(logged == Offline(config, readings, false));
  EXPECT_TRUE(Offline(config, daemon.logs()->raw_path(), false) == logged);
  // No inclinometer: the raw log has no attitude columns.
  const std::string raw = ReadText(daemon.logs()->raw_path());
  EXPECT_EQ(raw.find("roll_deg"), std::string::npos);
}

}  // namespace
}  // namespace field
}  // namespace wirepose
