#include "field/plc_registers.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "estimator/pose2.h"

namespace wirepose {
namespace field {

const char* PlcStatusName(PlcStatus s) {
  switch (s) {
    case PlcStatus::kOk:
      return "ok";
    case PlcStatus::kExcluded:
      return "excluded";
    case PlcStatus::kAlarm:
      return "alarm";
    case PlcStatus::kInvalid:
      return "invalid";
    case PlcStatus::kStale:
      return "stale";
    case PlcStatus::kStarting:
      return "starting";
  }
  return "?";
}

PlcStatus PlcStatusOf(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return PlcStatus::kOk;
    case PoseStatus::kExcluded:
      return PlcStatus::kExcluded;
    case PoseStatus::kAlarm:
      return PlcStatus::kAlarm;
    case PoseStatus::kInvalid:
      return PlcStatus::kInvalid;
  }
  return PlcStatus::kInvalid;
}

namespace {

double SigmaOf(double variance) {
  if (!std::isfinite(variance) || variance < 0) return std::numeric_limits<double>::quiet_NaN();
  return std::sqrt(variance);
}

}  // namespace

PlcPose PlcPoseFromReport(const PoseReport& report, uint32_t sequence, int64_t taken_ns) {
  PlcPose p;
  p.valid = true;
  p.status = report.status;
  p.x = report.pose.x;
  p.y = report.pose.y;
  p.heading_deg = RadToDeg(report.pose.heading_rad);
  p.sigma_x = SigmaOf(report.covariance(0, 0));
  p.sigma_y = SigmaOf(report.covariance(1, 1));
  p.sigma_heading_deg = RadToDeg(SigmaOf(report.covariance(2, 2)));
  p.hpl = report.hpl;
  p.heading_pl_deg = RadToDeg(report.heading_pl_rad);
  p.excluded_mask = 0;
  const int n = std::min<int>(64, static_cast<int>(report.transducers.size()));
  for (int i = 0; i < n; ++i) {
    if (!report.transducers[i].used) p.excluded_mask |= uint64_t{1} << i;
  }
  p.attitude_source = report.attitude_source;
  if (report.attitude_source != AttitudeSource::kPlanar) {
    const auto& c = report.full_covariance;  // x, y, z, roll, pitch, heading
    p.z = report.full_pose.z;
    p.roll_deg = RadToDeg(report.full_pose.roll_rad);
    p.pitch_deg = RadToDeg(report.full_pose.pitch_rad);
    p.sigma_z = SigmaOf(c(2, 2));
    p.sigma_roll_deg = RadToDeg(SigmaOf(c(3, 3)));
    p.sigma_pitch_deg = RadToDeg(SigmaOf(c(4, 4)));
  }
  p.sequence = sequence;
  p.taken_ns = taken_ns;
  return p;
}

void SetFloat32(float v, uint16_t* regs) {
  uint32_t u;
  std::memcpy(&u, &v, sizeof(u));
  regs[0] = static_cast<uint16_t>(u >> 16);
  regs[1] = static_cast<uint16_t>(u & 0xffff);
}

float GetFloat32(const uint16_t* regs) {
  const uint32_t u = (static_cast<uint32_t>(regs[0]) << 16) | regs[1];
  float v;
  std::memcpy(&v, &u, sizeof(v));
  return v;
}

int PlcRegisterCountFor(bool full_pose) {
  return full_pose ? kPlcFullPoseRegisterCount : kPlcRegisterCount;
}

void EncodePlcRegisters(const PlcPose& pose, uint16_t heartbeat, int64_t now_ns, int stale_after_ms,
                        uint16_t* regs, int count) {
  std::memset(regs, 0, sizeof(uint16_t) * count);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  PlcStatus status = PlcStatus::kStarting;
  int64_t age_ms = 65535;
  if (pose.valid) {
    const int64_t age_ns = now_ns - pose.taken_ns;
    age_ms = age_ns < 0 ? 0 : age_ns / 1000000;
    // Stale strictly after stale_after_ms without a fresh sample.
    status =
        age_ns > int64_t{stale_after_ms} * 1000000 ? PlcStatus::kStale : PlcStatusOf(pose.status);
  }
  const bool has_pose =
      status == PlcStatus::kOk || status == PlcStatus::kExcluded || status == PlcStatus::kAlarm;
  const double values[8] = {pose.x,           pose.y,
                            pose.heading_deg, pose.sigma_x,
                            pose.sigma_y,     pose.sigma_heading_deg,
                            pose.hpl,         pose.heading_pl_deg};
  for (int k = 0; k < 8; ++k) {
    SetFloat32(has_pose ? static_cast<float>(values[k]) : nan, regs + 2 * k);
  }
  regs[16] = static_cast<uint16_t>(status);
  const bool has_mask = has_pose || status == PlcStatus::kInvalid;
  const uint64_t mask = has_mask ? pose.excluded_mask : 0;
  regs[17] = static_cast<uint16_t>(mask & 0xffff);
  regs[18] = heartbeat;
  regs[19] = static_cast<uint16_t>(age_ms > 65535 ? 65535 : age_ms);
  regs[20] = static_cast<uint16_t>(pose.sequence >> 16);
  regs[21] = static_cast<uint16_t>(pose.sequence & 0xffff);
  regs[22] = static_cast<uint16_t>((mask >> 16) & 0xffff);
  regs[23] = static_cast<uint16_t>((mask >> 32) & 0xffff);
  regs[24] = static_cast<uint16_t>((mask >> 48) & 0xffff);
  if (count < kPlcFullPoseRegisterCount) return;
  const bool has_attitude = has_pose && pose.attitude_source != AttitudeSource::kPlanar;
  const double attitude[6] = {pose.z,       pose.roll_deg,       pose.pitch_deg,
                              pose.sigma_z, pose.sigma_roll_deg, pose.sigma_pitch_deg};
  for (int k = 0; k < 6; ++k) {
    SetFloat32(has_attitude ? static_cast<float>(attitude[k]) : nan, regs + 25 + 2 * k);
  }
  uint16_t source = 0;
  if (has_attitude) {
    switch (pose.attitude_source) {
      case AttitudeSource::kInclinometer:
        source = 1;
        break;
      case AttitudeSource::kLevelAssumed:
        source = 2;
        break;
      case AttitudeSource::kCables:
        source = 3;
        break;
      case AttitudeSource::kPlanar:
        break;
    }
  }
  regs[37] = source;
}

PlcReading DecodePlcRegisters(const uint16_t* regs, int count) {
  PlcReading r;
  float* const a[6] = {&r.z,       &r.roll_deg,       &r.pitch_deg,
                       &r.sigma_z, &r.sigma_roll_deg, &r.sigma_pitch_deg};
  for (int k = 0; k < 6; ++k) {
    *a[k] = count >= kPlcFullPoseRegisterCount ? GetFloat32(regs + 25 + 2 * k)
                                               : std::numeric_limits<float>::quiet_NaN();
  }
  r.attitude_source = count >= kPlcFullPoseRegisterCount ? regs[37] : 0;
  float* const f[8] = {&r.x,           &r.y,
                       &r.heading_deg, &r.sigma_x,
                       &r.sigma_y,     &r.sigma_heading_deg,
                       &r.hpl,         &r.heading_pl_deg};
  for (int k = 0; k < 8; ++k) *f[k] = GetFloat32(regs + 2 * k);
  r.status = regs[16];
  r.excluded = regs[17];
  r.heartbeat = regs[18];
  r.age_ms = regs[19];
  r.sequence = (static_cast<uint32_t>(regs[20]) << 16) | regs[21];
  r.excluded_mask = regs[17] | (static_cast<uint64_t>(regs[22]) << 16) |
                    (static_cast<uint64_t>(regs[23]) << 32) |
                    (static_cast<uint64_t>(regs[24]) << 48);
  return r;
}

}  // namespace field
}  // namespace wirepose
