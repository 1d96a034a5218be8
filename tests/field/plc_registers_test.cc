// The PLC register map of FORMATS.md: float32 high word first (IEEE 754 bit
// patterns written out by hand), status, mask, heartbeat, age, sequence, and
// the rule that a pose that is not current never reads as one.
#include "field/plc_registers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace wirepose {
namespace field {
namespace {

constexpr int64_t kMs = 1000000;

TEST(PlcRegisters, Float32IsHighWordFirst) {
  uint16_t r[2];
  SetFloat32(1.0f, r);  // IEEE 754: 0x3F800000
  EXPECT_EQ(r[0], 0x3F80);
  EXPECT_EQ(r[1], 0x0000);
  SetFloat32(-2.5f, r);  // 0xC0200000
  EXPECT_EQ(r[0], 0xC020);
  EXPECT_EQ(r[1], 0x0000);
  SetFloat32(12.375f, r);  // 1.546875 * 2^3: 0x41460000
  EXPECT_EQ(r[0], 0x4146);
  EXPECT_EQ(r[1], 0x0000);
  SetFloat32(0.1f, r);  // 0x3DCCCCCD
  EXPECT_EQ(r[0], 0x3DCC);
  EXPECT_EQ(r[1], 0xCCCD);
  EXPECT_EQ(GetFloat32(r), 0.1f);
}

PlcPose APose() {
  PlcPose p;
  p.valid = true;
  p.status = PoseStatus::kExcluded;
  p.x = 12.375;
  p.y = -2.5;
  p.heading_deg = 1.0;
  p.sigma_x = 0.25;
  p.sigma_y = 0.5;
  p.sigma_heading_deg = 2.0;
  p.hpl = 4.0;
  p.heading_pl_deg = 8.0;
  p.excluded_mask = 0b0010;  // T2
  p.sequence = 0x12345678;
  p.taken_ns = 1000 * kMs;
  return p;
}

TEST(PlcRegisters, CurrentPose) {
  uint16_t r[kPlcRegisterCount];
  EncodePlcRegisters(APose(), 7, 1150 * kMs, 1000, r);
  EXPECT_EQ(r[0], 0x4146);  // x = 12.375
  EXPECT_EQ(r[1], 0x0000);
  EXPECT_EQ(r[2], 0xC020);   // y = -2.5
  EXPECT_EQ(r[4], 0x3F80);   // heading 1
  EXPECT_EQ(r[6], 0x3E80);   // sigma_x 0.25 = 0x3E800000
  EXPECT_EQ(r[8], 0x3F00);   // sigma_y 0.5 = 0x3F000000
  EXPECT_EQ(r[10], 0x4000);  // 2.0
  EXPECT_EQ(r[12], 0x4080);  // hpl 4.0
  EXPECT_EQ(r[14], 0x4100);  // 8.0
  EXPECT_EQ(r[16], 1);       // excluded
  EXPECT_EQ(r[17], 2);       // bit 1 = T2
  EXPECT_EQ(r[18], 7);       // heartbeat
  EXPECT_EQ(r[19], 150);     // age in ms
  EXPECT_EQ(r[20], 0x1234);  // sequence, high word first
  EXPECT_EQ(r[21], 0x5678);
  EXPECT_EQ(r[22], 0);
  const PlcReading d = DecodePlcRegisters(r);
  EXPECT_EQ(d.x, 12.375f);
  EXPECT_EQ(d.y, -2.5f);
  EXPECT_EQ(d.status, 1);
  EXPECT_EQ(d.sequence, 0x12345678u);
  EXPECT_EQ(d.excluded_mask, 2u);
}

TEST(PlcRegisters, StaleAtOnceAndNoOldPose) {
  uint16_t r[kPlcRegisterCount];
  const PlcPose p = APose();
  // Exactly stale_after_ms old: still current.
  EncodePlcRegisters(p, 7, p.taken_ns + 1000 * kMs, 1000, r);
  EXPECT_EQ(r[16], 1);
  // One millisecond later: stale, every float NaN, masks 0; heartbeat,
  // sequence and age stay.
  EncodePlcRegisters(p, 7, p.taken_ns + 1001 * kMs, 1000, r);
  EXPECT_EQ(r[16], 4);
  for (int k = 0; k < 8; ++k) EXPECT_TRUE(std::isnan(GetFloat32(r + 2 * k))) << k;
  EXPECT_EQ(r[17], 0);
  EXPECT_EQ(r[18], 7);
  EXPECT_EQ(r[19], 1001);
  EXPECT_EQ(r[20], 0x1234);
  // Age saturates.
  EncodePlcRegisters(p, 7, p.taken_ns + 70000 * kMs, 1000, r);
  EXPECT_EQ(r[19], 65535);
  EXPECT_EQ(r[16], 4);
}

TEST(PlcRegisters, StartingAndInvalid) {
  uint16_t r[kPlcRegisterCount];
  EncodePlcRegisters(PlcPose(), 0, 5 * kMs, 1000, r);
  EXPECT_EQ(r[16], 5);
  EXPECT_TRUE(std::isnan(GetFloat32(r)));
  EXPECT_EQ(r[19], 65535);
  EXPECT_EQ(r[20], 0);
  EXPECT_EQ(r[21], 0);

  PlcPose p = APose();
  p.status = PoseStatus::kInvalid;
  p.excluded_mask = 0b1111;
  EncodePlcRegisters(p, 3, p.taken_ns + 10 * kMs, 1000, r);
  EXPECT_EQ(r[16], 3);
  EXPECT_TRUE(std::isnan(GetFloat32(r)));
  EXPECT_TRUE(std::isnan(GetFloat32(r + 12)));
  EXPECT_EQ(r[17], 0b1111);  // which readings the current sample lacks
}

TEST(PlcRegisters, MaskBeyondSixteenTransducers) {
  uint16_t r[kPlcRegisterCount];
  PlcPose p = APose();
  p.excluded_mask =
      (uint64_t{1} << 0) | (uint64_t{1} << 17) | (uint64_t{1} << 40) | (uint64_t{1} << 63);
  EncodePlcRegisters(p, 0, p.taken_ns, 1000, r);
  EXPECT_EQ(r[17], 1);
  EXPECT_EQ(r[22], 2);         // transducer 17 = bit 1 of register 22
  EXPECT_EQ(r[23], 1u << 8);   // 40 = 32 + 8
  EXPECT_EQ(r[24], 1u << 15);  // 63
  EXPECT_EQ(DecodePlcRegisters(r).excluded_mask, p.excluded_mask);
}

TEST(PlcRegisters, FromReport) {
  PoseReport report;
  report.status = PoseStatus::kOk;
  report.pose.x = 3;
  report.pose.y = 4;
  report.pose.heading_rad = M_PI / 2;
  report.covariance = Eigen::Matrix3d::Zero();
  report.covariance(0, 0) = 0.09;
  report.covariance(1, 1) = 0.16;
  report.covariance(2, 2) = std::pow(M_PI / 180.0, 2);  // 1 deg
  report.hpl = 1.5;
  report.heading_pl_rad = M_PI / 36;  // 5 deg
  report.transducers.resize(4);
  for (auto& t : report.transducers) t.used = true;
  report.transducers[2].used = false;
  const PlcPose p = PlcPoseFromReport(report, 42, 99);
  EXPECT_TRUE(p.valid);
  EXPECT_DOUBLE_EQ(p.heading_deg, 90.0);
  EXPECT_DOUBLE_EQ(p.sigma_x, 0.3);
  EXPECT_DOUBLE_EQ(p.sigma_y, 0.4);
  EXPECT_DOUBLE_EQ(p.sigma_heading_deg, 1.0);
  EXPECT_DOUBLE_EQ(p.heading_pl_deg, 5.0);
  EXPECT_EQ(p.excluded_mask, 0b0100u);
  EXPECT_EQ(p.sequence, 42u);
  EXPECT_EQ(p.taken_ns, 99);
}

// --- The full-pose extension (registers 25-37, a layout with an inclinometer) ---

PlcPose ATiltedPose() {
  PlcPose p = APose();
  p.status = PoseStatus::kOk;
  p.attitude_source = AttitudeSource::kInclinometer;
  p.z = -2.5;
  p.roll_deg = 1.0;
  p.pitch_deg = 12.375;
  p.sigma_z = 0.25;
  p.sigma_roll_deg = 0.5;
  p.sigma_pitch_deg = 2.0;
  return p;
}

TEST(PlcRegisters, FullPoseExtension) {
  uint16_t full[kPlcFullPoseRegisterCount];
  const PlcPose p = ATiltedPose();
  EncodePlcRegisters(p, 7, p.taken_ns + 150 * kMs, 1000, full, kPlcFullPoseRegisterCount);
  EXPECT_EQ(full[25], 0xC020);  // z = -2.5
  EXPECT_EQ(full[26], 0x0000);
  EXPECT_EQ(full[27], 0x3F80);  // roll 1.0
  EXPECT_EQ(full[29], 0x4146);  // pitch 12.375
  EXPECT_EQ(full[31], 0x3E80);  // sigma_z 0.25
  EXPECT_EQ(full[33], 0x3F00);  // sigma_roll 0.5
  EXPECT_EQ(full[35], 0x4000);  // sigma_pitch 2.0
  EXPECT_EQ(full[37], 1);       // inclinometer
  // Registers 0-24 are those of the planar map, register for register.
  uint16_t planar[kPlcRegisterCount];
  EncodePlcRegisters(p, 7, p.taken_ns + 150 * kMs, 1000, planar);
  for (int k = 0; k < kPlcRegisterCount; ++k) EXPECT_EQ(full[k], planar[k]) << k;
  const PlcReading d = DecodePlcRegisters(full, kPlcFullPoseRegisterCount);
  EXPECT_EQ(d.z, -2.5f);
  EXPECT_EQ(d.roll_deg, 1.0f);
  EXPECT_EQ(d.pitch_deg, 12.375f);
  EXPECT_EQ(d.sigma_pitch_deg, 2.0f);
  EXPECT_EQ(d.attitude_source, 1);
  // The 25-register decode knows nothing of the attitude.
  EXPECT_TRUE(std::isnan(DecodePlcRegisters(full).roll_deg));
  // Level assumed: the level attitude with its carried sigma, source 2.
  PlcPose level = p;
  level.attitude_source = AttitudeSource::kLevelAssumed;
  level.roll_deg = level.pitch_deg = 0.0;
  level.sigma_roll_deg = level.sigma_pitch_deg = 2.5;
  EncodePlcRegisters(level, 7, p.taken_ns, 1000, full, kPlcFullPoseRegisterCount);
  EXPECT_EQ(full[37], 2);
  EXPECT_EQ(GetFloat32(full + 27), 0.0f);
  EXPECT_EQ(GetFloat32(full + 33), 2.5f);
  // Stale, invalid, starting: no attitude either (NaN, source 0).
  for (const std::pair<PlcPose, int64_t>& c :
       {std::make_pair(p, p.taken_ns + 1001 * kMs), std::make_pair(PlcPose(), int64_t{0})}) {
    EncodePlcRegisters(c.first, 7, c.second, 1000, full, kPlcFullPoseRegisterCount);
    for (int k = 0; k < 6; ++k) EXPECT_TRUE(std::isnan(GetFloat32(full + 25 + 2 * k))) << k;
    EXPECT_EQ(full[37], 0);
  }
  PlcPose invalid = p;
  invalid.status = PoseStatus::kInvalid;
  EncodePlcRegisters(invalid, 7, p.taken_ns, 1000, full, kPlcFullPoseRegisterCount);
  EXPECT_TRUE(std::isnan(GetFloat32(full + 27)));
  EXPECT_EQ(full[37], 0);
}

TEST(PlcRegisters, FullPoseFromReport) {
  PoseReport report;
  report.status = PoseStatus::kOk;
  report.transducers.resize(4);
  report.attitude_source = AttitudeSource::kInclinometer;
  report.full_pose.z = -0.75;
  report.full_pose.roll_rad = M_PI / 36;    // 5 deg
  report.full_pose.pitch_rad = -M_PI / 90;  // -2 deg
  report.full_covariance(2, 2) = 0.01;
  report.full_covariance(3, 3) = std::pow(0.1 * M_PI / 180.0, 2);
  report.full_covariance(4, 4) = std::pow(0.2 * M_PI / 180.0, 2);
  PlcPose p = PlcPoseFromReport(report, 1, 0);
  EXPECT_EQ(p.attitude_source, AttitudeSource::kInclinometer);
  EXPECT_EQ(p.z, -0.75);
  EXPECT_DOUBLE_EQ(p.roll_deg, 5.0);
  EXPECT_DOUBLE_EQ(p.pitch_deg, -2.0);
  EXPECT_DOUBLE_EQ(p.sigma_z, 0.1);
  EXPECT_DOUBLE_EQ(p.sigma_roll_deg, 0.1);
  EXPECT_DOUBLE_EQ(p.sigma_pitch_deg, 0.2);
  // Planar: no attitude is claimed.
  report.attitude_source = AttitudeSource::kPlanar;
  p = PlcPoseFromReport(report, 1, 0);
  uint16_t full[kPlcFullPoseRegisterCount];
  EncodePlcRegisters(p, 0, 0, 1000, full, kPlcFullPoseRegisterCount);
  EXPECT_TRUE(std::isnan(GetFloat32(full + 27)));
  EXPECT_EQ(full[37], 0);
  EXPECT_EQ(PlcRegisterCountFor(false), kPlcRegisterCount);
  EXPECT_EQ(PlcRegisterCountFor(true), kPlcFullPoseRegisterCount);
  // The full pose from the cables: source 3.
  report.attitude_source = AttitudeSource::kCables;
  p = PlcPoseFromReport(report, 1, 0);
  EncodePlcRegisters(p, 0, 0, 1000, full, kPlcFullPoseRegisterCount);
  EXPECT_EQ(GetFloat32(full + 25), -0.75f);
  EXPECT_EQ(full[37], 3);
}

}  // namespace
}  // namespace field
}  // namespace wirepose
