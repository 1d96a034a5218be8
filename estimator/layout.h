// Layout: one installation of draw-wire transducers.
//
// Anchors sit on the stationary reference (local frame), attachments on the
// machine (machine frame), and each transducer's cable joins one anchor to one
// attachment. Any number of each, any pairing. A layout is read from and
// written to the JSON format of FORMATS.md (docs/formats.md); ParseLayoutJson
// validates everything a downstream solver relies on and names the file, the
// key and the problem when it refuses.
//
//   wirepose::Layout layout;
//   wirepose::Status s = wirepose::LoadLayout("data/layouts/ic9254_nominal.json", &layout);
//   if (!s.ok()) { std::cerr << s.message() << "\n"; return 1; }
#ifndef WIREPOSE_ESTIMATOR_LAYOUT_H_
#define WIREPOSE_ESTIMATOR_LAYOUT_H_

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"

namespace wirepose {

enum class LengthUnit { kFeet, kInches, kMeters };

// "ft", "in", "m".
const char* LengthUnitName(LengthUnit unit);
bool ParseLengthUnit(const std::string& name, LengthUnit* unit);
// Metres per unit: 0.3048, 0.0254, 1.
double MetersPerUnit(LengthUnit unit);

struct Anchor {
  std::string id;
  Eigen::Vector3d xyz_local = Eigen::Vector3d::Zero();
};

struct Attachment {
  std::string id;
  Eigen::Vector3d xyz_machine = Eigen::Vector3d::Zero();
};

// reading = (volts - offset_v) / slope_v_per_unit.
struct VoltageCalibration {
  double offset_v = 0.0;
  double slope_v_per_unit = 1.0;
};

struct Transducer {
  std::string id;
  int anchor = -1;      // index into Layout::anchors
  int attachment = -1;  // index into Layout::attachments
  double range = 0.0;   // full-scale travel (layout units)
  double sigma = 0.0;   // 1-sigma length error (layout units)
  // Anchor-to-attachment distance when the reading is 0:
  //   distance = zero_length + scale * reading.
  double zero_length = 0.0;
  // Extension (optional key "scale", default 1): a per-transducer scale error
  // found by geometric calibration.
  double scale = 1.0;
  std::optional<VoltageCalibration> calibration;
};

// An inclinometer on the machine (optional key "inclinometer", FORMATS.md):
// its 1-sigma error and mounting offsets (degrees). A reading is the true
// attitude plus the offset: roll = roll_deg - roll_offset_deg.
struct Inclinometer {
  double sigma_deg = 0.1;
  double roll_offset_deg = 0.0;
  double pitch_offset_deg = 0.0;
};

struct Layout {
  std::string name;
  LengthUnit units = LengthUnit::kFeet;
  std::vector<Anchor> anchors;
  std::vector<Attachment> attachments;
  std::vector<Transducer> transducers;
  // Extension (optional key "time_offset_s", default 0): readings stamped t
  // were taken at t + time_offset_s on the truth clock (geometric calibration).
  double time_offset_s = 0.0;
  std::optional<Inclinometer> inclinometer;

  int num_transducers() const { return static_cast<int>(transducers.size()); }
  // Index of the transducer / anchor / attachment with this id, or -1.
  int TransducerIndex(const std::string& id) const;
  int AnchorIndex(const std::string& id) const;
  int AttachmentIndex(const std::string& id) const;
  const Eigen::Vector3d& AnchorOf(int transducer) const {
    return anchors[transducers[transducer].anchor].xyz_local;
  }
  const Eigen::Vector3d& AttachmentOf(int transducer) const {
    return attachments[transducers[transducer].attachment].xyz_machine;
  }
};

// Parses and validates `json_text`; `source` (usually the file name) prefixes
// every message. On failure *layout is left unspecified.
Status ParseLayoutJson(const std::string& json_text, const std::string& source, Layout* layout);
Status LoadLayout(const std::string& path, Layout* layout);

// Checks the rules ParseLayoutJson enforces on a layout built in code: ids
// unique and resolved, finite numbers, sigma and range > 0, at least three
// transducers, no two anchors (or two attachments) at the same point.
Status ValidateLayout(const Layout& layout, const std::string& source);

// The FORMATS.md JSON text of a layout (extension keys only when not default).
std::string LayoutToJson(const Layout& layout);
// Writes atomically (temporary file, then rename).
Status SaveLayout(const Layout& layout, const std::string& path);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_LAYOUT_H_
