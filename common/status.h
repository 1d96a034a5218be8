// Status: the outcome of a library call that can fail on bad input.
//
// The wirepose libraries throw nothing across their boundary. Every call that
// reads user input (files, readings, layouts) returns a Status, or a result
// struct holding one: a code and one human-readable message that names the
// source (file, key, line) and what is wrong. Apps print the message on one
// line of stderr and exit non-zero.
#ifndef WIREPOSE_COMMON_STATUS_H_
#define WIREPOSE_COMMON_STATUS_H_

#include <string>
#include <utility>

namespace wirepose {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // the input is malformed or violates a stated rule
  kNotFound,         // a file or a named item does not exist
  kIoError,          // reading or writing failed
  kDegenerate,       // geometry that cannot give an answer (e.g. collinear)
  kNotIdentifiable,  // the data cannot determine what was asked
  kNotConverged,     // an iterative method stopped without an answer
  kInternal,         // a bug: an invariant failed
};

const char* StatusCodeName(StatusCode code);

class Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid_argument: layout.json: transducers[2].sigma: must be > 0".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) {
  return Status(StatusCode::kInvalidArgument, std::move(m));
}
inline Status NotFound(std::string m) { return Status(StatusCode::kNotFound, std::move(m)); }
inline Status IoError(std::string m) { return Status(StatusCode::kIoError, std::move(m)); }

}  // namespace wirepose

#endif  // WIREPOSE_COMMON_STATUS_H_
