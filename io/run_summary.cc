#include "io/run_summary.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "common/text_format.h"

namespace wirepose {
namespace {

constexpr int kUnused = 6;    // index of "unused" in ReasonNames()
constexpr int kExcluded = 7;  // "excluded"
constexpr int kOther = 8;     // "other"
constexpr int kNone = -1;     // used

std::string Seconds(double t) { return FixedOrNa(t, 1) + " s"; }

// A message as quoted in a summary line: one line, at most 160 characters.
std::string Quote(const std::string& message) {
  std::string m;
  for (char c : message) m += (c == '\n' || c == '\r') ? ' ' : c;
  if (m.size() > 160) m = m.substr(0, 157) + "...";
  return "\"" + m + "\"";
}

}  // namespace

const std::vector<std::string>& RunSummary::ReasonNames() {
  static const std::vector<std::string>* names =
      new std::vector<std::string>{"missing",    "under_range", "over_range", "rate", "isolated",
                                   "recovering", "unused",      "excluded",   "other"};
  return *names;
}

RunSummary::RunSummary(std::vector<std::string> transducer_ids)
    : ids_(std::move(transducer_ids)), open_(ids_.size(), -1) {}

int RunSummary::ReasonIndex(const char* begin, size_t length) {
  if (length == 0) return kNone;
  const std::vector<std::string>& names = ReasonNames();
  for (size_t k = 0; k < names.size(); ++k) {
    if (names[k].size() == length && std::memcmp(names[k].data(), begin, length) == 0)
      return static_cast<int>(k);
  }
  return kOther;
}

void RunSummary::Count(double t, PoseStatus status, const std::string& message) {
  ++rows_;
  const int s = static_cast<int>(status);
  ++by_status_[s];
  StatusSpan& span = spans_[s];
  if (std::isnan(span.t_first)) {
    span.t_first = t;
    span.first_message = message;
  }
  span.t_last = t;
  t_end_ = t;
}

void RunSummary::Transducer(int i, double t, int reason, const std::string& message, int in_fit) {
  if (i < 0 || i >= static_cast<int>(ids_.size()) || reason == kUnused) return;
  if (reason == kNone) {
    open_[i] = -1;
    return;
  }
  if (open_[i] < 0) {
    Outage o;
    o.transducer = i;
    o.t_first = t;
    outages_.push_back(std::move(o));
    open_[i] = static_cast<int>(outages_.size()) - 1;
  }
  Outage& o = outages_[open_[i]];
  if (o.first_message.empty() && !message.empty()) {
    o.first_message = message;
    o.first_message_t = t;
  }
  o.t_last = t;
  ++o.rows;
  ++o.reason_rows[reason];
  o.min_in_fit = std::min(o.min_in_fit, in_fit);
}

void RunSummary::AddReport(const PoseReport& report) {
  Count(report.t, report.status, report.message);
  if (report.status != PoseStatus::kInvalid)
    ++by_attitude_[static_cast<int>(report.attitude_source)];
  const size_t n = std::min(report.transducers.size(), ids_.size());
  int in_fit = 0, verdicts = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::string& r = report.transducers[i].reason;
    in_fit += r.empty();
    verdicts += r != "unused";
  }
  if (verdicts == 0) return;  // the whole sample was rejected
  for (size_t i = 0; i < n; ++i) {
    const std::string& r = report.transducers[i].reason;
    Transducer(static_cast<int>(i), report.t, ReasonIndex(r.data(), r.size()), report.message,
               in_fit);
  }
}

void RunSummary::AddRow(double t, PoseStatus status, const std::vector<std::string>* reasons,
                        const std::string& excluded_ids, const std::string& message) {
  Count(t, status, message);
  if (reasons != nullptr) {
    const size_t n = std::min(reasons->size(), ids_.size());
    int in_fit = 0, verdicts = 0;
    for (size_t i = 0; i < n; ++i) {
      in_fit += (*reasons)[i].empty();
      verdicts += (*reasons)[i] != "unused";
    }
    if (verdicts == 0) return;
    for (size_t i = 0; i < n; ++i) {
      const std::string& r = (*reasons)[i];
      Transducer(static_cast<int>(i), t, ReasonIndex(r.data(), r.size()), message, in_fit);
    }
    return;
  }
  // Only the `excluded` column: the ids listed are out, the others in. How
  // many cables were in the fit is not known (a poses file without why_<id>
  // columns does not list the transducers that were never left out).
  std::vector<bool> listed(ids_.size(), false);
  const int in_fit = std::numeric_limits<int>::max();
  for (size_t i = 0; i < ids_.size(); ++i) {
    size_t start = 0;
    while (start <= excluded_ids.size() && !listed[i]) {
      size_t end = excluded_ids.find(';', start);
      if (end == std::string::npos) end = excluded_ids.size();
      listed[i] = end > start && excluded_ids.compare(start, end - start, ids_[i]) == 0;
      start = end + 1;
    }
  }
  for (size_t i = 0; i < ids_.size(); ++i)
    Transducer(static_cast<int>(i), t, listed[i] ? kExcluded : kNone, message, in_fit);
}

void RunSummary::AddMalformed(double t, const std::string& message) {
  Count(t, PoseStatus::kInvalid, message);
  if (malformed_++ == 0) first_malformed_ = message;
}

bool RunSummary::OutLastRow(const Outage& outage) const {
  const int i = outage.transducer;
  return i >= 0 && i < static_cast<int>(open_.size()) && open_[i] >= 0 &&
         &outages_[open_[i]] == &outage;
}

std::string RunSummary::CountsLine() const {
  std::string line = std::to_string(rows_) + " rows: " + std::to_string(count(PoseStatus::kOk)) +
                     " ok, " + std::to_string(count(PoseStatus::kExcluded)) + " excluded, " +
                     std::to_string(count(PoseStatus::kAlarm)) + " alarm, " +
                     std::to_string(count(PoseStatus::kInvalid)) + " invalid";
  if (malformed_ > 0) line += " (" + std::to_string(malformed_) + " of them malformed input rows)";
  return line;
}

std::vector<std::string> RunSummary::Lines(int max_outages_per_transducer,
                                           int max_transducers) const {
  std::vector<std::string> lines = {CountsLine()};

  for (PoseStatus s : {PoseStatus::kAlarm, PoseStatus::kInvalid}) {
    const int n = count(s);
    if (n == 0) continue;
    const StatusSpan& span = spans_[static_cast<int>(s)];
    lines.push_back(
        std::string(PoseStatusName(s)) + ": " + std::to_string(n) +
        (n == 1 ? " row at " + Seconds(span.t_first)
                : " rows between " + Seconds(span.t_first) + " and " + Seconds(span.t_last)) +
        "; the first says " + Quote(span.first_message));
  }
  if (malformed_ > 0) {
    lines.push_back("malformed input: " + std::to_string(malformed_) +
                    " rows written as invalid; the first: " + Quote(first_malformed_));
  }
  const std::vector<std::string>& names = ReasonNames();
  // Transducers by their rows out of the fit, most first; the first
  // max_transducers in detail, the others in one line.
  std::vector<int> rows_out(ids_.size(), 0);
  for (const Outage& o : outages_) rows_out[o.transducer] += o.rows;
  std::vector<int> order;
  for (size_t i = 0; i < ids_.size(); ++i)
    if (rows_out[i] > 0) order.push_back(static_cast<int>(i));
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return rows_out[a] > rows_out[b]; });
  const size_t detailed = std::min(order.size(), static_cast<size_t>(std::max(1, max_transducers)));
  for (size_t r = 0; r < detailed; ++r) {
    const int i = order[r];
    std::vector<const Outage*> mine;
    for (const Outage& o : outages_)
      if (o.transducer == i) mine.push_back(&o);
    std::vector<const Outage*> longest = mine;
    std::stable_sort(longest.begin(), longest.end(),
                     [](const Outage* a, const Outage* b) { return a->rows > b->rows; });
    const size_t shown =
        std::min(longest.size(), static_cast<size_t>(std::max(1, max_outages_per_transducer)));
    longest.resize(shown);
    std::stable_sort(longest.begin(), longest.end(),
                     [](const Outage* a, const Outage* b) { return a->t_first < b->t_first; });
    for (const Outage* o : longest) {
      const bool to_end = OutLastRow(*o);
      std::string line = ids_[i] + " out of the fit ";
      if (o->rows == 1) {
        line += "at " + Seconds(o->t_first) + ", 1 row: ";
      } else {
        line += "from " + Seconds(o->t_first) + " to " +
                (to_end ? "the end (" + Seconds(t_end_) + ")" : Seconds(o->t_last)) + ", " +
                std::to_string(o->rows) + " rows: ";
      }
      bool first = true;
      for (size_t k = 0; k < names.size(); ++k) {
        if (o->reason_rows[k] == 0) continue;
        line += (first ? "" : ", ") + names[k] + " " + std::to_string(o->reason_rows[k]);
        first = false;
      }
      if (o->min_in_fit == 3) {
        line +=
            "; down to 3 cables in the fit: no redundancy, a second fault could not be "
            "detected";
      } else if (o->min_in_fit < 3) {
        line += "; down to fewer than 3 cables: no pose then";
      }
      if (!o->first_message.empty())
        line += "; at " + Seconds(o->first_message_t) + " the estimator said " +
                Quote(o->first_message);
      lines.push_back(line);
    }
    if (mine.size() > shown) {
      int rest_rows = 0;
      for (const Outage* o : mine) rest_rows += o->rows;
      for (const Outage* o : longest) rest_rows -= o->rows;
      lines.push_back(ids_[i] + ": " + std::to_string(mine.size() - shown) +
                      " shorter periods out of the fit not listed (" + std::to_string(rest_rows) +
                      " rows)");
    }
  }
  if (order.size() > detailed) {
    int rest_rows = 0, most = 0;
    std::string names_list;
    for (size_t r = detailed; r < order.size(); ++r) {
      rest_rows += rows_out[order[r]];
      most = std::max(most, rows_out[order[r]]);
      names_list += (r > detailed ? " " : "") + ids_[order[r]];
    }
    lines.push_back(std::to_string(order.size() - detailed) +
                    " more transducers out of the fit for at most " + std::to_string(most) +
                    " rows each (" + std::to_string(rest_rows) + " rows in all): " + names_list);
  }
  // Where the attitude came from (rows with a pose, from the estimator), when
  // it was modelled (PoseReport::attitude_source says "planar" otherwise).
  const int measured = by_attitude_[static_cast<int>(AttitudeSource::kInclinometer)];
  const int level = by_attitude_[static_cast<int>(AttitudeSource::kLevelAssumed)];
  if (measured + level > 0) {
    lines.push_back("attitude: " + std::to_string(measured) + " rows from the inclinometer, " +
                    std::to_string(level) +
                    " taken as level (inclinometer reading missing or beyond +/-45 deg)");
  }
  const int cables = by_attitude_[static_cast<int>(AttitudeSource::kCables)];
  if (cables > 0) {
    lines.push_back("attitude: " + std::to_string(cables) +
                    " rows with the full pose fitted to the cables alone");
  }
  return lines;
}

}  // namespace wirepose
