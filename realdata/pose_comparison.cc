#include "realdata/pose_comparison.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "estimator/pose2.h"

namespace wirepose {
namespace {

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

ErrorStats Stats(const std::vector<double>& v) {
  ErrorStats s;
  if (v.empty()) {
    s.rmse = s.median = s.p95 = s.max = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  double ss = 0;
  for (double e : v) ss += e * e;
  s.rmse = std::sqrt(ss / v.size());
  std::vector<double> a(v.size());
  for (size_t i = 0; i < v.size(); ++i) a[i] = std::fabs(v[i]);
  s.median = Quantile(a, 0.5);
  s.p95 = Quantile(a, 0.95);
  s.max = *std::max_element(a.begin(), a.end());
  return s;
}

std::string Where(const CsvTable& table, int row) {
  return table.source + ":" + std::to_string(table.line_numbers[row]);
}

// Parses a field; false (value NaN) when it is empty or not a number.
bool FieldDouble(const CsvTable& table, int row, int column, double* value) {
  *value = std::numeric_limits<double>::quiet_NaN();
  const std::string& f = table.rows[row][column];
  return !f.empty() && ParseDouble(f, value);
}

std::string CsvEscape(const std::string& field) {
  if (field.find_first_of(",\"\n") == std::string::npos) return field;
  std::string out = "\"";
  for (char c : field) out += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

Status ComparePoses(const CsvTable& poses, const CsvTable& truth,
                    const PoseComparisonOptions& options, PoseComparison* comparison) {
  *comparison = PoseComparison();
  if (!(options.meters_per_unit > 0) || !(options.time_tolerance_s >= 0)) {
    return InvalidArgument(
        "pose comparison: meters_per_unit must be > 0 and the time "
        "tolerance >= 0");
  }
  std::vector<int> pc, tc;
  Status s = poses.RequireColumns({"t", "x", "y", "heading_deg", "status", "excluded"}, &pc);
  if (!s.ok()) return s;
  s = truth.RequireColumns({"t", "x", "y", "heading_deg"}, &tc);
  if (!s.ok()) return s;
  if (poses.rows.size() != truth.rows.size()) {
    return InvalidArgument(poses.source + " has " + std::to_string(poses.rows.size()) +
                           " rows but " + truth.source + " has " +
                           std::to_string(truth.rows.size()) + ": one pose per truth row");
  }
  if (poses.rows.empty()) return InvalidArgument(poses.source + ": no rows");
  std::vector<double> trans_cm, head_deg;
  std::map<std::string, int> exclusions;
  for (size_t i = 0; i < poses.rows.size(); ++i) {
    const int row = static_cast<int>(i);
    EpochError e;
    double t_truth;
    if (!(s = poses.GetDouble(row, pc[0], &e.t)).ok()) return s;
    if (!(s = truth.GetDouble(row, tc[0], &t_truth)).ok()) return s;
    if (!std::isfinite(e.t) || !(std::fabs(e.t - t_truth) <= options.time_tolerance_s)) {
      return InvalidArgument(Where(poses, row) + ": t=" + poses.rows[i][pc[0]] + " but " +
                             Where(truth, row) + " has t=" + truth.rows[i][tc[0]] +
                             ": the tables are not aligned");
    }
    if (!(s = truth.GetDouble(row, tc[1], &e.truth_x)).ok() ||
        !(s = truth.GetDouble(row, tc[2], &e.truth_y)).ok() ||
        !(s = truth.GetDouble(row, tc[3], &e.truth_heading_deg)).ok()) {
      return s;
    }
    if (!std::isfinite(e.truth_x) || !std::isfinite(e.truth_y) ||
        !std::isfinite(e.truth_heading_deg)) {
      return InvalidArgument(Where(truth, row) + ": truth pose is not finite");
    }
    e.status = poses.rows[i][pc[4]];
    if (e.status == "ok") {
      ++comparison->num_ok;
    } else if (e.status == "excluded") {
      ++comparison->num_excluded;
    } else if (e.status == "alarm") {
      ++comparison->num_alarm;
    } else if (e.status == "invalid") {
      ++comparison->num_invalid;
    } else {
      return InvalidArgument(Where(poses, row) + ": unknown status '" + e.status +
                             "' (want ok, excluded, alarm or invalid)");
    }
    const bool finite = FieldDouble(poses, row, pc[1], &e.x) &&
                        FieldDouble(poses, row, pc[2], &e.y) &&
                        FieldDouble(poses, row, pc[3], &e.heading_deg) && std::isfinite(e.x) &&
                        std::isfinite(e.y) && std::isfinite(e.heading_deg);
    e.scored = finite && (e.status == "ok" || e.status == "excluded");
    if (finite) {
      e.translation_error_m =
          std::hypot(e.x - e.truth_x, e.y - e.truth_y) * options.meters_per_unit;
      e.heading_error_deg = RadToDeg(WrapAngle(DegToRad(e.heading_deg - e.truth_heading_deg)));
    } else {
      e.translation_error_m = e.heading_error_deg = std::numeric_limits<double>::quiet_NaN();
    }
    if (e.scored) {
      trans_cm.push_back(100.0 * e.translation_error_m);
      head_deg.push_back(e.heading_error_deg);
    }
    const std::string& ex = poses.rows[i][pc[5]];
    size_t start = 0;
    while (start < ex.size()) {
      size_t end = ex.find(';', start);
      if (end == std::string::npos) end = ex.size();
      if (end > start) ++exclusions[ex.substr(start, end - start)];
      start = end + 1;
    }
    comparison->epochs.push_back(e);
  }
  comparison->num_scored = static_cast<int>(trans_cm.size());
  comparison->translation_cm = Stats(trans_cm);
  comparison->heading_deg = Stats(head_deg);
  comparison->flagged_pct =
      100.0 * (comparison->num_alarm + comparison->num_invalid) / comparison->num_epochs();
  comparison->exclusions.assign(exclusions.begin(), exclusions.end());
  std::stable_sort(comparison->exclusions.begin(), comparison->exclusions.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  return Status::Ok();
}

std::string ComparisonSummaryLine(const PoseComparison& c) {
  return "translation_rmse_cm=" + Fixed(c.translation_cm.rmse, 2) +
         " heading_rmse_deg=" + Fixed(c.heading_deg.rmse, 2) +
         " epochs=" + std::to_string(c.num_epochs()) + " flagged_pct=" + Fixed(c.flagged_pct, 2);
}

std::string ComparisonReport(const PoseComparison& c) {
  std::string r;
  r += "epochs " + std::to_string(c.num_epochs()) + ": ok " + std::to_string(c.num_ok) +
       ", excluded " + std::to_string(c.num_excluded) + ", alarm " + std::to_string(c.num_alarm) +
       ", invalid " + std::to_string(c.num_invalid) + "; scored " + std::to_string(c.num_scored) +
       "\n";
  r += "translation error cm: rmse " + Fixed(c.translation_cm.rmse, 2) + ", median " +
       Fixed(c.translation_cm.median, 2) + ", p95 " + Fixed(c.translation_cm.p95, 2) + ", max " +
       Fixed(c.translation_cm.max, 2) + "\n";
  r += "heading error deg: rmse " + Fixed(c.heading_deg.rmse, 2) + ", median |e| " +
       Fixed(c.heading_deg.median, 2) + ", p95 " + Fixed(c.heading_deg.p95, 2) + ", max " +
       Fixed(c.heading_deg.max, 2) + "\n";
  r += "left out (times):";
  if (c.exclusions.empty()) r += " none";
  for (size_t i = 0; i < c.exclusions.size(); ++i) {
    r += (i ? ", " : " ") + c.exclusions[i].first + " " + std::to_string(c.exclusions[i].second);
  }
  return r + "\n";
}

Status PosesWithStamps(const CsvTable& poses, const CsvTable& stamps, double time_tolerance_s,
                       std::string* csv) {
  csv->clear();
  std::vector<int> sc;
  Status s = stamps.RequireColumns({"t", "stamp"}, &sc);
  if (!s.ok()) return s;
  const int pt = poses.Column("t");
  if (pt < 0) return InvalidArgument(poses.source + ": no column 't'");
  if (poses.rows.size() != stamps.rows.size()) {
    return InvalidArgument(poses.source + " has " + std::to_string(poses.rows.size()) +
                           " rows but " + stamps.source + " has " +
                           std::to_string(stamps.rows.size()));
  }
  const int old_stamp = poses.Column("stamp");
  std::string out;
  for (size_t j = 0; j < poses.columns.size(); ++j) {
    if (static_cast<int>(j) == old_stamp) continue;
    out += CsvEscape(poses.columns[j]) + ",";
  }
  out += "stamp\n";
  for (size_t i = 0; i < poses.rows.size(); ++i) {
    const int row = static_cast<int>(i);
    double tp, ts;
    if (!(s = poses.GetDouble(row, pt, &tp)).ok()) return s;
    if (!(s = stamps.GetDouble(row, sc[0], &ts)).ok()) return s;
    if (!(std::fabs(tp - ts) <= time_tolerance_s)) {
      return InvalidArgument(Where(poses, row) + ": t=" + poses.rows[i][pt] + " but " +
                             Where(stamps, row) + " has t=" + stamps.rows[i][sc[0]]);
    }
    for (size_t j = 0; j < poses.columns.size(); ++j) {
      if (static_cast<int>(j) == old_stamp) continue;
      out += CsvEscape(poses.rows[i][j]) + ",";
    }
    out += CsvEscape(stamps.rows[i][sc[1]]) + "\n";
  }
  *csv = std::move(out);
  return Status::Ok();
}

namespace {

// Maps data coordinates to a pixel box.
struct Axis {
  double lo, hi, px_lo, px_hi;
  double operator()(double v) const { return px_lo + (v - lo) / (hi - lo) * (px_hi - px_lo); }
};

std::string Px(double v) { return Fixed(v, 1); }

// Polyline of points, dropping those within 0.7 px of the last kept one.
std::string Polyline(const std::vector<std::pair<double, double>>& pts, const char* style) {
  std::string s = std::string("<polyline style=\"fill:none;") + style + "\" points=\"";
  double lx = -1e9, ly = -1e9;
  for (size_t i = 0; i < pts.size(); ++i) {
    const double x = pts[i].first, y = pts[i].second;
    if (i + 1 < pts.size() && std::hypot(x - lx, y - ly) < 0.7) continue;
    s += Px(x) + "," + Px(y) + " ";
    lx = x;
    ly = y;
  }
  return s + "\"/>\n";
}

// Per pixel column: min and max (keeps every spike visible at any length).
std::string MinMaxPolyline(const std::vector<std::pair<double, double>>& pts, const char* style) {
  std::vector<std::pair<double, double>> out;
  size_t i = 0;
  while (i < pts.size()) {
    const double col = std::floor(pts[i].first);
    double lo = pts[i].second, hi = pts[i].second;
    size_t j = i;
    while (j < pts.size() && std::floor(pts[j].first) == col) {
      lo = std::min(lo, pts[j].second);
      hi = std::max(hi, pts[j].second);
      ++j;
    }
    out.push_back({col, lo});
    if (hi != lo) out.push_back({col + 0.5, hi});
    i = j;
  }
  std::string s = std::string("<polyline style=\"fill:none;") + style + "\" points=\"";
  for (const auto& p : out) s += Px(p.first) + "," + Px(p.second) + " ";
  return s + "\"/>\n";
}

std::string XmlEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Text(double x, double y, const std::string& text, const char* extra = "") {
  return "<text x=\"" + Px(x) + "\" y=\"" + Px(y) + "\" " + extra + ">" + XmlEscape(text) +
         "</text>\n";
}

}  // namespace

std::string ComparisonSvg(const PoseComparison& c, const std::string& title) {
  const double width = 960, height = 940;
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Px(width) +
                    "\" height=\"" + Px(height) + "\" viewBox=\"0 0 " + Px(width) + " " +
                    Px(height) +
                    "\" font-family=\"sans-serif\" font-size=\"13\">\n"
                    "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg += Text(20, 24, title, "font-size=\"16\" font-weight=\"bold\"");
  if (c.epochs.empty()) return svg + "</svg>\n";

  // --- Trajectory: equal scales, bounds from the truth plus a margin. ---
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const EpochError& e : c.epochs) {
    x0 = std::min(x0, e.truth_x), x1 = std::max(x1, e.truth_x);
    y0 = std::min(y0, e.truth_y), y1 = std::max(y1, e.truth_y);
  }
  const double span = std::max({x1 - x0, y1 - y0, 1e-6}) * 1.1;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const double box = 460, left = 50, top = 50;
  const Axis ax{cx - span / 2, cx + span / 2, left, left + box};
  const Axis ay{cy - span / 2, cy + span / 2, top + box, top};  // y up
  svg += "<defs><clipPath id=\"traj\"><rect x=\"" + Px(left) + "\" y=\"" + Px(top) + "\" width=\"" +
         Px(box) + "\" height=\"" + Px(box) + "\"/></clipPath></defs>\n";
  svg += "<rect x=\"" + Px(left) + "\" y=\"" + Px(top) + "\" width=\"" + Px(box) + "\" height=\"" +
         Px(box) + "\" fill=\"none\" stroke=\"#888\"/>\n";
  std::vector<std::pair<double, double>> truth_pts, est_pts;
  std::string flagged;
  for (const EpochError& e : c.epochs) {
    truth_pts.push_back({ax(e.truth_x), ay(e.truth_y)});
    if (e.scored) est_pts.push_back({ax(e.x), ay(e.y)});
    if (!e.scored) {
      flagged += "<circle cx=\"" + Px(ax(e.truth_x)) + "\" cy=\"" + Px(ay(e.truth_y)) +
                 "\" r=\"3\" fill=\"red\"/>\n";
    }
  }
  svg += "<g clip-path=\"url(#traj)\">\n";
  svg += Polyline(truth_pts, "stroke:#000;stroke-width:2");
  svg += Polyline(est_pts, "stroke:#1f77b4;stroke-width:1");
  svg += flagged + "</g>\n";
  svg += Text(left, top + box + 18,
              "x " + Fixed(ax.lo, 2) + " .. " + Fixed(ax.hi, 2) + ", y " + Fixed(ay.lo, 2) +
                  " .. " + Fixed(ay.hi, 2) + " (layout units, equal scales)");
  // Legend and figures.
  double ly = top + 10;
  const double lx = left + box + 30;
  svg += "<line x1=\"" + Px(lx) + "\" y1=\"" + Px(ly) + "\" x2=\"" + Px(lx + 30) + "\" y2=\"" +
         Px(ly) + "\" stroke=\"#000\" stroke-width=\"2\"/>" + Text(lx + 38, ly + 4, "truth");
  ly += 20;
  svg += "<line x1=\"" + Px(lx) + "\" y1=\"" + Px(ly) + "\" x2=\"" + Px(lx + 30) + "\" y2=\"" +
         Px(ly) + "\" stroke=\"#1f77b4\"/>" +
         Text(lx + 38, ly + 4, "estimate (ok / excluded epochs)");
  ly += 20;
  svg += "<circle cx=\"" + Px(lx + 15) + "\" cy=\"" + Px(ly) + "\" r=\"3\" fill=\"red\"/>" +
         Text(lx + 38, ly + 4, "flagged epoch (alarm / invalid), at the truth");
  ly += 34;
  auto line = [&](const std::string& s) {
    svg += Text(lx, ly, s);
    ly += 18;
  };
  line("epochs " + std::to_string(c.num_epochs()) + ": ok " + std::to_string(c.num_ok) +
       ", excluded " + std::to_string(c.num_excluded));
  line("alarm " + std::to_string(c.num_alarm) + ", invalid " + std::to_string(c.num_invalid) +
       " (flagged " + Fixed(c.flagged_pct, 2) + " %)");
  line("translation error cm: rmse " + Fixed(c.translation_cm.rmse, 2) + ", median " +
       Fixed(c.translation_cm.median, 2));
  line("   p95 " + Fixed(c.translation_cm.p95, 2) + ", max " + Fixed(c.translation_cm.max, 2));
  line("heading error deg: rmse " + Fixed(c.heading_deg.rmse, 2) + ", median |e| " +
       Fixed(c.heading_deg.median, 2));
  line("   p95 " + Fixed(c.heading_deg.p95, 2) + ", max " + Fixed(c.heading_deg.max, 2));

  // --- Errors against time: two strips. ---
  const double t0 = c.epochs.front().t, t1 = std::max(c.epochs.back().t, t0 + 1e-6);
  const double sl = 60, sw = width - sl - 30, sh = 150;
  auto strip = [&](double st, const std::string& label, double ymin, double ymax, bool is_heading) {
    const Axis at{t0, t1, sl, sl + sw};
    const Axis ae{ymin, ymax, st + sh, st};
    const std::string id = is_heading ? "eh" : "et";
    svg += "<defs><clipPath id=\"" + id + "\"><rect x=\"" + Px(sl) + "\" y=\"" + Px(st) +
           "\" width=\"" + Px(sw) + "\" height=\"" + Px(sh) + "\"/></clipPath></defs>\n";
    svg += "<rect x=\"" + Px(sl) + "\" y=\"" + Px(st) + "\" width=\"" + Px(sw) + "\" height=\"" +
           Px(sh) + "\" fill=\"none\" stroke=\"#888\"/>\n";
    if (ymin < 0) {
      svg += "<line x1=\"" + Px(sl) + "\" y1=\"" + Px(ae(0)) + "\" x2=\"" + Px(sl + sw) +
             "\" y2=\"" + Px(ae(0)) + "\" stroke=\"#ccc\"/>\n";
    }
    std::vector<std::pair<double, double>> pts;
    std::string ticks;
    for (const EpochError& e : c.epochs) {
      if (e.scored) {
        pts.push_back(
            {at(e.t), ae(is_heading ? e.heading_error_deg : 100.0 * e.translation_error_m)});
      } else {
        ticks += "<line x1=\"" + Px(at(e.t)) + "\" y1=\"" + Px(st + sh - 8) + "\" x2=\"" +
                 Px(at(e.t)) + "\" y2=\"" + Px(st + sh) + "\" stroke=\"red\"/>\n";
      }
    }
    svg += "<g clip-path=\"url(#" + id + ")\">\n" +
           MinMaxPolyline(pts, "stroke:#1f77b4;stroke-width:1") + ticks + "</g>\n";
    svg += Text(sl, st - 6, label);
    svg += Text(sl - 6, st + 10, Fixed(ymax, 1), "text-anchor=\"end\"");
    svg += Text(sl - 6, st + sh, Fixed(ymin, 1), "text-anchor=\"end\"");
    svg += Text(sl, st + sh + 16, "t = " + Fixed(t0, 1) + " s");
    svg += Text(sl + sw, st + sh + 16, Fixed(t1, 1) + " s", "text-anchor=\"end\"");
  };
  // Scales: up to twice the 95th percentile (larger errors are clipped at the
  // strip's edge; the max is printed above).
  const double tmax = std::isfinite(c.translation_cm.p95)
                          ? std::max(1.0, std::min(c.translation_cm.max, 2 * c.translation_cm.p95))
                          : 1.0;
  const double hmax = std::isfinite(c.heading_deg.p95)
                          ? std::max(1.0, std::min(c.heading_deg.max, 2 * c.heading_deg.p95))
                          : 1.0;
  strip(600, "translation error (cm) against time; red ticks: flagged epochs", 0, tmax, false);
  strip(780, "heading error (deg) against time", -hmax, hmax, true);
  return svg + "</svg>\n";
}

}  // namespace wirepose
