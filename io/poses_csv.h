// Poses CSV: the estimator's per-sample output, as in FORMATS.md.
//
// One row per input row, in input order. The required columns come first,
//   t,x,y,heading_deg,sigma_x,sigma_y,sigma_heading_deg,status,excluded
// then the extension columns
//   hpl, heading_pl_deg, (for a layout with an inclinometer) the full pose's
//   z, roll_deg, pitch_deg, sigma_z, sigma_roll_deg, sigma_pitch_deg and
//   attitude (its source: pose_estimator.h AttitudeSourceName), and per
//   transducer res_<id>, nres_<id>, why_<id>,
// then, only for a layout with a calibration_region,
// outside_calibration_region (1 when the pose lies outside the region its
// calibration covered, PoseReport::outside_calibration_region; 0 inside;
// empty on an invalid row), and message (hpl: horizontal protection level, heading_pl_deg: the
// heading one in degrees; res: residual in layout units; nres: residual divided by its standard
// deviation; why: the reason the transducer was not used, empty when used; message: the estimator's
// note for the row). A row with status `invalid` has no pose: x, y, heading and sigmas are nan.
// Numbers carry 10 significant digits (t: 15), non-finite values are written
// `nan`, `inf`, `-inf`. Text fields never contain a comma or a line break (the
// format has no quoting): those are replaced by ';' and ' '.
//
// PosesCsvWriter formats rows into a caller-owned string without allocating
// once that string has grown (the online app formats every sample):
//
//   PosesCsvWriter writer(layout);
//   out.Write(writer.Header());
//   std::string row;
//   row.clear(); writer.AppendRow(report, &row); out.Write(row);
//
// ParsePosesCsv / ReadPosesCsv read a poses file back by column name (any
// column order, unknown columns ignored) for tools and tests.
#ifndef WIREPOSE_IO_POSES_CSV_H_
#define WIREPOSE_IO_POSES_CSV_H_

#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose_estimator.h"

namespace wirepose {

// The required poses columns of FORMATS.md, in the order they are written.
const std::vector<std::string>& RequiredPosesColumns();

class PosesCsvWriter {
 public:
  explicit PosesCsvWriter(const Layout& layout);
  // full_pose_columns: write the optional full-pose columns (z, roll_deg,
  // pitch_deg, their sigmas, attitude) even without an inclinometer, as for
  // PoseEstimatorOptions::full_pose_from_cables.
  PosesCsvWriter(const Layout& layout, bool full_pose_columns);

  // The header line, ending in '\n'.
  const std::string& Header() const { return header_; }
  // Appends one row (ending in '\n') for `report` to *out. Transducers the
  // report does not cover (a report from another layout) get empty fields.
  void AppendRow(const PoseReport& report, std::string* out) const;

 private:
  std::vector<std::string> transducer_ids_;
  bool write_outside_region_ = false;  // the layout has a calibration_region
  std::string header_;
  bool full_pose_ = false;  // an inclinometer or the full pose from cables: full-pose columns
};

// One row of a poses file as read back. Sigmas and heading in the file's
// units (degrees for heading). Extension fields absent from the file are NaN
// or empty.
struct PosesCsvRow {
  int line_number = 0;  // file line of the row
  double t = 0.0;
  double x = 0.0;
  double y = 0.0;
  double heading_deg = 0.0;
  double sigma_x = 0.0;
  double sigma_y = 0.0;
  double sigma_heading_deg = 0.0;
  PoseStatus status = PoseStatus::kInvalid;
  std::vector<std::string> excluded;  // ids, split on ';'
  double hpl = 0.0;                   // NaN when the column is absent
  double heading_pl_deg = 0.0;        // heading protection level; NaN when absent
  // The full pose's optional columns (FORMATS.md); NaN when absent.
  double z = 0.0, roll_deg = 0.0, pitch_deg = 0.0;
  double sigma_z = 0.0, sigma_roll_deg = 0.0, sigma_pitch_deg = 0.0;
  // Per entry of PosesCsv::transducer_ids; NaN / empty when absent.
  std::vector<double> residual;
  std::vector<double> normalized_residual;
  std::vector<std::string> reason;
  // outside_calibration_region: 1 outside, 0 inside, -1 absent or empty.
  int outside_calibration_region = -1;
  std::string message;
};

struct PosesCsv {
  std::string source;
  // Transducers with a res_<id> column, in column order.
  std::vector<std::string> transducer_ids;
  std::vector<PosesCsvRow> rows;

  // Index into transducer_ids, or -1.
  int TransducerIndex(const std::string& id) const;
};

// Parses a whole poses file. Fails, naming the line and column, on a missing
// required column, a non-numeric number field or an unknown status.
Status ParsePosesCsv(const std::string& text, const std::string& source, PosesCsv* poses);
Status ReadPosesCsv(const std::string& path, PosesCsv* poses);

}  // namespace wirepose

#endif  // WIREPOSE_IO_POSES_CSV_H_
