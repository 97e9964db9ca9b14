#pragma once
// The convex hull of a point set as a closed triangle mesh (Bullet's
// btConvexHullComputer, hidden here): the shape a cluster of observed points
// stands for when the scene has no model of it (interactive recognition's
// rollout world built from an observation).
#include <Eigen/Core>
#include <vector>

#include "core/common/status.h"
#include "core/mesh/mesh.h"

namespace vantage {

// INVALID_ARGUMENT for fewer than 4 points, non-finite ones, or points that
// span no volume (all on one plane).
Result<TriangleMesh> ConvexHullMesh(const std::vector<Eigen::Vector3f>& points_m);

}  // namespace vantage
