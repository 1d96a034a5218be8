#include "layout_opt/layout_report.h"

#include <algorithm>
#include <cmath>

#include "common/svg.h"
#include "common/text_format.h"
#include "estimator/cable_model.h"

namespace wirepose {
namespace {

constexpr double kMargin = 20;
constexpr double kLeft = 70;  // room for the y axis
constexpr double kPanelWidth = 860;
const char kPillar[] = "#8c7a66";
const char kFree[] = "#f4f1ea";
const char kCable[] = "#1f5fa8";
const char kAnchor[] = "#d62728";

// Score (bound / target) to colour: green at 0, yellow at 1 (on target), red at >= 2.
std::string ScoreColour(double score) {
  const double s = std::clamp(score, 0.0, 2.0);
  int r, g;
  if (s <= 1.0) {
    r = static_cast<int>(255 * s);
    g = 200;
  } else {
    r = 255;
    g = static_cast<int>(200 * (2.0 - s));
  }
  static const char* hex = "0123456789abcdef";
  std::string c = "#";
  for (int v : {r, g, 0x30}) {
    c += hex[(v >> 4) & 15];
    c += hex[v & 15];
  }
  return c;
}

std::vector<SvgPoint> BoxOutline(const Box3& box, const Pose2& pose, const SvgScale& x,
                                 const SvgScale& y) {
  std::vector<SvgPoint> out;
  const Eigen::Vector2d c[4] = {{box.min.x(), box.min.y()},
                                {box.max.x(), box.min.y()},
                                {box.max.x(), box.max.y()},
                                {box.min.x(), box.max.y()}};
  for (const auto& p : c) {
    const Eigen::Vector2d q = pose.TransformToLocal(p);
    out.push_back({x(q.x()), y(q.y())});
  }
  return out;
}

std::string Xyz(const Eigen::Vector3d& p, int decimals) {
  return "(" + FixedOrNa(p.x(), decimals) + ", " + FixedOrNa(p.y(), decimals) + ", " +
         FixedOrNa(p.z(), decimals) + ")";
}

// One plan view: pillars, free space, the machine with cables at a few poses
// of each maneuver, the score along the maneuvers, anchors and attachments
// with labels that do not collide.
void Panel(SvgDocument& svg, const LayoutProblem& problem, const SvgScale& x, const SvgScale& y,
           const std::string& title, const Layout& layout, const std::vector<PoseSample>& poses,
           const LayoutEvaluation& eval) {
  const std::string unit = LengthUnitName(problem.units);
  const SvgRect box{x.px_lo, y.px_hi, x.px_hi - x.px_lo, y.px_lo - y.px_hi};
  const std::string clip = svg.ClipRect(box);
  svg.BeginGroup(clip);
  svg.Rect(box, SvgStyle::Filled(kPillar));
  for (const Polygon2& poly : problem.free_space) {
    std::vector<SvgPoint> pts;
    for (const auto& v : poly.vertices) pts.push_back({x(v.x()), y(v.y())});
    svg.Polygon(pts, SvgStyle::Filled(kFree));
    pts.push_back(pts.front());
    svg.Polyline(pts, SvgStyle::Line("#5a4a3a", 1));
  }
  // Machine, heading, cables and attachments at a few poses of each maneuver.
  const int kShown = 4;
  std::vector<SvgRect> marks;
  for (const ManeuverPath& path : problem.maneuvers) {
    for (double t : path.EvenTimes(kShown)) {
      const Pose2 pose = path.PoseAt(t);
      svg.Polygon(BoxOutline(problem.body_machine, pose, x, y),
                  SvgStyle::Line("#444", 0.8).WithDash("3,2"));
      for (const Box3& ko : problem.keep_out_machine)
        svg.Polygon(BoxOutline(ko, pose, x, y), SvgStyle::Line("#a33", 0.8).WithDash("2,2"));
      // Heading: an arrow from the machine origin along its x axis, a third
      // of the body long.
      const double reach = std::max(1e-6, problem.body_machine.max.x() / 3);
      const Eigen::Vector2d tip = pose.TransformToLocal(Eigen::Vector2d(reach, 0));
      svg.Arrow(x(pose.x), y(pose.y), x(tip.x()), y(tip.y()), 6, SvgStyle::Line("#222", 1));
      for (int k = 0; k < layout.num_transducers(); ++k) {
        const Eigen::Vector3d a = layout.AnchorOf(k);
        const Eigen::Vector3d b = AttachmentInLocal(layout.AttachmentOf(k), pose);
        svg.Line(x(a.x()), y(a.y()), x(b.x()), y(b.y()),
                 SvgStyle::Line(kCable, 0.7).WithOpacity(0.7));
      }
      for (const Attachment& at : layout.attachments) {
        const Eigen::Vector3d b = AttachmentInLocal(at.xyz_machine, pose);
        svg.Rect(x(b.x()) - 2.5, y(b.y()) - 2.5, 5, 5, SvgStyle::Filled(kCable));
        marks.push_back({x(b.x()) - 3, y(b.y()) - 3, 6, 6});
      }
    }
  }
  // Score along the maneuvers (machine-frame origin).
  for (size_t k = 0; k < poses.size() && k < eval.scores.size(); k += 2) {
    svg.Circle(x(poses[k].pose.x), y(poses[k].pose.y), 2.2,
               SvgStyle::Filled(ScoreColour(eval.scores[k].score)));
  }
  for (const Anchor& a : layout.anchors) {
    svg.Circle(x(a.xyz_local.x()), y(a.xyz_local.y()), 5,
               SvgStyle::Line("black", 1).WithFill(kAnchor));
    marks.push_back({x(a.xyz_local.x()) - 6, y(a.xyz_local.y()) - 6, 12, 12});
  }
  svg.EndGroup();
  svg.Rect(box, SvgStyle::Line("#5a4a3a", 1));

  // Labels: the title, then anchors (id and position), then each attachment
  // at the last shown pose of every maneuver, placed clear of each other and
  // of the marks.
  SvgLabelPlacer placer(box.Grown(-2));
  const SvgTextStyle title_style = SvgTextStyle(14).Bold().Halo();
  const SvgRect title_box = EstimateTextBox(box.x + 6, box.y + 18, title, title_style);
  svg.Text(box.x + 6, box.y + 18, title, title_style);
  placer.AddObstacle(title_box.Grown(2));
  for (const SvgRect& m : marks) placer.AddObstacle(m);
  auto label = [&](double px, double py, const std::string& text) {
    const SvgLabelPlacer::Placement p = placer.Place(px, py, text, SvgTextStyle(11).Halo(), 7);
    svg.Text(p.x, p.y, text, p.style);
  };
  for (const Anchor& a : layout.anchors)
    label(x(a.xyz_local.x()), y(a.xyz_local.y()), a.id + " " + Xyz(a.xyz_local, 2));
  for (const ManeuverPath& path : problem.maneuvers) {
    const Pose2 pose = path.PoseAt(path.duration());
    for (const Attachment& at : layout.attachments) {
      const Eigen::Vector3d b = AttachmentInLocal(at.xyz_machine, pose);
      label(x(b.x()), y(b.y()), at.id);
    }
  }
  (void)unit;
}

// A table row: three cells.
struct Row {
  std::string a, b, c;
  bool bold = false;
};

}  // namespace

std::string LayoutReportSvg(const LayoutProblem& problem, const LayoutSearchResult& result,
                            const VerifyResult* verify) {
  const std::string unit = LengthUnitName(problem.units);
  std::vector<Row> rows;
  auto row = [&](const std::string& a, const std::string& b, const std::string& c,
                 bool bold = false) {
    rows.push_back({a, b, c, bold});
  };
  const LayoutEvaluation& n = result.initial_dense;
  const LayoutEvaluation& o = result.dense;
  row("dense grid (" + std::to_string(result.dense_poses.size()) + " poses)", "nominal",
      "optimised", true);
  row("worst position bound 2 sigma (" + unit + ")", Fmt("%.4f", n.worst_position),
      Fmt("%.4f", o.worst_position));
  row("worst heading bound 2 sigma (deg)", Fmt("%.3f", RadToDeg(n.worst_heading_rad)),
      Fmt("%.3f", RadToDeg(o.worst_heading_rad)));
  row("worst score (bound / target, targets " + Fmt("%.3g", problem.objective.target_position) +
          " " + unit + ", " + Fmt("%.3g", problem.objective.target_heading_deg) + " deg)",
      Fmt("%.3f", n.worst_score), Fmt("%.3f", o.worst_score));
  row("guaranteed position, |e| <= " + Fmt("%.4g", problem.transducer.accuracy) + " (" + unit + ")",
      Fmt("%.4f", n.worst_guaranteed_position), Fmt("%.4f", o.worst_guaranteed_position));
  row("guaranteed heading (deg)", Fmt("%.3f", RadToDeg(n.worst_guaranteed_heading_rad)),
      Fmt("%.3f", RadToDeg(o.worst_guaranteed_heading_rad)));
  if (problem.objective.fault_target > 0)
    row("largest minimal detectable fault (" + unit + ")",
        Fmt("%.4f", n.worst_min_detectable_fault), Fmt("%.4f", o.worst_min_detectable_fault));
  row("constraints violated (tolerance 1e-6)", n.constraints.Describe(1e-6),
      o.constraints.Describe(1e-6));
  if (verify != nullptr && verify->status.ok()) {
    row("Monte Carlo (optimised, " + std::to_string(verify->poses) + " poses at 5 Hz)", "predicted",
        "measured", true);
    row("worst 2-sigma position, Gauss-Newton fit (" + unit + ")",
        Fmt("%.4f", verify->predicted_position_2sigma),
        Fmt("%.4f", verify->gauss_newton.mc_position_2sigma) + " (mean ratio " +
            Fmt("%.3f", verify->gauss_newton.mc_mean_ratio_position) + ")");
    row("worst 2-sigma heading, Gauss-Newton fit (deg)",
        Fmt("%.3f", RadToDeg(verify->predicted_heading_2sigma_rad)),
        Fmt("%.3f", RadToDeg(verify->gauss_newton.mc_heading_2sigma_rad)) + " (mean ratio " +
            Fmt("%.3f", verify->gauss_newton.mc_mean_ratio_heading) + ")");
    row("error-box vertices, position / heading",
        Fmt("%.4f", verify->predicted_guaranteed_position) + " / " +
            Fmt("%.3f", RadToDeg(verify->predicted_guaranteed_heading_rad)),
        Fmt("%.4f", verify->gauss_newton.vertex_position) + " / " +
            Fmt("%.3f", RadToDeg(verify->gauss_newton.vertex_heading_rad)));
    if (verify->estimator_run) {
      row("PoseEstimator 2-sigma position / heading",
          Fmt("%.4f", verify->predicted_position_2sigma) + " / " +
              Fmt("%.3f", RadToDeg(verify->predicted_heading_2sigma_rad)),
          Fmt("%.4f", verify->estimator.mc_position_2sigma) + " / " +
              Fmt("%.3f", RadToDeg(verify->estimator.mc_heading_2sigma_rad)));
      row("PoseEstimator vertices, position / heading (non-ok samples)",
          Fmt("%.4f", verify->predicted_guaranteed_position) + " / " +
              Fmt("%.3f", RadToDeg(verify->predicted_guaranteed_heading_rad)),
          Fmt("%.4f", verify->estimator.vertex_position) + " / " +
              Fmt("%.3f", RadToDeg(verify->estimator.vertex_heading_rad)) + " (" +
              std::to_string(verify->estimator.non_ok) + " of " +
              std::to_string(verify->estimator.samples) + ")");
    }
  }
  row("positions", "nominal", "optimised", true);
  auto xyz = [](const Eigen::Vector3d& p) {
    return "(" + Fmt("%.3f", p.x()) + ", " + Fmt("%.3f", p.y()) + ", " + Fmt("%.3f", p.z()) + ")";
  };
  for (size_t i = 0; i < result.layout.anchors.size(); ++i)
    row("anchor " + result.layout.anchors[i].id + " (local)",
        xyz(result.initial_layout.anchors[i].xyz_local), xyz(result.layout.anchors[i].xyz_local));
  for (size_t i = 0; i < result.layout.attachments.size(); ++i)
    row("attachment " + result.layout.attachments[i].id + " (machine)",
        xyz(result.initial_layout.attachments[i].xyz_machine),
        xyz(result.layout.attachments[i].xyz_machine));
  row("search: " + std::to_string(result.evaluations) + " evaluations, " +
          Fmt("%.1f", result.seconds) + " s, " + std::to_string(result.refinement_rounds) +
          " dense-grid rounds",
      "", "");

  // Extent: the free space's bounding box.
  double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
  for (const Polygon2& poly : problem.free_space)
    for (const auto& p : poly.vertices) {
      min_x = std::min(min_x, p.x());
      max_x = std::max(max_x, p.x());
      min_y = std::min(min_y, p.y());
      max_y = std::max(max_y, p.y());
    }
  // A margin so that marks on a rib or the face stay whole.
  const double pad = 0.02 * std::max(max_x - min_x, max_y - min_y);
  min_x -= pad, max_x += pad, min_y -= pad, max_y += pad;
  const double scale = kPanelWidth / std::max(1e-9, max_x - min_x);
  const double panel_h = (max_y - min_y) * scale;

  // Table columns sized to their widest cell.
  const double table_font = 13, row_h = 22;
  double w0 = 0, w1 = 0, w2 = 0;
  for (const Row& r : rows) {
    w0 = std::max(w0, EstimateTextWidth(r.a, table_font));
    w1 = std::max(w1, EstimateTextWidth(r.b, table_font));
    w2 = std::max(w2, EstimateTextWidth(r.c, table_font));
  }
  const double c0 = kMargin, c1 = c0 + w0 + 24, c2 = c1 + w1 + 24;
  const double width = std::max(kLeft + kPanelWidth + kMargin, c2 + w2 + kMargin);

  const std::vector<std::string> intro = WrapText(
      "Plan view, x along the entry, y to the left, in " + unit +
          ". Brown: pillars (solid coal); light: free space. Blue: cables and attachments "
          "(squares) at 4 poses per maneuver; dashed outlines: the body (black) and keep-out "
          "boxes (red); arrows: the machine's heading. Dots: the machine origin along the "
          "maneuvers, coloured by score = max(bound / target): green 0, yellow 1 (on target), "
          "red 2 or more. Red circles: anchors, labelled with their position (x, y, z).",
      width - 2 * kMargin, 12);
  const double intro_top = 48;
  const double header = intro_top + 16.0 * intro.size() + 8;
  const double axis_room = 40;
  const double panel1_top = header, panel2_top = panel1_top + panel_h + axis_room + 14;
  const double table_top = panel2_top + panel_h + axis_room + 30;
  const double height = table_top + row_h * rows.size() + kMargin;

  SvgDocument svg(width, height);
  svg.Text(kMargin, 28, "Layout design: " + problem.name, SvgTextStyle(18).Bold());
  svg.TextLines(kMargin, intro_top, intro, SvgTextStyle(12), 16);
  const SvgScale x{min_x, max_x, kLeft, kLeft + kPanelWidth};
  const std::vector<double> tx = NiceTicks(min_x, max_x, 12);
  const std::vector<double> ty = NiceTicks(min_y, max_y, 6);
  for (int panel = 0; panel < 2; ++panel) {
    const double top = panel == 0 ? panel1_top : panel2_top;
    const SvgScale y{min_y, max_y, top + panel_h, top};
    if (panel == 0) {
      Panel(svg, problem, x, y,
            "Nominal (initial): worst score " + Fmt("%.3f", result.initial_dense.worst_score),
            result.initial_layout, result.dense_poses, result.initial_dense);
    } else {
      Panel(svg, problem, x, y, "Optimised: worst score " + Fmt("%.3f", result.dense.worst_score),
            result.layout, result.dense_poses, result.dense);
    }
    svg.BottomAxis(x, top + panel_h, tx, "x (" + unit + ")");
    svg.LeftAxis(y, kLeft, ty, "y (" + unit + ")");
  }

  double ty_row = table_top;
  for (const Row& r : rows) {
    SvgTextStyle st(table_font);
    if (r.bold) st = st.Bold();
    svg.Text(c0, ty_row, r.a, st);
    svg.Text(c1, ty_row, r.b, st);
    svg.Text(c2, ty_row, r.c, st);
    ty_row += row_h;
  }
  return svg.Finish();
}

}  // namespace wirepose
