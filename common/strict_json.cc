#include "common/strict_json.h"

#include <algorithm>
#include <set>

namespace wirepose {
namespace {

using json = nlohmann::json;

// Line and column (1-based) of byte offset `byte` (1-based, as nlohmann
// counts: the byte the parser stopped at).
void LineColumn(const std::string& text, size_t byte, int* line, int* column) {
  *line = 1;
  *column = 1;
  const size_t end = std::min(byte > 0 ? byte - 1 : 0, text.size());
  for (size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++*line;
      *column = 1;
    } else {
      ++*column;
    }
  }
}

// Optimal string alignment distance (Damerau-Levenshtein without repeated
// edits of one substring).
size_t EditDistance(const std::string& a, const std::string& b) {
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<size_t>> d(n + 1, std::vector<size_t>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (size_t i = 1; i <= n; ++i) {
    for (size_t j = 1; j <= m; ++j) {
      const size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[n][m];
}

// nlohmann keeps the last of duplicate keys silently: a parser callback sees
// every key as it is read, per object depth.
struct DuplicateCheck {
  std::vector<std::set<std::string>> keys;  // one set per open object
  std::string duplicate;
};

}  // namespace

std::string JsonKeyPath(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

bool IsCommentKey(const std::string& key) { return key.rfind("x-", 0) == 0; }

Status ParseJson(const std::string& text, const std::string& source, json* out) {
  DuplicateCheck dup;
  json::parser_callback_t cb = [&dup](int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        dup.keys.emplace_back();
        break;
      case json::parse_event_t::object_end:
        if (!dup.keys.empty()) dup.keys.pop_back();
        break;
      case json::parse_event_t::key:
        if (!dup.keys.empty() && parsed.is_string() &&
            !dup.keys.back().insert(parsed.get<std::string>()).second && dup.duplicate.empty()) {
          dup.duplicate = parsed.get<std::string>();
        }
        break;
      default:
        break;
    }
    return true;
  };
  try {
    *out = json::parse(text, cb);
  } catch (const json::parse_error& e) {
    int line = 0, column = 0;
    LineColumn(text, e.byte, &line, &column);
    std::string what = e.what();
    // "[json.exception.parse_error.101] parse error at line 3, column 5: x": keep x.
    const size_t colon = what.find(": ");
    if (what.rfind("[json.exception", 0) == 0 && colon != std::string::npos)
      what = what.substr(colon + 2);
    return InvalidArgument(source + ":" + std::to_string(line) + ":" + std::to_string(column) +
                           ": not valid JSON: " + what);
  } catch (const std::exception& e) {
    return InvalidArgument(source + ": not valid JSON: " + e.what());
  }
  if (!dup.duplicate.empty())
    return InvalidArgument(source + ": key \"" + dup.duplicate + "\" appears twice in an object");
  return Status::Ok();
}

std::string ClosestName(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  size_t best_d = std::max<size_t>(2, word.size() / 3) + 1;
  for (const std::string& c : candidates) {
    const size_t d = EditDistance(word, c);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

Status CheckKnownKeys(const json& object, const std::string& path,
                      const std::vector<std::string>& known) {
  if (!object.is_object()) return Status::Ok();
  for (auto it = object.begin(); it != object.end(); ++it) {
    const std::string& key = it.key();
    if (IsCommentKey(key)) continue;
    if (std::find(known.begin(), known.end(), key) != known.end()) continue;
    std::string message = JsonKeyPath(path, key) + ": unknown key";
    const std::string near = ClosestName(key, known);
    if (!near.empty()) message += " (did you mean \"" + near + "\"?)";
    message += "; keys starting with \"x-\" are comments";
    return InvalidArgument(message);
  }
  return Status::Ok();
}

Status CheckKnownKeys(const json& object, const std::string& path,
                      std::initializer_list<std::string_view> known) {
  std::vector<std::string> names;
  names.reserve(known.size());
  for (std::string_view k : known) names.emplace_back(k);
  return CheckKnownKeys(object, path, names);
}

}  // namespace wirepose
