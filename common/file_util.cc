#include "common/file_util.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace wirepose {

Status ReadFileToString(const std::string& path, std::string* contents) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return IoError(path + ": read failed");
  *contents = ss.str();
  return Status::Ok();
}

Status CheckOutputPath(const std::string& path) {
  if (path == "-") return Status::Ok();
  if (path.empty()) return InvalidArgument("output path is empty");
  struct stat st;
  if (stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    return IoError(path + ": is a directory, not an output file");
  }
  const size_t slash = path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    return IoError(path + ": directory " + dir + " does not exist");
  }
  if (access(dir.c_str(), W_OK) != 0) {
    return IoError(path + ": directory " + dir + " is not writable");
  }
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path, const std::string& contents) {
  AtomicOutputFile out;
  Status s = out.Open(path);
  if (!s.ok()) return s;
  s = out.Write(contents);
  if (!s.ok()) return s;
  return out.Commit();
}

AtomicOutputFile::~AtomicOutputFile() { Abandon(); }

Status AtomicOutputFile::Open(const std::string& path) {
  Abandon();
  path_ = path;
  if (path == "-") {
    is_stdout_ = true;
    file_ = stdout;
    return Status::Ok();
  }
  is_stdout_ = false;
  Status check = CheckOutputPath(path);
  if (!check.ok()) return check;
  std::string tmpl = path + ".tmp.XXXXXX";
  int fd = mkstemp(tmpl.data());
  if (fd < 0) {
    return IoError(path + ": cannot create a temporary file beside it: " + std::strerror(errno));
  }
  temp_path_ = tmpl;
  const mode_t mask = umask(0);
  umask(mask);
  fchmod(fd, 0666 & ~mask);
  file_ = fdopen(fd, "w");
  if (file_ == nullptr) {
    close(fd);
    std::remove(temp_path_.c_str());
    temp_path_.clear();
    return IoError(path + ": fdopen failed");
  }
  return Status::Ok();
}

Status AtomicOutputFile::Write(const std::string& text) {
  if (file_ == nullptr) return IoError(path_ + ": not open");
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    return IoError(path_ + ": write failed: " + std::strerror(errno));
  }
  return Status::Ok();
}

Status AtomicOutputFile::Flush() {
  if (file_ == nullptr) return IoError(path_ + ": not open");
  if (std::fflush(file_) != 0) return IoError(path_ + ": flush failed");
  return Status::Ok();
}

Status AtomicOutputFile::Commit() {
  if (file_ == nullptr) return IoError(path_ + ": not open");
  if (is_stdout_) {
    std::fflush(file_);
    file_ = nullptr;
    return Status::Ok();
  }
  bool ok = std::fflush(file_) == 0;
  ok = (std::fclose(file_) == 0) && ok;
  file_ = nullptr;
  if (!ok || std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    std::remove(temp_path_.c_str());
    temp_path_.clear();
    return IoError(path_ + ": cannot write: " + std::strerror(errno));
  }
  temp_path_.clear();
  return Status::Ok();
}

void AtomicOutputFile::Abandon() {
  if (file_ != nullptr && !is_stdout_) std::fclose(file_);
  file_ = nullptr;
  if (!temp_path_.empty()) std::remove(temp_path_.c_str());
  temp_path_.clear();
}

}  // namespace wirepose
