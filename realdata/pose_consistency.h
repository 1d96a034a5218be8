// PoseConsistency: whether an estimator's reported uncertainty holds on
// scored poses (realdata/pose_comparison.h), with and without the
// calibration's own uncertainty (estimator/calibration_uncertainty.h).
//
// Over the trusted epochs (status ok or excluded, finite pose and sigmas):
//  - the normalised errors e / sigma of x, y and heading (RMS 1 when the
//    sigmas are right);
//  - the epochs more than `sigmas` (5) of their own sigmas off in x, y or
//    heading;
//  - the epochs whose translation error exceeds their horizontal protection
//    level, or whose heading error exceeds their heading protection level
//    (the poses CSV's hpl and heading_pl_deg columns).
// The estimator includes a calibrated layout's calibration_covariance in its
// sigmas and protection levels (estimator/calibration_uncertainty.h, the
// report stage); for comparison the same figures are computed "without the
// calibration's share": each epoch's P_cal for the cables it used (the
// why_<id> columns; all cables when absent) taken out of its variances, and
// CalibrationProtection's terms out of its levels (no time-offset term: the
// poses file has no velocity). Also counted: trusted epochs outside the
// layout's calibration_region.
//
//   PoseConsistency c;
//   Status s = ComputePoseConsistency(comparison, poses, layout, {}, &c);
//   std::cerr << PoseConsistencyReport(c);
#ifndef WIREPOSE_REALDATA_POSE_CONSISTENCY_H_
#define WIREPOSE_REALDATA_POSE_CONSISTENCY_H_

#include <string>

#include "common/csv_table.h"
#include "common/status.h"
#include "estimator/layout.h"
#include "realdata/pose_comparison.h"

namespace wirepose {

struct PoseConsistencyOptions {
  double sigmas = 5.0;           // the "beyond N sigma" count
  double integrity_risk = 1e-7;  // PoseEstimatorOptions' default
};

struct ConsistencyFigures {
  double rms_x = 0, rms_y = 0, rms_heading = 0;  // RMS of e / sigma
  int beyond_sigmas = 0;                         // any of x, y, heading
  double beyond_sigmas_pct = 0;                  // of the trusted epochs
  int beyond_hpl = 0;                            // translation error > hpl
  int beyond_heading_pl = 0;                     // heading error > heading PL
  double max_error_over_hpl = 0;
  double max_heading_error_over_pl = 0;
};

struct PoseConsistency {
  int trusted = 0;
  ConsistencyFigures reported;             // the estimator's sigmas and PLs
  ConsistencyFigures without_calibration;  // the calibration's share taken out
  bool has_calibration_covariance = false;
  int outside_region = -1;  // trusted epochs outside calibration_region; -1 without one
};

// `comparison` from ComparePoses(poses, truth, ...); `layout` in the poses'
// units. Fails when a trusted row's sigma or protection level does not parse.
Status ComputePoseConsistency(const PoseComparison& comparison, const CsvTable& poses,
                              const Layout& layout, const PoseConsistencyOptions& options,
                              PoseConsistency* consistency);

// "consistency (reported): ...", with a covariance "consistency (without the
// calibration's share): ...", with a region the count outside it.
std::string PoseConsistencyReport(const PoseConsistency& consistency);

}  // namespace wirepose

#endif  // WIREPOSE_REALDATA_POSE_CONSISTENCY_H_
