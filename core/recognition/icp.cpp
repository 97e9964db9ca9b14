#include "core/recognition/icp.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace vantage {

Status IcpOptions::Validate() const {
  if (max_iterations < 1) return InvalidArgument("icp.max_iterations must be >= 1");
  if (!(max_correspondence_m > 0 && min_correspondence_m > 0 && min_correspondence_m <= max_correspondence_m))
    return InvalidArgument("icp: need 0 < min_correspondence_m <= max_correspondence_m");
  if (!(shrink_per_iteration > 0 && shrink_per_iteration <= 1)) return InvalidArgument("icp.shrink_per_iteration must be in (0, 1]");
  if (!(trim_fraction > 0 && trim_fraction <= 1)) return InvalidArgument("icp.trim_fraction must be in (0, 1]");
  if (min_pairs < 3) return InvalidArgument("icp.min_pairs must be >= 3");
  return Status::Ok();
}

Pose3 KabschTransform(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) ca += a[i], cb += b[i];
  ca /= static_cast<double>(a.size());
  cb /= static_cast<double>(b.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) H += (a[i] - ca) * (b[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;  // no reflections
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  return MakePose(R, cb - R * ca);
}

namespace {

// One Gauss-Newton step of point-to-plane ICP for pairs (a_i → b_i, normal n_i).
Pose3 PointToPlaneStep(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                       const std::vector<Eigen::Vector3d>& n) {
  Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    Eigen::Matrix<double, 6, 1> J;
    J.head<3>() = a[i].cross(n[i]);
    J.tail<3>() = n[i];
    const double r = (a[i] - b[i]).dot(n[i]);
    JtJ += J * J.transpose();
    Jtr += J * r;
  }
  const Eigen::Matrix<double, 6, 1> x = -JtJ.ldlt().solve(Jtr);
  if (!x.allFinite()) return Pose3::Identity();
  const Vec3 w = x.head<3>();
  const Mat3 R = w.norm() > 0 ? Mat3(Eigen::AngleAxisd(w.norm(), w.normalized())) : Mat3::Identity();
  return MakePose(R, x.tail<3>());
}

}  // namespace

Result<IcpResult> AlignIcp(const std::vector<Eigen::Vector3f>& source, const PointIndex& target, const Pose3& initial,
                           const IcpOptions& opt, const std::vector<Eigen::Vector3f>* normals) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  if (normals && static_cast<int>(normals->size()) != target.size())
    return InvalidArgument("icp: " + std::to_string(normals->size()) + " target normals for " +
                           std::to_string(target.size()) + " target points");
  if (!IsValidPose(initial)) return InvalidArgument("icp: the initial pose is not a finite rigid transform");
  if (static_cast<int>(source.size()) < opt.min_pairs || target.size() < opt.min_pairs)
    return InvalidArgument("icp: too few points (source " + std::to_string(source.size()) + ", target " +
                           std::to_string(target.size()) + ")");
  IcpResult result;
  result.X_TS = initial;
  double threshold = opt.max_correspondence_m;
  struct Pair {
    float dist_sq;
    int s, t;
  };
  std::vector<Pair> pairs;
  std::vector<Eigen::Vector3d> a, b, n;
  for (int it = 0; it < opt.max_iterations; ++it) {
    result.iterations = it + 1;
    const Eigen::Isometry3f X = result.X_TS.cast<float>();
    const float thr_sq = static_cast<float>(threshold * threshold);
    pairs.clear();
    for (int i = 0; i < static_cast<int>(source.size()); ++i) {
      const auto [j, d2] = target.NearestWithin(X * source[i], thr_sq);
      if (j >= 0) pairs.push_back({d2, i, j});
    }
    if (static_cast<int>(pairs.size()) < opt.min_pairs) break;
    const size_t keep = std::max<size_t>(opt.min_pairs, static_cast<size_t>(opt.trim_fraction * pairs.size()));
    if (keep < pairs.size()) {
      std::nth_element(pairs.begin(), pairs.begin() + keep, pairs.end(),
                       [](const Pair& p, const Pair& q) { return p.dist_sq < q.dist_sq; });
      pairs.resize(keep);
    }
    a.clear();
    b.clear();
    n.clear();
    for (const auto& p : pairs) {
      a.push_back((X * source[p.s]).cast<double>());
      b.push_back(target.points()[p.t].cast<double>());
      if (normals) n.push_back((*normals)[p.t].cast<double>());
    }
    const Pose3 delta = normals ? PointToPlaneStep(a, b, n) : KabschTransform(a, b);
    result.X_TS = delta * result.X_TS;
    threshold = std::max(opt.min_correspondence_m, threshold * opt.shrink_per_iteration);
    const double dt = delta.translation().norm();
    const double dr = Eigen::AngleAxisd(delta.linear()).angle();
    if (dt < opt.translation_tolerance_m && dr < opt.rotation_tolerance_rad && threshold <= opt.min_correspondence_m) {
      result.converged = true;
      break;
    }
  }
  // Final statistics at the floor distance.
  const Eigen::Isometry3f X = result.X_TS.cast<float>();
  const float floor_sq = static_cast<float>(opt.min_correspondence_m * opt.min_correspondence_m);
  double sum_sq = 0;
  int inliers = 0;
  for (const auto& p : source) {
    const auto [j, d2] = target.NearestWithin(X * p, floor_sq);
    if (j >= 0) sum_sq += d2, ++inliers;
  }
  result.inlier_fraction = static_cast<double>(inliers) / source.size();
  result.rmse_m = inliers ? std::sqrt(sum_sq / inliers) : 0.0;
  return result;
}

}  // namespace vantage
