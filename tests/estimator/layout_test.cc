#include "estimator/layout.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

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
  // "bad.json: ..." or, for a syntax error, "bad.json:LINE:COLUMN: ...".
  EXPECT_EQ(s.message().rfind("bad.json:", 0), 0u) << s.message();
  EXPECT_EQ(s.message().find('\n'), std::string::npos) << "one line: " << s.message();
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
  ExpectRejected("[1, 2]", "top level must be a JSON object");
  // A repeated key is refused (nlohmann alone would keep the last value).
  ExpectRejected(Base("ft", R"(, "sigma": 0)"), "key \"sigma\" appears twice");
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

// Replaces the first occurrence of `from` (which must be there) by `to`.
std::string Edit(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(Layout, SyntaxErrorsGiveLineAndColumn) {
  // Line 2, column 3: the parser stops at the bad token.
  Status s = Parse("{\"units\": \"ft\",\n  oops}");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("bad.json:2:", 0), 0u) << s.message();
  EXPECT_NE(s.message().find("not valid JSON"), std::string::npos) << s.message();
}

// Issue 17: a typo in a key must not pass silently (the zero length would stay
// 0 and every pose be wrong).
TEST(Layout, UnknownKeysAreRefusedWithPathAndSuggestion) {
  ExpectRejected(Base("ft", R"(, "zero_lenght": 1.5)"),
                 "transducers[0].zero_lenght: unknown key (did you mean \"zero_length\"?)");
  ExpectRejected(Edit(Base(), R"("name": "x")", R"("nmae": "x")"),
                 "nmae: unknown key (did you mean \"name\"?)");
  ExpectRejected(Edit(Base(), R"({"id": "A2", "xyz")", R"({"id": "A2", "xzy": [1, 2, 3], "xyz")"),
                 "anchors[1].xzy: unknown key (did you mean \"xyz\"?)");
  ExpectRejected(
      Edit(Base(), R"({"id": "M10", "xyz")", R"({"id": "M10", "xyz_sigmas": [1, 1, 1], "xyz")"),
      "attachments[1].xyz_sigmas: unknown key (did you mean \"xyz_sigma\"?)");
  ExpectRejected(
      Base("ft", R"(, "calibration": {"offset_v": 0, "slope_v_per_unit": 1, "slope": 2})"),
      "transducers[0].calibration.slope: unknown key");
  ExpectRejected(
      Edit(
          Base(), R"("name": "x")",
          R"("name": "x", "calibration_region": {"hull": [[0, 0]], "heading_deg": [0, 10], "hul": 1})"),
      "calibration_region.hul: unknown key (did you mean \"hull\"?)");
  ExpectRejected(
      Edit(
          Base(), R"("name": "x")",
          R"("name": "x", "calibration_covariance": {"parameters": [], "matrix": [], "matrx": 1})"),
      "calibration_covariance.matrx: unknown key (did you mean \"matrix\"?)");
}

TEST(Layout, CommentKeysAreIgnoredAtEveryLevel) {
  std::string t = Base("ft", R"(, "x-serial": "SN 123", "calibration": {"offset_v": 0,
      "slope_v_per_unit": 1, "x-bench": "appendix A"})");
  t = Edit(t, R"("name": "x")", R"("x-note": {"any": [1, "thing"]}, "name": "x")");
  t = Edit(t, R"({"id": "A1", )", R"({"x-surveyed": "2024-03-01", "id": "A1", )");
  t = Edit(t, R"({"id": "M9", )", R"({"x-bracket": 7, "id": "M9", )");
  Layout layout;
  Status s = ParseLayoutJson(t, "c.json", &layout);
  EXPECT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(layout.num_transducers(), 3);
}

TEST(Layout, PriorsAreReadWrittenAndOptional) {
  std::string t = Edit(Base(), R"({"id": "A1", "xyz": [0, -4, 0]})",
                       R"({"id": "A1", "xyz": [0, -4, 0], "xyz_sigma": [0.01, 0.02, 0]})");
  t = Edit(t, R"({"id": "M10", "xyz": [0, -4, 0]})",
           R"({"id": "M10", "xyz": [0, -4, 0], "xyz_sigma": [0.05, 0.05, 0.1]})");
  t = Edit(t, R"("sigma": 0.02})",
           R"("sigma": 0.02, "zero_length_sigma": 0.3, "scale_sigma": 0.002})");
  Layout layout;
  ASSERT_TRUE(ParseLayoutJson(t, "p.json", &layout).ok())
      << ParseLayoutJson(t, "p.json", &layout).message();
  ASSERT_TRUE(layout.anchors[0].xyz_sigma.has_value());
  EXPECT_EQ(*layout.anchors[0].xyz_sigma, Eigen::Vector3d(0.01, 0.02, 0.0));
  EXPECT_FALSE(layout.anchors[1].xyz_sigma.has_value());
  EXPECT_FALSE(layout.attachments[0].xyz_sigma.has_value());
  EXPECT_EQ(*layout.attachments[1].xyz_sigma, Eigen::Vector3d(0.05, 0.05, 0.1));
  // The first "sigma": 0.02} is T1's.
  EXPECT_EQ(*layout.transducers[0].zero_length_sigma, 0.3);
  EXPECT_EQ(*layout.transducers[0].scale_sigma, 0.002);
  EXPECT_FALSE(layout.transducers[1].zero_length_sigma.has_value());
  EXPECT_FALSE(layout.transducers[2].scale_sigma.has_value());
  const std::string written = LayoutToJson(layout);
  EXPECT_NE(written.find(R"("xyz_sigma": [0.01, 0.02, 0])"), std::string::npos) << written;
  EXPECT_NE(written.find(R"("zero_length_sigma": 0.3, "scale_sigma": 0.002)"), std::string::npos)
      << written;
  Layout again;
  ASSERT_TRUE(ParseLayoutJson(written, "again", &again).ok());
  EXPECT_EQ(LayoutToJson(again), written);
  // No prior anywhere: none written.
  EXPECT_EQ(LayoutToJson(testing_util::NominalLayout()).find("sigma\": ["), std::string::npos);
}

// Issue 12: the optional inclinometer (FORMATS.md) is read, written back and
// checked; its keys are strict like every other object's.
TEST(Layout, InclinometerIsReadWrittenAndChecked) {
  auto with = [](const std::string& inc) {
    std::string t = Base();
    return t.substr(0, t.size() - 1) + ", \"inclinometer\": " + inc + "}";
  };
  Layout layout;
  ASSERT_TRUE(ParseLayoutJson(
                  with(R"({"sigma_deg": 0.2, "roll_offset_deg": -1.5, "pitch_offset_deg": 0.25})"),
                  "i.json", &layout)
                  .ok());
  ASSERT_TRUE(layout.inclinometer.has_value());
  EXPECT_EQ(layout.inclinometer->sigma_deg, 0.2);
  EXPECT_EQ(layout.inclinometer->roll_offset_deg, -1.5);
  EXPECT_EQ(layout.inclinometer->pitch_offset_deg, 0.25);
  Layout again;
  ASSERT_TRUE(ParseLayoutJson(LayoutToJson(layout), "again", &again).ok());
  ASSERT_TRUE(again.inclinometer.has_value());
  EXPECT_EQ(again.inclinometer->roll_offset_deg, -1.5);
  // Defaults: SCENARIO.md's 0.1 deg, no offsets.
  ASSERT_TRUE(ParseLayoutJson(with("{}"), "i.json", &layout).ok());
  EXPECT_EQ(layout.inclinometer->sigma_deg, 0.1);
  EXPECT_EQ(layout.inclinometer->roll_offset_deg, 0.0);
  ASSERT_TRUE(ParseLayoutJson(Base(), "i.json", &layout).ok());
  EXPECT_FALSE(layout.inclinometer.has_value());
  EXPECT_EQ(LayoutToJson(layout).find("inclinometer"), std::string::npos);
  ExpectRejected(with(R"({"sigma_deg": 0})"), "inclinometer.sigma_deg");
  ExpectRejected(with(R"({"sigma_deg": -0.1})"), "inclinometer.sigma_deg");
  ExpectRejected(with(R"({"roll_offset_deg": 50})"), "roll_offset_deg");
  ExpectRejected(with(R"({"sigma_deg": "0.1"})"), "sigma_deg");
  ExpectRejected(with(R"({"sigma_degs": 0.1})"), "sigma_deg");  // did-you-mean
  ExpectRejected(with("[0.1]"), "inclinometer: must be an object");
}

// Issue 12: the optional footprint (FORMATS.md) is read, written back and
// checked; the shipped IC 9254 layouts carry SCENARIO.md's body.
TEST(Layout, FootprintIsReadWrittenAndChecked) {
  auto with = [](const std::string& f) {
    std::string t = Base();
    return t.substr(0, t.size() - 1) + ", \"footprint\": " + f + "}";
  };
  Layout layout;
  ASSERT_TRUE(ParseLayoutJson(with(R"({"x": [-1, 33], "y": [-5, 6]})"), "f.json", &layout).ok());
  ASSERT_TRUE(layout.footprint.has_value());
  EXPECT_EQ(layout.footprint->centre(), Eigen::Vector2d(16.0, 0.5));
  Layout again;
  ASSERT_TRUE(ParseLayoutJson(LayoutToJson(layout), "again", &again).ok());
  ASSERT_TRUE(again.footprint.has_value());
  EXPECT_EQ(again.footprint->x_min, -1.0);
  EXPECT_EQ(again.footprint->y_max, 6.0);
  ASSERT_TRUE(ParseLayoutJson(Base(), "f.json", &layout).ok());
  EXPECT_FALSE(layout.footprint.has_value());
  EXPECT_EQ(LayoutToJson(layout).find("footprint"), std::string::npos);
  ExpectRejected(with(R"({"x": [34, 0], "y": [-5.5, 5.5]})"), "footprint: x and y");
  ExpectRejected(with(R"({"x": [0, 34], "y": [5.5, 5.5]})"), "footprint: x and y");
  ExpectRejected(with(R"({"x": [0, 34]})"), "footprint.y: missing");
  ExpectRejected(with(R"({"x": [0, "nan"], "y": [-5.5, 5.5]})"), "footprint.x[1]");
  ExpectRejected(with(R"({"x": [0, 34, 1], "y": [-5.5, 5.5]})"), "footprint.x");
  ExpectRejected(with(R"({"x": [0, 34], "y": [-5.5, 5.5], "z": [0, 1]})"), "footprint");
  ExpectRejected(with("[0, 34]"), "footprint: must be an object");
  for (const char* name : {"ic9254_nominal.json", "ic9254_ten_3d.json"}) {
    const Layout shipped = testing_util::ShippedLayout(name);
    ASSERT_TRUE(shipped.footprint.has_value()) << name;
    EXPECT_EQ(shipped.footprint->centre(), Eigen::Vector2d(17.0, 0.0)) << name;
  }
  for (const char* name : {"ic9254_five_in.json", "ic9254_six_in.json"}) {
    const Layout shipped = testing_util::ShippedLayout(name);
    ASSERT_TRUE(shipped.footprint.has_value()) << name;
    EXPECT_EQ(shipped.footprint->centre(), Eigen::Vector2d(204.0, 0.0)) << name;  // inches
  }
}

// Issue 11: a prior that is negative, not a number or in other units than the
// layout's is refused in one line naming its key.
TEST(Layout, BadPriorsNameTheirKey) {
  auto anchor_prior = [](const std::string& value) {
    return Edit(Base(), R"({"id": "A2", "xyz": [0, 4, 0]})",
                R"({"id": "A2", "xyz": [0, 4, 0], "xyz_sigma": )" + value + "}");
  };
  ExpectRejected(anchor_prior("[0.01, -0.01, 0]"), "anchors[1].xyz_sigma[1]: must be >= 0");
  ExpectRejected(anchor_prior("[0.01, \"nan\", 0]"), "anchors[1].xyz_sigma[1]: must be a number");
  // JSON has no NaN: the literal is a syntax error, with its line and column.
  ExpectRejected(anchor_prior("[0.01, NaN, 0]"), "bad.json:2:");
  ExpectRejected(anchor_prior("[0.01, 0.01]"),
                 "anchors[1].xyz_sigma: must be an array of 3 numbers");
  ExpectRejected(anchor_prior("0.01"), "anchors[1].xyz_sigma: must be an array of 3 numbers");
  // 100 ft of survey uncertainty with 62.5 ft cables: not feet (inches?).
  ExpectRejected(anchor_prior("[100, 0.1, 0.1]"),
                 "anchors[1].xyz_sigma[0]: 100 is larger than the longest range (62.5 ft)");
  ExpectRejected(Base("ft", R"(, "zero_length_sigma": -0.5)"),
                 "transducers[0].zero_length_sigma: must be >= 0");
  ExpectRejected(Base("ft", R"(, "zero_length_sigma": 80)"),
                 "transducers[0].zero_length_sigma: 80 is larger than the transducer's range");
  ExpectRejected(Base("ft", R"(, "zero_length_sigma": "0.1")"),
                 "transducers[0].zero_length_sigma: must be a number");
  ExpectRejected(Base("ft", R"(, "scale_sigma": 2)"),
                 "transducers[0].scale_sigma: 2 is not below 0.5: a scale's 1-sigma is a fraction");
  ExpectRejected(Base("ft", R"(, "scale_sigma": -0.01)"),
                 "transducers[0].scale_sigma: must be >= 0");
  // Built in code: the same rules.
  Layout layout = testing_util::NominalLayout();
  layout.attachments[1].xyz_sigma = Eigen::Vector3d(0.1, std::nan(""), 0.1);
  Status s = ValidateLayout(layout, "code");
  EXPECT_NE(s.message().find("code: attachments[1].xyz_sigma[1]: must be finite"),
            std::string::npos)
      << s.message();
}

Layout WithRegionAndCovariance() {
  Layout layout = testing_util::NominalLayout();
  CalibrationRegion region;
  region.hull = {{10, -1}, {20, -1}, {20, 1.5}, {10, 1.5}};
  region.heading_from_deg = -5;
  region.heading_to_deg = 12.5;
  region.num_poses = 40;
  layout.calibration_region = region;
  CalibrationCovariance c;
  c.parameters = {"anchors[A1].x", "attachments[M10].z", "transducers[T3].zero_length",
                  "transducers[T1].scale", "time_offset_s"};
  c.matrix = Eigen::MatrixXd::Identity(5, 5) * 1e-4;
  c.matrix(0, 2) = c.matrix(2, 0) = -3e-5;
  c.matrix(4, 4) = 0.0208;  // a number that prints badly with 17 digits
  layout.calibration_covariance = c;
  return layout;
}

TEST(Layout, CalibrationRegionAndCovarianceRoundTrip) {
  const Layout layout = WithRegionAndCovariance();
  ASSERT_TRUE(ValidateLayout(layout, "x").ok()) << ValidateLayout(layout, "x").message();
  const std::string text = LayoutToJson(layout);
  Layout again;
  Status s = ParseLayoutJson(text, "rt", &again);
  ASSERT_TRUE(s.ok()) << s.message() << "\n" << text;
  ASSERT_TRUE(again.calibration_region.has_value());
  EXPECT_EQ(again.calibration_region->hull.size(), 4u);
  EXPECT_EQ(again.calibration_region->hull[2], Eigen::Vector2d(20, 1.5));
  EXPECT_EQ(again.calibration_region->heading_from_deg, -5);
  EXPECT_EQ(again.calibration_region->heading_to_deg, 12.5);
  EXPECT_EQ(again.calibration_region->num_poses, 40);
  ASSERT_TRUE(again.calibration_covariance.has_value());
  EXPECT_EQ(again.calibration_covariance->parameters, layout.calibration_covariance->parameters);
  EXPECT_EQ(again.calibration_covariance->matrix, layout.calibration_covariance->matrix);
  EXPECT_EQ(LayoutToJson(again), text);
  // Names resolve to the numbers they say.
  LayoutParameter p;
  ASSERT_TRUE(ParseLayoutParameterName(layout, "attachments[M10].z", &p));
  EXPECT_EQ(p.kind, LayoutParameter::Kind::kAttachment);
  EXPECT_EQ(p.index, 1);
  EXPECT_EQ(p.axis, 2);
  EXPECT_EQ(LayoutParameterName(layout, p), "attachments[M10].z");
  ASSERT_TRUE(ParseLayoutParameterName(layout, "transducers[T3].zero_length", &p));
  EXPECT_EQ(p.kind, LayoutParameter::Kind::kZeroLength);
  EXPECT_EQ(p.index, 2);
  EXPECT_FALSE(ParseLayoutParameterName(layout, "anchors[A9].x", &p));
  EXPECT_FALSE(ParseLayoutParameterName(layout, "anchors[A1].w", &p));
  EXPECT_FALSE(ParseLayoutParameterName(layout, "transducers[T1].range", &p));
}

TEST(Layout, BadRegionOrCovarianceIsRefused) {
  auto with = [](const std::string& key_value) {
    return Edit(Base(), R"("name": "x")", R"("name": "x", )" + key_value);
  };
  ExpectRejected(with(R"("calibration_region": {"hull": [], "heading_deg": [0, 1]})"),
                 "calibration_region.hull: must be a non-empty array");
  ExpectRejected(with(R"("calibration_region": {"hull": [[0, 1, 2]], "heading_deg": [0, 1]})"),
                 "calibration_region.hull[0]: must be an array of 2 numbers");
  ExpectRejected(with(R"("calibration_region": {"hull": [[0, 1]], "heading_deg": [10, 0]})"),
                 "calibration_region.heading_deg: [from, to] with 0 <= to - from <= 360");
  ExpectRejected(with(R"("calibration_region": {"hull": [[0, 1]]})"),
                 "calibration_region.heading_deg: missing");
  ExpectRejected(
      with(R"("calibration_region": {"hull": [[0, 1]], "heading_deg": [0, 1], "poses": 1.5})"),
      "calibration_region.poses: must be a count");
  ExpectRejected(
      with(R"("calibration_covariance": {"parameters": ["anchors[A1].x"], "matrix": [[1, 0]]})"),
      "calibration_covariance.matrix[0]: must be an array of 1 numbers");
  ExpectRejected(
      with(R"("calibration_covariance": {"parameters": ["anchors[A7].x"], "matrix": [[1]]})"),
      "calibration_covariance.parameters[0]: \"anchors[A7].x\" names no layout number");
  ExpectRejected(
      with(
          R"("calibration_covariance": {"parameters": ["time_offset_s", "time_offset_s"], "matrix": [[1, 0], [0, 1]]})"),
      "\"time_offset_s\" appears twice");
  ExpectRejected(
      with(
          R"("calibration_covariance": {"parameters": ["anchors[A1].x", "anchors[A1].y"], "matrix": [[1, 0.5], [0.4, 1]]})"),
      "calibration_covariance.matrix: not symmetric at [1][0]");
  ExpectRejected(
      with(
          R"("calibration_covariance": {"parameters": ["anchors[A1].x", "anchors[A1].y"], "matrix": [[1, 2], [2, 1]]})"),
      "calibration_covariance.matrix: not positive semi-definite");
  ExpectRejected(
      with(R"("calibration_covariance": {"parameters": ["anchors[A1].x"], "matrix": [[-1]]})"),
      "a variance must be >= 0");
}

// Issue 17: written layouts printed 0.020799999999999999.
TEST(Layout, WritesTheShortestNumbersThatReadBack) {
  Layout layout = testing_util::NominalLayout();
  layout.transducers[1].zero_length = 0.1 + 0.2;             // 0.30000000000000004, not 0.3
  layout.anchors[0].xyz_local.x() = 1.0812223404039582e-22;  // kept exactly: not provably 0
  const std::string text = LayoutToJson(layout);
  EXPECT_NE(text.find("\"sigma\": 0.0208"), std::string::npos) << text;
  EXPECT_EQ(text.find("0.020799999999999999"), std::string::npos) << text;
  EXPECT_NE(text.find("0.30000000000000004"), std::string::npos) << text;
  EXPECT_NE(text.find("1.0812223404039582e-22"), std::string::npos) << text;
  Layout again;
  ASSERT_TRUE(ParseLayoutJson(text, "rt", &again).ok());
  EXPECT_EQ(again.transducers[1].zero_length, layout.transducers[1].zero_length);
  EXPECT_EQ(again.anchors[0].xyz_local, layout.anchors[0].xyz_local);
}

// Property: random layouts (random doubles everywhere) read back exactly.
TEST(Layout, RandomLayoutsRoundTripExactly) {
  std::srand(7);
  auto random = [] {
    return (std::rand() / (RAND_MAX + 1.0) - 0.5) * std::pow(10.0, std::rand() % 9 - 4);
  };
  for (int trial = 0; trial < 50; ++trial) {
    Layout layout = WithRegionAndCovariance();
    for (Anchor& a : layout.anchors) a.xyz_local += Eigen::Vector3d(random(), random(), random());
    for (Attachment& a : layout.attachments) {
      a.xyz_machine += Eigen::Vector3d(random(), random(), random());
      a.xyz_sigma = Eigen::Vector3d(std::fmod(std::fabs(random()), 60.0), 0.01, 0.5);
    }
    for (Transducer& t : layout.transducers) {
      t.zero_length = random();
      t.sigma = 0.0208 + std::fabs(random()) * 1e-3;
      t.scale_sigma = std::fmod(std::fabs(random()), 0.4);
    }
    layout.calibration_covariance->matrix(1, 1) = std::fabs(random()) + 1e-3;
    ASSERT_TRUE(ValidateLayout(layout, "r").ok()) << ValidateLayout(layout, "r").message();
    const std::string text = LayoutToJson(layout);
    Layout again;
    ASSERT_TRUE(ParseLayoutJson(text, "rt", &again).ok());
    for (size_t k = 0; k < layout.anchors.size(); ++k)
      EXPECT_EQ(again.anchors[k].xyz_local, layout.anchors[k].xyz_local);
    for (size_t k = 0; k < layout.transducers.size(); ++k) {
      EXPECT_EQ(again.transducers[k].zero_length, layout.transducers[k].zero_length);
      EXPECT_EQ(again.transducers[k].sigma, layout.transducers[k].sigma);
      EXPECT_EQ(again.transducers[k].scale_sigma, layout.transducers[k].scale_sigma);
    }
    EXPECT_EQ(again.calibration_covariance->matrix, layout.calibration_covariance->matrix);
    EXPECT_EQ(LayoutToJson(again), text);
  }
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
