// RunLogs: the daemon's record of a session in log_dir, enough to replay it.
//
// One session (one daemon start) writes, with STAMP its UTC start time
// (YYYYmmddTHHMMSSZ, plus -2, -3... if taken):
//   raw-STAMP.csv     every sample as received: a readings CSV (FORMATS.md:
//                     t, one column per transducer in layout units, empty =
//                     missing) plus t_received, raw_<id> (the register value
//                     or file value before scaling) and ad_<id> (the A/D
//                     module's verdict: ok, burnout, over_range, ...); for
//                     a layout with an inclinometer also roll_deg, pitch_deg
//                     after the transducers' columns (FORMATS.md readings
//                     columns: what the estimator got, empty = missing), and
//                     raw_roll_deg, raw_pitch_deg, ad_roll_deg, ad_pitch_deg;
//                     numbers with the shortest text that reads back to the
//                     same double, so the estimator sees the same input again;
//   poses-STAMP.csv   every pose (io/poses_csv.h), one row per raw row;
//   layout-STAMP.json the layout file as the daemon read it;
//   session-STAMP.json what ran: files, estimator options as
//                     wirepose_estimate flags, and the replay command line
//                     ("replay"), which reproduces poses-STAMP.csv bit for bit.
//
// Rows are appended by whole lines, one write(2) per row, no user-space
// buffer: a killed process leaves at most its last line partial, and nothing
// written is lost at SIGTERM. (write(2) reaches the page cache, not the disk:
// a power cut can lose what the kernel had not written back yet.) Reopen()
// (SIGHUP, logrotate) closes both CSVs and opens them again by name: a file
// moved away is started afresh with its header, one still in place is
// appended to. A rotated session replays from its segments in order with the
// later segments' headers dropped. A write error is counted and reported; the
// daemon goes on (the PLC output does not depend on the disk).
#ifndef WIREPOSE_FIELD_RUN_LOG_H_
#define WIREPOSE_FIELD_RUN_LOG_H_

#include <cstdint>
#include <mutex>
#include <string>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"
#include "field/daemon_config.h"
#include "field/input_sample.h"
#include "io/poses_csv.h"

namespace wirepose {
namespace field {

// One append-only CSV file written by whole lines.
class AppendLog {
 public:
  AppendLog() = default;
  ~AppendLog() { Close(); }
  AppendLog(const AppendLog&) = delete;
  AppendLog& operator=(const AppendLog&) = delete;

  // Opens (creating) `path` for appending; writes `header` if the file is empty.
  Status Open(const std::string& path, const std::string& header);
  Status Reopen() { return Open(path_, header_); }
  // One whole line (ending in '\n').
  Status Append(const std::string& line);
  void Close();
  const std::string& path() const { return path_; }

 private:
  Status WriteAll(const char* data, size_t size);
  std::string path_;
  std::string header_;
  int fd_ = -1;
  bool partial_ = false;  // a failed write may have left a partial line
};

// The raw log's header and one row (tests read them back).
std::string RawLogHeader(const Layout& layout);
void AppendRawLogRow(const InputSample& sample, std::string* out);

struct RunLogStats {
  uint64_t raw_rows = 0;
  uint64_t pose_rows = 0;
  uint64_t write_errors = 0;
  std::string last_error;
};

class RunLogs {
 public:
  // `full_pose_columns`: the poses log has the full-pose columns without an
  // inclinometer too (the estimator's full_pose_from_cables), as
  // wirepose_estimate writes them.
  explicit RunLogs(const Layout& layout, bool full_pose_columns = false)
      : layout_(layout), poses_writer_(layout, full_pose_columns) {}

  // Creates log_dir if needed and starts the session's files.
  Status Open(const DaemonConfig& config, double session_start_unix_s);
  // Input thread.
  void AppendRaw(const InputSample& sample);
  void AppendPose(const PoseReport& report);
  // Any thread (SIGHUP).
  Status Reopen();
  void Close();

  RunLogStats stats() const;
  const std::string& raw_path() const { return raw_.path(); }
  const std::string& poses_path() const { return poses_.path(); }
  const std::string& session_path() const { return session_path_; }

 private:
  void Record(const Status& s);
  Layout layout_;
  PosesCsvWriter poses_writer_;
  mutable std::mutex mutex_;  // the files and stats
  AppendLog raw_;
  AppendLog poses_;
  std::string session_path_;
  std::string row_;  // reused per row
  RunLogStats stats_;
};

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_RUN_LOG_H_
