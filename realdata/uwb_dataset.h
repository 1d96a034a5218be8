// UwbDataset: the public UWB planar rigid-body dataset (Jiang et al., ICRA 2023;
// shared/datasets/uwb_planar_rbl) turned into wirepose readings and truth.
//
// The dataset has two files on one wall clock (`2022-08-15 9:42:24.766`):
//   uwb_RUN.csv    no header; the stamp, then one range (m) per anchor-tag pair
//                  in the order a0-t0, a0-t1, a0-t2, a1-t0, ...; empty = dropout.
//   mocap_RUN.csv  header `time,x,y,z,rotation,,,`; the body-frame origin (m)
//                  and four rotation columns, about 120 Hz.
// The rotation columns are not the (qw, qx, qy, qz) the original README says:
// what fits the ranges is heading = 2 atan2(col 7, col 6) (1-based columns,
// time = column 1), with a tag at p + Rz(heading) * lever_arm (dataset
// README.md). The range columns map, in order, to the layout's transducers
// (data/layouts/uwb_planar_rbl.json lists them in the file's order).
//
// Conversion stamps both files in seconds since the first UWB row's stamp
// (integer arithmetic on the printed digits, so no rounding of the stamps),
// keeps every UWB stamp string as printed, and interpolates the motion capture
// at each UWB time: position linearly, heading along the shorter arc.
//
//   wirepose::UwbRecords uwb;  wirepose::MocapTrack mocap;
//   Status s = ParseUwbCsv(uwb_text, "uwb_fast.csv", layout.num_transducers(), &uwb);
//   s = ParseMocapCsv(mocap_text, "mocap_fast.csv", &mocap);
//   wirepose::UwbConversion run;
//   s = ConvertUwbRun(uwb, mocap, layout, {}, &run);
//   WriteFileAtomically("readings.csv", UwbReadingsCsv(layout, run));
#ifndef WIREPOSE_REALDATA_UWB_DATASET_H_
#define WIREPOSE_REALDATA_UWB_DATASET_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

// Parses `YYYY-MM-DD H:MM:SS[.fraction]` (hour with one or two digits, up to
// nine fraction digits) into nanoseconds since 1970-01-01 00:00 of the same
// clock (no time zone, no leap seconds: only differences matter).
Status ParseWallClockStamp(const std::string& stamp, int64_t* ns_since_1970);

// Mocap heading (radians, wrapped to [-pi, pi)) from the rotation columns 6
// and 7 of mocap_RUN.csv (1-based, time = column 1): 2 atan2(col7, col6).
double MocapHeadingRad(double rotation_col6, double rotation_col7);

// The rows of uwb_RUN.csv, in file order.
struct UwbRecords {
  std::vector<std::string> stamps;  // exactly as the file prints them
  std::vector<int64_t> stamp_ns;    // ParseWallClockStamp of each
  Eigen::MatrixXd ranges;           // rows x pairs (m); NaN for a dropout
  std::vector<int> line_numbers;    // 1-based file line of each row
};

// `num_ranges` fields must follow each stamp. Blank lines are skipped; a wrong
// field count, a bad stamp, a non-numeric, negative or non-finite range or a
// stamp earlier than the previous row's is an error naming file and line.
Status ParseUwbCsv(const std::string& text, const std::string& source, int num_ranges,
                   UwbRecords* records);

// The samples of mocap_RUN.csv. Rows repeating the previous row's stamp are
// kept (the dataset has some); interpolation skips the zero-length interval.
// A row whose seven values (position and rotation) are exactly the previous
// row's is a held sample, not a measurement: a tracker that lost the body
// repeats its last pose (the fast run holds one for 54 rows, 0.45 s, while
// the trolley drives on). Held rows are left out, so a hold longer than the
// gap limit leaves the UWB rows inside it without truth, like any gap.
struct MocapTrack {
  std::vector<int64_t> stamp_ns;
  std::vector<double> x, y, z;      // body-frame origin, local frame (m)
  std::vector<double> heading_rad;  // MocapHeadingRad
  int num_held = 0;                 // held rows left out
};

// An optional first line that does not start with a stamp is the header.
// Needs at least eight fields per row (time, x, y, z, four rotation columns).
Status ParseMocapCsv(const std::string& text, const std::string& source, MocapTrack* track);

// Pose (and body height) of the track at `t_ns`: position linear between the
// two samples around it, heading along the shorter arc. False when `t_ns` is
// outside the track, or when those samples are more than `max_gap_ns` apart
// (tracking lost).
bool InterpolateMocap(const MocapTrack& track, int64_t t_ns, int64_t max_gap_ns,
                      Pose2* local_T_body, double* z = nullptr);

struct UwbConversionOptions {
  // Readings stamped t were taken at t + time_offset_s on the mocap clock
  // (the sign of Layout::time_offset_s); truth is interpolated there.
  double time_offset_s = 0.0;
  // Longest mocap interval interpolated across (s); rows in a longer gap, or
  // outside the mocap span, get no truth and are left out (counted).
  double max_truth_gap_s = 0.1;
};

// The converted run: one row per UWB row that has truth, in file order.
struct UwbConversion {
  std::string epoch_stamp;          // the stamp of t = 0 (first UWB row)
  std::vector<double> t_s;          // seconds since epoch_stamp
  std::vector<std::string> stamps;  // the UWB stamps as printed
  Eigen::MatrixXd readings;         // rows x transducers (m); NaN = dropout
  std::vector<Pose2> truth;         // body pose at each row's time
  std::vector<double> truth_z;      // body-frame origin's height at each row's time (m)
  int num_uwb_rows = 0;             // rows in the UWB file
  int num_rows_without_truth = 0;   // left out: outside the mocap span or a gap
  int num_dropouts = 0;             // empty range fields in the kept rows
  int num_held_mocap_rows = 0;      // MocapTrack::num_held
};

// Fails when the layout does not have one transducer per range column, when
// the UWB file is empty or when no row has truth.
Status ConvertUwbRun(const UwbRecords& uwb, const MocapTrack& mocap, const Layout& layout,
                     const UwbConversionOptions& options, UwbConversion* run);

// Reads both files and converts (messages name the files).
Status LoadUwbRun(const std::string& uwb_path, const std::string& mocap_path, const Layout& layout,
                  const UwbConversionOptions& options, UwbConversion* run);

// FORMATS.md readings (`t,<transducer ids>`), truth (`t,x,y,heading_deg,fault,z`:
// z is the body-frame origin's height, FORMATS.md's optional truth column)
// and the stamps table (`t,stamp`) of a converted run.
std::string UwbReadingsCsv(const Layout& layout, const UwbConversion& run);
std::string UwbTruthCsv(const UwbConversion& run);
std::string UwbStampsCsv(const UwbConversion& run);

}  // namespace wirepose

#endif  // WIREPOSE_REALDATA_UWB_DATASET_H_
