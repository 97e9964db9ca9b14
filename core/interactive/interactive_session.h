#pragma once
// Interactive recognition as a state machine a server can hold per session
// (dissertation sec. 6.4, Algorithm 2; no gRPC here): the particle filter
// over the target's pose (particle_filter.h), the world pushes are simulated
// in (rollout_world.h), and the choice of the next push.
//
//   Observe       a depth view with its camera pose, after the push the robot
//                 executed (if any). The first view initialises the filter
//                 (line 3): around the static recogniser's detections of the
//                 target, and on the parts of the table something hides from
//                 the camera. Later views: the process model of the executed
//                 push (line 15; the push rolled out with the target at the
//                 heaviest distinct particles, each particle moved like the
//                 nearest of them, then Gaussian noise), the measurement
//                 update (lines 16–17), resampling on the effective sample
//                 size (line 18) and replenishment from the occluded table
//                 (line 19; the dissertation's "random samples from the
//                 occlusion volume").
//   NextBestPush  lines 5–12: a pose b* drawn from the particles by weight,
//                 candidate pushes from the observed surface towards it
//                 (Fig. 6.7), each rolled out on a worker thread with the
//                 target at b* (its own Bullet world and renderer per
//                 worker), the expected depth ẑ rendered at the filter's
//                 resolution, and the expected information gain
//                 E[I(u)] ≈ H(b, o) − H(b, o | ẑ, u) (eq. 6.5 with the
//                 one-sample approximation of eq. 6.7; the particles near b*
//                 share its motion — Assumption 6.1). Departure: by default
//                 the gain counts the pose part of the entropy only. The
//                 joint entropy of eq. 6.5 adds the occupancy of every pixel
//                 of every particle's map, about a bit per pixel, and
//                 changes in that term follow which particles the weight
//                 moves to (how many of their pixels are resolved), not what
//                 is learnt about the pose; it drowned the pose term (a push
//                 that uncovers the target scored below one into empty
//                 table). occupancy_gain_weight brings it back. Decision utility
//                 (eq. 2.9): gain − λ · action cost, the cost being how far
//                 the pusher travels. The baselines: the heuristic push (the
//                 candidate whose path crosses the most pose samples) and a
//                 random candidate.
//
// Determinism: every draw comes from the session's engine (seeded), and a
// rollout depends only on (pose, push); the workers' order does not matter.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/common/worker_pool.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/interactive/particle_filter.h"
#include "core/interactive/push_candidates.h"
#include "core/interactive/rollout_world.h"
#include "core/mesh/object_database.h"
#include "core/recognition/segmentation.h"
#include "core/render/depth_image.h"

namespace vantage {

class Recognizer;

enum class PushPolicy { kInformationGain, kHeuristic, kRandom };
const char* PushPolicyName(PushPolicy policy);  // "information-gain", "heuristic", "random"
Result<PushPolicy> ParsePushPolicy(const std::string& name);

struct InteractiveOptions {
  ParticleFilterOptions filter;          // planar noise (objects at rest on a table) by default
  RolloutOptions rollout;                // physics and the pusher
  PushSamplingOptions sampling;          // 32 candidates
  int downsample = 8;                    // sensor image → the filter's map (640 x 480 → 80 x 60)
  double push_noise_scale = 6;           // process noise after a push, in units of the look noise
  int motion_representatives = 8;        // rollouts of an executed push for the process model
  double lambda = 0;                     // weight of the action cost (pusher travel, m) in the utility
  // The information gain counts the pose part of the entropy, H(w), and this
  // much of the occupancy part (see the top). 1 = the joint entropy of eq. 6.5.
  double occupancy_gain_weight = 0;
  double init_detection_share = 0.7;     // of the first particles, around detections (when there are any)
  double init_sigma_translation_m = 0.02;  // around a detection
  double init_sigma_yaw_rad = 0.3;
  // The first view is weighed this many times, with a resampling and the
  // process noise times init_jitter_scale between the rounds: few of the
  // first samples are near the target, and a round moves the others towards
  // the best (an annealed start; see docs/interactive-recognition.md).
  int init_rounds = 4;
  double init_jitter_scale = 3;
  double occlusion_margin_m = 0.02;      // a table point is hidden when something is this much nearer
  double max_settle_shift_m = 0.02;      // a pose that moves more than this when placed in a rollout overlaps something
  double implausible_log_prior = -100;   // a pose inside a scene-model object: its weight times e^this (impossible)
  double footprint_overlap_m = 0.03;     // footprints (bounding boxes) may overlap this much before a pose is implausible
  double surface_stride_px = 4;          // observed surface points kept, every n-th pixel
  double converged_position_m = 0.01;    // the convergence test on the estimate's spread
  double converged_rotation_rad = 0.0873;  // 5°
  SegmentationOptions segmentation;      // the table plane and clusters of an observation
  std::uint64_t seed = 0;
  InteractiveOptions();
  Status Validate() const;
};

// What the session simulates pushes in.
enum class RolloutSource { kSceneModel, kObservation };
const char* RolloutSourceName(RolloutSource source);  // "scene model", "observation"

struct EvaluatedPush {
  PushAction action;
  double expected_gain_bits = 0;  // 0 unless rolled out: pose part + weight × occupancy part
  double pose_gain_bits = 0, occupancy_gain_bits = 0;
  double utility = 0;
  int particles_on_path = 0;
  bool evaluated = false;
  Pose3 X_WO_sampled_after = Pose3::Identity();  // b* after the rollout
  double physics_ms = 0, render_ms = 0, entropy_ms = 0;
};

struct PushPlan {
  PushPolicy policy = PushPolicy::kInformationGain;
  std::vector<EvaluatedPush> ranked;  // best first
  Pose3 X_WO_aimed = Pose3::Identity();  // b*
  int evaluated = 0;
  bool partial = false;               // the stop hook cut the rollouts short
  double total_ms = 0;
  double worker_ms = 0;               // summed over the candidates
};

struct TargetBeliefSummary {
  PoseEstimate estimate;
  double position_sd_m = 0, rotation_sd_rad = 0;  // of every particle (the covariance's traces)
  double core_position_sd_m = 0, core_rotation_sd_rad = 0;  // of the 90 % of the weight nearest the mean
  double entropy_bits = 0;            // of the pose belief: H(w) of the particles' atoms
  double occupancy_entropy_bits = 0;  // the weighted occupancy part of the joint entropy
  double effective_sample_size = 0;
  int particles = 0;
  int pushes = 0;
  bool converged = false;  // the core spread within converged_position_m and converged_rotation_rad
};

class InteractiveSession {
 public:
  // `target` and `scene_objects` (the models of the scene model, when there
  // is one) must outlive the session; so must `pool` and `recognizer` (may be
  // null: no detections to start from). `scene_model`: the other objects and
  // the table (no target); null: worlds are built from the observations.
  static Result<std::unique_ptr<InteractiveSession>> Create(const ObjectModel& target, const Scene* scene_model,
                                                            const ObjectDatabase* scene_objects,
                                                            const InteractiveOptions& options, WorkerPool* pool,
                                                            const Recognizer* recognizer);
  ~InteractiveSession();

  // See the top. `executed` (optional) is the push since the last view;
  // `others_now` (optional, scene-model sessions) the other objects' poses
  // now, in the scene model's order. INVALID_ARGUMENT naming the field for a
  // bad image, camera, pose or push; FAILED_PRECONDITION for a push before
  // the first view or a scene-model update without a scene model. On error
  // nothing changes.
  Status Observe(const DepthImage& depth, const PinholeCamera& camera, const Pose3& X_WC,
                 const std::optional<PushAction>& executed, const std::vector<Pose3>* others_now);
  // FAILED_PRECONDITION before the first view or when no candidate can be
  // sampled (no observed surface within reach of b*). `stop` (optional) is
  // asked between rollouts: true stops them (the plan is then partial).
  Result<PushPlan> NextBestPush(PushPolicy policy, const std::function<bool()>& stop = {});
  // The information gain of given pushes with the target at X_WO_aimed (the
  // rollouts of NextBestPush's information-gain policy), in their order;
  // `evaluated` says which ran before `stop`.
  Result<std::vector<EvaluatedPush>> EvaluatePushes(const std::vector<PushAction>& pushes, const Pose3& X_WO_aimed,
                                                    const std::function<bool()>& stop = {});
  TargetBeliefSummary Belief() const;

  const ParticleFilter& filter() const { return *filter_; }
  RolloutSource rollout_source() const { return scene_model_ ? RolloutSource::kSceneModel : RolloutSource::kObservation; }
  int observations() const { return observations_; }
  int pushes() const { return pushes_; }
  const InteractiveOptions& options() const { return options_; }

  // The state (filter, engine, the last view's surface and clusters, the
  // scene model's poses, counters) as bytes and back; Restore needs a
  // session made by Create with the same arguments. DATA_LOSS for bytes that
  // do not fit.
  std::string Snapshot() const;
  Status Restore(const std::string& bytes);

 private:
  InteractiveSession() = default;
  Result<std::vector<Pose3>> OccludedTablePoses(int count, RandomEngine& rng) const;
  // False for a pose whose footprint (its bounding box on the table, shrunk
  // by half the allowed overlap) overlaps that of an object of the scene
  // model; always true without a scene model.
  bool Plausible(const Pose3& X_WO) const;
  Status PrepareWorlds();  // one rollout world and target renderer per worker, for the current scene
  Result<PoseMotion> ExecutedMotion(const PushAction& push);

  const ObjectModel* target_ = nullptr;
  std::optional<Scene> scene_model_;  // the other objects (poses updated by Observe) + the table
  const ObjectDatabase* scene_objects_ = nullptr;
  InteractiveOptions options_;
  WorkerPool* pool_ = nullptr;
  const Recognizer* recognizer_ = nullptr;
  std::unique_ptr<ParticleFilter> filter_;
  double target_radius_m_ = 0.1;  // of the footprint, about the object origin
  std::vector<Aabb> scene_boxes_O_;  // the scene model's objects' bounds in their own frames
  RandomEngine rng_;
  int observations_ = 0, pushes_ = 0;
  // The last view (world frame).
  struct View {
    PinholeCamera camera;          // full resolution
    Pose3 X_WC = Pose3::Identity();
    DepthImage depth;              // full resolution
    double table_height_m = 0;     // z of the table top in W
    std::vector<Vec3> surface_W;   // observed points above the table
    std::vector<std::vector<Vec3>> clusters_W;  // segmented clusters (for observation-built worlds)
  };
  std::optional<View> view_;
  // Per worker: a rollout world of the current scene and a target renderer.
  std::vector<std::unique_ptr<RolloutWorld>> worlds_;
  std::vector<std::unique_ptr<TargetDepthRenderer>> renderers_;
  ObservedSceneModel observed_scene_;  // the models of an observation-built world (kept alive for worlds_)
  bool worlds_current_ = false;
};

}  // namespace vantage
