// Test helper: reads back the structure of an SVG written by common/svg.h
// (the viewBox and every <text> with its position, size, anchor, rotation and
// content), so tests can check that labels are present, inside the picture
// and not overlapping, without rendering pixels.
#ifndef WIREPOSE_TESTS_COMMON_SVG_INSPECT_H_
#define WIREPOSE_TESTS_COMMON_SVG_INSPECT_H_

#include <regex>
#include <string>
#include <vector>

#include "common/svg.h"

namespace wirepose {
namespace testing_svg {

struct TextElement {
  std::string text;  // unescaped
  double x = 0, y = 0;
  SvgTextStyle style;
  SvgRect box;  // EstimateTextBox
};

inline std::string Attribute(const std::string& attributes, const std::string& name) {
  const std::regex re("(^|\\s)" + name + "=\"([^\"]*)\"");
  std::smatch m;
  if (std::regex_search(attributes, m, re)) return m[2];
  return "";
}

inline std::string Unescape(std::string s) {
  const std::pair<const char*, const char*> entities[] = {
      {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&apos;", "'"}, {"&amp;", "&"}};
  for (const auto& e : entities) {
    size_t at = 0;
    while ((at = s.find(e.first, at)) != std::string::npos) {
      s.replace(at, std::string(e.first).size(), e.second);
      at += 1;
    }
  }
  return s;
}

// The viewBox of the root element (x, y, width, height).
inline SvgRect ViewBox(const std::string& svg) {
  const std::regex re("<svg[^>]*viewBox=\"([-0-9.]+) ([-0-9.]+) ([-0-9.]+) ([-0-9.]+)\"");
  std::smatch m;
  if (!std::regex_search(svg, m, re)) return {};
  return {std::stod(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4])};
}

inline std::vector<TextElement> Texts(const std::string& svg) {
  std::vector<TextElement> out;
  const std::regex re("<text([^>]*)>([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator();
       ++it) {
    const std::string attributes = (*it)[1];
    TextElement t;
    t.text = Unescape((*it)[2]);
    t.x = std::stod(Attribute(attributes, "x"));
    t.y = std::stod(Attribute(attributes, "y"));
    const std::string size = Attribute(attributes, "font-size");
    t.style = SvgTextStyle(size.empty() ? 16.0 : std::stod(size));  // SVG's default 16
    const std::string anchor = Attribute(attributes, "text-anchor");
    if (anchor == "middle") t.style.anchor = SvgAnchor::kMiddle;
    if (anchor == "end") t.style.anchor = SvgAnchor::kEnd;
    const std::string transform = Attribute(attributes, "transform");
    std::smatch r;
    if (std::regex_search(transform, r, std::regex("rotate\\(([-0-9.]+)")))
      t.style.rotate_deg = std::stod(r[1]);
    t.box = EstimateTextBox(t.x, t.y, t.text, t.style);
    out.push_back(t);
  }
  return out;
}

// Texts whose estimated box leaves the viewBox, as "text (box)" lines.
inline std::vector<std::string> TextsOutside(const std::string& svg) {
  const SvgRect view = ViewBox(svg);
  std::vector<std::string> bad;
  for (const TextElement& t : Texts(svg)) {
    if (!view.Contains(t.box))
      bad.push_back("\"" + t.text + "\" at (" + std::to_string(t.box.x) + ", " +
                    std::to_string(t.box.y) + ") size " + std::to_string(t.box.width) + " x " +
                    std::to_string(t.box.height));
  }
  return bad;
}

// Pairs of texts whose estimated boxes overlap (shrunk by `slack` px each side).
inline std::vector<std::string> OverlappingTexts(const std::string& svg, double slack = 0.5) {
  const std::vector<TextElement> texts = Texts(svg);
  std::vector<std::string> bad;
  for (size_t i = 0; i < texts.size(); ++i)
    for (size_t j = i + 1; j < texts.size(); ++j)
      if (texts[i].box.Grown(-slack).Intersects(texts[j].box.Grown(-slack)))
        bad.push_back("\"" + texts[i].text + "\" and \"" + texts[j].text + "\"");
  return bad;
}

// Elements `<name ...>` whose attributes match the regular expression `attributes`.
inline int CountElements(const std::string& svg, const std::string& name,
                         const std::string& attributes = "") {
  const std::regex re("<" + name + "\\s[^>]*" + attributes);
  return static_cast<int>(
      std::distance(std::sregex_iterator(svg.begin(), svg.end(), re), std::sregex_iterator()));
}

inline int Count(const std::string& svg, const std::string& needle) {
  int n = 0;
  for (size_t at = svg.find(needle); at != std::string::npos; at = svg.find(needle, at + 1)) ++n;
  return n;
}

}  // namespace testing_svg
}  // namespace wirepose

#endif  // WIREPOSE_TESTS_COMMON_SVG_INSPECT_H_
