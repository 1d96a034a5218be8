// VerifyLayout: does a layout deliver, in simulation, the accuracy the
// covariance model promised to the search?
//
// Along every maneuver at its sample rate, two experiments:
//  - Monte Carlo: Gaussian length errors of each transducer's sigma (the model
//    the covariance assumes), `draws` runs. Per pose, the errors' sample
//    covariance gives a measured 2-sigma position bound 2 sqrt(lambda_max) and
//    heading bound 2 sigma, set beside the predicted ones.
//  - Error-box vertices: every length error at +-accuracy (all 2^m sign
//    patterns), the worst case a bounded error can produce, which random draws
//    alone underestimate; compared with the linearised guaranteed metric.
// Each experiment is fitted twice: by a plain Gauss-Newton least-squares fit
// on estimator/cable_model.h started at the truth (the linearised model's own
// estimator), and by the real online estimator (estimator/pose_estimator.h,
// with its checks, robust fit and tracker), run sample by sample along each
// maneuver.
#ifndef WIREPOSE_LAYOUT_OPT_LAYOUT_VERIFY_H_
#define WIREPOSE_LAYOUT_OPT_LAYOUT_VERIFY_H_

#include <array>
#include <cstdint>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "layout_opt/layout_problem.h"

namespace wirepose {

struct VerifyOptions {
  double rate_hz = 5.0;            // poses per second along each maneuver
  int draws = 200;                 // Monte Carlo runs (Gauss-Newton fit)
  int estimator_draws = 20;        // Monte Carlo runs through PoseEstimator (0: skip)
  bool estimator_vertices = true;  // also run the error-box vertices through it
  uint64_t seed = 1;
};

// One fitter's figures (layout units; headings in radians).
struct VerifyFigures {
  double mc_position_2sigma = 0.0;  // worst over poses of the measured 2-sigma bound
  double mc_heading_2sigma_rad = 0.0;
  double mc_mean_ratio_position = 0.0;  // mean over poses of measured / predicted
  double mc_mean_ratio_heading = 0.0;
  double mc_max_position_error = 0.0;  // largest single error seen
  double mc_max_heading_error_rad = 0.0;
  double vertex_position = 0.0;  // worst error over every vertex and pose
  double vertex_heading_rad = 0.0;
  int non_ok = 0;   // PoseEstimator samples not kOk (0 for Gauss-Newton)
  int samples = 0;  // fits run
  // PoseEstimator samples by status: ok, excluded, alarm, invalid.
  std::array<int, 4> by_status{};
};

struct VerifyResult {
  Status status;
  int poses = 0;
  double predicted_position_2sigma = 0.0;  // worst over the same poses
  double predicted_heading_2sigma_rad = 0.0;
  double predicted_guaranteed_position = 0.0;
  double predicted_guaranteed_heading_rad = 0.0;
  VerifyFigures gauss_newton;
  bool estimator_run = false;
  VerifyFigures estimator;
};

VerifyResult VerifyLayout(const LayoutProblem& problem, const Layout& layout,
                          const VerifyOptions& options = {});

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_LAYOUT_VERIFY_H_
