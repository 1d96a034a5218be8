// wirepose_compare: scores an estimator's poses against truth, row by row
// (realdata/pose_comparison.h). Prints a report on stderr (counts by status,
// how many epochs were scored and the errors over them and over every epoch
// with a pose, in the layout's unit and cm, the not-ok share by status, each
// transducer out of the fit with when and why) and, as the last line on
// stdout, exactly
//   translation_rmse_cm=X heading_rmse_deg=Y epochs=N flagged_pct=Z
// (scripts parse it: errors over the scored epochs, flagged = alarm + invalid).
// Optionally writes the poses with the dataset's stamp column (--stamps,
// --out_poses) and an SVG of the trajectory and the errors (--svg), with the
// mine's free space from a layout problem file (--mine).
//
//   wirepose_compare --poses=P.csv --truth=T.csv [--layout=L.json [--consistency]]
//     [--mine=P.json] [--stamps=S.csv --out_poses=P_stamped.csv] [--svg=run.svg] [--title=...]
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include "apps/internal/app_init.h"
#include "common/file_util.h"
#include "estimator/layout.h"
#include "io/readings_csv.h"
#include "layout_opt/layout_problem.h"
#include "realdata/pose_comparison.h"
#include "realdata/pose_consistency.h"

DEFINE_string(poses, "", "poses CSV written by wirepose_estimate (FORMATS.md)");
DEFINE_string(truth, "", "truth CSV (t,x,y,heading_deg), one row per pose row");
DEFINE_string(layout, "",
              "optional layout JSON: the unit of the poses and truth (default m), for the report "
              "and the cm of the summary line");
DEFINE_string(stamps, "", "optional CSV t,stamp (wirepose_uwb_convert --stamps)");
DEFINE_string(out_poses, "", "with --stamps: output poses CSV with a `stamp` column");
DEFINE_string(svg, "", "optional output SVG: trajectory and errors against time");
DEFINE_string(title, "poses vs truth", "title of the SVG");
DEFINE_string(mine, "",
              "optional layout problem JSON (docs/LAYOUT.md) whose mine.free_space the SVG draws "
              "behind the trajectory (data/layout_problems/ic9254_reference.json is SCENARIO.md's "
              "entry and crosscut); its units must be the layout's");
DEFINE_double(time_tolerance_s, 1e-4, "largest pose/truth time difference of one epoch (s)");
DEFINE_bool(consistency, false,
            "with --layout: also report normalised errors, epochs beyond 5 sigma and beyond "
            "the protection levels, as reported and with the layout's calibration covariance "
            "added (realdata/pose_consistency.h), on stderr");

namespace {

int Fail(const std::string& message) {
  std::fprintf(stderr, "wirepose_compare: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  if (!wirepose::apps::InitApp("wirepose_compare",
                               "scores poses against truth\n"
                               "  wirepose_compare --poses=P.csv --truth=T.csv [--layout=L.json] "
                               "[--stamps=S.csv --out_poses=OUT.csv] [--svg=F.svg]",
                               &argc, &argv, &exit_code))
    return exit_code;
  if (FLAGS_poses.empty() || FLAGS_truth.empty()) {
    return Fail("--poses and --truth are required (see --help)");
  }
  if (FLAGS_stamps.empty() != FLAGS_out_poses.empty()) {
    return Fail("--stamps and --out_poses go together");
  }
  wirepose::PoseComparisonOptions options;
  options.time_tolerance_s = FLAGS_time_tolerance_s;
  wirepose::Status s;
  wirepose::ComparisonSvgOptions svg_options;
  wirepose::Layout layout;
  if (!FLAGS_layout.empty()) {
    if (!(s = wirepose::LoadLayout(FLAGS_layout, &layout)).ok()) return Fail(s.message());
    options.meters_per_unit = wirepose::MetersPerUnit(layout.units);
    options.unit = wirepose::LengthUnitName(layout.units);
  } else if (FLAGS_consistency) {
    return Fail("--consistency needs --layout=L.json");
  }
  if (!FLAGS_mine.empty()) {
    wirepose::LayoutProblem problem;
    if (!(s = wirepose::LoadLayoutProblem(FLAGS_mine, &problem)).ok()) return Fail(s.message());
    if (wirepose::MetersPerUnit(problem.units) != options.meters_per_unit) {
      return Fail("--mine=" + FLAGS_mine + " is in " + wirepose::LengthUnitName(problem.units) +
                  " but the poses are in " + options.unit +
                  (FLAGS_layout.empty() ? " (no --layout: m assumed)" : ""));
    }
    for (const wirepose::Polygon2& polygon : problem.free_space)
      svg_options.free_space.push_back(polygon.vertices);
  }
  wirepose::CsvTable poses, truth;
  if (!(s = wirepose::ReadCsvTable(FLAGS_poses, &poses)).ok()) return Fail(s.message());
  if (!(s = wirepose::ReadCsvTable(FLAGS_truth, &truth)).ok()) return Fail(s.message());
  wirepose::PoseComparison comparison;
  s = wirepose::ComparePoses(poses, truth, options, &comparison);
  if (!s.ok()) return Fail(s.message());

  std::string stamped;
  if (!FLAGS_stamps.empty()) {
    wirepose::CsvTable stamps;
    if (!(s = wirepose::ReadCsvTable(FLAGS_stamps, &stamps)).ok()) return Fail(s.message());
    s = wirepose::PosesWithStamps(poses, stamps, FLAGS_time_tolerance_s, &stamped);
    if (!s.ok()) return Fail(s.message());
  }
  // Every output is written to a temporary first and committed at the end.
  wirepose::AtomicOutputFile out_poses, svg;
  if (!FLAGS_out_poses.empty() &&
      (!(s = out_poses.Open(FLAGS_out_poses)).ok() || !(s = out_poses.Write(stamped)).ok())) {
    return Fail(s.message());
  }
  if (!FLAGS_svg.empty() &&
      (!(s = svg.Open(FLAGS_svg)).ok() ||
       !(s = svg.Write(wirepose::ComparisonSvg(comparison, FLAGS_title, svg_options))).ok())) {
    return Fail(s.message());
  }
  if ((!FLAGS_out_poses.empty() && !(s = out_poses.Commit()).ok()) ||
      (!FLAGS_svg.empty() && !(s = svg.Commit()).ok())) {
    return Fail(s.message());
  }
  std::string consistency;
  if (FLAGS_consistency) {
    wirepose::PoseConsistency c;
    s = wirepose::ComputePoseConsistency(comparison, poses, layout, {}, &c);
    if (!s.ok()) return Fail(s.message());
    consistency = wirepose::PoseConsistencyReport(c);
  }
  std::cerr << wirepose::ComparisonReport(comparison) << consistency;
  std::cout << wirepose::ComparisonSummaryLine(comparison) << std::endl;
  return 0;
}
