#include "realdata/pose_consistency.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "estimator/calibration_uncertainty.h"
#include "realdata/pose_comparison.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace {

CsvTable Table(const std::string& text, const std::string& source) {
  CsvTable t;
  Status s = ParseCsvTable(text, source, &t);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return t;
}

// Nominal layout (feet), four epochs at (20, 0, 0) by hand:
//   0: error (0.02, 0) with sigma_x 0.01: e/sigma 2 in x; hpl 0.05
//   1: error (0.06, 0): 6 sigma, beyond 5; beyond its hpl 0.05
//   2: error (0, 0), heading 1 deg with sigma 0.5 deg: 2 sigma; heading PL 0.5 deg: beyond
//   3: alarm (not trusted)
// why_T4 = "isolated" in epoch 0: three cables used there.
const char kPoses[] =
    "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded,hpl,heading_pl_deg,"
    "why_T1,why_T2,why_T3,why_T4\n"
    "0,20.02,0,0,0.01,0.01,0.5,excluded,T4,0.05,2,,,,isolated\n"
    "1,20.06,0,0,0.01,0.01,0.5,ok,,0.05,2,,,,\n"
    "2,20,0,1,0.01,0.01,0.5,ok,,0.05,0.5,,,,\n"
    "3,20,0,0,0.01,0.01,0.5,alarm,,inf,inf,,,,\n";
const char kTruth[] =
    "t,x,y,heading_deg\n"
    "0,20,0,0\n"
    "1,20,0,0\n"
    "2,20,0,0\n"
    "3,20,0,0\n";

PoseConsistency Compute(const Layout& layout, const std::string& poses_text = kPoses) {
  const CsvTable poses = Table(poses_text, "p.csv"), truth = Table(kTruth, "t.csv");
  PoseComparison comparison;
  EXPECT_TRUE(ComparePoses(poses, truth, {}, &comparison).ok());
  PoseConsistency c;
  Status s = ComputePoseConsistency(comparison, poses, layout, {}, &c);
  EXPECT_TRUE(s.ok()) << s.message();
  return c;
}

TEST(PoseConsistency, CountsWhatTheReportedSigmasAndLevelsMiss) {
  const PoseConsistency c = Compute(testing_util::NominalLayout());
  EXPECT_EQ(c.trusted, 3);
  // x: e/sigma 2, 6, 0 -> RMS sqrt(40 / 3); heading 0, 0, 2 -> sqrt(4 / 3).
  EXPECT_NEAR(c.reported.rms_x, std::sqrt(40.0 / 3), 1e-9);
  EXPECT_NEAR(c.reported.rms_y, 0.0, 1e-9);
  EXPECT_NEAR(c.reported.rms_heading, std::sqrt(4.0 / 3), 1e-6);
  EXPECT_EQ(c.reported.beyond_sigmas, 1);
  EXPECT_NEAR(c.reported.beyond_sigmas_pct, 100.0 / 3, 1e-9);
  EXPECT_EQ(c.reported.beyond_hpl, 1);
  EXPECT_NEAR(c.reported.max_error_over_hpl, 0.06 / 0.05, 1e-9);
  EXPECT_EQ(c.reported.beyond_heading_pl, 1);
  EXPECT_FALSE(c.has_calibration_covariance);
  EXPECT_EQ(c.outside_region, -1);
  // Without a calibration covariance there is no share to take out.
  EXPECT_EQ(c.without_calibration.beyond_sigmas, 1);
}

// The estimator's sigmas include the calibration's share (P_cal of the
// cables each epoch used); the comparison takes it out of every variance and
// CalibrationProtection's terms out of every level. A region counts the
// trusted epochs outside it.
TEST(PoseConsistency, TakesTheCalibrationsShareOutForComparison) {
  Layout layout = testing_util::NominalLayout();
  CalibrationCovariance cov;
  cov.parameters = {"transducers[T1].zero_length", "transducers[T2].zero_length",
                    "transducers[T3].zero_length", "transducers[T4].zero_length"};
  cov.matrix = Eigen::MatrixXd::Identity(4, 4) * 0.004 * 0.004;
  layout.calibration_covariance = cov;
  CalibrationRegion region;
  region.hull = {{10, -1}, {15, -1}, {15, 1}, {10, 1}};
  layout.calibration_region = region;
  // Levels of 0.3 ft: the estimator's own level plus the calibration's term.
  std::string poses = kPoses;
  for (size_t at = poses.find(",0.05,"); at != std::string::npos; at = poses.find(",0.05,"))
    poses.replace(at, 6, ",0.3,");
  const PoseConsistency c = Compute(layout, poses);
  EXPECT_TRUE(c.has_calibration_covariance);
  EXPECT_EQ(c.outside_region, 3);
  CalibrationUncertainty cal(layout);
  Eigen::Matrix3d P1, P0, P2;
  ASSERT_TRUE(cal.PoseCovariance(Pose2(20.06, 0, 0), std::vector<uint8_t>(4, 1), nullptr, &P1));
  ASSERT_TRUE(cal.PoseCovariance(Pose2(20.02, 0, 0), {1, 1, 1, 0}, nullptr, &P0));
  ASSERT_TRUE(
      cal.PoseCovariance(Pose2(20, 0, DegToRad(1)), std::vector<uint8_t>(4, 1), nullptr, &P2));
  ASSERT_GT(P1(0, 0), 0.0);
  ASSERT_LT(P0(0, 0), 1e-4);  // below the reported 0.01^2: the share can be taken out
  const double z0 = 0.02 / std::sqrt(1e-4 - P0(0, 0)), z1 = 0.06 / std::sqrt(1e-4 - P1(0, 0));
  EXPECT_NEAR(c.without_calibration.rms_x, std::sqrt((z0 * z0 + z1 * z1) / 3), 1e-9);
  EXPECT_GT(c.without_calibration.rms_x, c.reported.rms_x);
  EXPECT_GE(c.without_calibration.beyond_hpl, c.reported.beyond_hpl);
  const CalibrationProtectionTerms t0 = CalibrationProtection(P0, 3, 1e-7);
  const CalibrationProtectionTerms t1 = CalibrationProtection(P1, 4, 1e-7);
  ASSERT_GT(t1.position, 0.0);
  EXPECT_NEAR(c.reported.max_error_over_hpl, 0.06 / 0.3, 1e-12);
  EXPECT_NEAR(c.without_calibration.max_error_over_hpl,
              std::max(0.06 / (0.3 - t1.position), 0.02 / (0.3 - t0.position)), 1e-9);
  EXPECT_NE(PoseConsistencyReport(c).find("consistency (without the calibration's share): 3 "
                                          "trusted epochs"),
            std::string::npos)
      << PoseConsistencyReport(c);
}

TEST(PoseConsistency, NeedsTheSigmaAndLevelColumns) {
  const CsvTable poses = Table(
      "t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded\n0,1,2,3,1,1,1,ok,\n",
      "p.csv");
  const CsvTable truth = Table("t,x,y,heading_deg\n0,1,2,3\n", "t.csv");
  PoseComparison comparison;
  ASSERT_TRUE(ComparePoses(poses, truth, {}, &comparison).ok());
  PoseConsistency c;
  const Status s = ComputePoseConsistency(comparison, poses, testing_util::NominalLayout(), {}, &c);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("hpl"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace wirepose
