#pragma once
// Images produced by the depth renderer, and the organised point cloud.
// Pixel (u, v): column u, row v; storage is row-major, index v * width + u.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/geometry/camera.h"

namespace vantage {

// Depth along the optical axis (z in the camera frame), metres; 0 = no return.
struct DepthImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<float> depth_m;
  float at(int u, int v) const { return depth_m[static_cast<size_t>(v) * width_px + u]; }
  int valid_count() const;
};

// Per-pixel label of what the ray hit: 0 = nothing; otherwise the label the
// instance was given (a scene uses 1 for the table, 2 + i for object i).
struct LabelImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<std::uint16_t> labels;
  std::uint16_t at(int u, int v) const { return labels[static_cast<size_t>(v) * width_px + u]; }
};

// Organised cloud in the camera frame C, metres; NaN where there is no return.
struct OrganisedCloud {
  int width_px = 0;
  int height_px = 0;
  std::vector<Eigen::Vector3f> points_C;
  int valid_count() const;
};

OrganisedCloud DepthToCloud(const DepthImage& depth, const PinholeCamera& camera);

}  // namespace vantage
