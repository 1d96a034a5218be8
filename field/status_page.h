// StatusPage: the daemon's read-only web page (cpp-httplib), on 127.0.0.1
// unless status_page.host says otherwise.
//
//   GET /             the page: a live plan view (SVG) of the anchors, the
//                     machine outline at its pose, the attachments and the
//                     cables coloured by state (used: green; left out by the
//                     estimator: red; no reading, e.g. an A/D burnout: grey,
//                     dashed), the error ellipse (95 pct) and the protection
//                     level circle (true scale, and magnified in an inset),
//                     the pose with its sigmas, the input health per channel
//                     and the last alarms with their reasons. It polls
//                     /status.json four times a second; a stale input turns the
//                     page's banner to STALE and greys the last pose.
//   GET /status.json  StatusBoard::Json (status_board.h).
// Anything else: 404; only GET is served. Two worker threads, one request per
// connection, 0.5 s socket timeouts; Stop() returns within about 0.3 s even
// while a client holds a connection open without asking anything (that worker
// is left to time out on its own): a slow browser cannot hold the daemon.
#ifndef WIREPOSE_FIELD_STATUS_PAGE_H_
#define WIREPOSE_FIELD_STATUS_PAGE_H_

#include <memory>
#include <string>
#include <thread>

#include "common/status.h"
#include "field/daemon_config.h"
#include "field/status_board.h"

namespace wirepose {
namespace field {

// The page's HTML (with its script); it reads /status.json.
const std::string& StatusPageHtml();

class StatusPage {
 public:
  StatusPage(const StatusPageConfig& config, const StatusBoard* board);
  ~StatusPage();
  StatusPage(const StatusPage&) = delete;
  StatusPage& operator=(const StatusPage&) = delete;

  // Binds ("status_page: cannot listen on H:P: why") and serves.
  Status Start();
  // Stops taking requests, without waiting (Stop waits for the workers).
  void RequestStop();
  void Stop();

 private:
  StatusPageConfig config_;
  const StatusBoard* board_;
  struct Impl;
  struct Gate;
  std::unique_ptr<Impl> impl_;
  std::shared_ptr<Gate> gate_;
  std::thread thread_;
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_STATUS_PAGE_H_
