#include "core/active/occlusion.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace vantage {
namespace {
struct SideInfo {
  int bit;
  const char* name;
  int du, dv;  // outward pixel step; also the image-plane direction (x right, y down)
};
constexpr std::array<SideInfo, 4> kSides{{{kOccludedLeft, "left", -1, 0},
                                          {kOccludedRight, "right", 1, 0},
                                          {kOccludedTop, "top", 0, -1},
                                          {kOccludedBottom, "bottom", 0, 1}}};
}  // namespace

std::string OcclusionStateName(int psi) {
  if (psi == kFullyOccluded) return "full";
  if (psi == kNotOccluded) return "none";
  std::string out;
  for (const auto& s : kSides)
    if (psi & s.bit) out += (out.empty() ? "" : "+") + std::string(s.name);
  return out;
}

Result<int> ParseOcclusionState(const std::string& name) {
  for (int psi = 0; psi < kNumOcclusionStates; ++psi)
    if (OcclusionStateName(psi) == name) return psi;
  return InvalidArgument("unknown occlusion state '" + name + "' (none, left, right, top, bottom, e.g. left+top, full)");
}

Status OcclusionOptions::Validate() const {
  if (!(cut_fraction > 0 && cut_fraction < 0.5)) return InvalidArgument("occlusion.cut_fraction must be in (0, 0.5)");
  if (!(depth_gap_m > 0)) return InvalidArgument("occlusion.depth_gap_m must be > 0");
  if (search_px < 1) return InvalidArgument("occlusion.search_px must be >= 1");
  if (!(side_fraction > 0 && side_fraction <= 1)) return InvalidArgument("occlusion.side_fraction must be in (0, 1]");
  if (min_points < 1) return InvalidArgument("occlusion.min_points must be >= 1");
  return Status::Ok();
}

ImageExtent ComputeImageExtent(const std::vector<Eigen::Vector3f>& points_C) {
  ImageExtent e{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const auto& p : points_C) {
    if (!(p.z() > 0)) continue;
    const double x = p.x() / p.z(), y = p.y() / p.z();
    e.x_min = std::min(e.x_min, x), e.x_max = std::max(e.x_max, x);
    e.y_min = std::min(e.y_min, y), e.y_max = std::max(e.y_max, y);
  }
  if (!(e.x_min <= e.x_max)) return ImageExtent{};
  return e;
}

bool InOccludedRegion(const Eigen::Vector3f& p_C, int psi, const ImageExtent& e, double cut_fraction) {
  if (psi == kFullyOccluded) return true;
  if (!(p_C.z() > 0)) return true;
  const double x = p_C.x() / p_C.z(), y = p_C.y() / p_C.z();
  const double cx = cut_fraction * (e.x_max - e.x_min), cy = cut_fraction * (e.y_max - e.y_min);
  return ((psi & kOccludedLeft) && x < e.x_min + cx) || ((psi & kOccludedRight) && x > e.x_max - cx) ||
         ((psi & kOccludedTop) && y < e.y_min + cy) || ((psi & kOccludedBottom) && y > e.y_max - cy);
}

int DetectOcclusionState(const DepthImage& depth, const std::vector<std::uint8_t>& mask,
                         const OcclusionOptions& options) {
  const int w = depth.width_px, h = depth.height_px;
  if (static_cast<int>(mask.size()) != w * h) return kFullyOccluded;
  int count = 0;
  for (auto m : mask) count += m != 0;
  if (count < options.min_points) return kFullyOccluded;
  const auto in_mask = [&](int u, int v) { return u >= 0 && v >= 0 && u < w && v < h && mask[v * w + u]; };
  int psi = kNotOccluded;
  for (const auto& side : kSides) {
    int boundary = 0, occluded = 0;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        if (!mask[v * w + u] || in_mask(u + side.du, v + side.dv)) continue;
        ++boundary;
        const float z_object = depth.at(u, v);
        bool blocked = false;
        for (int k = 1; k <= options.search_px && !blocked; ++k) {
          const int uu = u + k * side.du, vv = v + k * side.dv;
          if (uu < 0 || vv < 0 || uu >= w || vv >= h) {
            blocked = true;  // cut off by the image border
            break;
          }
          const float z = depth.at(uu, vv);
          if (z > 0 && z < z_object - options.depth_gap_m) blocked = true;
        }
        occluded += blocked;
      }
    if (boundary > 0 && occluded >= options.side_fraction * boundary) psi |= side.bit;
  }
  return psi;
}

int MapOcclusionState(int psi_A, const Mat3& R_AB) {
  if (psi_A == kFullyOccluded || psi_A == kNotOccluded) return psi_A;
  // A side direction d_A in A's image plane (x right, y down) seen in B:
  // d_B = R_BA d_A, projected on B's image plane and snapped to a side.
  const Mat3 R_BA = R_AB.transpose();
  int psi_B = kNotOccluded;
  for (const auto& side : kSides) {
    if (!(psi_A & side.bit)) continue;
    const Vec3 d_B = R_BA * Vec3(side.du, side.dv, 0.0);
    int best = 0;
    double best_dot = -std::numeric_limits<double>::infinity();
    for (int s = 0; s < 4; ++s) {
      const double dot = d_B.x() * kSides[s].du + d_B.y() * kSides[s].dv;
      if (dot > best_dot) best_dot = dot, best = s;
    }
    psi_B |= kSides[best].bit;
  }
  return psi_B;
}

}  // namespace vantage
