// ModbusTcpServer: the socket side of a Modbus TCP server, shared by the PLC
// output and the A/D stand-in.
//
// One thread owns the listening socket and every client connection. Sockets
// are non-blocking; requests are framed here from the MBAP header (length
// field), so a client that sends half a request, floods requests or stops
// reading its responses can never stall the thread: it is disconnected. Each
// complete request goes to the handler on the server thread, which answers
// with libmodbus (modbus_reply / modbus_reply_exception on `ctx`, already
// pointed at the client's socket) or not at all (a silent module), and
// returns what libmodbus returned (0 when it did not answer): a negative value
// (the response could not be sent) drops that client.
#ifndef WIREPOSE_FIELD_INTERNAL_MODBUS_TCP_SERVER_H_
#define WIREPOSE_FIELD_INTERNAL_MODBUS_TCP_SERVER_H_

#include <modbus/modbus.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"

namespace wirepose {
namespace field {
namespace internal {

class ModbusTcpServer {
 public:
  // `request` is the whole ADU (MBAP header + PDU); request[6] is the unit id,
  // request[7] the function code.
  using Handler = std::function<int(modbus_t* ctx, const uint8_t* request, int length)>;

  // `name` prefixes messages ("plc", "A/D stand-in").
  // `thread_name` (at most 15 characters) names the server thread (top -H).
  ModbusTcpServer(std::string name, std::string thread_name)
      : name_(std::move(name)), thread_name_(std::move(thread_name)) {}
  ~ModbusTcpServer();
  ModbusTcpServer(const ModbusTcpServer&) = delete;
  ModbusTcpServer& operator=(const ModbusTcpServer&) = delete;

  // Binds and listens (IPv4 address, port); "NAME: cannot listen on H:P: why".
  Status Listen(const std::string& host, int port, int max_clients);
  // Starts the server thread.
  void Start(Handler handler);
  // Stops the thread and closes every socket.
  void Stop();

  // Closes every client connection now (from any thread); while `refuse` is
  // set, new connections are closed as soon as they are accepted.
  void DropClients();
  void set_refuse(bool refuse) { refuse_ = refuse; }

  int num_clients() const { return num_clients_; }
  uint64_t num_requests() const { return num_requests_; }

 private:
  struct Client {
    int fd = -1;
    std::vector<uint8_t> buffer;
  };
  void Loop();
  void CloseClient(size_t i);

  std::string name_;
  std::string thread_name_;
  int listen_fd_ = -1;
  int wake_pipe_[2] = {-1, -1};
  int max_clients_ = 8;
  modbus_t* ctx_ = nullptr;
  Handler handler_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> drop_{false};
  std::atomic<bool> refuse_{false};
  std::atomic<int> num_clients_{0};
  std::atomic<uint64_t> num_requests_{0};
  std::vector<Client> clients_;  // server thread only
};

}  // namespace internal
}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_INTERNAL_MODBUS_TCP_SERVER_H_
