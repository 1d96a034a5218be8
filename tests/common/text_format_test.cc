#include "common/text_format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

namespace wirepose {
namespace {

TEST(TextFormat, ShortestRoundTripIsShortAndExact) {
  EXPECT_EQ(ShortestRoundTrip(0.0208), "0.0208");  // printf %.17g: 0.020799999999999999
  EXPECT_EQ(ShortestRoundTrip(62.5), "62.5");
  EXPECT_EQ(ShortestRoundTrip(0.0), "0");
  EXPECT_EQ(ShortestRoundTrip(-4.0), "-4");
  // Not %g's exponent form where fixed notation is shorter.
  EXPECT_EQ(ShortestRoundTrip(100.0), "100");
  EXPECT_EQ(ShortestRoundTrip(-20.0), "-20");
  EXPECT_EQ(ShortestRoundTrip(1500.0), "1500");
  EXPECT_EQ(ShortestRoundTrip(1.5e10), "1.5e+10");
  EXPECT_EQ(ShortestRoundTrip(1e-5), "1e-05");
  EXPECT_EQ(ShortestRoundTrip(1.0812223404039582e-22), "1.0812223404039582e-22");
  EXPECT_EQ(ShortestRoundTrip(NAN), "nan");
  EXPECT_EQ(ShortestRoundTrip(-INFINITY), "-inf");
  // Property: every random double reads back exactly.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  for (int i = 0; i < 20000; ++i) {
    const double v = u(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20);
    EXPECT_EQ(std::strtod(ShortestRoundTrip(v).c_str(), nullptr), v);
  }
}

TEST(TextFormat, FixedAndSignificant) {
  EXPECT_EQ(Fmt("%.3f", 0.12345), "0.123");
  EXPECT_EQ(FixedOrNa(0.125, 1), "0.1");  // round half to even in binary: 0.125 is exact
  EXPECT_EQ(FixedOrNa(NAN, 2), "n/a");
  EXPECT_EQ(FixedOrNa(INFINITY, 2), "inf");
  EXPECT_EQ(Significant(0.0207999, 3), "0.0208");
}

}  // namespace
}  // namespace wirepose
