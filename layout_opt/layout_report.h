// LayoutReportSvg: the picture that shows why a layout is good.
//
// One SVG file: for the initial (nominal) and the optimised layout, a plan
// view of the mine (entry, crosscut, pillars), the anchors, the machine and its
// attachments and cables at several poses of each maneuver, and a heat map of
// the pose score (error bound over target) along the maneuvers; below them a
// table of nominal vs optimised (bounds, guaranteed metric, constraints, the
// Monte Carlo figures when given, the positions).
#ifndef WIREPOSE_LAYOUT_OPT_LAYOUT_REPORT_H_
#define WIREPOSE_LAYOUT_OPT_LAYOUT_REPORT_H_

#include <string>

#include "layout_opt/layout_problem.h"
#include "layout_opt/layout_search.h"
#include "layout_opt/layout_verify.h"

namespace wirepose {

// `verify` may be null (no Monte Carlo rows).
std::string LayoutReportSvg(const LayoutProblem& problem, const LayoutSearchResult& result,
                            const VerifyResult* verify);

}  // namespace wirepose

#endif  // WIREPOSE_LAYOUT_OPT_LAYOUT_REPORT_H_
