#include "field/daemon_config.h"

#include <arpa/inet.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "common/csv_table.h"
#include "common/file_util.h"
#include "common/strict_json.h"
#include "common/text_format.h"
#include "io/estimator_options.h"

namespace wirepose {
namespace field {
namespace {

using json = nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Exact number text that reads well: integers without an exponent.
std::string NumberText(double v) {
  if (std::isfinite(v) && std::fabs(v) < 1e15 && std::floor(v) == v) return Fmt("%.0f", v);
  return ShortestRoundTrip(v);
}

// Reads typed values out of JSON objects, collecting one message per problem.
class Reader {
 public:
  Reader(std::string source, ConfigErrors* errors) : source_(std::move(source)), errors_(errors) {}

  void Error(const std::string& path, const std::string& message) {
    errors_->messages.push_back(source_ + ": " + (path.empty() ? "" : path + ": ") + message);
  }
  int num_errors() const { return static_cast<int>(errors_->messages.size()); }

  // Every key of `object` must be known (each unknown key is one message).
  bool Object(const json& object, const std::string& path, const std::vector<std::string>& known) {
    if (!object.is_object()) {
      Error(path.empty() ? "(top level)" : path, "must be a JSON object");
      return false;
    }
    for (auto it = object.begin(); it != object.end(); ++it) {
      const json single = json::object({{it.key(), nullptr}});
      const Status s = CheckKnownKeys(single, path, known);
      if (!s.ok()) errors_->messages.push_back(source_ + ": " + s.message());
    }
    return true;
  }

  const json* Find(const json& object, const char* key) {
    auto it = object.find(key);
    return it == object.end() ? nullptr : &*it;
  }

  // A number in [lo, hi] (finite unless hi or lo is infinite and allowed).
  void Number(const json& object, const std::string& path, const char* key, double lo, double hi,
              bool required, double* out) {
    const json* v = Find(object, key);
    const std::string where = JsonKeyPath(path, key);
    if (v == nullptr) {
      if (required) Error(where, "missing (a number)");
      return;
    }
    if (!v->is_number()) {
      Error(where, "must be a number, not " + Describe(*v));
      return;
    }
    const double d = v->get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) {
      Error(where, Range(d, lo, hi));
      return;
    }
    *out = d;
  }

  void Int(const json& object, const std::string& path, const char* key, int lo, int hi,
           bool required, int* out) {
    const json* v = Find(object, key);
    const std::string where = JsonKeyPath(path, key);
    if (v == nullptr) {
      if (required) Error(where, "missing (an integer)");
      return;
    }
    if (!v->is_number_integer() &&
        !(v->is_number_float() && std::floor(v->get<double>()) == v->get<double>())) {
      Error(where, "must be an integer, not " + Describe(*v));
      return;
    }
    const double d = v->get<double>();
    if (d < lo || d > hi) {
      Error(where, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                       "], not " + v->dump());
      return;
    }
    *out = static_cast<int>(d);
  }

  void Bool(const json& object, const std::string& path, const char* key, bool* out) {
    const json* v = Find(object, key);
    if (v == nullptr) return;
    if (!v->is_boolean()) {
      Error(JsonKeyPath(path, key), "must be true or false, not " + Describe(*v));
      return;
    }
    *out = v->get<bool>();
  }

  // A string; `allowed` (when not empty) lists the values it may take.
  bool String(const json& object, const std::string& path, const char* key, bool required,
              std::string* out, const std::vector<std::string>& allowed = {}) {
    const json* v = Find(object, key);
    const std::string where = JsonKeyPath(path, key);
    if (v == nullptr) {
      if (required) Error(where, "missing (a string)");
      return false;
    }
    if (!v->is_string()) {
      Error(where, "must be a string, not " + Describe(*v));
      return false;
    }
    const std::string s = v->get<std::string>();
    if (!allowed.empty()) {
      bool ok = false;
      std::string list;
      for (const std::string& a : allowed) {
        ok = ok || a == s;
        list += (list.empty() ? "" : ", ") + a;
      }
      if (!ok) {
        std::string message = "\"" + s + "\" is not one of " + list;
        const std::string near = ClosestName(s, allowed);
        if (!near.empty()) message += " (did you mean \"" + near + "\"?)";
        Error(where, message);
        return false;
      }
    }
    *out = s;
    return true;
  }

  static std::string Describe(const json& v) {
    std::string d = v.dump();
    if (d.size() > 40) d = d.substr(0, 37) + "...";
    return std::string(v.type_name()) + " " + d;
  }

  static std::string Range(double d, double lo, double hi) {
    std::string r = "must be in [" + NumberText(lo) + ", " + NumberText(hi) + "]";
    if (std::isinf(lo) && std::isinf(hi))
      r = "must be finite";
    else if (std::isinf(hi))
      r = "must be >= " + NumberText(lo);
    return r + ", not " + NumberText(d);
  }

 private:
  std::string source_;
  ConfigErrors* errors_;
};

std::string Resolve(const std::string& base_dir, const std::string& path) {
  if (path.empty() || path[0] == '/' || base_dir.empty()) return path;
  return base_dir + "/" + path;
}

bool IsIpv4(const std::string& host) {
  in_addr a;
  return inet_pton(AF_INET, host.c_str(), &a) == 1;
}

// A host a client connects to: an IPv4 address or a plausible DNS name (it is
// resolved when the daemon starts or checks its config).
bool IsHostName(const std::string& host) {
  if (host.empty() || host.size() > 253) return false;
  for (char c : host) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.')) return false;
  }
  return host.front() != '-' && host.front() != '.';
}

// --- Estimator options: io/estimator_options.h's table, every field by name. ---

// The wirepose_estimate flag of each option it has one for.
const std::vector<std::pair<const char*, const char*>>& EstimateFlagOfOption() {
  static const auto* table = new std::vector<std::pair<const char*, const char*>>{
      {"loss", "loss"},
      {"loss_scale_sigmas", "loss_scale"},
      {"false_alarm_probability", "false_alarm_probability"},
      {"integrity_risk", "integrity_risk"},
      {"range_tolerance_sigmas", "range_tolerance_sigmas"},
      {"check_rate", "check_rate"},
      {"recovery_samples", "recovery_samples"},
      {"max_gap_s", "max_gap_s"},
      {"max_speed_m_per_s", "max_speed_m_per_s"},
      {"max_yaw_rate_deg_per_s", "max_yaw_rate_deg_per_s"},
      {"accel_sigma_m_per_s2", "accel_sigma_m_per_s2"},
      {"bias_ewma_lambda", "bias_ewma_lambda"},
      {"angular_accel_sigma_deg_per_s2", "angular_accel_sigma_deg_per_s2"},
      {"white_error_fraction", "white_error_fraction"},
      {"alarm_release_max_undetected_sigmas", "alarm_release_max_undetected_sigmas"},
      {"reading_delay_s", "reading_delay_s"},
      {"reading_time_jitter_s", "reading_time_jitter_s"},
      {"horizontal_alert_limit_m", "horizontal_alert_limit_m"},
      {"heading_alert_limit_deg", "heading_alert_limit_deg"},
      {"report_fused", "report_fused"},
      {"full_pose_from_cables", "full_pose_from_cables"},
      {"full_pose_max_angle_sigma_deg", "full_pose_max_angle_sigma_deg"},
  };
  return *table;
}

bool SameOption(const OptionValue& a, const OptionValue& b) {
  return OptionValueToString(a) == OptionValueToString(b);
}

void ParseEstimator(Reader* r, const json* object, DaemonConfig* config) {
  PoseEstimatorOptions& o = config->estimator;
  if (object != nullptr && r->Object(*object, "estimator", EstimatorKeys())) {
    for (auto it = object->begin(); it != object->end(); ++it) {
      if (IsCommentKey(it.key()) || FindEstimatorOptionField(it.key()) == nullptr) continue;
      const json& v = it.value();
      const std::string where = JsonKeyPath("estimator", it.key());
      OptionValue value;
      if (v.is_boolean()) {
        value = OptionValue::Bool(v.get<bool>());
      } else if (v.is_number()) {
        value = OptionValue::Number(v.get<double>());
      } else if (v.is_string()) {
        value = OptionValue::Text(v.get<std::string>());
      } else if (v.is_array() && v.size() == 2 && v[0].is_number() && v[1].is_number()) {
        value = OptionValue::Vector2(v[0].get<double>(), v[1].get<double>());
      } else {
        r->Error(where,
                 "must be a number, true / false, a text or [x, y], not " + Reader::Describe(v));
        continue;
      }
      const Status s = SetEstimatorOption(it.key(), value, &o);
      if (!s.ok()) r->Error(where, s.message());
    }
  }
  // A file's sampling columns, unless the config gives the sampling (as
  // wirepose_estimate without --reading_delay_s / --reading_time_jitter_s).
  FileSampling& sampling = config->input.sampling;
  sampling.applied = false;
  if (config->input.type == InputType::kFile && sampling.present &&
      (object == nullptr || !object->is_object() ||
       (object->find("reading_delay_s") == object->end() &&
        object->find("reading_time_jitter_s") == object->end()))) {
    o.reading_delay_s = sampling.reading_delay_s;
    o.reading_time_jitter_s = sampling.reading_time_jitter_s;
    sampling.applied = true;
  }
  // The record of what ran: every option with its value, and the
  // wirepose_estimate flags that reproduce them (every flag, set or default,
  // so a replay does not rely on defaults).
  config->estimator_options.clear();
  config->estimator_flags.clear();
  config->estimator_not_in_flags.clear();
  const PoseEstimatorOptions defaults;
  for (const EstimatorOptionField& f : EstimatorOptionFields()) {
    const OptionValue value = GetEstimatorOption(f, o);
    config->estimator_options.emplace_back(f.name, OptionValueToString(value));
    const char* flag = nullptr;
    for (const auto& m : EstimateFlagOfOption()) {
      if (std::string(m.first) == f.name) flag = m.second;
    }
    if (flag != nullptr) {
      config->estimator_flags.push_back(std::string("--") + flag + "=" +
                                        OptionValueToString(value));
    } else if (!SameOption(value, GetEstimatorOption(f, defaults))) {
      config->estimator_not_in_flags.push_back(f.name);
    }
  }
}

void ParseChannels(Reader* r, const json& input, DaemonConfig* config) {
  const json* channels = r->Find(input, "channels");
  const Layout& layout = config->layout;
  if (channels == nullptr) {
    r->Error("input.channels", "missing (one channel per layout transducer)");
    return;
  }
  if (!channels->is_array()) {
    r->Error("input.channels", "must be an array of channel objects");
    return;
  }
  std::vector<ChannelConfig> by_transducer(layout.num_transducers());
  std::vector<bool> seen(layout.num_transducers(), false);
  std::vector<ChannelConfig> by_axis(kNumAttitudeAxes);
  std::vector<bool> axis_seen(kNumAttitudeAxes, false);
  bool attitude_refused = false;  // one message for a layout without an inclinometer
  for (size_t i = 0; i < channels->size(); ++i) {
    const std::string path = "input.channels[" + std::to_string(i) + "]";
    const json& c = (*channels)[i];
    if (!r->Object(c, path,
                   {"transducer", "attitude", "register", "table", "format", "scale", "offset",
                    "quantity", "status_register", "status_table"})) {
      continue;
    }
    ChannelConfig ch;
    const int before = r->num_errors();
    const bool has_transducer = r->Find(c, "transducer") != nullptr;
    const bool has_attitude = r->Find(c, "attitude") != nullptr;
    if (has_transducer && has_attitude) {
      r->Error(path,
               "give \"transducer\" (a cable) or \"attitude\" (an inclinometer axis), not both");
      continue;
    }
    if (!has_transducer && !has_attitude) {
      r->Error(JsonKeyPath(path, "transducer"),
               "missing (a layout transducer id, or \"attitude\": \"roll_deg\" / \"pitch_deg\" "
               "for an inclinometer axis)");
      continue;
    }
    std::string axis_name;
    if (has_attitude &&
        r->String(c, path, "attitude", true, &axis_name, {"roll_deg", "pitch_deg"})) {
      ch.attitude = axis_name == "roll_deg" ? 0 : 1;
      if (!layout.inclinometer) {
        r->Error(JsonKeyPath(path, "attitude"),
                 "an inclinometer channel, but the layout declares no inclinometer (add "
                 "\"inclinometer\": {\"sigma_deg\": ...} to the layout, FORMATS.md)");
        attitude_refused = true;
      } else if (axis_seen[ch.attitude]) {
        r->Error(JsonKeyPath(path, "attitude"), "\"" + axis_name + "\" has a channel already");
      }
    }
    if (has_transducer && r->String(c, path, "transducer", true, &ch.transducer_id)) {
      ch.transducer = layout.TransducerIndex(ch.transducer_id);
      if (ch.transducer < 0 && !layout.transducers.empty()) {
        std::vector<std::string> ids;
        for (const Transducer& t : layout.transducers) ids.push_back(t.id);
        std::string message = "\"" + ch.transducer_id + "\" is not a transducer of the layout";
        const std::string near = ClosestName(ch.transducer_id, ids);
        if (!near.empty()) message += " (did you mean \"" + near + "\"?)";
        r->Error(JsonKeyPath(path, "transducer"), message);
      } else if (ch.transducer >= 0 && seen[ch.transducer]) {
        r->Error(JsonKeyPath(path, "transducer"),
                 "\"" + ch.transducer_id + "\" has a channel already");
      }
    }
    std::string name;
    if (r->String(c, path, "table", false, &name, {"input", "holding"}))
      ParseRegisterTable(name, &ch.table);
    ch.status_table = ch.table;
    if (r->String(c, path, "status_table", false, &name, {"input", "holding"}))
      ParseRegisterTable(name, &ch.status_table);
    if (r->String(c, path, "format", false, &name, {"uint16", "int16", "float32"}))
      ParseRegisterFormat(name, &ch.format);
    if (has_attitude) ch.quantity = ChannelQuantity::kDegrees;
    if (r->String(c, path, "quantity", false, &name, {"volts", "length", "degrees"})) {
      ParseChannelQuantity(name, &ch.quantity);
      if (has_attitude && ch.quantity != ChannelQuantity::kDegrees) {
        r->Error(JsonKeyPath(path, "quantity"),
                 "\"" + name + "\", but an inclinometer axis is read in \"degrees\"");
      } else if (!has_attitude && ch.quantity == ChannelQuantity::kDegrees) {
        r->Error(JsonKeyPath(path, "quantity"),
                 "\"degrees\" is for an inclinometer axis (\"attitude\"); a transducer is "
                 "\"volts\" or \"length\"");
      }
    }
    r->Int(c, path, "register", 0, 65536 - RegisterCount(ch.format), true, &ch.address);
    r->Int(c, path, "status_register", 0, 65535, false, &ch.status_address);
    r->Number(c, path, "scale", -kInf, kInf, false, &ch.scale);
    if (ch.scale == 0) r->Error(JsonKeyPath(path, "scale"), "must not be 0");
    r->Number(c, path, "offset", -kInf, kInf, false, &ch.offset);
    if (ch.transducer >= 0 && ch.quantity == ChannelQuantity::kVolts &&
        !layout.transducers[ch.transducer].calibration) {
      r->Error(JsonKeyPath(path, "quantity"),
               "volts, but transducer \"" + ch.transducer_id +
                   "\" has no calibration in the layout (use \"length\" or add "
                   "calibration.offset_v and calibration.slope_v_per_unit)");
    }
    if (ch.transducer >= 0 && !seen[ch.transducer]) {
      seen[ch.transducer] = true;
      if (r->num_errors() == before) by_transducer[ch.transducer] = ch;
    }
    if (ch.attitude >= 0 && !axis_seen[ch.attitude]) {
      axis_seen[ch.attitude] = true;
      if (r->num_errors() == before) by_axis[ch.attitude] = ch;
    }
  }
  for (int i = 0; i < layout.num_transducers(); ++i) {
    if (!seen[i]) {
      r->Error("input.channels",
               "no channel for layout transducer \"" + layout.transducers[i].id + "\"");
    }
  }
  // An inclinometer is read on both axes or not at all (the estimator needs
  // roll and pitch together).
  if (!attitude_refused && axis_seen[0] != axis_seen[1]) {
    const int have = axis_seen[0] ? 0 : 1;
    r->Error("input.channels", std::string("an inclinometer channel for ") +
                                   AttitudeAxisName(have) + " but none for " +
                                   AttitudeAxisName(1 - have) + " (both axes or none)");
  }
  // Two values in one register (a status register counts too) is a typo.
  std::map<std::pair<int, int>, std::string> used;  // (table, address) -> what
  auto claim = [&](RegisterTable table, int address, const std::string& what) {
    const auto key = std::make_pair(static_cast<int>(table), address);
    auto it = used.find(key);
    if (it != used.end()) {
      r->Error("input.channels", std::string(RegisterTableName(table)) + " register " +
                                     std::to_string(address) + " is used twice: " + it->second +
                                     " and " + what);
    } else {
      used.emplace(key, what);
    }
  };
  std::vector<ChannelConfig> all = by_transducer;
  if (axis_seen[0] && axis_seen[1]) all.insert(all.end(), by_axis.begin(), by_axis.end());
  for (const ChannelConfig& ch : all) {
    if (ch.transducer < 0 && ch.attitude < 0) continue;
    const std::string id = ch.attitude >= 0 ? AttitudeAxisName(ch.attitude) : ch.transducer_id;
    for (int k = 0; k < RegisterCount(ch.format); ++k)
      claim(ch.table, ch.address + k, "the value of \"" + id + "\"");
    if (ch.status_address >= 0)
      claim(ch.status_table, ch.status_address, "the status register of \"" + id + "\"");
  }
  config->input.channels = by_transducer;
  config->input.attitude_channels.clear();
  if (axis_seen[0] && axis_seen[1]) config->input.attitude_channels = by_axis;
}

void ParseInput(Reader* r, const json* input, const std::string& base_dir, DaemonConfig* config) {
  if (input == nullptr) {
    r->Error("input", "missing (an object with \"type\": \"modbus_tcp\" or \"file\")");
    return;
  }
  InputConfig& in = config->input;
  std::string type;
  if (!input->is_object()) {
    r->Error("input", "must be a JSON object");
    return;
  }
  if (!r->String(*input, "input", "type", true, &type, {"modbus_tcp", "file"})) return;
  if (type == "file") {
    in.type = InputType::kFile;
    r->Object(*input, "input", {"type", "path", "pace", "quantity", "exit_at_end"});
    if (r->String(*input, "input", "path", true, &in.path)) in.path = Resolve(base_dir, in.path);
    std::string s;
    if (r->String(*input, "input", "pace", false, &s, {"realtime", "fast"}))
      in.pace = s == "fast" ? FilePace::kFast : FilePace::kRealtime;
    if (r->String(*input, "input", "quantity", false, &s, {"volts", "length"}))
      in.file_volts = s == "volts";
    r->Bool(*input, "input", "exit_at_end", &in.exit_at_end);
    if (!in.path.empty()) {
      const Status sampling = ReadFileSampling(in.path, &in.sampling);
      if (!sampling.ok()) r->Error("input.path", sampling.message());
    }
    if (in.file_volts) {
      for (const Transducer& t : config->layout.transducers) {
        if (!t.calibration) {
          r->Error("input.quantity",
                   "volts, but transducer \"" + t.id + "\" has no calibration in the layout");
          break;
        }
      }
    }
    return;
  }
  in.type = InputType::kModbusTcp;
  r->Object(*input, "input",
            {"type", "host", "port", "unit", "poll_hz", "timeout_ms", "channels",
             "reconnect_min_ms", "reconnect_max_ms", "wait_at_start", "max_read_gap"});
  if (r->String(*input, "input", "host", true, &in.host) && !IsHostName(in.host))
    r->Error("input.host", "\"" + in.host + "\" is not a host name or IPv4 address");
  r->Int(*input, "input", "port", 1, 65535, true, &in.port);
  r->Int(*input, "input", "unit", 0, 255, false, &in.unit);
  r->Number(*input, "input", "poll_hz", 1, 100, false, &in.poll_hz);
  // A request that hangs holds the input thread: at most 800 ms keeps the
  // shutdown within a second.
  r->Int(*input, "input", "timeout_ms", 10, 800, false, &in.timeout_ms);
  r->Int(*input, "input", "reconnect_min_ms", 10, 60000, false, &in.reconnect_min_ms);
  r->Int(*input, "input", "reconnect_max_ms", 10, 600000, false, &in.reconnect_max_ms);
  if (in.reconnect_max_ms < in.reconnect_min_ms)
    r->Error("input.reconnect_max_ms", "must be >= reconnect_min_ms");
  r->Bool(*input, "input", "wait_at_start", &in.wait_at_start);
  r->Int(*input, "input", "max_read_gap", 0, 124, false, &in.max_read_gap);
  ParseChannels(r, *input, config);
}

void ParseListener(Reader* r, const json& o, const std::string& path, std::string* host,
                   int* port) {
  if (r->String(o, path, "host", false, host) && !IsIpv4(*host)) {
    r->Error(JsonKeyPath(path, "host"),
             "\"" + *host + "\" is not an IPv4 address to listen on (e.g. 127.0.0.1, 0.0.0.0)");
  }
  r->Int(o, path, "port", 1, 65535, true, port);
}

void ParsePlc(Reader* r, const json* plc, DaemonConfig* config) {
  if (plc == nullptr) return;
  PlcConfig& p = config->plc;
  p.enabled = true;
  if (!r->Object(*plc, "plc", {"host", "port", "unit", "max_clients"})) return;
  ParseListener(r, *plc, "plc", &p.host, &p.port);
  r->Int(*plc, "plc", "unit", 0, 255, false, &p.unit);
  r->Int(*plc, "plc", "max_clients", 1, 64, false, &p.max_clients);
}

void ParseMqtt(Reader* r, const json* mqtt, const std::string& base_dir, DaemonConfig* config) {
  if (mqtt == nullptr) return;
  MqttConfig& m = config->mqtt;
  m.enabled = true;
  if (!r->Object(
          *mqtt, "mqtt",
          {"host", "port", "topic", "qos", "client_id", "username", "password", "password_file",
           "keepalive_s", "reconnect_min_s", "reconnect_max_s", "queue_max", "tls"})) {
    return;
  }
  if (r->String(*mqtt, "mqtt", "host", true, &m.host) && !IsHostName(m.host))
    r->Error("mqtt.host", "\"" + m.host + "\" is not a host name or IPv4 address");
  r->Int(*mqtt, "mqtt", "port", 1, 65535, false, &m.port);
  if (r->String(*mqtt, "mqtt", "topic", true, &m.topic)) {
    if (m.topic.empty() || m.topic.find_first_of("+#") != std::string::npos ||
        m.topic.back() == '/') {
      r->Error("mqtt.topic", "\"" + m.topic +
                                 "\" must be a non-empty topic without wildcards (+ #) or a "
                                 "trailing /");
    }
  }
  r->Int(*mqtt, "mqtt", "qos", 0, 2, false, &m.qos);
  r->String(*mqtt, "mqtt", "client_id", false, &m.client_id);
  r->String(*mqtt, "mqtt", "username", false, &m.username);
  r->String(*mqtt, "mqtt", "password", false, &m.password);
  std::string password_file;
  if (r->String(*mqtt, "mqtt", "password_file", false, &password_file)) {
    if (r->Find(*mqtt, "password") != nullptr) {
      r->Error("mqtt.password_file", "give password or password_file, not both");
    } else {
      std::string text;
      const Status s = ReadFileToString(Resolve(base_dir, password_file), &text);
      if (!s.ok()) {
        r->Error("mqtt.password_file", s.message());
      } else {
        m.password = text.substr(0, text.find_first_of("\r\n"));
      }
    }
  }
  if (!m.password.empty() && m.username.empty())
    r->Error("mqtt.username", "missing (a password needs a username)");
  r->Int(*mqtt, "mqtt", "keepalive_s", 5, 3600, false, &m.keepalive_s);
  r->Int(*mqtt, "mqtt", "reconnect_min_s", 1, 3600, false, &m.reconnect_min_s);
  r->Int(*mqtt, "mqtt", "reconnect_max_s", 1, 3600, false, &m.reconnect_max_s);
  if (m.reconnect_max_s < m.reconnect_min_s)
    r->Error("mqtt.reconnect_max_s", "must be >= reconnect_min_s");
  r->Int(*mqtt, "mqtt", "queue_max", 1, 100000, false, &m.queue_max);
  const json* tls = r->Find(*mqtt, "tls");
  if (tls != nullptr &&
      r->Object(*tls, "mqtt.tls",
                {"cafile", "capath", "certfile", "keyfile", "version", "insecure"})) {
    MqttTlsConfig& t = m.tls;
    t.enabled = true;
    auto file = [&](const char* key, std::string* out) {
      if (!r->String(*tls, "mqtt.tls", key, false, out)) return;
      *out = Resolve(base_dir, *out);
      std::string text;
      const Status s = ReadFileToString(*out, &text);
      if (!s.ok() && std::string(key) != "capath")
        r->Error(JsonKeyPath("mqtt.tls", key), s.message());
    };
    file("cafile", &t.cafile);
    file("capath", &t.capath);
    file("certfile", &t.certfile);
    file("keyfile", &t.keyfile);
    if (t.cafile.empty() && t.capath.empty())
      r->Error("mqtt.tls", "needs cafile or capath (the CA that signed the broker's certificate)");
    if (t.certfile.empty() != t.keyfile.empty())
      r->Error("mqtt.tls", "certfile and keyfile go together");
    r->String(*tls, "mqtt.tls", "version", false, &t.version, {"tlsv1.2", "tlsv1.3"});
    r->Bool(*tls, "mqtt.tls", "insecure", &t.insecure);
  }
}

void ParseStatusPage(Reader* r, const json* page, DaemonConfig* config) {
  if (page == nullptr) return;
  StatusPageConfig& p = config->status_page;
  p.enabled = true;
  if (!r->Object(*page, "status_page", {"host", "port", "machine_outline", "alarms_kept"})) return;
  ParseListener(r, *page, "status_page", &p.host, &p.port);
  r->Int(*page, "status_page", "alarms_kept", 1, 10000, false, &p.alarms_kept);
  const json* outline = r->Find(*page, "machine_outline");
  if (outline == nullptr) return;
  const std::string path = "status_page.machine_outline";
  if (!outline->is_array() || outline->size() < 3) {
    r->Error(path, "must be a list of at least 3 [x, y] points (machine frame)");
    return;
  }
  for (size_t i = 0; i < outline->size(); ++i) {
    const json& p2 = (*outline)[i];
    if (!p2.is_array() || p2.size() != 2 || !p2[0].is_number() || !p2[1].is_number() ||
        !std::isfinite(p2[0].get<double>()) || !std::isfinite(p2[1].get<double>())) {
      r->Error(path + "[" + std::to_string(i) + "]", "must be [x, y] (two finite numbers)");
      continue;
    }
    p.machine_outline.emplace_back(p2[0].get<double>(), p2[1].get<double>());
  }
}

}  // namespace

const char* RegisterTableName(RegisterTable t) {
  return t == RegisterTable::kInput ? "input" : "holding";
}
const char* RegisterFormatName(RegisterFormat f) {
  switch (f) {
    case RegisterFormat::kUint16:
      return "uint16";
    case RegisterFormat::kInt16:
      return "int16";
    case RegisterFormat::kFloat32:
      return "float32";
  }
  return "?";
}
const char* ChannelQuantityName(ChannelQuantity q) {
  switch (q) {
    case ChannelQuantity::kVolts:
      return "volts";
    case ChannelQuantity::kLength:
      return "length";
    case ChannelQuantity::kDegrees:
      return "degrees";
  }
  return "?";
}
const char* AttitudeAxisName(int axis) { return axis == 0 ? "roll_deg" : "pitch_deg"; }
bool FullPoseOutputs(const DaemonConfig& config) {
  return config.layout.inclinometer.has_value() || config.estimator.full_pose_from_cables;
}
std::vector<ChannelConfig> AllChannels(const InputConfig& input) {
  std::vector<ChannelConfig> all = input.channels;
  all.insert(all.end(), input.attitude_channels.begin(), input.attitude_channels.end());
  return all;
}
bool ParseRegisterTable(const std::string& name, RegisterTable* t) {
  if (name == "input")
    *t = RegisterTable::kInput;
  else if (name == "holding")
    *t = RegisterTable::kHolding;
  else
    return false;
  return true;
}
bool ParseRegisterFormat(const std::string& name, RegisterFormat* f) {
  if (name == "uint16")
    *f = RegisterFormat::kUint16;
  else if (name == "int16")
    *f = RegisterFormat::kInt16;
  else if (name == "float32")
    *f = RegisterFormat::kFloat32;
  else
    return false;
  return true;
}
bool ParseChannelQuantity(const std::string& name, ChannelQuantity* q) {
  if (name == "volts")
    *q = ChannelQuantity::kVolts;
  else if (name == "length")
    *q = ChannelQuantity::kLength;
  else if (name == "degrees")
    *q = ChannelQuantity::kDegrees;
  else
    return false;
  return true;
}
int RegisterCount(RegisterFormat f) { return f == RegisterFormat::kFloat32 ? 2 : 1; }

const std::vector<std::string>& EstimatorKeys() {
  static const std::vector<std::string>* keys = [] {
    auto* k = new std::vector<std::string>;
    for (const EstimatorOptionField& f : EstimatorOptionFields()) k->push_back(f.name);
    return k;
  }();
  return *keys;
}

bool ParseDaemonConfig(const std::string& json_text, const std::string& source,
                       const std::string& base_dir, DaemonConfig* config, ConfigErrors* errors) {
  *config = DaemonConfig();
  config->source = source;
  const size_t errors_before = errors->messages.size();
  json root;
  const Status s = ParseJson(json_text, source, &root);
  if (!s.ok()) {
    errors->messages.push_back(s.message());
    return false;
  }
  Reader r(source, errors);
  if (!r.Object(root, "",
                {"layout", "input", "plc", "mqtt", "log_dir", "stale_after_ms", "status_page",
                 "estimator"})) {
    return false;
  }
  std::string layout;
  bool have_layout = false;
  if (r.String(root, "", "layout", true, &layout)) {
    config->layout_path = Resolve(base_dir, layout);
    Status ls = ReadFileToString(config->layout_path, &config->layout_text);
    if (ls.ok()) ls = ParseLayoutJson(config->layout_text, config->layout_path, &config->layout);
    if (!ls.ok()) {
      r.Error("layout", ls.message());
    } else {
      have_layout = true;
    }
  }
  if (have_layout) {
    ParseInput(&r, r.Find(root, "input"), base_dir, config);
  } else if (r.Find(root, "input") == nullptr) {
    r.Error("input", "missing");
  }
  ParsePlc(&r, r.Find(root, "plc"), config);
  ParseMqtt(&r, r.Find(root, "mqtt"), base_dir, config);
  ParseStatusPage(&r, r.Find(root, "status_page"), config);
  if (r.String(root, "", "log_dir", false, &config->log_dir)) {
    if (config->log_dir.empty()) r.Error("log_dir", "must not be empty (omit it for no logs)");
    config->log_dir = Resolve(base_dir, config->log_dir);
  }
  r.Int(root, "", "stale_after_ms", 1, 600000, false, &config->stale_after_ms);
  if (config->input.type == InputType::kModbusTcp &&
      config->stale_after_ms <= 1000.0 / config->input.poll_hz) {
    r.Error("stale_after_ms", "must be longer than one poll period (" +
                                  NumberText(1000.0 / config->input.poll_hz) + " ms)");
  }
  ParseEstimator(&r, r.Find(root, "estimator"), config);
  if (have_layout) {
    PoseEstimator check(config->layout, config->estimator);
    if (!check.status().ok()) r.Error("estimator", check.status().message());
  }
  // Two listeners on one port of one address cannot both start.
  if (config->plc.enabled && config->status_page.enabled &&
      config->plc.port == config->status_page.port) {
    r.Error("status_page.port", "same port as plc.port (" + std::to_string(config->plc.port) + ")");
  }
  if (!config->plc.enabled && !config->mqtt.enabled && !config->status_page.enabled &&
      config->log_dir.empty()) {
    r.Error("", "no output: give at least one of plc, mqtt, status_page, log_dir");
  }
  return errors->messages.size() == errors_before;
}

bool LoadDaemonConfig(const std::string& path, DaemonConfig* config, ConfigErrors* errors) {
  std::string text;
  const Status s = ReadFileToString(path, &text);
  if (!s.ok()) {
    errors->messages.push_back(s.message());
    return false;
  }
  const size_t slash = path.find_last_of('/');
  const std::string base_dir = slash == std::string::npos ? "." : path.substr(0, slash);
  return ParseDaemonConfig(text, path, slash == 0 ? "/" : base_dir, config, errors);
}

Status ReadFileSampling(const std::string& path, FileSampling* sampling) {
  *sampling = FileSampling();
  std::ifstream file(path, std::ios::binary);
  if (!file) return Status::Ok();
  std::string line;
  std::vector<std::string> fields;
  int line_number = 0;
  std::vector<std::string> header;
  while (std::getline(file, line)) {
    ++line_number;
    if (line_number == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);
    if (IsBlankLine(line)) continue;
    if (header.empty()) {
      SplitCsvLine(line, &header);
      for (int c = 0; c < static_cast<int>(header.size()); ++c) {
        if (header[c] == "reading_delay_s") sampling->delay_column = c;
        if (header[c] == "reading_time_jitter_s") sampling->jitter_column = c;
      }
      if (sampling->delay_column < 0 && sampling->jitter_column < 0) return Status::Ok();
      continue;
    }
    SplitCsvLine(line, &fields);
    for (const auto& [column, value] :
         {std::pair<int, double*>{sampling->delay_column, &sampling->reading_delay_s},
          std::pair<int, double*>{sampling->jitter_column, &sampling->reading_time_jitter_s}}) {
      if (column < 0) continue;
      const std::string f = column < static_cast<int>(fields.size()) ? fields[column] : "";
      if (!ParseDouble(f, value) || !std::isfinite(*value) || *value < 0) {
        *sampling = FileSampling();
        return InvalidArgument(CsvWhere(path, line_number, header[column]) + ": \"" + f +
                               "\" is not a finite number >= 0 (seconds)");
      }
    }
    sampling->present = true;
    return Status::Ok();
  }
  *sampling = FileSampling();
  return Status::Ok();
}

std::vector<ChannelConfig> DefaultChannels(const Layout& layout) {
  std::vector<ChannelConfig> channels;
  for (int i = 0; i < layout.num_transducers(); ++i) {
    ChannelConfig c;
    c.transducer_id = layout.transducers[i].id;
    c.transducer = i;
    c.address = i;
    c.table = RegisterTable::kInput;
    c.format = RegisterFormat::kUint16;
    c.status_address = 100 + i;
    c.status_table = RegisterTable::kInput;
    if (layout.transducers[i].calibration) {
      c.quantity = ChannelQuantity::kVolts;
      c.scale = 10.0 / 65535.0;
    } else {
      c.quantity = ChannelQuantity::kLength;
      c.scale = 1.1 * layout.transducers[i].range / 65535.0;
    }
    channels.push_back(c);
  }
  return channels;
}

}  // namespace field
}  // namespace wirepose
