// Svg: the one SVG writer of wirepose. The layout report
// (layout_opt/layout_report.h), the pose comparison (realdata/pose_comparison.h)
// and the error-analysis figures (bench/error_analysis_report.cc) draw with it.
//
// An SvgDocument is a picture of a fixed size in pixels: viewBox
// "0 0 width height", x to the right, y down, a white background. Every
// number goes through common/text_format.h (two decimals at most, trailing
// zeros dropped); every text is XML-escaped and carries its own font size and
// anchor, so a reader (or a test) can tell where it is without CSS. A shape
// with a non-finite coordinate is not drawn; a polyline breaks at non-finite
// points.
//
//   SvgDocument svg(800, 600);
//   svg.Text(20, 24, "Error against time", SvgTextStyle(16).Bold());
//   const SvgScale t{0, 73, 60, 780};          // data -> pixels
//   const SvgScale e{0, 0.2, 400, 250};        // y grows upwards on screen
//   svg.Polyline({{t(0), e(0.01)}, {t(1), e(0.02)}}, SvgStyle::Line("#1f77b4"));
//   svg.BottomAxis(t, 400, NiceTicks(0, 73, 8), "t (s)");
//   std::string text = svg.Finish();
//
// Helpers: nice tick values and their labels, axes with ticks and a title, a
// legend, text wrapping, point thinning for long polylines, and a label
// placer that keeps labels from colliding with each other and with marks.
// Text extents are estimated (EstimateTextBox: 0.6 em per character for
// sans-serif, a conservative average), which is what layout decisions here
// and the structure tests use.
#ifndef WIREPOSE_COMMON_SVG_H_
#define WIREPOSE_COMMON_SVG_H_

#include <sstream>
#include <string>
#include <vector>

namespace wirepose {

struct SvgPoint {
  double x = 0.0;
  double y = 0.0;
};

// An axis-aligned box in pixels; (x, y) is the top-left corner.
struct SvgRect {
  double x = 0.0, y = 0.0, width = 0.0, height = 0.0;
  double right() const { return x + width; }
  double bottom() const { return y + height; }
  bool Intersects(const SvgRect& other) const;
  // `other` lies entirely within this box (edges included).
  bool Contains(const SvgRect& other) const;
  // Grown by `margin` on every side.
  SvgRect Grown(double margin) const;
};

// How a shape is stroked and filled.
struct SvgStyle {
  std::string stroke;  // colour; empty: no stroke
  double stroke_width = 1.0;
  std::string fill = "none";  // colour or "none"
  std::string dash;           // stroke-dasharray ("4,3"); empty: solid
  double opacity = 1.0;       // of the whole shape

  static SvgStyle Line(const std::string& colour, double width = 1.0);
  static SvgStyle Filled(const std::string& colour);
  SvgStyle WithDash(const std::string& pattern) const;
  SvgStyle WithFill(const std::string& colour) const;
  SvgStyle WithOpacity(double value) const;
};

enum class SvgAnchor { kStart, kMiddle, kEnd };

struct SvgTextStyle {
  explicit SvgTextStyle(double font_size = 12.0) : size(font_size) {}
  double size;  // font size, px
  SvgAnchor anchor = SvgAnchor::kStart;
  bool bold = false;
  std::string colour;       // empty: black
  double rotate_deg = 0.0;  // about the anchor point; only 0 and +-90 are estimated exactly
  // A white outline behind the glyphs, so that a label stays readable over
  // lines and fills.
  bool halo = false;

  SvgTextStyle Anchor(SvgAnchor a) const;
  SvgTextStyle Halo() const;
  SvgTextStyle Bold() const;
  SvgTextStyle Colour(const std::string& c) const;
  SvgTextStyle Rotate(double degrees) const;
};

// The box a text will cover: width 0.6 em per character (UTF-8 code points),
// from 0.8 em above the baseline to 0.25 em below it, placed by the anchor and
// rotated by a multiple of 90 degrees.
SvgRect EstimateTextBox(double x, double y, const std::string& text, const SvgTextStyle& style);
// Estimated width of `text` at `size` px.
double EstimateTextWidth(const std::string& text, double size);

// Words of `text` into lines no wider than `max_width` px (a word longer than
// a line gets a line of its own).
std::vector<std::string> WrapText(const std::string& text, double max_width, double size);

// A linear map from data [lo, hi] to pixels [px_lo, px_hi] (px_hi < px_lo for
// an upward y axis). A zero span maps everything to px_lo.
struct SvgScale {
  double lo = 0.0, hi = 1.0, px_lo = 0.0, px_hi = 1.0;
  double operator()(double v) const;
};

// Round tick values (1, 2, 5 x 10^k steps) covering [lo, hi], at most
// `max_ticks` of them (at least 2 when lo < hi); empty for a bad range.
std::vector<double> NiceTicks(double lo, double hi, int max_ticks);
// The label of tick `v` with as many decimals as the tick spacing `step` needs.
std::string TickLabel(double v, double step);

// XML text escaping (&, <, >, ", ').
std::string SvgEscape(const std::string& text);
// A coordinate as written: two decimals at most, no trailing zeros, "0" for -0.
std::string SvgNumber(double v);

// Long polylines: drops points closer than `min_px` to the last kept one
// (first and last kept; non-finite points kept as breaks).
std::vector<SvgPoint> ThinPoints(const std::vector<SvgPoint>& points, double min_px);
// Per pixel column (floor of x) the lowest and highest y, in x order: every
// spike of a long series stays visible at any length. Non-finite points are
// dropped, or with `keep_breaks` they split the series into runs, each reduced
// on its own, joined by one non-finite point (a break for Polyline).
std::vector<SvgPoint> ColumnEnvelope(const std::vector<SvgPoint>& points, bool keep_breaks = false);

enum class SvgMarker { kCircle, kSquare, kTriangle, kDiamond, kCross };

struct SvgLegendEntry {
  enum class Kind { kLine, kMarker, kBand };
  std::string label;
  Kind kind = Kind::kLine;
  SvgStyle style;                         // the line / marker / band style
  SvgMarker marker = SvgMarker::kCircle;  // kMarker only
  double marker_size = 3.0;
};

class SvgDocument {
 public:
  SvgDocument(double width, double height);

  double width() const { return width_; }
  double height() const { return height_; }

  void Line(double x1, double y1, double x2, double y2, const SvgStyle& style);
  void Polyline(const std::vector<SvgPoint>& points, const SvgStyle& style);
  void Polygon(const std::vector<SvgPoint>& points, const SvgStyle& style);
  void Rect(double x, double y, double width, double height, const SvgStyle& style);
  void Rect(const SvgRect& r, const SvgStyle& style) { Rect(r.x, r.y, r.width, r.height, style); }
  void Circle(double cx, double cy, double r, const SvgStyle& style);
  // An ellipse with semi-axes rx, ry, its rx axis rotated by `rotate_deg`
  // (clockwise on screen, as SVG rotates).
  void Ellipse(double cx, double cy, double rx, double ry, double rotate_deg,
               const SvgStyle& style);
  // A path of straight segments: one sub-path per inner vector, closed when
  // `closed`.
  void Path(const std::vector<std::vector<SvgPoint>>& subpaths, bool closed, const SvgStyle& style);
  // A marker of half-size `size` centred on (x, y).
  void Marker(double x, double y, SvgMarker kind, double size, const SvgStyle& style);
  // An arrow from (x1, y1) to (x2, y2) with a head of length `head` px.
  void Arrow(double x1, double y1, double x2, double y2, double head, const SvgStyle& style);
  // Text at baseline point (x, y).
  void Text(double x, double y, const std::string& text, const SvgTextStyle& style);
  // Lines of text from baseline y, `line_height` apart; returns the baseline
  // after the last line.
  double TextLines(double x, double y, const std::vector<std::string>& lines,
                   const SvgTextStyle& style, double line_height);

  // A clip rectangle for BeginGroup; returns its id.
  std::string ClipRect(const SvgRect& r);
  // <g>, optionally clipped (an id from ClipRect) and with an opacity.
  void BeginGroup(const std::string& clip_id = "", double opacity = 1.0);
  void EndGroup();

  // A horizontal axis at pixel row `y`, across [x.px_lo, x.px_hi]: the line,
  // ticks pointing down with their labels, and `title` centred below them.
  // Returns the lowest pixel row used.
  double BottomAxis(const SvgScale& x, double y, const std::vector<double>& ticks,
                    const std::string& title, double font_size = 11.0);
  // A vertical axis at pixel column `x`: the line, ticks to the left with their
  // labels, and `title` rotated, left of the labels. Returns the leftmost pixel
  // column used.
  double LeftAxis(const SvgScale& y, double x, const std::vector<double>& ticks,
                  const std::string& title, double font_size = 11.0);
  // Light grid lines at the ticks across a panel.
  void GridX(const SvgScale& x, double y_top, double y_bottom, const std::vector<double>& ticks);
  void GridY(const SvgScale& y, double x_left, double x_right, const std::vector<double>& ticks);
  // A legend, entries top-down from the top-left corner (x, y); returns its
  // height.
  double Legend(double x, double y, const std::vector<SvgLegendEntry>& entries,
                double font_size = 12.0);

  // Every text box drawn so far (EstimateTextBox), in drawing order.
  const std::vector<SvgRect>& text_boxes() const { return text_boxes_; }

  // Closes open groups and the document; the SVG text.
  std::string Finish();

 private:
  void Open(const char* element);
  void StyleAttributes(const SvgStyle& style);

  double width_, height_;
  std::ostringstream out_;
  int open_groups_ = 0;
  int clip_count_ = 0;
  std::vector<SvgRect> text_boxes_;
};

// Places labels beside points so that none overlaps another label, a
// registered obstacle or the edge of `bounds`: the 8 positions around the
// point are tried at `gap`, then at 2 and 3 times `gap`; if none is free the
// one overlapping least is taken (and `collides` says so).
class SvgLabelPlacer {
 public:
  explicit SvgLabelPlacer(const SvgRect& bounds) : bounds_(bounds) {}
  void AddObstacle(const SvgRect& r) { taken_.push_back(r); }

  struct Placement {
    double x = 0.0, y = 0.0;  // baseline point for Text
    SvgTextStyle style;       // the given style with the chosen anchor
    SvgRect box;
    bool collides = false;
  };
  Placement Place(double x, double y, const std::string& text, const SvgTextStyle& style,
                  double gap);

 private:
  SvgRect bounds_;
  std::vector<SvgRect> taken_;
};

}  // namespace wirepose

#endif  // WIREPOSE_COMMON_SVG_H_
