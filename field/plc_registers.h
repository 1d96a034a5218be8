// The PLC register map (FORMATS.md "Field interfaces"): how one pose becomes
// the holding registers a machine controller reads with function 03.
//
// 0-based addresses, float32 and uint32 high word first:
//   0-1 x, 2-3 y, 4-5 heading_deg, 6-7 sigma_x, 8-9 sigma_y,
//   10-11 sigma_heading_deg, 12-13 hpl, 14-15 heading_pl_deg (float32);
//   16 status (0 ok, 1 excluded, 2 alarm, 3 invalid, 4 stale, 5 starting);
//   17 excluded transducers, bit i = layout transducer i (i < 16);
//   18 heartbeat, +1 per published pose, wraps;
//   19 age of the pose in ms when the registers were read, saturating at 65535;
//   20-21 sample sequence number (uint32).
// Extension (registers 22-24): the excluded mask of transducers 16-31, 32-47,
// 48-63 (bit i of register 22 = transducer 16 + i).
// Extension, the full pose (registers 25-37, served only for a layout that
// declares an inclinometer or with the estimator's full_pose_from_cables; a
// planar daemon serves 0-24 exactly as before):
//   25-26 z, 27-28 roll_deg, 29-30 pitch_deg, 31-32 sigma_z,
//   33-34 sigma_roll_deg, 35-36 sigma_pitch_deg (float32: the attitude the
//   fit used and its 1-sigma, PoseReport::full_pose / full_covariance);
//   37 attitude source (uint16): 0 none (no pose: status 3, 4, 5),
//   1 inclinometer, 2 level_assumed (the inclinometer's reading was not
//   usable: the machine taken as level, its uncertainty carried), 3 cables
//   (the full pose fitted to the cables alone).
// With status 3, 4 or 5 the floats 25-36 are NaN and 37 is 0, like the pose.
//
// Never an old pose presented as current: EncodePlcRegisters computes the
// status at the moment of reading. No pose yet: 5 (starting). The last pose
// older than stale_after_ms: 4 (stale). With 3, 4 or 5 every float register
// holds NaN, so a controller that ignores the status cannot use a pose that is
// not there; with 4 and 5 the masks are 0 (with 3 they name the transducers
// left out of the current sample); heartbeat, age and sequence stay those of
// the last pose.
#ifndef WIREPOSE_FIELD_PLC_REGISTERS_H_
#define WIREPOSE_FIELD_PLC_REGISTERS_H_

#include <cstdint>

#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace field {

constexpr int kPlcRegisterCount = 25;          // 0-21 of FORMATS.md, 22-24 extension
constexpr int kPlcFullPoseRegisterCount = 38;  // plus 25-37, the full-pose extension
// The registers a daemon serves: 38 when its outputs carry the full pose (a
// layout with an inclinometer, or the full pose fitted to the cables), else 25.
int PlcRegisterCountFor(bool full_pose);

enum class PlcStatus : uint16_t {
  kOk = 0,
  kExcluded = 1,
  kAlarm = 2,
  kInvalid = 3,
  kStale = 4,
  kStarting = 5,
};
const char* PlcStatusName(PlcStatus s);  // "ok", ..., "stale", "starting"
PlcStatus PlcStatusOf(PoseStatus s);

// A published pose, as the estimator thread hands it to the PLC server.
struct PlcPose {
  bool valid = false;  // false until the first pose
  PoseStatus status = PoseStatus::kInvalid;
  double x = 0, y = 0, heading_deg = 0;
  double sigma_x = 0, sigma_y = 0, sigma_heading_deg = 0;
  double hpl = 0, heading_pl_deg = 0;
  uint64_t excluded_mask = 0;  // bit i = layout transducer i not used
  // The full pose (attitude_source != kPlanar): z (layout units), roll, pitch
  // (degrees) and their 1-sigma.
  AttitudeSource attitude_source = AttitudeSource::kPlanar;
  double z = 0, roll_deg = 0, pitch_deg = 0;
  double sigma_z = 0, sigma_roll_deg = 0, sigma_pitch_deg = 0;
  uint32_t sequence = 0;
  int64_t taken_ns = 0;  // monotonic time the readings were taken
};

// From an estimator report; `used` of each transducer gives the mask.
PlcPose PlcPoseFromReport(const PoseReport& report, uint32_t sequence, int64_t taken_ns);

// High word first.
void SetFloat32(float v, uint16_t* regs);
float GetFloat32(const uint16_t* regs);

// Fills regs[0..count) for a read at monotonic time now_ns; `count` is
// kPlcRegisterCount or kPlcFullPoseRegisterCount.
void EncodePlcRegisters(const PlcPose& pose, uint16_t heartbeat, int64_t now_ns, int stale_after_ms,
                        uint16_t* regs, int count = kPlcRegisterCount);

// What a controller reads back (tests, benchmarks, commissioning tools).
struct PlcReading {
  float x, y, heading_deg, sigma_x, sigma_y, sigma_heading_deg, hpl, heading_pl_deg;
  uint16_t status, excluded, heartbeat, age_ms;
  uint32_t sequence;
  uint64_t excluded_mask;  // registers 17 and 22-24 combined
  // Registers 25-37 (NaN and 0 when `count` was kPlcRegisterCount).
  float z, roll_deg, pitch_deg, sigma_z, sigma_roll_deg, sigma_pitch_deg;
  uint16_t attitude_source;
};
PlcReading DecodePlcRegisters(const uint16_t* regs, int count = kPlcRegisterCount);

}  // namespace field
}  // namespace wirepose

#endif  // WIREPOSE_FIELD_PLC_REGISTERS_H_
