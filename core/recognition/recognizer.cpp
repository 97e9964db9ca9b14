#include "core/recognition/recognizer.h"

#include <algorithm>
#include <chrono>
#include <mutex>

#include "core/common/parallel.h"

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
  VANTAGE_RETURN_IF_ERROR(range_denoise.Validate());
  VANTAGE_RETURN_IF_ERROR(segmentation.Validate());
  VANTAGE_RETURN_IF_ERROR(grouping.Validate());
  VANTAGE_RETURN_IF_ERROR(icp.Validate());
  VANTAGE_RETURN_IF_ERROR(verification.Validate());
  VANTAGE_RETURN_IF_ERROR(pose_alternatives.Validate());
  if (top_templates < 1) return InvalidArgument("recognizer.top_templates must be >= 1");
  if (icp_max_points < 10) return InvalidArgument("recognizer.icp_max_points must be >= 10");
  if (query_max_keypoints < 0) return InvalidArgument("recognizer.query_max_keypoints must be >= 0");
  if (num_threads < 1) return InvalidArgument("recognizer.num_threads must be >= 1");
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
    const auto box = model->mesh.Bounds();
    r->bounds_.push_back({box.center_m(), 0.5 * box.size_m().norm()});
    r->model_indices_.emplace_back(m.samples_O.points_m);
    r->symmetry_motions_.push_back(m.symmetry.Motions());
    // An even subset of the samples is enough to find the lowest point within a few mm.
    const size_t stride = std::max<size_t>(1, m.samples_O.points_m.size() / 1000);
    auto& subset = r->penetration_samples_.emplace_back();
    for (size_t i = 0; i < m.samples_O.points_m.size(); i += stride) subset.push_back(m.samples_O.points_m[i]);
  }
  return r;
}

FeatureOptions Recognizer::QueryFeatureOptions() const {
  FeatureOptions f = db_->options().features;  // exactly as the templates were described ...
  f.num_threads = options_.num_threads;        // ... but on more threads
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

Result<DescribedQuery> DescribeQuery(const std::vector<Eigen::Vector3f>& points_C, const RecognitionDatabase& db,
                                     const RangeDenoiseOptions& denoise, int num_threads) {
  DescribedQuery out;
  VANTAGE_ASSIGN_OR_RETURN(RangeDenoiseResult denoised, DenoiseRanges(points_C, denoise));
  out.range_noise_m = denoised.estimate.sigma_m;
  out.points_C = VoxelDownsample(denoised.points_C, db.options().cloud_voxel_m);
  FeatureOptions f = db.options().features;  // exactly as the templates were described ...
  f.num_threads = num_threads;               // ... on any number of threads
  VANTAGE_ASSIGN_OR_RETURN(out.features, ComputeFeatures(out.points_C, f));
  return out;
}

Result<ClusterRanking> Recognizer::Classify(const std::vector<Eigen::Vector3f>& points, int top_k) const {
  if (top_k < 1) return InvalidArgument("classify: top_k must be >= 1");
  VANTAGE_ASSIGN_OR_RETURN(DescribedQuery q, DescribeQuery(points, *db_, options_.range_denoise, options_.num_threads));
  ClusterRanking out;
  out.range_noise_m = q.range_noise_m;
  out.num_points = static_cast<int>(q.points_C.size());
  for (const auto& p : q.points_C) out.centroid_C += p;
  if (!q.points_C.empty()) out.centroid_C /= static_cast<float>(q.points_C.size());
  out.num_features = q.features.size();
  VANTAGE_ASSIGN_OR_RETURN(out.ranking, db_->tree().Query(q.features.descriptors, top_k));
  return out;
}

Result<IcpResult> Recognizer::RefinePose(const std::vector<Eigen::Vector3f>& points_C, int model,
                                         const Pose3& X_CO) const {
  return AlignIcp(points_C, model_indices_[model], X_CO.inverse(), options_.icp, &db_->models()[model].samples_O.normals);
}

HypothesisToVerify Recognizer::ToVerify(int model, const Pose3& X_CO) const {
  const BoundingSphere& b = bounds_[model];
  return {mesh_ids_[model], X_CO, b.centre_O, b.radius_m, &penetration_samples_[model]};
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
  // Workers ask `should_stop` one at a time; the first stop (or error) wins
  // and names the stage it happened before.
  std::mutex mutex;
  bool failed = false;  // guarded by mutex while workers run
  Status failure;
  const auto fail = [&](Status status) {
    std::lock_guard lock(mutex);
    if (!failed) failed = true, failure = std::move(status);
  };
  const auto stop_before = [&](const std::string& stage) {
    std::lock_guard lock(mutex);
    if (failed) return true;
    if (!(should_stop && should_stop())) return false;
    failed = true;
    failure = Cancelled("recognize: stopped by the caller before " + stage);
    return true;
  };
  if (stop_before("segmentation")) return failure;
  const auto t_start = std::chrono::steady_clock::now();
  RecognitionResult result;
  const OrganisedCloud cloud = DepthToCloud(depth, camera);

  auto t = std::chrono::steady_clock::now();
  VANTAGE_ASSIGN_OR_RETURN(Segmentation seg, SegmentTabletop(cloud.points_C, options_.segmentation));
  result.table_found = seg.plane_found;
  result.times.segmentation_ms = Ms(t);
  const int n_clusters = static_cast<int>(seg.clusters.size());
  const std::string of_n = " of " + std::to_string(n_clusters);
  const auto& templates = db_->templates();

  // 1. Per cluster, in parallel: features, the VP-Tree ranking, and the
  //    starting poses of the hypotheses (the template's coarse pose, and the
  //    pose of the largest geometrically consistent group of correspondences).
  struct PoseJob {
    int cluster;
    VpTemplateMatch match;
    Pose3 X_CO;
    double icp_rmse_m = 0, icp_ms = 0;
  };
  struct ClusterWork {
    ClusterRanking ranking;
    std::vector<Eigen::Vector3f> icp_source;  // an even subset: enough to constrain the pose, few enough to be cheap
    std::vector<PoseJob> jobs;
    double features_ms = 0, vp_tree_ms = 0, grouping_ms = 0;
  };
  std::vector<ClusterWork> work(n_clusters);
  FeatureOptions feature_options = QueryFeatureOptions();
  feature_options.num_threads = 1;  // parallel over clusters instead
  if (options_.query_max_keypoints > 0) feature_options.max_keypoints = options_.query_max_keypoints;
  ParallelFor(n_clusters, options_.num_threads, [&](int ci) {
    if (stop_before("the features of cluster " + std::to_string(ci) + of_n)) return;
    const Cluster& cluster = seg.clusters[ci];
    ClusterWork& w = work[ci];
    w.ranking.centroid_C = cluster.centroid;
    w.ranking.num_points = static_cast<int>(cluster.points.size());
    auto tc = std::chrono::steady_clock::now();
    Result<RangeDenoiseResult> denoised = DenoiseRanges(cluster.points, options_.range_denoise);
    if (!denoised.ok()) return fail(denoised.status());
    w.ranking.range_noise_m = denoised->estimate.sigma_m;
    const std::vector<Eigen::Vector3f>& points_C = denoised->points_C;
    Result<Features> f = ComputeFeatures(points_C, feature_options);
    if (!f.ok()) return fail(f.status());
    w.ranking.num_features = f->size();
    w.features_ms = Ms(tc);
    tc = std::chrono::steady_clock::now();
    if (options_.use_vp_tree) {
      auto ranking = db_->tree().Query(f->descriptors, options_.top_templates);
      if (!ranking.ok()) return fail(ranking.status());
      w.ranking.ranking = std::move(ranking).value();
    } else {
      w.ranking.ranking = RankTemplatesByMatches(f->descriptors);
    }
    w.vp_tree_ms = Ms(tc);
    const size_t stride = std::max<size_t>(1, points_C.size() / options_.icp_max_points);
    for (size_t i = 0; i < points_C.size(); i += stride) w.icp_source.push_back(points_C[i]);

    for (const VpTemplateMatch& match : w.ranking.ranking) {
      const TemplateRecord& tmpl = templates[match.template_index];
      std::vector<Pose3> starts{PoseFromTemplate(tmpl, cluster.centroid)};
      if (options_.use_grouping) {
        tc = std::chrono::steady_clock::now();
        const auto corrs = MatchDescriptors(tmpl.features.descriptors, f->descriptors, options_.max_descriptor_distance_sq);
        std::vector<Eigen::Vector3f> model_kp_O;
        model_kp_O.reserve(tmpl.features.keypoints.size());
        const Eigen::Isometry3f X_OT = tmpl.X_OT.cast<float>();
        for (const auto& k : tmpl.features.keypoints) model_kp_O.push_back(X_OT * k);
        auto groups = GroupCorrespondences(model_kp_O, f->keypoints, corrs, options_.grouping);
        if (groups.ok() && !groups->empty()) {
          // Without verification to choose, the grouped pose replaces the coarse one.
          if (!options_.use_verification) starts.clear();
          starts.push_back(groups->front().X_SM);
        }
        w.grouping_ms += Ms(tc);
      }
      for (const Pose3& X_CO : starts) w.jobs.push_back({ci, match, X_CO});
      if (!options_.use_verification) break;  // without verification: the best template per cluster
    }
  });
  if (failed) return failure;

  // 2. Every hypothesis refined by ICP, in parallel.
  std::vector<PoseJob> jobs;
  for (ClusterWork& w : work) {
    result.times.features_ms += w.features_ms;
    result.times.vp_tree_ms += w.vp_tree_ms;
    result.times.grouping_ms += w.grouping_ms;
    jobs.insert(jobs.end(), w.jobs.begin(), w.jobs.end());
  }
  if (options_.use_icp) {
    ParallelFor(static_cast<int>(jobs.size()), options_.num_threads, [&](int j) {
      PoseJob& job = jobs[j];
      if (stop_before("the pose of template " + std::to_string(job.match.template_index) + " (cluster " +
                      std::to_string(job.cluster) + of_n + ")"))
        return;
      const auto tj = std::chrono::steady_clock::now();
      const int m = job.match.model_index;
      auto icp = RefinePose(work[job.cluster].icp_source, m, job.X_CO);
      if (icp.ok()) {
        job.X_CO = icp->X_TS.inverse();
        job.icp_rmse_m = icp->rmse_m;
      }
      job.icp_ms = Ms(tj);
    });
    if (failed) return failure;
    for (const PoseJob& job : jobs) result.times.icp_ms += job.icp_ms;
  }
  std::vector<Detection> candidates;
  for (const PoseJob& job : jobs) {
    Detection d;
    d.model_index = job.match.model_index;
    d.model = db_->models()[job.match.model_index].name;
    d.vp_tree_score = job.match.score;
    d.cluster = job.cluster;
    d.template_index = job.match.template_index;
    d.icp_rmse_m = job.icp_rmse_m;
    d.X_CO = job.X_CO;
    d.score = -job.match.score;
    candidates.push_back(d);
  }
  for (ClusterWork& w : work) result.clusters.push_back(std::move(w.ranking));

  // 3. Global hypothesis verification.
  if (options_.use_verification && !candidates.empty()) {
    if (stop_before("verification")) return failure;
    t = std::chrono::steady_clock::now();
    std::vector<HypothesisToVerify> hyps;
    for (const Detection& c : candidates) hyps.push_back(ToVerify(c.model_index, c.X_CO));
    VerificationOptions verification = options_.verification;
    verification.num_threads = options_.num_threads;
    VerificationContext context;
    context.has_table_plane = seg.plane_found;
    context.table_plane_C = seg.plane;
    VANTAGE_ASSIGN_OR_RETURN(auto verdicts,
                             VerifyHypotheses(depth, camera, *renderer_, hyps, verification, context));
    const auto take_verdict = [&](const VerificationResult& v, Detection& d) {
      d.score = v.score;
      d.support_fraction = v.support_fraction();
      d.continuation = v.continuation(verification.min_edges);
      d.table_penetration_m = v.penetration_m;
    };
    for (size_t i = 0; i < candidates.size(); ++i) {
      if (!verdicts[i].kept) continue;
      Detection d = candidates[i];
      take_verdict(verdicts[i], d);
      result.detections.push_back(d);
    }
    result.times.verification_ms = Ms(t);

    // 4. Turned poses of the detections (pose_alternatives.h): refined by
    //    ICP (counted in icp_ms) and verified (in verification_ms); one
    //    replaces the detection's pose when it scores higher.
    if (options_.pose_alternatives.max_alternatives > 0 && !result.detections.empty()) {
      if (stop_before("the pose alternatives")) return failure;
      struct Alternative {
        size_t detection;
        Pose3 X_CO;
        double icp_rmse_m = 0;
      };
      std::vector<std::vector<Alternative>> per_detection(result.detections.size());
      std::vector<double> search_ms(result.detections.size(), 0.0);
      ParallelFor(static_cast<int>(result.detections.size()), options_.num_threads, [&](int i) {
        const Detection& d = result.detections[i];
        const auto tj = std::chrono::steady_clock::now();
        const int m = d.model_index;
        const auto& source = work[d.cluster].icp_source;
        auto alternatives = BetterPoseAlternatives(source, model_indices_[m], d.X_CO, options_.pose_alternatives,
                                                   &db_->models()[m].samples_O.normals, &symmetry_motions_[m]);
        if (!alternatives.ok()) return fail(alternatives.status());
        for (const PoseAlternative& a : *alternatives) {
          auto icp = RefinePose(source, m, a.X_CO);
          if (icp.ok()) per_detection[i].push_back({static_cast<size_t>(i), icp->X_TS.inverse(), icp->rmse_m});
        }
        search_ms[i] = Ms(tj);
      });
      if (failed) return failure;
      for (double ms : search_ms) result.times.icp_ms += ms;
      std::vector<Alternative> alternatives;
      for (auto& v : per_detection) alternatives.insert(alternatives.end(), v.begin(), v.end());
      if (!alternatives.empty()) {
        t = std::chrono::steady_clock::now();
        std::vector<HypothesisToVerify> alt_hyps;
        for (const Alternative& a : alternatives)
          alt_hyps.push_back(ToVerify(result.detections[a.detection].model_index, a.X_CO));
        VANTAGE_ASSIGN_OR_RETURN(auto alt_verdicts,
                                 VerifyHypotheses(depth, camera, *renderer_, alt_hyps, verification, context));
        for (size_t k = 0; k < alternatives.size(); ++k) {
          Detection& d = result.detections[alternatives[k].detection];
          if (!alt_verdicts[k].accepted || alt_verdicts[k].score <= d.score) continue;
          d.X_CO = alternatives[k].X_CO;
          d.icp_rmse_m = alternatives[k].icp_rmse_m;
          take_verdict(alt_verdicts[k], d);
        }
        result.times.verification_ms += Ms(t);
      }
    }
  } else {
    result.detections = std::move(candidates);
  }
  std::stable_sort(result.detections.begin(), result.detections.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  for (Detection& d : result.detections) d.X_CM = d.X_CO * db_->models()[d.model_index].X_MO.inverse();
  result.times.total_ms = Ms(t_start);
  return result;
}

}  // namespace vantage
