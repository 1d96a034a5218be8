#include "field/status_page.h"

#include <httplib.h>
#include <pthread.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>

#include "field/internal/status_page_html.h"

namespace wirepose {
namespace field {

const std::string& StatusPageHtml() {
  static const std::string* html = new std::string(internal::StatusPageHtmlText());
  return *html;
}

// What the handlers see; it outlives the page when a stop has to leave a
// worker behind (below), and then says "gone".
struct StatusPage::Gate {
  std::mutex mutex;
  const StatusBoard* board = nullptr;  // nullptr once stopped
};

struct StatusPage::Impl {
  httplib::Server server;
  std::atomic<bool> done{false};  // the listen thread has returned
};

StatusPage::StatusPage(const StatusPageConfig& config, const StatusBoard* board)
    : config_(config), board_(board) {}

StatusPage::~StatusPage() { Stop(); }

Status StatusPage::Start() {
  impl_ = std::make_unique<Impl>();
  httplib::Server& server = impl_->server;
  server.new_task_queue = [] { return new httplib::ThreadPool(2); };
  // One request per connection, and a short wait for it: httplib 0.11 holds
  // a worker on an idle connection for the keep-alive timeout (polling it
  // every 10 ms), also during a stop. The page asks four times a second; a new
  // connection each time costs nothing.
  server.set_keep_alive_max_count(1);
  server.set_keep_alive_timeout(1);
  server.set_read_timeout(0, 500000);
  server.set_write_timeout(0, 500000);
  server.set_payload_max_length(4096);
  gate_ = std::make_shared<Gate>();
  gate_->board = board_;
  std::shared_ptr<Gate> gate = gate_;
  server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(StatusPageHtml(), "text/html; charset=utf-8");
  });
  server.Get("/status.json", [gate](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    std::lock_guard<std::mutex> lock(gate->mutex);
    if (gate->board == nullptr) {
      res.status = 503;
      res.set_content("wireposed is stopping\n", "text/plain");
      return;
    }
    res.set_content(gate->board->Json(SessionClock::MonotonicNs()).dump(), "application/json");
  });
  server.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        res.status = 500;
        res.set_content("internal error\n", "text/plain");
      });
  errno = 0;
  if (!server.bind_to_port(config_.host, config_.port)) {
    const int e = errno;
    impl_.reset();
    return IoError("status_page: cannot listen on " + config_.host + ":" +
                   std::to_string(config_.port) + ": " +
                   (e != 0 ? std::strerror(e) : "bind failed"));
  }
  Impl* impl = impl_.get();
  thread_ = std::thread([impl] {
    pthread_setname_np(pthread_self(), "wp-http");
    impl->server.listen_after_bind();
    impl->done = true;
  });
  // A stop() before the thread is in its accept loop would be lost: wait for
  // it (bounded) so Stop() always ends the thread.
  for (int i = 0; i < 2000 && !impl_->server.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (!impl_->server.is_running()) {
    impl_->server.stop();
    thread_.detach();
    impl_.release();  // the detached thread may still use it
    return IoError("status_page: the HTTP server did not start");
  }
  return Status::Ok();
}

void StatusPage::RequestStop() {
  if (impl_) impl_->server.stop();
}

void StatusPage::Stop() {
  if (!impl_) return;
  impl_->server.stop();
  // The listen thread returns when its workers have: a client that connected
  // and sends nothing holds one for up to the keep-alive second. A stop does
  // not wait that long: after 300 ms the thread is left to finish on its own,
  // with the server it uses (deliberately not freed) and the handlers told
  // the board is gone.
  for (int i = 0; i < 300 && !impl_->done; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (impl_->done) {
    if (thread_.joinable()) thread_.join();
    impl_.reset();
  } else {
    {
      std::lock_guard<std::mutex> lock(gate_->mutex);
      gate_->board = nullptr;
    }
    if (thread_.joinable()) thread_.detach();
    impl_.release();
  }
  gate_.reset();
}

}  // namespace field
}  // namespace wirepose
