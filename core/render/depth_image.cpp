#include "core/render/depth_image.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vantage {

int DepthImage::valid_count() const {
  return static_cast<int>(std::count_if(depth_m.begin(), depth_m.end(), [](float d) { return d > 0; }));
}

int OrganisedCloud::valid_count() const {
  return static_cast<int>(
      std::count_if(points_C.begin(), points_C.end(), [](const Eigen::Vector3f& p) { return std::isfinite(p.z()); }));
}

OrganisedCloud DepthToCloud(const DepthImage& depth, const PinholeCamera& camera) {
  OrganisedCloud cloud;
  cloud.width_px = depth.width_px;
  cloud.height_px = depth.height_px;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cloud.points_C.assign(depth.depth_m.size(), Eigen::Vector3f(nan, nan, nan));
  for (int v = 0; v < depth.height_px; ++v)
    for (int u = 0; u < depth.width_px; ++u) {
      const float z = depth.at(u, v);
      if (z > 0) cloud.points_C[static_cast<size_t>(v) * depth.width_px + u] = (camera.RayDirection(u, v) * z).cast<float>();
    }
  return cloud;
}

}  // namespace vantage
