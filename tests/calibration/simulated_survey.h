// A survey generator for the calibration tests, independent of the
// calibration code: poses in a region, readings of a true layout from
// estimator/cable_model.h, Gaussian errors of each transducer's sigma times a
// factor, white or AR(1)-correlated from row to row, and an optional truth z
// column.
#ifndef WIREPOSE_TESTS_CALIBRATION_SIMULATED_SURVEY_H_
#define WIREPOSE_TESTS_CALIBRATION_SIMULATED_SURVEY_H_

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "calibration/survey_log.h"
#include "estimator/cable_model.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {
namespace testing_util {

struct SurveyOptions {
  int num_poses = 150;
  // Pose region (SCENARIO.md entry) and heading range (deg).
  double x_min = 10, x_max = 45, y_min = -6, y_max = 6, h_min_deg = -30, h_max_deg = 90;
  // Poses along a smooth random walk instead of independent draws (so that
  // time blocks are places).
  bool path = false;
  double noise_factor = 1.0;      // error sigma = factor * the layout's sigma
  double ar1 = 0.0;               // row-to-row correlation of each cable's error
  double dt = 0.2;                // s between rows
  double truth_z = std::nan("");  // a truth z column when finite
};

struct SimulatedSurvey {
  ReadingsLog readings;
  TruthLog truth;
};

// The nominal layout with two more anchors, A3 (-4, -9, 2) and A4 (-4, 9,
// 2), each joined to both attachments: four anchors, two attachments, eight
// cables T1-T8.
inline Layout FourAnchorEightCableLayout(const Layout& nominal) {
  Layout l = nominal;
  l.anchors.push_back({"A3", Eigen::Vector3d(-4, -9, 2)});
  l.anchors.push_back({"A4", Eigen::Vector3d(-4, 9, 2)});
  for (int a = 2; a < 4; ++a)
    for (int b = 0; b < 2; ++b) {
      Transducer t = l.transducers[0];
      t.id = "T" + std::to_string(l.transducers.size() + 1);
      t.anchor = a;
      t.attachment = b;
      l.transducers.push_back(t);
    }
  return l;
}

// An installation of `nominal`: every cable's zero length and scale off
// nominal (-0.1 .. 0.1 ft, -0.3 .. 0.3 pct).
inline Layout InstalledOffNominal(const Layout& nominal) {
  Layout t = nominal;
  for (int i = 0; i < t.num_transducers(); ++i) {
    t.transducers[i].zero_length = 0.05 * ((i * 7) % 5 - 2);
    t.transducers[i].scale = 1.0 + 1e-3 * ((i * 3) % 7 - 3);
  }
  return t;
}

// A survey of the first 5 ft of the advance, near-straight (60 poses at x
// 10-15 ft, y within 1 ft, heading within 5 deg), and one of the whole
// crosscut (120 poses, SCENARIO.md's region).
inline SurveyOptions CornerSurvey() {
  SurveyOptions o;
  o.num_poses = 60;
  o.x_min = 10;
  o.x_max = 15;
  o.y_min = -1;
  o.y_max = 1;
  o.h_min_deg = -5;
  o.h_max_deg = 5;
  return o;
}
inline SurveyOptions CrosscutSurvey() {
  SurveyOptions o;
  o.num_poses = 120;
  return o;
}

inline SimulatedSurvey SimulateSurvey(const Layout& truth_layout, const SurveyOptions& o,
                                      unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(o.x_min, o.x_max), uy(o.y_min, o.y_max),
      uh(o.h_min_deg, o.h_max_deg);
  std::normal_distribution<double> n01(0, 1);
  SimulatedSurvey s;
  s.readings.source = "simulated";
  s.truth.source = "simulated truth";
  const int m = truth_layout.num_transducers();
  Eigen::VectorXd error = Eigen::VectorXd::Zero(m);
  Pose2 pose(ux(rng), uy(rng), DegToRad(uh(rng)));
  for (int k = 0; k < o.num_poses; ++k) {
    if (o.path) {
      // Bounded random walk: a small step toward a random target.
      const Pose2 target(ux(rng), uy(rng), DegToRad(uh(rng)));
      pose = Pose2(pose.x + 0.05 * (target.x - pose.x), pose.y + 0.05 * (target.y - pose.y),
                   pose.heading_rad + 0.05 * (target.heading_rad - pose.heading_rad));
    } else if (k > 0) {
      pose = Pose2(ux(rng), uy(rng), DegToRad(uh(rng)));
    }
    Eigen::VectorXd r;
    PredictReadings(truth_layout, pose, &r);
    for (int i = 0; i < m; ++i) {
      const double sigma = o.noise_factor * truth_layout.transducers[i].sigma;
      error[i] = k == 0 ? sigma * n01(rng)
                        : o.ar1 * error[i] + std::sqrt(1 - o.ar1 * o.ar1) * sigma * n01(rng);
      r[i] += error[i];
    }
    const double t = o.dt * k;
    s.readings.t.push_back(t);
    s.readings.readings.push_back(r);
    s.truth.t.push_back(t);
    s.truth.poses.push_back(pose);
    if (std::isfinite(o.truth_z)) s.truth.z.push_back(o.truth_z);
  }
  return s;
}

}  // namespace testing_util
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_CALIBRATION_SIMULATED_SURVEY_H_
