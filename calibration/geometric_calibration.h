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
// Survey priors (layout keys xyz_sigma, zero_length_sigma, scale_sigma) enter
// as prior residuals (value - surveyed) / sigma: a surveyed anchor moves only
// as far as the data prove. A number with a prior that is not solved for is a
// "consider" parameter: held at its surveyed value, its uncertainty is carried
// into the covariance of the solved ones. A prior sigma of 0 holds the number
// fixed. Without a prior a solved number must be determined by the data.
//
// Gauge (self-calibration only; with surveyed poses the truth fixes the frame):
//  - anchors solved: unless two of the anchors carry x, y priors (then the
//    priors fix the frame), the first transducer's anchor keeps its initial
//    x, y and the next anchor stays on its initial bearing from it (local
//    frame);
//  - attachments solved: the same for the first two attachments (machine
//    frame: any shift or turn of the machine frame is absorbed by the poses);
//  - anchors_z and attachments_z both solved, no anchor z prior: the first
//    anchor keeps its z (only height differences reach a cable).
// Endpoint terms (endpoint_zero_length, endpoint_scale; with or without
// truth): a transducer sees only the sum of its anchor's and its
// attachment's terms, so in each connected group of anchors and attachments
// one term is held at 0 (the first, in the order anchors then attachments,
// that the others already span). The calibrated layout carries each
// transducer's summed zero length and scale, and their covariance.
// With only one anchor solved-for, the first pose keeps its initial heading.
//
// The solve is robust: a Huber loss (options.huber_sigmas) first, then
// readings beyond options.outlier_sigmas are dropped and the inliers refitted
// without a loss; the covariance comes from that refit, (J^T J + priors)^-1
// with the poses eliminated (Schur complement), plus the considered
// parameters' effect. The a-posteriori variance factor may inflate it, never
// shrink it below the a priori model. Missing readings (NaN) are skipped.
// Large logs are subsampled evenly in time (options.max_rows).
//
// The calibrated layout carries the region its poses covered
// (calibration_region: hull of x, y and heading arc) and the covariance of
// the solved and considered numbers (calibration_covariance); the estimator
// turns them into per-pose information (estimator/calibration_uncertainty.h).
//
// Refusal (kNotIdentifiable, no numbers): the information matrix of the
// requested parameters is rank-deficient, or a standard deviation exceeds its
// limit: options.max_std_dev_sigmas times the layout's median sigma, as a
// length (a scale's std dev times its range, the time offset's times the
// rows' RMS speed), or the parameter's own prior if that is larger. The
// message names the parameters and suggests poses that would add the missing
// information.
//
// Model choice (options.solve_auto): each candidate unknown list is fitted on
// all but one time block of the rows and scored on the block it did not see
// (blocked cross-validation); the list that predicts best is solved on all
// rows. Every candidate's held-out figure is reported.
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
  // A zero length / scale term per anchor and per attachment, summed along
  // every transducer that joins them: the model of a range between two
  // radios, whose bias is the sum of both radios' antenna delays (UWB), with
  // far fewer unknowns than a term per transducer when the anchors and
  // attachments are shared. Exclusive with zero_length / scale (together they
  // trade off and are refused).
  bool endpoint_zero_length = false;
  bool endpoint_scale = false;
  bool time_offset = false;  // readings clock vs truth clock (needs truth)
  // Every attachment's bearing bias (layout.h, cable_model.h): c2, s2.
  bool bearing_bias = false;

  bool empty() const {
    return !(anchors || anchors_z || attachments || attachments_z || zero_length || scale ||
             endpoint_zero_length || endpoint_scale || time_offset || bearing_bias);
  }
  // "anchors,zero_length".
  std::string ToString() const;
};

// Parses a comma list of anchors, anchors_z, attachments, attachments_z,
// zero_length, scale, endpoint_zero_length, endpoint_scale, time_offset,
// bearing_bias.
Status ParseCalibrationParameterSet(const std::string& list, CalibrationParameterSet* set);

// The candidates --solve=auto tries when none are given: nothing (the layout
// as it is), and every list of zero_length with any of scale, attachments
// and anchors (8 lists).
std::vector<CalibrationParameterSet> DefaultCalibrationCandidates();
// With endpoint_terms (ranges between radios), and when the layout's
// transducers share anchors and attachments so that the endpoint terms have
// fewer independent unknowns than the transducers (NumEndpointTerms <
// transducers): the 8 lists again with endpoint_zero_length (and
// endpoint_scale) in place of zero_length (and scale), 17 candidates.
// Otherwise the 9 above. Then, when every attachment's cables reach three
// anchors or more, each list with attachments again with bearing_bias (4
// more of the 9, 8 more of the 17).
std::vector<CalibrationParameterSet> DefaultCalibrationCandidates(const Layout& layout,
                                                                  bool endpoint_terms);
// Independent combinations of per-anchor and per-attachment terms the
// transducers see (the rank of their incidence: anchors + attachments - the
// number of connected groups).
int NumEndpointTerms(const Layout& layout);
// Parses "zero_length;zero_length,scale;..." (';' between lists; "none" is
// the empty list).
Status ParseCalibrationCandidates(const std::string& text,
                                  std::vector<CalibrationParameterSet>* candidates);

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
  // Limit of an accepted standard deviation, as a length, in multiples of the
  // layout's median sigma (a parameter with a larger prior may reach its
  // prior). 3: a calibrated number no worse than three readings' noise.
  // Infinity disables the check.
  double max_std_dev_sigmas = 3.0;
  // Two poses count as distinct (for the counting rule) when they differ by
  // more than this in position or in heading times the attachments' lever
  // arm (layout units; <= 0: 10 times the median transducer sigma).
  double distinct_pose_separation = 0.0;
  // With truth: rows whose time is closer than this to either end of the
  // truth log are not used, so that t + time_offset stays inside it.
  double max_time_offset_s = 1.0;
  // With truth: rows whose poses nobody surveyed (readings logged while the
  // machine worked beyond the survey), each adding its pose (x, y, heading) as
  // unknowns beside the surveyed rows, which fix the frame. They carry what the
  // readings say about the layout where the truth does not reach. At most
  // max_rows_self_calibration of them (evenly subsampled); in the model choice
  // every time block's fit has all of them, and only surveyed rows are scored.
  // Not owned; null: none. Not with time_offset.
  const ReadingsLog* unsurveyed = nullptr;
  // Self-calibration: start of the first row's pose (otherwise the pose
  // solver's global fit, robust_fit.h SolveGlobal; a mirror tie goes to the
  // right of the first-to-second anchor line, where IC 9254 puts the machine).
  std::optional<Pose2> initial_pose;
  // Scale the covariance by the a-posteriori variance factor chi2 / dof when
  // it is above 1 (never below the a priori model).
  bool scale_covariance_by_fit = true;
  // Set every transducer's sigma in the calibrated layout from the
  // calibration rows, one common factor: the RMS of the list's held-out
  // residuals (each time block predicted by the fit without it, as in the
  // model choice), readings beyond outlier_sigmas of the new sigma left out.
  // In-sample residuals would understate it: with errors correlated in time
  // the fit absorbs part of them.
  bool estimate_sigma = false;
  // Time-correlated reading errors: estimate the residuals' integrated
  // autocorrelation time tau (rows, after a first fit) and weigh every
  // reading 1 / tau against the priors and in the covariance (tau = 1 for
  // independent errors). Without it, thousands of readings whose errors last
  // seconds outweigh any survey prior, and the standard deviations shrink as
  // 1 / sqrt(rows) whatever the errors' correlation.
  bool correlated_errors = true;
  // With a truth log that has a z column (the machine frame's height): add
  // its mean over the rows used to every attachment's z, so that the planar
  // model (pose z = 0) sees the real height differences.
  bool height_from_truth = false;

  // --- Model choice (solve_auto) ---
  bool solve_auto = false;
  // Empty: DefaultCalibrationCandidates(layout, endpoint_candidates).
  std::vector<CalibrationParameterSet> candidates;
  // The default candidates include the endpoint lists: for transducers that
  // are ranges between radios (UWB two-way ranging), whose bias is the sum of
  // the two radios' antenna delays. A draw-wire's zero length is its own.
  bool endpoint_candidates = false;
  // Time blocks of the rows; each is held out once.
  int cv_folds = 5;
  // Rows of each fold's fit at most (evenly subsampled).
  int cv_max_rows = 1000;
};

// One candidate of the model choice.
struct CandidateScore {
  std::string solve;  // "zero_length,scale" ("none": the layout as it is)
  // RMS of the held-out whitened residuals, each clipped at outlier_sigmas
  // (sigmas of the initial layout; without truth, per redundant reading);
  // NaN when a fold could not be fitted.
  double held_out_rms = 0.0;
  int folds_fitted = 0;
  std::string note;  // why a fold failed, if one did
  bool chosen = false;
};
struct CalibratedParameter {
  // "A1.x", "M9.z", "T3.zero_length", "T2.scale", "time_offset_s", or an
  // endpoint term "A1.zero_length_term", "M2.scale_term".
  std::string name;
  double initial = 0.0;
  double value = 0.0;
  double std_dev = 0.0;  // 1-sigma
  double prior_sigma = -1.0;  // survey prior (< 0: none)
  double limit = 0.0;         // the largest std_dev accepted
};

struct GeometricCalibrationResult {
  Status status;
  Layout layout;  // the calibrated layout (the initial one on refusal)
  std::vector<CalibratedParameter> parameters;  // empty on refusal
  std::string gauge;  // how the frame and the endpoint terms were fixed ("": not needed)
  int rows_in_log = 0;  // options.unsurveyed's rows included
  int rows_used = 0;
  int unsurveyed_rows_used = 0;  // of rows_used: options.unsurveyed's
  int readings_used = 0;                 // in the final fit
  int outliers = 0;                      // readings dropped as outliers
  double rms_normalized_residual = 0.0;  // final fit, in sigmas
  double variance_factor = 1.0;          // chi2 / dof of the final fit (priors included)
  double covariance_scale = 1.0;         // what the covariance was multiplied by (>= 1)
  int num_priors = 0;                    // prior residuals in the fit
  // options.estimate_sigma: the factor every sigma was multiplied by.
  double sigma_factor = 1.0;
  // options.correlated_errors: the residuals' correlation time (rows; 1 =
  // independent).
  double correlation_rows = 1.0;
  // options.height_from_truth: the height added to the attachments' z.
  double machine_height = 0.0;
  // options.solve_auto: every candidate, in the order tried.
  std::vector<CandidateScore> candidates;
  // On refusal: the parameters the data cannot determine, and poses (local
  // frame) that would add the missing information, best first.
  std::vector<std::string> unidentified;
  std::vector<Pose2> suggested_poses;
  // Self-calibration: the estimated pose of every row used; with
  // options.unsurveyed, of every unsurveyed row used.
  std::vector<double> pose_times;
  std::vector<Pose2> poses;

  // Human-readable summary: one line per parameter "name value +- std_dev",
  // the candidates of a model choice first.
  std::string Report() const;
  // {"status": "ok"|"not_identifiable"|..., "message": ..., "parameters":
  //  [{"name", "initial", "value", "std_dev"}], "rows_used",
  //  "unsurveyed_rows_used" (when > 0), "readings_used",
  //  "outliers", "rms_normalized_residual", "variance_factor", "gauge",
  //  "unidentified": [...], "suggested_poses": [{"x", "y", "heading_deg"}],
  //  "candidates": [{"solve", "held_out_rms", "folds_fitted", "chosen"}], ...}
  std::string ToJson() const;
};

// `truth` may be null (self-calibration). The initial layout gives the
// starting values, the priors and everything not solved for. With
// options.solve_auto, options.solve is ignored: the model choice sets it.
GeometricCalibrationResult CalibrateGeometry(const Layout& initial, const ReadingsLog& readings,
                                             const TruthLog* truth,
                                             const GeometricCalibrationOptions& options);

}  // namespace wirepose

#endif  // WIREPOSE_CALIBRATION_GEOMETRIC_CALIBRATION_H_
