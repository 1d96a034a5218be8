#include "calibration/survey_log.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

TEST(SurveyLog, ReadingsMatchedByIdWithMissingValues) {
  const Layout layout = testing_util::NominalLayout();
  ReadingsLog log;
  Status s = ParseReadingsLog("t,T4,T3,T2,T1,extra\n0,4,3,2,1,9\n0.2,,nan,2.5,1.5,9\n", "r.csv",
                              layout, &log);
  ASSERT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(log.num_rows(), 2);
  EXPECT_DOUBLE_EQ(log.readings[0][0], 1.0);  // T1 from its column
  EXPECT_DOUBLE_EQ(log.readings[0][3], 4.0);
  EXPECT_TRUE(std::isnan(log.readings[1][3]));
  EXPECT_TRUE(std::isnan(log.readings[1][2]));
  EXPECT_DOUBLE_EQ(log.t[1], 0.2);
  EXPECT_FALSE(ParseReadingsLog("t,T1,T2,T3,T4\n", "r.csv", layout, &log).ok());
  EXPECT_FALSE(ParseReadingsLog("t,T1,T2,T3\n0,1,2,3\n", "r.csv", layout, &log).ok());
}

TEST(SurveyLog, TruthIsCheckedAndUnwrapped) {
  TruthLog truth;
  ASSERT_TRUE(
      ParseTruthLog("t,x,y,heading_deg,fault\n0,0,0,170,\n1,10,-2,-170,T1\n", "t.csv", &truth)
          .ok());
  // -170 deg follows 170 deg as 190 deg: the interpolation turns 20 deg,
  // not 340.
  Pose2 p;
  ASSERT_TRUE(InterpolateTruth(truth, 0.5, &p));
  EXPECT_NEAR(p.x, 5.0, 1e-12);
  EXPECT_NEAR(p.y, -1.0, 1e-12);
  EXPECT_NEAR(RadToDeg(p.heading_rad), 180.0, 1e-9);
  EXPECT_FALSE(InterpolateTruth(truth, -0.1, &p));
  EXPECT_FALSE(InterpolateTruth(truth, 1.1, &p));
  Status s = ParseTruthLog("t,x,y,heading_deg\n0,0,0,0\n0,1,1,1\n", "t.csv", &truth);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("increase"), std::string::npos) << s.message();
  s = ParseTruthLog("t,x,heading_deg\n0,0,0\n", "t.csv", &truth);
  EXPECT_NE(s.message().find("y"), std::string::npos) << s.message();
  EXPECT_FALSE(ParseTruthLog("t,x,y,heading_deg\n0,0,inf,0\n", "t.csv", &truth).ok());
}

}  // namespace
}  // namespace wirepose
