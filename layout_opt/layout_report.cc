#include "layout_opt/layout_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "estimator/cable_model.h"

namespace wirepose {
namespace {

std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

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
  char buf[16];
  std::snprintf(buf, sizeof(buf), "#%02x%02x30", r, g);
  return buf;
}

struct View {
  double min_x, max_y, scale, left, top;
  double X(double x) const { return left + (x - min_x) * scale; }
  double Y(double y) const { return top + (max_y - y) * scale; }
};

std::string PointsAttr(const View& v, const std::vector<Eigen::Vector2d>& pts) {
  std::string s;
  for (const auto& p : pts) s += Fmt("%.1f", v.X(p.x())) + "," + Fmt("%.1f", v.Y(p.y())) + " ";
  return s;
}

std::vector<Eigen::Vector2d> BoxOutline(const Box3& box, const Pose2& pose) {
  std::vector<Eigen::Vector2d> out;
  const Eigen::Vector2d c[4] = {{box.min.x(), box.min.y()},
                                {box.max.x(), box.min.y()},
                                {box.max.x(), box.max.y()},
                                {box.min.x(), box.max.y()}};
  for (const auto& p : c) out.push_back(pose.TransformToLocal(p));
  return out;
}

void Panel(std::ostringstream& svg, const LayoutProblem& problem, const View& v, double width,
           double height, const std::string& title, const Layout& layout,
           const std::vector<PoseSample>& poses, const LayoutEvaluation& eval) {
  // Pillars are everything outside the free space.
  svg << "<rect x='" << v.left << "' y='" << v.top << "' width='" << width << "' height='" << height
      << "' fill='#8c7a66'/>\n";
  for (const Polygon2& poly : problem.free_space)
    svg << "<polygon points='" << PointsAttr(v, poly.vertices)
        << "' fill='#f4f1ea' stroke='#5a4a3a' stroke-width='1'/>\n";
  svg << "<text x='" << v.left + 6 << "' y='" << v.top + 16
      << "' font-size='14' font-weight='bold'>" << Escape(title) << "</text>\n";
  // Machine, cables and attachments at a few poses of each maneuver.
  const int kShown = 4;
  for (size_t m = 0; m < problem.maneuvers.size(); ++m) {
    const ManeuverPath& path = problem.maneuvers[m];
    for (double t : path.EvenTimes(kShown)) {
      const Pose2 pose = path.PoseAt(t);
      svg << "<polygon points='" << PointsAttr(v, BoxOutline(problem.body_machine, pose))
          << "' fill='none' stroke='#444' stroke-width='0.8' stroke-dasharray='3,2'/>\n";
      for (const Box3& box : problem.keep_out_machine)
        svg << "<polygon points='" << PointsAttr(v, BoxOutline(box, pose))
            << "' fill='none' stroke='#a33' stroke-width='0.8' stroke-dasharray='2,2'/>\n";
      for (int k = 0; k < layout.num_transducers(); ++k) {
        const Eigen::Vector3d a = layout.AnchorOf(k);
        const Eigen::Vector3d b = AttachmentInLocal(layout.AttachmentOf(k), pose);
        svg << "<line x1='" << Fmt("%.1f", v.X(a.x())) << "' y1='" << Fmt("%.1f", v.Y(a.y()))
            << "' x2='" << Fmt("%.1f", v.X(b.x())) << "' y2='" << Fmt("%.1f", v.Y(b.y()))
            << "' stroke='#1f5fa8' stroke-width='0.7' opacity='0.7'/>\n";
      }
      for (const Attachment& at : layout.attachments) {
        const Eigen::Vector3d b = AttachmentInLocal(at.xyz_machine, pose);
        svg << "<rect x='" << Fmt("%.1f", v.X(b.x()) - 2.5) << "' y='"
            << Fmt("%.1f", v.Y(b.y()) - 2.5) << "' width='5' height='5' fill='#1f5fa8'/>\n";
      }
    }
  }
  // Heat map of the pose score along the maneuvers (origin of the machine frame).
  for (size_t k = 0; k < poses.size() && k < eval.scores.size(); k += 2) {
    svg << "<circle cx='" << Fmt("%.1f", v.X(poses[k].pose.x)) << "' cy='"
        << Fmt("%.1f", v.Y(poses[k].pose.y)) << "' r='2.2' fill='"
        << ScoreColour(eval.scores[k].score) << "'/>\n";
  }
  for (const Anchor& a : layout.anchors) {
    svg << "<circle cx='" << Fmt("%.1f", v.X(a.xyz_local.x())) << "' cy='"
        << Fmt("%.1f", v.Y(a.xyz_local.y())) << "' r='5' fill='#d62728' stroke='black'/>\n";
    svg << "<text x='" << Fmt("%.1f", v.X(a.xyz_local.x()) + 7) << "' y='"
        << Fmt("%.1f", v.Y(a.xyz_local.y()) + 4) << "' font-size='11'>" << Escape(a.id) << " ("
        << Fmt("%.2f", a.xyz_local.x()) << ", " << Fmt("%.2f", a.xyz_local.y()) << ", "
        << Fmt("%.2f", a.xyz_local.z()) << ")</text>\n";
  }
}

}  // namespace

std::string LayoutReportSvg(const LayoutProblem& problem, const LayoutSearchResult& result,
                            const VerifyResult* verify) {
  // Extent: the free space's bounding box.
  double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
  for (const Polygon2& poly : problem.free_space)
    for (const auto& p : poly.vertices) {
      min_x = std::min(min_x, p.x());
      max_x = std::max(max_x, p.x());
      min_y = std::min(min_y, p.y());
      max_y = std::max(max_y, p.y());
    }
  const double scale = 900.0 / std::max(1e-9, max_x - min_x);
  const double panel_w = (max_x - min_x) * scale, panel_h = (max_y - min_y) * scale;
  const double margin = 20, header = 66;
  const int table_rows =
      14 + static_cast<int>(result.layout.anchors.size() + result.layout.attachments.size());
  const double table_h = 22.0 * table_rows + 40;
  const double width = panel_w + 2 * margin;
  const double height = header + 2 * (panel_h + margin) + table_h + 60;
  const std::string unit = LengthUnitName(problem.units);

  std::ostringstream svg;
  svg << "<?xml version='1.0' encoding='UTF-8'?>\n"
      << "<svg xmlns='http://www.w3.org/2000/svg' width='" << Fmt("%.0f", width) << "' height='"
      << Fmt("%.0f", height) << "' font-family='sans-serif'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n";
  svg << "<text x='" << margin << "' y='28' font-size='18' font-weight='bold'>"
      << Escape("Layout design: " + problem.name) << "</text>\n";
  svg << "<text x='" << margin << "' y='42' font-size='11'>"
      << Escape("Plan view (x along the entry, y to the left; " + unit +
                "). Brown: pillars. Blue: cables and attachments at 4 poses per maneuver; "
                "dashed: body (black), keep-out boxes (red).")
      << "</text>\n";
  svg << "<text x='" << margin << "' y='56' font-size='11'>"
      << Escape(
             "Dots: machine origin along the maneuvers, coloured by score = max(bound / "
             "target): green 0, yellow 1 (on target), red 2 or more.")
      << "</text>\n";
  View v{min_x, max_y, scale, margin, header};
  Panel(svg, problem, v, panel_w, panel_h,
        "Nominal (initial): worst score " + Fmt("%.3f", result.initial_dense.worst_score),
        result.initial_layout, result.dense_poses, result.initial_dense);
  v.top = header + panel_h + margin;
  Panel(svg, problem, v, panel_w, panel_h,
        "Optimised: worst score " + Fmt("%.3f", result.dense.worst_score), result.layout,
        result.dense_poses, result.dense);

  // Table: nominal vs optimised.
  double y = header + 2 * (panel_h + margin) + 20;
  const double c0 = margin, c1 = margin + 420, c2 = margin + 700;
  auto row = [&](const std::string& a, const std::string& b, const std::string& c,
                 bool bold = false) {
    svg << "<text x='" << c0 << "' y='" << y << "' font-size='13'"
        << (bold ? " font-weight='bold'" : "") << ">" << Escape(a) << "</text>"
        << "<text x='" << c1 << "' y='" << y << "' font-size='13'"
        << (bold ? " font-weight='bold'" : "") << ">" << Escape(b) << "</text>"
        << "<text x='" << c2 << "' y='" << y << "' font-size='13'"
        << (bold ? " font-weight='bold'" : "") << ">" << Escape(c) << "</text>\n";
    y += 22;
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
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace wirepose
