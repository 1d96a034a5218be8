#include "layout_opt/layout_problem.h"

#include <gtest/gtest.h>

#include <string>

#include "common/file_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

using testing_util::SourcePath;

std::string ReferenceText() {
  std::string text;
  Status s = ReadFileToString(SourcePath("data/layout_problems/ic9254_reference.json"), &text);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return text;
}

// The reference text with `from` replaced by `to` (must occur).
std::string Edit(const std::string& from, const std::string& to) {
  std::string text = ReferenceText();
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

void ExpectRejected(const std::string& text, const std::string& needle) {
  LayoutProblem p;
  Status s = ParseLayoutProblemJson(text, "bad.json", ".", &p);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("bad.json: "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(needle), std::string::npos)
      << "message: " << s.message() << "\nexpected to contain: " << needle;
}

TEST(LayoutProblem, ReferenceFileMatchesScenario) {
  LayoutProblem p;
  Status s = LoadLayoutProblem(SourcePath("data/layout_problems/ic9254_reference.json"), &p);
  ASSERT_TRUE(s.ok()) << s.ToString();
  // SCENARIO.md: seam 6 ft, body 34 x 11 x 3.5 ft, boom -10..0, |y| <= 1.5.
  EXPECT_DOUBLE_EQ(p.seam_height, 6.0);
  EXPECT_DOUBLE_EQ(p.body_machine.max.x(), 34.0);
  EXPECT_DOUBLE_EQ(p.body_machine.max.y(), 5.5);
  EXPECT_DOUBLE_EQ(p.body_machine.max.z(), 3.5);
  ASSERT_EQ(p.keep_out_machine.size(), 1u);
  EXPECT_DOUBLE_EQ(p.keep_out_machine[0].min.x(), -10.0);
  ASSERT_EQ(p.maneuvers.size(), 2u);
  // advance: 1.5 * 40 / 0.54 s.
  EXPECT_NEAR(p.maneuvers[0].duration(), 1.5 * 40.0 / 0.54, 1e-9);
  ASSERT_EQ(p.pairs.size(), 4u);
  // Loop equations 3-6: T1 = A1-M9, T2 = A1-M10, T3 = A2-M9, T4 = A2-M10.
  EXPECT_EQ(p.pairs[1], std::make_pair(0, 1));
  EXPECT_EQ(p.pairs[2], std::make_pair(1, 0));
  const Layout nominal = InitialLayout(p);
  const Layout shipped = testing_util::NominalLayout();
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(nominal.anchors[i].xyz_local.isApprox(shipped.anchors[i].xyz_local));
    EXPECT_TRUE(nominal.attachments[i].xyz_machine.isApprox(shipped.attachments[i].xyz_machine));
  }
  EXPECT_DOUBLE_EQ(p.transducer.sigma, 0.0208);
}

TEST(LayoutProblem, VariantsParse) {
  for (const char* name : {"ic9254_reference_5t.json", "ic9254_reference_6t.json"}) {
    LayoutProblem p;
    Status s = LoadLayoutProblem(SourcePath(std::string("data/layout_problems/") + name), &p);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_TRUE(p.objective.one_transducer_lost);
    EXPECT_EQ(p.anchors.size(), 3u);
  }
}

TEST(LayoutProblem, ErrorsNameTheKey) {
  ExpectRejected("{ not json", "not valid JSON");
  ExpectRejected(Edit("\"mine\"", "\"mines\""), "mine: missing");
  ExpectRejected(Edit("[[-20, -10], [90, -10], [90, 10], [-20, 10]]", "[[0, 0], [1, 1]]"),
                 "mine.free_space[0]");
  ExpectRejected(Edit("\"seam_height\": 6.0", "\"seam_height\": -6.0"),
                 "mine.seam_height: must be > 0");
  ExpectRejected(Edit("{\"name\": \"advance\"}", "{\"name\": \"advancing\"}"),
                 "maneuvers[0].name: unknown maneuver");
  ExpectRejected(Edit("\"initial\": [0, -4, 4]", "\"initial\": [9, -4, 4]"),
                 "anchors[0].initial: outside the region");
  ExpectRejected(Edit("\"max\": [34, 5.5, 3.5]}", "\"max\": [34, 5.5]}"),
                 "machine.body.max: expected an array of 3 numbers");
  ExpectRejected(Edit("\"sigma\": 0.0208", "\"sigma\": 0"), "transducers.sigma: must be > 0");
  ExpectRejected(Edit("\"topology\": \"2x2\"", "\"topology\": {\"pairs\": [[\"A1\", \"M7\"]]}"),
                 "topology.pairs[0]: unknown attachment M7");
  ExpectRejected(Edit("\"topology\": \"2x2\"", "\"topology\": \"3x3\""), "topology: expected");
}

TEST(LayoutProblem, OneLostNeedsFourTransducers) {
  std::string text = Edit("\"topology\": \"2x2\"",
                          "\"topology\": {\"pairs\": [[\"A1\", \"M9\"], [\"A1\", \"M10\"], "
                          "[\"A2\", \"M9\"]]}");
  const size_t at = text.find("\"one_transducer_lost\": false");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 28, "\"one_transducer_lost\": true");
  ExpectRejected(text, "objective.one_transducer_lost: needs at least 4 transducers");
}

TEST(LayoutProblem, PoseFileManeuver) {
  const std::string csv = std::string(::testing::TempDir()) + "/layout_problem_poses.csv";
  ASSERT_TRUE(WriteFileAtomically(csv, "t,x,y,heading_deg\n0,10,0,0\n10,20,0,90\n").ok());
  LayoutProblem p;
  Status s = ParseLayoutProblemJson(
      Edit("{\"name\": \"advance\"}", "{\"name\": \"mine\", \"poses_csv\": \"" + csv + "\"}"),
      "p.json", ".", &p);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_DOUBLE_EQ(p.maneuvers[0].duration(), 10.0);
  // Linear interpolation between the rows.
  const Pose2 mid = p.maneuvers[0].PoseAt(5.0);
  EXPECT_DOUBLE_EQ(mid.x, 15.0);
  EXPECT_NEAR(RadToDeg(mid.heading_rad), 45.0, 1e-12);
  ExpectRejected(Edit("{\"name\": \"advance\"}",
                      "{\"name\": \"m\", \"poses_csv\": \"/nonexistent/poses.csv\"}"),
                 "maneuvers[0].poses_csv");
}

}  // namespace
}  // namespace wirepose
