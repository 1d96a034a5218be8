#include "common/svg.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/common/svg_inspect.h"

namespace wirepose {
namespace {

using testing_svg::Count;
using testing_svg::OverlappingTexts;
using testing_svg::Texts;
using testing_svg::TextsOutside;
using testing_svg::ViewBox;

TEST(Svg, NumbersHaveAtMostTwoDecimalsAndNoTrailingZeros) {
  EXPECT_EQ(SvgNumber(12.5), "12.5");
  EXPECT_EQ(SvgNumber(3.0), "3");
  EXPECT_EQ(SvgNumber(0.126), "0.13");
  EXPECT_EQ(SvgNumber(-0.001), "0");
  EXPECT_EQ(SvgNumber(-2.25), "-2.25");
  EXPECT_EQ(SvgNumber(1e-22), "0");
}

TEST(Svg, TextIsEscaped) {
  EXPECT_EQ(SvgEscape("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;");
  SvgDocument svg(100, 50);
  svg.Text(10, 20, "T<1> & M9", SvgTextStyle(10));
  const std::string out = svg.Finish();
  EXPECT_NE(out.find(">T&lt;1&gt; &amp; M9</text>"), std::string::npos) << out;
  const auto texts = Texts(out);
  ASSERT_EQ(texts.size(), 1u);
  EXPECT_EQ(texts[0].text, "T<1> & M9");
}

TEST(Svg, DocumentHasViewBoxAndClosesGroups) {
  SvgDocument svg(320.5, 200);
  svg.BeginGroup(svg.ClipRect({0, 0, 10, 10}));
  svg.BeginGroup();
  svg.Circle(5, 5, 2, SvgStyle::Filled("red"));
  const std::string out = svg.Finish();
  const SvgRect view = ViewBox(out);
  EXPECT_EQ(view.width, 320.5);
  EXPECT_EQ(view.height, 200);
  EXPECT_EQ(Count(out, "<g"), 2);
  EXPECT_EQ(Count(out, "</g>"), 2);
  EXPECT_EQ(out.substr(out.size() - 7), "</svg>\n");
  EXPECT_NE(out.find("clip-path=\"url(#clip1)\""), std::string::npos);
}

TEST(Svg, NonFiniteShapesAreNotDrawnAndPolylinesBreak) {
  SvgDocument svg(100, 100);
  svg.Circle(NAN, 1, 1, SvgStyle::Filled("red"));
  svg.Line(0, 0, INFINITY, 1, SvgStyle::Line("black"));
  svg.Text(NAN, 1, "x", SvgTextStyle());
  svg.Polyline({{0, 0}, {1, 1}, {NAN, 2}, {3, 3}, {4, 4}, {5, 5}}, SvgStyle::Line("black"));
  const std::string out = svg.Finish();
  EXPECT_EQ(Count(out, "<circle"), 0);
  EXPECT_EQ(Count(out, "<line"), 0);
  EXPECT_EQ(Count(out, "<text"), 0);
  EXPECT_EQ(Count(out, "<polyline"), 2);  // {0,1} and {3,4,5}
  EXPECT_EQ(out.find("nan"), std::string::npos);
  EXPECT_EQ(out.find("inf"), std::string::npos);
}

TEST(Svg, NiceTicksAreRoundAndCoverTheRange) {
  // 0..73 s in at most 8 ticks: step 10 (0, 10, ..., 70); step 5 would give 15.
  const std::vector<double> t = NiceTicks(0, 73, 8);
  ASSERT_EQ(t.size(), 8u);
  EXPECT_EQ(t.front(), 0);
  EXPECT_EQ(t.back(), 70);
  const std::vector<double> e = NiceTicks(-0.37, 0.41, 5);  // step 0.2: -0.2 .. 0.4
  ASSERT_EQ(e.size(), 4u);
  EXPECT_NEAR(e[0], -0.2, 1e-12);
  EXPECT_EQ(e[1], 0.0);
  EXPECT_NEAR(e[3], 0.4, 1e-12);
  EXPECT_TRUE(NiceTicks(1, 1, 5).empty());
  EXPECT_TRUE(NiceTicks(0, NAN, 5).empty());
  EXPECT_EQ(TickLabel(0.4, 0.2), "0.4");
  EXPECT_EQ(TickLabel(-0.0000001, 0.2), "0.0");
  EXPECT_EQ(TickLabel(70, 10), "70");
  EXPECT_EQ(TickLabel(0.25, 0.25), "0.25");
  EXPECT_EQ(TickLabel(2.5, 2.5), "2.5");
}

TEST(Svg, TextBoxFollowsAnchorAndRotation) {
  const SvgTextStyle s(10);
  // "abcd": 4 x 0.6 x 10 = 24 px wide, 8 px above the baseline, 2.5 below.
  SvgRect b = EstimateTextBox(100, 50, "abcd", s);
  EXPECT_DOUBLE_EQ(b.x, 100);
  EXPECT_DOUBLE_EQ(b.width, 24);
  EXPECT_DOUBLE_EQ(b.y, 42);
  EXPECT_DOUBLE_EQ(b.height, 10.5);
  b = EstimateTextBox(100, 50, "abcd", s.Anchor(SvgAnchor::kEnd));
  EXPECT_DOUBLE_EQ(b.x, 76);
  b = EstimateTextBox(100, 50, "abcd", s.Anchor(SvgAnchor::kMiddle).Rotate(-90));
  // Reads upwards: x from 100 - 8 to 100 + 2.5, y centred on 50.
  EXPECT_DOUBLE_EQ(b.x, 92);
  EXPECT_DOUBLE_EQ(b.width, 10.5);
  EXPECT_DOUBLE_EQ(b.y, 38);
  EXPECT_DOUBLE_EQ(b.height, 24);
  // UTF-8: code points, not bytes ("±" is two bytes).
  EXPECT_DOUBLE_EQ(EstimateTextWidth("±1", 10), 12);
}

TEST(Svg, WrapTextKeepsLinesWithinWidth) {
  const std::string text = "the quick brown fox jumps over the lazy dog again and again";
  const auto lines = WrapText(text, 100, 10);  // 16 characters per line at most
  ASSERT_GT(lines.size(), 3u);
  std::string joined;
  for (const auto& l : lines) {
    EXPECT_LE(EstimateTextWidth(l, 10), 100) << l;
    joined += (joined.empty() ? "" : " ") + l;
  }
  EXPECT_EQ(joined, text);
}

TEST(Svg, ThinningAndEnvelopeKeepEndsAndSpikes) {
  std::vector<SvgPoint> pts;
  for (int i = 0; i <= 1000; ++i) pts.push_back({i * 0.1, i == 500 ? 90.0 : 10.0});
  const auto thin = ThinPoints(pts, 1.0);
  EXPECT_LT(thin.size(), 150u);
  EXPECT_EQ(thin.front().x, 0);
  EXPECT_EQ(thin.back().x, 100);
  const auto env = ColumnEnvelope(pts);
  // 101 pixel columns (0..100); the spike at x = 50 makes column 50 two points.
  EXPECT_EQ(env.size(), 102u);
  double top = 0;
  for (const auto& p : env) top = std::max(top, p.y);
  EXPECT_EQ(top, 90);
}

TEST(Svg, AxesKeepTheirLabelsApartAndInside) {
  SvgDocument svg(400, 300);
  const SvgScale x{0, 73, 60, 380}, y{-1.5, 1.5, 250, 40};
  const double bottom = svg.BottomAxis(x, 250, NiceTicks(0, 73, 8), "t (s)");
  const double left = svg.LeftAxis(y, 60, NiceTicks(-1.5, 1.5, 7), "heading error (deg)");
  const std::string out = svg.Finish();
  EXPECT_LT(bottom, 300);
  EXPECT_GT(left, 0);
  EXPECT_TRUE(TextsOutside(out).empty()) << TextsOutside(out)[0];
  EXPECT_TRUE(OverlappingTexts(out).empty()) << OverlappingTexts(out)[0];
  // The axis title sits below every tick label (the "t = 0.0 s" overlap).
  double lowest_tick = 0, title_top = 0;
  for (const auto& t : Texts(out)) {
    if (t.text == "t (s)") title_top = t.box.y;
    if (t.text == "70") lowest_tick = t.box.bottom();
  }
  EXPECT_GT(title_top, lowest_tick);
}

TEST(Svg, LabelPlacerAvoidsCollisions) {
  SvgLabelPlacer placer({0, 0, 200, 200});
  SvgDocument svg(200, 200);
  // Five labels on nearly the same point, and one at the right edge.
  for (int i = 0; i < 5; ++i) {
    const auto p = placer.Place(100, 100 + i, "M" + std::to_string(9 + i), SvgTextStyle(11), 5);
    EXPECT_FALSE(p.collides);
    svg.Text(p.x, p.y, "M" + std::to_string(9 + i), p.style);
  }
  const auto edge = placer.Place(198, 40, "A long label", SvgTextStyle(11), 5);
  EXPECT_FALSE(edge.collides);
  EXPECT_EQ(edge.style.anchor, SvgAnchor::kEnd);  // it must go to the left of the point
  svg.Text(edge.x, edge.y, "A long label", edge.style);
  const std::string out = svg.Finish();
  EXPECT_TRUE(OverlappingTexts(out, 0).empty()) << OverlappingTexts(out, 0)[0];
  EXPECT_TRUE(TextsOutside(out).empty());
}

TEST(Svg, LegendDrawsOneSwatchAndLabelPerEntry) {
  SvgDocument svg(300, 100);
  SvgLegendEntry line{"truth", SvgLegendEntry::Kind::kLine, SvgStyle::Line("#000", 2)};
  SvgLegendEntry marker{"alarm", SvgLegendEntry::Kind::kMarker, SvgStyle::Filled("red")};
  marker.marker = SvgMarker::kTriangle;
  SvgLegendEntry band{"2 sigma", SvgLegendEntry::Kind::kBand, SvgStyle::Filled("#cde")};
  const double h = svg.Legend(10, 10, {line, marker, band}, 12);
  const std::string out = svg.Finish();
  EXPECT_NEAR(h, 3 * 16.8, 1e-9);
  EXPECT_EQ(Count(out, "<text"), 3);
  EXPECT_EQ(Count(out, "<line"), 1);
  EXPECT_EQ(Count(out, "<polygon"), 1);
  EXPECT_EQ(Count(out, "<rect"), 2);  // background + band
}

}  // namespace
}  // namespace wirepose
