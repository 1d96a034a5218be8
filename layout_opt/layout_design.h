// LayoutDesign: the optimiser's view of a layout problem.
//
// Every anchor and attachment coordinate whose region is not pinned
// (min < max, layout_problem.h PointRegion) is one design variable, bounded by
// its region; pinned coordinates (a rib's y, the roof's z, the body's top z)
// keep their fixed value. ToLayout rebuilds the layout file's contents from a
// design vector; Initial() is the problem's starting (nominal) layout.
#ifndef WIREPOSE_LAYOUT_OPT_LAYOUT_DESIGN_H_
#define WIREPOSE_LAYOUT_OPT_LAYOUT_DESIGN_H_

#include <string>
#include <vector>

#include "estimator/layout.h"
#include "layout_opt/layout_problem.h"

namespace wirepose {

class LayoutDesign {
 public:
  explicit LayoutDesign(const LayoutProblem& problem);

  int num_variables() const { return static_cast<int>(lower_.size()); }
  const std::vector<double>& lower() const { return lower_; }
  const std::vector<double>& upper() const { return upper_; }
  // The problem's initial positions.
  std::vector<double> Initial() const;
  // "A1.x", "M9.y", ... one per variable.
  const std::vector<std::string>& names() const { return names_; }

  Layout ToLayout(const double* x, const std::string& name) const;
  Layout ToLayout(const std::vector<double>& x, const std::string& name) const {
    return ToLayout(x.data(), name);
  }

 private:
  struct Slot {
    bool anchor;  // else attachment
    int point;
    int axis;
  };
  const LayoutProblem& problem_;
  std::vector<Slot> slots_;
  std::vector<double> lower_, upper_;
  std::vector<std::string> names_;
};

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_LAYOUT_DESIGN_H_
