// ModbusAdClient: reads the transducers' channels from a Modbus TCP A/D
// module (Moxa ioLogik, Advantech ADAM, WAGO...) with libmodbus.
//
// Each poll reads every register the channel map names (values and status
// registers), grouped into as few requests as the map allows (PlanReads), and
// decodes each channel (DecodeChannel):
//   raw    = the register(s) as uint16, int16 or float32 (high word first);
//   value  = raw * scale + offset;
//   reading = value (length) or (value - offset_v) / slope_v_per_unit (volts,
//            the transducer's calibration, FORMATS.md);
// a non-zero status register (1 burnout, 2 over-range, 3 under-range, other
// codes unknown) or a non-finite value makes the reading NaN with that reason.
// Inclinometer channels (InputConfig::attitude_channels) are read in the same
// requests and decoded by DecodeAttitudeChannel into the sample's attitude.
// Every request and the connect are bounded by the configured timeout; any
// failure closes the connection (the caller reconnects with backoff), so a
// late answer can never be taken for the next poll's.
#ifndef WIREPOSE_FIELD_MODBUS_INPUT_H_
#define WIREPOSE_FIELD_MODBUS_INPUT_H_

#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"

namespace wirepose {
namespace field {

// One read request: `count` registers of `table` from `start`.
struct ReadBlock {
  RegisterTable table = RegisterTable::kInput;
  int start = 0;
  int count = 0;
};

// Requests that cover every register of `channels`: per table, addresses in
// order, a new request when the gap to the next would exceed `max_gap`
// registers or the request would exceed 125 registers.
std::vector<ReadBlock> PlanReads(const std::vector<ChannelConfig>& channels, int max_gap = 16);

// Decodes one channel from full register images (65536 entries each).
struct DecodedChannel {
  double raw = 0.0;
  double reading = 0.0;  // NaN unless health == kOk
  ChannelHealth health = ChannelHealth::kOk;
  uint16_t status_code = 0;
};
DecodedChannel DecodeChannel(const ChannelConfig& channel, const Transducer& transducer,
                             const uint16_t* input_registers, const uint16_t* holding_registers);

// The largest inclinometer reading the estimator uses (degrees; beyond it the
// machine is taken as level: pose_estimator.h AttitudeSource::kLevelAssumed).
constexpr double kMaxInclinometerDeg = 45.0;

// Decodes an inclinometer channel (quantity degrees): value = raw * scale +
// offset in degrees. A status register not 0 or a non-finite value gives NaN
// with the reason; a finite value beyond +/-kMaxInclinometerDeg is kept with
// health kBeyondLimit.
AttitudeChannelSample DecodeAttitudeChannel(const ChannelConfig& channel,
                                            const uint16_t* input_registers,
                                            const uint16_t* holding_registers);

class ModbusAdClient {
 public:
  ModbusAdClient(const InputConfig& config, const Layout& layout);
  ~ModbusAdClient();
  ModbusAdClient(const ModbusAdClient&) = delete;
  ModbusAdClient& operator=(const ModbusAdClient&) = delete;

  // Resolves the host and connects (bounded by timeout_ms).
  Status Connect();
  bool connected() const { return ctx_ != nullptr; }
  void Close();
  // Any thread: makes a request in progress fail at once (the socket is shut
  // down), so a stop does not wait for the request timeout.
  void Abort();
  // One poll. On failure the connection is closed. The sample's readings are
  // stamped with the midpoint of the first request and the last response.
  Status Poll(const SessionClock& clock, InputSample* sample);

 private:
  InputConfig config_;
  Layout layout_;
  std::vector<ReadBlock> blocks_;
  std::vector<uint16_t> input_;    // 65536 registers
  std::vector<uint16_t> holding_;  // 65536 registers
  void* ctx_ = nullptr;            // modbus_t
  std::mutex fd_mutex_;            // guards fd_ against Abort
  int fd_ = -1;                    // the connection's socket
  std::string where_;              // "A/D module 127.0.0.1:1502"
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_MODBUS_INPUT_H_
