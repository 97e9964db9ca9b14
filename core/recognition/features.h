#pragma once
// Local surface features of a point cloud (dissertation sec. 4.3.1):
// keypoints by uniform sampling, normals, and SHOT (Tombari et al. 2010) or
// FPFH (Rusu et al. 2009) descriptors computed by PCL on the keypoints with
// the whole cloud as support. PCL stays inside features.cpp.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/common/fields.h"

namespace vantage {

enum class DescriptorKind { kShot, kFpfh };
const char* DescriptorKindName(DescriptorKind kind);
Result<DescriptorKind> ParseDescriptorKind(const std::string& name);
int DescriptorDimension(DescriptorKind kind);  // 352 (SHOT) or 33 (FPFH)

struct FeatureOptions {
  DescriptorKind kind = DescriptorKind::kShot;
  // Surface smoothing before normals: every point moves to the centroid of its
  // neighbours within this radius (0 = off). Applied to templates and queries
  // alike, it makes descriptors robust to depth noise of about the radius.
  double smoothing_radius_m = 0.02;
  double keypoint_spacing_m = 0.015;   // uniform-sampling voxel size for keypoints
  double normal_radius_m = 0.015;      // support radius of the normals
  double descriptor_radius_m = 0.04;   // support radius of SHOT / FPFH
  int max_keypoints = 400;             // keep at most this many (seeded subset), 0 = all
  std::uint64_t seed = 0;              // for the keypoint subset
  int num_threads = 1;                 // OpenMP threads inside PCL
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h);
// not num_threads, which does not change them.
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, FeatureOptions>
void VisitFields(Io& io, S& o) {
  io(o.kind);
  io(o.smoothing_radius_m);
  io(o.keypoint_spacing_m);
  io(o.normal_radius_m);
  io(o.descriptor_radius_m);
  io(o.max_keypoints);
  io(o.seed);
}
VANTAGE_FIELDS_COUNTED(FeatureOptions, 64);

struct Features {
  std::vector<Eigen::Vector3f> keypoints;  // same frame as the input cloud, metres
  Eigen::MatrixXf descriptors;             // one row per keypoint, DescriptorDimension(kind) columns
  int size() const { return static_cast<int>(keypoints.size()); }
};

// Features of `points` (NaN points are ignored). Keypoints whose descriptor
// is not finite (too few neighbours, no normal) are dropped.
// INVALID_ARGUMENT for bad options; an empty or tiny cloud gives no features.
Result<Features> ComputeFeatures(const std::vector<Eigen::Vector3f>& points, const FeatureOptions& options);

}  // namespace vantage
