#include "layout_opt/geometry.h"

#include <algorithm>
#include <cmath>

namespace wirepose {
namespace {

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

double PointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                            const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

bool PointInPolygon(const Eigen::Vector2d& p, const Polygon2& polygon, double tolerance) {
  const auto& v = polygon.vertices;
  const int n = static_cast<int>(v.size());
  if (n < 3) return false;
  for (int i = 0; i < n; ++i) {
    if (PointSegmentDistance(p, v[i], v[(i + 1) % n]) <= tolerance) return true;
  }
  // Crossing number (even-odd rule).
  bool inside = false;
  for (int i = 0, j = n - 1; i < n; j = i++) {
    if ((v[i].y() > p.y()) != (v[j].y() > p.y())) {
      const double x_cross =
          v[j].x() + (p.y() - v[j].y()) * (v[i].x() - v[j].x()) / (v[i].y() - v[j].y());
      if (p.x() < x_cross) inside = !inside;
    }
  }
  return inside;
}

bool PointInFreeSpace(const Eigen::Vector2d& p, const std::vector<Polygon2>& free_space,
                      double tolerance) {
  for (const Polygon2& polygon : free_space) {
    if (PointInPolygon(p, polygon, tolerance)) return true;
  }
  return false;
}

double SegmentLengthOutside(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const std::vector<Polygon2>& free_space) {
  const Eigen::Vector2d d = b - a;
  const double length = d.norm();
  if (!(length > 0)) return 0.0;  // a point has no length outside
  // Parameters t in (0, 1) where the segment crosses a polygon edge.
  std::vector<double> cuts = {0.0, 1.0};
  for (const Polygon2& polygon : free_space) {
    const auto& v = polygon.vertices;
    const int n = static_cast<int>(v.size());
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d& p = v[i];
      const Eigen::Vector2d e = v[(i + 1) % n] - p;
      const double denom = Cross(d, e);
      if (std::abs(denom) < 1e-15) continue;  // parallel: no single crossing
      const double t = Cross(p - a, e) / denom;
      const double u = Cross(p - a, d) / denom;
      if (t > 0 && t < 1 && u >= -1e-12 && u <= 1 + 1e-12) cuts.push_back(t);
    }
  }
  std::sort(cuts.begin(), cuts.end());
  double outside = 0.0;
  for (size_t k = 0; k + 1 < cuts.size(); ++k) {
    const double dt = cuts[k + 1] - cuts[k];
    if (dt <= 1e-12) continue;
    const Eigen::Vector2d mid = a + 0.5 * (cuts[k] + cuts[k + 1]) * d;
    if (!PointInFreeSpace(mid, free_space)) outside += dt * length;
  }
  return outside;
}

double SegmentLengthInsideBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Box3& box) {
  const Eigen::Vector3d d = b - a;
  double t0 = 0.0, t1 = 1.0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-15) {
      // Parallel to this slab: inside only if strictly between its faces.
      if (!(a[k] > box.min[k] && a[k] < box.max[k])) return 0.0;
      continue;
    }
    double ta = (box.min[k] - a[k]) / d[k];
    double tb = (box.max[k] - a[k]) / d[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t1 <= t0) return 0.0;
  }
  return (t1 - t0) * d.norm();
}

Box3 InflateBox(const Box3& box, double margin) {
  Box3 out = box;
  out.min.array() -= margin;
  out.max.array() += margin;
  return out;
}

}  // namespace wirepose
