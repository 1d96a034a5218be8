#include "layout_opt/geometry.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wirepose {
namespace {

Polygon2 Rect(double x0, double y0, double x1, double y1) {
  return Polygon2{{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}};
}

// SCENARIO.md: entry |y| <= 10 from x = -20; crosscut 30 <= x <= 50, y >= 10.
std::vector<Polygon2> Mine() { return {Rect(-20, -10, 90, 10), Rect(30, 10, 50, 45)}; }

TEST(Geometry, PointInPolygonInsideOutsideAndBoundary) {
  const Polygon2 square = Rect(0, 0, 2, 2);
  EXPECT_TRUE(PointInPolygon({1, 1}, square));
  EXPECT_TRUE(PointInPolygon({2, 1}, square));  // on an edge
  EXPECT_TRUE(PointInPolygon({0, 0}, square));  // a vertex
  EXPECT_FALSE(PointInPolygon({2.001, 1}, square));
  EXPECT_FALSE(PointInPolygon({-1, -1}, square));
  // A non-convex L: the notch (1.5, 1.5) is outside.
  const Polygon2 ell{{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}};
  EXPECT_TRUE(PointInPolygon({0.5, 1.5}, ell));
  EXPECT_TRUE(PointInPolygon({1.5, 0.5}, ell));
  EXPECT_FALSE(PointInPolygon({1.5, 1.5}, ell));
}

TEST(Geometry, SegmentInsideEntryHasNothingOutside) {
  EXPECT_DOUBLE_EQ(SegmentLengthOutside({0, -4}, {50, 4}, Mine()), 0.0);
  // Along the rib itself (boundary counts as free space).
  EXPECT_DOUBLE_EQ(SegmentLengthOutside({-20, 10}, {30, 10}, Mine()), 0.0);
  // From the entry into the crosscut through its mouth.
  EXPECT_DOUBLE_EQ(SegmentLengthOutside({40, 0}, {40, 30}, Mine()), 0.0);
}

TEST(Geometry, SegmentThroughPillarMeasured) {
  // x = 20 runs into the pillar left of the entry from y = 10 to y = 20.
  EXPECT_NEAR(SegmentLengthOutside({20, 0}, {20, 20}, Mine()), 10.0, 1e-12);
  // (10, 4) -> (40, 16): y = 10 at (25, 10); the pillar ends at the crosscut's
  // rib x = 30, (30, 12). Hand: |(5, 2)| = sqrt(29).
  EXPECT_NEAR(SegmentLengthOutside({10, 4}, {40, 16}, Mine()), std::sqrt(29.0), 1e-12);
  // (24, 4) -> (40, 16) crosses y = 10 at x = 32, inside the crosscut's mouth.
  EXPECT_NEAR(SegmentLengthOutside({24, 4}, {40, 16}, Mine()), 0.0, 1e-12);
  // Wholly in the pillar right of the entry.
  EXPECT_NEAR(SegmentLengthOutside({0, -12}, {3, -16}, Mine()), 5.0, 1e-12);
}

TEST(Geometry, SegmentInsideBoxByHand) {
  const Box3 unit{{0, 0, 0}, {1, 1, 1}};
  EXPECT_NEAR(SegmentLengthInsideBox({-1, 0.5, 0.5}, {2, 0.5, 0.5}, unit), 1.0, 1e-12);
  EXPECT_NEAR(SegmentLengthInsideBox({0.5, 0.5, 0.5}, {0.5, 0.5, 3}, unit), 0.5, 1e-12);
  EXPECT_NEAR(SegmentLengthInsideBox({-1, -1, -1}, {2, 2, 2}, unit), std::sqrt(3.0), 1e-12);
  // Above the box, and lying on its top face: clear.
  EXPECT_DOUBLE_EQ(SegmentLengthInsideBox({-1, 0.5, 1.5}, {2, 0.5, 1.5}, unit), 0.0);
  EXPECT_DOUBLE_EQ(SegmentLengthInsideBox({-1, 0.5, 1.0}, {2, 0.5, 1.0}, unit), 0.0);
  // Ending on the surface from outside (an attachment on the body): clear.
  EXPECT_DOUBLE_EQ(SegmentLengthInsideBox({0.5, 0.5, 3}, {0.5, 0.5, 1}, unit), 0.0);
  // Missing it to the side.
  EXPECT_DOUBLE_EQ(SegmentLengthInsideBox({-1, 2, 0.5}, {2, 2, 0.5}, unit), 0.0);
}

TEST(Geometry, CableAboveBoomIsClearBelowIsNot) {
  // SCENARIO.md boom, machine frame.
  const Box3 boom{{-10, -1.5, 0}, {0, 1.5, 3.5}};
  // The nominal T1 at the advance start, in the machine frame: anchor A1 at
  // (-10, -4, 4), attachment M9 at (0, 4, 3.5): over the boom at z > 3.6.
  EXPECT_DOUBLE_EQ(SegmentLengthInsideBox({-10, -4, 4}, {0, 4, 3.5}, boom), 0.0);
  // The same cable at z = 3 passes through it for |y| <= 1.5, i.e. for
  // t in [2.5/8, 5.5/8] of |(10, 8, 0)|.
  EXPECT_NEAR(SegmentLengthInsideBox({-10, -4, 3}, {0, 4, 3}, boom), (3.0 / 8.0) * std::sqrt(164.0),
              1e-12);
  // Grown by 0.25 the boom reaches z = 3.75 and catches the first cable where
  // z < 3.75 and |y| <= 1.75, i.e. t in [0.5, 5.75/8].
  EXPECT_NEAR(SegmentLengthInsideBox({-10, -4, 4}, {0, 4, 3.5}, InflateBox(boom, 0.25)),
              (5.75 / 8.0 - 0.5) * std::sqrt(164.25), 1e-12);
}

}  // namespace
}  // namespace wirepose
