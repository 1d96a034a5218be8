// PoseComparison: an estimator's poses (FORMATS.md poses CSV) scored against
// truth (FORMATS.md truth CSV), row by row.
//
// Both tables hold one row per epoch in the same order (the estimator writes
// one pose per readings row, the converter one truth row per readings row); a
// row whose times differ is an error, never a silent re-alignment. Every epoch
// is counted. The headline errors are taken over the "scored" epochs, status
// `ok` or `excluded` with a pose (the estimator vouches for those poses); the
// report says how many of the epochs that are, and also gives the errors over
// every epoch with a pose, whatever its status (an alarm's pose is wrong more
// often than not: that is what the alarm says). `alarm` and `invalid` epochs
// are "flagged" (flagged_pct, the summary line's figure); excluded epochs,
// valid poses with a cable left out, are counted apart (not_ok_pct counts all
// three). Per transducer, when and why it was out of the fit
// (io/run_summary.h, from the why_<id> columns, else the excluded column).
// Heading errors are wrapped to [-180, 180) deg.
//
//   CsvTable poses, truth;  ReadCsvTable("poses.csv", &poses);  ...
//   PoseComparison c;
//   Status s = ComparePoses(poses, truth, {}, &c);
//   std::cout << ComparisonSummaryLine(c) << "\n";
//   WriteFileAtomically("run.svg", ComparisonSvg(c, "fast run"));
#ifndef WIREPOSE_REALDATA_POSE_COMPARISON_H_
#define WIREPOSE_REALDATA_POSE_COMPARISON_H_

#include <Eigen/Core>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "common/csv_table.h"
#include "common/status.h"
#include "io/run_summary.h"

namespace wirepose {

struct PoseComparisonOptions {
  // Metres per unit of the poses and truth (the layout's unit), and its name;
  // the report gives errors in that unit and in cm, the summary line in cm.
  double meters_per_unit = 1.0;
  std::string unit = "m";
  // Largest |t_pose - t_truth| (s) accepted as the same epoch.
  double time_tolerance_s = 1e-4;
};

// One epoch.
struct EpochError {
  double t = 0;
  std::string status;                    // ok / excluded / alarm / invalid
  bool scored = false;                   // status ok or excluded, with a finite pose
  double x = 0, y = 0, heading_deg = 0;  // estimate
  double truth_x = 0, truth_y = 0, truth_heading_deg = 0;
  double translation_error_m = 0;  // |(x, y) - truth|, metres
  double heading_error_deg = 0;    // wrapped estimate - truth
  // From the poses file when it has the columns (NaN otherwise): 1-sigma of
  // x, y (units of the poses) and heading, and the protection levels.
  double sigma_x = std::numeric_limits<double>::quiet_NaN();
  double sigma_y = std::numeric_limits<double>::quiet_NaN();
  double sigma_heading_deg = std::numeric_limits<double>::quiet_NaN();
  double hpl = std::numeric_limits<double>::quiet_NaN();
  double heading_pl_deg = std::numeric_limits<double>::quiet_NaN();
};

struct ErrorStats {
  double rmse = 0, median = 0, p95 = 0, max = 0;
};

struct PoseComparison {
  std::vector<EpochError> epochs;
  int num_ok = 0, num_excluded = 0, num_alarm = 0, num_invalid = 0;
  int num_scored = 0;         // ok + excluded with finite poses
  ErrorStats translation_cm;  // over scored epochs
  ErrorStats heading_deg;
  // Over every epoch with a finite pose, whatever its status.
  int num_with_pose = 0;
  ErrorStats translation_all_cm;
  ErrorStats heading_all_deg;
  double flagged_pct = 0;  // (alarm + invalid) / epochs * 100
  double not_ok_pct = 0;   // (excluded + alarm + invalid) / epochs * 100
  // Rows by status and transducers out of the fit, when and why.
  RunSummary run;
  // How often each transducer id appears in the `excluded` column (any
  // status), most frequent first.
  std::vector<std::pair<std::string, int>> exclusions;
  double meters_per_unit = 1.0;  // of the poses and truth (PoseComparisonOptions)
  std::string unit = "m";
  int num_epochs() const { return static_cast<int>(epochs.size()); }
};

// Fails on missing columns, unequal row counts, rows whose t disagree, an
// unknown status, or a non-numeric truth. A pose field that does not parse
// counts as a non-finite pose (the epoch is kept, not scored).
Status ComparePoses(const CsvTable& poses, const CsvTable& truth,
                    const PoseComparisonOptions& options, PoseComparison* comparison);

// "translation_rmse_cm=X heading_rmse_deg=Y epochs=N flagged_pct=Z" (two
// decimals; "nan" when no epoch was scored).
std::string ComparisonSummaryLine(const PoseComparison& comparison);

// Lines of text for people: counts by status, how many epochs were scored,
// the errors (layout unit and cm) over the scored epochs and over every epoch
// with a pose, the not-ok share split by status, and each transducer out of
// the fit with when and why.
std::string ComparisonReport(const PoseComparison& comparison);

// The poses table with a column `stamp` (replaced if present) taken row by row
// from `stamps` (`t,stamp`, same rows and times as the poses). CSV text.
Status PosesWithStamps(const CsvTable& poses, const CsvTable& stamps, double time_tolerance_s,
                       std::string* csv);

struct ComparisonSvgOptions {
  // Name of the poses' length unit for the axes; empty: the comparison's.
  std::string unit;
  // The mine's free space (polygons in the local frame, the poses' units),
  // drawn behind the trajectory; everything else in the plan view is pillar.
  // Empty: no outline.
  std::vector<std::vector<Eigen::Vector2d>> free_space;
};

// SVG: the plan view (the mine's free space when given, the truth and the
// estimate with heading marks, excluded / alarm / invalid epochs marked), then
// against time the status of every epoch, the position error with the 2-sigma
// band and the protection level, and the heading error with its 2-sigma band
// and protection level (bands and levels when the poses file has the
// columns). Every label lies inside the picture.
std::string ComparisonSvg(const PoseComparison& comparison, const std::string& title,
                          const ComparisonSvgOptions& options);
std::string ComparisonSvg(const PoseComparison& comparison, const std::string& title);

}  // namespace wirepose

#endif  // WIREPOSE_REALDATA_POSE_COMPARISON_H_
