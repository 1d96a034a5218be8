#include "common/strict_json.h"

#include <gtest/gtest.h>

namespace wirepose {
namespace {

TEST(StrictJson, SyntaxErrorNamesLineAndColumn) {
  nlohmann::json j;
  // Line 3, column 12: the parser stops at the unexpected '}' after the comma.
  const Status s = ParseJson("{\n  \"a\": 1,\n  \"b\": [1, }\n}", "f.json", &j);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("f.json:3:12: not valid JSON: ", 0), 0u) << s.message();
}

TEST(StrictJson, DuplicateKeysAreRefused) {
  nlohmann::json j;
  const Status s = ParseJson("{\"a\": {\"k\": 1, \"k\": 2}}", "f.json", &j);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("\"k\" appears twice"), std::string::npos) << s.message();
  // The same key in two different objects is fine.
  EXPECT_TRUE(ParseJson("{\"a\": {\"k\": 1}, \"b\": {\"k\": 2}}", "f.json", &j).ok());
}

TEST(StrictJson, UnknownKeyNamesPathAndSuggestion) {
  nlohmann::json j;
  ASSERT_TRUE(ParseJson("{\"zero_lenght\": 1.5, \"x-note\": \"mine\"}", "f.json", &j).ok());
  const Status s = CheckKnownKeys(j, "transducers[2]", {"id", "zero_length", "range"});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("transducers[2].zero_lenght: unknown key (did you mean "
                              "\"zero_length\"?)",
                              0),
            0u)
      << s.message();
  // Comment keys and known keys pass; no suggestion when nothing is close.
  EXPECT_TRUE(CheckKnownKeys(j, "", {"zero_lenght"}).ok());
  const Status far = CheckKnownKeys(j, "", {"anchors"});
  ASSERT_FALSE(far.ok());
  EXPECT_EQ(far.message().find("did you mean"), std::string::npos) << far.message();
}

TEST(StrictJson, ClosestName) {
  const std::vector<std::string> keys = {"body_clearance", "seam_height", "one_transducer_loss"};
  EXPECT_EQ(ClosestName("body_clearence", keys), "body_clearance");
  EXPECT_EQ(ClosestName("seam_hieght", keys), "seam_height");  // a transposition
  EXPECT_EQ(ClosestName("one_transducer_loss", keys), "one_transducer_loss");
  EXPECT_EQ(ClosestName("xyz", keys), "");
}

}  // namespace
}  // namespace wirepose
