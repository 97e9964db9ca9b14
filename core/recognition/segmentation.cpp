#include "core/recognition/segmentation.h"

#include <pcl/ModelCoefficients.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <cmath>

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
  auto in = ToPcl(points);
  std::vector<Eigen::Vector3f> out;
  if (leaf_m <= 0) {
    for (const auto& p : *in) out.emplace_back(p.x, p.y, p.z);
    return out;
  }
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(in);
  const float leaf = static_cast<float>(leaf_m);
  grid.setLeafSize(leaf, leaf, leaf);
  pcl::PointCloud<pcl::PointXYZ> filtered;
  grid.filter(filtered);
  out.reserve(filtered.size());
  for (const auto& p : filtered) out.emplace_back(p.x, p.y, p.z);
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
