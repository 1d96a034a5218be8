// LayoutProblem: what a mine engineer knows before placing the cables.
//
// A layout problem holds the mine's free space (entry and crosscut polygons;
// pillars are everything else), the seam height, the machine (body box and
// keep-out boxes such as the conveyor boom, machine frame), the maneuvers the
// machine will drive (SCENARIO.md's by name, or pose CSV files), the
// transducers (range, sigma, accuracy), the topology (which anchor is joined to
// which attachment), the region each anchor and attachment may be placed in,
// the constraints' limits and the accuracy targets. It is read from the JSON
// file documented in docs/LAYOUT.md; every parse error names the file and key.
//
//   wirepose::LayoutProblem problem;
//   wirepose::Status s = wirepose::LoadLayoutProblem("data/layout_problems/ic9254_reference.json",
//                                                    &problem);
//
// LayoutDesign (layout_design.h) turns a problem into the optimiser's
// variables; LayoutEvaluator (layout_objective.h) scores a layout.
#ifndef WIREPOSE_LAYOUT_OPT_LAYOUT_PROBLEM_H_
#define WIREPOSE_LAYOUT_OPT_LAYOUT_PROBLEM_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "layout_opt/geometry.h"
#include "simulator/maneuver.h"

namespace wirepose {

// A maneuver as the layout tool uses it: pose and rate at any time of
// [0, duration]. Either a SCENARIO.md smoothstep or a pose file (linear
// interpolation between its rows).
class ManeuverPath {
 public:
  static ManeuverPath FromManeuver(const Maneuver& maneuver);
  // Rows sorted by strictly increasing t (checked by the parser).
  static ManeuverPath FromSamples(const std::string& name, const std::vector<double>& t,
                                  const std::vector<Pose2>& poses);

  const std::string& name() const { return name_; }
  double duration() const { return duration_; }
  Pose2 PoseAt(double t) const;
  // (x_dot, y_dot, heading_rate_rad_s).
  Eigen::Vector3d RateAt(double t) const;
  // `count` poses evenly spaced in time, first and last included (count >= 2).
  std::vector<double> EvenTimes(int count) const;

 private:
  std::string name_;
  double duration_ = 0.0;
  bool is_smoothstep_ = false;
  Maneuver maneuver_;
  std::vector<double> t_;  // pose file rows, t_[0] == 0 after shifting
  std::vector<Pose2> poses_;
};

// Where a point may go: the box [min, max]. A coordinate with min == max is
// fixed (a rib is y = const, the roof z = seam height, the body's top
// z = body height): only the other coordinates are searched.
struct PointRegion {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

struct PointSpec {
  std::string id;
  PointRegion region;
  // Start of the search and the "nominal" layout the report compares with.
  Eigen::Vector3d initial = Eigen::Vector3d::Zero();
};

struct TransducerSpec {
  double range = 62.5;       // full-scale travel
  double sigma = 0.0208;     // 1-sigma length error
  double accuracy = 0.0625;  // bound |e| <= accuracy for the guaranteed metric
  double zero_length = 0.0;  // distance at reading 0 (distance = zero_length + reading)
  double min_length = 0.5;   // shortest allowed cable (distance)
};

struct ObjectiveSpec {
  double target_position = 0.10;    // layout units: position bound target
  double target_heading_deg = 0.5;  // heading bound target
  // Also score every pose with each transducer left out in turn (the pose
  // after exclusion). Needs at least 4 transducers.
  bool one_transducer_lost = false;
  // Add the distance and angle the machine moves in one sample period at the
  // maneuver's rate (SCENARIO.md: 5 Hz) to the bounds.
  bool sample_rate_error = false;
  double sample_rate_hz = 5.0;
  // When > 0: also score the minimal detectable fault of each transducer
  // (Baarda: delta0 * sigma_i / sqrt(r_i), r_i the redundancy number) against
  // this target (layout units). Needs a redundant transducer.
  double fault_target = 0.0;
  double fault_noncentrality = 4.13;  // delta0 for alpha = 0.001, power 0.80
  // The seam (issue 12): also score every pose at each of these machine
  // attitudes [roll_deg, pitch_deg] (e.g. IC 9254's 5 deg both ways). With
  // seam_inclinometer_sigma_deg > 0 the estimator knows the attitude to that
  // sigma and the floor height to seam_floor_height_sigma (layout units): the
  // bounds come from P0 + G N G^T at the tilted attachments (the estimator's
  // considered covariance, estimator/internal/seam_attitude.h). With 0 the
  // planar fit is blind to it: the bounds grow by the bias G (0, roll, pitch)
  // the attitude gives the fit (position |bias_xy|, heading |bias_h|).
  std::vector<Eigen::Vector2d> seam_attitudes_deg;
  double seam_inclinometer_sigma_deg = 0.0;
  double seam_floor_height_sigma = 0.0;
};

struct ConstraintSpec {
  double min_anchor_spacing = 2.0;      // layout units
  double min_attachment_spacing = 2.0;  // layout units
  double min_cable_angle_deg = 5.0;     // between cables at one attachment (plan view)
  double keep_out_clearance = 0.0;      // keep-out boxes are grown by this much
  double body_clearance = 0.0;          // the body box is grown by this much
  // The last stretch of every cable before its attachment (a bracket on the
  // body's surface) is exempt from the box tests, so that a grown box does not
  // swallow the attachment itself.
  double attachment_exempt_length = 0.5;
  // IC 9254 side condition (closed_form.h): both attachments of the 2 x 2
  // sub-topology on the machine side of the anchor line by this margin.
  bool side_condition = true;
  double side_margin = 1.0;
};

struct LayoutProblem {
  std::string name;
  std::string source;  // file the problem came from (messages)
  LengthUnit units = LengthUnit::kFeet;
  std::vector<Polygon2> free_space;  // local frame, plan view
  double seam_height = 6.0;          // floor z = 0, roof z = seam_height
  Box3 body_machine;                 // machine frame
  std::vector<Box3> keep_out_machine;
  std::vector<std::string> keep_out_names;
  std::vector<ManeuverPath> maneuvers;
  TransducerSpec transducer;
  std::vector<PointSpec> anchors;      // region in the local frame
  std::vector<PointSpec> attachments;  // region in the machine frame
  // Transducer k joins anchors[pairs[k].first] to attachments[pairs[k].second].
  std::vector<std::pair<int, int>> pairs;
  ObjectiveSpec objective;
  ConstraintSpec constraints;
};

// Parses and validates; `source` prefixes every message and relative pose
// file paths are resolved against `base_dir`.
Status ParseLayoutProblemJson(const std::string& json_text, const std::string& source,
                              const std::string& base_dir, LayoutProblem* problem);
Status LoadLayoutProblem(const std::string& path, LayoutProblem* problem);

// The layout with anchors and attachments at the given positions (ids from the
// problem, transducers T1..Tn in pair order, range/sigma/zero_length from the
// problem's transducer spec).
Layout MakeLayout(const LayoutProblem& problem, const std::vector<Eigen::Vector3d>& anchors_local,
                  const std::vector<Eigen::Vector3d>& attachments_machine, const std::string& name);
// The layout at every point's `initial` position.
Layout InitialLayout(const LayoutProblem& problem);

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_LAYOUT_PROBLEM_H_
