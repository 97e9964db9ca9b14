#include "core/recognition/pose_alternatives.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace vantage {

Status PoseAlternativesOptions::Validate() const {
  if (yaw_steps < 0 || yaw_steps > 360) return InvalidArgument("pose_alternatives.yaw_steps must be in 0..360");
  if (!(inlier_distance_m > 0)) return InvalidArgument("pose_alternatives.inlier_distance_m must be > 0");
  if (!(min_gain_fraction >= 0 && min_gain_fraction <= 1))
    return InvalidArgument("pose_alternatives.min_gain_fraction must be in [0, 1]");
  if (min_gain_points < 1) return InvalidArgument("pose_alternatives.min_gain_points must be >= 1");
  if (max_alternatives < 0) return InvalidArgument("pose_alternatives.max_alternatives must be >= 0");
  if (screen_points < 10) return InvalidArgument("pose_alternatives.screen_points must be >= 10");
  if (screen_icp_iterations < 0) return InvalidArgument("pose_alternatives.screen_icp_iterations must be >= 0");
  return Status::Ok();
}

int CountInliers(const std::vector<Eigen::Vector3f>& points_C, const PointIndex& model_O, const Pose3& X_CO,
                 double inlier_distance_m, Eigen::Vector3d* centre_C) {
  const Eigen::Isometry3f X_OC = X_CO.inverse().cast<float>();
  const float r2 = static_cast<float>(inlier_distance_m * inlier_distance_m);
  int n = 0;
  Eigen::Vector3d sum_C = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points_C) {
    if (model_O.NearestWithin(X_OC * p, r2).first < 0) continue;
    ++n;
    sum_C += p.cast<double>();
  }
  if (centre_C && n > 0) *centre_C = sum_C / n;
  return n;
}

Result<std::vector<PoseAlternative>> BetterPoseAlternatives(const std::vector<Eigen::Vector3f>& points_C,
                                                            const PointIndex& model_O, const Pose3& X_CO,
                                                            const PoseAlternativesOptions& opt,
                                                            const std::vector<Eigen::Vector3f>* normals_O,
                                                            const std::vector<Pose3>* symmetry_motions_O) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  // The points the pose explains, and their centre: the pivot.
  Eigen::Vector3d pivot_C = Eigen::Vector3d::Zero();
  const int inliers = CountInliers(points_C, model_O, X_CO, opt.inlier_distance_m, &pivot_C);
  std::vector<PoseAlternative> better;
  if (inliers == 0) return better;
  const int needed =
      inliers + std::max(opt.min_gain_points, static_cast<int>(std::ceil(opt.min_gain_fraction * points_C.size())));
  if (needed > static_cast<int>(points_C.size())) return better;  // no turn can explain that many
  std::vector<Eigen::Vector3f> subset;
  const size_t stride = std::max<size_t>(1, points_C.size() / opt.screen_points);
  for (size_t i = 0; i < points_C.size(); i += stride) subset.push_back(points_C[i]);
  IcpOptions short_icp;
  short_icp.max_iterations = std::max(1, opt.screen_icp_iterations);
  // A turn R about the pivot: X' = T(pivot) · R · T(−pivot) · X.
  const auto turned = [&](const Eigen::Vector3d& axis_C, double angle_rad) {
    const Mat3 R = Eigen::AngleAxisd(angle_rad, axis_C.normalized()).toRotationMatrix();
    return MakePose(R * X_CO.linear(), pivot_C + R * (X_CO.translation() - pivot_C));
  };
  std::vector<Pose3> candidates;
  for (int k = 1; k < opt.yaw_steps; ++k) candidates.push_back(turned(X_CO.linear().col(2), 2 * M_PI * k / opt.yaw_steps));
  if (opt.flips) {
    candidates.push_back(turned(X_CO.linear().col(0), M_PI));
    candidates.push_back(turned(X_CO.linear().col(1), M_PI));
  }
  const auto is_twin = [&](const Pose3& X) {
    if (!symmetry_motions_O) return false;
    for (const Pose3& S : *symmetry_motions_O) {
      const Pose3 twin = X_CO * S;
      if (RotationAngle(twin.linear(), X.linear()) < 5 * M_PI / 180 && (twin.translation() - X.translation()).norm() < 0.01)
        return true;
    }
    return false;
  };
  for (Pose3 X : candidates) {
    if (is_twin(X)) continue;
    if (opt.screen_icp_iterations > 0) {
      auto icp = AlignIcp(subset, model_O, X.inverse(), short_icp, normals_O);
      if (icp.ok()) X = icp->X_TS.inverse();
    }
    const int n = CountInliers(points_C, model_O, X, opt.inlier_distance_m);
    if (n >= needed) better.push_back({X, n});
  }
  std::stable_sort(better.begin(), better.end(),
                   [](const PoseAlternative& a, const PoseAlternative& b) { return a.inliers > b.inliers; });
  if (static_cast<int>(better.size()) > opt.max_alternatives) better.resize(opt.max_alternatives);
  return better;
}

}  // namespace vantage
