#include "core/recognition/recognizer.h"

#include <algorithm>
#include <chrono>

namespace vantage {
namespace {

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

// Coarse pose from a template: the object is seen from the same direction as
// the template camera T saw it. T is turned onto the ray towards the cluster
// centroid and moved so the template's visible centroid lands on the cluster's.
Pose3 PoseFromTemplate(const TemplateRecord& t, const Eigen::Vector3f& cluster_centroid_C) {
  const Vec3 ray = cluster_centroid_C.cast<double>().normalized();
  const Mat3 R_CT = Quat::FromTwoVectors(Vec3::UnitZ(), ray).toRotationMatrix();
  const Vec3 p_CT = cluster_centroid_C.cast<double>() - R_CT * t.centroid_T.cast<double>();
  return MakePose(R_CT, p_CT) * t.X_OT.inverse();
}

}  // namespace

Status RecognizerOptions::Validate() const {
  VANTAGE_RETURN_IF_ERROR(segmentation.Validate());
  VANTAGE_RETURN_IF_ERROR(grouping.Validate());
  VANTAGE_RETURN_IF_ERROR(icp.Validate());
  VANTAGE_RETURN_IF_ERROR(verification.Validate());
  if (top_templates < 1) return InvalidArgument("recognizer.top_templates must be >= 1");
  if (icp_max_points < 10) return InvalidArgument("recognizer.icp_max_points must be >= 10");
  if (feature_threads < 1) return InvalidArgument("recognizer.feature_threads must be >= 1");
  if (!(max_descriptor_distance_sq > 0)) return InvalidArgument("recognizer.max_descriptor_distance_sq must be > 0");
  return Status::Ok();
}

Result<std::unique_ptr<Recognizer>> Recognizer::Create(std::shared_ptr<const RecognitionDatabase> db,
                                                       const ObjectDatabase& objects, const RecognizerOptions& options) {
  if (!db) return InvalidArgument("recognizer: no recognition database");
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<Recognizer> r(new Recognizer());
  r->db_ = std::move(db);
  r->options_ = options;
  r->options_.segmentation.voxel_m = r->db_->options().cloud_voxel_m;  // the same density as the templates
  r->renderer_ = std::make_unique<Renderer>();
  for (const auto& m : r->db_->models()) {
    VANTAGE_ASSIGN_OR_RETURN(const ObjectModel* model, objects.Get(m.name));
    VANTAGE_ASSIGN_OR_RETURN(int id, r->renderer_->AddMesh(model->mesh));
    r->mesh_ids_.push_back(id);
    r->model_indices_.emplace_back(m.samples_O.points_m);
  }
  return r;
}

FeatureOptions Recognizer::QueryFeatureOptions() const {
  FeatureOptions f = db_->options().features;  // exactly as the templates were described ...
  f.num_threads = options_.feature_threads;    // ... but on more threads
  return f;
}

std::vector<VpTemplateMatch> Recognizer::RankTemplatesByMatches(const Eigen::MatrixXf& descriptors) const {
  // Score in the VP-Tree's range [0, 2], lower is better: 2 (1 − matches / features).
  std::vector<VpTemplateMatch> all;
  const auto& templates = db_->templates();
  const double n = std::max<Eigen::Index>(1, descriptors.rows());
  for (size_t i = 0; i < templates.size(); ++i) {
    const auto corrs = MatchDescriptors(templates[i].features.descriptors, descriptors, options_.max_descriptor_distance_sq);
    all.push_back({static_cast<int>(i), templates[i].model_index, templates[i].view_index,
                   2.0 * (1.0 - static_cast<double>(corrs.size()) / n)});
  }
  const size_t k = std::min<size_t>(all.size(), static_cast<size_t>(options_.top_templates));
  std::partial_sort(all.begin(), all.begin() + k, all.end(),
                    [](const VpTemplateMatch& a, const VpTemplateMatch& b) { return a.score < b.score; });
  all.resize(k);
  return all;
}

Result<ClusterRanking> Recognizer::Classify(const std::vector<Eigen::Vector3f>& points, int top_k) const {
  if (top_k < 1) return InvalidArgument("classify: top_k must be >= 1");
  ClusterRanking out;
  const std::vector<Eigen::Vector3f> sampled = VoxelDownsample(points, db_->options().cloud_voxel_m);
  out.num_points = static_cast<int>(sampled.size());
  for (const auto& p : sampled) out.centroid_C += p;
  if (!sampled.empty()) out.centroid_C /= static_cast<float>(sampled.size());
  VANTAGE_ASSIGN_OR_RETURN(Features f, ComputeFeatures(sampled, QueryFeatureOptions()));
  out.num_features = f.size();
  VANTAGE_ASSIGN_OR_RETURN(out.ranking, db_->tree().Query(f.descriptors, top_k));
  return out;
}

Result<RecognitionResult> Recognizer::Recognize(const DepthImage& depth, const PinholeCamera& camera,
                                               const ShouldStopFn& should_stop) const {
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  if (depth.width_px != camera.width_px || depth.height_px != camera.height_px ||
      depth.depth_m.size() != static_cast<size_t>(camera.pixel_count()))
    return InvalidArgument("recognize: the depth image (" + std::to_string(depth.width_px) + "x" +
                           std::to_string(depth.height_px) + ", " + std::to_string(depth.depth_m.size()) +
                           " values) does not match the camera (" + std::to_string(camera.width_px) + "x" +
                           std::to_string(camera.height_px) + ")");
  const auto stopped = [&] { return should_stop && should_stop(); };
  const auto cancelled = [](const std::string& before) {
    return Cancelled("recognize: stopped by the caller before " + before);
  };
  if (stopped()) return cancelled("segmentation");
  const auto t_start = std::chrono::steady_clock::now();
  RecognitionResult result;
  const OrganisedCloud cloud = DepthToCloud(depth, camera);

  auto t = std::chrono::steady_clock::now();
  VANTAGE_ASSIGN_OR_RETURN(Segmentation seg, SegmentTabletop(cloud.points_C, options_.segmentation));
  result.table_found = seg.plane_found;
  result.times.segmentation_ms = Ms(t);
  const std::string of_n = " of " + std::to_string(seg.clusters.size());

  struct Candidate {
    Detection detection;
    int mesh_id;
  };
  std::vector<Candidate> candidates;
  const auto& templates = db_->templates();
  for (int ci = 0; ci < static_cast<int>(seg.clusters.size()); ++ci) {
    if (stopped()) return cancelled("the features of cluster " + std::to_string(ci) + of_n);
    const Cluster& cluster = seg.clusters[ci];
    ClusterRanking cr;
    cr.centroid_C = cluster.centroid;
    cr.num_points = static_cast<int>(cluster.points.size());
    t = std::chrono::steady_clock::now();
    VANTAGE_ASSIGN_OR_RETURN(Features f, ComputeFeatures(cluster.points, QueryFeatureOptions()));
    cr.num_features = f.size();
    result.times.features_ms += Ms(t);
    t = std::chrono::steady_clock::now();
    if (options_.use_vp_tree) {
      VANTAGE_ASSIGN_OR_RETURN(cr.ranking, db_->tree().Query(f.descriptors, options_.top_templates));
    } else {
      cr.ranking = RankTemplatesByMatches(f.descriptors);
    }
    result.times.vp_tree_ms += Ms(t);

    // ICP runs on an even subset of the cluster: enough points to constrain
    // the pose, few enough to keep it cheap.
    std::vector<Eigen::Vector3f> icp_source;
    const size_t stride = std::max<size_t>(1, cluster.points.size() / options_.icp_max_points);
    for (size_t i = 0; i < cluster.points.size(); i += stride) icp_source.push_back(cluster.points[i]);

    for (const VpTemplateMatch& match : cr.ranking) {
      if (stopped())
        return cancelled("the pose of template " + std::to_string(match.template_index) + " (cluster " +
                         std::to_string(ci) + of_n + ")");
      const TemplateRecord& tmpl = templates[match.template_index];
      // Starting poses: the template's coarse pose, and the pose of the
      // largest geometrically consistent group of correspondences.
      std::vector<Pose3> starts{PoseFromTemplate(tmpl, cluster.centroid)};
      if (options_.use_grouping) {
        t = std::chrono::steady_clock::now();
        const auto corrs = MatchDescriptors(tmpl.features.descriptors, f.descriptors, options_.max_descriptor_distance_sq);
        std::vector<Eigen::Vector3f> model_kp_O;
        model_kp_O.reserve(tmpl.features.keypoints.size());
        const Eigen::Isometry3f X_OT = tmpl.X_OT.cast<float>();
        for (const auto& k : tmpl.features.keypoints) model_kp_O.push_back(X_OT * k);
        auto groups = GroupCorrespondences(model_kp_O, f.keypoints, corrs, options_.grouping);
        if (groups.ok() && !groups->empty()) {
          // Without verification to choose, the grouped pose replaces the coarse one.
          if (!options_.use_verification) starts.clear();
          starts.push_back(groups->front().X_SM);
        }
        result.times.grouping_ms += Ms(t);
      }
      for (Pose3 X_CO : starts) {
        Detection d;
        d.model_index = match.model_index;
        d.model = db_->models()[match.model_index].name;
        d.vp_tree_score = match.score;
        d.cluster = ci;
        d.template_index = match.template_index;
        if (options_.use_icp) {
          t = std::chrono::steady_clock::now();
          auto icp = AlignIcp(icp_source, model_indices_[match.model_index], X_CO.inverse(), options_.icp,
                              &db_->models()[match.model_index].samples_O.normals);
          if (icp.ok()) {
            X_CO = icp->X_TS.inverse();
            d.icp_rmse_m = icp->rmse_m;
          }
          result.times.icp_ms += Ms(t);
        }
        d.X_CO = X_CO;
        d.score = -match.score;
        candidates.push_back({d, mesh_ids_[match.model_index]});
      }
      if (!options_.use_verification) break;  // without verification: the best template per cluster
    }
    result.clusters.push_back(std::move(cr));
  }

  if (options_.use_verification && !candidates.empty()) {
    if (stopped()) return cancelled("verification");
    t = std::chrono::steady_clock::now();
    std::vector<HypothesisToVerify> hyps;
    for (const auto& c : candidates) hyps.push_back({c.mesh_id, c.detection.X_CO});
    VANTAGE_ASSIGN_OR_RETURN(auto verdicts, VerifyHypotheses(depth, camera, *renderer_, hyps, options_.verification));
    for (size_t i = 0; i < candidates.size(); ++i) {
      if (!verdicts[i].kept) continue;
      Detection d = candidates[i].detection;
      d.score = verdicts[i].score;
      d.support_fraction = verdicts[i].support_fraction();
      result.detections.push_back(d);
    }
    result.times.verification_ms = Ms(t);
  } else {
    for (const auto& c : candidates) result.detections.push_back(c.detection);
  }
  std::stable_sort(result.detections.begin(), result.detections.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  result.times.total_ms = Ms(t_start);
  return result;
}

}  // namespace vantage
