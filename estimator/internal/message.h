// The report's message buffer: printf-style formatting into a string whose
// capacity was reserved once (no allocation per sample for messages under
// 512 characters).
#ifndef WIREPOSE_ESTIMATOR_INTERNAL_MESSAGE_H_
#define WIREPOSE_ESTIMATOR_INTERNAL_MESSAGE_H_

#include <string>

namespace wirepose {
namespace internal {

// Replaces *out with the formatted text (cut at 511 characters).
void FormatMessage(std::string* out, const char* fmt, ...) __attribute__((format(printf, 2, 3)));

}  // namespace internal
}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_INTERNAL_MESSAGE_H_
