// The estimator options table (io/estimator_options.h): one row per
// PoseEstimatorOptions member (checked against the header's own text, so a
// new field without a row fails here), setters that reach the member, type
// checks, and the estimator's own option checks behind them.
#include "io/estimator_options.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

namespace wirepose {
namespace {

// The members declared in `struct PoseEstimatorOptions { ... };` of
// estimator/pose_estimator.h, with their declared types.
std::map<std::string, std::string> MembersFromHeader() {
  std::ifstream in(std::string(WIREPOSE_SOURCE_DIR) + "/estimator/pose_estimator.h");
  EXPECT_TRUE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const size_t begin = text.find("struct PoseEstimatorOptions {");
  EXPECT_NE(begin, std::string::npos);
  const size_t end = text.find("\n};", begin);
  EXPECT_NE(end, std::string::npos);
  std::istringstream body(text.substr(begin, end - begin));
  std::map<std::string, std::string> members;
  std::string line;
  std::getline(body, line);  // the struct line
  // "  double max_gap_s = 1.0;  // ..." (one declaration per line).
  const std::regex decl(R"(^\s*([A-Za-z_][A-Za-z0-9_:<>]*)\s+([a-z_][a-z0-9_]*)\s*(=|;|\{))");
  while (std::getline(body, line)) {
    const size_t comment = line.find("//");
    const std::string code = line.substr(0, comment);
    if (code.find_first_not_of(" \t") == std::string::npos) continue;
    std::smatch m;
    if (std::regex_search(code, m, decl)) {
      // Two declarations on one line would escape the count: refuse them.
      EXPECT_EQ(code.find(','), std::string::npos) << "one member per line please: " << line;
      members[m[2]] = m[1];
    } else {
      ADD_FAILURE() << "unrecognised line in PoseEstimatorOptions: " << line;
    }
  }
  return members;
}

std::string CppType(OptionType type) {
  switch (type) {
    case OptionType::kDouble:
      return "double";
    case OptionType::kInt:
      return "int";
    case OptionType::kBool:
      return "bool";
    case OptionType::kLoss:
      return "RobustLoss";
    case OptionType::kVector2:
      return "Eigen::Vector2d";
  }
  return "?";
}

TEST(EstimatorOptions, OneRowPerMemberOfTheHeaderWithItsType) {
  const std::map<std::string, std::string> members = MembersFromHeader();
  EXPECT_GE(members.size(), 30u);  // the header had 35 when this test was written
  std::set<std::string> rows;
  for (const EstimatorOptionField& f : EstimatorOptionFields()) {
    EXPECT_TRUE(rows.insert(f.name).second) << "two rows named " << f.name;
    const auto it = members.find(f.name);
    ASSERT_NE(it, members.end()) << f.name << " is not a member of PoseEstimatorOptions";
    EXPECT_EQ(it->second, CppType(f.type)) << f.name;
    EXPECT_GT(std::string(f.meaning).size(), 10u) << f.name;
  }
  for (const auto& [name, type] : members)
    EXPECT_EQ(rows.count(name), 1u) << "PoseEstimatorOptions::" << name << " (" << type
                                    << ") has no row in io/estimator_options.cc";
}

// A valid value different from the default, per row: setting it must reach
// exactly that member (every other row keeps its default).
OptionValue OtherValue(const EstimatorOptionField& f, const PoseEstimatorOptions& defaults) {
  const OptionValue v = GetEstimatorOption(f, defaults);
  switch (f.type) {
    case OptionType::kDouble:
      // Probabilities and fractions stay in range when halved; limits that
      // default to infinity take a finite value.
      return OptionValue::Number(std::isinf(v.number) ? 7.5 : v.number == 0 ? 0.05 : v.number / 2);
    case OptionType::kInt:
      return OptionValue::Number(v.number + 1);
    case OptionType::kBool:
      return OptionValue::Bool(!v.flag);
    case OptionType::kLoss:
      return OptionValue::Text(v.text == "cauchy" ? "huber" : "cauchy");
    case OptionType::kVector2:
      return OptionValue::Vector2(v.vector[1] + 0.5, v.vector[0] - 2.0);
  }
  return v;
}

bool Same(const OptionValue& a, const OptionValue& b) {
  return OptionValueToString(a) == OptionValueToString(b);
}

TEST(EstimatorOptions, EverySetterReachesItsMemberAndOnlyIt) {
  const PoseEstimatorOptions defaults;
  for (const EstimatorOptionField& f : EstimatorOptionFields()) {
    PoseEstimatorOptions o;
    const OptionValue want = OtherValue(f, defaults);
    ASSERT_FALSE(Same(want, GetEstimatorOption(f, defaults))) << f.name;
    const Status s = SetEstimatorOption(f.name, want, &o);
    ASSERT_TRUE(s.ok()) << f.name << ": " << s.message();
    EXPECT_TRUE(Same(GetEstimatorOption(f, o), want)) << f.name;
    for (const EstimatorOptionField& g : EstimatorOptionFields()) {
      if (&g == &f) continue;
      EXPECT_TRUE(Same(GetEstimatorOption(g, o), GetEstimatorOption(g, defaults)))
          << "setting " << f.name << " changed " << g.name;
    }
  }
  // And the members themselves, for a few rows read directly.
  PoseEstimatorOptions o;
  ASSERT_TRUE(SetEstimatorOption("max_gap_s", OptionValue::Number(2.5), &o).ok());
  EXPECT_EQ(o.max_gap_s, 2.5);
  ASSERT_TRUE(SetEstimatorOption("recovery_samples", OptionValue::Text("3"), &o).ok());
  EXPECT_EQ(o.recovery_samples, 3);
  ASSERT_TRUE(SetEstimatorOption("loss", OptionValue::Text("none"), &o).ok());
  EXPECT_EQ(o.loss, RobustLoss::kNone);
  ASSERT_TRUE(SetEstimatorOption("check_rate", OptionValue::Text("false"), &o).ok());
  EXPECT_FALSE(o.check_rate);
  ASSERT_TRUE(SetEstimatorOption("machine_side_local", OptionValue::Text("0,-1"), &o).ok());
  EXPECT_EQ(o.machine_side_local, Eigen::Vector2d(0, -1));
  ASSERT_TRUE(SetEstimatorOption("heading_alert_limit_deg", OptionValue::Text("inf"), &o).ok());
  EXPECT_TRUE(std::isinf(o.heading_alert_limit_deg));
}

TEST(EstimatorOptions, UnknownNameSuggestsTheClosest) {
  PoseEstimatorOptions o;
  const Status s = SetEstimatorOption("max_gp_s", OptionValue::Number(1), &o);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "estimator option \"max_gp_s\": unknown (did you mean \"max_gap_s\"?)");
  EXPECT_EQ(SetEstimatorOption("zzzz", OptionValue::Number(1), &o).message(),
            "estimator option \"zzzz\": unknown");
}

TEST(EstimatorOptions, WrongTypesAreRefusedAndLeaveTheOptionsAlone) {
  const PoseEstimatorOptions defaults;
  PoseEstimatorOptions o;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* name;
    OptionValue value;
    const char* message;
  };
  const Case cases[] = {
      {"max_gap_s", OptionValue::Bool(true), "expected a number, got true"},
      {"max_gap_s", OptionValue::Text("soon"), "\"soon\" is not a number"},
      {"branch_ambiguity_radius_m", OptionValue::Number(nan), "NaN is not a value"},
      {"recovery_samples", OptionValue::Number(2.5), "expected an integer, got 2.5"},
      {"recovery_samples", OptionValue::Number(1e10), "expected an integer, got 10000000000"},
      {"recovery_samples", OptionValue::Number(INFINITY), "expected an integer, got inf"},
      {"check_rate", OptionValue::Number(1), "expected true or false, got 1"},
      {"check_rate", OptionValue::Text("yes"), "expected true or false, got yes"},
      {"loss", OptionValue::Text("l2"), "expected none, huber or cauchy, got l2"},
      {"loss", OptionValue::Number(0), "expected none, huber or cauchy, got 0"},
      {"machine_side_local", OptionValue::Number(1), "expected two numbers (x, y), got 1"},
      {"machine_side_local", OptionValue::Text("1"), "expected \"x,y\", got \"1\""},
      {"machine_side_local", OptionValue::Vector2(nan, 1), "NaN is not a value"},
  };
  for (const Case& c : cases) {
    const Status s = SetEstimatorOption(c.name, c.value, &o);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.name;
    EXPECT_EQ(s.message(), std::string("estimator option \"") + c.name + "\": " + c.message);
  }
  for (const EstimatorOptionField& f : EstimatorOptionFields())
    EXPECT_TRUE(Same(GetEstimatorOption(f, o), GetEstimatorOption(f, defaults))) << f.name;
}

TEST(EstimatorOptions, TheEstimatorsOwnChecksRefuseOutOfRangeValues) {
  PoseEstimatorOptions o;
  // Each refused by PoseEstimator's checks (pose_estimator.cc), message included.
  Status s = SetEstimatorOption("false_alarm_probability", OptionValue::Number(0.7), &o);
  EXPECT_EQ(s.message(),
            "estimator option \"false_alarm_probability\" = 0.7: estimator options: "
            "false_alarm_probability must be in (0, 0.5)");
  s = SetEstimatorOption("max_gap_s", OptionValue::Number(0), &o);
  EXPECT_EQ(s.message(),
            "estimator option \"max_gap_s\" = 0: estimator options: max_gap_s must be > 0");
  s = SetEstimatorOption("consistency_window_samples", OptionValue::Number(51), &o);
  EXPECT_FALSE(s.ok());
  s = SetEstimatorOption("machine_side_local", OptionValue::Vector2(0, 0), &o);
  EXPECT_FALSE(s.ok());
  s = SetEstimatorOption("reading_delay_s", OptionValue::Number(INFINITY), &o);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(o.max_gap_s, PoseEstimatorOptions().max_gap_s);
  EXPECT_TRUE(ValidateEstimatorOptions(PoseEstimatorOptions()).ok());
  PoseEstimatorOptions bad;
  bad.white_error_fraction = 2;
  EXPECT_EQ(ValidateEstimatorOptions(bad).message(),
            "estimator options: white_error_fraction must be in [0, 1]");
}

TEST(EstimatorOptions, ValuesPrintAsTheyParse) {
  EXPECT_EQ(OptionValueToString(OptionValue::Number(1e-4)), "0.0001");
  EXPECT_EQ(OptionValueToString(OptionValue::Number(20)), "20");
  EXPECT_EQ(OptionValueToString(OptionValue::Number(-3)), "-3");
  EXPECT_EQ(OptionValueToString(OptionValue::Number(1e20)), "1e+20");
  EXPECT_EQ(OptionValueToString(OptionValue::Number(INFINITY)), "inf");
  EXPECT_EQ(OptionValueToString(OptionValue::Vector2(1, -0.5)), "1,-0.5");
  EXPECT_EQ(OptionValueToString(OptionValue::Bool(false)), "false");
  // Every default, printed and set back as text, is the same value.
  const PoseEstimatorOptions defaults;
  for (const EstimatorOptionField& f : EstimatorOptionFields()) {
    PoseEstimatorOptions o;
    const OptionValue v = GetEstimatorOption(f, defaults);
    ASSERT_TRUE(SetEstimatorOption(f.name, OptionValue::Text(OptionValueToString(v)), &o).ok())
        << f.name;
    EXPECT_TRUE(Same(GetEstimatorOption(f, o), v)) << f.name;
  }
}

}  // namespace
}  // namespace wirepose
