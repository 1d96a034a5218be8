// Layout: one installation of draw-wire transducers.
//
// Anchors sit on the stationary reference (local frame), attachments on the
// machine (machine frame), and each transducer's cable joins one anchor to one
// attachment. Any number of each, any pairing. A layout is read from and
// written to the JSON format of FORMATS.md (docs/formats.md); ParseLayoutJson
// validates everything a downstream solver relies on and names the file, the
// key and the problem when it refuses. The reader is strict
// (common/strict_json.h): a syntax error gives its line and column, an unknown
// key is refused with its path and the closest known key, keys starting with
// "x-" are the user's comments.
//
// Optional survey priors (FORMATS.md): `xyz_sigma` on anchors and attachments,
// `zero_length_sigma` and `scale_sigma` on transducers, the 1-sigma
// uncertainty of the value the file holds (layout units; scale unitless; 0 =
// known exactly). Geometric calibration uses them as prior residuals; absent
// means "no prior" (the data alone must determine the value if it is solved).
// A calibrated layout also carries where it was calibrated
// (`calibration_region`) and the covariance of what the calibration estimated
// (`calibration_covariance`): estimator/calibration_uncertainty.h turns both
// into per-pose information.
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
  // Survey prior (optional key "xyz_sigma"): 1-sigma of x, y, z (layout units).
  std::optional<Eigen::Vector3d> xyz_sigma = std::nullopt;
  // Extension (optional key "bearing_bias": [c2, s2], layout units, default
  // 0): a length every cable of this attachment reads on top of its distance,
  // depending on the direction of its anchor seen from the machine,
  //   c2 cos(2 psi) + s2 sin(2 psi),
  // psi the anchor's bearing from the attachment in the machine frame (0 on
  // the machine's +x, counter-clockwise). A UWB tag's antenna delay varies so
  // with the direction of the other radio (docs/CALIBRATION.md, "Bearing
  // bias"); the first harmonic is the attachment's own x, y. Planar: not with
  // an inclinometer (the seam and full-pose stages do not model it).
  Eigen::Vector2d bearing_bias = Eigen::Vector2d::Zero();
  bool has_bearing_bias() const { return bearing_bias[0] != 0.0 || bearing_bias[1] != 0.0; }
};

struct Attachment {
  std::string id;
  Eigen::Vector3d xyz_machine = Eigen::Vector3d::Zero();
  // Survey prior (optional key "xyz_sigma"): 1-sigma of x, y, z (layout units).
  std::optional<Eigen::Vector3d> xyz_sigma = std::nullopt;
  // Extension (optional key "bearing_bias": [c2, s2], layout units, default
  // 0): a length every cable of this attachment reads on top of its distance,
  // depending on the direction of its anchor seen from the machine,
  //   c2 cos(2 psi) + s2 sin(2 psi),
  // psi the anchor's bearing from the attachment in the machine frame (0 on
  // the machine's +x, counter-clockwise). A UWB tag's antenna delay varies so
  // with the direction of the other radio (docs/CALIBRATION.md, "Bearing
  // bias"); the first harmonic is the attachment's own x, y. Planar: not with
  // an inclinometer (the seam and full-pose stages do not model it).
  Eigen::Vector2d bearing_bias = Eigen::Vector2d::Zero();
  bool has_bearing_bias() const { return bearing_bias[0] != 0.0 || bearing_bias[1] != 0.0; }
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
  // Survey priors (optional keys "zero_length_sigma", layout units, and
  // "scale_sigma", unitless): 1-sigma of zero_length and scale.
  std::optional<double> zero_length_sigma = std::nullopt;
  std::optional<double> scale_sigma = std::nullopt;
};

// Where a calibration's poses were (optional key "calibration_region"): the
// convex hull of their (x, y), counter-clockwise, and the arc of their
// headings, from heading_from_deg counter-clockwise to heading_to_deg
// (heading_to_deg - heading_from_deg in [0, 360]; [-180, 180] = every
// heading). A pose outside it is an extrapolation of the calibration.
struct CalibrationRegion {
  std::vector<Eigen::Vector2d> hull;  // local frame, layout units; >= 1 vertex
  double heading_from_deg = -180.0;
  double heading_to_deg = 180.0;
  int num_poses = 0;  // calibration poses it was built from
};

// Covariance of the calibrated parameters (optional key
// "calibration_covariance"). Parameter names address layout numbers:
//   "anchors[ID].x" (.y, .z), "attachments[ID].x" (.y, .z),
//   "transducers[ID].zero_length", "transducers[ID].scale", "time_offset_s",
//   "attachments[ID].bearing_c2" (.bearing_s2: the bearing bias's terms).
// Units: layout units for lengths, unitless for scale, seconds for the time
// offset. Symmetric, positive semi-definite.
struct CalibrationCovariance {
  std::vector<std::string> parameters;
  Eigen::MatrixXd matrix;
};

// Where a calibration parameter name points (LayoutParameter::kind).
struct LayoutParameter {
  enum class Kind { kAnchor, kAttachment, kZeroLength, kScale, kTimeOffset, kBearingBias };
  Kind kind = Kind::kAnchor;
  int index = -1;  // anchor, attachment or transducer index (-1 for the time offset)
  int axis = 0;    // 0, 1, 2 = x, y, z for points; 0, 1 = c2, s2 for a bearing bias
};

// An inclinometer on the machine (optional key "inclinometer", FORMATS.md):
// its 1-sigma error and mounting offsets (degrees). A reading is the true
// attitude plus the offset: roll = roll_deg - roll_offset_deg.
struct Inclinometer {
  double sigma_deg = 0.1;
  double roll_offset_deg = 0.0;
  double pitch_offset_deg = 0.0;
};

// The rectangle of the machine frame the machine rests on (optional key
// "footprint", FORMATS.md; SCENARIO.md's body: x in [0, 34], y in [-5.5, 5.5]
// ft): the floor under it sets the machine's height, roll and pitch. The seam
// stage's floor prior extrapolates the footprint's plane from its centre back
// to the anchors' foot (docs/ESTIMATOR.md, "Seam").
struct Footprint {
  double x_min = 0.0, x_max = 0.0;  // machine frame, layout units
  double y_min = 0.0, y_max = 0.0;
  Eigen::Vector2d centre() const { return {0.5 * (x_min + x_max), 0.5 * (y_min + y_max)}; }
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
  std::optional<Footprint> footprint;
  std::optional<CalibrationRegion> calibration_region;
  std::optional<CalibrationCovariance> calibration_covariance;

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

// The name of one layout number in calibration_covariance (see
// CalibrationCovariance), and its inverse (false for a name that does not
// resolve in `layout`).
std::string LayoutParameterName(const Layout& layout, const LayoutParameter& parameter);
bool ParseLayoutParameterName(const Layout& layout, const std::string& name,
                              LayoutParameter* parameter);

// The layout number a parameter names, and setting it.
double GetLayoutParameter(const Layout& layout, const LayoutParameter& parameter);
void SetLayoutParameter(const LayoutParameter& parameter, double value, Layout* layout);

// Parses and validates `json_text`; `source` (usually the file name) prefixes
// every message. On failure *layout is left unspecified.
Status ParseLayoutJson(const std::string& json_text, const std::string& source, Layout* layout);
Status LoadLayout(const std::string& path, Layout* layout);

// Checks the rules ParseLayoutJson enforces on a layout built in code: ids
// unique and resolved, finite numbers, sigma and range > 0, at least three
// transducers, no two anchors (or two attachments) at the same point; priors
// finite, >= 0 and plausible in the layout's units (a point's sigma at most the
// longest range, a zero length's at most its range, a scale's below 0.5); a
// calibration region with a finite hull and heading arc; a covariance whose
// names resolve, each once, with a finite, symmetric, positive semi-definite
// matrix of their size.
Status ValidateLayout(const Layout& layout, const std::string& source);

// The FORMATS.md JSON text of a layout (extension keys only when not default).
// Numbers are written with the fewest digits that read back to the same
// double (common/text_format.h ShortestRoundTrip): parse(LayoutToJson(l))
// reproduces l exactly.
std::string LayoutToJson(const Layout& layout);
// Writes atomically (temporary file, then rename).
Status SaveLayout(const Layout& layout, const std::string& path);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_LAYOUT_H_
