#pragma once
// Drawing on RgbImage, for the pictures the demos and benches write: filled
// and outlined rectangles, lines, a label mask tinted over an image, text in a
// built-in 5×7 bitmap font (printable ASCII 32..126), a bar chart of values in
// [0, 1] (e.g. a belief over hypotheses), and images stacked side by side or
// on top of each other.
//
// Pixel (x, y) is column x, row y, origin at the top-left corner. Every
// function clips to the image: drawing outside it is not an error, and
// negative sizes draw nothing.

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/render/depth_image.h"
#include "core/render/image_io.h"

namespace vantage {

struct Rgb {
  unsigned char r = 0, g = 0, b = 0;
};
inline bool operator==(Rgb a, Rgb b) { return a.r == b.r && a.g == b.g && a.b == b.b; }
inline bool operator!=(Rgb a, Rgb b) { return !(a == b); }

constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kWhite{255, 255, 255};
// The colour previews give a label (LabelColour in image_io.h).
Rgb LabelRgb(unsigned label);
// The colour of pixel (x, y); black outside the image.
Rgb PixelAt(const RgbImage& image, int x, int y);

// Pixels x..x+width-1 × y..y+height-1.
void FillRect(RgbImage& image, int x, int y, int width, int height, Rgb colour);
// The outline of that rectangle, `thickness` pixels drawn inwards.
void DrawRect(RgbImage& image, int x, int y, int width, int height, Rgb colour, int thickness = 1);
// From (x0, y0) to (x1, y1), both ends included (Bresenham); a thicker line
// stamps a thickness × thickness square centred on each point.
void DrawLine(RgbImage& image, int x0, int y0, int x1, int y1, Rgb colour, int thickness = 1);
// Tints every pixel whose label equals `value`: out = (1 − alpha)·in + alpha·colour,
// rounded (alpha 1 replaces the colour). INVALID_ARGUMENT when the label image
// is not the size of the image or alpha is outside [0, 1].
Status BlendMask(RgbImage& image, const LabelImage& labels, std::uint16_t value, Rgb colour, double alpha);

// The bitmap font: each glyph is kGlyphWidthPx × kGlyphHeightPx pixels times
// `scale`; characters advance by kGlyphAdvancePx·scale, lines by kLineHeightPx·scale.
constexpr int kGlyphWidthPx = 5;
constexpr int kGlyphHeightPx = 7;
constexpr int kGlyphAdvancePx = 6;
constexpr int kLineHeightPx = 9;
// The 7 rows of a glyph, top first, bit 4 = leftmost column; characters
// outside 32..126 get the glyph of '?'.
const std::uint8_t* GlyphRows(char c);
// Draws `text` with the top-left corner of its first glyph at (x, y); '\n'
// starts a new line. scale < 1 draws nothing.
void DrawText(RgbImage& image, int x, int y, const std::string& text, Rgb colour, int scale = 1);
// The size of the box DrawText covers (the widest line; 0 for empty text),
// without the spacing after the last character or below the last line.
int TextWidthPx(const std::string& text, int scale = 1);
int TextHeightPx(const std::string& text, int scale = 1);

// Bar colours of BarChart, for pictures and tests that look for the bars.
constexpr Rgb kBarColour{70, 130, 180};
constexpr Rgb kBarHighlightColour{230, 85, 13};
// A bar chart on white: `title` at the top, one bar per value (clamped to
// [0, 1]; NaN counts as 0) with its value ("0.62") above it and its label
// below the axis (cut to the bar's slot), a y axis with ticks 0, 0.5 and 1.
// The bar at highlight_index (none when out of range, e.g. -1) gets
// kBarHighlightColour, the others kBarColour. A bar's height in pixels is
// round(value × the plot height), so heights are proportional to values.
// The text scale grows with height_px (1 below 360 px, 2 below 540, then 3).
// Fewer labels than values leave the rest blank. An empty image when width_px
// or height_px is < 1.
RgbImage BarChart(const std::vector<std::string>& labels, const std::vector<double>& values, int highlight_index,
                  int width_px, int height_px, const std::string& title = "");

// Images side by side (tops aligned) or one above the other (left edges
// aligned), `gap_px` between neighbours; what no image covers is `background`.
RgbImage HStack(const std::vector<RgbImage>& images, int gap_px = 0, Rgb background = kWhite);
RgbImage VStack(const std::vector<RgbImage>& images, int gap_px = 0, Rgb background = kWhite);

}  // namespace vantage
