#include "field/plc_server.h"

#include <modbus/modbus.h>

#include "field/input_sample.h"
#include "field/internal/modbus_tcp_server.h"

namespace wirepose {
namespace field {

PlcServer::PlcServer(const PlcConfig& config, int stale_after_ms, int register_count)
    : config_(config), stale_after_ms_(stale_after_ms), register_count_(register_count) {}

PlcServer::~PlcServer() { Stop(); }

Status PlcServer::Start() {
  server_ = std::make_unique<internal::ModbusTcpServer>("plc", "wp-plc");
  Status s = server_->Listen(config_.host, config_.port, config_.max_clients);
  if (!s.ok()) {
    server_.reset();
    return s;
  }
  modbus_mapping_t* mapping = modbus_mapping_new(0, 0, register_count_, 0);
  if (mapping == nullptr) {
    server_.reset();
    return IoError("plc: cannot allocate the register mapping");
  }
  mapping_ = mapping;
  const int unit = config_.unit;
  server_->Start([this, mapping, unit](modbus_t* ctx, const uint8_t* req, int length) -> int {
    const int req_unit = req[6];
    const int function = req[7];
    if (req_unit != unit) {
      return modbus_reply_exception(ctx, req, MODBUS_EXCEPTION_GATEWAY_TARGET);
    }
    if (function != MODBUS_FC_READ_HOLDING_REGISTERS) {
      return modbus_reply_exception(ctx, req, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
    }
    if (length < 12) return modbus_reply_exception(ctx, req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
    const int count = (req[10] << 8) | req[11];
    if (count < 1 || count > MODBUS_MAX_READ_REGISTERS) {
      return modbus_reply_exception(ctx, req, MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);
    }
    // The registers as of now, then the reply outside the lock.
    Snapshot(SessionClock::MonotonicNs(), mapping->tab_registers);
    return modbus_reply(ctx, req, length, mapping);
  });
  return Status::Ok();
}

void PlcServer::Stop() {
  if (server_) {
    server_->Stop();
    server_.reset();
  }
  if (mapping_ != nullptr) {
    modbus_mapping_free(static_cast<modbus_mapping_t*>(mapping_));
    mapping_ = nullptr;
  }
}

void PlcServer::Publish(const PlcPose& pose) {
  std::lock_guard<std::mutex> lock(mutex_);
  pose_ = pose;
  ++heartbeat_;
  ++published_;
}

void PlcServer::Snapshot(int64_t now_ns, uint16_t* regs) const {
  PlcPose pose;
  uint16_t heartbeat;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    pose = pose_;
    heartbeat = heartbeat_;
  }
  EncodePlcRegisters(pose, heartbeat, now_ns, stale_after_ms_, regs, register_count_);
}

PlcStats PlcServer::stats() const {
  PlcStats s;
  if (server_) {
    s.clients = server_->num_clients();
    s.requests = server_->num_requests();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  s.published = published_;
  return s;
}

}  // namespace field
}  // namespace wirepose
