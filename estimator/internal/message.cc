#include "estimator/internal/message.h"

#include <cstdarg>
#include <cstdio>

namespace wirepose {
namespace internal {

void FormatMessage(std::string* out, const char* fmt, ...) {
  char buf[512];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  out->assign(buf);
}

}  // namespace internal
}  // namespace wirepose
