// DaemonConfig: everything wireposed runs on, read from one JSON file.
//
// The keys of FORMATS.md "Field interfaces" are the contract (layout, input,
// plc, mqtt, log_dir, stale_after_ms); docs/FIELD.md lists the optional keys
// this daemon adds (reconnect timing, MQTT credentials and TLS, the status
// page, the estimator options). Every object is checked for unknown keys
// (common/strict_json.h: path and did-you-mean; "x-" keys are comments), every
// value for type and range, the channel map against the layout, and relative
// paths are taken from the config file's directory.
//
// ParseDaemonConfig collects every problem it finds, one message each, so a
// config check names them all at once; the daemon refuses to start on the
// first.
//
//   DaemonConfig config;
//   ConfigErrors errors;
//   if (!LoadDaemonConfig("wireposed.json", &config, &errors)) {
//     for (const std::string& e : errors.messages) std::cerr << e << "\n";
//   }
#ifndef WIREPOSE_FIELD_DAEMON_CONFIG_H_
#define WIREPOSE_FIELD_DAEMON_CONFIG_H_

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace field {

enum class RegisterTable { kInput, kHolding };             // function 04 / 03
enum class RegisterFormat { kUint16, kInt16, kFloat32 };   // float32: high word first
enum class ChannelQuantity { kVolts, kLength, kDegrees };  // degrees: inclinometer axes

const char* RegisterTableName(RegisterTable t);      // "input", "holding"
const char* RegisterFormatName(RegisterFormat f);    // "uint16", "int16", "float32"
const char* ChannelQuantityName(ChannelQuantity q);  // "volts", "length", "degrees"
bool ParseRegisterTable(const std::string& name, RegisterTable* t);
bool ParseRegisterFormat(const std::string& name, RegisterFormat* f);
bool ParseChannelQuantity(const std::string& name, ChannelQuantity* q);
// Registers a value of this format occupies (1 or 2).
int RegisterCount(RegisterFormat f);

// The inclinometer axes a channel may carry (key "attitude"), as the readings
// CSV names them: 0 "roll_deg", 1 "pitch_deg".
constexpr int kNumAttitudeAxes = 2;
const char* AttitudeAxisName(int axis);  // "roll_deg", "pitch_deg"

// One A/D channel: where a transducer's value (or an inclinometer axis's)
// sits in the module's registers. value = raw * scale + offset, in volts (then
// the transducer's calibration gives the reading), in layout units, or, for an
// inclinometer axis, in degrees as the sensor reads them (the layout's
// inclinometer offsets are removed by the estimator).
struct ChannelConfig {
  std::string transducer_id;  // "" for an inclinometer channel
  int transducer = -1;        // index into the layout's transducers; -1 for an inclinometer axis
  int attitude = -1;          // key "attitude": 0 roll_deg, 1 pitch_deg; -1 for a transducer
  int address = 0;            // key "register": 0-based register address
  RegisterTable table = RegisterTable::kInput;
  RegisterFormat format = RegisterFormat::kUint16;
  double scale = 1.0;
  double offset = 0.0;
  ChannelQuantity quantity = ChannelQuantity::kVolts;
  // Per-channel status register (0 normal, 1 burnout, 2 over-range, 3
  // under-range, anything else unknown): -1 when the module has none.
  int status_address = -1;
  RegisterTable status_table = RegisterTable::kInput;  // key "status_table"; default: `table`
};

// The sampling columns a readings CSV may carry (docs/formats.md):
// `reading_delay_s` and `reading_time_jitter_s`, the same on every row
// (wirepose_simulate writes them for its sample-and-hold). A file input whose
// config sets neither estimator option has them applied, as
// wirepose_estimate does without its sampling flags, so the daemon on a file
// gives what wirepose_estimate gives on it.
struct FileSampling {
  bool present = false;   // the header names at least one of them
  int delay_column = -1;  // 0-based column, -1 when absent
  int jitter_column = -1;
  // The first data row's values (0 for an absent column).
  double reading_delay_s = 0.0;
  double reading_time_jitter_s = 0.0;
  bool applied = false;  // set into DaemonConfig::estimator
};

// Reads the header and the first data row of the readings CSV `path`. A file
// that cannot be read or has no data row gives `present` false and no error
// (the input reports it when it opens); a sampling value that is not a finite
// number >= 0 is an error naming the line and the column.
Status ReadFileSampling(const std::string& path, FileSampling* sampling);

enum class InputType { kModbusTcp, kFile };
enum class FilePace { kRealtime, kFast };

struct InputConfig {
  InputType type = InputType::kModbusTcp;
  // modbus_tcp
  std::string host = "127.0.0.1";
  int port = 502;
  int unit = 1;
  double poll_hz = 5.0;         // [1, 100]
  int timeout_ms = 200;         // per request (and per connect); [10, 800]
  int reconnect_min_ms = 100;   // first retry after a failure; doubles per failure
  int reconnect_max_ms = 2000;  // up to this
  // At start the A/D module must answer (else the daemon exits with one line);
  // true: keep retrying instead (a module that boots after the PC).
  bool wait_at_start = false;
  // Registers a request may read through to join two ranges of one table
  // (values and status registers) into one request: fewer round trips, but
  // some modules refuse a request that covers registers they do not have.
  int max_read_gap = 16;
  std::vector<ChannelConfig> channels;  // one per layout transducer, layout order
  // The inclinometer's channels (a layout with an "inclinometer" only): empty,
  // or both axes, index = axis (roll_deg, pitch_deg).
  std::vector<ChannelConfig> attitude_channels;
  // file
  std::string path;
  FilePace pace = FilePace::kRealtime;
  bool file_volts = false;   // key "quantity": "volts" | "length" (default)
  bool exit_at_end = false;  // stop the daemon (exit 0) when the file ends
  FileSampling sampling;     // the file's sampling columns
};

struct PlcConfig {
  bool enabled = false;            // the "plc" key is present
  std::string host = "127.0.0.1";  // the address the server listens on
  int port = 502;
  int unit = 1;         // requests for another unit id get exception 0x0B
  int max_clients = 8;  // further connections are closed at once
};

struct MqttTlsConfig {
  bool enabled = false;  // the "tls" key is present
  std::string cafile;    // CA certificate(s) (PEM); cafile or capath is required
  std::string capath;
  std::string certfile;  // client certificate and key (both or neither)
  std::string keyfile;
  std::string version;    // "tlsv1.2", "tlsv1.3" or "" (library default)
  bool insecure = false;  // skip the server host name check (testing only)
};

struct MqttConfig {
  bool enabled = false;  // the "mqtt" key is present
  std::string host = "127.0.0.1";
  int port = 1883;
  std::string topic = "wirepose/machine";
  int qos = 1;
  std::string client_id;  // default "wireposed-<hostname>-<pid>"
  std::string username;
  std::string password;  // or password_file (first line), kept out of the config
  int keepalive_s = 10;
  int reconnect_min_s = 1;
  int reconnect_max_s = 10;
  int queue_max = 100;  // poses waiting for the broker; the oldest is dropped
  MqttTlsConfig tls;
};

struct StatusPageConfig {
  bool enabled = false;  // the "status_page" key is present
  std::string host = "127.0.0.1";
  int port = 8080;
  // Machine outline in the machine frame (layout units) for the plan view;
  // default: the attachments' bounding box, padded.
  std::vector<Eigen::Vector2d> machine_outline;
  int alarms_kept = 50;  // the last events the page lists
};

struct DaemonConfig {
  std::string source;       // the config file (messages)
  std::string layout_path;  // resolved
  std::string layout_text;  // the layout file as read (logged for replay)
  Layout layout;
  InputConfig input;
  PlcConfig plc;
  MqttConfig mqtt;
  StatusPageConfig status_page;
  std::string log_dir;  // resolved; "" = no logs (key absent)
  int stale_after_ms = 1000;
  PoseEstimatorOptions estimator;
  // Every estimator option with the value used (io/estimator_options.h's
  // names and text), for the session record.
  std::vector<std::pair<std::string, std::string>> estimator_options;
  // The wirepose_estimate flags that reproduce them ("--reading_delay_s=0.1"):
  // every flag it has, set or default, so a replay does not rely on defaults.
  std::vector<std::string> estimator_flags;
  // Options set away from their default that wirepose_estimate has no flag
  // for (its replay would differ); the daemon warns at start.
  std::vector<std::string> estimator_not_in_flags;
};

// The option keys the config accepts under "estimator": every
// PoseEstimatorOptions field by its name (io/estimator_options.h), with that
// table's types and checks ("machine_side_local": [x, y]).
const std::vector<std::string>& EstimatorKeys();

struct ConfigErrors {
  std::vector<std::string> messages;  // "wireposed.json: input.poll_hz: must be in [1, 100]"
  bool empty() const { return messages.empty(); }
};

// The outputs carry the full pose (z, roll, pitch, their sigmas, the attitude
// source): the layout declares an inclinometer, or the estimator fits the full
// pose to the cables (PoseEstimatorOptions::full_pose_from_cables).
bool FullPoseOutputs(const DaemonConfig& config);

// Every channel the A/D module is read for: the transducers', then the
// inclinometer's.
std::vector<ChannelConfig> AllChannels(const InputConfig& input);

// Parses and validates; relative paths resolve against `base_dir`. True when
// there is no error. Reads the layout file (and the MQTT password_file).
bool ParseDaemonConfig(const std::string& json_text, const std::string& source,
                       const std::string& base_dir, DaemonConfig* config, ConfigErrors* errors);
bool LoadDaemonConfig(const std::string& path, DaemonConfig* config, ConfigErrors* errors);

// Channels for a layout when a stand-in has no config: channel i at input
// register i (uint16, 0-10 V over 0-65535 counts, status register 100 + i),
// volts when the transducer has a calibration, else length (0 to 1.1 x range).
std::vector<ChannelConfig> DefaultChannels(const Layout& layout);

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_DAEMON_CONFIG_H_
