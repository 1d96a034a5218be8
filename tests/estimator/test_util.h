// Helpers shared by the tests: paths into the source tree, the shipped
// layouts, the full pose's options, noisy readings at a full pose.
#ifndef WIREPOSE_TESTS_ESTIMATOR_TEST_UTIL_H_
#define WIREPOSE_TESTS_ESTIMATOR_TEST_UTIL_H_

#include <Eigen/Core>
#include <random>
#include <stdexcept>
#include <string>

#include "estimator/cable_model.h"
#include "estimator/layout.h"
#include "estimator/pose3.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace testing_util {

inline std::string SourcePath(const std::string& relative) {
  return std::string(WIREPOSE_SOURCE_DIR) + "/" + relative;
}

// A layout of data/layouts by file name; throws on any error.
inline Layout ShippedLayout(const std::string& file) {
  Layout layout;
  const Status s = LoadLayout(SourcePath("data/layouts/" + file), &layout);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  return layout;
}

inline Layout NominalLayout() { return ShippedLayout("ic9254_nominal.json"); }
// The ten-cable layout whose attachments sit at two heights (the full pose).
inline Layout TenCableLayout() { return ShippedLayout("ic9254_ten_3d.json"); }

// Default options with the full pose from the cables.
inline PoseEstimatorOptions FullPoseOptions() {
  PoseEstimatorOptions o;
  o.full_pose_from_cables = true;
  return o;
}

// The 3-D cable model's readings at `truth` plus white noise of each
// transducer's sigma.
inline Eigen::VectorXd NoisyReadings3(const Layout& layout, const Pose3& truth,
                                      std::mt19937_64* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd r;
  PredictReadings3(layout, truth, &r);
  for (int i = 0; i < r.size(); ++i) r[i] += layout.transducers[i].sigma * g(*rng);
  return r;
}

}  // namespace testing_util
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_ESTIMATOR_TEST_UTIL_H_
