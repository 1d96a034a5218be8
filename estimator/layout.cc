#include "estimator/layout.h"

#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/file_util.h"

namespace wirepose {
namespace {

using json = nlohmann::json;

// Reads a finite number at obj[key]; `where` names the key for messages.
Status GetNumber(const json& obj, const char* key, const std::string& where, bool required,
                 double default_value, double* out) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) {
    if (required) return InvalidArgument(where + "." + key + ": missing");
    *out = default_value;
    return Status::Ok();
  }
  if (!it->is_number()) {
    return InvalidArgument(where + "." + key + ": must be a number, got " + it->dump());
  }
  *out = it->get<double>();
  if (!std::isfinite(*out)) {
    return InvalidArgument(where + "." + key + ": must be finite");
  }
  return Status::Ok();
}

Status GetString(const json& obj, const char* key, const std::string& where, std::string* out) {
  auto it = obj.find(key);
  if (it == obj.end()) return InvalidArgument(where + "." + key + ": missing");
  if (!it->is_string()) {
    return InvalidArgument(where + "." + key + ": must be a string");
  }
  *out = it->get<std::string>();
  if (out->empty()) return InvalidArgument(where + "." + key + ": empty");
  return Status::Ok();
}

Status GetXyz(const json& obj, const std::string& where, Eigen::Vector3d* out) {
  auto it = obj.find("xyz");
  if (it == obj.end()) return InvalidArgument(where + ".xyz: missing");
  if (!it->is_array() || (it->size() != 3 && it->size() != 2)) {
    return InvalidArgument(where + ".xyz: must be an array of 3 numbers");
  }
  (*out)[2] = 0.0;
  for (size_t k = 0; k < it->size(); ++k) {
    const json& v = (*it)[k];
    if (!v.is_number()) {
      return InvalidArgument(where + ".xyz[" + std::to_string(k) + "]: must be a number, got " +
                             v.dump());
    }
    (*out)[k] = v.get<double>();
    if (!std::isfinite((*out)[k])) {
      return InvalidArgument(where + ".xyz[" + std::to_string(k) + "]: must be finite");
    }
  }
  return Status::Ok();
}

Status GetArray(const json& root, const char* key, const json** out) {
  auto it = root.find(key);
  if (it == root.end()) return InvalidArgument(std::string(key) + ": missing");
  if (!it->is_array()) {
    return InvalidArgument(std::string(key) + ": must be an array");
  }
  *out = &*it;
  return Status::Ok();
}

Status Prefix(const std::string& source, const Status& s) {
  if (s.ok()) return s;
  return Status(s.code(), source + ": " + s.message());
}

Status ParseLayoutImpl(const json& root, Layout* layout) {
  if (!root.is_object()) return InvalidArgument("top level must be a JSON object");
  *layout = Layout();
  if (auto it = root.find("name"); it != root.end()) {
    if (!it->is_string()) return InvalidArgument("name: must be a string");
    layout->name = it->get<std::string>();
  }
  std::string units;
  Status s = GetString(root, "units", "layout", &units);
  if (!s.ok()) return InvalidArgument("units: missing (ft, in or m)");
  if (!ParseLengthUnit(units, &layout->units)) {
    return InvalidArgument("units: unknown unit \"" + units + "\" (expected ft, in or m)");
  }
  s = GetNumber(root, "time_offset_s", "layout", false, 0.0, &layout->time_offset_s);
  if (!s.ok()) return s;

  const json* anchors = nullptr;
  const json* attachments = nullptr;
  const json* transducers = nullptr;
  if (!(s = GetArray(root, "anchors", &anchors)).ok()) return s;
  if (!(s = GetArray(root, "attachments", &attachments)).ok()) return s;
  if (!(s = GetArray(root, "transducers", &transducers)).ok()) return s;

  for (size_t i = 0; i < anchors->size(); ++i) {
    const std::string where = "anchors[" + std::to_string(i) + "]";
    const json& a = (*anchors)[i];
    if (!a.is_object()) return InvalidArgument(where + ": must be an object");
    Anchor anchor;
    if (!(s = GetString(a, "id", where, &anchor.id)).ok()) return s;
    if (!(s = GetXyz(a, where, &anchor.xyz_local)).ok()) return s;
    layout->anchors.push_back(anchor);
  }
  for (size_t i = 0; i < attachments->size(); ++i) {
    const std::string where = "attachments[" + std::to_string(i) + "]";
    const json& a = (*attachments)[i];
    if (!a.is_object()) return InvalidArgument(where + ": must be an object");
    Attachment att;
    if (!(s = GetString(a, "id", where, &att.id)).ok()) return s;
    if (!(s = GetXyz(a, where, &att.xyz_machine)).ok()) return s;
    layout->attachments.push_back(att);
  }
  // Ids must be unique before transducers are resolved against them.
  for (size_t i = 0; i < layout->anchors.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (layout->anchors[i].id == layout->anchors[j].id)
        return InvalidArgument("anchors[" + std::to_string(i) + "].id: duplicate id \"" +
                               layout->anchors[i].id + "\"");
  for (size_t i = 0; i < layout->attachments.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (layout->attachments[i].id == layout->attachments[j].id)
        return InvalidArgument("attachments[" + std::to_string(i) + "].id: duplicate id \"" +
                               layout->attachments[i].id + "\"");
  for (size_t i = 0; i < transducers->size(); ++i) {
    const std::string where = "transducers[" + std::to_string(i) + "]";
    const json& t = (*transducers)[i];
    if (!t.is_object()) return InvalidArgument(where + ": must be an object");
    Transducer tr;
    std::string anchor_id, attachment_id;
    if (!(s = GetString(t, "id", where, &tr.id)).ok()) return s;
    if (!(s = GetString(t, "anchor", where, &anchor_id)).ok()) return s;
    if (!(s = GetString(t, "attachment", where, &attachment_id)).ok()) return s;
    tr.anchor = layout->AnchorIndex(anchor_id);
    if (tr.anchor < 0) {
      return InvalidArgument(where + ".anchor: \"" + anchor_id + "\" is not the id of any anchor");
    }
    tr.attachment = layout->AttachmentIndex(attachment_id);
    if (tr.attachment < 0) {
      return InvalidArgument(where + ".attachment: \"" + attachment_id +
                             "\" is not the id of any attachment");
    }
    if (!(s = GetNumber(t, "range", where, true, 0, &tr.range)).ok()) return s;
    if (!(s = GetNumber(t, "sigma", where, true, 0, &tr.sigma)).ok()) return s;
    if (!(s = GetNumber(t, "zero_length", where, false, 0, &tr.zero_length)).ok()) return s;
    if (!(s = GetNumber(t, "scale", where, false, 1.0, &tr.scale)).ok()) return s;
    if (auto c = t.find("calibration"); c != t.end() && !c->is_null()) {
      const std::string cw = where + ".calibration";
      if (!c->is_object()) return InvalidArgument(cw + ": must be an object");
      VoltageCalibration cal;
      if (!(s = GetNumber(*c, "offset_v", cw, true, 0, &cal.offset_v)).ok()) return s;
      if (!(s = GetNumber(*c, "slope_v_per_unit", cw, true, 0, &cal.slope_v_per_unit)).ok())
        return s;
      tr.calibration = cal;
    }
    layout->transducers.push_back(tr);
  }
  return ValidateLayout(*layout, "");
}

std::string Num(double v) {
  std::ostringstream ss;
  ss << std::setprecision(17) << v;
  return ss.str();
}

}  // namespace

const char* LengthUnitName(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kFeet:
      return "ft";
    case LengthUnit::kInches:
      return "in";
    case LengthUnit::kMeters:
      return "m";
  }
  return "?";
}

bool ParseLengthUnit(const std::string& name, LengthUnit* unit) {
  if (name == "ft")
    *unit = LengthUnit::kFeet;
  else if (name == "in")
    *unit = LengthUnit::kInches;
  else if (name == "m")
    *unit = LengthUnit::kMeters;
  else
    return false;
  return true;
}

double MetersPerUnit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::kFeet:
      return 0.3048;
    case LengthUnit::kInches:
      return 0.0254;
    case LengthUnit::kMeters:
      return 1.0;
  }
  return 1.0;
}

int Layout::TransducerIndex(const std::string& id) const {
  for (size_t i = 0; i < transducers.size(); ++i)
    if (transducers[i].id == id) return static_cast<int>(i);
  return -1;
}
int Layout::AnchorIndex(const std::string& id) const {
  for (size_t i = 0; i < anchors.size(); ++i)
    if (anchors[i].id == id) return static_cast<int>(i);
  return -1;
}
int Layout::AttachmentIndex(const std::string& id) const {
  for (size_t i = 0; i < attachments.size(); ++i)
    if (attachments[i].id == id) return static_cast<int>(i);
  return -1;
}

Status ValidateLayout(const Layout& layout, const std::string& source) {
  auto fail = [&](const std::string& m) {
    return InvalidArgument(source.empty() ? m : source + ": " + m);
  };
  // Scale for "coincident": a millionth of the layout's extent, at least 1e-9.
  double extent = 0.0;
  for (const Anchor& a : layout.anchors) extent = std::max(extent, a.xyz_local.norm());
  for (const Attachment& a : layout.attachments) extent = std::max(extent, a.xyz_machine.norm());
  if (!std::isfinite(extent)) return fail("xyz: coordinates too large");
  const double tol = std::max(1e-9, 1e-9 * extent);
  // An id must be usable as a CSV column name and in the `excluded` list.
  auto bad_id = [](const std::string& id) {
    if (id.front() == ' ' || id.back() == ' ') return true;
    for (char c : id)
      if (c == ',' || c == ';' || c == '\n' || c == '\r' || c == '\t' || c == '"') return true;
    return false;
  };

  std::set<std::string> ids;
  for (size_t i = 0; i < layout.anchors.size(); ++i) {
    const Anchor& a = layout.anchors[i];
    const std::string where = "anchors[" + std::to_string(i) + "]";
    if (a.id.empty()) return fail(where + ".id: empty");
    if (!ids.insert(a.id).second) return fail(where + ".id: duplicate id \"" + a.id + "\"");
    if (!a.xyz_local.allFinite()) return fail(where + ".xyz: must be finite");
    for (size_t j = 0; j < i; ++j) {
      if ((layout.anchors[j].xyz_local - a.xyz_local).norm() <= tol) {
        return fail(where + ".xyz: anchor \"" + a.id + "\" coincides with anchor \"" +
                    layout.anchors[j].id + "\"");
      }
    }
  }
  ids.clear();
  for (size_t i = 0; i < layout.attachments.size(); ++i) {
    const Attachment& a = layout.attachments[i];
    const std::string where = "attachments[" + std::to_string(i) + "]";
    if (a.id.empty()) return fail(where + ".id: empty");
    if (!ids.insert(a.id).second) return fail(where + ".id: duplicate id \"" + a.id + "\"");
    if (!a.xyz_machine.allFinite()) return fail(where + ".xyz: must be finite");
    for (size_t j = 0; j < i; ++j) {
      if ((layout.attachments[j].xyz_machine - a.xyz_machine).norm() <= tol) {
        return fail(where + ".xyz: attachment \"" + a.id + "\" coincides with attachment \"" +
                    layout.attachments[j].id + "\"");
      }
    }
  }
  ids.clear();
  for (size_t i = 0; i < layout.transducers.size(); ++i) {
    const Transducer& t = layout.transducers[i];
    const std::string where = "transducers[" + std::to_string(i) + "]";
    if (t.id.empty()) return fail(where + ".id: empty");
    if (bad_id(t.id))
      return fail(where + ".id: \"" + t.id +
                  "\" cannot be a CSV column name (no commas, semicolons, quotes, tabs, line "
                  "breaks or surrounding blanks)");
    if (t.id == "t") return fail(where + ".id: \"t\" is reserved for the time column");
    if (!ids.insert(t.id).second) return fail(where + ".id: duplicate id \"" + t.id + "\"");
    if (t.anchor < 0 || t.anchor >= static_cast<int>(layout.anchors.size()))
      return fail(where + ".anchor: not the id of any anchor");
    if (t.attachment < 0 || t.attachment >= static_cast<int>(layout.attachments.size()))
      return fail(where + ".attachment: not the id of any attachment");
    if (!std::isfinite(t.range) || t.range <= 0) return fail(where + ".range: must be > 0");
    if (!std::isfinite(t.sigma) || t.sigma <= 0) return fail(where + ".sigma: must be > 0");
    if (!std::isfinite(t.zero_length)) return fail(where + ".zero_length: must be finite");
    if (!std::isfinite(t.scale) || t.scale <= 0) return fail(where + ".scale: must be > 0");
    if (t.calibration) {
      if (!std::isfinite(t.calibration->offset_v))
        return fail(where + ".calibration.offset_v: must be finite");
      if (!std::isfinite(t.calibration->slope_v_per_unit) || t.calibration->slope_v_per_unit == 0)
        return fail(where + ".calibration.slope_v_per_unit: must be finite and non-zero");
    }
  }
  if (layout.transducers.size() < 3) {
    return fail("transducers: " + std::to_string(layout.transducers.size()) +
                " given, at least 3 are needed for a planar pose");
  }
  if (!std::isfinite(layout.time_offset_s)) return fail("time_offset_s: must be finite");
  return Status::Ok();
}

Status ParseLayoutJson(const std::string& json_text, const std::string& source, Layout* layout) {
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::parse_error& e) {
    return InvalidArgument(source + ": not valid JSON: " + e.what());
  } catch (const std::exception& e) {
    return InvalidArgument(source + ": not valid JSON: " + e.what());
  }
  try {
    return Prefix(source, ParseLayoutImpl(root, layout));
  } catch (const std::exception& e) {  // defensive: nlohmann type errors
    return InvalidArgument(source + ": " + e.what());
  }
}

Status LoadLayout(const std::string& path, Layout* layout) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  return ParseLayoutJson(text, path, layout);
}

std::string LayoutToJson(const Layout& layout) {
  std::ostringstream o;
  auto xyz = [](const Eigen::Vector3d& v) {
    return "[" + Num(v[0]) + ", " + Num(v[1]) + ", " + Num(v[2]) + "]";
  };
  o << "{\n  \"name\": " << json(layout.name).dump() << ",\n";
  o << "  \"units\": \"" << LengthUnitName(layout.units) << "\",\n";
  if (layout.time_offset_s != 0.0)
    o << "  \"time_offset_s\": " << Num(layout.time_offset_s) << ",\n";
  o << "  \"anchors\": [\n";
  for (size_t i = 0; i < layout.anchors.size(); ++i) {
    const Anchor& a = layout.anchors[i];
    o << "    {\"id\": " << json(a.id).dump() << ", \"xyz\": " << xyz(a.xyz_local) << "}"
      << (i + 1 < layout.anchors.size() ? ",\n" : "\n");
  }
  o << "  ],\n  \"attachments\": [\n";
  for (size_t i = 0; i < layout.attachments.size(); ++i) {
    const Attachment& a = layout.attachments[i];
    o << "    {\"id\": " << json(a.id).dump() << ", \"xyz\": " << xyz(a.xyz_machine) << "}"
      << (i + 1 < layout.attachments.size() ? ",\n" : "\n");
  }
  o << "  ],\n  \"transducers\": [\n";
  for (size_t i = 0; i < layout.transducers.size(); ++i) {
    const Transducer& t = layout.transducers[i];
    o << "    {\"id\": " << json(t.id).dump()
      << ", \"anchor\": " << json(layout.anchors[t.anchor].id).dump()
      << ", \"attachment\": " << json(layout.attachments[t.attachment].id).dump()
      << ", \"range\": " << Num(t.range) << ", \"sigma\": " << Num(t.sigma)
      << ", \"zero_length\": " << Num(t.zero_length);
    if (t.scale != 1.0) o << ", \"scale\": " << Num(t.scale);
    if (t.calibration) {
      o << ",\n     \"calibration\": {\"offset_v\": " << Num(t.calibration->offset_v)
        << ", \"slope_v_per_unit\": " << Num(t.calibration->slope_v_per_unit) << "}";
    }
    o << "}" << (i + 1 < layout.transducers.size() ? ",\n" : "\n");
  }
  o << "  ]\n}\n";
  return o.str();
}

Status SaveLayout(const Layout& layout, const std::string& path) {
  Status s = ValidateLayout(layout, path);
  if (!s.ok()) return s;
  return WriteFileAtomically(path, LayoutToJson(layout));
}

}  // namespace wirepose
