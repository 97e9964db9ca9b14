#pragma once
// Tabletop segmentation (dissertation sec. 5.6, the pipeline of Fig. 4.1):
// voxel downsampling, the dominant plane by RANSAC (the table), and Euclidean
// clusters of the points above it (object candidates). PCL stays in the .cpp.

#include <Eigen/Core>
#include <vector>

#include "core/common/status.h"

namespace vantage {

// Voxel-grid downsampling (centroid per occupied voxel); NaN points dropped.
std::vector<Eigen::Vector3f> VoxelDownsample(const std::vector<Eigen::Vector3f>& points, double leaf_m);

struct SegmentationOptions {
  double voxel_m = 0.003;             // downsampling before everything else (0 = off)
  double plane_distance_m = 0.008;    // RANSAC inlier band of the table plane
  int plane_iterations = 300;
  int ransac_max_points = 20000;      // RANSAC scores planes on an even subset of this size (0 = all points)
  double min_plane_fraction = 0.15;   // a plane with fewer inliers is not a table
  double min_height_m = 0.006;        // keep points at least this far above the plane ...
  double max_height_m = 1.2;          // ... and at most this far
  double cluster_tolerance_m = 0.012; // Euclidean clustering distance
  int min_cluster_points = 150;
  int max_cluster_points = 250000;
  Status Validate() const;
};

struct Cluster {
  std::vector<Eigen::Vector3f> points;  // same frame as the input
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();
};

struct Segmentation {
  bool plane_found = false;
  Eigen::Vector4f plane = Eigen::Vector4f::Zero();  // n·p + d = 0, n towards the sensor (origin)
  int plane_inliers = 0;
  std::vector<Cluster> clusters;  // largest first
};

// Points in the sensor frame (the sensor at the origin). Without a plane, all
// points are clustered.
Result<Segmentation> SegmentTabletop(const std::vector<Eigen::Vector3f>& points, const SegmentationOptions& options);

}  // namespace vantage
