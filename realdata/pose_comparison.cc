#include "realdata/pose_comparison.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "common/svg.h"
#include "common/text_format.h"
#include "estimator/pose2.h"
#include "estimator/pose_estimator.h"

namespace wirepose {
namespace {

// The summary line's numbers: "nan" for anything not finite (no epoch scored).
std::string Fixed(double v, int decimals) {
  return std::isfinite(v) ? FixedOrNa(v, decimals) : "nan";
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
  // Optional columns (FORMATS.md sigmas, the hpl / heading_pl_deg extensions).
  int oc[5];
  const char* optional_names[] = {"sigma_x", "sigma_y", "sigma_heading_deg", "hpl",
                                  "heading_pl_deg"};
  for (int k = 0; k < 5; ++k) oc[k] = poses.Column(optional_names[k]);
  comparison->meters_per_unit = options.meters_per_unit;
  comparison->unit = options.unit;
  // Per transducer: the why_<id> columns, else the ids of the excluded column.
  std::vector<std::string> ids;
  std::vector<int> why_columns;
  for (size_t k = 0; k < poses.columns.size(); ++k) {
    if (poses.columns[k].rfind("why_", 0) == 0 && poses.columns[k].size() > 4) {
      ids.push_back(poses.columns[k].substr(4));
      why_columns.push_back(static_cast<int>(k));
    }
  }
  if (ids.empty()) {
    std::set<std::string> seen;
    for (const auto& row : poses.rows) {
      const std::string& ex = row[pc[5]];
      size_t start = 0;
      while (start < ex.size()) {
        size_t end = ex.find(';', start);
        if (end == std::string::npos) end = ex.size();
        if (end > start) seen.insert(ex.substr(start, end - start));
        start = end + 1;
      }
    }
    ids.assign(seen.begin(), seen.end());
  }
  comparison->run = RunSummary(ids);
  const int message_column = poses.Column("message");
  std::vector<std::string> reasons(why_columns.size());
  std::vector<double> trans_cm, head_deg, trans_all_cm, head_all_deg;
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
    double* const optional[] = {&e.sigma_x, &e.sigma_y, &e.sigma_heading_deg, &e.hpl,
                                &e.heading_pl_deg};
    for (int k = 0; k < 5; ++k) {
      if (oc[k] >= 0) FieldDouble(poses, row, oc[k], optional[k]);
    }
    if (e.scored) {
      trans_cm.push_back(100.0 * e.translation_error_m);
      head_deg.push_back(e.heading_error_deg);
    }
    if (finite) {
      trans_all_cm.push_back(100.0 * e.translation_error_m);
      head_all_deg.push_back(e.heading_error_deg);
    }
    PoseStatus status = PoseStatus::kInvalid;
    ParsePoseStatus(e.status, &status);
    for (size_t k = 0; k < why_columns.size(); ++k) reasons[k] = poses.rows[i][why_columns[k]];
    comparison->run.AddRow(e.t, status, why_columns.empty() ? nullptr : &reasons,
                           poses.rows[i][pc[5]],
                           message_column >= 0 ? poses.rows[i][message_column] : std::string());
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
  comparison->num_with_pose = static_cast<int>(trans_all_cm.size());
  comparison->translation_all_cm = Stats(trans_all_cm);
  comparison->heading_all_deg = Stats(head_all_deg);
  comparison->flagged_pct =
      100.0 * (comparison->num_alarm + comparison->num_invalid) / comparison->num_epochs();
  comparison->not_ok_pct =
      100.0 * (comparison->num_excluded + comparison->num_alarm + comparison->num_invalid) /
      comparison->num_epochs();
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

namespace {

// "0.0348 ft (1.06 cm)": a length in the poses' unit and in cm.
std::string Length(const PoseComparison& c, double cm) {
  if (!std::isfinite(cm)) return "n/a";
  const double per_unit = 100.0 * c.meters_per_unit;
  return FixedOrNa(cm / per_unit, c.unit == "m" ? 4 : (c.unit == "in" ? 2 : 3)) + " " + c.unit +
         " (" + FixedOrNa(cm, 2) + " cm)";
}

std::string Percent(int n, int of) { return FixedOrNa(of > 0 ? 100.0 * n / of : 0.0, 1) + " %"; }

}  // namespace

std::string ComparisonReport(const PoseComparison& c) {
  const int n = c.num_epochs();
  std::string r;
  r += "epochs " + std::to_string(n) + ": ok " + std::to_string(c.num_ok) + ", excluded " +
       std::to_string(c.num_excluded) + ", alarm " + std::to_string(c.num_alarm) + ", invalid " +
       std::to_string(c.num_invalid) + "\n";
  r += "scored (ok or excluded, with a pose): " + std::to_string(c.num_scored) + " of " +
       std::to_string(n) + " epochs (" + Percent(c.num_scored, n) + ")";
  if (c.num_scored < n) {
    r += "; the headline errors leave out " + std::to_string(n - c.num_scored) + " epochs";
  }
  r += "\n";
  r += "position error over the scored epochs: rmse " + Length(c, c.translation_cm.rmse) +
       ", median " + Length(c, c.translation_cm.median) + ", p95 " +
       Length(c, c.translation_cm.p95) + ", max " + Length(c, c.translation_cm.max) + "\n";
  r += "heading error over the scored epochs: rmse " + FixedOrNa(c.heading_deg.rmse, 2) +
       " deg, median |e| " + FixedOrNa(c.heading_deg.median, 2) + " deg, p95 " +
       FixedOrNa(c.heading_deg.p95, 2) + " deg, max " + FixedOrNa(c.heading_deg.max, 2) + " deg\n";
  if (c.num_with_pose > c.num_scored) {
    r += "over all " + std::to_string(c.num_with_pose) +
         " epochs with a pose (alarms included): position rmse " +
         Length(c, c.translation_all_cm.rmse) + ", max " + Length(c, c.translation_all_cm.max) +
         "; heading rmse " + FixedOrNa(c.heading_all_deg.rmse, 2) + " deg, max " +
         FixedOrNa(c.heading_all_deg.max, 2) + " deg\n";
  } else {
    r += "every epoch with a pose is scored\n";
  }
  r += "not ok: " + std::to_string(c.num_excluded + c.num_alarm + c.num_invalid) + " of " +
       std::to_string(n) + " epochs (" + FixedOrNa(c.not_ok_pct, 1) + " %): excluded " +
       std::to_string(c.num_excluded) + " (" + Percent(c.num_excluded, n) +
       ", a cable left out, pose still valid), alarm " + std::to_string(c.num_alarm) + " (" +
       Percent(c.num_alarm, n) + "), invalid " + std::to_string(c.num_invalid) + " (" +
       Percent(c.num_invalid, n) + "); flagged_pct counts alarm and invalid only\n";
  const std::vector<std::string> lines = c.run.Lines();
  bool any = false;
  for (size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].rfind("alarm:", 0) == 0 || lines[i].rfind("invalid:", 0) == 0) continue;
    r += lines[i] + "\n";
    any = true;
  }
  if (!any) r += "no transducer was out of the fit\n";
  return r;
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

constexpr double kWidth = 960;
constexpr double kMargin = 20;

const char kTruthColour[] = "#000000";
const char kEstimateColour[] = "#1f77b4";
const char kExcludedColour[] = "#ff7f0e";
const char kAlarmColour[] = "#d62728";
const char kInvalidColour[] = "#7f7f7f";
const char kOkColour[] = "#b7dfb7";
const char kBandColour[] = "#c6dbef";
const char kPlColour[] = "#9467bd";
const char kPillarColour[] = "#c8b89f";
const char kFreeColour[] = "#f7f4ec";

const char* StatusColour(const std::string& status) {
  if (status == "excluded") return kExcludedColour;
  if (status == "alarm") return kAlarmColour;
  if (status == "invalid") return kInvalidColour;
  return kOkColour;
}

bool HasPose(const EpochError& e) {
  return std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.heading_deg);
}

double Percentile(std::vector<double> v, double q) { return Quantile(std::move(v), q); }

// An upper end for an error axis: the larger of twice the 95th percentile of
// the scored errors (capped at their max) and 1.2 x the 95th percentile of
// the band, at least `floor`.
double AxisTop(const std::vector<double>& errors, const std::vector<double>& band, double floor) {
  double top = 0;
  if (!errors.empty()) {
    const double p95 = Percentile(errors, 0.95);
    const double mx = *std::max_element(errors.begin(), errors.end());
    top = std::max(top, std::min(mx, 2 * p95));
  }
  if (!band.empty()) top = std::max(top, 1.2 * Percentile(band, 0.95));
  return std::isfinite(top) && top > floor ? top * 1.05 : floor;
}

}  // namespace

std::string ComparisonSvg(const PoseComparison& c, const std::string& title) {
  return ComparisonSvg(c, title, ComparisonSvgOptions());
}

std::string ComparisonSvg(const PoseComparison& c, const std::string& title,
                          const ComparisonSvgOptions& options) {
  const std::string unit = options.unit.empty() ? c.unit : options.unit;
  const double unit_per_m = 1.0 / c.meters_per_unit;
  const SvgTextStyle body(12);

  // Vertical layout, top to bottom; the height follows from the contents.
  const std::vector<std::string> title_lines = WrapText(title, kWidth - 2 * kMargin, 16);
  double y = kMargin;
  const double title_base = y + 14;
  y = title_base + 20.0 * title_lines.size();
  const double plan_left = 80, plan_top = y + 6, plan_size = 440;
  const double plan_bottom = plan_top + plan_size;
  const double plan_axis_bottom = plan_bottom + 44;  // ticks, labels, title
  const double strip_left = 80, strip_right = kWidth - kMargin;
  const double status_top = plan_axis_bottom + 34, status_h = 16;
  const double pos_top = status_top + status_h + 34, pos_h = 150;
  const double head_top = pos_top + pos_h + 34, head_h = 150;
  const double note_lines = 3;
  const double height = head_top + head_h + 44 + 16 * note_lines + kMargin;

  SvgDocument svg(kWidth, height);
  svg.TextLines(kMargin, title_base, title_lines, SvgTextStyle(16).Bold(), 20);
  if (c.epochs.empty()) return svg.Finish();

  // --- Plan view: equal scales around the truth and the estimates. ---
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto extend = [&](double x, double yy) {
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, yy), y1 = std::max(y1, yy);
  };
  for (const EpochError& e : c.epochs) {
    extend(e.truth_x, e.truth_y);
    if (e.scored) extend(e.x, e.y);
  }
  // With a mine outline, show the ribs around the path too.
  const double grow = options.free_space.empty() ? 1.15 : 1.8;
  const double span = std::max({x1 - x0, y1 - y0, 1e-6}) * grow;
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const SvgScale px{cx - span / 2, cx + span / 2, plan_left, plan_left + plan_size};
  const SvgScale py{cy - span / 2, cy + span / 2, plan_bottom, plan_top};  // y up
  const SvgRect plan_box{plan_left, plan_top, plan_size, plan_size};
  const std::string plan_clip = svg.ClipRect(plan_box);
  svg.BeginGroup(plan_clip);
  if (!options.free_space.empty()) {
    svg.Rect(plan_box, SvgStyle::Filled(kPillarColour));
    for (const auto& polygon : options.free_space) {
      std::vector<SvgPoint> pts;
      for (const Eigen::Vector2d& v : polygon) pts.push_back({px(v.x()), py(v.y())});
      svg.Polygon(pts, SvgStyle::Filled(kFreeColour));
    }
    for (const auto& polygon : options.free_space) {
      std::vector<SvgPoint> pts;
      for (const Eigen::Vector2d& v : polygon) pts.push_back({px(v.x()), py(v.y())});
      pts.push_back(pts.front());
      svg.Polyline(pts, SvgStyle::Line("#6b5a45", 1.2));
    }
  }
  const std::vector<double> plan_ticks_x = NiceTicks(px.lo, px.hi, 8);
  const std::vector<double> plan_ticks_y = NiceTicks(py.lo, py.hi, 8);
  svg.GridX(px, plan_top, plan_bottom, plan_ticks_x);
  svg.GridY(py, plan_left, plan_left + plan_size, plan_ticks_y);
  std::vector<SvgPoint> truth_pts, est_pts;
  for (const EpochError& e : c.epochs) {
    truth_pts.push_back({px(e.truth_x), py(e.truth_y)});
    // The estimate line joins the scored epochs; it breaks where the
    // estimator did not vouch for a pose.
    est_pts.push_back(e.scored ? SvgPoint{px(e.x), py(e.y)} : SvgPoint{NAN, NAN});
  }
  svg.Polyline(ThinPoints(truth_pts, 0.7), SvgStyle::Line(kTruthColour, 2));
  svg.Polyline(ThinPoints(est_pts, 0.7), SvgStyle::Line(kEstimateColour, 1));
  // Heading marks: about 24 along the run, truth black, estimate blue.
  const size_t mark_step = std::max<size_t>(1, c.epochs.size() / 24);
  const double mark_px = 16;
  for (size_t k = 0; k < c.epochs.size(); k += mark_step) {
    const EpochError& e = c.epochs[k];
    const double ht = DegToRad(e.truth_heading_deg);
    svg.Arrow(px(e.truth_x), py(e.truth_y), px(e.truth_x) + mark_px * std::cos(ht),
              py(e.truth_y) - mark_px * std::sin(ht), 5, SvgStyle::Line(kTruthColour, 1));
    if (e.scored) {
      const double he = DegToRad(e.heading_deg);
      svg.Arrow(px(e.x), py(e.y), px(e.x) + mark_px * std::cos(he),
                py(e.y) - mark_px * std::sin(he), 5, SvgStyle::Line(kEstimateColour, 1));
    }
  }
  // Epochs the estimator did not report ok: at the estimate when there is
  // one, at the truth otherwise.
  for (const EpochError& e : c.epochs) {
    if (e.status == "ok") continue;
    const bool pose = HasPose(e);
    const double mx = pose ? px(e.x) : px(e.truth_x), my = pose ? py(e.y) : py(e.truth_y);
    if (e.status == "excluded") {
      svg.Marker(mx, my, SvgMarker::kDiamond, 2.5, SvgStyle::Filled(kExcludedColour));
    } else if (e.status == "alarm") {
      svg.Marker(mx, my, SvgMarker::kTriangle, 3, SvgStyle::Filled(kAlarmColour));
    } else {
      svg.Marker(mx, my, SvgMarker::kCross, 3, SvgStyle::Line(kInvalidColour, 1.2));
    }
  }
  svg.EndGroup();
  svg.Rect(plan_box, SvgStyle::Line("#888", 1));
  svg.BottomAxis(px, plan_bottom, plan_ticks_x, "x (" + unit + ")");
  svg.LeftAxis(py, plan_left, plan_ticks_y, "y (" + unit + ")");

  // --- Legend and figures, right of the plan view. ---
  const double lx = plan_left + plan_size + 30;
  std::vector<SvgLegendEntry> legend;
  legend.push_back({"truth", SvgLegendEntry::Kind::kLine, SvgStyle::Line(kTruthColour, 2)});
  legend.push_back({"estimate (ok and excluded epochs)", SvgLegendEntry::Kind::kLine,
                    SvgStyle::Line(kEstimateColour, 1)});
  legend.push_back({"heading marks (truth black, estimate blue)", SvgLegendEntry::Kind::kLine,
                    SvgStyle::Line(kTruthColour, 1)});
  SvgLegendEntry ex{"excluded: a cable left out, pose still valid", SvgLegendEntry::Kind::kMarker,
                    SvgStyle::Filled(kExcludedColour)};
  ex.marker = SvgMarker::kDiamond;
  SvgLegendEntry al{"alarm: do not trust this pose", SvgLegendEntry::Kind::kMarker,
                    SvgStyle::Filled(kAlarmColour)};
  al.marker = SvgMarker::kTriangle;
  SvgLegendEntry inv{"invalid: no pose (marked at the truth)", SvgLegendEntry::Kind::kMarker,
                     SvgStyle::Line(kInvalidColour, 1.2)};
  inv.marker = SvgMarker::kCross;
  legend.push_back(ex);
  legend.push_back(al);
  legend.push_back(inv);
  if (!options.free_space.empty()) {
    legend.push_back({"free space (entry, crosscut)", SvgLegendEntry::Kind::kBand,
                      SvgStyle::Filled(kFreeColour).WithDash("")});
    legend.back().style.stroke = "#6b5a45";
    legend.push_back(
        {"pillar (solid coal)", SvgLegendEntry::Kind::kBand, SvgStyle::Filled(kPillarColour)});
  }
  double ty = plan_top + svg.Legend(lx, plan_top, legend, 12) + 18;
  const double text_width = kWidth - kMargin - lx;
  auto para = [&](const std::string& text) {
    ty = svg.TextLines(lx, ty, WrapText(text, text_width, 12), body, 16) + 4;
  };
  const double cm_per_unit = 100.0 * c.meters_per_unit;
  auto both = [&](double cm) {
    return FixedOrNa(cm / cm_per_unit, unit == "m" ? 4 : 3) + " " + unit + " (" + FixedOrNa(cm, 2) +
           " cm)";
  };
  const int n = c.num_epochs();
  para("epochs " + std::to_string(n) + ": ok " + std::to_string(c.num_ok) + ", excluded " +
       std::to_string(c.num_excluded) + ", alarm " + std::to_string(c.num_alarm) + ", invalid " +
       std::to_string(c.num_invalid) + ".");
  para("scored (ok and excluded, with a pose): " + std::to_string(c.num_scored) + " of " +
       std::to_string(n) + " epochs.");
  para("position error over the scored epochs: rmse " + both(c.translation_cm.rmse) + ", p95 " +
       both(c.translation_cm.p95) + ", max " + both(c.translation_cm.max) + ".");
  para("heading error over the scored epochs: rmse " + FixedOrNa(c.heading_deg.rmse, 2) +
       " deg, p95 " + FixedOrNa(c.heading_deg.p95, 2) + " deg, max " +
       FixedOrNa(c.heading_deg.max, 2) + " deg.");
  if (c.num_with_pose > c.num_scored) {
    para("over all " + std::to_string(c.num_with_pose) +
         " epochs with a pose (alarms included): position rmse " + both(c.translation_all_cm.rmse) +
         ", heading rmse " + FixedOrNa(c.heading_all_deg.rmse, 2) + " deg.");
  }
  para("not ok: " + FixedOrNa(c.not_ok_pct, 1) + " % of the epochs (excluded, alarm or invalid).");
  (void)unit_per_m;

  // --- Against time: status, position error, heading error. ---
  const double t0 = c.epochs.front().t, t1 = std::max(c.epochs.back().t, t0 + 1e-6);
  const SvgScale at{t0, t1, strip_left, strip_right};
  const std::vector<double> t_ticks = NiceTicks(t0, t1, 10);
  // Status strip: one coloured run per stretch of equal status.
  svg.Text(strip_left, status_top - 8,
           "status of every epoch: green ok, orange excluded, red alarm, grey invalid",
           SvgTextStyle(12));
  for (size_t i = 0; i < c.epochs.size();) {
    size_t j = i;
    while (j < c.epochs.size() && c.epochs[j].status == c.epochs[i].status) ++j;
    const double xa = at(c.epochs[i].t), xb = j < c.epochs.size() ? at(c.epochs[j].t) : at(t1);
    svg.Rect(xa, status_top, std::max(1.0, xb - xa), status_h,
             SvgStyle::Filled(StatusColour(c.epochs[i].status)));
    i = j;
  }
  svg.Rect(strip_left, status_top, strip_right - strip_left, status_h, SvgStyle::Line("#888", 1));

  auto strip = [&](double top, double h, bool heading) {
    std::vector<double> scored_err, band_vals;
    for (const EpochError& e : c.epochs) {
      const double err =
          heading ? std::abs(e.heading_error_deg) : e.translation_error_m * unit_per_m;
      const double sig = heading ? 2 * e.sigma_heading_deg : 2 * std::hypot(e.sigma_x, e.sigma_y);
      if (e.scored && std::isfinite(err)) scored_err.push_back(err);
      if (e.scored && std::isfinite(sig)) band_vals.push_back(sig);
    }
    std::vector<double> pl_vals;
    for (const EpochError& e : c.epochs) {
      const double pl = heading ? e.heading_pl_deg : e.hpl;
      if (e.scored && std::isfinite(pl)) pl_vals.push_back(pl);
    }
    double top_value = AxisTop(scored_err, band_vals, heading ? 0.1 : 1e-3);
    // The protection level joins the axis when it is not far above the
    // errors; else the strip says where it is.
    std::string pl_note;
    if (!pl_vals.empty()) {
      const double pl_p95 = Percentile(pl_vals, 0.95);
      if (pl_p95 <= 3 * top_value) {
        top_value = std::max(top_value, 1.05 * pl_p95);
      } else {
        const double pl_min = *std::min_element(pl_vals.begin(), pl_vals.end());
        const double pl_max = *std::max_element(pl_vals.begin(), pl_vals.end());
        const std::string u = heading ? " deg" : " " + unit;
        pl_note = std::string(heading ? "heading protection level" : "protection level hpl") +
                  " above this axis: " + FixedOrNa(pl_min, 2) + " to " + FixedOrNa(pl_max, 2) + u +
                  " on the scored epochs";
      }
    }
    const double lo = heading ? -top_value : 0.0;
    const SvgScale ae{lo, top_value, top + h, top};
    const std::vector<double> ticks = NiceTicks(lo, top_value, 5);
    const SvgRect box{strip_left, top, strip_right - strip_left, h};
    const std::string clip = svg.ClipRect(box);
    svg.GridY(ae, strip_left, strip_right, ticks);
    svg.GridX(at, top, top + h, t_ticks);
    svg.BeginGroup(clip);
    // 2-sigma band (a filled polygon per run of epochs with a sigma).
    std::vector<std::vector<SvgPoint>> bands(1);
    std::vector<SvgPoint> lower;
    auto close_band = [&] {
      // Long runs reduced to their pixel columns (the band's edges move by
      // less than a pixel).
      std::vector<SvgPoint> upper = ColumnEnvelope(bands.back());
      std::vector<SvgPoint> low = ColumnEnvelope(lower);
      bands.back().clear();
      if (upper.size() >= 2) {
        bands.back() = upper;
        for (auto it = low.rbegin(); it != low.rend(); ++it) bands.back().push_back(*it);
        bands.emplace_back();
      }
      lower.clear();
    };
    std::vector<SvgPoint> pl_up, pl_down, err_pts, flagged_pts;
    for (const EpochError& e : c.epochs) {
      const double sig = heading ? 2 * e.sigma_heading_deg : 2 * std::hypot(e.sigma_x, e.sigma_y);
      const double pl = heading ? e.heading_pl_deg : e.hpl;
      const double err = heading ? e.heading_error_deg : e.translation_error_m * unit_per_m;
      const double x = at(e.t);
      if (e.scored && std::isfinite(sig)) {
        bands.back().push_back({x, ae(std::min(sig, 10 * top_value))});
        lower.push_back({x, ae(heading ? -std::min(sig, 10 * top_value) : 0.0)});
      } else {
        close_band();
      }
      const bool pl_ok = e.scored && std::isfinite(pl);
      pl_up.push_back(pl_ok ? SvgPoint{x, ae(std::min(pl, 10 * top_value))} : SvgPoint{NAN, NAN});
      if (heading)
        pl_down.push_back(pl_ok ? SvgPoint{x, ae(-std::min(pl, 10 * top_value))}
                                : SvgPoint{NAN, NAN});
      if (e.scored) {
        err_pts.push_back({x, ae(std::clamp(err, lo - top_value, 2 * top_value))});
      } else if (std::isfinite(err)) {
        flagged_pts.push_back({x, ae(std::clamp(err, lo, top_value))});
      }
    }
    close_band();
    std::vector<std::vector<SvgPoint>> filled;
    for (auto& b : bands)
      if (b.size() >= 3) filled.push_back(b);
    svg.Path(filled, true, SvgStyle::Filled(kBandColour));
    if (heading) svg.Line(strip_left, ae(0), strip_right, ae(0), SvgStyle::Line("#999", 1));
    svg.Polyline(ColumnEnvelope(pl_up, true), SvgStyle::Line(kPlColour, 1).WithDash("5,3"));
    svg.Polyline(ColumnEnvelope(pl_down, true), SvgStyle::Line(kPlColour, 1).WithDash("5,3"));
    svg.Polyline(ColumnEnvelope(err_pts), SvgStyle::Line(kEstimateColour, 1));
    for (const SvgPoint& p : flagged_pts) svg.Circle(p.x, p.y, 1.6, SvgStyle::Filled(kAlarmColour));
    svg.EndGroup();
    svg.Rect(box, SvgStyle::Line("#888", 1));
    if (!pl_note.empty())
      svg.Text(strip_right - 6, top + 14, pl_note,
               SvgTextStyle(11).Anchor(SvgAnchor::kEnd).Colour(kPlColour));
    svg.LeftAxis(ae, strip_left, ticks, heading ? "deg" : unit);
    const std::string what = heading ? "heading error (deg)" : "position error (" + unit + ")";
    svg.Text(strip_left, top - 8,
             what +
                 ": blue scored epochs, red dots not scored, blue band 2 sigma, dashed "
                 "purple protection level",
             SvgTextStyle(11));
  };
  strip(pos_top, pos_h, false);
  strip(head_top, head_h, true);
  const double axis_bottom = svg.BottomAxis(at, head_top + head_h, t_ticks, "t (s)");
  svg.TextLines(kMargin, axis_bottom + 18,
                {"Scored epochs: status ok or excluded with a pose (the estimator vouches for "
                 "them). Sigma bands and protection levels come from the poses file",
                 "(sigma_x, sigma_y, sigma_heading_deg, hpl, heading_pl_deg) where present; "
                 "for position the band is 2 sqrt(sigma_x^2 + sigma_y^2).",
                 "Errors in " + unit + " (the layout's unit); the summary line reports cm."},
                SvgTextStyle(11), 16);
  return svg.Finish();
}

}  // namespace wirepose
