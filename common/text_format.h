// Text formatting of numbers: the one formatter every report, SVG and file
// writer uses.
//
//   Fmt("%.3f", 0.1234)         -> "0.123"   (one printf conversion of a double)
//   FixedOrNa(0.1234, 2)        -> "0.12"    ("n/a" for NaN, "inf"/"-inf")
//   ShortestRoundTrip(0.0208)   -> "0.0208"  (fewest digits that read back to
//                                             the same double; JSON files)
//   Significant(0.0207999, 3)   -> "0.0208"  (%.*g)
#ifndef WIREPOSE_COMMON_TEXT_FORMAT_H_
#define WIREPOSE_COMMON_TEXT_FORMAT_H_

#include <string>

namespace wirepose {

// One printf conversion of `v` (`format` must hold exactly one double
// conversion, e.g. "%.3f", "%8.2e"); output cut at 63 characters.
std::string Fmt(const char* format, double v);
// `v` with `decimals` digits after the point; "n/a" for NaN, "inf", "-inf".
std::string FixedOrNa(double v, int decimals);
// The shortest decimal text (at most 17 significant digits) that parses back
// to exactly `v`: 0.0208 prints "0.0208", not "0.020799999999999999".
// Non-finite values print "nan", "inf", "-inf" (not JSON: callers check).
std::string ShortestRoundTrip(double v);
// `v` with `digits` significant digits (%.*g).
std::string Significant(double v, int digits);

}  // namespace wirepose

#endif  // WIREPOSE_COMMON_TEXT_FORMAT_H_
