// File helpers shared by the apps and libraries: whole-file reads and
// all-or-nothing writes.
//
// Apps never leave a half-written output file (FORMATS.md): AtomicOutputFile
// writes to a temporary file beside the target and renames it over the target
// only on Commit(); if it is destroyed uncommitted, the temporary is removed and
// the target is untouched. The path "-" means standard output (written
// directly, flushed per Flush()).
#ifndef WIREPOSE_COMMON_FILE_UTIL_H_
#define WIREPOSE_COMMON_FILE_UTIL_H_

#include <cstdio>
#include <string>

#include "common/status.h"

namespace wirepose {

Status ReadFileToString(const std::string& path, std::string* contents);
// Ok when `path` can become an output file: "-", or a path that is not a
// directory and whose parent directory exists. Apps call it for every output
// before writing any, so a bad second output never leaves the first written.
Status CheckOutputPath(const std::string& path);
Status WriteFileAtomically(const std::string& path, const std::string& contents);

class AtomicOutputFile {
 public:
  AtomicOutputFile() = default;
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  // Opens a temporary file beside `path` (or standard output for "-"); fails
  // when CheckOutputPath does. The file gets the mode a plain create would
  // (0666 less the umask), not mkstemp's 0600.
  Status Open(const std::string& path);
  Status Write(const std::string& text);
  Status Flush();
  // Closes and renames over the target. Without it nothing reaches `path`.
  Status Commit();
  // Removes the temporary file (also done by the destructor).
  void Abandon();

 private:
  std::string path_;
  std::string temp_path_;
  std::FILE* file_ = nullptr;
  bool is_stdout_ = false;
};

}  // namespace wirepose

#endif  // WIREPOSE_COMMON_FILE_UTIL_H_
