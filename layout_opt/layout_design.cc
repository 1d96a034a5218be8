#include "layout_opt/layout_design.h"

namespace wirepose {

LayoutDesign::LayoutDesign(const LayoutProblem& problem) : problem_(problem) {
  static const char* kAxis[3] = {"x", "y", "z"};
  for (int which = 0; which < 2; ++which) {
    const auto& points = which == 0 ? problem.anchors : problem.attachments;
    for (int i = 0; i < static_cast<int>(points.size()); ++i)
      for (int axis = 0; axis < 3; ++axis) {
        const double lo = points[i].region.min[axis], hi = points[i].region.max[axis];
        if (!(hi > lo)) continue;
        slots_.push_back({which == 0, i, axis});
        lower_.push_back(lo);
        upper_.push_back(hi);
        names_.push_back(points[i].id + "." + kAxis[axis]);
      }
  }
}

std::vector<double> LayoutDesign::Initial() const {
  std::vector<double> x;
  for (const Slot& s : slots_) {
    const auto& points = s.anchor ? problem_.anchors : problem_.attachments;
    x.push_back(points[s.point].initial[s.axis]);
  }
  return x;
}

Layout LayoutDesign::ToLayout(const double* x, const std::string& name) const {
  std::vector<Eigen::Vector3d> a, m;
  // Pinned coordinates: the region's (single) value; free ones start there too.
  for (const auto& p : problem_.anchors) a.push_back(p.region.min);
  for (const auto& p : problem_.attachments) m.push_back(p.region.min);
  for (size_t k = 0; k < slots_.size(); ++k) {
    const Slot& s = slots_[k];
    (s.anchor ? a : m)[s.point][s.axis] = x[k];
  }
  return MakeLayout(problem_, a, m, name);
}

}  // namespace wirepose
