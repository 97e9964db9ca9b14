#pragma once
// Occlusion states ψ of an object's point cloud (dissertation sec. 5.4).
//
// ψ is a set of image sides the object is cut off at — left, right, top,
// bottom, any combination — or "full" (too little of it is seen). The
// dissertation tests point counts beyond lines x = ±ε, y = ±ε in the image
// plane. Vantage uses two matching definitions:
//  - training (the nominal observation model): the occluded part of a side is
//    the outer `cut_fraction` of the object's extent in the image plane on
//    that side; its points are removed from a rendering (no second render);
//  - online (a real depth image): a side is occluded when a large share of the
//    object's silhouette pixels on that side border something nearer to the
//    camera (an occluder) or the image edge.
// A state seen by one camera maps to another camera that looks at the same
// point but is rolled about its optical axis by rotating the sides (step 3 of
// the four steps of sec. 5.4).

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/render/depth_image.h"
#include "core/common/fields.h"

namespace vantage {

enum OcclusionSide : int { kOccludedLeft = 1, kOccludedRight = 2, kOccludedTop = 4, kOccludedBottom = 8 };
inline constexpr int kFullyOccluded = 16;
inline constexpr int kNumOcclusionStates = 17;  // 16 side subsets + full
inline constexpr int kNotOccluded = 0;

// "none", "left", "left+top", ..., "full".
std::string OcclusionStateName(int psi);
Result<int> ParseOcclusionState(const std::string& name);

struct OcclusionOptions {
  double cut_fraction = 0.3;    // training: share of the object's image extent removed on an occluded side
  double depth_gap_m = 0.02;    // online: a neighbour this much nearer than the object is an occluder
  int search_px = 3;            // online: how many pixels beyond the silhouette to look
  double side_fraction = 0.3;   // online: share of a side's silhouette pixels that must be occluded
  int min_points = 30;          // fewer object points than this: fully occluded
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, OcclusionOptions>
void VisitFields(Io& io, S& o) {
  io(o.cut_fraction);
  io(o.depth_gap_m);
  io(o.search_px);
  io(o.side_fraction);
  io(o.min_points);
}
VANTAGE_FIELDS_COUNTED(OcclusionOptions, 40);

// Extent of a cloud in the normalised image plane (x/z, y/z) of its camera.
struct ImageExtent {
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;
};
ImageExtent ComputeImageExtent(const std::vector<Eigen::Vector3f>& points_C);
// True when p_C lies in an occluded region of ψ (training definition).
bool InOccludedRegion(const Eigen::Vector3f& p_C, int psi, const ImageExtent& extent, double cut_fraction);

// Online state of the object whose pixels are `object_mask` (1 = object,
// row-major, size = pixel count) in a depth image.
int DetectOcclusionState(const DepthImage& depth, const std::vector<std::uint8_t>& object_mask,
                         const OcclusionOptions& options);

// The state ψ_A seen by camera A expressed for camera B, where R_AB is B's
// orientation in A and both look roughly along the same axis: each side is
// rotated by the roll between them and snapped to the nearest side.
int MapOcclusionState(int psi_A, const Mat3& R_AB);

}  // namespace vantage
