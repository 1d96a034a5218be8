#include "estimator/layout.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/file_util.h"
#include "common/strict_json.h"
#include "common/text_format.h"

namespace wirepose {
namespace {

using json = nlohmann::json;

// The keys each layout object may hold, in one place: a new key (e.g.
// "inclinometer" at the top level) is added here and read in
// ParseLayoutImpl; anything else is refused by CheckKnownKeys (keys starting
// "x-" are comments).
const std::vector<std::string> kTopLevelKeys = {
    "name",        "units",       "time_offset_s",      "anchors",
    "attachments", "transducers", "calibration_region", "calibration_covariance",
    "inclinometer", "footprint"};
const std::vector<std::string> kFootprintKeys = {"x", "y"};
const std::vector<std::string> kInclinometerKeys = {"sigma_deg", "roll_offset_deg",
                                                    "pitch_offset_deg"};
const std::vector<std::string> kPointKeys = {"id", "xyz", "xyz_sigma"};
const std::vector<std::string> kAttachmentKeys = {"id", "xyz", "xyz_sigma", "bearing_bias"};
const std::vector<std::string> kTransducerKeys = {
    "id",          "anchor", "attachment",        "range",       "sigma",
    "zero_length", "scale",  "zero_length_sigma", "scale_sigma", "calibration"};
const std::vector<std::string> kVoltageCalibrationKeys = {"offset_v", "slope_v_per_unit"};
const std::vector<std::string> kRegionKeys = {"hull", "heading_deg", "poses"};
const std::vector<std::string> kCovarianceKeys = {"parameters", "matrix"};

// Largest scale_sigma accepted: a 1-sigma of 0.5 or more lets the scale reach
// 0 at 2 sigma (a fraction, not a percent).
constexpr double kMaxScaleSigma = 0.5;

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

// An optional number: absent (or null) leaves *out empty.
Status GetOptionalNumber(const json& obj, const char* key, const std::string& where,
                         std::optional<double>* out) {
  out->reset();
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return Status::Ok();
  double v = 0.0;
  Status s = GetNumber(obj, key, where, true, 0.0, &v);
  if (!s.ok()) return s;
  *out = v;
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

// A fixed-size array of finite numbers at `value` (named `where`).
Status GetNumbers(const json& value, const std::string& where, size_t min_size, size_t max_size,
                  std::vector<double>* out) {
  const std::string size_text = min_size == max_size
                                    ? std::to_string(min_size)
                                    : std::to_string(min_size) + " or " + std::to_string(max_size);
  if (!value.is_array() || value.size() < min_size || value.size() > max_size) {
    return InvalidArgument(where + ": must be an array of " + size_text + " numbers");
  }
  out->clear();
  for (size_t k = 0; k < value.size(); ++k) {
    const json& v = value[k];
    if (!v.is_number()) {
      return InvalidArgument(where + "[" + std::to_string(k) + "]: must be a number, got " +
                             v.dump());
    }
    out->push_back(v.get<double>());
    if (!std::isfinite(out->back())) {
      return InvalidArgument(where + "[" + std::to_string(k) + "]: must be finite");
    }
  }
  return Status::Ok();
}

// The pair of finite numbers at obj[key] (named `where`.key); missing is an error.
Status GetPair(const json& obj, const char* key, const std::string& where,
               std::vector<double>* out) {
  auto it = obj.find(key);
  if (it == obj.end()) return InvalidArgument(where + "." + key + ": missing");
  return GetNumbers(*it, where + "." + key, 2, 2, out);
}

Status GetXyz(const json& obj, const std::string& where, Eigen::Vector3d* out) {
  auto it = obj.find("xyz");
  if (it == obj.end()) return InvalidArgument(where + ".xyz: missing");
  std::vector<double> v;
  Status s = GetNumbers(*it, where + ".xyz", 2, 3, &v);
  if (!s.ok()) {
    if (!it->is_array() || it->size() < 2 || it->size() > 3)
      return InvalidArgument(where + ".xyz: must be an array of 3 numbers");
    return s;
  }
  *out = Eigen::Vector3d(v[0], v[1], v.size() == 3 ? v[2] : 0.0);
  return Status::Ok();
}

Status GetXyzSigma(const json& obj, const std::string& where, std::optional<Eigen::Vector3d>* out) {
  out->reset();
  auto it = obj.find("xyz_sigma");
  if (it == obj.end() || it->is_null()) return Status::Ok();
  std::vector<double> v;
  Status s = GetNumbers(*it, where + ".xyz_sigma", 3, 3, &v);
  if (!s.ok()) return s;
  *out = Eigen::Vector3d(v[0], v[1], v[2]);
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

Status ParseRegion(const json& r, CalibrationRegion* region) {
  const std::string where = "calibration_region";
  if (!r.is_object()) return InvalidArgument(where + ": must be an object");
  Status s = CheckKnownKeys(r, where, kRegionKeys);
  if (!s.ok()) return s;
  auto hull = r.find("hull");
  if (hull == r.end()) return InvalidArgument(where + ".hull: missing");
  if (!hull->is_array() || hull->empty())
    return InvalidArgument(where + ".hull: must be a non-empty array of [x, y] points");
  for (size_t k = 0; k < hull->size(); ++k) {
    std::vector<double> v;
    s = GetNumbers((*hull)[k], where + ".hull[" + std::to_string(k) + "]", 2, 2, &v);
    if (!s.ok()) return s;
    region->hull.emplace_back(v[0], v[1]);
  }
  std::vector<double> h;
  if (!(s = GetPair(r, "heading_deg", where, &h)).ok()) return s;
  region->heading_from_deg = h[0];
  region->heading_to_deg = h[1];
  double poses = 0;
  s = GetNumber(r, "poses", where, false, 0.0, &poses);
  if (!s.ok()) return s;
  if (poses < 0 || poses != std::floor(poses) || poses > 2e9)
    return InvalidArgument(where + ".poses: must be a count (integer >= 0)");
  region->num_poses = static_cast<int>(poses);
  return Status::Ok();
}

Status ParseCovariance(const json& c, CalibrationCovariance* covariance) {
  const std::string where = "calibration_covariance";
  if (!c.is_object()) return InvalidArgument(where + ": must be an object");
  Status s = CheckKnownKeys(c, where, kCovarianceKeys);
  if (!s.ok()) return s;
  auto names = c.find("parameters");
  if (names == c.end()) return InvalidArgument(where + ".parameters: missing");
  if (!names->is_array()) return InvalidArgument(where + ".parameters: must be an array");
  for (size_t k = 0; k < names->size(); ++k) {
    if (!(*names)[k].is_string())
      return InvalidArgument(where + ".parameters[" + std::to_string(k) + "]: must be a string");
    covariance->parameters.push_back((*names)[k].get<std::string>());
  }
  const size_t n = covariance->parameters.size();
  auto matrix = c.find("matrix");
  if (matrix == c.end()) return InvalidArgument(where + ".matrix: missing");
  if (!matrix->is_array() || matrix->size() != n)
    return InvalidArgument(where + ".matrix: must be an array of " + std::to_string(n) +
                           " rows (one per parameter)");
  covariance->matrix.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  for (size_t i = 0; i < n; ++i) {
    std::vector<double> row;
    s = GetNumbers((*matrix)[i], where + ".matrix[" + std::to_string(i) + "]", n, n, &row);
    if (!s.ok()) return s;
    for (size_t j = 0; j < n; ++j) covariance->matrix(i, j) = row[j];
  }
  return Status::Ok();
}

Status ParseLayoutImpl(const json& root, Layout* layout) {
  if (!root.is_object()) return InvalidArgument("top level must be a JSON object");
  Status s = CheckKnownKeys(root, "", kTopLevelKeys);
  if (!s.ok()) return s;
  *layout = Layout();
  if (auto it = root.find("name"); it != root.end()) {
    if (!it->is_string()) return InvalidArgument("name: must be a string");
    layout->name = it->get<std::string>();
  }
  std::string units;
  s = GetString(root, "units", "layout", &units);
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
    if (!(s = CheckKnownKeys(a, where, kPointKeys)).ok()) return s;
    Anchor anchor;
    if (!(s = GetString(a, "id", where, &anchor.id)).ok()) return s;
    if (!(s = GetXyz(a, where, &anchor.xyz_local)).ok()) return s;
    if (!(s = GetXyzSigma(a, where, &anchor.xyz_sigma)).ok()) return s;
    layout->anchors.push_back(anchor);
  }
  for (size_t i = 0; i < attachments->size(); ++i) {
    const std::string where = "attachments[" + std::to_string(i) + "]";
    const json& a = (*attachments)[i];
    if (!a.is_object()) return InvalidArgument(where + ": must be an object");
    if (!(s = CheckKnownKeys(a, where, kAttachmentKeys)).ok()) return s;
    Attachment att;
    if (!(s = GetString(a, "id", where, &att.id)).ok()) return s;
    if (!(s = GetXyz(a, where, &att.xyz_machine)).ok()) return s;
    if (!(s = GetXyzSigma(a, where, &att.xyz_sigma)).ok()) return s;
    if (auto it = a.find("bearing_bias"); it != a.end() && !it->is_null()) {
      std::vector<double> v;
      if (!(s = GetNumbers(*it, where + ".bearing_bias", 2, 2, &v)).ok()) return s;
      att.bearing_bias = Eigen::Vector2d(v[0], v[1]);
    }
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
    if (!(s = CheckKnownKeys(t, where, kTransducerKeys)).ok()) return s;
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
    if (!(s = GetOptionalNumber(t, "zero_length_sigma", where, &tr.zero_length_sigma)).ok())
      return s;
    if (!(s = GetOptionalNumber(t, "scale_sigma", where, &tr.scale_sigma)).ok()) return s;
    if (auto c = t.find("calibration"); c != t.end() && !c->is_null()) {
      const std::string cw = where + ".calibration";
      if (!c->is_object()) return InvalidArgument(cw + ": must be an object");
      if (!(s = CheckKnownKeys(*c, cw, kVoltageCalibrationKeys)).ok()) return s;
      VoltageCalibration cal;
      if (!(s = GetNumber(*c, "offset_v", cw, true, 0, &cal.offset_v)).ok()) return s;
      if (!(s = GetNumber(*c, "slope_v_per_unit", cw, true, 0, &cal.slope_v_per_unit)).ok())
        return s;
      tr.calibration = cal;
    }
    layout->transducers.push_back(tr);
  }
  if (auto r = root.find("calibration_region"); r != root.end() && !r->is_null()) {
    CalibrationRegion region;
    if (!(s = ParseRegion(*r, &region)).ok()) return s;
    layout->calibration_region = region;
  }
  if (auto c = root.find("calibration_covariance"); c != root.end() && !c->is_null()) {
    CalibrationCovariance covariance;
    if (!(s = ParseCovariance(*c, &covariance)).ok()) return s;
    layout->calibration_covariance = covariance;
  }
  if (auto c = root.find("inclinometer"); c != root.end() && !c->is_null()) {
    const std::string where = "inclinometer";
    if (!c->is_object()) return InvalidArgument(where + ": must be an object");
    if (!(s = CheckKnownKeys(*c, where, kInclinometerKeys)).ok()) return s;
    Inclinometer inc;
    if (!(s = GetNumber(*c, "sigma_deg", where, false, 0.1, &inc.sigma_deg)).ok()) return s;
    if (!(s = GetNumber(*c, "roll_offset_deg", where, false, 0.0, &inc.roll_offset_deg)).ok())
      return s;
    if (!(s = GetNumber(*c, "pitch_offset_deg", where, false, 0.0, &inc.pitch_offset_deg)).ok())
      return s;
    layout->inclinometer = inc;
  }
  if (auto c = root.find("footprint"); c != root.end() && !c->is_null()) {
    const std::string where = "footprint";
    if (!c->is_object()) return InvalidArgument(where + ": must be an object");
    if (!(s = CheckKnownKeys(*c, where, kFootprintKeys)).ok()) return s;
    std::vector<double> x, y;
    if (!(s = GetPair(*c, "x", where, &x)).ok() || !(s = GetPair(*c, "y", where, &y)).ok())
      return s;
    layout->footprint = Footprint{x[0], x[1], y[0], y[1]};
  }
  return ValidateLayout(*layout, "");
}

std::string Num(double v) { return ShortestRoundTrip(v); }

std::string NumberArray(const double* v, int n) {
  std::string out = "[";
  for (int k = 0; k < n; ++k) out += (k ? ", " : "") + Num(v[k]);
  return out + "]";
}

// Checks a prior sigma: finite, >= 0, at most `max` (a larger one cannot be
// in the layout's units).
Status CheckSigma(double sigma, double max, const std::string& key, const std::string& why_max) {
  if (!std::isfinite(sigma)) return InvalidArgument(key + ": must be finite");
  if (sigma < 0) return InvalidArgument(key + ": must be >= 0 (a 1-sigma uncertainty)");
  if (sigma > max) return InvalidArgument(key + ": " + Num(sigma) + " is " + why_max);
  return Status::Ok();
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
    if (!a.bearing_bias.allFinite()) return fail(where + ".bearing_bias: must be finite");
    if (a.has_bearing_bias() && layout.inclinometer)
      return fail(where +
                  ".bearing_bias: not with an inclinometer (the seam stage's attitude does not "
                  "model it)");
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

  // Priors: a 1-sigma in the layout's units. One larger than the longest
  // cable's range (or a zero length's own range) cannot be a survey in these
  // units; a scale's is a fraction.
  double max_range = 0.0;
  for (const Transducer& t : layout.transducers) max_range = std::max(max_range, t.range);
  const std::string unit = LengthUnitName(layout.units);
  const std::string too_big_point = "larger than the longest range (" + Num(max_range) + " " +
                                    unit + "): is it in other units than the layout's (" + unit +
                                    ")?";
  auto check_point_sigma = [&](const std::optional<Eigen::Vector3d>& sigma,
                               const std::string& where) {
    if (!sigma) return Status::Ok();
    for (int k = 0; k < 3; ++k) {
      Status s = CheckSigma((*sigma)[k], max_range, where + ".xyz_sigma[" + std::to_string(k) + "]",
                            too_big_point);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  };
  for (size_t i = 0; i < layout.anchors.size(); ++i) {
    Status s = check_point_sigma(layout.anchors[i].xyz_sigma, "anchors[" + std::to_string(i) + "]");
    if (!s.ok()) return fail(s.message());
  }
  for (size_t i = 0; i < layout.attachments.size(); ++i) {
    Status s = check_point_sigma(layout.attachments[i].xyz_sigma,
                                 "attachments[" + std::to_string(i) + "]");
    if (!s.ok()) return fail(s.message());
    // A bearing bias as long as the longest cable's range is not a delay in
    // these units.
    const double amplitude = layout.attachments[i].bearing_bias.norm();
    if (amplitude > max_range)
      return fail("attachments[" + std::to_string(i) + "].bearing_bias: amplitude " +
                  Significant(amplitude, 4) + " is " + too_big_point);
  }
  for (size_t i = 0; i < layout.transducers.size(); ++i) {
    const Transducer& t = layout.transducers[i];
    const std::string where = "transducers[" + std::to_string(i) + "]";
    if (t.zero_length_sigma) {
      Status s = CheckSigma(*t.zero_length_sigma, t.range, where + ".zero_length_sigma",
                            "larger than the transducer's range (" + Num(t.range) + " " + unit +
                                "): is it in other units than the layout's (" + unit + ")?");
      if (!s.ok()) return fail(s.message());
    }
    if (t.scale_sigma) {
      Status s = CheckSigma(*t.scale_sigma, kMaxScaleSigma, where + ".scale_sigma",
                            "not below " + Num(kMaxScaleSigma) +
                                ": a scale's 1-sigma is a fraction (0.01 = 1 pct), not a percent");
      if (!s.ok()) return fail(s.message());
    }
  }

  if (layout.inclinometer) {
    const Inclinometer& inc = *layout.inclinometer;
    if (!(inc.sigma_deg > 0 && inc.sigma_deg <= 10))
      return fail("inclinometer.sigma_deg: must be in (0, 10] (deg)");
    if (!(std::abs(inc.roll_offset_deg) <= 45) || !(std::abs(inc.pitch_offset_deg) <= 45))
      return fail("inclinometer: roll_offset_deg and pitch_offset_deg must be within +/-45 (deg)");
  }
  if (layout.footprint) {
    const Footprint& f = *layout.footprint;
    if (!std::isfinite(f.x_min) || !std::isfinite(f.x_max) || !std::isfinite(f.y_min) ||
        !std::isfinite(f.y_max) || !(f.x_min < f.x_max) || !(f.y_min < f.y_max))
      return fail("footprint: x and y must each be [min, max] with min < max (layout units)");
  }
  if (layout.calibration_region) {
    const CalibrationRegion& r = *layout.calibration_region;
    if (r.hull.empty()) return fail("calibration_region.hull: empty");
    for (size_t k = 0; k < r.hull.size(); ++k)
      if (!r.hull[k].allFinite())
        return fail("calibration_region.hull[" + std::to_string(k) + "]: must be finite");
    const double arc = r.heading_to_deg - r.heading_from_deg;
    if (!std::isfinite(r.heading_from_deg) || !std::isfinite(r.heading_to_deg) || arc < 0 ||
        arc > 360)
      return fail("calibration_region.heading_deg: [from, to] with 0 <= to - from <= 360 (deg)");
    if (r.num_poses < 0) return fail("calibration_region.poses: must be >= 0");
  }
  if (layout.calibration_covariance) {
    const CalibrationCovariance& c = *layout.calibration_covariance;
    const Eigen::Index n = static_cast<Eigen::Index>(c.parameters.size());
    if (c.matrix.rows() != n || c.matrix.cols() != n)
      return fail("calibration_covariance.matrix: must be " + std::to_string(n) + " x " +
                  std::to_string(n) + " (one row and column per parameter)");
    std::set<std::string> names;
    for (size_t k = 0; k < c.parameters.size(); ++k) {
      LayoutParameter p;
      const std::string where = "calibration_covariance.parameters[" + std::to_string(k) + "]";
      if (!ParseLayoutParameterName(layout, c.parameters[k], &p))
        return fail(where + ": \"" + c.parameters[k] +
                    "\" names no layout number (anchors[ID].x|y|z, attachments[ID].x|y|z, "
                    "attachments[ID].bearing_c2|bearing_s2, transducers[ID].zero_length|scale, "
                    "time_offset_s)");
      if (!names.insert(c.parameters[k]).second)
        return fail(where + ": \"" + c.parameters[k] + "\" appears twice");
    }
    if (!c.matrix.allFinite()) return fail("calibration_covariance.matrix: must be finite");
    double max_abs = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) max_abs = std::max(max_abs, std::fabs(c.matrix(i, i)));
    for (Eigen::Index i = 0; i < n; ++i) {
      if (c.matrix(i, i) < 0)
        return fail("calibration_covariance.matrix[" + std::to_string(i) + "][" +
                    std::to_string(i) + "]: a variance must be >= 0");
      for (Eigen::Index j = 0; j < i; ++j)
        if (c.matrix(i, j) != c.matrix(j, i))
          return fail("calibration_covariance.matrix: not symmetric at [" + std::to_string(i) +
                      "][" + std::to_string(j) + "]");
    }
    if (n > 0) {
      const double min_eig =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(c.matrix, Eigen::EigenvaluesOnly)
              .eigenvalues()
              .minCoeff();
      if (min_eig < -1e-9 * std::max(max_abs, 1e-300))
        return fail("calibration_covariance.matrix: not positive semi-definite (eigenvalue " +
                    Significant(min_eig, 3) + ")");
    }
  }
  return Status::Ok();
}

std::string LayoutParameterName(const Layout& layout, const LayoutParameter& p) {
  static const char* kAxis[3] = {"x", "y", "z"};
  switch (p.kind) {
    case LayoutParameter::Kind::kAnchor:
      return "anchors[" + layout.anchors[p.index].id + "]." + kAxis[p.axis];
    case LayoutParameter::Kind::kAttachment:
      return "attachments[" + layout.attachments[p.index].id + "]." + kAxis[p.axis];
    case LayoutParameter::Kind::kZeroLength:
      return "transducers[" + layout.transducers[p.index].id + "].zero_length";
    case LayoutParameter::Kind::kScale:
      return "transducers[" + layout.transducers[p.index].id + "].scale";
    case LayoutParameter::Kind::kTimeOffset:
      return "time_offset_s";
    case LayoutParameter::Kind::kBearingBias:
      return "attachments[" + layout.attachments[p.index].id + "]." +
             (p.axis == 0 ? "bearing_c2" : "bearing_s2");
  }
  return "?";
}

namespace {
// The number `p` names in a (const or mutable) layout.
template <typename L>
auto LayoutParameterSlot(L* layout, const LayoutParameter& p) -> decltype(&layout->time_offset_s) {
  switch (p.kind) {
    case LayoutParameter::Kind::kAnchor:
      return &layout->anchors[p.index].xyz_local[p.axis];
    case LayoutParameter::Kind::kAttachment:
      return &layout->attachments[p.index].xyz_machine[p.axis];
    case LayoutParameter::Kind::kZeroLength:
      return &layout->transducers[p.index].zero_length;
    case LayoutParameter::Kind::kScale:
      return &layout->transducers[p.index].scale;
    case LayoutParameter::Kind::kBearingBias:
      return &layout->attachments[p.index].bearing_bias[p.axis];
    case LayoutParameter::Kind::kTimeOffset:
      break;
  }
  return &layout->time_offset_s;
}
}  // namespace

double GetLayoutParameter(const Layout& layout, const LayoutParameter& parameter) {
  return *LayoutParameterSlot(&layout, parameter);
}

void SetLayoutParameter(const LayoutParameter& parameter, double value, Layout* layout) {
  *LayoutParameterSlot(layout, parameter) = value;
}

bool ParseLayoutParameterName(const Layout& layout, const std::string& name, LayoutParameter* p) {
  if (name == "time_offset_s") {
    *p = LayoutParameter{LayoutParameter::Kind::kTimeOffset, -1, 0};
    return true;
  }
  // LIST[ID].FIELD; the id may hold any character, so the field is after the
  // last "].".
  const size_t open = name.find('[');
  const size_t close = name.rfind("].");
  if (open == std::string::npos || close == std::string::npos || close <= open) return false;
  const std::string list = name.substr(0, open);
  const std::string id = name.substr(open + 1, close - open - 1);
  const std::string field = name.substr(close + 2);
  if (list == "attachments" && (field == "bearing_c2" || field == "bearing_s2")) {
    const int index = layout.AttachmentIndex(id);
    if (index < 0) return false;
    *p = LayoutParameter{LayoutParameter::Kind::kBearingBias, index, field == "bearing_c2" ? 0 : 1};
    return true;
  }
  if (list == "anchors" || list == "attachments") {
    const int index = list == "anchors" ? layout.AnchorIndex(id) : layout.AttachmentIndex(id);
    if (index < 0 || field.size() != 1 || field[0] < 'x' || field[0] > 'z') return false;
    *p = LayoutParameter{
        list == "anchors" ? LayoutParameter::Kind::kAnchor : LayoutParameter::Kind::kAttachment,
        index, field[0] - 'x'};
    return true;
  }
  if (list == "transducers") {
    const int index = layout.TransducerIndex(id);
    if (index < 0) return false;
    if (field == "zero_length") {
      *p = LayoutParameter{LayoutParameter::Kind::kZeroLength, index, 0};
      return true;
    }
    if (field == "scale") {
      *p = LayoutParameter{LayoutParameter::Kind::kScale, index, 0};
      return true;
    }
  }
  return false;
}

Status ParseLayoutJson(const std::string& json_text, const std::string& source, Layout* layout) {
  json root;
  Status s = ParseJson(json_text, source, &root);
  if (!s.ok()) return s;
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
  auto xyz = [](const Eigen::Vector3d& v) { return NumberArray(v.data(), 3); };
  o << "{\n  \"name\": " << json(layout.name).dump() << ",\n";
  o << "  \"units\": \"" << LengthUnitName(layout.units) << "\",\n";
  if (layout.time_offset_s != 0.0)
    o << "  \"time_offset_s\": " << Num(layout.time_offset_s) << ",\n";
  o << "  \"anchors\": [\n";
  for (size_t i = 0; i < layout.anchors.size(); ++i) {
    const Anchor& a = layout.anchors[i];
    o << "    {\"id\": " << json(a.id).dump() << ", \"xyz\": " << xyz(a.xyz_local);
    if (a.xyz_sigma) o << ", \"xyz_sigma\": " << xyz(*a.xyz_sigma);
    o << "}" << (i + 1 < layout.anchors.size() ? ",\n" : "\n");
  }
  o << "  ],\n  \"attachments\": [\n";
  for (size_t i = 0; i < layout.attachments.size(); ++i) {
    const Attachment& a = layout.attachments[i];
    o << "    {\"id\": " << json(a.id).dump() << ", \"xyz\": " << xyz(a.xyz_machine);
    if (a.xyz_sigma) o << ", \"xyz_sigma\": " << xyz(*a.xyz_sigma);
    if (a.has_bearing_bias()) o << ", \"bearing_bias\": " << NumberArray(a.bearing_bias.data(), 2);
    o << "}" << (i + 1 < layout.attachments.size() ? ",\n" : "\n");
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
    if (t.zero_length_sigma) o << ", \"zero_length_sigma\": " << Num(*t.zero_length_sigma);
    if (t.scale_sigma) o << ", \"scale_sigma\": " << Num(*t.scale_sigma);
    if (t.calibration) {
      o << ",\n     \"calibration\": {\"offset_v\": " << Num(t.calibration->offset_v)
        << ", \"slope_v_per_unit\": " << Num(t.calibration->slope_v_per_unit) << "}";
    }
    o << "}" << (i + 1 < layout.transducers.size() ? ",\n" : "\n");
  }
  o << "  ]";
  if (layout.inclinometer) {
    const Inclinometer& inc = *layout.inclinometer;
    o << ",\n  \"inclinometer\": {\"sigma_deg\": " << Num(inc.sigma_deg)
      << ", \"roll_offset_deg\": " << Num(inc.roll_offset_deg)
      << ", \"pitch_offset_deg\": " << Num(inc.pitch_offset_deg) << "}";
  }
  if (layout.footprint) {
    const Footprint& f = *layout.footprint;
    o << ",\n  \"footprint\": {\"x\": [" << Num(f.x_min) << ", " << Num(f.x_max) << "], \"y\": ["
      << Num(f.y_min) << ", " << Num(f.y_max) << "]}";
  }
  if (layout.calibration_region) {
    const CalibrationRegion& r = *layout.calibration_region;
    o << ",\n  \"calibration_region\": {\"poses\": " << r.num_poses << ", \"heading_deg\": ["
      << Num(r.heading_from_deg) << ", " << Num(r.heading_to_deg) << "],\n    \"hull\": [";
    for (size_t k = 0; k < r.hull.size(); ++k)
      o << (k == 0 ? "" : k % 4 == 0 ? ",\n      " : ", ") << NumberArray(r.hull[k].data(), 2);
    o << "]}";
  }
  if (layout.calibration_covariance) {
    const CalibrationCovariance& c = *layout.calibration_covariance;
    o << ",\n  \"calibration_covariance\": {\n    \"parameters\": [";
    for (size_t k = 0; k < c.parameters.size(); ++k)
      o << (k == 0 ? "" : k % 6 == 0 ? ",\n      " : ", ") << json(c.parameters[k]).dump();
    o << "],\n    \"matrix\": [";
    for (Eigen::Index i = 0; i < c.matrix.rows(); ++i) {
      o << (i ? ",\n      [" : "\n      [");
      for (Eigen::Index j = 0; j < c.matrix.cols(); ++j)
        o << (j ? ", " : "") << Num(c.matrix(i, j));
      o << "]";
    }
    o << "]}";
  }
  o << "\n}\n";
  return o.str();
}

Status SaveLayout(const Layout& layout, const std::string& path) {
  Status s = ValidateLayout(layout, path);
  if (!s.ok()) return s;
  return WriteFileAtomically(path, LayoutToJson(layout));
}

}  // namespace wirepose
