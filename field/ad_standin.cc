#include "field/ad_standin.h"

#include <modbus/modbus.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>

#include "common/csv_table.h"
#include "field/input_sample.h"
#include "field/internal/modbus_tcp_server.h"
#include "field/plc_registers.h"

namespace wirepose {
namespace field {
namespace {

double WallNow() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<std::string> Split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (;;) {
    const size_t end = text.find(sep, start);
    parts.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return parts;
}

modbus_mapping_t* Mapping(void* p) { return static_cast<modbus_mapping_t*>(p); }

}  // namespace

Status ParseAdFaults(const std::string& text, const Layout& layout, std::vector<AdFault>* faults) {
  faults->clear();
  if (text.empty()) return Status::Ok();
  for (const std::string& item : Split(text, ',')) {
    const std::vector<std::string> f = Split(item, ':');
    const std::string where = "fault \"" + item + "\"";
    AdFault fault;
    size_t next = 1;
    if (f[0] == "burnout" || f[0] == "over_range" || f[0] == "under_range") {
      fault.kind = f[0] == "burnout"      ? AdFaultKind::kBurnout
                   : f[0] == "over_range" ? AdFaultKind::kOverRange
                                          : AdFaultKind::kUnderRange;
      if (f.size() < 3 || f.size() > 4) {
        return InvalidArgument(where + ": expected " + f[0] + ":TRANSDUCER:START_S[:END_S]");
      }
      fault.transducer = layout.TransducerIndex(f[1]);
      if (f[1] == "roll_deg" || f[1] == "pitch_deg") {
        fault.attitude = f[1] == "roll_deg" ? 0 : 1;
      } else if (fault.transducer < 0) {
        return InvalidArgument(where + ": \"" + f[1] +
                               "\" is not a transducer of the layout (nor roll_deg, pitch_deg)");
      }
      next = 2;
    } else if (f[0] == "silent" || f[0] == "disconnect") {
      fault.kind = f[0] == "silent" ? AdFaultKind::kSilent : AdFaultKind::kDisconnect;
      if (f.size() < 2 || f.size() > 3) {
        return InvalidArgument(where + ": expected " + f[0] + ":START_S[:END_S]");
      }
    } else {
      return InvalidArgument(where + ": \"" + f[0] +
                             "\" is not burnout, over_range, under_range, silent or disconnect");
    }
    if (!ParseDouble(f[next], &fault.start_s) || !std::isfinite(fault.start_s)) {
      return InvalidArgument(where + ": start \"" + f[next] + "\" is not a number of seconds");
    }
    if (f.size() > next + 1) {
      if (!ParseDouble(f[next + 1], &fault.end_s) || !(fault.end_s > fault.start_s)) {
        return InvalidArgument(where + ": end \"" + f[next + 1] + "\" must be a number > start");
      }
    }
    faults->push_back(fault);
  }
  return Status::Ok();
}

void EncodeAdChannel(const ChannelConfig& c, double value, ChannelHealth fault,
                     uint16_t* input_registers, uint16_t* holding_registers) {
  uint16_t* regs = (c.table == RegisterTable::kInput ? input_registers : holding_registers);
  uint16_t status = 0;
  double raw = 0.0;
  double lo = 0, hi = 65535;
  if (c.format == RegisterFormat::kInt16) {
    lo = -32768;
    hi = 32767;
  } else if (c.format == RegisterFormat::kFloat32) {
    lo = -3.0e38;
    hi = 3.0e38;
  }
  if (fault == ChannelHealth::kBurnout || (fault == ChannelHealth::kOk && std::isnan(value))) {
    status = 1;
    raw = 0.0;
  } else if (fault == ChannelHealth::kOverRange) {
    status = 2;
    raw = hi;
  } else if (fault == ChannelHealth::kUnderRange) {
    status = 3;
    raw = lo;
  } else {
    raw = (value - c.offset) / c.scale;
    if (c.format != RegisterFormat::kFloat32) raw = std::round(raw);
    if (raw > hi) {
      raw = hi;
      status = 2;
    } else if (raw < lo) {
      raw = lo;
      status = 3;
    }
  }
  switch (c.format) {
    case RegisterFormat::kUint16:
      regs[c.address] = static_cast<uint16_t>(raw);
      break;
    case RegisterFormat::kInt16:
      regs[c.address] = static_cast<uint16_t>(static_cast<int16_t>(raw));
      break;
    case RegisterFormat::kFloat32:
      SetFloat32(static_cast<float>(raw), regs + c.address);
      break;
  }
  if (c.status_address >= 0) {
    uint16_t* status_regs =
        c.status_table == RegisterTable::kInput ? input_registers : holding_registers;
    status_regs[c.status_address] = status;
  }
}

AdStandIn::AdStandIn(const Layout& layout, SimulationResult run, double rate_hz,
                     AdStandInOptions options)
    : layout_(layout), run_(std::move(run)), rate_hz_(rate_hz), options_(std::move(options)) {
  if (options_.channels.empty()) options_.channels = DefaultChannels(layout_);
}

AdStandIn::~AdStandIn() { Stop(); }

int AdStandIn::SampleIndexAt(double tau) const {
  const int n = static_cast<int>(run_.samples.size());
  if (n == 0) return -1;
  long k = static_cast<long>(std::floor(tau * rate_hz_));
  if (options_.loop) {
    k %= n;
    if (k < 0) k += n;
  }
  return static_cast<int>(std::min<long>(std::max<long>(k, 0), n - 1));
}

void AdStandIn::Encode(double tau) {
  const int k = SampleIndexAt(tau);
  if (k < 0) return;
  const SimulatedSample& s = run_.samples[k];
  modbus_mapping_t* m = Mapping(mapping_);
  for (const ChannelConfig& c : options_.channels) {
    ChannelHealth fault = ChannelHealth::kOk;
    for (const AdFault& f : options_.faults) {
      if (f.transducer != c.transducer || f.attitude >= 0 || !f.ActiveAt(tau)) continue;
      if (f.kind == AdFaultKind::kBurnout) fault = ChannelHealth::kBurnout;
      if (f.kind == AdFaultKind::kOverRange) fault = ChannelHealth::kOverRange;
      if (f.kind == AdFaultKind::kUnderRange) fault = ChannelHealth::kUnderRange;
    }
    const double value =
        c.quantity == ChannelQuantity::kVolts ? s.volts[c.transducer] : s.readings[c.transducer];
    EncodeAdChannel(c, value, fault, m->tab_input_registers, m->tab_registers);
  }
  for (const ChannelConfig& c : options_.attitude_channels) {
    ChannelHealth fault = ChannelHealth::kOk;
    for (const AdFault& f : options_.faults) {
      if (f.attitude != c.attitude || f.attitude < 0 || !f.ActiveAt(tau)) continue;
      if (f.kind == AdFaultKind::kBurnout) fault = ChannelHealth::kBurnout;
      if (f.kind == AdFaultKind::kOverRange) fault = ChannelHealth::kOverRange;
      if (f.kind == AdFaultKind::kUnderRange) fault = ChannelHealth::kUnderRange;
    }
    const double value = c.attitude == 0 ? s.roll_reading_deg : s.pitch_reading_deg;
    EncodeAdChannel(c, value, fault, m->tab_input_registers, m->tab_registers);
  }
}

Status AdStandIn::Start() {
  if (run_.samples.empty()) return InvalidArgument("A/D stand-in: the simulation has no samples");
  for (const ChannelConfig& c : options_.channels) {
    if (c.transducer < 0 || c.transducer >= layout_.num_transducers()) {
      return InvalidArgument("A/D stand-in: channel of an unknown transducer");
    }
  }
  for (const ChannelConfig& c : options_.attitude_channels) {
    if (c.attitude < 0 || c.attitude >= kNumAttitudeAxes) {
      return InvalidArgument("A/D stand-in: inclinometer channel without an axis");
    }
  }
  epoch_unix_s_ = std::isnan(options_.epoch_unix_s) ? WallNow() : options_.epoch_unix_s;
  server_ = std::make_unique<internal::ModbusTcpServer>("A/D stand-in", "wp-standin");
  Status s = server_->Listen(options_.host, options_.port, 16);
  if (!s.ok()) {
    server_.reset();
    return s;
  }
  modbus_mapping_t* m = modbus_mapping_new(0, 0, 65536, 65536);
  if (m == nullptr) return IoError("A/D stand-in: cannot allocate the registers");
  mapping_ = m;
  stop_ = false;
  server_->Start([this, m](modbus_t* ctx, const uint8_t* req, int length) -> int {
    const double tau = WallNow() - epoch_unix_s_;
    for (const AdFault& f : options_.faults) {
      if (f.kind == AdFaultKind::kSilent && f.ActiveAt(tau)) return 0;  // never answers
    }
    const int function = req[7];
    if (function != MODBUS_FC_READ_HOLDING_REGISTERS &&
        function != MODBUS_FC_READ_INPUT_REGISTERS) {
      return modbus_reply_exception(ctx, req, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
    }
    const int count = length >= 12 ? (req[10] << 8) | req[11] : 0;
    if (count < 1 || count > MODBUS_MAX_READ_REGISTERS) {
      return modbus_reply_exception(ctx, req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
    }
    Encode(tau);
    const int rc = modbus_reply(ctx, req, length, m);
    if (rc > 0) ++answered_;
    return rc;
  });
  watcher_ = std::thread([this] { Watch(); });
  return Status::Ok();
}

void AdStandIn::Watch() {
  // Disconnect faults: drop everyone when one begins, refuse while it lasts.
  std::vector<bool> dropped(options_.faults.size(), false);
  while (!stop_) {
    const double tau = WallNow() - epoch_unix_s_;
    bool refuse = false;
    for (size_t i = 0; i < options_.faults.size(); ++i) {
      const AdFault& f = options_.faults[i];
      if (f.kind != AdFaultKind::kDisconnect) continue;
      if (tau >= f.start_s && !dropped[i]) {
        dropped[i] = true;
        server_->DropClients();
      }
      if (f.ActiveAt(tau) && std::isfinite(f.end_s)) refuse = true;
    }
    server_->set_refuse(refuse);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void AdStandIn::Stop() {
  stop_ = true;
  if (watcher_.joinable()) watcher_.join();
  if (server_) {
    server_->Stop();
    server_.reset();
  }
  if (mapping_ != nullptr) {
    modbus_mapping_free(Mapping(mapping_));
    mapping_ = nullptr;
  }
}

int ServeAdStandIn(const Layout& layout, SimulationResult run, double rate_hz,
                   const AdStandInOptions& options, double seconds, std::ostream& log) {
  sigset_t set, old;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, &old);
  ::signal(SIGPIPE, SIG_IGN);
  int code = 0;
  {
    const size_t n = run.samples.size();
    AdStandIn standin(layout, std::move(run), rate_hz, options);
    const Status s = standin.Start();
    if (!s.ok()) {
      log << s.message() << "\n";
      code = 1;
    } else {
      log << "A/D stand-in: serving " << n << " samples at " << rate_hz << " Hz on " << options.host
          << ":" << options.port << ", epoch " << std::to_string(standin.epoch_unix_s())
          << (options.loop ? ", looping" : "") << ", faults " << options.faults.size() << std::endl;
      const auto start = std::chrono::steady_clock::now();
      for (;;) {
        timespec wait = {0, 100 * 1000 * 1000};
        const int sig = sigtimedwait(&set, nullptr, &wait);
        if (sig == SIGTERM || sig == SIGINT) break;
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (seconds > 0 && elapsed >= seconds) break;
      }
      standin.Stop();
      log << "A/D stand-in: stopped after " << standin.answered() << " answers" << std::endl;
    }
  }
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
  return code;
}

}  // namespace field
}  // namespace wirepose
