// ClosedForm: the IC 9254 closed-form solutions for the 2 anchors x 2
// attachments topology of loop equations 3-6.
//
// The paper names the cables T1 = A1-M9 (r4), T2 = A1-M10 (r5), T3 = A2-M9
// (r6), T4 = A2-M10 (r7); r3 = |A2 - A1|, r8 = |M9 - M10|. Any layout whose
// transducers contain two anchors each joined to the same two attachments has
// this topology, whatever the ids, coordinates, heights and column order:
// FindClosedFormTopology finds the four transducers and maps them onto the
// paper's roles. Cable lengths are reduced to their horizontal projection
// (sqrt(d^2 - dz^2)) before the planar trigonometry.
//
// - SolveFourTransducer: eqs. 20-21 and 46-47 locate M9 and M10 on the machine
//   side of the anchor line, eq. 54 gives the heading and eqs. 55-56 the
//   position. Unique under the paper's side condition.
// - SolveThreeTransducer: the solution that excludes one transducer (eqs.
//   20-51); its second triangle has two branches (signs a, b of eqs. 57-60),
//   both returned.
// - ThreeTransducerTracker: keeps each three-transducer solution on the branch
//   that follows the machine (eqs. 57-60), e.g. through a 90 deg crosscut.
//
// Side condition (eq. 21 discussion): the attachments must stay on the
// machine side of the line through the anchors. Cable lengths cannot tell a
// pose from its mirror image in that line, so the solver always answers on the
// machine side and reports kSideConditionViolated when a reference pose (e.g.
// the tracker's prediction) or the answer itself puts an attachment on, or
// across, the line. The machine side is the side local +x points into (the
// paper's "positive x side"); a layout whose anchor line runs along x uses
// ClosedFormTopology::machine_side_normal to say otherwise.
//
// The paper's "upper sign" (+alpha in eq. 20) is the machine side only when
// the anchors are ordered so that A1 -> A2 turned counter-clockwise points into
// the machine side; SCENARIO.md's nominal layout (A1 = (0,-4), A2 = (0,4)) is
// the other way round. The code therefore takes the sign of each anchor-
// triangle angle from the geometry (the cross product of A1 -> A2 with
// machine_side_normal), never from the paper's figure.
//
// Branch signs (eqs. 57-60), as the paper defines them: a is the sign of
// epsilon in psi_4 = a epsilon - theta_8 + theta_4, i.e.
//   a = sign(cross(M10 - A1, M9 - A1)),   b = sign(cross(M10 - A2, M9 - A2))
// (local frame, horizontal): a flips when A1 crosses the line through M9 and
// M10, b when A2 does. psi_3 and psi_4 use a, psi_1 and psi_2 use b.
//
//   wirepose::ClosedFormTopology topo;
//   if (!wirepose::FindClosedFormTopology(layout, &topo).ok()) ...;
//   wirepose::ClosedFormSolution s =
//       wirepose::SolveFourTransducer(layout, topo, readings);
//   if (s.ok()) use(s.pose);
#ifndef WIREPOSE_ESTIMATOR_CLOSED_FORM_H_
#define WIREPOSE_ESTIMATOR_CLOSED_FORM_H_

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "estimator/layout.h"
#include "estimator/pose2.h"

namespace wirepose {

// The paper's roles, as transducer indices into the layout.
struct ClosedFormTopology {
  int anchor1 = -1, anchor2 = -1;  // A1, A2 (layout anchor indices)
  // M9, M10 (layout attachment indices).
  int attachment9 = -1, attachment10 = -1;
  // Transducer indices of T1 = A1-M9, T2 = A1-M10, T3 = A2-M9, T4 = A2-M10.
  std::array<int, 4> transducer = {-1, -1, -1, -1};
  // Unit normal of the anchor line pointing into the machine side (local xy).
  Eigen::Vector2d machine_side_normal = Eigen::Vector2d::UnitX();
};

// Finds the 2 x 2 topology among the layout's transducers (the first one found
// when there are several, anchors and attachments taken in layout order: the
// lower-index anchor is A1, the lower-index attachment M9). Candidates whose
// anchors (or attachments) coincide in the horizontal plane are skipped.
// kInvalidArgument when the layout has no such topology, kDegenerate when it
// has one only with coincident points. machine_side_normal: the unit normal of
// the anchor line with positive local x (positive local y when the anchor line
// runs along x).
Status FindClosedFormTopology(const Layout& layout, ClosedFormTopology* topology);

enum class ClosedFormStatus {
  kOk = 0,
  kInvalidReading,         // a needed reading is missing, NaN or shorter than its
                           // height drop
  kNoTriangle,             // the lengths violate a triangle inequality (inconsistent
                           // readings)
  kSideConditionViolated,  // an attachment is on or across the anchor line
  kDegenerate,             // collinear points (e.g. r3 or r8 zero)
};
const char* ClosedFormStatusName(ClosedFormStatus status);

struct ClosedFormSolution {
  ClosedFormStatus status = ClosedFormStatus::kDegenerate;
  // The answer for kOk and kSideConditionViolated (then the machine-side
  // pose); (0, 0, 0) for the other statuses. Never NaN.
  Pose2 pose;
  std::string message;  // empty for kOk
  // Four-transducer solution only: |M9 - M10| - r8 (layout units) of the two
  // attachments placed by eqs. 20-21 and 46-47; 0 up to rounding for
  // consistent readings, the misclosure of loop equation 53 otherwise.
  double closure = 0.0;
  bool ok() const { return status == ClosedFormStatus::kOk; }
};

struct ClosedFormOptions {
  // When set, an attachment of this pose on the wrong side of the anchor line
  // makes the result kSideConditionViolated (the pose is still the machine-side
  // answer).
  std::optional<Pose2> reference;
  // An attachment closer than this (layout units) to the anchor line is "on"
  // the line: the branch is then ambiguous.
  double side_margin = 1e-6;
  // Lengths that miss a triangle inequality by at most this (layout units) are
  // taken as a flat triangle (rounding of exactly collinear points); a larger
  // miss is kNoTriangle. Likewise a cable shorter than its height difference
  // by at most this is taken as vertical (no horizontal length).
  double triangle_tolerance = 1e-9;
};

// `readings` holds one reading per layout transducer (layout units); only the
// four of the topology are used. Eqs. 20-21, 46-47, 54-56.
ClosedFormSolution SolveFourTransducer(const Layout& layout, const ClosedFormTopology& topology,
                                       const Eigen::VectorXd& readings,
                                       const ClosedFormOptions& options = {});

// The three-transducer solution that excludes role `excluded` (0..3 for T1..T4,
// the paper's psi_1..psi_4): both branches, branch[0] with the sign +1 (a or b
// positive), branch[1] with -1.
struct ThreeTransducerSolution {
  std::array<ClosedFormSolution, 2> branch;
};
ThreeTransducerSolution SolveThreeTransducer(const Layout& layout,
                                             const ClosedFormTopology& topology,
                                             const Eigen::VectorXd& readings, int excluded,
                                             const ClosedFormOptions& options = {});

// The branch sign (+1 / -1) that three-transducer solution `excluded` must use
// to reproduce `pose`: a (excluded 2, 3) or b (excluded 0, 1) above, computed
// from the pose's attachment positions; 0 when the anchor is on the line
// through the attachments (both branches coincide there).
int ThreeTransducerBranchSign(const Layout& layout, const ClosedFormTopology& topology,
                              const Pose2& pose, int excluded);

struct ThreeTransducerTrackerOptions {
  // Number of newest tracked poses the prediction is fitted to (at 5 Hz, 15
  // is 3 s): more averages reading noise down, fewer follows sharper motion.
  int window = 15;
  // Degree of the polynomial in time fitted to them by least squares, capped
  // at (poses in the window - 1). 3 follows a smoothstep maneuver (SCENARIO.md)
  // exactly; a lower degree extrapolates a machine that slows to a stop next
  // to a flip line (the end of the crosscut) across it.
  int degree = 3;
  // Lengths that miss a triangle inequality by at most this (layout units)
  // give a flat triangle instead of kNoTriangle. Near a sign change the second
  // triangle is nearly flat and reading noise makes it infeasible, so the
  // default (any negative value) is 3 x the sum of the three used cables'
  // sigmas.
  double triangle_tolerance = -1.0;
};

// Follows each of the four three-transducer solutions through sign changes of
// a and b (eqs. 57-60): initialised on the branch that matches a known pose
// (the paper corroborates with the four-transducer solution), then at every
// sample keeps the branch nearest the predicted pose, which is the paper's
// "keeping track of both headings for each solution and choosing the
// appropriate sign". The prediction is a least-squares polynomial in time
// through the solution's last tracked poses (ThreeTransducerTrackerOptions).
// The paper's other rule, the sign of the angular velocity when nu or eta is
// near 0 or pi, needs an external rate and is not implemented.
class ThreeTransducerTracker {
 public:
  ThreeTransducerTracker(const Layout& layout, const ClosedFormTopology& topology,
                         const ThreeTransducerTrackerOptions& options = {});
  // Chooses the signs so that every solution matches `pose` at time t, and
  // restarts every track there.
  void Initialize(double t, const Pose2& pose);
  // The tracked solution excluding role `excluded`, for readings at time t
  // (increasing from call to call). The prediction is passed as the reference
  // pose, so the side condition is checked on it. Before Initialize, the first
  // usable answer on sign +1 (the paper's initial configuration) initialises
  // the tracker. A failed solve leaves the tracked state unchanged.
  //
  // `corroboration`, when given (e.g. the four-transducer or the robust
  // solution while all four cables are trusted), picks the branch instead of
  // the prediction: the paper's "three-transducer solutions track the
  // four-transducer solution". With reading noise the branches stay within
  // noise of each other for many samples around a sign change (the second
  // triangle is nearly flat there), so self-tracking alone can settle on the
  // mirror branch; corroborating whenever possible avoids that.
  ClosedFormSolution Update(double t, const Eigen::VectorXd& readings, int excluded,
                            const std::optional<Pose2>& corroboration = std::nullopt);
  // The current sign (+1 / -1) of solution `excluded`.
  int sign(int excluded) const { return sign_[excluded]; }

 private:
  struct Sample {
    double t = 0.0;
    Pose2 pose;  // heading unwrapped along the track
  };
  // The pose the tracker expects for solution `excluded` at time t.
  Pose2 Predict(int excluded, double t) const;

  Layout layout_;  // a copy: the tracker may outlive the caller's layout
  ClosedFormTopology topology_;
  ThreeTransducerTrackerOptions options_;
  std::array<int, 4> sign_ = {1, 1, 1, 1};
  std::array<std::vector<Sample>, 4> history_;  // oldest first, <= window
  bool initialized_ = false;
};

// True when both attachments of the topology are on the machine side of the
// anchor line at `pose`, by more than `margin`.
bool SideConditionHolds(const Layout& layout, const ClosedFormTopology& topology, const Pose2& pose,
                        double margin = 0.0);

}  // namespace wirepose

#endif  // WIREPOSE_ESTIMATOR_CLOSED_FORM_H_
