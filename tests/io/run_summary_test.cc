// RunSummary on hand-made rows: the counts, the alarm and invalid spans, and
// each transducer's time out of the fit with its reasons, as a field engineer
// reads them.
#include "io/run_summary.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace wirepose {
namespace {

PoseReport Report(double t, PoseStatus status, const std::vector<std::string>& reasons,
                  const std::string& message = "") {
  PoseReport r;
  r.t = t;
  r.status = status;
  r.message = message;
  for (const std::string& why : reasons) {
    TransducerReport tr;
    tr.reason = why;
    tr.used = why.empty();
    r.transducers.push_back(tr);
  }
  return r;
}

TEST(RunSummary, CountsSpansAndOutages) {
  RunSummary s({"T1", "T2", "T3", "T4"});
  // 0.0-0.4 s all in; T3 out from 0.6 s (over range, then isolated) to the
  // end; an alarm at 1.0 s; T1 missing for one row at 0.8 s; one malformed
  // row at 1.2 s (no verdict: it does not break T3's outage).
  for (int i = 0; i < 3; ++i) s.AddReport(Report(0.2 * i, PoseStatus::kOk, {"", "", "", ""}));
  s.AddReport(Report(0.6, PoseStatus::kExcluded, {"", "", "over_range", ""}, "T3 over range"));
  s.AddReport(Report(0.8, PoseStatus::kExcluded, {"missing", "", "isolated", ""}));
  s.AddReport(Report(1.0, PoseStatus::kAlarm, {"", "", "isolated", ""}, "not isolable"));
  s.AddMalformed(1.2, "r.csv:8: column T2: reading \"12.3.4\" is not a number");
  s.AddReport(Report(1.4, PoseStatus::kExcluded, {"", "", "recovering", ""}));
  EXPECT_EQ(s.rows(), 8);
  EXPECT_EQ(s.count(PoseStatus::kOk), 3);
  EXPECT_EQ(s.count(PoseStatus::kExcluded), 3);
  EXPECT_EQ(s.count(PoseStatus::kAlarm), 1);
  EXPECT_EQ(s.count(PoseStatus::kInvalid), 1);
  EXPECT_EQ(s.malformed(), 1);
  ASSERT_EQ(s.outages().size(), 2u);
  const RunSummary::Outage& t3 = s.outages()[0];
  EXPECT_EQ(t3.transducer, 2);
  EXPECT_DOUBLE_EQ(t3.t_first, 0.6);
  EXPECT_DOUBLE_EQ(t3.t_last, 1.4);
  EXPECT_EQ(t3.rows, 4);
  EXPECT_EQ(t3.min_in_fit, 2);  // T1 and T3 out at 0.8 s
  EXPECT_TRUE(s.OutLastRow(t3));
  EXPECT_FALSE(s.OutLastRow(s.outages()[1]));

  const std::vector<std::string> lines = s.Lines();
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0],
            "8 rows: 3 ok, 3 excluded, 1 alarm, 1 invalid (1 of them malformed input rows)");
  EXPECT_EQ(lines[1], "alarm: 1 row at 1.0 s; the first says \"not isolable\"");
  EXPECT_EQ(lines[2],
            "invalid: 1 row at 1.2 s; the first says \"r.csv:8: column T2: reading \"12.3.4\" is "
            "not a number\"");
  EXPECT_EQ(lines[3].rfind("malformed input: 1 rows written as invalid", 0), 0u) << lines[3];
  // Transducers with the most rows out first.
  EXPECT_EQ(lines[5],
            "T1 out of the fit at 0.8 s, 1 row: missing 1; down to fewer than 3 "
            "cables: no pose then");
  EXPECT_EQ(lines[4],
            "T3 out of the fit from 0.6 s to the end (1.4 s), 4 rows: over_range 1, isolated 2, "
            "recovering 1; down to fewer than 3 cables: no pose then; at 0.6 s the estimator "
            "said \"T3 over range\"");
}

TEST(RunSummary, NoRedundancyIsSaid) {
  RunSummary s({"T1", "T2", "T3", "T4"});
  s.AddReport(Report(0.0, PoseStatus::kOk, {"", "", "", ""}));
  s.AddReport(Report(30.0, PoseStatus::kExcluded, {"", "", "isolated", ""}));
  s.AddReport(Report(30.2, PoseStatus::kExcluded, {"", "", "isolated", ""}));
  const std::vector<std::string> lines = s.Lines();
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1],
            "T3 out of the fit from 30.0 s to the end (30.2 s), 2 rows: isolated 2; down to 3 "
            "cables in the fit: no redundancy, a second fault could not be detected");
}

TEST(RunSummary, ExcludedColumnAloneAndShortOutagesCounted) {
  // A poses file without why_<id> columns: the `excluded` ids are the outages.
  RunSummary s({"a", "b", "c", "d", "e"});
  for (int i = 0; i < 10; ++i) s.AddRow(i, PoseStatus::kExcluded, nullptr, i % 2 ? "b" : "b;d", "");
  ASSERT_EQ(s.outages().size(), 1u + 5u);
  const std::vector<std::string> lines = s.Lines(/*max_outages_per_transducer=*/2);
  // b: one outage over all 10 rows; d: five one-row outages, two listed.
  ASSERT_EQ(lines.size(), 1u + 1u + 2u + 1u);
  // Nothing said of redundancy: the column does not tell how many cables
  // were in the fit.
  EXPECT_EQ(lines[1], "b out of the fit from 0.0 s to the end (9.0 s), 10 rows: excluded 10");
  EXPECT_EQ(lines[2], "d out of the fit at 0.0 s, 1 row: excluded 1");
  EXPECT_EQ(lines[4], "d: 3 shorter periods out of the fit not listed (3 rows)");
}

TEST(RunSummary, ManyTransducersBrieflyOutAreOneLine) {
  // 24 ranges (the UWB dataset): each out for i + 1 rows; the 2 with most
  // rows in detail, the other 22 in one line.
  std::vector<std::string> ids;
  for (int i = 0; i < 24; ++i) ids.push_back("r" + std::to_string(i));
  RunSummary s(ids);
  for (int row = 0; row < 30; ++row) {
    std::vector<std::string> why(24);
    for (int i = 0; i < 24; ++i) why[i] = row <= i ? "missing" : "";
    s.AddRow(0.1 * row, PoseStatus::kOk, &why, "", "");
  }
  const std::vector<std::string> lines = s.Lines(1, 2);
  ASSERT_EQ(lines.size(), 1u + 2u + 1u);
  EXPECT_EQ(lines[1].rfind("r23 out of the fit from 0.0 s to 2.3 s, 24 rows: missing 24", 0), 0u)
      << lines[1];
  EXPECT_EQ(lines[2].rfind("r22 out of the fit", 0), 0u) << lines[2];
  // r0..r21 out for 1..22 rows: 253 rows.
  EXPECT_EQ(lines[3].rfind("22 more transducers out of the fit for at most 22 rows each (253 "
                           "rows in all): r21 r20",
                           0),
            0u)
      << lines[3];
}

TEST(RunSummary, WholeSampleRejectedNeitherStartsNorBreaksAnOutage) {
  RunSummary s({"T1", "T2", "T3"});
  s.AddReport(Report(0.0, PoseStatus::kExcluded, {"isolated", "", ""}));
  s.AddReport(Report(0.2, PoseStatus::kInvalid, {"unused", "unused", "unused"}));
  s.AddReport(Report(0.4, PoseStatus::kExcluded, {"isolated", "", ""}));
  ASSERT_EQ(s.outages().size(), 1u);
  EXPECT_EQ(s.outages()[0].rows, 2);
}

}  // namespace
}  // namespace wirepose
