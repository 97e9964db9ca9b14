#pragma once
// Robust ICP (dissertation sec. 4.4, "robust ICP"): the source points (a
// scene cluster) are aligned to a target (model surface samples).
// With target normals it minimises the point-to-plane error
//   Σ ((X s_i − m_i) · n_i)²   (Chen & Medioni 1992),
// linearised for a small rotation ω and translation τ per iteration:
//   r_i + ω·(s'_i × n_i) + τ·n_i → min, a 6×6 least-squares solve;
// without normals, point-to-point by the closed form (Kabsch).
// Outliers are rejected twice per iteration: by a correspondence distance that
// shrinks geometrically from max_correspondence_m to min_correspondence_m, and
// by keeping only the trim_fraction closest pairs (trimmed ICP, Chetverikov et
// al. 2002). The rigid update is the least-squares one (Kabsch / Umeyama
// without scale) or the point-to-plane step above.

#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/recognition/point_index.h"

namespace vantage {

struct IcpOptions {
  int max_iterations = 40;
  double max_correspondence_m = 0.03;   // first iteration's inlier distance
  double min_correspondence_m = 0.004;  // floor of the shrinking inlier distance
  double shrink_per_iteration = 0.85;   // factor applied to the inlier distance each iteration
  double trim_fraction = 0.85;          // keep this fraction of the closest pairs
  double translation_tolerance_m = 1e-5;
  double rotation_tolerance_rad = 1e-5;
  int min_pairs = 10;
  Status Validate() const;
};

struct IcpResult {
  Pose3 X_TS;                 // source frame S in the target frame T
  double rmse_m = 0;          // over the final inlier pairs
  double inlier_fraction = 0; // source points within min_correspondence_m at the end
  int iterations = 0;
  bool converged = false;
};

// `target_normals_T` (optional, one per target point) selects point-to-plane.
Result<IcpResult> AlignIcp(const std::vector<Eigen::Vector3f>& source_S, const PointIndex& target_T,
                           const Pose3& initial_X_TS, const IcpOptions& options = {},
                           const std::vector<Eigen::Vector3f>* target_normals_T = nullptr);

// Least-squares rigid transform X with X * a_i ≈ b_i (equal weights).
Pose3 KabschTransform(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b);

}  // namespace vantage
