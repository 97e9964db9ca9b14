#pragma once
// The static recognition pipeline (dissertation ch. 4, Fig. 4.1):
//   depth image → cloud in C → table plane removed, Euclidean clusters →
//   per cluster: uniform keypoints, descriptors, VP-Tree ranking of the
//   templates (class + coarse pose) → for the best templates: descriptor
//   correspondences, geometric-consistency grouping (pose), robust ICP
//   (refined pose) → global hypothesis verification over the whole scene →
//   turned poses of each detection tried (pose_alternatives.h) →
//   detections (model, X_CO, score).
// Each stage can be switched off, so its gain can be measured.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/mesh/object_database.h"
#include "core/recognition/grouping.h"
#include "core/recognition/pose_alternatives.h"
#include "core/recognition/range_denoise.h"
#include "core/recognition/icp.h"
#include "core/recognition/recognition_database.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/verification.h"
#include "core/render/depth_image.h"

namespace vantage {

struct RecognizerOptions {
  // Range noise is measured on every query and smoothed along the rays when
  // it is high (range_denoise.h); noise-free and mildly noisy clouds pass as they are.
  RangeDenoiseOptions range_denoise;
  SegmentationOptions segmentation;
  // Templates per cluster turned into hypotheses. 4 rather than 5: on the
  // validation scenes, 17 % less time with higher precision and equal recall.
  int top_templates = 4;
  int icp_max_points = 500;              // cluster points used by ICP (an even subset)
  // Threads of one call: Recognize works on clusters, then on pose
  // hypotheses, in parallel; Classify gives them to PCL's feature estimators.
  int num_threads = 2;
  // Keypoints described per cluster of Recognize (0 = as many as the
  // templates have, 400). SHOT dominates the features' cost, in proportion
  // to this. Classify always describes like the templates: it is the sensor
  // whose observation model the active planner learned.
  int query_max_keypoints = 250;
  float max_descriptor_distance_sq = 0.25f;  // SHOT descriptors are unit length
  // false: the classic pipeline without the VP-Tree (PCL's correspondence
  // grouping tutorial): every template's descriptors are matched by brute
  // force and the templates with the most matches are kept. For baselines.
  bool use_vp_tree = true;
  bool use_grouping = true;
  bool use_icp = true;
  bool use_verification = true;
  GroupingOptions grouping;
  // Every hypothesis is refined; verification picks among them, so 20
  // iterations (the inlier distance has shrunk to its floor after 13) do.
  IcpOptions icp{.max_iterations = 20};
  VerificationOptions verification;
  // After verification, every detection's pose turned about its own axes
  // (pose_alternatives.h); max_alternatives = 0 turns this off.
  PoseAlternativesOptions pose_alternatives;
  Status Validate() const;
};

struct ClusterRanking {
  Eigen::Vector3f centroid_C = Eigen::Vector3f::Zero();
  int num_points = 0;
  int num_features = 0;
  double range_noise_m = 0;              // estimated σ of the range noise of these points, metres (range_denoise.h)
  std::vector<VpTemplateMatch> ranking;  // best first
};

struct Detection {
  int model_index = 0;
  std::string model;
  Pose3 X_CO;                 // object in the camera frame
  Pose3 X_CM;                 // the model's file frame in the camera frame (X_CO · X_MO⁻¹; = X_CO for built-ins)
  double score = 0;           // verification score (support − w·occlusion), or −VP-Tree score without verification
  double support_fraction = 0;
  double continuation = 0;    // share of its silhouette edges where the observed surface goes on (verification.h)
  double table_penetration_m = 0;  // how deep it reaches below the table plane (verification.h)
  double vp_tree_score = 0;   // of the template it came from (lower is better)
  int cluster = 0;
  int template_index = 0;
  double icp_rmse_m = 0;
};

struct StageTimes {
  double segmentation_ms = 0, features_ms = 0, vp_tree_ms = 0, grouping_ms = 0, icp_ms = 0, verification_ms = 0,
         total_ms = 0;
};

struct RecognitionResult {
  bool table_found = false;
  std::vector<ClusterRanking> clusters;
  std::vector<Detection> detections;
  StageTimes times;
};

// An object's points as the detector sees them (Recognizer::Classify and the
// observation-model learner): ranges smoothed when noisy (range_denoise.h),
// downsampled to the templates' density, described exactly like the templates.
struct DescribedQuery {
  std::vector<Eigen::Vector3f> points_C;  // after denoising and downsampling
  Features features;
  double range_noise_m = 0;  // estimated σ of the input's range noise, metres
};
Result<DescribedQuery> DescribeQuery(const std::vector<Eigen::Vector3f>& points_C, const RecognitionDatabase& db,
                                     const RangeDenoiseOptions& denoise, int num_threads);

// Asked between stages and before every cluster and pose hypothesis of a
// Recognize call; returning true stops the call with StatusCode::kCancelled.
// Lets a server honour its client's deadline. Called by one thread at a
// time, but possibly by one of the call's worker threads.
using ShouldStopFn = std::function<bool()>;

class Recognizer {
 public:
  // `objects` must hold the meshes of the database's models (by name); they
  // are rendered for verification.
  static Result<std::unique_ptr<Recognizer>> Create(std::shared_ptr<const RecognitionDatabase> db,
                                                    const ObjectDatabase& objects, const RecognizerOptions& options = {});

  // Thread-safe. INVALID_ARGUMENT when the image does not match the camera;
  // CANCELLED when `should_stop` (optional) returned true (the stage reached is
  // named in the message). A stage that has started runs to its end.
  Result<RecognitionResult> Recognize(const DepthImage& depth, const PinholeCamera& camera,
                                      const ShouldStopFn& should_stop = {}) const;
  // The VP-Tree ranking of one object's points (in a sensor frame); top_k best templates.
  Result<ClusterRanking> Classify(const std::vector<Eigen::Vector3f>& points, int top_k) const;

  const RecognitionDatabase& database() const { return *db_; }
  const RecognizerOptions& options() const { return options_; }

 private:
  Recognizer() = default;
  FeatureOptions QueryFeatureOptions() const;
  std::vector<VpTemplateMatch> RankTemplatesByMatches(const Eigen::MatrixXf& descriptors) const;
  // ICP of a cluster's points against a model's samples, from X_CO.
  Result<IcpResult> RefinePose(const std::vector<Eigen::Vector3f>& points_C, int model, const Pose3& X_CO) const;
  // The verification input of a model at X_CO.
  HypothesisToVerify ToVerify(int model, const Pose3& X_CO) const;
  std::shared_ptr<const RecognitionDatabase> db_;
  RecognizerOptions options_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<int> mesh_ids_;              // per database model
  struct BoundingSphere {
    Vec3 centre_O;
    double radius_m;
  };
  std::vector<BoundingSphere> bounds_;     // per database model: contains its mesh
  std::vector<PointIndex> model_indices_;  // surface samples per model, for ICP
  std::vector<std::vector<Pose3>> symmetry_motions_;  // per model (ModelSymmetry::Motions)
  std::vector<std::vector<Eigen::Vector3f>> penetration_samples_;  // per model: ~1000 samples, for verification
};

}  // namespace vantage
