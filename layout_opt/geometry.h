// Geometry predicates of the layout design tool: is a cable inside the mine's
// free space, and does it clear the machine's body and keep-out boxes?
//
// Pillars run floor to roof, so whether a cable stays in free space is a 2-D
// question about its plan-view projection: the free space is a union of
// polygons (entry, crosscut, ...), and everything outside them is pillar. The
// body and the keep-out boxes (conveyor boom) are 3-D axis-aligned boxes in the
// machine frame: a cable that passes above a box, or only touches its surface
// (an attachment sits on the body's surface), is clear.
//
// Both predicates return a length, not a flag: the length of cable that is in
// a pillar or inside a box. It is zero exactly when the cable is clear and
// grows continuously with the intrusion, so a derivative-free optimiser can use
// it as an inequality constraint (length <= 0).
#ifndef WIREPOSE_LAYOUT_OPT_GEOMETRY_H_
#define WIREPOSE_LAYOUT_OPT_GEOMETRY_H_

#include <Eigen/Core>
#include <vector>

namespace wirepose {

// A simple polygon (either orientation), vertices in order, not repeated.
struct Polygon2 {
  std::vector<Eigen::Vector2d> vertices;
};

// An axis-aligned box [min, max].
struct Box3 {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

// True when p is inside the polygon or on its boundary (within `tolerance`).
bool PointInPolygon(const Eigen::Vector2d& p, const Polygon2& polygon, double tolerance = 1e-9);
// True when p is inside (or on the boundary of) any polygon of the union.
bool PointInFreeSpace(const Eigen::Vector2d& p, const std::vector<Polygon2>& free_space,
                      double tolerance = 1e-9);

// Length of the segment a-b that lies outside the union of the polygons
// (in a pillar). The segment is cut at every crossing with a polygon edge and
// each piece is classified by its midpoint.
double SegmentLengthOutside(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const std::vector<Polygon2>& free_space);

// Length of the 3-D segment a-b strictly inside the box (Liang-Barsky slab
// clipping). A segment that runs along a face or touches it is outside.
double SegmentLengthInsideBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Box3& box);

// The box grown by `margin` on every side.
Box3 InflateBox(const Box3& box, double margin);

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_GEOMETRY_H_
