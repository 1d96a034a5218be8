#include "common/svg.h"

#include <algorithm>
#include <cmath>

#include "common/text_format.h"

namespace wirepose {
namespace {

constexpr double kCharWidthEm = 0.6;
constexpr double kAscentEm = 0.8;
constexpr double kDescentEm = 0.25;

bool Finite(double v) { return std::isfinite(v); }
bool FinitePoint(const SvgPoint& p) { return Finite(p.x) && Finite(p.y); }

// Code points of a UTF-8 string (continuation bytes not counted).
int CodePoints(const std::string& text) {
  int n = 0;
  for (unsigned char c : text) n += (c & 0xC0) != 0x80;
  return n;
}

const char* AnchorName(SvgAnchor a) {
  switch (a) {
    case SvgAnchor::kStart:
      return "start";
    case SvgAnchor::kMiddle:
      return "middle";
    case SvgAnchor::kEnd:
      return "end";
  }
  return "start";
}

}  // namespace

bool SvgRect::Intersects(const SvgRect& o) const {
  return x < o.right() && o.x < right() && y < o.bottom() && o.y < bottom();
}

bool SvgRect::Contains(const SvgRect& o) const {
  return o.x >= x && o.right() <= right() && o.y >= y && o.bottom() <= bottom();
}

SvgRect SvgRect::Grown(double m) const { return {x - m, y - m, width + 2 * m, height + 2 * m}; }

SvgStyle SvgStyle::Line(const std::string& colour, double width) {
  SvgStyle s;
  s.stroke = colour;
  s.stroke_width = width;
  return s;
}

SvgStyle SvgStyle::Filled(const std::string& colour) {
  SvgStyle s;
  s.fill = colour;
  return s;
}

SvgStyle SvgStyle::WithDash(const std::string& pattern) const {
  SvgStyle s = *this;
  s.dash = pattern;
  return s;
}

SvgStyle SvgStyle::WithFill(const std::string& colour) const {
  SvgStyle s = *this;
  s.fill = colour;
  return s;
}

SvgStyle SvgStyle::WithOpacity(double value) const {
  SvgStyle s = *this;
  s.opacity = value;
  return s;
}

SvgTextStyle SvgTextStyle::Anchor(SvgAnchor a) const {
  SvgTextStyle s = *this;
  s.anchor = a;
  return s;
}

SvgTextStyle SvgTextStyle::Bold() const {
  SvgTextStyle s = *this;
  s.bold = true;
  return s;
}

SvgTextStyle SvgTextStyle::Halo() const {
  SvgTextStyle s = *this;
  s.halo = true;
  return s;
}

SvgTextStyle SvgTextStyle::Colour(const std::string& c) const {
  SvgTextStyle s = *this;
  s.colour = c;
  return s;
}

SvgTextStyle SvgTextStyle::Rotate(double degrees) const {
  SvgTextStyle s = *this;
  s.rotate_deg = degrees;
  return s;
}

double EstimateTextWidth(const std::string& text, double size) {
  return kCharWidthEm * size * CodePoints(text);
}

SvgRect EstimateTextBox(double x, double y, const std::string& text, const SvgTextStyle& style) {
  const double w = EstimateTextWidth(text, style.size);
  double start = 0;  // along the text direction, from the anchor point
  if (style.anchor == SvgAnchor::kMiddle) start = -w / 2;
  if (style.anchor == SvgAnchor::kEnd) start = -w;
  const double up = kAscentEm * style.size, down = kDescentEm * style.size;
  // Unrotated box relative to the anchor: [start, start + w] x [-up, down].
  const int quarter = static_cast<int>(std::lround(style.rotate_deg / 90.0)) & 3;
  switch (quarter) {
    case 1:  // +90: text runs down the page; "up" points to +x
      return {x - down, y + start, up + down, w};
    case 2:
      return {x - start - w, y - down, w, up + down};
    case 3:  // -90: text runs up the page; "up" points to -x
      return {x - up, y - start - w, up + down, w};
    default:
      return {x + start, y - up, w, up + down};
  }
}

std::vector<std::string> WrapText(const std::string& text, double max_width, double size) {
  std::vector<std::string> lines;
  std::string line, word;
  auto flush_word = [&] {
    if (word.empty()) return;
    const std::string candidate = line.empty() ? word : line + " " + word;
    if (!line.empty() && EstimateTextWidth(candidate, size) > max_width) {
      lines.push_back(line);
      line = word;
    } else {
      line = candidate;
    }
    word.clear();
  };
  for (char c : text) {
    if (c == ' ' || c == '\n') {
      flush_word();
      if (c == '\n' && !line.empty()) {
        lines.push_back(line);
        line.clear();
      }
    } else {
      word += c;
    }
  }
  flush_word();
  if (!line.empty()) lines.push_back(line);
  return lines;
}

double SvgScale::operator()(double v) const {
  if (!(hi != lo)) return px_lo;
  return px_lo + (v - lo) / (hi - lo) * (px_hi - px_lo);
}

std::vector<double> NiceTicks(double lo, double hi, int max_ticks) {
  std::vector<double> ticks;
  if (!Finite(lo) || !Finite(hi) || !(hi > lo) || max_ticks < 2) return ticks;
  // The smallest 1-2-5 step that gives at most max_ticks ticks in [lo, hi].
  const double p0 = std::pow(10.0, std::floor(std::log10((hi - lo) / max_ticks)));
  double step = 0;
  for (int decade = 0; decade < 4 && step == 0; ++decade) {
    for (double m : {1.0, 2.0, 5.0}) {
      const double s = m * p0 * std::pow(10.0, decade);
      const double count = std::floor(hi / s + 1e-9) - std::ceil(lo / s - 1e-9) + 1;
      if (count <= max_ticks) {
        step = s;
        break;
      }
    }
  }
  if (step == 0) return ticks;
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int k = 0; k < 1000; ++k) {
    const double v = first + k * step;
    if (v > hi + step * 1e-9) break;
    ticks.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  }
  return ticks;
}

std::string TickLabel(double v, double step) {
  int decimals = 0;
  if (step > 0 && Finite(step)) {
    decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
    // A step of 0.25 needs two decimals, 2.5 one.
    const double scaled = step * std::pow(10.0, decimals);
    if (std::abs(scaled - std::round(scaled)) > 1e-6) ++decimals;
    decimals = std::min(decimals, 6);
  }
  std::string s = FixedOrNa(v, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos) s = FixedOrNa(0.0, decimals);
  return s;
}

std::string SvgEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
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
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string SvgNumber(double v) {
  if (!Finite(v)) return "0";
  std::string s = Fmt("%.2f", v);
  if (s.find('.') != std::string::npos) {
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::vector<SvgPoint> ThinPoints(const std::vector<SvgPoint>& points, double min_px) {
  std::vector<SvgPoint> out;
  out.reserve(points.size());
  bool have_last = false;
  SvgPoint last;
  for (size_t i = 0; i < points.size(); ++i) {
    const SvgPoint& p = points[i];
    if (!FinitePoint(p)) {
      out.push_back(p);
      have_last = false;
      continue;
    }
    const bool keep =
        !have_last || i + 1 == points.size() || std::hypot(p.x - last.x, p.y - last.y) >= min_px;
    if (keep) {
      out.push_back(p);
      last = p;
      have_last = true;
    }
  }
  return out;
}

std::vector<SvgPoint> ColumnEnvelope(const std::vector<SvgPoint>& points, bool keep_breaks) {
  if (keep_breaks) {
    std::vector<SvgPoint> out, run;
    auto flush = [&] {
      if (run.empty()) return;
      if (!out.empty()) out.push_back({NAN, NAN});
      for (const SvgPoint& p : ColumnEnvelope(run)) out.push_back(p);
      run.clear();
    };
    for (const SvgPoint& p : points) {
      if (FinitePoint(p)) {
        run.push_back(p);
      } else {
        flush();
      }
    }
    flush();
    return out;
  }
  std::vector<SvgPoint> pts;
  for (const SvgPoint& p : points)
    if (FinitePoint(p)) pts.push_back(p);
  std::stable_sort(pts.begin(), pts.end(),
                   [](const SvgPoint& a, const SvgPoint& b) { return a.x < b.x; });
  std::vector<SvgPoint> out;
  size_t i = 0;
  while (i < pts.size()) {
    const double col = std::floor(pts[i].x);
    double lo = pts[i].y, hi = pts[i].y;
    size_t j = i;
    while (j < pts.size() && std::floor(pts[j].x) == col) {
      lo = std::min(lo, pts[j].y);
      hi = std::max(hi, pts[j].y);
      ++j;
    }
    out.push_back({col, lo});
    if (hi != lo) out.push_back({col + 0.5, hi});
    i = j;
  }
  return out;
}

SvgDocument::SvgDocument(double width, double height) : width_(width), height_(height) {
  out_ << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << SvgNumber(width) << "\" height=\""
       << SvgNumber(height) << "\" viewBox=\"0 0 " << SvgNumber(width) << " " << SvgNumber(height)
       << "\" font-family=\"sans-serif\">\n"
       << "<rect x=\"0\" y=\"0\" width=\"" << SvgNumber(width) << "\" height=\""
       << SvgNumber(height) << "\" fill=\"white\"/>\n";
}

void SvgDocument::Open(const char* element) { out_ << "<" << element; }

void SvgDocument::StyleAttributes(const SvgStyle& s) {
  out_ << " fill=\"" << SvgEscape(s.fill.empty() ? "none" : s.fill) << "\"";
  if (!s.stroke.empty()) {
    out_ << " stroke=\"" << SvgEscape(s.stroke) << "\" stroke-width=\"" << SvgNumber(s.stroke_width)
         << "\"";
    if (!s.dash.empty()) out_ << " stroke-dasharray=\"" << SvgEscape(s.dash) << "\"";
  }
  if (s.opacity < 1) out_ << " opacity=\"" << SvgNumber(std::max(0.0, s.opacity)) << "\"";
}

void SvgDocument::Line(double x1, double y1, double x2, double y2, const SvgStyle& style) {
  if (!Finite(x1) || !Finite(y1) || !Finite(x2) || !Finite(y2)) return;
  Open("line");
  out_ << " x1=\"" << SvgNumber(x1) << "\" y1=\"" << SvgNumber(y1) << "\" x2=\"" << SvgNumber(x2)
       << "\" y2=\"" << SvgNumber(y2) << "\"";
  SvgStyle s = style;
  if (s.stroke.empty()) s.stroke = "black";
  StyleAttributes(s);
  out_ << "/>\n";
}

void SvgDocument::Polyline(const std::vector<SvgPoint>& points, const SvgStyle& style) {
  // One <polyline> per run of finite points.
  size_t i = 0;
  while (i < points.size()) {
    while (i < points.size() && !FinitePoint(points[i])) ++i;
    size_t j = i;
    while (j < points.size() && FinitePoint(points[j])) ++j;
    if (j - i >= 2) {
      Open("polyline");
      out_ << " points=\"";
      for (size_t k = i; k < j; ++k)
        out_ << (k > i ? " " : "") << SvgNumber(points[k].x) << "," << SvgNumber(points[k].y);
      out_ << "\"";
      StyleAttributes(style.fill.empty() ? style.WithFill("none") : style);
      out_ << "/>\n";
    }
    i = j;
  }
}

void SvgDocument::Polygon(const std::vector<SvgPoint>& points, const SvgStyle& style) {
  if (points.size() < 3) return;
  for (const SvgPoint& p : points)
    if (!FinitePoint(p)) return;
  Open("polygon");
  out_ << " points=\"";
  for (size_t k = 0; k < points.size(); ++k)
    out_ << (k ? " " : "") << SvgNumber(points[k].x) << "," << SvgNumber(points[k].y);
  out_ << "\"";
  StyleAttributes(style);
  out_ << "/>\n";
}

void SvgDocument::Rect(double x, double y, double w, double h, const SvgStyle& style) {
  if (!Finite(x) || !Finite(y) || !Finite(w) || !Finite(h) || w < 0 || h < 0) return;
  Open("rect");
  out_ << " x=\"" << SvgNumber(x) << "\" y=\"" << SvgNumber(y) << "\" width=\"" << SvgNumber(w)
       << "\" height=\"" << SvgNumber(h) << "\"";
  StyleAttributes(style);
  out_ << "/>\n";
}

void SvgDocument::Circle(double cx, double cy, double r, const SvgStyle& style) {
  if (!Finite(cx) || !Finite(cy) || !Finite(r) || r < 0) return;
  Open("circle");
  out_ << " cx=\"" << SvgNumber(cx) << "\" cy=\"" << SvgNumber(cy) << "\" r=\"" << SvgNumber(r)
       << "\"";
  StyleAttributes(style);
  out_ << "/>\n";
}

void SvgDocument::Ellipse(double cx, double cy, double rx, double ry, double rotate_deg,
                          const SvgStyle& style) {
  if (!Finite(cx) || !Finite(cy) || !Finite(rx) || !Finite(ry) || !Finite(rotate_deg) || rx < 0 ||
      ry < 0)
    return;
  Open("ellipse");
  out_ << " cx=\"" << SvgNumber(cx) << "\" cy=\"" << SvgNumber(cy) << "\" rx=\"" << SvgNumber(rx)
       << "\" ry=\"" << SvgNumber(ry) << "\"";
  if (rotate_deg != 0)
    out_ << " transform=\"rotate(" << SvgNumber(rotate_deg) << " " << SvgNumber(cx) << " "
         << SvgNumber(cy) << ")\"";
  StyleAttributes(style);
  out_ << "/>\n";
}

void SvgDocument::Path(const std::vector<std::vector<SvgPoint>>& subpaths, bool closed,
                       const SvgStyle& style) {
  std::string d;
  for (const auto& sub : subpaths) {
    bool ok = sub.size() >= 2;
    for (const SvgPoint& p : sub) ok = ok && FinitePoint(p);
    if (!ok) continue;
    for (size_t k = 0; k < sub.size(); ++k) {
      if (!d.empty()) d += ' ';
      d += (k ? "L" : "M") + SvgNumber(sub[k].x) + "," + SvgNumber(sub[k].y);
    }
    if (closed) d += " Z";
  }
  if (d.empty()) return;
  Open("path");
  out_ << " d=\"" << d << "\"";
  if (closed) out_ << " fill-rule=\"evenodd\"";
  StyleAttributes(style);
  out_ << "/>\n";
}

void SvgDocument::Marker(double x, double y, SvgMarker kind, double size, const SvgStyle& style) {
  if (!Finite(x) || !Finite(y) || !Finite(size)) return;
  switch (kind) {
    case SvgMarker::kCircle:
      Circle(x, y, size, style);
      break;
    case SvgMarker::kSquare:
      Rect(x - size, y - size, 2 * size, 2 * size, style);
      break;
    case SvgMarker::kTriangle:
      Polygon(
          {{x, y - 1.2 * size}, {x + 1.1 * size, y + 0.8 * size}, {x - 1.1 * size, y + 0.8 * size}},
          style);
      break;
    case SvgMarker::kDiamond:
      Polygon({{x, y - 1.3 * size}, {x + size, y}, {x, y + 1.3 * size}, {x - size, y}}, style);
      break;
    case SvgMarker::kCross: {
      SvgStyle s = style;
      if (s.stroke.empty()) s.stroke = s.fill.empty() || s.fill == "none" ? "black" : s.fill;
      s.fill = "none";
      Path({{{x - size, y - size}, {x + size, y + size}},
            {{x - size, y + size}, {x + size, y - size}}},
           false, s);
      break;
    }
  }
}

void SvgDocument::Arrow(double x1, double y1, double x2, double y2, double head,
                        const SvgStyle& style) {
  const double dx = x2 - x1, dy = y2 - y1, len = std::hypot(dx, dy);
  if (!Finite(len) || len <= 0) return;
  const double ux = dx / len, uy = dy / len;
  const double bx = x2 - head * ux, by = y2 - head * uy;
  const double w = 0.45 * head;
  SvgStyle s = style;
  if (s.stroke.empty()) s.stroke = "black";
  s.fill = "none";
  Path({{{x1, y1}, {x2, y2}}, {{bx - w * uy, by + w * ux}, {x2, y2}, {bx + w * uy, by - w * ux}}},
       false, s);
}

void SvgDocument::Text(double x, double y, const std::string& text, const SvgTextStyle& style) {
  if (!Finite(x) || !Finite(y) || text.empty()) return;
  Open("text");
  out_ << " x=\"" << SvgNumber(x) << "\" y=\"" << SvgNumber(y) << "\" font-size=\""
       << SvgNumber(style.size) << "\" text-anchor=\"" << AnchorName(style.anchor) << "\"";
  if (style.bold) out_ << " font-weight=\"bold\"";
  if (!style.colour.empty()) out_ << " fill=\"" << SvgEscape(style.colour) << "\"";
  if (style.halo)
    out_ << " stroke=\"white\" stroke-width=\"3\" stroke-linejoin=\"round\" "
            "paint-order=\"stroke\"";
  if (style.rotate_deg != 0)
    out_ << " transform=\"rotate(" << SvgNumber(style.rotate_deg) << " " << SvgNumber(x) << " "
         << SvgNumber(y) << ")\"";
  out_ << ">" << SvgEscape(text) << "</text>\n";
  text_boxes_.push_back(EstimateTextBox(x, y, text, style));
}

double SvgDocument::TextLines(double x, double y, const std::vector<std::string>& lines,
                              const SvgTextStyle& style, double line_height) {
  for (const std::string& line : lines) {
    Text(x, y, line, style);
    y += line_height;
  }
  return y;
}

std::string SvgDocument::ClipRect(const SvgRect& r) {
  const std::string id = "clip" + std::to_string(++clip_count_);
  out_ << "<defs><clipPath id=\"" << id << "\"><rect x=\"" << SvgNumber(r.x) << "\" y=\""
       << SvgNumber(r.y) << "\" width=\"" << SvgNumber(r.width) << "\" height=\""
       << SvgNumber(r.height) << "\"/></clipPath></defs>\n";
  return id;
}

void SvgDocument::BeginGroup(const std::string& clip_id, double opacity) {
  out_ << "<g";
  if (!clip_id.empty()) out_ << " clip-path=\"url(#" << SvgEscape(clip_id) << ")\"";
  if (opacity < 1) out_ << " opacity=\"" << SvgNumber(std::max(0.0, opacity)) << "\"";
  out_ << ">\n";
  ++open_groups_;
}

void SvgDocument::EndGroup() {
  if (open_groups_ == 0) return;
  out_ << "</g>\n";
  --open_groups_;
}

double SvgDocument::BottomAxis(const SvgScale& x, double y, const std::vector<double>& ticks,
                               const std::string& title, double font_size) {
  const SvgStyle axis = SvgStyle::Line("#333", 1);
  Line(std::min(x.px_lo, x.px_hi), y, std::max(x.px_lo, x.px_hi), y, axis);
  const double step = ticks.size() >= 2 ? ticks[1] - ticks[0] : 0.0;
  const SvgTextStyle label = SvgTextStyle(font_size).Anchor(SvgAnchor::kMiddle);
  for (double v : ticks) {
    Line(x(v), y, x(v), y + 4, axis);
    Text(x(v), y + 6 + kAscentEm * font_size, TickLabel(v, step), label);
  }
  double bottom = y + 6 + (kAscentEm + kDescentEm) * font_size;
  if (!title.empty()) {
    const double base = bottom + 4 + kAscentEm * font_size;
    Text(0.5 * (x.px_lo + x.px_hi), base, title, label);
    bottom = base + kDescentEm * font_size;
  }
  return bottom;
}

double SvgDocument::LeftAxis(const SvgScale& y, double x, const std::vector<double>& ticks,
                             const std::string& title, double font_size) {
  const SvgStyle axis = SvgStyle::Line("#333", 1);
  Line(x, std::min(y.px_lo, y.px_hi), x, std::max(y.px_lo, y.px_hi), axis);
  const double step = ticks.size() >= 2 ? ticks[1] - ticks[0] : 0.0;
  const SvgTextStyle label = SvgTextStyle(font_size).Anchor(SvgAnchor::kEnd);
  double widest = 0;
  for (double v : ticks) {
    const std::string text = TickLabel(v, step);
    Line(x - 4, y(v), x, y(v), axis);
    Text(x - 6, y(v) + 0.3 * font_size, text, label);
    widest = std::max(widest, EstimateTextWidth(text, font_size));
  }
  double left = x - 6 - widest;
  if (!title.empty()) {
    // Rotated -90: the baseline is a vertical line; the glyphs extend to its left.
    const double base = left - 4 - kDescentEm * font_size;
    Text(base, 0.5 * (y.px_lo + y.px_hi), title,
         SvgTextStyle(font_size).Anchor(SvgAnchor::kMiddle).Rotate(-90));
    left = base - kAscentEm * font_size;
  }
  return left;
}

void SvgDocument::GridX(const SvgScale& x, double y_top, double y_bottom,
                        const std::vector<double>& ticks) {
  for (double v : ticks) Line(x(v), y_top, x(v), y_bottom, SvgStyle::Line("#e3e3e3", 1));
}

void SvgDocument::GridY(const SvgScale& y, double x_left, double x_right,
                        const std::vector<double>& ticks) {
  for (double v : ticks) Line(x_left, y(v), x_right, y(v), SvgStyle::Line("#e3e3e3", 1));
}

double SvgDocument::Legend(double x, double y, const std::vector<SvgLegendEntry>& entries,
                           double font_size) {
  const double row = std::max(16.0, 1.4 * font_size);
  const double swatch = 26;
  double cy = y + row / 2;
  for (const SvgLegendEntry& e : entries) {
    switch (e.kind) {
      case SvgLegendEntry::Kind::kLine:
        Line(x, cy, x + swatch, cy, e.style);
        break;
      case SvgLegendEntry::Kind::kMarker:
        Marker(x + swatch / 2, cy, e.marker, e.marker_size, e.style);
        break;
      case SvgLegendEntry::Kind::kBand:
        Rect(x, cy - 0.3 * row, swatch, 0.6 * row, e.style);
        break;
    }
    Text(x + swatch + 8, cy + 0.35 * font_size, e.label, SvgTextStyle(font_size));
    cy += row;
  }
  return row * entries.size();
}

std::string SvgDocument::Finish() {
  while (open_groups_ > 0) EndGroup();
  out_ << "</svg>\n";
  return out_.str();
}

SvgLabelPlacer::Placement SvgLabelPlacer::Place(double x, double y, const std::string& text,
                                                const SvgTextStyle& style, double gap) {
  Placement best;
  double best_overlap = 1e300;
  const double up = kAscentEm * style.size, down = kDescentEm * style.size;
  // Right, left, above, below, then the diagonals.
  const int dirs[8][2] = {{1, 0}, {-1, 0}, {0, -1}, {0, 1}, {1, -1}, {-1, -1}, {1, 1}, {-1, 1}};
  for (int ring = 1; ring <= 3; ++ring) {
    const double g = gap * ring;
    for (const auto& d : dirs) {
      Placement p;
      p.style = style;
      p.style.rotate_deg = 0;
      if (d[0] > 0) {
        p.style.anchor = SvgAnchor::kStart;
        p.x = x + g;
      } else if (d[0] < 0) {
        p.style.anchor = SvgAnchor::kEnd;
        p.x = x - g;
      } else {
        p.style.anchor = SvgAnchor::kMiddle;
        p.x = x;
      }
      // Vertically centred on the point, or just above / below it.
      if (d[1] == 0) p.y = y + 0.5 * (up - down);
      if (d[1] < 0) p.y = y - g - down;
      if (d[1] > 0) p.y = y + g + up;
      p.box = EstimateTextBox(p.x, p.y, text, p.style);
      double overlap = 0;
      if (!bounds_.Contains(p.box)) overlap += 1e6;
      for (const SvgRect& r : taken_) {
        if (!p.box.Intersects(r)) continue;
        const double w = std::min(p.box.right(), r.right()) - std::max(p.box.x, r.x);
        const double h = std::min(p.box.bottom(), r.bottom()) - std::max(p.box.y, r.y);
        overlap += std::max(0.0, w) * std::max(0.0, h) + 1;
      }
      if (overlap == 0) {
        taken_.push_back(p.box);
        return p;
      }
      if (overlap < best_overlap) {
        best_overlap = overlap;
        best = p;
      }
    }
  }
  best.collides = true;
  taken_.push_back(best.box);
  return best;
}

}  // namespace wirepose
