#include "field/modbus_input.h"

#include <arpa/inet.h>
#include <modbus/modbus.h>
#include <netdb.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "field/plc_registers.h"

namespace wirepose {
namespace field {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

modbus_t* Ctx(void* p) { return static_cast<modbus_t*>(p); }

// The IPv4 address of `host` (a dotted quad is taken as it is).
Status ResolveIpv4(const std::string& host, std::string* ip) {
  in_addr a;
  if (inet_pton(AF_INET, host.c_str(), &a) == 1) {
    *ip = host;
    return Status::Ok();
  }
  addrinfo hints;
  std::memset(&hints, 0, sizeof(hints));
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* result = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &result);
  if (rc != 0 || result == nullptr) {
    return NotFound("cannot resolve host \"" + host + "\": " + gai_strerror(rc));
  }
  char text[INET_ADDRSTRLEN];
  inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(result->ai_addr)->sin_addr, text,
            sizeof(text));
  freeaddrinfo(result);
  *ip = text;
  return Status::Ok();
}

}  // namespace

std::vector<ReadBlock> PlanReads(const std::vector<ChannelConfig>& channels, int max_gap) {
  std::vector<ReadBlock> blocks;
  for (RegisterTable table : {RegisterTable::kInput, RegisterTable::kHolding}) {
    std::vector<int> addresses;
    for (const ChannelConfig& c : channels) {
      if (c.table == table) {
        for (int k = 0; k < RegisterCount(c.format); ++k) addresses.push_back(c.address + k);
      }
      if (c.status_address >= 0 && c.status_table == table) addresses.push_back(c.status_address);
    }
    std::sort(addresses.begin(), addresses.end());
    addresses.erase(std::unique(addresses.begin(), addresses.end()), addresses.end());
    for (int a : addresses) {
      if (!blocks.empty() && blocks.back().table == table) {
        ReadBlock& b = blocks.back();
        const int end = b.start + b.count;  // one past the last
        if (a - end <= max_gap && a - b.start + 1 <= MODBUS_MAX_READ_REGISTERS) {
          b.count = a - b.start + 1;
          continue;
        }
      }
      blocks.push_back(ReadBlock{table, a, 1});
    }
  }
  return blocks;
}

namespace {

// The channel's register value and its status register's verdict.
void DecodeRaw(const ChannelConfig& channel, const uint16_t* input_registers,
               const uint16_t* holding_registers, double* raw, ChannelHealth* health,
               uint16_t* status_code) {
  const uint16_t* regs =
      (channel.table == RegisterTable::kInput ? input_registers : holding_registers) +
      channel.address;
  switch (channel.format) {
    case RegisterFormat::kUint16:
      *raw = regs[0];
      break;
    case RegisterFormat::kInt16:
      *raw = static_cast<int16_t>(regs[0]);
      break;
    case RegisterFormat::kFloat32:
      *raw = GetFloat32(regs);
      break;
  }
  *health = ChannelHealth::kOk;
  *status_code = 0;
  if (channel.status_address >= 0) {
    const uint16_t* status_regs =
        channel.status_table == RegisterTable::kInput ? input_registers : holding_registers;
    *status_code = status_regs[channel.status_address];
    switch (*status_code) {
      case 0:
        break;
      case 1:
        *health = ChannelHealth::kBurnout;
        break;
      case 2:
        *health = ChannelHealth::kOverRange;
        break;
      case 3:
        *health = ChannelHealth::kUnderRange;
        break;
      default:
        *health = ChannelHealth::kBadStatus;
        break;
    }
  }
}

// The channel's value, raw * scale + offset, from DecodeRaw; NaN when its
// health is not kOk (a non-finite value makes it kBadValue).
double DecodeValue(const ChannelConfig& channel, const uint16_t* input_registers,
                   const uint16_t* holding_registers, double* raw, ChannelHealth* health,
                   uint16_t* status_code) {
  DecodeRaw(channel, input_registers, holding_registers, raw, health, status_code);
  const double value = *raw * channel.scale + channel.offset;
  if (*health == ChannelHealth::kOk && !std::isfinite(value)) *health = ChannelHealth::kBadValue;
  return *health == ChannelHealth::kOk ? value : kNan;
}

}  // namespace

AttitudeChannelSample DecodeAttitudeChannel(const ChannelConfig& channel,
                                            const uint16_t* input_registers,
                                            const uint16_t* holding_registers) {
  AttitudeChannelSample a;
  a.value =
      DecodeValue(channel, input_registers, holding_registers, &a.raw, &a.health, &a.status_code);
  if (a.health == ChannelHealth::kOk && std::fabs(a.value) > kMaxInclinometerDeg)
    a.health = ChannelHealth::kBeyondLimit;
  return a;
}

DecodedChannel DecodeChannel(const ChannelConfig& channel, const Transducer& transducer,
                             const uint16_t* input_registers, const uint16_t* holding_registers) {
  DecodedChannel d;
  const double value =
      DecodeValue(channel, input_registers, holding_registers, &d.raw, &d.health, &d.status_code);
  if (d.health != ChannelHealth::kOk) {
    d.reading = kNan;
    return d;
  }
  if (channel.quantity == ChannelQuantity::kVolts && transducer.calibration) {
    // FORMATS.md: reading = (volts - offset_v) / slope_v_per_unit (as
    // io/estimate_run.h VoltsToReadings).
    d.reading =
        (value - transducer.calibration->offset_v) / transducer.calibration->slope_v_per_unit;
  } else {
    d.reading = value;
  }
  if (!std::isfinite(d.reading)) {
    d.health = ChannelHealth::kBadValue;
    d.reading = kNan;
  }
  return d;
}

ModbusAdClient::ModbusAdClient(const InputConfig& config, const Layout& layout)
    : config_(config),
      layout_(layout),
      blocks_(PlanReads(AllChannels(config), config.max_read_gap)),
      input_(65536, 0),
      holding_(65536, 0),
      where_("A/D module " + config.host + ":" + std::to_string(config.port)) {}

ModbusAdClient::~ModbusAdClient() { Close(); }

void ModbusAdClient::Abort() {
  std::lock_guard<std::mutex> lock(fd_mutex_);
  if (fd_ >= 0) ::shutdown(fd_, SHUT_RDWR);
}

void ModbusAdClient::Close() {
  {
    std::lock_guard<std::mutex> lock(fd_mutex_);
    fd_ = -1;
  }
  if (ctx_ != nullptr) {
    modbus_close(Ctx(ctx_));
    modbus_free(Ctx(ctx_));
    ctx_ = nullptr;
  }
}

Status ModbusAdClient::Connect() {
  Close();
  std::string ip;
  Status s = ResolveIpv4(config_.host, &ip);
  if (!s.ok()) return Status(s.code(), where_ + ": " + s.message());
  modbus_t* ctx = modbus_new_tcp(ip.c_str(), config_.port);
  if (ctx == nullptr) return IoError(where_ + ": " + modbus_strerror(errno));
  modbus_set_slave(ctx, config_.unit);
  const uint32_t sec = static_cast<uint32_t>(config_.timeout_ms / 1000);
  const uint32_t usec = static_cast<uint32_t>((config_.timeout_ms % 1000) * 1000);
  modbus_set_response_timeout(ctx, sec, usec);
  // No per-byte timeout: the response timeout bounds the whole answer.
  modbus_set_byte_timeout(ctx, 0, 0);
  if (modbus_connect(ctx) != 0) {
    const int e = errno;
    modbus_free(ctx);
    return IoError(where_ + ": cannot connect: " + modbus_strerror(e));
  }
  ctx_ = ctx;
  std::lock_guard<std::mutex> lock(fd_mutex_);
  fd_ = modbus_get_socket(ctx);
  return Status::Ok();
}

Status ModbusAdClient::Poll(const SessionClock& clock, InputSample* sample) {
  if (ctx_ == nullptr) return IoError(where_ + ": not connected");
  const int64_t start_ns = SessionClock::MonotonicNs();
  for (const ReadBlock& b : blocks_) {
    const bool input = b.table == RegisterTable::kInput;
    uint16_t* dest = (input ? input_.data() : holding_.data()) + b.start;
    const int rc = input ? modbus_read_input_registers(Ctx(ctx_), b.start, b.count, dest)
                         : modbus_read_registers(Ctx(ctx_), b.start, b.count, dest);
    if (rc != b.count) {
      const int e = errno;
      Close();
      return IoError(where_ + ": reading " + RegisterTableName(b.table) + " registers " +
                     std::to_string(b.start) + "-" + std::to_string(b.start + b.count - 1) + ": " +
                     (rc < 0 ? modbus_strerror(e) : "short answer"));
    }
  }
  const int64_t end_ns = SessionClock::MonotonicNs();
  const int n = layout_.num_transducers();
  sample->readings.resize(n);
  sample->raw.resize(n);
  sample->health.resize(n);
  sample->status_code.resize(n);
  for (const ChannelConfig& c : config_.channels) {
    const DecodedChannel d =
        DecodeChannel(c, layout_.transducers[c.transducer], input_.data(), holding_.data());
    sample->readings[c.transducer] = d.reading;
    sample->raw[c.transducer] = d.raw;
    sample->health[c.transducer] = d.health;
    sample->status_code[c.transducer] = d.status_code;
  }
  sample->has_attitude = layout_.inclinometer.has_value();
  for (int axis = 0; axis < kNumAttitudeAxes; ++axis) sample->attitude[axis] = {};
  for (const ChannelConfig& c : config_.attitude_channels) {
    sample->attitude[c.attitude] = DecodeAttitudeChannel(c, input_.data(), holding_.data());
  }
  sample->taken_ns = start_ns + (end_ns - start_ns) / 2;
  sample->received_ns = end_ns;
  sample->t = clock.SessionTime(sample->taken_ns);
  sample->t_received = clock.SessionTime(end_ns);
  return Status::Ok();
}

}  // namespace field
}  // namespace wirepose
