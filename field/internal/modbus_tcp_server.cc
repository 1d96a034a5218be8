#include "field/internal/modbus_tcp_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pthread.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace wirepose {
namespace field {
namespace internal {
namespace {

constexpr int kMbapLength = 7;   // transaction, protocol, length, unit
constexpr size_t kMaxAdu = 260;  // MODBUS_TCP_MAX_ADU_LENGTH

void CloseFd(int* fd) {
  if (*fd >= 0) ::close(*fd);
  *fd = -1;
}

}  // namespace

ModbusTcpServer::~ModbusTcpServer() { Stop(); }

Status ModbusTcpServer::Listen(const std::string& host, int port, int max_clients) {
  const std::string where = name_ + ": cannot listen on " + host + ":" + std::to_string(port);
  max_clients_ = max_clients;
  sockaddr_in addr;
  std::memset(&addr, 0, sizeof(addr));
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) {
    return InvalidArgument(where + ": not an IPv4 address");
  }
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) return IoError(where + ": " + std::strerror(errno));
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::listen(listen_fd_, 16) != 0) {
    const int e = errno;
    CloseFd(&listen_fd_);
    return IoError(where + ": " + std::strerror(e));
  }
  if (::pipe2(wake_pipe_, O_NONBLOCK | O_CLOEXEC) != 0) {
    const int e = errno;
    CloseFd(&listen_fd_);
    return IoError(name_ + ": pipe: " + std::strerror(e));
  }
  // The context only frames and sends responses; it never connects.
  ctx_ = modbus_new_tcp("127.0.0.1", port);
  if (ctx_ == nullptr) {
    CloseFd(&listen_fd_);
    return IoError(name_ + ": modbus_new_tcp: " + modbus_strerror(errno));
  }
  // libmodbus sleeps the response timeout before some exception responses
  // (meant for serial lines): keep it at a microsecond on this thread.
  modbus_set_response_timeout(ctx_, 0, 1);
  return Status::Ok();
}

void ModbusTcpServer::Start(Handler handler) {
  handler_ = std::move(handler);
  stop_ = false;
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), thread_name_.c_str());
    Loop();
  });
}

void ModbusTcpServer::Stop() {
  if (thread_.joinable()) {
    stop_ = true;
    const char c = 's';
    if (::write(wake_pipe_[1], &c, 1) < 0) {
      // The pipe is full: the thread is awake anyway.
    }
    thread_.join();
  }
  for (size_t i = clients_.size(); i-- > 0;) CloseClient(i);
  CloseFd(&listen_fd_);
  CloseFd(&wake_pipe_[0]);
  CloseFd(&wake_pipe_[1]);
  if (ctx_ != nullptr) {
    modbus_set_socket(ctx_, -1);
    modbus_free(ctx_);
    ctx_ = nullptr;
  }
}

void ModbusTcpServer::DropClients() {
  drop_ = true;
  const char c = 'd';
  if (wake_pipe_[1] >= 0 && ::write(wake_pipe_[1], &c, 1) < 0) {
    // Full pipe: the thread wakes anyway.
  }
}

void ModbusTcpServer::CloseClient(size_t i) {
  ::close(clients_[i].fd);
  clients_.erase(clients_.begin() + static_cast<long>(i));
  num_clients_ = static_cast<int>(clients_.size());
}

void ModbusTcpServer::Loop() {
  std::vector<pollfd> fds;
  uint8_t chunk[512];
  while (!stop_) {
    fds.clear();
    fds.push_back({wake_pipe_[0], POLLIN, 0});
    fds.push_back({listen_fd_, POLLIN, 0});
    for (const Client& c : clients_) fds.push_back({c.fd, POLLIN, 0});
    const int n = ::poll(fds.data(), fds.size(), 100);
    if (stop_) break;
    if (drop_.exchange(false)) {
      for (size_t i = clients_.size(); i-- > 0;) CloseClient(i);
      continue;
    }
    if (n <= 0) continue;
    if (fds[0].revents & POLLIN) {
      while (::read(wake_pipe_[0], chunk, sizeof(chunk)) > 0) {
      }
    }
    // Clients first (indices match fds[2 + i]); closing goes back to front.
    for (size_t i = clients_.size(); i-- > 0;) {
      const short ev = fds[2 + i].revents;
      if (ev == 0) continue;
      Client& c = clients_[i];
      bool drop = (ev & (POLLERR | POLLNVAL)) != 0;
      if (!drop && (ev & (POLLIN | POLLHUP))) {
        const ssize_t got = ::recv(c.fd, chunk, sizeof(chunk), 0);
        if (got == 0 || (got < 0 && errno != EAGAIN && errno != EINTR)) {
          drop = true;
        } else if (got > 0) {
          c.buffer.insert(c.buffer.end(), chunk, chunk + got);
        }
      }
      // Whole requests out of the buffer.
      while (!drop && c.buffer.size() >= kMbapLength) {
        const uint8_t* b = c.buffer.data();
        const int protocol = (b[2] << 8) | b[3];
        const int length = (b[4] << 8) | b[5];  // unit id + PDU
        if (protocol != 0 || length < 2 || 6 + static_cast<size_t>(length) > kMaxAdu) {
          drop = true;  // not Modbus TCP: no way to find the next frame
          break;
        }
        const size_t total = 6 + static_cast<size_t>(length);
        if (c.buffer.size() < total) break;
        modbus_set_socket(ctx_, c.fd);
        ++num_requests_;
        if (handler_(ctx_, b, static_cast<int>(total)) < 0) drop = true;
        c.buffer.erase(c.buffer.begin(), c.buffer.begin() + static_cast<long>(total));
      }
      if (drop) CloseClient(i);
    }
    if (fds[1].revents & POLLIN) {
      for (;;) {
        const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) break;
        if (refuse_ || static_cast<int>(clients_.size()) >= max_clients_) {
          ::close(fd);
          continue;
        }
        const int one = 1;
        ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
        clients_.push_back(Client{fd, {}});
        clients_.back().buffer.reserve(kMaxAdu * 2);
        num_clients_ = static_cast<int>(clients_.size());
      }
    }
  }
  modbus_set_socket(ctx_, -1);
}

}  // namespace internal
}  // namespace field
}  // namespace wirepose
