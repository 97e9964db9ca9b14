#pragma once
// Image and point-cloud files.
//   depth PNG     16-bit grey, millimetres, 0 = no return (the ROS / OpenNI
//                 convention); depths above 65.535 m are clipped.
//   depth preview 8-bit RGB, turbo colour map from near (red) to far (blue),
//                 black where there is no return.
//   label PNG     16-bit grey, the raw per-pixel labels.
//   label preview 8-bit RGB, one colour per label, shaded by incidence.
//   PCD           binary PCD v0.7, fields x y z (float, metres, camera frame),
//                 organised (width × height), NaN where there is no return.
//   PLY cloud     binary little-endian, valid points only.

#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/render/depth_image.h"

namespace vantage {

Status WriteDepthPng(const DepthImage& depth, const std::string& path);
Result<DepthImage> ReadDepthPng(const std::string& path);
// Near and far of the colour map in metres; with near >= far the image's own
// valid range is used.
Status WriteDepthPreviewPng(const DepthImage& depth, const std::string& path, double near_m = 0, double far_m = 0);
Status WriteLabelPng(const LabelImage& labels, const std::string& path);
// `shade` (optional, per pixel in [0, 1], e.g. RenderOutput::cos_incidence)
// darkens surfaces seen at an angle, which makes shapes readable.
Status WriteLabelPreviewPng(const LabelImage& labels, const std::vector<float>& shade, const std::string& path);
Status WriteCloudPcd(const OrganisedCloud& cloud, const std::string& path);
Status WriteCloudPly(const OrganisedCloud& cloud, const std::string& path);

// An 8-bit RGB image, for pictures composed by the CLI and the benches.
struct RgbImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<unsigned char> rgb;  // 3 bytes per pixel, row-major
  RgbImage() = default;
  RgbImage(int w, int h, unsigned char fill = 0) : width_px(w), height_px(h), rgb(static_cast<size_t>(w) * h * 3, fill) {}
  unsigned char* at(int u, int v) { return &rgb[(static_cast<size_t>(v) * width_px + u) * 3]; }
};
Status WriteRgbPng(const RgbImage& image, const std::string& path);
RgbImage DepthPreview(const DepthImage& depth, double near_m = 0, double far_m = 0);
RgbImage LabelPreview(const LabelImage& labels, const std::vector<float>& shade);
// The colour used for a label in previews.
void LabelColour(unsigned label, unsigned char rgb[3]);

}  // namespace vantage

namespace vantage {
// Images side by side in a grid of `columns`, `gap_px` white pixels between
// them (each cell as large as the largest image).
RgbImage TileImages(const std::vector<RgbImage>& images, int columns, int gap_px = 4);
}  // namespace vantage
