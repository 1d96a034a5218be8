#include "field/run_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <nlohmann/json.hpp>

#include "common/file_util.h"
#include "field/internal/number_text.h"

namespace wirepose {
namespace field {
namespace {

// The shortest text that reads back to the same double; NaN as an empty
// field (a missing reading, FORMATS.md). Infinities cannot come from the
// decoders (they make the reading missing).
void AppendExact(double v, std::string* out) { internal::AppendShortest(v, out, ""); }

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

Status MakeDirectory(const std::string& dir) {
  struct stat st;
  if (::stat(dir.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) return IoError("log_dir " + dir + ": not a directory");
    return Status::Ok();
  }
  // One level at a time (mkdir -p).
  const size_t slash = dir.find_last_of('/');
  if (slash != std::string::npos && slash > 0) {
    Status s = MakeDirectory(dir.substr(0, slash));
    if (!s.ok()) return s;
  }
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    return IoError("log_dir " + dir + ": cannot create: " + std::strerror(errno));
  }
  return Status::Ok();
}

std::string Stamp(double unix_s) {
  const time_t t = static_cast<time_t>(std::floor(unix_s));
  tm utc;
  gmtime_r(&t, &utc);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &utc);
  return buf;
}

}  // namespace

Status AppendLog::Open(const std::string& path, const std::string& header) {
  Close();
  path_ = path;
  header_ = header;
  fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) return IoError(path + ": cannot open for appending: " + std::strerror(errno));
  struct stat st;
  if (::fstat(fd_, &st) != 0) return IoError(path + ": " + std::strerror(errno));
  partial_ = false;
  if (st.st_size == 0) return WriteAll(header.data(), header.size());
  return Status::Ok();
}

Status AppendLog::WriteAll(const char* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      partial_ = true;
      return IoError(path_ + ": write failed: " + std::strerror(errno));
    }
    data += n;
    size -= static_cast<size_t>(n);
  }
  return Status::Ok();
}

Status AppendLog::Append(const std::string& line) {
  if (fd_ < 0) return IoError(path_ + ": not open");
  if (partial_) {
    // End whatever a failed write left, so only that line is damaged.
    Status s = WriteAll("\n", 1);
    if (!s.ok()) return s;
    partial_ = false;
  }
  return WriteAll(line.data(), line.size());
}

void AppendLog::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::string RawLogHeader(const Layout& layout) {
  const bool attitude = layout.inclinometer.has_value();
  std::string h = "t";
  for (const Transducer& t : layout.transducers) h += "," + t.id;
  if (attitude) h += ",roll_deg,pitch_deg";
  h += ",t_received";
  for (const Transducer& t : layout.transducers) h += ",raw_" + t.id;
  if (attitude) h += ",raw_roll_deg,raw_pitch_deg";
  for (const Transducer& t : layout.transducers) h += ",ad_" + t.id;
  if (attitude) h += ",ad_roll_deg,ad_pitch_deg";
  return h + "\n";
}

void AppendRawLogRow(const InputSample& sample, std::string* out) {
  // An inclinometer value as the estimator got it: an infinity (a file's
  // "inf") is written as such, so the replay gives the estimator's message for
  // it again (a cable reading cannot be infinite here).
  auto angle = [out](double v) {
    if (std::isinf(v)) {
      out->append(v > 0 ? "inf" : "-inf");
    } else {
      AppendExact(v, out);
    }
  };
  AppendExact(sample.t, out);
  for (int i = 0; i < sample.readings.size(); ++i) {
    out->push_back(',');
    AppendExact(sample.readings[i], out);
  }
  if (sample.has_attitude) {
    for (const AttitudeChannelSample& a : sample.attitude) {
      out->push_back(',');
      angle(a.value);
    }
  }
  out->push_back(',');
  AppendExact(sample.t_received, out);
  for (int i = 0; i < sample.raw.size(); ++i) {
    out->push_back(',');
    AppendExact(sample.raw[i], out);
  }
  if (sample.has_attitude) {
    for (const AttitudeChannelSample& a : sample.attitude) {
      out->push_back(',');
      angle(a.raw);
    }
  }
  for (size_t i = 0; i < sample.health.size(); ++i) {
    out->push_back(',');
    out->append(ChannelHealthName(sample.health[i]));
  }
  if (sample.has_attitude) {
    for (const AttitudeChannelSample& a : sample.attitude) {
      out->push_back(',');
      out->append(ChannelHealthName(a.health));
    }
  }
  out->push_back('\n');
}

Status RunLogs::Open(const DaemonConfig& config, double session_start_unix_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string& dir = config.log_dir;
  Status s = MakeDirectory(dir);
  if (!s.ok()) return s;
  std::string stamp = Stamp(session_start_unix_s);
  for (int k = 2;
       Exists(dir + "/session-" + stamp + ".json") || Exists(dir + "/raw-" + stamp + ".csv"); ++k) {
    stamp = Stamp(session_start_unix_s) + "-" + std::to_string(k);
  }
  const std::string layout_name = "layout-" + stamp + ".json";
  const std::string raw_name = "raw-" + stamp + ".csv";
  const std::string poses_name = "poses-" + stamp + ".csv";
  if (!(s = WriteFileAtomically(dir + "/" + layout_name, config.layout_text)).ok()) return s;
  nlohmann::json session;
  session["session"] = stamp;
  session["started_unix_s"] = session_start_unix_s;
  session["config"] = config.source;
  session["layout_source"] = config.layout_path;
  session["layout"] = layout_name;
  session["raw_log"] = raw_name;
  session["poses_log"] = poses_name;
  session["estimator_flags"] = config.estimator_flags;
  nlohmann::json options = nlohmann::json::object();
  for (const auto& o : config.estimator_options) options[o.first] = o.second;
  session["estimator_options"] = options;
  std::string replay = "wirepose_estimate --layout=" + layout_name + " --readings=" + raw_name +
                       " --poses=replayed-" + stamp + ".csv";
  for (const std::string& f : config.estimator_flags) replay += " " + f;
  session["replay"] = replay;
  std::string note = "run in this directory; the poses equal " + poses_name +
                     " bit for bit (a rotated log: concatenate its segments in order, headers "
                     "after the first dropped)";
  if (!config.estimator_not_in_flags.empty()) {
    note = "NOT bit for bit: wirepose_estimate has no flag for the estimator options";
    for (const std::string& o : config.estimator_not_in_flags) note += " " + o;
    note += " set in this session (see estimator_options)";
  }
  session["replay_note"] = note;
  session_path_ = dir + "/session-" + stamp + ".json";
  if (!(s = WriteFileAtomically(session_path_, session.dump(2) + "\n")).ok()) return s;
  if (!(s = raw_.Open(dir + "/" + raw_name, RawLogHeader(layout_))).ok()) return s;
  if (!(s = poses_.Open(dir + "/" + poses_name, poses_writer_.Header())).ok()) return s;
  row_.reserve(1024);
  return Status::Ok();
}

void RunLogs::Record(const Status& s) {
  if (s.ok()) return;
  ++stats_.write_errors;
  stats_.last_error = s.message();
}

void RunLogs::AppendRaw(const InputSample& sample) {
  std::lock_guard<std::mutex> lock(mutex_);
  row_.clear();
  AppendRawLogRow(sample, &row_);
  const Status s = raw_.Append(row_);
  Record(s);
  if (s.ok()) ++stats_.raw_rows;
}

void RunLogs::AppendPose(const PoseReport& report) {
  std::lock_guard<std::mutex> lock(mutex_);
  row_.clear();
  poses_writer_.AppendRow(report, &row_);
  const Status s = poses_.Append(row_);
  Record(s);
  if (s.ok()) ++stats_.pose_rows;
}

Status RunLogs::Reopen() {
  std::lock_guard<std::mutex> lock(mutex_);
  Status s = raw_.Reopen();
  const Status p = poses_.Reopen();
  if (s.ok()) s = p;
  Record(s);
  return s;
}

void RunLogs::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  raw_.Close();
  poses_.Close();
}

RunLogStats RunLogs::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace field
}  // namespace wirepose
