// GeometricCalibration: where the anchors, attachments and cable zero points
// really are, estimated from readings taken at many poses.
//
// Every reading is one measurement of one cable (IC 9254 loop equations 3-6
// with 3-D points, estimator/cable_model.h):
//   zero_length_i + scale_i * reading_i = |anchor_i - (pose + R(heading)
//   attachment_i)|,
// weighted by the transducer's sigma. Any subset of the layout's numbers can be
// unknowns (CalibrationParameterSet); the poses are either surveyed (a truth
// log, interpolated at the reading times, optionally with an unknown time
// offset) or unknowns too (self-calibration).
//
// Gauge (self-calibration only; with surveyed poses the truth fixes the frame):
//  - anchors solved: the first transducer's anchor keeps its initial x, y and
//    the next anchor stays on its initial bearing from it (local frame);
//  - attachments solved: the same for the first two attachments (machine
//    frame: any shift or turn of the machine frame is absorbed by the poses);
//  - anchors_z and attachments_z both solved: the first anchor keeps its z
//    (only height differences reach a cable).
// With only one anchor solved-for, the first pose keeps its initial heading.
//
// The solve is robust: a Huber loss (options.huber_sigmas) first, then
// readings beyond options.outlier_sigmas are dropped and the inliers refitted
// without a loss; the covariance comes from that refit, (J^T J)^-1 with the
// poses eliminated (Schur complement), scaled by the a-posteriori variance
// factor. Missing readings (NaN) are skipped. Large logs are subsampled evenly
// in time (options.max_rows).
//
// Refusal: when the information matrix of the requested parameters is
// rank-deficient, or a parameter's standard deviation exceeds the options'
// bounds, the result carries kNotIdentifiable, names the parameters and
// suggests poses that would add the missing information; no numbers are given.
#ifndef WIREPOSE_CALIBRATION_GEOMETRIC_CALIBRATION_H_
#define WIREPOSE_CALIBRATION_GEOMETRIC_CALIBRATION_H_

#include <optional>
#include <string>
#include <vector>

#include "calibration/survey_log.h"
#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

// What to estimate (the app's --solve list).
struct CalibrationParameterSet {
  bool anchors = false;        // x, y of every anchor
  bool anchors_z = false;      // z of every anchor
  bool attachments = false;    // x, y of every attachment
  bool attachments_z = false;  // z of every attachment
  bool zero_length = false;    // per transducer
  bool scale = false;          // per transducer
  bool time_offset = false;    // readings clock vs truth clock (needs truth)

  bool empty() const {
    return !(anchors || anchors_z || attachments || attachments_z || zero_length || scale ||
             time_offset);
  }
  // "anchors,zero_length".
  std::string ToString() const;
};

// Parses a comma list of anchors, anchors_z, attachments, attachments_z,
// zero_length, scale, time_offset.
Status ParseCalibrationParameterSet(const std::string& list, CalibrationParameterSet* set);

struct GeometricCalibrationOptions {
  CalibrationParameterSet solve;
  // Rows used at most (evenly subsampled in time) without / with truth poses.
  // Each self-calibration row adds 3 unknowns.
  int max_rows_self_calibration = 300;
  int max_rows_with_truth = 3000;
  // Huber loss threshold of the robust pass, in sigmas.
  double huber_sigmas = 3.0;
  // Readings whose residual exceeds this (sigmas) after the robust pass are
  // dropped before the final fit.
  double outlier_sigmas = 5.0;
  int max_iterations = 200;
  // Eigenvalues of the correlation-normalised information matrix below this
  // mark a rank deficiency.
  double rank_tolerance = 1e-9;
  // Largest standard deviation accepted as "identified": lengths in layout
  // units (<= 0: 5 pct of the median transducer range), scale (unitless),
  // time offset (s).
  double max_length_std_dev = 0.0;
  double max_scale_std_dev = 0.05;
  double max_time_offset_std_dev_s = 0.5;
  // Two poses count as distinct (for the counting rule) when they differ by
  // more than this in position or in heading times the attachments' lever
  // arm (layout units; <= 0: 10 times the median transducer sigma).
  double distinct_pose_separation = 0.0;
  // With truth: rows whose time is closer than this to either end of the
  // truth log are not used, so that t + time_offset stays inside it.
  double max_time_offset_s = 1.0;
  // Self-calibration: start of the first row's pose (otherwise a multi-start
  // search; a mirror tie goes to the right of the first-to-second anchor line,
  // where IC 9254 puts the machine).
  std::optional<Pose2> initial_pose;
  // Scale the covariance by the a-posteriori variance factor chi2 / dof.
  bool scale_covariance_by_fit = true;
};

struct CalibratedParameter {
  std::string name;  // "A1.x", "M9.z", "T3.zero_length", "T2.scale", "time_offset_s"
  double initial = 0.0;
  double value = 0.0;
  double std_dev = 0.0;  // 1-sigma
};

struct GeometricCalibrationResult {
  Status status;
  Layout layout;  // the calibrated layout (the initial one on refusal)
  std::vector<CalibratedParameter> parameters;  // empty on refusal
  std::string gauge;                            // how the frame was fixed ("" with truth poses)
  int rows_in_log = 0;
  int rows_used = 0;
  int readings_used = 0;                 // in the final fit
  int outliers = 0;                      // readings dropped as outliers
  double rms_normalized_residual = 0.0;  // final fit, in sigmas
  double variance_factor = 1.0;          // chi2 / dof of the final fit
  // On refusal: the parameters the data cannot determine, and poses (local
  // frame) that would add the missing information, best first.
  std::vector<std::string> unidentified;
  std::vector<Pose2> suggested_poses;
  // Self-calibration: the estimated pose of every row used.
  std::vector<double> pose_times;
  std::vector<Pose2> poses;

  // Human-readable summary: one line per parameter "name value +- std_dev".
  std::string Report() const;
  // {"status": "ok"|"not_identifiable"|..., "message": ..., "parameters":
  //  [{"name", "initial", "value", "std_dev"}], "rows_used", "readings_used",
  //  "outliers", "rms_normalized_residual", "variance_factor", "gauge",
  //  "unidentified": [...], "suggested_poses": [{"x", "y", "heading_deg"}]}
  std::string ToJson() const;
};

// `truth` may be null (self-calibration). The initial layout gives the
// starting values and everything not solved for.
GeometricCalibrationResult CalibrateGeometry(const Layout& initial, const ReadingsLog& readings,
                                             const TruthLog* truth,
                                             const GeometricCalibrationOptions& options);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_GEOMETRIC_CALIBRATION_H_
