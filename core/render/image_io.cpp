#include "core/render/image_io.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

namespace vantage {
namespace {

struct FileCloser {
  void operator()(FILE* f) const {
    if (f) std::fclose(f);
  }
};

// Writes rows of `bit_depth`-bit samples (8 or 16, host order for 16) with
// `channels` channels (1 grey, 3 RGB).
Status WritePng(const std::string& path, int w, int h, int channels, int bit_depth, const void* data) {
  std::unique_ptr<FILE, FileCloser> f(std::fopen(path.c_str(), "wb"));
  if (!f) return NotFound("cannot open '" + path + "' for writing: " + std::strerror(errno));
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    return Internal("libpng could not allocate a writer");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return Internal("libpng failed while writing '" + path + "'");
  }
  png_init_io(png, f.get());
  png_set_IHDR(png, info, w, h, bit_depth, channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (bit_depth == 16) png_set_swap(png);  // PNG is big-endian; our samples are little-endian
  const size_t row_bytes = static_cast<size_t>(w) * channels * (bit_depth / 8);
  for (int v = 0; v < h; ++v)
    png_write_row(png, static_cast<png_const_bytep>(data) + v * row_bytes);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return Status::Ok();
}

// Turbo colour map (Mikhailov 2019), polynomial approximation; t in [0, 1].
void Turbo(double t, unsigned char rgb[3]) {
  t = std::clamp(t, 0.0, 1.0);
  const double r = 0.13572138 + t * (4.61539260 + t * (-42.66032258 + t * (132.13108234 + t * (-152.94239396 + t * 59.28637943))));
  const double g = 0.09140261 + t * (2.19418839 + t * (4.84296658 + t * (-14.18503333 + t * (4.27729857 + t * 2.82956604))));
  const double b = 0.10667330 + t * (12.64194608 + t * (-60.58204836 + t * (110.36276771 + t * (-89.90310912 + t * 27.34824973))));
  rgb[0] = static_cast<unsigned char>(std::clamp(r, 0.0, 1.0) * 255);
  rgb[1] = static_cast<unsigned char>(std::clamp(g, 0.0, 1.0) * 255);
  rgb[2] = static_cast<unsigned char>(std::clamp(b, 0.0, 1.0) * 255);
}

}  // namespace

void LabelColour(unsigned label, unsigned char rgb[3]) {
  static const unsigned char kPalette[][3] = {
      {0, 0, 0},       {170, 160, 150}, {230, 25, 75},  {60, 180, 75},   {255, 225, 25}, {0, 130, 200},
      {245, 130, 48},  {145, 30, 180},  {70, 240, 240}, {240, 50, 230},  {210, 245, 60}, {250, 190, 212},
      {0, 128, 128},   {220, 190, 255}, {170, 110, 40}, {255, 250, 200}, {128, 0, 0},    {170, 255, 195},
      {128, 128, 0},   {255, 215, 180}, {0, 0, 128},    {128, 128, 128}};
  constexpr unsigned n = sizeof(kPalette) / sizeof(kPalette[0]);
  const unsigned i = label == 0 ? 0 : 1 + (label - 1) % (n - 1);
  std::memcpy(rgb, kPalette[i], 3);
}

Status WriteRgbPng(const RgbImage& image, const std::string& path) {
  if (image.width_px <= 0 || image.height_px <= 0) return InvalidArgument("cannot write an empty image to '" + path + "'");
  return WritePng(path, image.width_px, image.height_px, 3, 8, image.rgb.data());
}

Status WriteDepthPng(const DepthImage& depth, const std::string& path) {
  if (depth.width_px <= 0 || depth.height_px <= 0) return InvalidArgument("cannot write an empty depth image to '" + path + "'");
  std::vector<std::uint16_t> mm(depth.depth_m.size());
  for (size_t i = 0; i < mm.size(); ++i)
    mm[i] = static_cast<std::uint16_t>(std::clamp(std::lround(depth.depth_m[i] * 1000.0), 0L, 65535L));
  return WritePng(path, depth.width_px, depth.height_px, 1, 16, mm.data());
}

Result<DepthImage> ReadDepthPng(const std::string& path) {
  std::unique_ptr<FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  if (!f) return NotFound("depth image '" + path + "' does not exist or cannot be read");
  unsigned char sig[8];
  if (std::fread(sig, 1, 8, f.get()) != 8 || png_sig_cmp(sig, 0, 8)) return DataLoss("'" + path + "' is not a PNG file");
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, &info, nullptr);
    return Internal("libpng could not allocate a reader");
  }
  DepthImage depth;
  std::vector<std::uint16_t> row;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return DataLoss("'" + path + "' is a corrupt PNG file");
  }
  png_init_io(png, f.get());
  png_set_sig_bytes(png, 8);
  png_read_info(png, info);
  const int w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int bits = png_get_bit_depth(png, info), type = png_get_color_type(png, info);
  if (type != PNG_COLOR_TYPE_GRAY || bits != 16) {
    png_destroy_read_struct(&png, &info, nullptr);
    return InvalidArgument("'" + path + "' is not a 16-bit grey depth PNG (millimetres)");
  }
  png_set_swap(png);
  depth.width_px = w;
  depth.height_px = h;
  depth.depth_m.resize(static_cast<size_t>(w) * h);
  row.resize(w);
  for (int v = 0; v < h; ++v) {
    png_read_row(png, reinterpret_cast<png_bytep>(row.data()), nullptr);
    for (int u = 0; u < w; ++u) depth.depth_m[static_cast<size_t>(v) * w + u] = row[u] / 1000.0f;
  }
  png_destroy_read_struct(&png, &info, nullptr);
  return depth;
}

RgbImage DepthPreview(const DepthImage& depth, double near_m, double far_m) {
  if (!(near_m < far_m)) {
    near_m = 1e30, far_m = 0;
    for (float d : depth.depth_m)
      if (d > 0) near_m = std::min<double>(near_m, d), far_m = std::max<double>(far_m, d);
    if (!(near_m < far_m)) near_m = 0, far_m = 1;
  }
  RgbImage img(depth.width_px, depth.height_px);
  for (int v = 0; v < depth.height_px; ++v)
    for (int u = 0; u < depth.width_px; ++u) {
      const float d = depth.at(u, v);
      if (d > 0) Turbo(1.0 - (d - near_m) / (far_m - near_m), img.at(u, v));
    }
  return img;
}

RgbImage LabelPreview(const LabelImage& labels, const std::vector<float>& shade) {
  RgbImage img(labels.width_px, labels.height_px);
  const bool shaded = shade.size() == labels.labels.size();
  for (int v = 0; v < labels.height_px; ++v)
    for (int u = 0; u < labels.width_px; ++u) {
      const size_t i = static_cast<size_t>(v) * labels.width_px + u;
      if (!labels.labels[i]) continue;
      unsigned char c[3];
      LabelColour(labels.labels[i], c);
      const double s = shaded ? 0.25 + 0.75 * std::clamp<double>(shade[i], 0, 1) : 1.0;
      for (int k = 0; k < 3; ++k) img.at(u, v)[k] = static_cast<unsigned char>(c[k] * s);
    }
  return img;
}

Status WriteDepthPreviewPng(const DepthImage& depth, const std::string& path, double near_m, double far_m) {
  return WriteRgbPng(DepthPreview(depth, near_m, far_m), path);
}

Status WriteLabelPng(const LabelImage& labels, const std::string& path) {
  if (labels.width_px <= 0 || labels.labels.empty()) return InvalidArgument("cannot write an empty label image to '" + path + "'");
  return WritePng(path, labels.width_px, labels.height_px, 1, 16, labels.labels.data());
}

Status WriteLabelPreviewPng(const LabelImage& labels, const std::vector<float>& shade, const std::string& path) {
  if (labels.width_px <= 0 || labels.labels.empty()) return InvalidArgument("cannot write an empty label image to '" + path + "'");
  return WriteRgbPng(LabelPreview(labels, shade), path);
}

Status WriteCloudPcd(const OrganisedCloud& cloud, const std::string& path) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return NotFound("cannot open '" + path + "' for writing");
  f << "# .PCD v0.7 - Point Cloud Data file format (vantage: camera frame, metres)\n"
    << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
    << "WIDTH " << cloud.width_px << "\nHEIGHT " << cloud.height_px << "\nVIEWPOINT 0 0 0 1 0 0 0\n"
    << "POINTS " << cloud.points_C.size() << "\nDATA binary\n";
  for (const auto& p : cloud.points_C) f.write(reinterpret_cast<const char*>(p.data()), 12);
  return f.good() ? Status::Ok() : Internal("error while writing '" + path + "'");
}

Status WriteCloudPly(const OrganisedCloud& cloud, const std::string& path) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return NotFound("cannot open '" + path + "' for writing");
  f << "ply\nformat binary_little_endian 1.0\ncomment vantage cloud: camera frame, metres\n"
    << "element vertex " << cloud.valid_count() << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : cloud.points_C)
    if (std::isfinite(p.z())) f.write(reinterpret_cast<const char*>(p.data()), 12);
  return f.good() ? Status::Ok() : Internal("error while writing '" + path + "'");
}

}  // namespace vantage

namespace vantage {
RgbImage TileImages(const std::vector<RgbImage>& images, int columns, int gap_px) {
  if (images.empty() || columns < 1) return {};
  int cw = 0, ch = 0;
  for (const auto& i : images) cw = std::max(cw, i.width_px), ch = std::max(ch, i.height_px);
  const int n = static_cast<int>(images.size());
  const int cols = std::min(columns, n), rows = (n + cols - 1) / cols;
  RgbImage out(cols * cw + (cols - 1) * gap_px, rows * ch + (rows - 1) * gap_px, 255);
  for (int k = 0; k < n; ++k) {
    const int ox = (k % cols) * (cw + gap_px), oy = (k / cols) * (ch + gap_px);
    RgbImage& dst = out;
    const RgbImage& src = images[k];
    for (int v = 0; v < src.height_px; ++v)
      std::memcpy(dst.at(ox, oy + v), &src.rgb[static_cast<size_t>(v) * src.width_px * 3], src.width_px * 3);
  }
  return out;
}
}  // namespace vantage
