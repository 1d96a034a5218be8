#include "layout_opt/layout_problem.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "common/csv_table.h"
#include "common/file_util.h"
#include "common/strict_json.h"

namespace wirepose {
namespace {

using Json = nlohmann::json;

// Small helpers that read one typed value and name the key on failure.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  Status Error(const std::string& key, const std::string& what) const {
    return InvalidArgument(source_ + ": " + key + ": " + what);
  }
  // The object at `path` holds only `known` keys (and "x-" comments).
  Status Keys(const Json& object, const std::string& path,
              std::initializer_list<std::string_view> known) const {
    Status s = CheckKnownKeys(object, path, known);
    if (!s.ok()) return InvalidArgument(source_ + ": " + s.message());
    return Status::Ok();
  }
  Status Number(const Json& j, const std::string& key, double* out) const {
    if (!j.is_number()) return Error(key, "expected a number");
    *out = j.get<double>();
    if (!std::isfinite(*out)) return Error(key, "must be finite");
    return Status::Ok();
  }
  // Optional number member `name` of object `obj` (path `key`).
  Status OptNumber(const Json& obj, const std::string& key, const char* name, double* out) const {
    auto it = obj.find(name);
    if (it == obj.end()) return Status::Ok();
    return Number(*it, key + "." + name, out);
  }
  Status OptPositive(const Json& obj, const std::string& key, const char* name, double* out,
                     bool allow_zero = false) const {
    Status s = OptNumber(obj, key, name, out);
    if (!s.ok()) return s;
    if (allow_zero ? !(*out >= 0) : !(*out > 0))
      return Error(key + "." + name, allow_zero ? "must be >= 0" : "must be > 0");
    return Status::Ok();
  }
  Status OptBool(const Json& obj, const std::string& key, const char* name, bool* out) const {
    auto it = obj.find(name);
    if (it == obj.end()) return Status::Ok();
    if (!it->is_boolean()) return Error(key + "." + name, "expected true or false");
    *out = it->get<bool>();
    return Status::Ok();
  }
  Status Vector(const Json& j, const std::string& key, int n, Eigen::VectorXd* out) const {
    if (!j.is_array() || static_cast<int>(j.size()) != n)
      return Error(key, "expected an array of " + std::to_string(n) + " numbers");
    out->resize(n);
    for (int i = 0; i < n; ++i) {
      Status s = Number(j[i], key + "[" + std::to_string(i) + "]", &(*out)[i]);
      if (!s.ok()) return s;
    }
    return Status::Ok();
  }
  Status Vec3(const Json& j, const std::string& key, Eigen::Vector3d* out) const {
    Eigen::VectorXd v;
    Status s = Vector(j, key, 3, &v);
    if (s.ok()) *out = v;
    return s;
  }
  Status Object(const Json& parent, const std::string& key, const char* name,
                const Json** out) const {
    auto it = parent.find(name);
    if (it == parent.end()) return Error(key.empty() ? name : key + "." + name, "missing");
    if (!it->is_object()) return Error(key.empty() ? name : key + "." + name, "expected an object");
    *out = &*it;
    return Status::Ok();
  }
  // A box {"min": [x, y, z], "max": [...]} (and "name" when `named`).
  Status Box(const Json& j, const std::string& key, Box3* box, bool named = false) const {
    if (!j.is_object()) return Error(key, "expected an object with min and max");
    Status k = named ? Keys(j, key, {"min", "max", "name"}) : Keys(j, key, {"min", "max"});
    if (!k.ok()) return k;
    if (!j.contains("min")) return Error(key + ".min", "missing");
    if (!j.contains("max")) return Error(key + ".max", "missing");
    Status s = Vec3(j["min"], key + ".min", &box->min);
    if (s.ok()) s = Vec3(j["max"], key + ".max", &box->max);
    if (!s.ok()) return s;
    if ((box->max.array() < box->min.array()).any())
      return Error(key, "max must be >= min on every axis");
    return Status::Ok();
  }

 private:
  std::string source_;
};

Status ParsePoints(const Reader& r, const Json& root, const char* name, double seam_height,
                   bool local_frame, std::vector<PointSpec>* points) {
  auto it = root.find(name);
  if (it == root.end()) return r.Error(name, "missing");
  if (!it->is_array() || it->empty()) return r.Error(name, "expected a non-empty array");
  std::set<std::string> ids;
  for (size_t i = 0; i < it->size(); ++i) {
    const Json& j = (*it)[i];
    const std::string key = std::string(name) + "[" + std::to_string(i) + "]";
    if (!j.is_object()) return r.Error(key, "expected an object");
    Status k = r.Keys(j, key, {"id", "region", "initial"});
    if (!k.ok()) return k;
    PointSpec p;
    if (!j.contains("id") || !j["id"].is_string() || j["id"].get<std::string>().empty())
      return r.Error(key + ".id", "expected a non-empty string");
    p.id = j["id"].get<std::string>();
    if (!ids.insert(p.id).second) return r.Error(key + ".id", "duplicate id " + p.id);
    Box3 box;
    if (!j.contains("region")) return r.Error(key + ".region", "missing");
    Status s = r.Box(j["region"], key + ".region", &box);
    if (!s.ok()) return s;
    p.region.min = box.min;
    p.region.max = box.max;
    if (local_frame && (box.min.z() < 0 || box.max.z() > seam_height))
      return r.Error(key + ".region", "z must stay within 0 .. seam_height");
    if (!j.contains("initial")) return r.Error(key + ".initial", "missing");
    s = r.Vec3(j["initial"], key + ".initial", &p.initial);
    if (!s.ok()) return s;
    if ((p.initial.array() < box.min.array() - 1e-9).any() ||
        (p.initial.array() > box.max.array() + 1e-9).any())
      return r.Error(key + ".initial", "outside the region");
    points->push_back(p);
  }
  return Status::Ok();
}

std::string JoinPath(const std::string& base_dir, const std::string& path) {
  if (path.empty() || path[0] == '/' || base_dir.empty()) return path;
  return base_dir + "/" + path;
}

Status ParsePoseFile(const Reader& r, const std::string& key, const std::string& name,
                     const std::string& path, ManeuverPath* out) {
  CsvTable table;
  Status s = ReadCsvTable(path, &table);
  if (!s.ok()) return r.Error(key, s.message());
  std::vector<int> col;
  s = table.RequireColumns({"t", "x", "y", "heading_deg"}, &col);
  if (!s.ok()) return r.Error(key, s.message());
  std::vector<double> t;
  std::vector<Pose2> poses;
  for (size_t i = 0; i < table.rows.size(); ++i) {
    double v[4];
    for (int c = 0; c < 4; ++c) {
      s = table.GetDouble(static_cast<int>(i), col[c], &v[c]);
      if (!s.ok()) return r.Error(key, s.message());
      if (!std::isfinite(v[c])) return r.Error(key, path + ": non-finite value");
    }
    if (!t.empty() && !(v[0] > t.back())) return r.Error(key, path + ": t must increase strictly");
    t.push_back(v[0]);
    poses.emplace_back(v[1], v[2], DegToRad(v[3]));
  }
  if (t.size() < 2) return r.Error(key, path + ": needs at least two poses");
  *out = ManeuverPath::FromSamples(name, t, poses);
  return Status::Ok();
}

}  // namespace

ManeuverPath ManeuverPath::FromManeuver(const Maneuver& maneuver) {
  ManeuverPath p;
  p.name_ = maneuver.name();
  p.duration_ = maneuver.duration();
  p.is_smoothstep_ = true;
  p.maneuver_ = maneuver;
  return p;
}

ManeuverPath ManeuverPath::FromSamples(const std::string& name, const std::vector<double>& t,
                                       const std::vector<Pose2>& poses) {
  ManeuverPath p;
  p.name_ = name;
  p.poses_ = poses;
  for (double ti : t) p.t_.push_back(ti - t.front());
  p.duration_ = p.t_.empty() ? 0.0 : p.t_.back();
  return p;
}

Pose2 ManeuverPath::PoseAt(double t) const {
  if (is_smoothstep_) return maneuver_.PoseAt(t);
  if (poses_.empty()) return Pose2();
  if (t <= 0) return poses_.front();
  if (t >= duration_) return poses_.back();
  const size_t k = std::upper_bound(t_.begin(), t_.end(), t) - t_.begin();  // t_[k-1] <= t < t_[k]
  const double u = (t - t_[k - 1]) / (t_[k] - t_[k - 1]);
  const Pose2& a = poses_[k - 1];
  const Pose2& b = poses_[k];
  return Pose2(a.x + u * (b.x - a.x), a.y + u * (b.y - a.y),
               a.heading_rad + u * WrapAngle(b.heading_rad - a.heading_rad));
}

Eigen::Vector3d ManeuverPath::RateAt(double t) const {
  if (is_smoothstep_) return maneuver_.RateAt(t);
  if (poses_.size() < 2) return Eigen::Vector3d::Zero();
  size_t k = std::upper_bound(t_.begin(), t_.end(), t) - t_.begin();
  k = std::clamp<size_t>(k, 1, t_.size() - 1);
  const Pose2& a = poses_[k - 1];
  const Pose2& b = poses_[k];
  const double dt = t_[k] - t_[k - 1];
  return Eigen::Vector3d(b.x - a.x, b.y - a.y, WrapAngle(b.heading_rad - a.heading_rad)) / dt;
}

std::vector<double> ManeuverPath::EvenTimes(int count) const {
  count = std::max(count, 2);
  std::vector<double> times(count);
  for (int i = 0; i < count; ++i) times[i] = duration_ * i / (count - 1);
  return times;
}

// The parser proper; ParseLayoutProblemJson below turns any nlohmann type
// error it missed (a value of an unexpected type read with get<>() or
// value()) into a status, so no input can throw across the library boundary.
static Status ParseLayoutProblemJsonUnchecked(const std::string& json_text,
                                              const std::string& source,
                                              const std::string& base_dir, LayoutProblem* problem) {
  const Reader r(source);
  Json root;
  Status parsed = ParseJson(json_text, source, &root);
  if (!parsed.ok()) return parsed;
  if (!root.is_object()) return InvalidArgument(source + ": expected a JSON object");
  parsed = r.Keys(root, "",
                  {"name", "units", "mine", "machine", "maneuvers", "transducers", "anchors",
                   "attachments", "topology", "objective", "constraints"});
  if (!parsed.ok()) return parsed;
  LayoutProblem p;
  p.source = source;
  if (root.contains("name") && !root["name"].is_string())
    return r.Error("name", "expected a string");
  p.name = root.value("name", std::string("layout-problem"));
  if (root.contains("units")) {
    if (!root["units"].is_string() || !ParseLengthUnit(root["units"].get<std::string>(), &p.units))
      return r.Error("units", "expected \"ft\", \"in\" or \"m\"");
  }

  // Mine: free space polygons and seam height.
  const Json* mine = nullptr;
  Status s = r.Object(root, "", "mine", &mine);
  if (!s.ok()) return s;
  if (!(s = r.Keys(*mine, "mine", {"seam_height", "free_space"})).ok()) return s;
  s = r.OptPositive(*mine, "mine", "seam_height", &p.seam_height);
  if (!s.ok()) return s;
  auto fs = mine->find("free_space");
  if (fs == mine->end()) return r.Error("mine.free_space", "missing");
  if (!fs->is_array() || fs->empty())
    return r.Error("mine.free_space", "expected a non-empty array of polygons");
  for (size_t i = 0; i < fs->size(); ++i) {
    const std::string key = "mine.free_space[" + std::to_string(i) + "]";
    const Json& j = (*fs)[i];
    if (j.is_object() && !(s = r.Keys(j, key, {"name", "polygon"})).ok()) return s;
    const Json& poly = j.is_object() && j.contains("polygon") ? j["polygon"] : j;
    if (!poly.is_array() || poly.size() < 3)
      return r.Error(key, "expected a polygon of at least 3 [x, y] points");
    Polygon2 polygon;
    for (size_t k = 0; k < poly.size(); ++k) {
      Eigen::VectorXd v;
      s = r.Vector(poly[k], key + ".polygon[" + std::to_string(k) + "]", 2, &v);
      if (!s.ok()) return s;
      polygon.vertices.emplace_back(v[0], v[1]);
    }
    double area2 = 0;
    const auto& v = polygon.vertices;
    for (size_t k = 0; k < v.size(); ++k) {
      const auto& a = v[k];
      const auto& b = v[(k + 1) % v.size()];
      area2 += a.x() * b.y() - a.y() * b.x();
    }
    if (std::abs(area2) < 1e-9) return r.Error(key, "polygon has zero area");
    p.free_space.push_back(polygon);
  }

  // Machine: body and keep-out boxes (machine frame).
  const Json* machine = nullptr;
  s = r.Object(root, "", "machine", &machine);
  if (!s.ok()) return s;
  if (!(s = r.Keys(*machine, "machine", {"body", "keep_out"})).ok()) return s;
  if (!machine->contains("body")) return r.Error("machine.body", "missing");
  s = r.Box((*machine)["body"], "machine.body", &p.body_machine);
  if (!s.ok()) return s;
  if (machine->contains("keep_out")) {
    const Json& ko = (*machine)["keep_out"];
    if (!ko.is_array()) return r.Error("machine.keep_out", "expected an array of boxes");
    for (size_t i = 0; i < ko.size(); ++i) {
      const std::string key = "machine.keep_out[" + std::to_string(i) + "]";
      Box3 box;
      s = r.Box(ko[i], key, &box, /*named=*/true);
      if (!s.ok()) return s;
      p.keep_out_machine.push_back(box);
      if (ko[i].contains("name") && !ko[i]["name"].is_string())
        return r.Error(key + ".name", "expected a string");
      p.keep_out_names.push_back(ko[i].value("name", "keep_out_" + std::to_string(i)));
    }
  }

  // Maneuvers.
  auto mv = root.find("maneuvers");
  if (mv == root.end()) return r.Error("maneuvers", "missing");
  if (!mv->is_array() || mv->empty()) return r.Error("maneuvers", "expected a non-empty array");
  for (size_t i = 0; i < mv->size(); ++i) {
    const std::string key = "maneuvers[" + std::to_string(i) + "]";
    const Json& j = (*mv)[i];
    if (j.is_object() && !(s = r.Keys(j, key, {"name", "poses_csv"})).ok()) return s;
    if (!j.is_object() || !j.contains("name") || !j["name"].is_string())
      return r.Error(key + ".name", "expected a string");
    const std::string name = j["name"].get<std::string>();
    if (j.contains("poses_csv")) {
      if (!j["poses_csv"].is_string()) return r.Error(key + ".poses_csv", "expected a path");
      ManeuverPath path;
      s = ParsePoseFile(r, key + ".poses_csv", name,
                        JoinPath(base_dir, j["poses_csv"].get<std::string>()), &path);
      if (!s.ok()) return s;
      p.maneuvers.push_back(path);
    } else {
      Maneuver m;
      if (!Maneuver::Reference(name, &m))
        return r.Error(key + ".name", "unknown maneuver \"" + name +
                                          "\" (SCENARIO.md: advance, crosscut; or give poses_csv)");
      p.maneuvers.push_back(ManeuverPath::FromManeuver(m));
    }
  }

  // Transducers.
  const Json* tr = nullptr;
  s = r.Object(root, "", "transducers", &tr);
  if (!s.ok()) return s;
  s = r.Keys(*tr, "transducers", {"range", "sigma", "accuracy", "zero_length", "min_length"});
  if (!s.ok()) return s;
  s = r.OptPositive(*tr, "transducers", "range", &p.transducer.range);
  if (s.ok()) s = r.OptPositive(*tr, "transducers", "sigma", &p.transducer.sigma);
  if (s.ok()) s = r.OptPositive(*tr, "transducers", "accuracy", &p.transducer.accuracy);
  if (s.ok()) s = r.OptPositive(*tr, "transducers", "zero_length", &p.transducer.zero_length, true);
  if (s.ok()) s = r.OptPositive(*tr, "transducers", "min_length", &p.transducer.min_length, true);
  if (!s.ok()) return s;

  s = ParsePoints(r, root, "anchors", p.seam_height, true, &p.anchors);
  if (s.ok()) s = ParsePoints(r, root, "attachments", p.seam_height, false, &p.attachments);
  if (!s.ok()) return s;

  // Topology.
  auto topo = root.find("topology");
  if (topo == root.end()) return r.Error("topology", "missing");
  if (topo->is_string() && topo->get<std::string>() == "2x2") {
    if (p.anchors.size() != 2 || p.attachments.size() != 2)
      return r.Error("topology", "\"2x2\" needs exactly 2 anchors and 2 attachments");
    p.pairs = {{0, 0}, {0, 1}, {1, 0}, {1, 1}};
  } else if (topo->is_string() && topo->get<std::string>() == "all") {
    for (size_t a = 0; a < p.anchors.size(); ++a)
      for (size_t m = 0; m < p.attachments.size(); ++m)
        p.pairs.emplace_back(static_cast<int>(a), static_cast<int>(m));
  } else if (topo->is_object() && !(s = r.Keys(*topo, "topology", {"pairs"})).ok()) {
    return s;
  } else if (topo->is_object() && topo->contains("pairs") && (*topo)["pairs"].is_array()) {
    const Json& pairs = (*topo)["pairs"];
    std::set<std::pair<int, int>> seen;
    for (size_t i = 0; i < pairs.size(); ++i) {
      const std::string key = "topology.pairs[" + std::to_string(i) + "]";
      const Json& j = pairs[i];
      if (!j.is_array() || j.size() != 2 || !j[0].is_string() || !j[1].is_string())
        return r.Error(key, "expected [anchor id, attachment id]");
      int a = -1, m = -1;
      for (size_t k = 0; k < p.anchors.size(); ++k)
        if (p.anchors[k].id == j[0].get<std::string>()) a = static_cast<int>(k);
      for (size_t k = 0; k < p.attachments.size(); ++k)
        if (p.attachments[k].id == j[1].get<std::string>()) m = static_cast<int>(k);
      if (a < 0) return r.Error(key, "unknown anchor " + j[0].get<std::string>());
      if (m < 0) return r.Error(key, "unknown attachment " + j[1].get<std::string>());
      if (!seen.insert({a, m}).second) return r.Error(key, "duplicate pair");
      p.pairs.emplace_back(a, m);
    }
  } else {
    return r.Error("topology",
                   "expected \"2x2\", \"all\" or {\"pairs\": [[anchor, attachment], ...]}");
  }
  if (p.pairs.size() < 3) return r.Error("topology", "needs at least 3 transducers");

  // Objective and constraints (all optional).
  if (root.contains("objective")) {
    const Json& o = root["objective"];
    if (!o.is_object()) return r.Error("objective", "expected an object");
    s = r.Keys(o, "objective",
               {"target_position", "target_heading_deg", "one_transducer_lost", "sample_rate_error",
                "sample_rate_hz", "fault_target", "fault_noncentrality", "seam_attitudes_deg",
                "seam_inclinometer_sigma_deg", "seam_floor_height_sigma"});
    if (!s.ok()) return s;
    ObjectiveSpec& ob = p.objective;
    s = r.OptPositive(o, "objective", "target_position", &ob.target_position);
    if (s.ok()) s = r.OptPositive(o, "objective", "target_heading_deg", &ob.target_heading_deg);
    if (s.ok()) s = r.OptBool(o, "objective", "one_transducer_lost", &ob.one_transducer_lost);
    if (s.ok()) s = r.OptBool(o, "objective", "sample_rate_error", &ob.sample_rate_error);
    if (s.ok()) s = r.OptPositive(o, "objective", "sample_rate_hz", &ob.sample_rate_hz);
    if (s.ok()) s = r.OptPositive(o, "objective", "fault_target", &ob.fault_target, true);
    if (s.ok()) s = r.OptPositive(o, "objective", "fault_noncentrality", &ob.fault_noncentrality);
    if (s.ok())
      s = r.OptPositive(o, "objective", "seam_inclinometer_sigma_deg",
                        &ob.seam_inclinometer_sigma_deg, true);
    if (s.ok())
      s = r.OptPositive(o, "objective", "seam_floor_height_sigma", &ob.seam_floor_height_sigma,
                        true);
    if (!s.ok()) return s;
    if (auto it = o.find("seam_attitudes_deg"); it != o.end()) {
      if (!it->is_array())
        return r.Error("objective.seam_attitudes_deg",
                       "expected an array of [roll_deg, pitch_deg]");
      for (size_t k = 0; k < it->size(); ++k) {
        const std::string key = "objective.seam_attitudes_deg[" + std::to_string(k) + "]";
        Eigen::VectorXd v;
        if (!(s = r.Vector((*it)[k], key, 2, &v)).ok()) return s;
        if (!(std::abs(v[0]) <= 45) || !(std::abs(v[1]) <= 45))
          return r.Error(key, "roll and pitch must be within +/-45 deg");
        ob.seam_attitudes_deg.push_back(Eigen::Vector2d(v[0], v[1]));
      }
    }
    if (ob.seam_inclinometer_sigma_deg > 10)
      return r.Error("objective.seam_inclinometer_sigma_deg", "must be at most 10 (deg)");
    if (ob.one_transducer_lost && p.pairs.size() < 4)
      return r.Error("objective.one_transducer_lost", "needs at least 4 transducers");
    if (ob.fault_target > 0 && p.pairs.size() < 4)
      return r.Error("objective.fault_target", "needs at least 4 transducers");
  }
  if (root.contains("constraints")) {
    const Json& c = root["constraints"];
    if (!c.is_object()) return r.Error("constraints", "expected an object");
    s = r.Keys(c, "constraints",
               {"min_anchor_spacing", "min_attachment_spacing", "min_cable_angle_deg",
                "keep_out_clearance", "body_clearance", "attachment_exempt_length",
                "side_condition", "side_margin"});
    if (!s.ok()) return s;
    ConstraintSpec& cs = p.constraints;
    s = r.OptPositive(c, "constraints", "min_anchor_spacing", &cs.min_anchor_spacing, true);
    if (s.ok())
      s = r.OptPositive(c, "constraints", "min_attachment_spacing", &cs.min_attachment_spacing,
                        true);
    if (s.ok())
      s = r.OptPositive(c, "constraints", "min_cable_angle_deg", &cs.min_cable_angle_deg, true);
    if (s.ok())
      s = r.OptPositive(c, "constraints", "keep_out_clearance", &cs.keep_out_clearance, true);
    if (s.ok()) s = r.OptPositive(c, "constraints", "body_clearance", &cs.body_clearance, true);
    if (s.ok())
      s = r.OptPositive(c, "constraints", "attachment_exempt_length", &cs.attachment_exempt_length,
                        true);
    if (s.ok()) s = r.OptBool(c, "constraints", "side_condition", &cs.side_condition);
    if (s.ok()) s = r.OptPositive(c, "constraints", "side_margin", &cs.side_margin, true);
    if (!s.ok()) return s;
  }
  *problem = std::move(p);
  return Status::Ok();
}

Status ParseLayoutProblemJson(const std::string& json_text, const std::string& source,
                              const std::string& base_dir, LayoutProblem* problem) {
  try {
    return ParseLayoutProblemJsonUnchecked(json_text, source, base_dir, problem);
  } catch (const std::exception& e) {
    return InvalidArgument(source + ": a value has the wrong type: " + e.what());
  }
}

Status LoadLayoutProblem(const std::string& path, LayoutProblem* problem) {
  std::string text;
  Status s = ReadFileToString(path, &text);
  if (!s.ok()) return s;
  const size_t slash = path.find_last_of('/');
  const std::string base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
  return ParseLayoutProblemJson(text, path, base_dir, problem);
}

Layout MakeLayout(const LayoutProblem& problem, const std::vector<Eigen::Vector3d>& anchors_local,
                  const std::vector<Eigen::Vector3d>& attachments_machine,
                  const std::string& name) {
  Layout layout;
  layout.name = name;
  layout.units = problem.units;
  for (size_t i = 0; i < problem.anchors.size(); ++i)
    layout.anchors.push_back({problem.anchors[i].id, anchors_local[i]});
  for (size_t i = 0; i < problem.attachments.size(); ++i)
    layout.attachments.push_back({problem.attachments[i].id, attachments_machine[i]});
  for (size_t k = 0; k < problem.pairs.size(); ++k) {
    Transducer t;
    t.id = "T" + std::to_string(k + 1);
    t.anchor = problem.pairs[k].first;
    t.attachment = problem.pairs[k].second;
    t.range = problem.transducer.range;
    t.sigma = problem.transducer.sigma;
    t.zero_length = problem.transducer.zero_length;
    layout.transducers.push_back(t);
  }
  return layout;
}

Layout InitialLayout(const LayoutProblem& problem) {
  std::vector<Eigen::Vector3d> a, m;
  for (const auto& p : problem.anchors) a.push_back(p.initial);
  for (const auto& p : problem.attachments) m.push_back(p.initial);
  return MakeLayout(problem, a, m, problem.name + "-initial");
}

}  // namespace wirepose
