// Shortest round-trip number text for the per-sample paths (raw log rows,
// MQTT messages): std::to_chars, which gives the fewest digits that read back
// to the same double, as common/text_format.h ShortestRoundTrip does, at a
// fraction of its cost (ShortestRoundTrip tries up to 17 printf precisions;
// the daemon formats some 60 numbers per sample). io/poses_csv.cc formats its
// rows with std::to_chars for the same reason.
#ifndef WIREPOSE_FIELD_INTERNAL_NUMBER_TEXT_H_
#define WIREPOSE_FIELD_INTERNAL_NUMBER_TEXT_H_

#include <charconv>
#include <cmath>
#include <string>
#include <system_error>

namespace wirepose {
namespace field {
namespace internal {

// Appends the shortest text that parses back to `v`; `non_finite` for NaN and
// infinities ("" in CSV fields, "null" in JSON).
inline void AppendShortest(double v, std::string* out, const char* non_finite) {
  if (!std::isfinite(v)) {
    out->append(non_finite);
    return;
  }
  char buf[32];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof(buf), v);
  if (r.ec == std::errc()) out->append(buf, static_cast<size_t>(r.ptr - buf));
}

}  // namespace internal
}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_INTERNAL_NUMBER_TEXT_H_
