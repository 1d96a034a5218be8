// LayoutEvaluator: how good, and how legal, a layout is along the maneuvers.
//
// Score (minimax objective, one number per pose). At each pose of each
// maneuver the estimator's covariance model (estimator/covariance_model.h,
// the same code the estimator reports with) gives
//   position bound = 2 * sqrt(lambda_max(P_xy)),  heading bound = 2 * sigma_heading,
// and the pose's score is the larger of the two, each divided by its target.
// Options (ObjectiveSpec): the worst over "any one transducer lost", plus the
// distance and angle moved in one sample period, and the smallest fault each
// transducer's residual test can detect (Baarda's minimal detectable bias).
// The layout's objective is the worst score over the poses.
//
// Guaranteed metric (reported beside the statistical one): with every length
// error bounded, |e_i| <= eps_i, the linearised weighted fit moves the pose by
// J^+ e, J^+ = P J^T W; the largest position error is the maximum of
// |(J^+ e)_xy| over the 2^m vertices of the error box (a convex function
// peaks at a vertex) and the largest heading error sum_i eps_i |J^+_heading,i|.
//
// Constraints (ConstraintValues, each <= 0 when satisfied) along every pose:
// cable length within range, cable in free space (geometry.h), cable clear of
// the body and of the keep-out boxes (3-D; above them is clear), cables at one
// attachment at least a minimum angle apart (plan view), the IC 9254 side
// condition for the 2 x 2 sub-topology (both attachments on the machine side of
// the anchor line, as estimator/closed_form.h SideConditionHolds states it),
// and the minimum spacing of anchors and of attachments.
#ifndef WIREPOSE_LAYOUT_OPT_LAYOUT_OBJECTIVE_H_
#define WIREPOSE_LAYOUT_OPT_LAYOUT_OBJECTIVE_H_

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "estimator/layout.h"
#include "estimator/pose2.h"
#include "layout_opt/layout_problem.h"

namespace wirepose {

// One pose of one maneuver.
struct PoseSample {
  int maneuver = 0;  // index into LayoutProblem::maneuvers
  double t = 0.0;    // seconds from the maneuver's start
  Pose2 pose;
  Eigen::Vector3d rate = Eigen::Vector3d::Zero();  // d pose / dt
};

// `per_maneuver` poses evenly spaced in time on every maneuver.
std::vector<PoseSample> SamplePoses(const LayoutProblem& problem, int per_maneuver);

struct PoseScore {
  bool ok = false;              // false: the cables cannot fix the pose (singular)
  double position_bound = 0.0;  // layout units, with the options included
  double heading_bound_rad = 0.0;
  double score = 0.0;                 // max(position / target, heading / target, fault / target)
  double min_detectable_fault = 0.0;  // largest over transducers (0 unless enabled)
  // Guaranteed metric (computed only when asked for).
  double guaranteed_position = 0.0;
  double guaranteed_heading_rad = 0.0;
};

struct ConstraintValues {
  static constexpr int kCount = 7;
  // Names, in the order of ToArray.
  static const std::array<const char*, kCount>& Names();

  double length = -1.0;     // max over poses and cables of the range excess (units)
  double free_space = 0.0;  // summed length of cable inside pillars (units)
  double body = 0.0;        // summed length of cable inside the body
  double keep_out = 0.0;    // summed length of cable inside keep-out boxes
  double angle_deg = -1.0;  // max of (min angle - angle) at an attachment (deg)
  double side = -1.0;       // max of (side margin - attachment distance from anchor line)
  double spacing = -1.0;    // max of (min spacing - spacing), anchors and attachments

  std::array<double, kCount> ToArray() const {
    return {length, free_space, body, keep_out, angle_deg, side, spacing};
  }
  // Largest positive part (0 when every constraint holds).
  double MaxViolation() const;
  // "free_space=0.12 body=0 ..." (violated ones only; "none" when feasible).
  std::string Describe(double tolerance = 1e-9) const;
};

struct LayoutEvaluation {
  std::vector<PoseScore> scores;  // one per pose
  double worst_score = 0.0;
  int worst_index = -1;
  double worst_position = 0.0;  // max over poses, each component on its own
  double worst_heading_rad = 0.0;
  double worst_guaranteed_position = 0.0;
  double worst_guaranteed_heading_rad = 0.0;
  double worst_min_detectable_fault = 0.0;
  ConstraintValues constraints;
};

class LayoutEvaluator {
 public:
  explicit LayoutEvaluator(const LayoutProblem& problem);

  PoseScore ScorePose(const Layout& layout, const PoseSample& sample,
                      bool with_guaranteed = false) const;
  // Constraint values at one pose (spacing included; sums are over cables).
  ConstraintValues PoseConstraints(const Layout& layout, const Pose2& pose) const;
  // Spacing of anchors and attachments alone (pose independent).
  double SpacingConstraint(const Layout& layout) const;
  LayoutEvaluation Evaluate(const Layout& layout, const std::vector<PoseSample>& poses,
                            bool with_guaranteed = false) const;

  // True when two anchors are both joined to the same two attachments (the
  // 2 x 2 sub-topology of closed_form.h; the side condition applies to the first).
  bool has_closed_form_topology() const { return cf_anchor_[0] >= 0; }
  // Signed distance of attachment `attachment` (at `pose`) from the anchor line,
  // positive on the machine side (the side local +x points into).
  double SideDistance(const Layout& layout, const Pose2& pose, int attachment) const;

  const LayoutProblem& problem() const { return problem_; }

 private:
  const LayoutProblem& problem_;
  Box3 body_;                   // grown by the body clearance
  std::vector<Box3> keep_out_;  // grown by the clearance
  std::array<int, 2> cf_anchor_ = {-1, -1};
  std::array<int, 2> cf_attachment_ = {-1, -1};
};

// Score above which a pose counts as unusable (the cables cannot fix it).
constexpr double kSingularScore = 1e3;

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_LAYOUT_OBJECTIVE_H_
