#include "core/render/draw.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace vantage {
namespace {

constexpr Rgb kGrey{90, 90, 90};
constexpr Rgb kRed{255, 0, 0};

RgbImage Filled(int w, int h, Rgb c) {
  RgbImage img(w, h);
  FillRect(img, 0, 0, w, h, c);
  return img;
}

int CountColour(const RgbImage& img, Rgb c) {
  int n = 0;
  for (int y = 0; y < img.height_px; ++y)
    for (int x = 0; x < img.width_px; ++x) n += PixelAt(img, x, y) == c;
  return n;
}

TEST(FillRect, ChangesExactlyThePixelsInside) {
  RgbImage img = Filled(20, 15, kGrey);
  FillRect(img, 3, 4, 6, 5, kRed);
  for (int y = 0; y < 15; ++y)
    for (int x = 0; x < 20; ++x) {
      const bool inside = x >= 3 && x < 9 && y >= 4 && y < 9;
      EXPECT_EQ(PixelAt(img, x, y), inside ? kRed : kGrey) << x << "," << y;
    }
}

TEST(FillRect, ClipsAtTheBorderAndIgnoresEmptyRects) {
  RgbImage img = Filled(10, 10, kGrey);
  FillRect(img, -5, 8, 8, 100, kRed);  // covers x 0..2, y 8..9
  EXPECT_EQ(CountColour(img, kRed), 3 * 2);
  FillRect(img, 2, 2, 0, 5, kBlack);
  FillRect(img, 2, 2, -3, -3, kBlack);
  FillRect(img, 50, 50, 3, 3, kBlack);
  EXPECT_EQ(CountColour(img, kBlack), 0);
}

TEST(DrawRect, DrawsTheOutlineInwards) {
  RgbImage img = Filled(20, 20, kGrey);
  DrawRect(img, 2, 3, 10, 8, kRed, 2);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) {
      const bool outer = x >= 2 && x < 12 && y >= 3 && y < 11;
      const bool inner = x >= 4 && x < 10 && y >= 5 && y < 9;
      EXPECT_EQ(PixelAt(img, x, y), outer && !inner ? kRed : kGrey) << x << "," << y;
    }
}

TEST(DrawLine, HitsBothEndsAndOnePixelPerColumnWhenFlat) {
  RgbImage img = Filled(30, 20, kGrey);
  DrawLine(img, 2, 3, 25, 12, kRed);
  EXPECT_EQ(PixelAt(img, 2, 3), kRed);
  EXPECT_EQ(PixelAt(img, 25, 12), kRed);
  EXPECT_EQ(CountColour(img, kRed), 25 - 2 + 1);
  for (int x = 2; x <= 25; ++x) {
    int n = 0;
    for (int y = 0; y < 20; ++y) n += PixelAt(img, x, y) == kRed;
    EXPECT_EQ(n, 1) << "column " << x;
  }
  RgbImage thick = Filled(30, 20, kGrey);
  DrawLine(thick, 5, 10, 20, 10, kRed, 3);
  EXPECT_EQ(CountColour(thick, kRed), (20 - 5 + 1 + 2) * 3);
  DrawLine(thick, -10, -10, 100, 100, kRed);  // clipped, no crash
}

TEST(BlendMask, AlphaOneReplacesTheColourExactlyOnTheMask) {
  RgbImage img(8, 6);
  for (std::size_t i = 0; i < img.rgb.size(); ++i) img.rgb[i] = static_cast<unsigned char>(i * 7 % 256);
  const RgbImage before = img;
  LabelImage labels;
  labels.width_px = 8;
  labels.height_px = 6;
  labels.labels.assign(48, 1);
  for (int i : {0, 5, 17, 30, 47}) labels.labels[i] = 4;
  ASSERT_TRUE(BlendMask(img, labels, 4, kRed, 1.0).ok());
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 8; ++x)
      EXPECT_EQ(PixelAt(img, x, y), labels.at(x, y) == 4 ? kRed : PixelAt(before, x, y)) << x << "," << y;
}

TEST(BlendMask, MixesWithAlphaAndRejectsBadInput) {
  RgbImage img = Filled(4, 4, Rgb{100, 200, 0});
  LabelImage labels;
  labels.width_px = 4;
  labels.height_px = 4;
  labels.labels.assign(16, 2);
  ASSERT_TRUE(BlendMask(img, labels, 2, Rgb{200, 0, 255}, 0.5).ok());
  EXPECT_EQ(PixelAt(img, 1, 1), (Rgb{150, 100, 128}));
  ASSERT_TRUE(BlendMask(img, labels, 3, kBlack, 1.0).ok());  // no pixel has label 3
  EXPECT_EQ(PixelAt(img, 1, 1), (Rgb{150, 100, 128}));

  const RgbImage before = img;
  EXPECT_EQ(BlendMask(img, labels, 2, kRed, 1.5).code(), StatusCode::kInvalidArgument);
  labels.width_px = 5;
  const Status st = BlendMask(img, labels, 2, kRed, 1.0);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("5x4"), std::string::npos) << st.message();
  EXPECT_EQ(img.rgb, before.rgb);
}

TEST(Font, CoversPrintableAsciiAndFallsBackToQuestionMark) {
  const std::uint8_t a[7] = {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11};
  EXPECT_TRUE(std::equal(a, a + 7, GlyphRows('A')));
  for (int r = 0; r < 7; ++r) EXPECT_EQ(GlyphRows(' ')[r], 0);
  for (int c = 33; c <= 126; ++c) {
    const std::uint8_t* g = GlyphRows(static_cast<char>(c));
    EXPECT_TRUE(std::any_of(g, g + 7, [](std::uint8_t row) { return row != 0; })) << "glyph " << char(c) << " is blank";
    EXPECT_TRUE(std::all_of(g, g + 7, [](std::uint8_t row) { return row < 32; }))
        << "glyph " << char(c) << " is wider than 5";
  }
  // Glyphs are distinct (a copy-paste slip in the table would repeat one).
  std::map<std::string, char> seen;
  for (int c = 32; c <= 126; ++c) {
    const std::uint8_t* g = GlyphRows(static_cast<char>(c));
    const auto [it, fresh] = seen.emplace(std::string(g, g + 7), static_cast<char>(c));
    EXPECT_TRUE(fresh) << char(c) << " looks like " << it->second;
  }
  EXPECT_EQ(GlyphRows('\t'), GlyphRows('?'));
  EXPECT_EQ(GlyphRows(static_cast<char>(200)), GlyphRows('?'));
}

TEST(DrawText, AnADrawsInsideItsBoxOnly) {
  for (int scale : {1, 3}) {
    RgbImage img = Filled(60, 50, kGrey);
    const int x0 = 11, y0 = 7;
    DrawText(img, x0, y0, "A", kRed, scale);
    int inside = 0, outside = 0;
    for (int y = 0; y < 50; ++y)
      for (int x = 0; x < 60; ++x) {
        if (PixelAt(img, x, y) != kRed) continue;
        const bool in_box = x >= x0 && x < x0 + 5 * scale && y >= y0 && y < y0 + 7 * scale;
        (in_box ? inside : outside)++;
      }
    EXPECT_GT(inside, 0) << "scale " << scale;
    EXPECT_EQ(outside, 0) << "scale " << scale;
    // 'A' has 18 set cells in its 5x7 grid, each scale x scale pixels.
    EXPECT_EQ(inside, 18 * scale * scale) << "scale " << scale;
    EXPECT_EQ(PixelAt(img, x0, y0), kGrey);                        // the rounded top-left corner
    EXPECT_EQ(PixelAt(img, x0, y0 + 6 * scale), kRed);             // bottom of the left leg
  }
}

TEST(DrawText, MeasuresLinesAndClips) {
  EXPECT_EQ(TextWidthPx(""), 0);
  EXPECT_EQ(TextHeightPx(""), 0);
  EXPECT_EQ(TextWidthPx("A"), 5);
  EXPECT_EQ(TextWidthPx("0.62", 2), (4 * 6 - 1) * 2);
  EXPECT_EQ(TextWidthPx("ab\nlonger"), 6 * 6 - 1);
  EXPECT_EQ(TextHeightPx("ab\nlonger", 2), (9 + 7) * 2);
  RgbImage img = Filled(40, 20, kGrey);
  DrawText(img, 0, 0, "xy\nz", kRed);  // the second line starts 9 rows down
  int below = 0;
  for (int y = 9; y < 16; ++y)
    for (int x = 0; x < 5; ++x) below += PixelAt(img, x, y) == kRed;
  EXPECT_GT(below, 0);
  DrawText(img, 35, 15, "clipped text", kRed, 2);  // no crash at the border
  DrawText(img, -20, -3, "\x01\x7f~", kRed);
}

// The bars of a chart: for each run of columns that hold a bar colour, the
// largest count of that colour in one column (the bar's height in pixels).
struct Bar {
  int x0, x1, height_px;
  bool highlighted;
};
std::vector<Bar> FindBars(const RgbImage& chart) {
  std::vector<Bar> bars;
  bool in_bar = false;
  for (int x = 0; x < chart.width_px; ++x) {
    int n = 0;
    bool hl = false;
    for (int y = 0; y < chart.height_px; ++y) {
      const Rgb c = PixelAt(chart, x, y);
      if (c == kBarColour || c == kBarHighlightColour) ++n, hl |= c == kBarHighlightColour;
    }
    if (n > 0 && !in_bar) bars.push_back({x, x, n, hl});
    if (n > 0) bars.back().x1 = x, bars.back().height_px = std::max(bars.back().height_px, n);
    in_bar = n > 0;
  }
  return bars;
}

TEST(BarChart, BarHeightsAreProportionalToValues) {
  const std::vector<double> values = {0.25, 0.5, 1.0, 0.1, 0.62};
  const std::vector<std::string> labels = {"yaw 0", "yaw 60", "yaw 120", "yaw 180", "not"};
  const RgbImage chart = BarChart(labels, values, 2, 400, 300, "belief after 2 views");
  ASSERT_EQ(chart.width_px, 400);
  ASSERT_EQ(chart.height_px, 300);
  const std::vector<Bar> bars = FindBars(chart);
  ASSERT_EQ(bars.size(), values.size());
  const double full_px = bars[2].height_px;  // the bar of value 1
  EXPECT_GT(full_px, 150);
  for (std::size_t i = 0; i < bars.size(); ++i) {
    EXPECT_NEAR(bars[i].height_px, values[i] * full_px, 1.0) << "bar " << i;
    EXPECT_EQ(bars[i].highlighted, i == 2) << "bar " << i;
    if (i > 0) {
      EXPECT_NEAR(bars[i].x1 - bars[i].x0, bars[0].x1 - bars[0].x0, 1) << "bar widths differ";
      EXPECT_GT(bars[i].x0, bars[i - 1].x1 + 1) << "bars touch";
    }
  }
  // Bars stand on one baseline, with the black axis right below them.
  for (const Bar& b : bars) {
    const int cx = (b.x0 + b.x1) / 2;
    int bottom = -1;
    for (int y = 0; y < chart.height_px; ++y) {
      const Rgb c = PixelAt(chart, cx, y);
      if (c == kBarColour || c == kBarHighlightColour) bottom = y;
    }
    EXPECT_EQ(PixelAt(chart, cx, bottom + 1), kBlack);
  }
}

TEST(BarChart, DrawsTitleValuesAndLabelsAndSurvivesOddInput) {
  const RgbImage chart = BarChart({"a", "b"}, {0.3, 0.7}, -1, 200, 150, "title");
  for (const Bar& b : FindBars(chart)) EXPECT_FALSE(b.highlighted);
  // Text (dark grey) above the plot (title), above the bars (values) and below the axis (labels).
  const Rgb text{40, 40, 40};
  int top = 0, bottom = 0;
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 200; ++x) top += PixelAt(chart, x, y) == text;
  for (int y = 150 - 12; y < 150; ++y)
    for (int x = 0; x < 200; ++x) bottom += PixelAt(chart, x, y) == text;
  EXPECT_GT(top, 0);
  EXPECT_GT(bottom, 0);

  // Out-of-range values clamp; NaN is 0; missing labels are blank; an empty chart has axes only.
  const std::vector<Bar> odd = FindBars(BarChart({"x"}, {1.7, -0.2, std::nan(""), 0.5}, 0, 300, 200, ""));
  ASSERT_EQ(odd.size(), 2u);
  EXPECT_NEAR(odd[1].height_px * 2.0, odd[0].height_px, 1.0);
  EXPECT_TRUE(FindBars(BarChart({}, {}, 0, 100, 80, "none")).empty());
  EXPECT_EQ(BarChart({"a"}, {0.5}, 0, 0, 100).width_px, 0);
  BarChart({"a", "b", "c"}, {0.5, 0.5, 0.5}, 1, 12, 10, "too small");  // no crash
  BarChart(std::vector<std::string>(64, "a long label"), std::vector<double>(64, 0.5), 3, 100, 600, "many");
}

TEST(Stack, PadsImagesOfDifferentSizesWithTheBackground) {
  const RgbImage a = Filled(3, 2, kRed), b = Filled(2, 4, kGrey);
  const RgbImage h = HStack({a, b}, 1, kWhite);
  ASSERT_EQ(h.width_px, 3 + 1 + 2);
  ASSERT_EQ(h.height_px, 4);
  EXPECT_EQ(PixelAt(h, 0, 0), kRed);
  EXPECT_EQ(PixelAt(h, 2, 1), kRed);
  EXPECT_EQ(PixelAt(h, 0, 2), kWhite);  // below a
  EXPECT_EQ(PixelAt(h, 3, 0), kWhite);  // the gap
  EXPECT_EQ(PixelAt(h, 4, 3), kGrey);
  EXPECT_EQ(CountColour(h, kRed), 6);
  EXPECT_EQ(CountColour(h, kGrey), 8);

  const RgbImage v = VStack({a, b}, 2, kBlack);
  ASSERT_EQ(v.width_px, 3);
  ASSERT_EQ(v.height_px, 2 + 2 + 4);
  EXPECT_EQ(PixelAt(v, 2, 1), kRed);
  EXPECT_EQ(PixelAt(v, 0, 2), kBlack);  // the gap
  EXPECT_EQ(PixelAt(v, 1, 4), kGrey);
  EXPECT_EQ(PixelAt(v, 2, 4), kBlack);  // right of b
  EXPECT_EQ(CountColour(v, kGrey), 8);

  EXPECT_EQ(HStack({}).width_px, 0);
  EXPECT_EQ(VStack({RgbImage(), a}).height_px, 2);
}

}  // namespace
}  // namespace vantage
