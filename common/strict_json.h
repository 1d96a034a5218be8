// Strict JSON: how every JSON file wirepose reads (layout, layout problem,
// calibration, daemon config) is parsed and checked for keys it does not know.
//
// A typo in a key must not pass silently ("zero_lenght" would leave the zero
// length at its default): each reader lists the keys an object may hold and
// CheckKnownKeys refuses any other, naming its path and the closest known key.
// Keys that start with "x-" are the user's own (comments, notes, tool data):
// every reader ignores them, at any level. A syntax error names the line and
// column.
//
//   nlohmann::json root;
//   Status s = ParseJson(text, "layout.json", &root);
//   if (s.ok()) s = CheckKnownKeys(root, "", {"name", "units", "anchors"});
//   // "anchors[0].xzy: unknown key (did you mean \"xyz\"?)"
#ifndef WIREPOSE_COMMON_STRICT_JSON_H_
#define WIREPOSE_COMMON_STRICT_JSON_H_

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace wirepose {

// Parses `text`; a syntax error gives
//   "SOURCE:LINE:COLUMN: not valid JSON: <what the parser says>".
// Duplicate keys are refused too ("SOURCE: key \"k\" appears twice in PATH").
Status ParseJson(const std::string& text, const std::string& source, nlohmann::json* out);

// True for a user comment key ("x-" prefix).
bool IsCommentKey(const std::string& key);

// Every key of `object` (a JSON object; anything else passes) must be in
// `known` or be a comment key; else "PATH.KEY: unknown key" plus
// " (did you mean \"K\"?)" when a known key is close. `path` names the object
// ("" for the top level, "transducers[2]", "input.channels[0]").
Status CheckKnownKeys(const nlohmann::json& object, const std::string& path,
                      std::initializer_list<std::string_view> known);
Status CheckKnownKeys(const nlohmann::json& object, const std::string& path,
                      const std::vector<std::string>& known);

// The candidate closest to `word` by edit distance (a transposition counts
// one edit), if within max(2, |word| / 3) edits; "" otherwise.
std::string ClosestName(const std::string& word, const std::vector<std::string>& candidates);

// "PATH.KEY" (or "KEY" at the top level): how messages name a key.
std::string JsonKeyPath(const std::string& path, const std::string& key);

}  // namespace wirepose

#endif  // WIREPOSE_COMMON_STRICT_JSON_H_
