#include "estimator/layout.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "common/file_util.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

// A valid base layout, edited by each test to break one rule.
std::string Base(const std::string& units = "ft", const std::string& t1_extra = "",
                 const std::string& a2 = "[0, 4, 0]") {
  return R"({"name": "x", "units": ")" + units + R"(",
  "anchors": [{"id": "A1", "xyz": [0, -4, 0]}, {"id": "A2", "xyz": )" +
         a2 + R"(}],
  "attachments": [{"id": "M9", "xyz": [0, 4, 0]}, {"id": "M10", "xyz": [0, -4, 0]}],
  "transducers": [
    {"id": "T1", "anchor": "A1", "attachment": "M9", "range": 62.5, "sigma": 0.02)" +
         t1_extra + R"(},
    {"id": "T2", "anchor": "A1", "attachment": "M10", "range": 62.5, "sigma": 0.02},
    {"id": "T3", "anchor": "A2", "attachment": "M9", "range": 62.5, "sigma": 0.02}]})";
}

Status Parse(const std::string& text) {
  Layout layout;
  return ParseLayoutJson(text, "bad.json", &layout);
}

void ExpectRejected(const std::string& text, const std::string& needle) {
  Status s = Parse(text);
  EXPECT_FALSE(s.ok()) << text;
  EXPECT_NE(s.message().find("bad.json: "), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(needle), std::string::npos)
      << "message: " << s.message() << "\nexpected to contain: " << needle;
}

TEST(Layout, NominalFileMatchesScenario) {
  const Layout layout = testing_util::NominalLayout();
  ASSERT_EQ(layout.num_transducers(), 4);
  EXPECT_EQ(layout.units, LengthUnit::kFeet);
  // SCENARIO.md: A1 = (0,-4,4), M9 = (0,4,3.5), T1 = A1-M9, T4 = A2-M10.
  EXPECT_EQ(layout.anchors[layout.transducers[0].anchor].id, "A1");
  EXPECT_EQ(layout.attachments[layout.transducers[0].attachment].id, "M9");
  EXPECT_EQ(layout.anchors[layout.transducers[3].anchor].id, "A2");
  EXPECT_EQ(layout.attachments[layout.transducers[3].attachment].id, "M10");
  EXPECT_DOUBLE_EQ(layout.AnchorOf(0).z(), 4.0);
  EXPECT_DOUBLE_EQ(layout.AttachmentOf(0).z(), 3.5);
  EXPECT_DOUBLE_EQ(layout.transducers[0].range, 62.5);
  EXPECT_DOUBLE_EQ(layout.transducers[0].sigma, 0.0208);
  ASSERT_TRUE(layout.transducers[0].calibration.has_value());
  // Appendix B, transducer 1: offset 0.03460 V, 0.012947 V/in = 0.155364 V/ft.
  EXPECT_DOUBLE_EQ(layout.transducers[0].calibration->slope_v_per_unit, 0.155364);
}

TEST(Layout, AcceptsEveryUnitAndTheBase) {
  EXPECT_TRUE(Parse(Base("ft")).ok()) << Parse(Base("ft")).message();
  EXPECT_TRUE(Parse(Base("in")).ok());
  EXPECT_TRUE(Parse(Base("m")).ok());
}

TEST(Layout, RejectsEachBadInputWithFileKeyAndReason) {
  ExpectRejected(Base("yards"), "units: unknown unit \"yards\"");
  ExpectRejected("{not json", "not valid JSON");
  ExpectRejected("[1, 2]", "top level must be a JSON object");
  // A repeated key: nlohmann keeps the last value, here 0.
  ExpectRejected(Base("ft", R"(, "sigma": 0)"), "transducers[0].sigma: must be > 0");
  ExpectRejected(Base("ft", "", "[0, -4, 0]"), "coincides with anchor \"A1\"");
  ExpectRejected(Base("ft", "", "[0, 4, 1, 2]"), "anchors[1].xyz: must be an array of 3");
}

TEST(Layout, RejectsNonPositiveSigmaAndRange) {
  std::string t = Base();
  std::string s0 = t;
  s0.replace(s0.find("\"sigma\": 0.02"), 13, "\"sigma\": -1.0");
  ExpectRejected(s0, "transducers[0].sigma: must be > 0");
  std::string r0 = t;
  r0.replace(r0.find("\"range\": 62.5"), 13, "\"range\": 0.00");
  ExpectRejected(r0, "transducers[0].range: must be > 0");
}

TEST(Layout, RejectsDuplicateAndDanglingIds) {
  std::string t = Base();
  std::string dup = t;
  dup.replace(dup.find("\"id\": \"T2\""), 10, "\"id\": \"T1\"");
  ExpectRejected(dup, "duplicate id \"T1\"");
  std::string dangling = t;
  dangling.replace(dangling.find("\"anchor\": \"A2\""), 14, "\"anchor\": \"A9\"");
  ExpectRejected(dangling, "transducers[2].anchor: \"A9\" is not the id of any anchor");
  std::string dangling_att = t;
  dangling_att.replace(dangling_att.find("\"attachment\": \"M10\""), 19, "\"attachment\": \"MX\"");
  ExpectRejected(dangling_att, "transducers[1].attachment: \"MX\"");
  std::string dup_anchor = t;
  dup_anchor.replace(dup_anchor.find("\"id\": \"A2\""), 10, "\"id\": \"A1\"");
  ExpectRejected(dup_anchor, "anchors[1].id: duplicate id \"A1\"");
}

TEST(Layout, RejectsNonFiniteNumbers) {
  // JSON has no NaN literal; a huge number overflows to infinity.
  ExpectRejected(Base("ft", "", "[0, 1e999, 0]"), "");  // parser or finiteness check
  std::string t = Base();
  t.replace(t.find("[0, -4, 0]"), 10, "[0, \"x\", 0]");
  ExpectRejected(t, "anchors[0].xyz[1]: must be a number");
}

TEST(Layout, RejectsIdsThatCannotBeCsvColumns) {
  std::string t = Base();
  t.replace(t.find("\"id\": \"T2\""), 10, "\"id\": \"T,2\"");
  ExpectRejected(t, "transducers[1].id: \"T,2\" cannot be a CSV column name");
}

TEST(Layout, RejectsCoordinatesTooLargeToCompare) {
  // 1e308 is finite, but the layout's extent (a norm) overflows.
  ExpectRejected(Base("ft", "", "[1e308, 1e308, 0]"), "coordinates too large");
}

TEST(Layout, RejectsFewerThanThreeTransducers) {
  std::string t = Base();
  const size_t cut = t.find(",\n    {\"id\": \"T3\"");
  const size_t end = t.find("}]}");
  t.erase(cut, end + 1 - cut);
  ExpectRejected(t, "transducers: 2 given, at least 3 are needed");
}

TEST(Layout, RejectsCoincidentAttachments) {
  std::string t = Base();
  const std::string m10 = "{\"id\": \"M10\", \"xyz\": [0, -4, 0]}";
  t.replace(t.find(m10), m10.size(), "{\"id\": \"M10\", \"xyz\": [0, 4, 0]}");
  ExpectRejected(t, "attachment \"M10\" coincides with attachment \"M9\"");
}

TEST(Layout, MissingKeysAreNamed) {
  std::string t = Base();
  t.replace(t.find("\"units\": \"ft\","), 14, "");
  ExpectRejected(t, "units: missing");
  std::string s = Base();
  s.replace(s.find(", \"sigma\": 0.02}"), 16, "}");
  ExpectRejected(s, "transducers[0].sigma: missing");
}

TEST(Layout, RoundTripsThroughJson) {
  Layout layout = testing_util::NominalLayout();
  layout.transducers[2].zero_length = 1.25;
  layout.transducers[2].scale = 0.999;
  layout.time_offset_s = 0.05;
  Layout again;
  ASSERT_TRUE(ParseLayoutJson(LayoutToJson(layout), "rt", &again).ok());
  EXPECT_EQ(again.name, layout.name);
  EXPECT_DOUBLE_EQ(again.transducers[2].zero_length, 1.25);
  EXPECT_DOUBLE_EQ(again.transducers[2].scale, 0.999);
  EXPECT_DOUBLE_EQ(again.time_offset_s, 0.05);
  EXPECT_EQ(again.AnchorOf(3), layout.AnchorOf(3));
  EXPECT_DOUBLE_EQ(again.transducers[3].calibration->offset_v, 0.02780);
}

TEST(Layout, MissingFileIsNotFound) {
  Layout layout;
  Status s = LoadLayout("/nonexistent/layout.json", &layout);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
}

TEST(FileUtil, AbandonedOutputLeavesNoFile) {
  const std::string path = ::testing::TempDir() + "/wirepose_atomic_test.txt";
  std::remove(path.c_str());
  {
    AtomicOutputFile out;
    ASSERT_TRUE(out.Open(path).ok());
    ASSERT_TRUE(out.Write("half").ok());
  }
  std::string contents;
  EXPECT_FALSE(ReadFileToString(path, &contents).ok());
  ASSERT_TRUE(WriteFileAtomically(path, "whole\n").ok());
  ASSERT_TRUE(ReadFileToString(path, &contents).ok());
  EXPECT_EQ(contents, "whole\n");
  std::remove(path.c_str());
}

}  // namespace
}  // namespace wirepose
