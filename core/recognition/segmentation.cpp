#include "core/recognition/segmentation.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

#include "core/recognition/radius_grid.h"

namespace vantage {

Status SegmentationOptions::Validate() const {
  if (!(voxel_m >= 0)) return InvalidArgument("segmentation.voxel_m must be >= 0");
  if (!(plane_distance_m > 0)) return InvalidArgument("segmentation.plane_distance_m must be > 0");
  if (plane_iterations < 1) return InvalidArgument("segmentation.plane_iterations must be >= 1");
  if (ransac_max_points < 0) return InvalidArgument("segmentation.ransac_max_points must be >= 0");
  if (!(cluster_tolerance_m > 0)) return InvalidArgument("segmentation.cluster_tolerance_m must be > 0");
  if (min_cluster_points < 1 || max_cluster_points < min_cluster_points)
    return InvalidArgument("segmentation: need 1 <= min_cluster_points <= max_cluster_points");
  return Status::Ok();
}

namespace {
pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const std::vector<Eigen::Vector3f>& points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->reserve(points.size());
  for (const auto& p : points)
    if (p.allFinite()) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return c;
}
}  // namespace

std::vector<Eigen::Vector3f> VoxelDownsample(const std::vector<Eigen::Vector3f>& points, double leaf_m) {
  // PCL's VoxelGrid, the same voxels in the same order (ascending linear
  // voxel index, x fastest), with a stable radix sort instead of PCL's
  // general one and no copy into a PCL cloud (segmentation of a 640×480
  // scene went from 47 to 25 ms with this and the sparse clustering grid).
  std::vector<Eigen::Vector3f> out;
  std::vector<std::uint32_t> finite;
  finite.reserve(points.size());
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(std::numeric_limits<float>::lowest());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    finite.push_back(static_cast<std::uint32_t>(i));
    lo = lo.cwiseMin(points[i]);
    hi = hi.cwiseMax(points[i]);
  }
  const auto keep_all = [&] {
    std::vector<Eigen::Vector3f> all;
    all.reserve(finite.size());
    for (std::uint32_t i : finite) all.push_back(points[i]);
    return all;
  };
  if (leaf_m <= 0 || finite.empty()) return keep_all();
  const float inv = 1.0f / static_cast<float>(leaf_m);
  Eigen::Vector3f min_b;
  std::uint64_t dims[3];
  for (int a = 0; a < 3; ++a) {
    min_b[a] = std::floor(lo[a] * inv);
    dims[a] = static_cast<std::uint64_t>(std::floor(hi[a] * inv) - min_b[a]) + 1;
  }
  // Voxels too small to index (as PCL: keep every point).
  if (static_cast<double>(dims[0]) * static_cast<double>(dims[1]) * static_cast<double>(dims[2]) > 0x1p62)
    return keep_all();
  std::vector<std::uint64_t> key(finite.size());
  std::uint64_t max_key = 0;
  for (std::size_t k = 0; k < finite.size(); ++k) {
    const Eigen::Vector3f& p = points[finite[k]];
    std::uint64_t ijk[3];
    for (int a = 0; a < 3; ++a)
      ijk[a] = std::min<std::uint64_t>(static_cast<std::uint64_t>(std::floor(p[a] * inv) - min_b[a]), dims[a] - 1);
    key[k] = ijk[0] + dims[0] * (ijk[1] + dims[1] * ijk[2]);
    max_key = std::max(max_key, key[k]);
  }
  // LSD radix sort of the point order by key, 11 bits per pass (stable:
  // within a voxel the points stay in input order).
  std::vector<std::uint32_t> order(finite.size()), scratch(finite.size());
  std::iota(order.begin(), order.end(), 0u);
  constexpr int kBits = 11;
  constexpr std::uint64_t kMask = (1u << kBits) - 1;
  for (int shift = 0; shift < 64 && (max_key >> shift) != 0; shift += kBits) {
    std::uint32_t start[(1 << kBits) + 1] = {};
    for (std::uint32_t k : order) ++start[((key[k] >> shift) & kMask) + 1];
    for (int b = 0; b < (1 << kBits); ++b) start[b + 1] += start[b];
    for (std::uint32_t k : order) scratch[start[(key[k] >> shift) & kMask]++] = k;
    order.swap(scratch);
  }
  for (std::size_t a = 0; a < order.size();) {
    std::size_t b = a;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (; b < order.size() && key[order[b]] == key[order[a]]; ++b) sum += points[finite[order[b]]];
    out.push_back(sum / static_cast<float>(b - a));
    a = b;
  }
  return out;
}

Result<Segmentation> SegmentTabletop(const std::vector<Eigen::Vector3f>& points, const SegmentationOptions& opt) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  Segmentation seg;
  const std::vector<Eigen::Vector3f> sampled = VoxelDownsample(points, opt.voxel_m);
  if (sampled.size() < static_cast<size_t>(opt.min_cluster_points)) return seg;
  auto cloud = ToPcl(sampled);

  // 1. The table: the dominant plane, found by RANSAC on an even subset of
  //    at most ransac_max_points (scoring a plane against every point costs
  //    more than it tells), its inliers then counted over all points.
  pcl::IndicesPtr subset(new pcl::Indices);
  const size_t step = opt.ransac_max_points > 0 ? std::max<size_t>(1, sampled.size() / opt.ransac_max_points) : 1;
  for (size_t i = 0; i < sampled.size(); i += step) subset->push_back(static_cast<int>(i));
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  sac.setModelType(pcl::SACMODEL_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(opt.plane_distance_m);
  sac.setMaxIterations(opt.plane_iterations);
  sac.setInputCloud(cloud);
  sac.setIndices(subset);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coeffs;
  sac.segment(inliers, coeffs);
  std::vector<Eigen::Vector3f> above;
  if (coeffs.values.size() == 4 && inliers.indices.size() >= opt.min_plane_fraction * subset->size()) {
    Eigen::Vector4f plane(coeffs.values[0], coeffs.values[1], coeffs.values[2], coeffs.values[3]);
    plane /= plane.head<3>().norm();
    if (plane.w() < 0) plane = -plane;  // the sensor (origin) on the positive side: n·0 + d > 0
    seg.plane_found = true;
    seg.plane = plane;
    const float band = static_cast<float>(opt.plane_distance_m);
    for (const auto& p : sampled) {
      const float h = plane.head<3>().dot(p) + plane.w();
      if (std::abs(h) <= band) ++seg.plane_inliers;
      if (h >= opt.min_height_m && h <= opt.max_height_m) above.push_back(p);
    }
  } else {
    above = sampled;
  }
  if (above.size() < static_cast<size_t>(opt.min_cluster_points)) return seg;

  // 2. Objects: Euclidean clusters of what stands on it — the connected
  //    components of the graph linking points closer than the tolerance,
  //    found cell by cell on a radius grid (RadiusGrid::Components).
  const float tolerance = static_cast<float>(opt.cluster_tolerance_m);
  const RadiusGrid grid(above, tolerance / std::sqrt(3.0f));  // cells of linked points
  std::vector<int> label;
  const int n_components = grid.Components(tolerance, &label);
  std::vector<std::vector<int>> components(n_components);
  for (size_t i = 0; i < above.size(); ++i)
    if (label[i] >= 0) components[label[i]].push_back(static_cast<int>(i));
  for (const std::vector<int>& members : components) {  // in index order, by their first point
    if (static_cast<int>(members.size()) < opt.min_cluster_points ||
        static_cast<int>(members.size()) > opt.max_cluster_points)
      continue;
    Cluster out;
    out.points.reserve(members.size());
    for (int i : members) {
      out.points.push_back(above[i]);
      out.centroid += above[i];
    }
    out.centroid /= static_cast<float>(out.points.size());
    seg.clusters.push_back(std::move(out));
  }
  std::stable_sort(seg.clusters.begin(), seg.clusters.end(),
                   [](const Cluster& a, const Cluster& b) { return a.points.size() > b.points.size(); });
  return seg;
}

}  // namespace vantage
