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
  EXPECT_EQ(s.message().rfind("bad.json:", 0), 0u) << s.message();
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
  ExpectRejected(Edit("\"mine\"", "\"mines\""), "mines: unknown key (did you mean \"mine\"?)");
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

TEST(LayoutProblem, TyposAreRefusedWithTheirPathAndTheKnownKey) {
  // issue 17: each of these was ignored (the search ran as if absent) or gave
  // an unrelated message.
  ExpectRejected(Edit("\"one_transducer_lost\"", "\"one_transducer_loss\""),
                 "bad.json: objective.one_transducer_loss: unknown key (did you mean "
                 "\"one_transducer_lost\"?)");
  ExpectRejected(Edit("\"body_clearance\"", "\"body_clearence\""),
                 "bad.json: constraints.body_clearence: unknown key (did you mean "
                 "\"body_clearance\"?)");
  ExpectRejected(Edit("\"seam_height\"", "\"seam_hieght\""),
                 "bad.json: mine.seam_hieght: unknown key (did you mean \"seam_height\"?)");
  // Every level has its keys checked.
  ExpectRejected(Edit("\"region\": {\"min\": [-20", "\"regoin\": {\"min\": [-20"),
                 "anchors[0].regoin: unknown key (did you mean \"region\"?)");
  ExpectRejected(Edit("\"min\": [-20, -10, 0]", "\"mni\": [-20, -10, 0]"),
                 "anchors[0].region.mni: unknown key (did you mean \"min\"?)");
  ExpectRejected(Edit("\"accuracy\"", "\"acuracy\""),
                 "transducers.acuracy: unknown key (did you mean \"accuracy\"?)");
  ExpectRejected(Edit("{\"name\": \"advance\"}", "{\"name\": \"advance\", \"poses\": \"a.csv\"}"),
                 "maneuvers[0].poses: unknown key");
  ExpectRejected(Edit("{\"name\": \"entry\", \"polygon\"", "{\"name\": \"entry\", \"polygons\""),
                 "mine.free_space[0].polygons: unknown key (did you mean \"polygon\"?)");
  ExpectRejected(Edit("\"keep_out\": [", "\"keepout\": ["),
                 "machine.keepout: unknown key (did you mean \"keep_out\"?)");
  ExpectRejected(Edit("\"body\": {\"min\"", "\"body\": {\"name\": \"b\", \"min\""),
                 "machine.body.name: unknown key");
  ExpectRejected(Edit("\"topology\": \"2x2\"", "\"topology\": {\"pair\": []}"),
                 "topology.pair: unknown key (did you mean \"pairs\"?)");
  ExpectRejected(Edit("\"units\": \"ft\"", "\"unit\": \"ft\""),
                 "bad.json: unit: unknown key (did you mean \"units\"?)");
}

TEST(LayoutProblem, SyntaxErrorsGiveLineAndColumn) {
  // Line 4 of the reference is `  "mine": {`; drop its colon: the parser stops
  // at column 10, the `{` where it expected ':'.
  ExpectRejected(Edit("\"mine\": {", "\"mine\" {"), "bad.json:4:10: not valid JSON");
  ExpectRejected("{\n  \"name\": \"x\",\n}", "bad.json:3:1: not valid JSON");
  ExpectRejected(Edit("\"units\": \"ft\"", "\"units\": \"ft\", \"units\": \"m\""),
                 "\"units\" appears twice");
}

TEST(LayoutProblem, XKeysAreCommentsAtAnyLevel) {
  std::string text = Edit("\"name\": \"ic9254-reference\"",
                          "\"x-note\": \"surveyed 2024-03\", \"name\": \"ic9254-reference\"");
  const size_t at = text.find("\"seam_height\"");
  ASSERT_NE(at, std::string::npos);
  text.insert(at, "\"x-why\": {\"anything\": [1, 2]}, ");
  const size_t at2 = text.find("\"id\": \"A1\"");
  ASSERT_NE(at2, std::string::npos);
  text.insert(at2, "\"x-post\": \"P7\", ");
  LayoutProblem p;
  const Status s = ParseLayoutProblemJson(text, "p.json", ".", &p);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_DOUBLE_EQ(p.seam_height, 6.0);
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
