// Helpers for the estimator tests: random layouts, readings and fault
// injection (kept here, independent of the simulator).
#ifndef WIREPOSE_TESTS_ESTIMATOR_ESTIMATOR_TEST_UTIL_H_
#define WIREPOSE_TESTS_ESTIMATOR_ESTIMATOR_TEST_UTIL_H_

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <utility>

#include "estimator/cable_model.h"
#include "estimator/covariance_model.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "tests/estimator/test_util.h"

namespace wirepose {
namespace testing_util {

// A random layout of `m` transducers: 2-3 anchors in the SCENARIO.md anchor
// zone (x <= 8, |y| <= 9, 0 <= z <= 6), 2-4 attachments on the machine body
// (0 <= x <= 34, |y| <= 5.5, 0 <= z <= 3.5), distinct random pairings that use
// at least two anchors and two attachments. Range 100, sigma 0.0208.
inline Layout RandomLayout(int m, std::mt19937* rng) {
  std::uniform_real_distribution<double> ax(-4, 8), ay(-9, 9), az(0, 6);
  std::uniform_real_distribution<double> bx(0, 34), by(-5.5, 5.5), bz(0, 3.5);
  Layout layout;
  layout.name = "random";
  const int num_anchors = m >= 6 ? 3 : 2;
  const int num_attachments = std::min(4, std::max(2, (m + 1) / 2));
  for (int a = 0; a < num_anchors; ++a)
    layout.anchors.push_back({"A" + std::to_string(a), {ax(*rng), ay(*rng), az(*rng)}});
  for (int b = 0; b < num_attachments; ++b)
    layout.attachments.push_back({"M" + std::to_string(b), {bx(*rng), by(*rng), bz(*rng)}});
  std::vector<std::pair<int, int>> pairs;
  for (int a = 0; a < num_anchors; ++a)
    for (int b = 0; b < num_attachments; ++b) pairs.push_back({a, b});
  for (;;) {
    std::shuffle(pairs.begin(), pairs.end(), *rng);
    std::set<int> as, bs;
    for (int k = 0; k < m; ++k) {
      as.insert(pairs[k].first);
      bs.insert(pairs[k].second);
    }
    if (as.size() >= 2 && bs.size() >= 2) break;
  }
  for (int k = 0; k < m; ++k) {
    Transducer t;
    t.id = "T" + std::to_string(k + 1);
    t.anchor = pairs[k].first;
    t.attachment = pairs[k].second;
    t.range = 100.0;  // random geometry: longer cables than the nominal 62.5
    t.sigma = 0.0208;
    t.zero_length = 0.0;
    layout.transducers.push_back(t);
  }
  return layout;
}

// The nominal layout plus a fifth cable T5 from an anchor A3 = (-2, 0, 1) low
// on the reference to an attachment M11 = (20, 0, 3.5) mid-way along the top
// of the body: the snapshot then has two redundant readings.
inline Layout FiveCableLayout() {
  Layout layout;
  Status s = LoadLayout(SourcePath("data/layouts/ic9254_nominal.json"), &layout);
  if (!s.ok()) throw std::runtime_error(s.ToString());
  layout.anchors.push_back({"A3", {-2.0, 0.0, 1.0}});
  layout.attachments.push_back({"M11", {20.0, 0.0, 3.5}});
  Transducer t = layout.transducers[0];
  t.id = "T5";
  t.anchor = 2;
  t.attachment = 2;
  t.calibration.reset();
  layout.transducers.push_back(t);
  return layout;
}

// A random pose in front of the anchors (the machine side).
inline Pose2 RandomPose(std::mt19937* rng) {
  std::uniform_real_distribution<double> x(12, 40), y(-5, 5), h(-60, 60);
  return Pose2(x(*rng), y(*rng), DegToRad(h(*rng)));
}

inline Eigen::VectorXd TrueReadings(const Layout& layout, const Pose2& pose) {
  Eigen::VectorXd r;
  PredictReadings(layout, pose, &r);
  return r;
}

// Adds independent Gaussian noise of each transducer's sigma.
inline Eigen::VectorXd NoisyReadings(const Layout& layout, const Pose2& pose, std::mt19937* rng) {
  Eigen::VectorXd r = TrueReadings(layout, pose);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < layout.num_transducers(); ++i) r[i] += layout.transducers[i].sigma * n(*rng);
  return r;
}

// A usable geometry at `pose`: 1-sigma position <= 0.25 (12 cable sigmas)
// and heading <= 0.01 rad.
inline bool WellConditioned(const Layout& layout, const Pose2& pose) {
  const PoseCovarianceResult c = PoseCovariance(layout, pose);
  if (!c.ok || c.condition_number > 1e10) return false;
  if (std::sqrt(c.covariance(0, 0)) > 0.25 || std::sqrt(c.covariance(1, 1)) > 0.25 ||
      std::sqrt(c.covariance(2, 2)) > 0.01)
    return false;
  return true;
}

// Normalised errors of an estimate: |error_k| / sigma_k for x, y, heading.
inline Eigen::Vector3d SigmaErrors(const Pose2& estimate, const Pose2& truth,
                                   const Eigen::Matrix3d& covariance) {
  const Eigen::Vector3d e(estimate.x - truth.x, estimate.y - truth.y,
                          WrapAngle(estimate.heading_rad - truth.heading_rad));
  return Eigen::Vector3d(std::abs(e[0]) / std::sqrt(covariance(0, 0)),
                         std::abs(e[1]) / std::sqrt(covariance(1, 1)),
                         std::abs(e[2]) / std::sqrt(covariance(2, 2)));
}

inline Eigen::Vector3d PoseError(const Pose2& estimate, const Pose2& truth) {
  return Eigen::Vector3d(estimate.x - truth.x, estimate.y - truth.y,
                         WrapAngle(estimate.heading_rad - truth.heading_rad));
}

}  // namespace testing_util
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_ESTIMATOR_ESTIMATOR_TEST_UTIL_H_
