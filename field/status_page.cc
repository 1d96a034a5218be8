#include "field/status_page.h"

#include <httplib.h>
#include <pthread.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "field/internal/status_page_html.h"

namespace wirepose {
namespace field {

const std::string& StatusPageHtml() {
  static const std::string* html = new std::string(internal::StatusPageHtmlText());
  return *html;
}

struct StatusPage::Impl {
  httplib::Server server;
};

StatusPage::StatusPage(const StatusPageConfig& config, const StatusBoard* board)
    : config_(config), board_(board) {}

StatusPage::~StatusPage() { Stop(); }

Status StatusPage::Start() {
  impl_ = std::make_unique<Impl>();
  httplib::Server& server = impl_->server;
  server.new_task_queue = [] { return new httplib::ThreadPool(2); };
  server.set_keep_alive_timeout(1);
  server.set_keep_alive_max_count(100);
  server.set_read_timeout(1, 0);
  server.set_write_timeout(1, 0);
  server.set_payload_max_length(4096);
  const StatusBoard* board = board_;
  server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(StatusPageHtml(), "text/html; charset=utf-8");
  });
  server.Get("/status.json", [board](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(board->Json(SessionClock::MonotonicNs()).dump(), "application/json");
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
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "wp-http");
    impl_->server.listen_after_bind();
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

void StatusPage::Stop() {
  if (!impl_) return;
  impl_->server.stop();
  if (thread_.joinable()) thread_.join();
  impl_.reset();
}

}  // namespace field
}  // namespace wirepose
