// AdStandIn: a Modbus TCP A/D module made of simulated readings, to test and
// demonstrate the daemon without hardware (gpsd's gpsfake, for draw-wire
// transducers).
//
// It serves a simulation (simulator/simulator.h) in real time: at wall-clock
// time epoch + tau it answers with the sample of index floor(tau * rate_hz)
// (clamped to the run, or modulo its length with `loop`), each channel encoded
// as the daemon's channel map says (daemon_config.h ChannelConfig; volts or
// layout units, raw = (value - offset) / scale, uint16 / int16 rounded and
// clamped, float32 high word first) in input (04) or holding (03) registers,
// with the status register 0, or 1 for a missing reading, 2 / 3 for a value
// clamped at the top / bottom of the format. Because the clock is the wall
// clock and the epoch a parameter, a stand-in killed and restarted with the
// same epoch carries on where the machine would be.
//
// Inclinometer channels (AdStandInOptions::attitude_channels, the daemon's
// "attitude" channels) serve the simulation's roll and pitch readings
// (SimulatedSample::roll_reading_deg, pitch_reading_deg, degrees; a run
// without an inclinometer has none: status 1).
//
// Faults (tau in seconds since the epoch, active start <= tau < end):
//   burnout:T2:START[:END]      status register 1, raw 0 (open circuit); the
//                               channel may be an inclinometer axis
//                               (burnout:roll_deg:...), as for the next two
//   over_range:T2:START[:END]   status 2, raw at the format's maximum
//   under_range:T2:START[:END]  status 3, raw at the format's minimum
//   silent:START[:END]          the module takes requests and never answers
//   disconnect:START[:END]      every connection is closed at START and new
//                               ones are refused until END
// several joined by ','.
#ifndef WIREPOSE_FIELD_AD_STANDIN_H_
#define WIREPOSE_FIELD_AD_STANDIN_H_

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"
#include "simulator/simulator.h"

namespace wirepose {
namespace field {

namespace internal {
class ModbusTcpServer;
}

enum class AdFaultKind { kBurnout, kOverRange, kUnderRange, kSilent, kDisconnect };

struct AdFault {
  AdFaultKind kind = AdFaultKind::kBurnout;
  int transducer = -1;  // burnout, over_range, under_range: a transducer's channel
  int attitude = -1;    // ... or an inclinometer axis's (0 roll_deg, 1 pitch_deg)
  double start_s = 0.0;
  double end_s = std::numeric_limits<double>::infinity();
  bool ActiveAt(double tau) const { return tau >= start_s && tau < end_s; }
};

// Parses the fault list above ("" gives none); messages name the bad item.
Status ParseAdFaults(const std::string& text, const Layout& layout, std::vector<AdFault>* faults);

struct AdStandInOptions {
  std::string host = "127.0.0.1";
  int port = 1502;
  std::vector<ChannelConfig> channels;  // empty: DefaultChannels(layout)
  // Inclinometer channels (ChannelConfig::attitude 0 / 1, quantity degrees).
  std::vector<ChannelConfig> attitude_channels;
  // Unix time of tau = 0; NaN: the moment Start() is called.
  double epoch_unix_s = std::numeric_limits<double>::quiet_NaN();
  bool loop = false;
  std::vector<AdFault> faults;
};

// Writes channel `c` with `value` (volts or layout units as c.quantity says;
// NaN = no reading) and `fault` (kOk, kBurnout, kOverRange, kUnderRange) into
// full register images (65536 entries each).
void EncodeAdChannel(const ChannelConfig& c, double value, ChannelHealth fault,
                     uint16_t* input_registers, uint16_t* holding_registers);

class AdStandIn {
 public:
  AdStandIn(const Layout& layout, SimulationResult run, double rate_hz, AdStandInOptions options);
  ~AdStandIn();
  AdStandIn(const AdStandIn&) = delete;
  AdStandIn& operator=(const AdStandIn&) = delete;

  // Binds ("A/D stand-in: cannot listen on H:P: why") and serves.
  Status Start();
  void Stop();

  double epoch_unix_s() const { return epoch_unix_s_; }
  // The sample served at tau seconds after the epoch.
  int SampleIndexAt(double tau) const;
  uint64_t answered() const { return answered_; }

 private:
  void Encode(double tau);
  void Watch();

  Layout layout_;
  SimulationResult run_;
  double rate_hz_;
  AdStandInOptions options_;
  double epoch_unix_s_ = 0.0;
  std::unique_ptr<internal::ModbusTcpServer> server_;
  void* mapping_ = nullptr;  // modbus_mapping_t: 65536 input and holding registers
  std::thread watcher_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> answered_{0};
};

// The stand-in as a program: serves until SIGTERM / SIGINT or, when
// `seconds` > 0, for that long; one line per start and stop on `log`.
// Returns the exit code (1 with one line on `log` when it cannot start).
int ServeAdStandIn(const Layout& layout, SimulationResult run, double rate_hz,
                   const AdStandInOptions& options, double seconds, std::ostream& log);

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_AD_STANDIN_H_
