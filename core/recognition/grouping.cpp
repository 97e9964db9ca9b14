#include "core/recognition/grouping.h"

#include <pcl/console/print.h>
#include <pcl/correspondence.h>
#include <pcl/point_types.h>
#include <pcl/recognition/cg/geometric_consistency.h>

#include <algorithm>

namespace vantage {

Status GroupingOptions::Validate() const {
  if (!(consistency_m > 0)) return InvalidArgument("grouping.consistency_m must be > 0");
  if (min_group_size < 3) return InvalidArgument("grouping.min_group_size must be >= 3");
  return Status::Ok();
}

std::vector<Correspondence> MatchDescriptors(const Eigen::MatrixXf& model, const Eigen::MatrixXf& scene,
                                             float max_distance_sq) {
  std::vector<Correspondence> out;
  if (model.rows() == 0 || scene.rows() == 0 || model.cols() != scene.cols()) return out;
  // ‖s − m‖² = ‖s‖² + ‖m‖² − 2 s·m for all pairs at once.
  const Eigen::VectorXf mn = model.rowwise().squaredNorm();
  const Eigen::MatrixXf dots = scene * model.transpose();  // scene x model
  for (Eigen::Index s = 0; s < scene.rows(); ++s) {
    Eigen::Index best;
    const float d2 = (mn.transpose() - 2.0f * dots.row(s)).minCoeff(&best) + scene.row(s).squaredNorm();
    if (d2 <= max_distance_sq) out.push_back({static_cast<int>(best), static_cast<int>(s), std::max(0.0f, d2)});
  }
  return out;
}

Result<std::vector<PoseGroup>> GroupCorrespondences(const std::vector<Eigen::Vector3f>& model_kp,
                                                    const std::vector<Eigen::Vector3f>& scene_kp,
                                                    const std::vector<Correspondence>& corrs,
                                                    const GroupingOptions& opt) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  std::vector<PoseGroup> groups;
  if (static_cast<int>(corrs.size()) < opt.min_group_size) return groups;
  auto to_pcl = [](const std::vector<Eigen::Vector3f>& pts) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
    for (const auto& p : pts) c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    return c;
  };
  pcl::CorrespondencesPtr pc(new pcl::Correspondences);
  for (const auto& c : corrs) {
    if (c.model < 0 || c.model >= static_cast<int>(model_kp.size()) || c.scene < 0 || c.scene >= static_cast<int>(scene_kp.size()))
      return InvalidArgument("grouping: a correspondence refers to a keypoint that does not exist");
    pc->push_back(pcl::Correspondence(c.model, c.scene, c.descriptor_distance_sq));
  }
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // RANSAC inside warns on every small group
  pcl::GeometricConsistencyGrouping<pcl::PointXYZ, pcl::PointXYZ> gc;
  gc.setGCSize(opt.consistency_m);
  gc.setGCThreshold(opt.min_group_size);
  gc.setInputCloud(to_pcl(model_kp));
  gc.setSceneCloud(to_pcl(scene_kp));
  gc.setModelSceneCorrespondences(pc);
  std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> poses;
  std::vector<pcl::Correspondences> clustered;
  gc.recognize(poses, clustered);
  for (size_t g = 0; g < poses.size(); ++g) {
    PoseGroup group;
    group.X_SM.matrix() = poses[g].cast<double>();
    // Re-orthonormalise: PCL's float SVD result is rigid only to float precision.
    group.X_SM.linear() = Eigen::Quaterniond(group.X_SM.linear()).normalized().toRotationMatrix();
    for (const auto& c : clustered[g]) group.members.push_back({c.index_query, c.index_match, c.distance});
    groups.push_back(std::move(group));
  }
  std::stable_sort(groups.begin(), groups.end(),
                   [](const PoseGroup& a, const PoseGroup& b) { return a.members.size() > b.members.size(); });
  return groups;
}

}  // namespace vantage
