// The daemon's logs: raw rows read back to the same doubles, whole-line
// appends, reopen after logrotate, the session record.
#include "field/run_log.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "io/readings_csv.h"
#include "tests/field/field_test_util.h"

namespace wirepose {
namespace field {
namespace {

using field_test::ReadText;
using field_test::SourcePath;
using field_test::TempDir;

Layout Nominal() {
  Layout layout;
  EXPECT_TRUE(LoadLayout(SourcePath("data/layouts/ic9254_nominal.json"), &layout).ok());
  return layout;
}

InputSample AwkwardSample() {
  InputSample s;
  s.sequence = 3;
  s.t = 1797295390.4464612;
  s.t_received = 1797295390.4465206;
  s.readings.resize(4);
  s.readings << 0.1 + 0.2, 1.0 / 3.0, std::numeric_limits<double>::quiet_NaN(), 1e-300;
  s.raw.resize(4);
  s.raw << 16624, 65535, 0, -3.5;
  s.health = {ChannelHealth::kOk, ChannelHealth::kOk, ChannelHealth::kBurnout, ChannelHealth::kOk};
  s.status_code = {0, 0, 1, 0};
  return s;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

TEST(RawLog, RowsReadBackToTheSameDoubles) {
  const Layout layout = Nominal();
  const InputSample s = AwkwardSample();
  std::string row;
  AppendRawLogRow(s, &row);
  EXPECT_EQ(row,
            "1797295390.4464612,0.30000000000000004,0.3333333333333333,,1e-300,"
            "1797295390.4465206,16624,65535,0,-3.5,ok,ok,burnout,ok\n");
  const std::string header = RawLogHeader(layout);
  EXPECT_EQ(header,
            "t,T1,T2,T3,T4,t_received,raw_T1,raw_T2,raw_T3,raw_T4,ad_T1,ad_T2,ad_T3,ad_T4\n");
  // The readings parser (wirepose_estimate's) takes it as a readings CSV.
  ReadingsParser parser;
  ASSERT_TRUE(parser.Init(header.substr(0, header.size() - 1), layout, "raw.csv").ok());
  double t = 0;
  Eigen::VectorXd r;
  ASSERT_TRUE(parser.Parse(row.substr(0, row.size() - 1), 2, &t, &r).ok());
  EXPECT_TRUE(SameBits(t, s.t));
  for (int i = 0; i < 4; ++i) {
    if (std::isnan(s.readings[i])) {
      EXPECT_TRUE(std::isnan(r[i]));
    } else {
      EXPECT_TRUE(SameBits(r[i], s.readings[i])) << i;
    }
  }
}

TEST(AppendLog, HeaderOnceWholeLinesReopenAfterRotation) {
  TempDir dir;
  const std::string path = dir / "a.csv";
  AppendLog log;
  ASSERT_TRUE(log.Open(path, "h\n").ok());
  ASSERT_TRUE(log.Append("1\n").ok());
  EXPECT_EQ(ReadText(path), "h\n1\n");  // on disk at once: no user-space buffer
  // Reopen in place: appended, no second header.
  ASSERT_TRUE(log.Reopen().ok());
  ASSERT_TRUE(log.Append("2\n").ok());
  EXPECT_EQ(ReadText(path), "h\n1\n2\n");
  // logrotate moves the file away, then SIGHUP: a fresh file with a header.
  ASSERT_EQ(::rename(path.c_str(), (path + ".1").c_str()), 0);
  ASSERT_TRUE(log.Append("3\n").ok());  // still the old file until reopened
  ASSERT_TRUE(log.Reopen().ok());
  ASSERT_TRUE(log.Append("4\n").ok());
  EXPECT_EQ(ReadText(path + ".1"), "h\n1\n2\n3\n");
  EXPECT_EQ(ReadText(path), "h\n4\n");
  // A path that cannot be opened is one clear error.
  AppendLog bad;
  const Status s = bad.Open(dir / "no/such/dir/x.csv", "h\n");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot open for appending"), std::string::npos);
}

TEST(RunLogs, SessionFilesAndRecord) {
  TempDir dir;
  DaemonConfig config;
  ConfigErrors errors;
  nlohmann::json c = nlohmann::json::parse(ReadText(SourcePath("data/field/wireposed.json")));
  c["layout"] = SourcePath("data/layouts/ic9254_nominal.json");
  c["log_dir"] = dir / "logs/deeper";
  ASSERT_TRUE(ParseDaemonConfig(c.dump(), "c.json", dir.path(), &config, &errors));
  RunLogs logs(config.layout);
  ASSERT_TRUE(logs.Open(config, 1797295390.25).ok());
  EXPECT_EQ(logs.raw_path(), dir / "logs/deeper/raw-20261215T004310Z.csv");
  EXPECT_EQ(logs.poses_path(), dir / "logs/deeper/poses-20261215T004310Z.csv");
  logs.AppendRaw(AwkwardSample());
  EXPECT_EQ(logs.stats().raw_rows, 1u);
  const nlohmann::json session = nlohmann::json::parse(ReadText(logs.session_path()));
  EXPECT_EQ(session["raw_log"], "raw-20261215T004310Z.csv");
  EXPECT_EQ(session["layout"], "layout-20261215T004310Z.json");
  EXPECT_EQ(ReadText(dir / "logs/deeper/layout-20261215T004310Z.json"), config.layout_text);
  const std::string replay = session["replay"];
  EXPECT_EQ(replay.rfind("wirepose_estimate --layout=layout-20261215T004310Z.json "
                         "--readings=raw-20261215T004310Z.csv --poses=",
                         0),
            0u)
      << replay;
  EXPECT_NE(replay.find("--reading_delay_s=0.1 "), std::string::npos);
  EXPECT_EQ(session["estimator_flags"].size(), 22u);
  EXPECT_EQ(session["estimator_options"].size(), EstimatorKeys().size());
  EXPECT_EQ(session["estimator_options"]["reading_delay_s"], "0.1");
  // A second session in the same second gets its own files.
  RunLogs again(config.layout);
  ASSERT_TRUE(again.Open(config, 1797295390.75).ok());
  EXPECT_EQ(again.raw_path(), dir / "logs/deeper/raw-20261215T004310Z-2.csv");
}

}  // namespace
}  // namespace field
}  // namespace wirepose
