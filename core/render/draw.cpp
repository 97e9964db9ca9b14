#include "core/render/draw.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace vantage {
namespace {

// The 5×7 font, printable ASCII 32 (space) .. 126 (~). One byte per row, top
// row first; bit 4 is the leftmost column, bit 0 the rightmost.
constexpr int kFirstGlyph = 32, kLastGlyph = 126;
constexpr std::uint8_t kFont[kLastGlyph - kFirstGlyph + 1][kGlyphHeightPx] = {
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00},  // space
    {0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04},  // !
    {0x0A, 0x0A, 0x0A, 0x00, 0x00, 0x00, 0x00},  // "
    {0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A},  // #
    {0x04, 0x0F, 0x14, 0x0E, 0x05, 0x1E, 0x04},  // $
    {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03},  // %
    {0x0C, 0x12, 0x14, 0x08, 0x15, 0x12, 0x0D},  // &
    {0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00},  // '
    {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02},  // (
    {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08},  // )
    {0x00, 0x04, 0x15, 0x0E, 0x15, 0x04, 0x00},  // *
    {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00},  // +
    {0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08},  // ,
    {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00},  // -
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C},  // .
    {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00},  // /
    {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E},  // 0
    {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},  // 1
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F},  // 2
    {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E},  // 3
    {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02},  // 4
    {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},  // 5
    {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E},  // 6
    {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},  // 7
    {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E},  // 8
    {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C},  // 9
    {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00},  // :
    {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x04, 0x08},  // ;
    {0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02},  // <
    {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00},  // =
    {0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08},  // >
    {0x0E, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04},  // ?
    {0x0E, 0x11, 0x01, 0x0D, 0x15, 0x15, 0x0E},  // @
    {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},  // A
    {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E},  // B
    {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E},  // C
    {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C},  // D
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F},  // E
    {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10},  // F
    {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F},  // G
    {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},  // H
    {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E},  // I
    {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C},  // J
    {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11},  // K
    {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F},  // L
    {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11},  // M
    {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11},  // N
    {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E},  // O
    {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10},  // P
    {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D},  // Q
    {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11},  // R
    {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E},  // S
    {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},  // T
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E},  // U
    {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04},  // V
    {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A},  // W
    {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11},  // X
    {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04},  // Y
    {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F},  // Z
    {0x0E, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0E},  // [
    {0x00, 0x10, 0x08, 0x04, 0x02, 0x01, 0x00},  // backslash
    {0x0E, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0E},  // ]
    {0x04, 0x0A, 0x11, 0x00, 0x00, 0x00, 0x00},  // ^
    {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F},  // _
    {0x08, 0x04, 0x02, 0x00, 0x00, 0x00, 0x00},  // `
    {0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F},  // a
    {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E},  // b
    {0x00, 0x00, 0x0E, 0x10, 0x10, 0x11, 0x0E},  // c
    {0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F},  // d
    {0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E},  // e
    {0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08},  // f
    {0x00, 0x0F, 0x11, 0x11, 0x0F, 0x01, 0x0E},  // g
    {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11},  // h
    {0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E},  // i
    {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0C},  // j
    {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12},  // k
    {0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E},  // l
    {0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11},  // m
    {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11},  // n
    {0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E},  // o
    {0x00, 0x00, 0x1E, 0x11, 0x1E, 0x10, 0x10},  // p
    {0x00, 0x00, 0x0D, 0x13, 0x0F, 0x01, 0x01},  // q
    {0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10},  // r
    {0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E},  // s
    {0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06},  // t
    {0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0D},  // u
    {0x00, 0x00, 0x11, 0x11, 0x11, 0x0A, 0x04},  // v
    {0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0A},  // w
    {0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11},  // x
    {0x00, 0x00, 0x11, 0x11, 0x0F, 0x01, 0x0E},  // y
    {0x00, 0x00, 0x1F, 0x02, 0x04, 0x08, 0x1F},  // z
    {0x02, 0x04, 0x04, 0x08, 0x04, 0x04, 0x02},  // {
    {0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},  // |
    {0x08, 0x04, 0x04, 0x02, 0x04, 0x04, 0x08},  // }
    {0x00, 0x00, 0x08, 0x15, 0x02, 0x00, 0x00},  // ~
};

void Put(RgbImage& image, int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= image.width_px || y >= image.height_px) return;
  unsigned char* p = image.at(x, y);
  p[0] = c.r, p[1] = c.g, p[2] = c.b;
}

// The lines of `text` ('\n' separates them).
std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines(1);
  for (char c : text) {
    if (c == '\n') lines.emplace_back();
    else lines.back() += c;
  }
  return lines;
}

int LineWidthPx(std::size_t chars, int scale) {
  return chars == 0 ? 0 : (static_cast<int>(chars) * kGlyphAdvancePx - (kGlyphAdvancePx - kGlyphWidthPx)) * scale;
}

// The longest prefix of `text` (one line) that is at most max_width_px wide.
std::string Fit(const std::string& text, int max_width_px, int scale) {
  std::size_t n = text.size();
  while (n > 0 && LineWidthPx(n, scale) > max_width_px) --n;
  return text.substr(0, n);
}

// Layout of BarChart, all in pixels.
constexpr Rgb kTextColour{40, 40, 40};
constexpr Rgb kAxisColour{0, 0, 0};
constexpr Rgb kGridColour{225, 225, 225};
constexpr double kBarFill = 0.7;  // fraction of its slot a bar covers

}  // namespace

Rgb LabelRgb(unsigned label) {
  unsigned char c[3];
  LabelColour(label, c);
  return {c[0], c[1], c[2]};
}

Rgb PixelAt(const RgbImage& image, int x, int y) {
  if (x < 0 || y < 0 || x >= image.width_px || y >= image.height_px) return kBlack;
  const unsigned char* p = &image.rgb[(static_cast<std::size_t>(y) * image.width_px + x) * 3];
  return {p[0], p[1], p[2]};
}

void FillRect(RgbImage& image, int x, int y, int width, int height, Rgb colour) {
  const int x0 = std::max(x, 0), y0 = std::max(y, 0);
  const int x1 = std::min<long>(static_cast<long>(x) + width, image.width_px);
  const int y1 = std::min<long>(static_cast<long>(y) + height, image.height_px);
  for (int v = y0; v < y1; ++v)
    for (int u = x0; u < x1; ++u) {
      unsigned char* p = image.at(u, v);
      p[0] = colour.r, p[1] = colour.g, p[2] = colour.b;
    }
}

void DrawRect(RgbImage& image, int x, int y, int width, int height, Rgb colour, int thickness) {
  if (width <= 0 || height <= 0 || thickness <= 0) return;
  const int tx = std::min(thickness, width), ty = std::min(thickness, height);
  FillRect(image, x, y, width, ty, colour);                            // top
  FillRect(image, x, y + height - ty, width, ty, colour);              // bottom
  FillRect(image, x, y + ty, tx, height - 2 * ty, colour);             // left
  FillRect(image, x + width - tx, y + ty, tx, height - 2 * ty, colour);  // right
}

void DrawLine(RgbImage& image, int x0, int y0, int x1, int y1, Rgb colour, int thickness) {
  if (thickness <= 0) return;
  const int lo = -(thickness - 1) / 2;
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int err = dx + dy;
  for (;;) {
    if (thickness == 1) Put(image, x0, y0, colour);
    else FillRect(image, x0 + lo, y0 + lo, thickness, thickness, colour);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) err += dy, x0 += sx;
    if (e2 <= dx) err += dx, y0 += sy;
  }
}

Status BlendMask(RgbImage& image, const LabelImage& labels, std::uint16_t value, Rgb colour, double alpha) {
  if (labels.width_px != image.width_px || labels.height_px != image.height_px ||
      labels.labels.size() != static_cast<std::size_t>(image.width_px) * image.height_px)
    return InvalidArgument("BlendMask: the label image is " + std::to_string(labels.width_px) + "x" +
                           std::to_string(labels.height_px) + ", the image " + std::to_string(image.width_px) + "x" +
                           std::to_string(image.height_px));
  if (!(alpha >= 0 && alpha <= 1))
    return InvalidArgument("BlendMask: alpha must be in [0, 1] (got " + std::to_string(alpha) + ")");
  const double tint[3] = {alpha * colour.r, alpha * colour.g, alpha * colour.b};
  for (std::size_t i = 0; i < labels.labels.size(); ++i) {
    if (labels.labels[i] != value) continue;
    for (int k = 0; k < 3; ++k) {
      unsigned char& p = image.rgb[i * 3 + k];
      p = static_cast<unsigned char>(std::clamp(std::lround((1 - alpha) * p + tint[k]), 0L, 255L));
    }
  }
  return Status::Ok();
}

const std::uint8_t* GlyphRows(char c) {
  const int i = static_cast<unsigned char>(c);
  return kFont[(i < kFirstGlyph || i > kLastGlyph ? '?' : i) - kFirstGlyph];
}

void DrawText(RgbImage& image, int x, int y, const std::string& text, Rgb colour, int scale) {
  if (scale < 1) return;
  int line_y = y;
  for (const std::string& line : Lines(text)) {
    int gx = x;
    for (char c : line) {
      const std::uint8_t* rows = GlyphRows(c);
      for (int r = 0; r < kGlyphHeightPx; ++r)
        for (int col = 0; col < kGlyphWidthPx; ++col)
          if (rows[r] & (1u << (kGlyphWidthPx - 1 - col)))
            FillRect(image, gx + col * scale, line_y + r * scale, scale, scale, colour);
      gx += kGlyphAdvancePx * scale;
    }
    line_y += kLineHeightPx * scale;
  }
}

int TextWidthPx(const std::string& text, int scale) {
  if (scale < 1) return 0;
  int w = 0;
  for (const std::string& line : Lines(text)) w = std::max(w, LineWidthPx(line.size(), scale));
  return w;
}

int TextHeightPx(const std::string& text, int scale) {
  if (text.empty() || scale < 1) return 0;
  const int lines = static_cast<int>(Lines(text).size());
  return ((lines - 1) * kLineHeightPx + kGlyphHeightPx) * scale;
}

RgbImage BarChart(const std::vector<std::string>& labels, const std::vector<double>& values, int highlight_index,
                  int width_px, int height_px, const std::string& title) {
  if (width_px < 1 || height_px < 1) return {};
  RgbImage img(width_px, height_px, 255);
  const int s = height_px < 360 ? 1 : height_px < 540 ? 2 : 3;
  const int pad = 4 * s;

  // Title, centred; smaller or cut when it does not fit.
  int title_h = 0;
  if (!title.empty()) {
    const int ts = TextWidthPx(title, s) <= width_px - 2 * pad ? s : 1;
    const std::string t = Fit(title, width_px - 2 * pad, ts);
    DrawText(img, (width_px - TextWidthPx(t, ts)) / 2, pad, t, kTextColour, ts);
    title_h = kGlyphHeightPx * ts + pad;
  }

  // Plot area: the axis row, the top of a bar of value 1, the x range of bars.
  const int plot_top = pad + title_h + kLineHeightPx * s;  // room for the value above a full bar
  const int axis_y = height_px - pad - kGlyphHeightPx * s - 2 * s - 1;
  const int axis_x = pad + TextWidthPx("0.5", s) + 3 * s;
  const int plot_x0 = axis_x + 1 + s, plot_x1 = width_px - pad;
  const int plot_h = axis_y - plot_top;
  if (plot_h < 1 || plot_x1 <= plot_x0) return img;

  // Grid, ticks and tick labels at 0, 0.5, 1; the axes.
  for (const auto& [t, text] : {std::pair{0.0, "0"}, {0.5, "0.5"}, {1.0, "1"}}) {
    const int y = axis_y - static_cast<int>(std::lround(t * plot_h));
    if (t > 0) FillRect(img, axis_x + 1, y, plot_x1 - axis_x - 1, 1, kGridColour);
    FillRect(img, axis_x - 2 * s, y, 2 * s, 1, kAxisColour);
    DrawText(img, axis_x - 3 * s - TextWidthPx(text, s), y - kGlyphHeightPx * s / 2, text, kTextColour, s);
  }
  FillRect(img, axis_x, plot_top, 1, axis_y - plot_top + 1, kAxisColour);
  FillRect(img, axis_x, axis_y, plot_x1 - axis_x, 1, kAxisColour);

  const int n = static_cast<int>(values.size());
  if (n == 0) return img;
  const double slot = static_cast<double>(plot_x1 - plot_x0) / n;
  const int slot_px = std::max(1, static_cast<int>(slot));
  // Labels: at scale s when all of them fit their slot, else at 1 and cut.
  int label_s = s;
  for (int i = 0; i < n && i < static_cast<int>(labels.size()); ++i)
    if (TextWidthPx(labels[i], s) > slot_px) label_s = 1;
  for (int i = 0; i < n; ++i) {
    const double v = std::isnan(values[i]) ? 0.0 : std::clamp(values[i], 0.0, 1.0);
    const int bx0 = plot_x0 + static_cast<int>(std::lround(i * slot + (1 - kBarFill) / 2 * slot));
    const int bx1 = plot_x0 + static_cast<int>(std::lround((i + 1) * slot - (1 - kBarFill) / 2 * slot));
    const int bw = std::max(1, bx1 - bx0), cx = bx0 + bw / 2;
    const int h = static_cast<int>(std::lround(v * plot_h));
    FillRect(img, bx0, axis_y - h, bw, h, i == highlight_index ? kBarHighlightColour : kBarColour);

    char value_text[16];
    std::snprintf(value_text, sizeof value_text, "%.2f", v);
    const int vs = TextWidthPx(value_text, s) <= slot_px ? s : 1;
    DrawText(img, cx - TextWidthPx(value_text, vs) / 2, axis_y - h - 2 * s - kGlyphHeightPx * vs, value_text,
             kTextColour, vs);
    if (i < static_cast<int>(labels.size())) {
      const std::string label = Fit(labels[i], slot_px, label_s);
      DrawText(img, cx - TextWidthPx(label, label_s) / 2, axis_y + 1 + 2 * s, label, kTextColour, label_s);
    }
  }
  return img;
}

namespace {

// Copies src into dst with its top-left corner at (x, y), clipped.
void Blit(RgbImage& dst, const RgbImage& src, int x, int y) {
  for (int v = 0; v < src.height_px; ++v) {
    const int dv = y + v;
    if (dv < 0 || dv >= dst.height_px) continue;
    const int u0 = std::max(0, -x), u1 = std::min(src.width_px, dst.width_px - x);
    if (u1 <= u0) continue;
    std::memcpy(dst.at(x + u0, dv), &src.rgb[(static_cast<std::size_t>(v) * src.width_px + u0) * 3],
                static_cast<std::size_t>(u1 - u0) * 3);
  }
}

RgbImage Stack(const std::vector<RgbImage>& images, int gap_px, Rgb background, bool horizontal) {
  if (images.empty()) return {};
  gap_px = std::max(gap_px, 0);
  int along = 0, across = 0;
  for (const RgbImage& i : images) {
    along += horizontal ? i.width_px : i.height_px;
    across = std::max(across, horizontal ? i.height_px : i.width_px);
  }
  along += gap_px * (static_cast<int>(images.size()) - 1);
  RgbImage out(horizontal ? along : across, horizontal ? across : along);
  FillRect(out, 0, 0, out.width_px, out.height_px, background);
  int pos = 0;
  for (const RgbImage& i : images) {
    Blit(out, i, horizontal ? pos : 0, horizontal ? 0 : pos);
    pos += (horizontal ? i.width_px : i.height_px) + gap_px;
  }
  return out;
}

}  // namespace

RgbImage HStack(const std::vector<RgbImage>& images, int gap_px, Rgb background) {
  return Stack(images, gap_px, background, true);
}

RgbImage VStack(const std::vector<RgbImage>& images, int gap_px, Rgb background) {
  return Stack(images, gap_px, background, false);
}

}  // namespace vantage
