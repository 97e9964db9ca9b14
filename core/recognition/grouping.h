#pragma once
// Correspondence grouping by geometric consistency (dissertation sec. 4.4;
// Chen & Bhanu 2007): matched keypoint pairs (model point m_i, scene point
// s_i) are kept together only if every pair of them preserves distance,
//   | ‖m_i − m_j‖ − ‖s_i − s_j‖ | < ε,
// and each consistent group of at least min_group_size pairs gives a rigid
// model-to-scene pose (PCL's GeometricConsistencyGrouping, hidden here).

#include <Eigen/Core>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"

namespace vantage {

struct Correspondence {
  int model = 0;   // index into the model keypoints
  int scene = 0;   // index into the scene keypoints
  float descriptor_distance_sq = 0;
};

// Nearest model descriptor for every scene descriptor (brute force by a
// matrix product: exact, and faster than a k-d tree in 352-D); pairs with a
// squared distance above max_distance_sq are dropped.
std::vector<Correspondence> MatchDescriptors(const Eigen::MatrixXf& model, const Eigen::MatrixXf& scene,
                                             float max_distance_sq);

struct GroupingOptions {
  double consistency_m = 0.012;  // ε
  int min_group_size = 5;        // smallest group that makes a hypothesis
  Status Validate() const;
};

struct PoseGroup {
  Pose3 X_SM;                            // model frame M in the scene frame S
  std::vector<Correspondence> members;   // the consistent pairs
};

// Groups, largest first.
Result<std::vector<PoseGroup>> GroupCorrespondences(const std::vector<Eigen::Vector3f>& model_keypoints_M,
                                                    const std::vector<Eigen::Vector3f>& scene_keypoints_S,
                                                    const std::vector<Correspondence>& correspondences,
                                                    const GroupingOptions& options);

}  // namespace vantage
