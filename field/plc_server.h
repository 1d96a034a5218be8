// PlcServer: the Modbus TCP server the machine's controller reads the pose
// from (holding registers, function 03; map in plc_registers.h).
//
// The estimator thread calls Publish with every pose; the server thread
// answers requests. They share one small block under a mutex: Publish copies a
// PlcPose in, each request copies it out and encodes the registers at that
// instant (status, age), so a read never mixes two poses and a pose older than
// stale_after_ms reads as status 4 (stale) even if the input thread is stuck.
// Neither side does I/O under the lock. The server keeps answering whatever
// the input or the broker does.
//
// Only function 03 is served (other functions: exception 01, illegal
// function; the registers are read-only); requests for another unit id get
// exception 0x0B (gateway target failed to respond), as a gateway would.
#ifndef WIREPOSE_FIELD_PLC_SERVER_H_
#define WIREPOSE_FIELD_PLC_SERVER_H_

#include <cstdint>
#include <memory>
#include <mutex>

#include "common/status.h"
#include "field/daemon_config.h"
#include "field/plc_registers.h"

namespace wirepose {
namespace field {

namespace internal {
class ModbusTcpServer;
}

struct PlcStats {
  int clients = 0;
  uint64_t requests = 0;
  uint64_t published = 0;
};

class PlcServer {
 public:
  // `register_count`: kPlcRegisterCount, or kPlcFullPoseRegisterCount for a
  // layout with an inclinometer (PlcRegisterCountFor); a read past it gets
  // exception 02 (illegal data address).
  PlcServer(const PlcConfig& config, int stale_after_ms, int register_count = kPlcRegisterCount);
  ~PlcServer();
  PlcServer(const PlcServer&) = delete;
  PlcServer& operator=(const PlcServer&) = delete;

  // Binds and starts serving ("plc: cannot listen on 127.0.0.1:1503: Address
  // already in use").
  Status Start();
  void Stop();

  // Any thread; never blocks on the network. Increments the heartbeat.
  void Publish(const PlcPose& pose);
  // The registers a read at monotonic time now_ns would return
  // (register_count of them).
  void Snapshot(int64_t now_ns, uint16_t* regs) const;
  PlcStats stats() const;

 private:
  PlcConfig config_;
  int stale_after_ms_;
  int register_count_;
  mutable std::mutex mutex_;
  PlcPose pose_;            // guarded by mutex_
  uint16_t heartbeat_ = 0;  // guarded by mutex_
  uint64_t published_ = 0;  // guarded by mutex_
  std::unique_ptr<internal::ModbusTcpServer> server_;
  void* mapping_ = nullptr;  // modbus_mapping_t, server thread only
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_PLC_SERVER_H_
