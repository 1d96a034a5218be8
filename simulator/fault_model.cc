#include "simulator/fault_model.h"

#include <cmath>
#include <sstream>

#include "common/csv_table.h"

namespace wirepose {
namespace {

void Split(const std::string& text, char sep, std::vector<std::string>* parts) {
  parts->clear();
  std::string current;
  for (char c : text) {
    if (c == sep) {
      parts->push_back(current);
      current.clear();
    } else if (c != ' ' && c != '\t') {
      current += c;
    }
  }
  parts->push_back(current);
}

}  // namespace

const char* FaultKindName(FaultKind kind) {
  switch (kind) {
    case FaultKind::kStuck:
      return "stuck";
    case FaultKind::kJump:
      return "jump";
    case FaultKind::kDrift:
      return "drift";
    case FaultKind::kSnapped:
      return "snapped";
    case FaultKind::kObstructed:
      return "obstructed";
    case FaultKind::kDropout:
      return "dropout";
  }
  return "?";
}

const std::vector<FaultKind>& AllFaultKinds() {
  static const std::vector<FaultKind> kinds = {FaultKind::kStuck,      FaultKind::kJump,
                                               FaultKind::kDrift,      FaultKind::kSnapped,
                                               FaultKind::kObstructed, FaultKind::kDropout};
  return kinds;
}

bool ParseFaultKind(const std::string& name, FaultKind* kind) {
  for (FaultKind k : AllFaultKinds()) {
    if (name == FaultKindName(k)) {
      *kind = k;
      return true;
    }
  }
  return false;
}

Status ValidateFault(const Fault& f, const Layout& layout) {
  if (f.transducer < 0 || f.transducer >= layout.num_transducers()) {
    return InvalidArgument("fault: transducer index " + std::to_string(f.transducer) +
                           " is not in the layout");
  }
  if (!std::isfinite(f.start_s) || std::isnan(f.end_s) || !(f.end_s > f.start_s)) {
    return InvalidArgument("fault: start time must be finite and before the end time");
  }
  if (!std::isfinite(f.size)) return InvalidArgument("fault: size must be finite");
  if (f.kind == FaultKind::kSnapped && f.size < 0) {
    return InvalidArgument("fault: snapped size (the reading left) must be >= 0");
  }
  if (f.kind == FaultKind::kObstructed && !(f.size > 0)) {
    return InvalidArgument("fault: obstructed size (the extra length) must be > 0");
  }
  return Status::Ok();
}

Status ParseFault(const std::string& text, const Layout& layout, Fault* fault) {
  std::vector<std::string> parts;
  Split(text, ':', &parts);
  const std::string where = "fault '" + text + "'";
  if (parts.size() != 4 && parts.size() != 5) {
    return InvalidArgument(where + ": expected type:transducer:start_s:size[:end_s]");
  }
  Fault f;
  if (!ParseFaultKind(parts[0], &f.kind)) {
    return InvalidArgument(where + ": unknown type '" + parts[0] +
                           "' (stuck, jump, drift, snapped, obstructed, dropout)");
  }
  f.transducer = layout.TransducerIndex(parts[1]);
  if (f.transducer < 0) {
    return InvalidArgument(where + ": no transducer '" + parts[1] + "' in the layout");
  }
  if (!ParseDouble(parts[2], &f.start_s) || !std::isfinite(f.start_s)) {
    return InvalidArgument(where + ": start time '" + parts[2] + "' is not a finite number");
  }
  if (!ParseDouble(parts[3], &f.size) || !std::isfinite(f.size)) {
    return InvalidArgument(where + ": size '" + parts[3] + "' is not a finite number");
  }
  if (parts.size() == 5 && (!ParseDouble(parts[4], &f.end_s) || std::isnan(f.end_s))) {
    return InvalidArgument(where + ": end time '" + parts[4] + "' is not a number");
  }
  Status s = ValidateFault(f, layout);
  if (!s.ok()) return InvalidArgument(where + ": " + s.message().substr(7));
  *fault = f;
  return Status::Ok();
}

Status ParseFaultList(const std::string& text, const Layout& layout, std::vector<Fault>* faults) {
  faults->clear();
  if (text.find_first_not_of(" \t") == std::string::npos) return Status::Ok();
  std::vector<std::string> items;
  Split(text, ',', &items);
  for (const std::string& item : items) {
    if (item.empty()) return InvalidArgument("fault list '" + text + "': empty item");
    Fault f;
    Status s = ParseFault(item, layout, &f);
    if (!s.ok()) return s;
    faults->push_back(f);
  }
  return Status::Ok();
}

std::string FaultToString(const Fault& f, const Layout& layout) {
  std::ostringstream out;
  out.precision(10);
  out << FaultKindName(f.kind) << ":"
      << (f.transducer >= 0 && f.transducer < layout.num_transducers()
              ? layout.transducers[f.transducer].id
              : std::string("?"))
      << ":" << f.start_s << ":" << f.size;
  if (std::isfinite(f.end_s)) out << ":" << f.end_s;
  return out.str();
}

double ApplyFault(const Fault& f, double t, double true_travel, double stuck_travel) {
  if (!f.ActiveAt(t)) return true_travel;
  switch (f.kind) {
    case FaultKind::kStuck:
      return stuck_travel + f.size;
    case FaultKind::kJump:
      return true_travel + f.size;
    case FaultKind::kDrift:
      return true_travel + f.size * (t - f.start_s);
    case FaultKind::kSnapped:
      return f.size;
    case FaultKind::kObstructed:
      return true_travel + f.size;
    case FaultKind::kDropout:
      return std::numeric_limits<double>::quiet_NaN();
  }
  return true_travel;
}

}  // namespace wirepose
