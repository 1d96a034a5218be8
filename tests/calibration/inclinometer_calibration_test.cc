#include "calibration/inclinometer_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

namespace wirepose {
namespace {

CsvTable Table(const std::string& text, const std::string& source) {
  CsvTable t;
  const Status s = ParseCsvTable(text, source, &t);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return t;
}

// A survey of 200 rows at 5 Hz over a varying attitude; readings at the same
// times carry the offsets and white noise of `sigma` (0: exact).
void Survey(double roll_offset, double pitch_offset, double sigma, uint32_t seed,
            std::string* readings, std::string* truth) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  *readings = "t,T1,roll_deg,pitch_deg\n";
  *truth = "t,x,y,heading_deg,roll_deg,pitch_deg\n";
  for (int k = 0; k < 200; ++k) {
    const double t = 0.2 * k;
    const double roll = 3.0 * std::sin(0.05 * t), pitch = -2.0 + std::cos(0.03 * t);
    *truth +=
        std::to_string(t) + ",0,0,0," + std::to_string(roll) + "," + std::to_string(pitch) + "\n";
    char row[160];
    std::snprintf(row, sizeof(row), "%.6f,10,%.9f,%.9f\n", t, roll + roll_offset + sigma * g(rng),
                  pitch + pitch_offset + sigma * g(rng));
    *readings += row;
  }
}

TEST(InclinometerCalibration, ExactReadingsGiveTheOffsets) {
  std::string r, t;
  Survey(1.5, -0.8, 0.0, 1, &r, &t);
  InclinometerCalibrationResult out;
  ASSERT_TRUE(CalibrateInclinometer(Table(r, "r.csv"), Table(t, "t.csv"), &out).ok());
  EXPECT_EQ(out.rows, 200);
  // to_string's 6 decimals are the only error.
  EXPECT_NEAR(out.roll_offset_deg, 1.5, 2e-6);
  EXPECT_NEAR(out.pitch_offset_deg, -0.8, 2e-6);
  EXPECT_LT(out.roll_residual_sd_deg, 2e-6);
}

// With noise the offsets land within 3 of their stated standard errors of the
// truth, over many surveys, and the errors match the scatter (white noise:
// sigma / sqrt(n)).
TEST(InclinometerCalibration, StandardErrorsAreHonest) {
  int outside = 0;
  const int kSurveys = 200;
  for (int k = 0; k < kSurveys; ++k) {
    std::string r, t;
    Survey(0.7, 0.3, 0.1, 100 + k, &r, &t);
    InclinometerCalibrationResult out;
    ASSERT_TRUE(CalibrateInclinometer(Table(r, "r.csv"), Table(t, "t.csv"), &out).ok());
    outside += std::abs(out.roll_offset_deg - 0.7) > 3 * out.roll_offset_std_dev_deg;
    outside += std::abs(out.pitch_offset_deg - 0.3) > 3 * out.pitch_offset_std_dev_deg;
    EXPECT_NEAR(out.roll_residual_sd_deg, 0.1, 0.02);
    EXPECT_GE(out.roll_offset_std_dev_deg, out.roll_residual_sd_deg / std::sqrt(200.0) * 0.999);
  }
  // 0.27 pct expected beyond 3 sigma of 400; allow a handful.
  EXPECT_LE(outside, 6);
}

TEST(InclinometerCalibration, BadInputIsRefusedWithTheFile) {
  std::string r, t;
  Survey(0, 0, 0.1, 3, &r, &t);
  InclinometerCalibrationResult out;
  Status s = CalibrateInclinometer(Table("t,T1\n0,1\n", "r.csv"), Table(t, "t.csv"), &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("roll_deg"), std::string::npos) << s.message();
  s = CalibrateInclinometer(Table(r, "r.csv"), Table("t,x,y,heading_deg\n0,0,0,0\n", "t.csv"),
                            &out);
  EXPECT_NE(s.message().find("t.csv"), std::string::npos) << s.message();
  // Too few rows inside the survey's span.
  s = CalibrateInclinometer(Table(r, "r.csv"),
                            Table("t,roll_deg,pitch_deg\n0,0,0\n1,0,0\n", "t.csv"), &out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("at least 50"), std::string::npos) << s.message();
  // A survey time going backwards, a non-number.
  s = CalibrateInclinometer(Table(r, "r.csv"),
                            Table("t,roll_deg,pitch_deg\n1,0,0\n0,0,0\n", "t.csv"), &out);
  EXPECT_NE(s.message().find("does not increase"), std::string::npos) << s.message();
  s = CalibrateInclinometer(Table(r, "r.csv"), Table("t,roll_deg,pitch_deg\n0,abc,0\n", "t.csv"),
                            &out);
  EXPECT_FALSE(s.ok());
}

}  // namespace
}  // namespace wirepose
