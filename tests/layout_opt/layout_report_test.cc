// The layout report's picture, checked by its structure (common/svg.h
// estimates of the text boxes), not by pixels: every text inside the picture,
// no two texts overlapping, every anchor and every attachment labelled in both
// panels, the mine's free space drawn, headings marked.
#include "layout_opt/layout_report.h"

#include <gtest/gtest.h>

#include <string>

#include "layout_opt/layout_objective.h"
#include "tests/common/svg_inspect.h"

namespace wirepose {
namespace {

using testing_svg::Count;
using testing_svg::OverlappingTexts;
using testing_svg::Texts;
using testing_svg::TextsOutside;

LayoutProblem Load(const std::string& name) {
  LayoutProblem p;
  const Status s =
      LoadLayoutProblem(std::string(WIREPOSE_SOURCE_DIR) + "/data/layout_problems/" + name, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// A result as SearchLayout returns it, without the search: the initial layout
// and a hand-placed one (anchors on the ribs, attachments at the body's sides:
// docs/LAYOUT.md's optimum, rounded), scored on a dense grid.
LayoutSearchResult HandResult(const LayoutProblem& problem) {
  LayoutSearchResult r;
  r.initial_layout = InitialLayout(problem);
  std::vector<Eigen::Vector3d> anchors, attachments;
  const double ay[] = {10, -10, 0, 5};
  for (size_t i = 0; i < problem.anchors.size(); ++i) anchors.emplace_back(8, ay[i % 4], 5.5);
  const double my[] = {-5.5, 5.5, 0};
  for (size_t i = 0; i < problem.attachments.size(); ++i)
    attachments.emplace_back(0.2 + 5 * i, my[i % 3], 3.5);
  r.layout = MakeLayout(problem, anchors, attachments, problem.name + "-hand");
  r.dense_poses = SamplePoses(problem, 60);
  const LayoutEvaluator evaluator(problem);
  r.initial_dense = evaluator.Evaluate(r.initial_layout, r.dense_poses, true);
  r.dense = evaluator.Evaluate(r.layout, r.dense_poses, true);
  r.evaluations = 1;
  return r;
}

void ExpectReadablePicture(const std::string& problem_file) {
  const LayoutProblem problem = Load(problem_file);
  const LayoutSearchResult result = HandResult(problem);
  const std::string svg = LayoutReportSvg(problem, result, nullptr);
  const std::vector<std::string> outside = TextsOutside(svg);
  EXPECT_TRUE(outside.empty()) << problem_file << ": " << outside.size()
                               << " texts outside the picture, first " << outside[0];
  const std::vector<std::string> overlaps = OverlappingTexts(svg);
  EXPECT_TRUE(overlaps.empty()) << problem_file << ": " << overlaps.size()
                                << " overlapping texts, first " << overlaps[0];
  // Labels: each anchor (with its position) and each attachment, in both
  // panels; attachments at the end of every maneuver.
  int anchor_labels = 0, attachment_labels = 0;
  for (const auto& t : Texts(svg)) {
    for (const Anchor& a : result.layout.anchors)
      if (t.text.rfind(a.id + " (", 0) == 0) ++anchor_labels;
    for (const Attachment& m : result.layout.attachments)
      if (t.text == m.id) ++attachment_labels;
  }
  EXPECT_EQ(anchor_labels, 2 * static_cast<int>(problem.anchors.size())) << problem_file;
  EXPECT_EQ(attachment_labels,
            2 * static_cast<int>(problem.attachments.size() * problem.maneuvers.size()))
      << problem_file;
  // The free space (one polygon per free-space polygon and panel), axes in
  // the problem's unit, heading arrows (one per shown pose: 4 per maneuver).
  EXPECT_GE(Count(svg, "fill=\"#f4f1ea\""), 2 * static_cast<int>(problem.free_space.size()));
  EXPECT_EQ(Count(svg, ">x (ft)</text>"), 2);
  EXPECT_EQ(Count(svg, "stroke=\"#222\""), 2 * 4 * static_cast<int>(problem.maneuvers.size()));
}

TEST(LayoutReport, ReferenceProblemPictureIsReadable) {
  ExpectReadablePicture("ic9254_reference.json");
}

TEST(LayoutReport, SixTransducerPictureIsReadable) {
  ExpectReadablePicture("ic9254_reference_6t.json");
}

}  // namespace
}  // namespace wirepose
