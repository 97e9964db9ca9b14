#include "core/interactive/interactive_session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>

#include "core/common/binary_io.h"
#include "core/recognition/recognizer.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kFallen_m = 0.05;  // a target this far below the table top has fallen off it
constexpr const char* kSnapshotMagic = "vantage-interactive-session";
constexpr std::int32_t kSnapshotVersion = 1;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Pose3 Upright(double x, double y, double z, double yaw) {
  return MakePose(Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix(), Vec3(x, y, z));
}

double Yaw(const Pose3& X) { return std::atan2(X.linear()(1, 0), X.linear()(0, 0)); }

// A draw from the normalised weights.
int DrawByWeight(const std::vector<double>& w, RandomEngine& rng) {
  const double u = std::uniform_real_distribution<double>(0, 1)(rng);
  double acc = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    acc += w[i];
    if (u <= acc) return static_cast<int>(i);
  }
  return static_cast<int>(w.size()) - 1;
}

}  // namespace

const char* PushPolicyName(PushPolicy p) {
  switch (p) {
    case PushPolicy::kInformationGain:
      return "information-gain";
    case PushPolicy::kHeuristic:
      return "heuristic";
    case PushPolicy::kRandom:
      return "random";
  }
  return "?";
}

Result<PushPolicy> ParsePushPolicy(const std::string& name) {
  for (PushPolicy p : {PushPolicy::kInformationGain, PushPolicy::kHeuristic, PushPolicy::kRandom})
    if (name == PushPolicyName(p)) return p;
  return InvalidArgument("unknown push policy '" + name + "' (information-gain, heuristic, random)");
}

const char* RolloutSourceName(RolloutSource s) {
  return s == RolloutSource::kSceneModel ? "scene model" : "observation";
}

InteractiveOptions::InteractiveOptions() {
  // Objects at rest on a table: noise in x, y and yaw. (Full 6-DoF noise was
  // tried on the bench's scenes: larger errors, in orientation above all.)
  filter.planar_noise = true;
  // A hidden pose neither gains nor loses from what hides it (beam_model.h):
  // the uniform occluder density would favour hidden poses with large
  // silhouettes over every other pose.
  filter.beam.occluder_density = OccluderDensity::kBackground;
  filter.likelihood_exponent = 0.1;
  // The depth of a pose sample near the truth is off by the samples' spacing
  // (centimetres), not by the sensor's noise: a 5 mm σ would rank a nearly
  // right pose below one hidden anywhere (see docs/interactive-recognition.md).
  filter.beam.sigma_a_m = 0.02;
}

Status InteractiveOptions::Validate() const {
  VANTAGE_RETURN_IF_ERROR(filter.Validate());
  VANTAGE_RETURN_IF_ERROR(rollout.Validate());
  VANTAGE_RETURN_IF_ERROR(sampling.Validate());
  VANTAGE_RETURN_IF_ERROR(segmentation.Validate());
  if (downsample < 1 || downsample > 64) return InvalidArgument("interactive.downsample must be in 1..64");
  if (!(push_noise_scale >= 0 && push_noise_scale < 100)) return InvalidArgument("interactive.push_noise_scale must be in [0, 100)");
  if (motion_representatives < 1 || motion_representatives > 256)
    return InvalidArgument("interactive.motion_representatives must be in 1..256");
  if (!(lambda >= 0) || !std::isfinite(lambda)) return InvalidArgument("interactive.lambda must be finite and >= 0");
  if (!(occupancy_gain_weight >= 0 && occupancy_gain_weight <= 1))
    return InvalidArgument("interactive.occupancy_gain_weight must be in [0, 1]");
  if (!(init_detection_share >= 0 && init_detection_share <= 1))
    return InvalidArgument("interactive.init_detection_share must be in [0, 1]");
  if (!(surface_stride_px >= 1)) return InvalidArgument("interactive.surface_stride_px must be >= 1");
  if (init_rounds < 1 || init_rounds > 20) return InvalidArgument("interactive.init_rounds must be in 1..20");
  if (!(init_jitter_scale >= 0 && init_jitter_scale < 100))
    return InvalidArgument("interactive.init_jitter_scale must be in [0, 100)");
  return Status::Ok();
}

InteractiveSession::~InteractiveSession() = default;

Result<std::unique_ptr<InteractiveSession>> InteractiveSession::Create(const ObjectModel& target,
                                                                       const Scene* scene_model,
                                                                       const ObjectDatabase* scene_objects,
                                                                       const InteractiveOptions& options,
                                                                       WorkerPool* pool,
                                                                       const Recognizer* recognizer) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (!pool) return InvalidArgument("interactive session: no worker pool");
  VANTAGE_RETURN_IF_ERROR(target.mesh.Validate(target.name));
  std::unique_ptr<InteractiveSession> s(new InteractiveSession());
  s->target_ = &target;
  s->options_ = options;
  s->pool_ = pool;
  s->recognizer_ = recognizer;
  if (scene_model) {
    if (!scene_objects) return InvalidArgument("interactive session: a scene model needs its object models");
    for (const auto& o : scene_model->objects)
      if (!scene_objects->Find(o.model))
        return NotFound("scene_model: no model named '" + o.model + "' in the recognition database");
    s->scene_model_ = *scene_model;
    s->scene_objects_ = scene_objects;
    for (const auto& o : scene_model->objects) s->scene_boxes_O_.push_back(scene_objects->Find(o.model)->mesh.Bounds());
  }
  const Aabb box = target.mesh.Bounds();
  s->target_radius_m_ = 0.5 * std::hypot(box.size_m().x(), box.size_m().y());
  s->rng_ = MakeEngine(options.seed, 0x1a7e);
  return s;
}

Result<std::vector<Pose3>> InteractiveSession::OccludedTablePoses(int count, RandomEngine& rng) const {
  std::vector<Pose3> out;
  if (count <= 0 || !view_) return out;
  const View& v = *view_;
  const PinholeCamera map_camera = filter_->camera();
  const DepthImage& map = v.depth;
  // Where to look: around everything seen above the table.
  Eigen::AlignedBox2d region;
  for (const Vec3& p : v.surface_W) region.extend(p.head<2>());
  if (region.isEmpty()) region.extend(v.X_WC.translation().head<2>());
  const Eigen::Vector2d pad(0.15, 0.15);
  region = Eigen::AlignedBox2d(region.min() - pad, region.max() + pad);
  if (scene_model_) {  // the table is known: poses on it only
    const Eigen::Vector2d half(0.5 * scene_model_->table.length_m - target_radius_m_,
                               0.5 * scene_model_->table.width_m - target_radius_m_);
    region = region.intersection(Eigen::AlignedBox2d(-half, half));
    if (region.isEmpty()) region = Eigen::AlignedBox2d(-half, half);
  }
  const Pose3 X_CW = v.X_WC.inverse();
  // A pose is hidden when (nearly) every corner of the target's bounding box
  // is: it projects where something is seen in front of it (or out of the
  // image or behind the camera). Two corners may show: a target that peeks
  // out a little is hidden for the recogniser, and the filter's likelihood
  // decides the rest.
  const Aabb box = target_->mesh.Bounds();
  auto hidden = [&](const Pose3& X_WO) {
    int shown = 0;
    for (int k = 0; k < 8; ++k) {
      const Vec3 c_O((k & 1) ? box.max_m.x() : box.min_m.x(), (k & 2) ? box.max_m.y() : box.min_m.y(),
                     (k & 4) ? box.max_m.z() : box.min_m.z());
      const Vec3 p_C = X_CW * (X_WO * c_O);
      if (p_C.z() <= 0) continue;
      const auto uv = map_camera.Project(p_C);
      if (!uv) continue;
      const int u = static_cast<int>(std::lround(uv->x())), w = static_cast<int>(std::lround(uv->y()));
      if (u < 0 || w < 0 || u >= map.width_px || w >= map.height_px) continue;
      const float z = map.at(u, w);
      if (!(z > 0 && z < p_C.z() - options_.occlusion_margin_m) && ++shown > 2) return false;
    }
    return true;
  };
  std::uniform_real_distribution<double> ux(region.min().x(), region.max().x()), uy(region.min().y(), region.max().y());
  std::uniform_real_distribution<double> yaw(-kPi, kPi);
  for (int tries = 0; tries < 400 * count && static_cast<int>(out.size()) < count; ++tries) {
    const Pose3 X = Upright(ux(rng), uy(rng), v.table_height_m, yaw(rng));
    if (hidden(X) && Plausible(X)) out.push_back(X);
  }
  // Too little hides the whole target: around the clusters instead (it may
  // be the part of one that is seen).
  std::normal_distribution<double> n(0, 0.05);
  for (int i = 0; static_cast<int>(out.size()) < count; ++i) {
    Vec3 c(region.center().x(), region.center().y(), 0);
    if (!v.clusters_W.empty()) {
      const auto& cl = v.clusters_W[i % v.clusters_W.size()];
      c = std::accumulate(cl.begin(), cl.end(), Vec3(Vec3::Zero())) / static_cast<double>(cl.size());
    }
    out.push_back(Upright(c.x() + n(rng), c.y() + n(rng), v.table_height_m, yaw(rng)));
  }
  return out;
}

namespace {

// The footprint of a box (object frame bounds) at X_WB on the table plane,
// shrunk by `shrink` on every side: centre, unit axes and half extents.
struct Footprint {
  Eigen::Vector2d centre, axis[2];
  double half[2];
};

Footprint FootprintOf(const Pose3& X_WB, const Aabb& box_B, double shrink) {
  Footprint f;
  f.centre = (X_WB * box_B.center_m()).head<2>();
  for (int k = 0; k < 2; ++k) {
    f.axis[k] = X_WB.linear().col(k).head<2>();
    const double n = f.axis[k].norm();
    f.axis[k] = n > 1e-9 ? Eigen::Vector2d(f.axis[k] / n) : Eigen::Vector2d::Zero();
    f.half[k] = std::max(0.0, 0.5 * box_B.size_m()[k] - shrink);
  }
  return f;
}

// Separating axis test of two rectangles.
bool Overlap(const Footprint& a, const Footprint& b) {
  const Eigen::Vector2d d = b.centre - a.centre;
  for (const Footprint* f : {&a, &b})
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector2d& n = f->axis[k];
      const double ra = a.half[0] * std::abs(a.axis[0].dot(n)) + a.half[1] * std::abs(a.axis[1].dot(n));
      const double rb = b.half[0] * std::abs(b.axis[0].dot(n)) + b.half[1] * std::abs(b.axis[1].dot(n));
      if (std::abs(d.dot(n)) > ra + rb) return false;
    }
  return true;
}

}  // namespace

bool InteractiveSession::Plausible(const Pose3& X_WO) const {
  if (!scene_model_) return true;
  // Footprints (bounding boxes on the table) may overlap by footprint_overlap_m:
  // boxes are looser than the shapes they bound.
  const double shrink = 0.5 * options_.footprint_overlap_m;
  const Footprint t = FootprintOf(X_WO, target_->mesh.Bounds(), shrink);
  for (size_t i = 0; i < scene_model_->objects.size(); ++i)
    if (Overlap(t, FootprintOf(scene_model_->objects[i].X_WO, scene_boxes_O_[i], shrink))) return false;
  return true;
}

Status InteractiveSession::PrepareWorlds() {
  if (worlds_current_) return Status::Ok();
  Scene scene;
  const ObjectDatabase* objects = nullptr;
  ObjectDatabase combined;
  int target_index = -1;
  if (scene_model_) {
    scene = *scene_model_;
    for (const auto& o : scene.objects)
      if (!combined.Find(o.model)) VANTAGE_RETURN_IF_ERROR(combined.Add(*scene_objects_->Find(o.model)));
    if (!combined.Find(target_->name)) VANTAGE_RETURN_IF_ERROR(combined.Add(*target_));
    target_index = static_cast<int>(scene.objects.size());
    scene.objects.push_back({target_->name, Pose3::Identity(), ObjectRole::kTarget});
    objects = &combined;
  } else {
    VANTAGE_ASSIGN_OR_RETURN(PoseEstimate guess, filter_->Estimate());
    ObservedSceneOptions oo;
    oo.clear_of_target_m = target_radius_m_;  // a cluster where the target likely is may be the target itself
    VANTAGE_ASSIGN_OR_RETURN(observed_scene_, BuildObservedScene(view_->clusters_W, *target_, guess.X_WO, oo));
    scene = observed_scene_.scene;
    target_index = observed_scene_.target_index;
    objects = &observed_scene_.objects;
  }
  // A target placeholder that lies on the table (Scene::Validate wants rigid poses only).
  scene.objects[target_index].X_WO = Upright(0, 0, view_ ? view_->table_height_m : 0, 0);
  std::vector<std::unique_ptr<RolloutWorld>> worlds;
  for (int w = 0; w < pool_->size(); ++w) {
    VANTAGE_ASSIGN_OR_RETURN(auto world, RolloutWorld::Create(scene, target_index, *objects, options_.rollout));
    worlds.push_back(std::move(world));
  }
  if (renderers_.empty()) {
    VANTAGE_ASSIGN_OR_RETURN(auto base, EmbreeTargetRenderer::Create(target_->mesh, filter_->camera()));
    for (int w = 1; w < pool_->size(); ++w) {
      VANTAGE_ASSIGN_OR_RETURN(auto clone, base->Clone());
      renderers_.push_back(std::move(clone));
    }
    renderers_.insert(renderers_.begin(), std::move(base));
  }
  worlds_ = std::move(worlds);
  worlds_current_ = true;
  return Status::Ok();
}

Result<PoseMotion> InteractiveSession::ExecutedMotion(const PushAction& push) {
  VANTAGE_RETURN_IF_ERROR(PrepareWorlds());
  // The heaviest distinct particles stand for the rest.
  const auto& particles = filter_->particles();
  std::vector<int> order(particles.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return particles[a].log_weight > particles[b].log_weight; });
  std::vector<Pose3> reps;
  for (int i : order) {
    bool distinct = true;
    for (const Pose3& r : reps)
      if ((r.translation() - particles[i].X_WO.translation()).norm() < 0.25 * target_radius_m_) distinct = false;
    if (distinct) reps.push_back(particles[i].X_WO);
    if (static_cast<int>(reps.size()) >= options_.motion_representatives) break;
  }
  std::vector<Pose3> delta(reps.size(), Pose3::Identity());
  std::vector<Status> errors(reps.size());
  const double max_shift = options_.max_settle_shift_m;
  pool_->Run(static_cast<int>(reps.size()), [&](int w, int k) {
    auto r = worlds_[w]->Run(reps[k], push);
    if (!r.ok()) {
      errors[k] = r.status();
      return;
    }
    // The push's own effect (after the placed pose settled); none for a pose
    // that does not rest where it is (it overlaps an object: not a pose the
    // target can have).
    // A pose that falls off the table does not move either: it was not on it.
    const bool rests = (r->X_WO_target_before.translation() - reps[k].translation()).norm() <= max_shift;
    const bool stays = std::abs(r->X_WO_target_after.translation().z() - reps[k].translation().z()) <= kFallen_m;
    if (rests && stays) delta[k] = r->X_WO_target_after * r->X_WO_target_before.inverse();
  });
  for (const Status& st : errors) VANTAGE_RETURN_IF_ERROR(st);
  const double near = 2 * target_radius_m_;
  return PoseMotion([reps, delta, near](const Pose3& X) {
    int best = -1;
    double best_d = near;
    for (size_t k = 0; k < reps.size(); ++k) {
      const double d = (reps[k].translation() - X.translation()).norm();
      if (d < best_d) best_d = d, best = static_cast<int>(k);
    }
    if (best < 0) return X;
    Pose3 out = delta[best] * X;
    out.linear() = Eigen::Quaterniond(out.linear()).normalized().toRotationMatrix();
    return out;
  });
}

Status InteractiveSession::Observe(const DepthImage& depth, const PinholeCamera& camera, const Pose3& X_WC,
                                   const std::optional<PushAction>& executed, const std::vector<Pose3>* others_now) {
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  if (depth.width_px != camera.width_px || depth.height_px != camera.height_px ||
      depth.depth_m.size() != static_cast<size_t>(camera.pixel_count()))
    return InvalidArgument("observe: the depth image does not match the camera's " + std::to_string(camera.width_px) +
                           "x" + std::to_string(camera.height_px));
  for (float z : depth.depth_m)
    if (!(z >= 0) || !std::isfinite(z)) return InvalidArgument("observe: the depth image holds a negative or non-finite depth");
  if (!IsValidPose(X_WC)) return InvalidArgument("observe: X_WC is not a finite rigid transform");
  if (executed) VANTAGE_RETURN_IF_ERROR(executed->Validate());
  if (executed && !filter_) return FailedPrecondition("observe: executed_push before the first view");
  if (others_now) {
    if (!scene_model_) return FailedPrecondition("observe: scene_model given to a session built without one");
    if (others_now->size() != scene_model_->objects.size())
      return InvalidArgument("observe: scene_model has " + std::to_string(others_now->size()) + " objects, the session's " +
                             std::to_string(scene_model_->objects.size()));
    for (const Pose3& X : *others_now)
      if (!IsValidPose(X)) return InvalidArgument("observe: a scene_model pose is not a finite rigid transform");
  }
  if (filter_) {
    const PinholeCamera expect = DownsampledCamera(camera, options_.downsample);
    const PinholeCamera& have = filter_->camera();
    if (expect.width_px != have.width_px || expect.height_px != have.height_px || expect.fx_px != have.fx_px ||
        expect.fy_px != have.fy_px || expect.cx_px != have.cx_px || expect.cy_px != have.cy_px)
      return InvalidArgument("observe: the camera's intrinsics changed since the session's first view");
  }
  // All or nothing: on error the session goes back to this.
  const std::string before = Snapshot();
  auto fail = [&](const Status& st) {
    (void)Restore(before);
    return st;
  };

  // The view: table, clusters, surface (world frame).
  View v;
  v.camera = camera;
  v.X_WC = X_WC;
  v.depth = DownsampleDepth(depth, options_.downsample);
  const OrganisedCloud cloud = DepthToCloud(depth, camera);
  auto seg = SegmentTabletop(cloud.points_C, options_.segmentation);
  if (!seg.ok()) return seg.status();
  if (seg->plane_found) {
    const Vec3 n_C = seg->plane.head<3>().cast<double>();
    const Vec3 p_C = -seg->plane.w() * n_C / n_C.squaredNorm();
    const Vec3 n_W = X_WC.linear() * n_C;
    if (std::abs(n_W.normalized().z()) > 0.9) v.table_height_m = (X_WC * p_C).z();
  }
  const int stride = static_cast<int>(options_.surface_stride_px);
  for (int r = 0; r < camera.height_px; r += stride)
    for (int c = 0; c < camera.width_px; c += stride) {
      const float z = depth.at(c, r);
      if (!(z > 0)) continue;
      const Vec3 p_W = X_WC * (camera.RayDirection(c, r) * z);
      if (p_W.z() > v.table_height_m + options_.sampling.min_height_m) v.surface_W.push_back(p_W);
    }
  for (const Cluster& cl : seg->clusters) {
    std::vector<Vec3> pts;
    const size_t step = std::max<size_t>(1, cl.points.size() / 400);
    for (size_t i = 0; i < cl.points.size(); i += step) pts.push_back(X_WC * cl.points[i].cast<double>());
    v.clusters_W.push_back(std::move(pts));
  }

  if (!filter_) {
    VANTAGE_ASSIGN_OR_RETURN(auto renderer,
                             EmbreeTargetRenderer::Create(target_->mesh, DownsampledCamera(camera, options_.downsample)));
    VANTAGE_ASSIGN_OR_RETURN(ParticleFilter filter, ParticleFilter::Create(options_.filter, std::move(renderer)));
    filter_ = std::make_unique<ParticleFilter>(std::move(filter));
    view_ = v;
    // Line 3: around the static recogniser's detections of the target, around
    // the parts of the scene it did not explain, and on the hidden table.
    std::vector<Pose3> poses;
    const int n = options_.filter.num_particles;
    std::vector<Vec3> explained_W;  // where the recogniser found objects
    std::normal_distribution<double> dt(0, options_.init_sigma_translation_m), dy(0, options_.init_sigma_yaw_rad);
    std::uniform_real_distribution<double> any_yaw(-kPi, kPi);
    if (recognizer_) {
      auto rec = recognizer_->Recognize(depth, camera);
      if (rec.ok()) {
        std::vector<Pose3> found;
        for (const Detection& d : rec->detections) {
          explained_W.push_back((X_WC * d.X_CO).translation());
          if (d.model == target_->name) found.push_back(X_WC * d.X_CO);
        }
        const int around = found.empty() ? 0 : static_cast<int>(std::lround(options_.init_detection_share * n));
        for (int i = 0; i < around; ++i) {
          const Pose3& X = found[i % found.size()];
          poses.push_back(Upright(X.translation().x() + dt(rng_), X.translation().y() + dt(rng_), v.table_height_m,
                                  Yaw(X) + dy(rng_)));
        }
      }
    }
    // The clusters no detection explains may be (part of) the target: half of the rest around their points.
    std::vector<const std::vector<Vec3>*> unexplained;
    for (const auto& cl : v.clusters_W) {
      const Vec3 c = std::accumulate(cl.begin(), cl.end(), Vec3(Vec3::Zero())) / static_cast<double>(cl.size());
      bool explained = false;
      for (const Vec3& e : explained_W) explained |= (e.head<2>() - c.head<2>()).norm() < target_radius_m_;
      if (!explained && !cl.empty()) unexplained.push_back(&cl);
    }
    const int around_clusters = unexplained.empty() ? 0 : (n - static_cast<int>(poses.size())) / 2;
    for (int i = 0, tries = 0; i < around_clusters && tries < 50 * n; ++tries) {
      const auto& cl = *unexplained[i % unexplained.size()];
      const Vec3& p = cl[std::uniform_int_distribution<size_t>(0, cl.size() - 1)(rng_)];
      const Pose3 X = Upright(p.x() + dt(rng_), p.y() + dt(rng_), v.table_height_m, any_yaw(rng_));
      if (Plausible(X)) poses.push_back(X), ++i;
    }
    VANTAGE_ASSIGN_OR_RETURN(auto hidden, OccludedTablePoses(n - static_cast<int>(poses.size()), rng_));
    poses.insert(poses.end(), hidden.begin(), hidden.end());
    if (Status st = filter_->Initialize(poses); !st.ok()) {
      filter_.reset();
      view_.reset();
      return st;
    }
  } else {
    if (executed) {
      auto motion = ExecutedMotion(*executed);
      if (!motion.ok()) return fail(motion.status());
      if (Status st = filter_->Predict(*motion, options_.push_noise_scale); !st.ok()) return fail(st);
      ++pushes_;
    } else {
      if (Status st = filter_->Predict({}, 1.0); !st.ok()) return fail(st);
    }
    if (others_now)
      for (size_t i = 0; i < others_now->size(); ++i) scene_model_->objects[i].X_WO = (*others_now)[i];
    view_ = v;
  }
  worlds_current_ = false;
  const int rounds = observations_ == 0 ? options_.init_rounds : 1;
  for (int round = 0; round < rounds; ++round) {
    if (round > 0) {
      filter_->Resample();
      if (Status st = filter_->Predict({}, options_.init_jitter_scale); !st.ok()) return fail(st);
    }
    if (Status st = filter_->Update(view_->depth, X_WC); !st.ok()) return fail(st);
    if (scene_model_)
      if (Status st = filter_->ApplyLogPrior(
              [&](const Pose3& X) { return Plausible(X) ? 0.0 : options_.implausible_log_prior; });
          !st.ok())
        return fail(st);
  }
  filter_->ResampleIfDegenerate();
  if (observations_ > 0) {
    const int k = static_cast<int>(std::lround(options_.filter.replenish_fraction * options_.filter.num_particles));
    auto fresh = OccludedTablePoses(k, rng_);
    if (!fresh.ok()) return fail(fresh.status());
    if (Status st = filter_->Replenish(*fresh); !st.ok()) return fail(st);
  }
  ++observations_;
  return Status::Ok();
}

Result<PushPlan> InteractiveSession::NextBestPush(PushPolicy policy, const std::function<bool()>& stop) {
  if (!filter_ || !view_) return FailedPrecondition("next best push: the session has no observation yet");
  const auto t0 = std::chrono::steady_clock::now();
  PushPlan plan;
  plan.policy = policy;
  const std::vector<double> w = filter_->Weights();
  const auto& particles = filter_->particles();
  // Line 5: b* by weight; the candidates aim at it (Fig. 6.7). A draw that
  // does not rest where it is in the rollout world (it overlaps an object)
  // is drawn again, a few times; b* is where it comes to rest.
  VANTAGE_RETURN_IF_ERROR(PrepareWorlds());
  for (int attempt = 0;; ++attempt) {
    const Pose3 drawn = particles[DrawByWeight(w, rng_)].X_WO;
    VANTAGE_ASSIGN_OR_RETURN(const Pose3 rest, worlds_[0]->Settle(drawn));
    plan.X_WO_aimed = rest;
    if ((rest.translation() - drawn.translation()).norm() <= options_.max_settle_shift_m || attempt >= 7) break;
  }
  const std::vector<PushAction> pushes =
      SamplePushes(view_->surface_W, plan.X_WO_aimed.translation(), options_.rollout.pusher, options_.sampling, rng_);
  if (pushes.empty())
    return FailedPrecondition("next best push: no observed surface within " +
                              std::to_string(options_.sampling.max_contact_distance_m) +
                              " m of the sampled target pose to push from");
  std::vector<Vec3> centres;
  for (const auto& p : particles) centres.push_back(p.X_WO.translation());
  std::vector<EvaluatedPush> all(pushes.size());
  for (size_t i = 0; i < pushes.size(); ++i) {
    all[i].action = pushes[i];
    all[i].particles_on_path =
        PointsOnPath(pushes[i], centres, target_radius_m_, PushReach(pushes[i], options_.rollout.pusher));
  }
  switch (policy) {
    case PushPolicy::kRandom: {
      const int pick = std::uniform_int_distribution<int>(0, static_cast<int>(all.size()) - 1)(rng_);
      std::swap(all[0], all[pick]);
      break;
    }
    case PushPolicy::kHeuristic: {
      // The most pose samples on the path; ties broken at random.
      std::vector<double> tie(all.size());
      for (double& t : tie) t = std::uniform_real_distribution<double>(0, 1)(rng_);
      std::vector<int> order(all.size());
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int a, int b) {
        return all[a].particles_on_path != all[b].particles_on_path ? all[a].particles_on_path > all[b].particles_on_path
                                                                    : tie[a] < tie[b];
      });
      std::vector<EvaluatedPush> sorted;
      for (int i : order) sorted.push_back(all[i]);
      all = std::move(sorted);
      break;
    }
    case PushPolicy::kInformationGain: {
      VANTAGE_ASSIGN_OR_RETURN(std::vector<EvaluatedPush> rolled, EvaluatePushes(pushes, plan.X_WO_aimed, stop));
      for (size_t i = 0; i < all.size(); ++i) {
        const int on_path = all[i].particles_on_path;
        all[i] = rolled[i];
        all[i].particles_on_path = on_path;
        plan.evaluated += all[i].evaluated;
        plan.worker_ms += all[i].physics_ms + all[i].render_ms + all[i].entropy_ms;
      }
      plan.partial = plan.evaluated < static_cast<int>(all.size());
      if (plan.evaluated == 0) return DeadlineExceeded("next best push: stopped before the first rollout finished");
      std::stable_sort(all.begin(), all.end(), [](const EvaluatedPush& a, const EvaluatedPush& b) {
        if (a.evaluated != b.evaluated) return a.evaluated;
        return a.utility > b.utility;
      });
      break;
    }
  }
  plan.ranked = std::move(all);
  plan.total_ms = MsSince(t0);
  return plan;
}

Result<std::vector<EvaluatedPush>> InteractiveSession::EvaluatePushes(const std::vector<PushAction>& pushes,
                                                                      const Pose3& X_WO_aimed,
                                                                      const std::function<bool()>& stop) {
  if (!filter_ || !view_) return FailedPrecondition("evaluate pushes: the session has no observation yet");
  for (const PushAction& p : pushes) VANTAGE_RETURN_IF_ERROR(p.Validate());
  VANTAGE_RETURN_IF_ERROR(PrepareWorlds());
  std::vector<EvaluatedPush> out(pushes.size());
  const EntropyParts h0 = filter_->EntropyBreakdown();
  const PinholeCamera& map_camera = filter_->camera();
  const Pose3 X_WC = view_->X_WC;
  const double near = target_radius_m_;
  const Vec3 aimed = X_WO_aimed.translation();
  std::vector<Status> errors(pushes.size());
  pool_->Run(
      static_cast<int>(pushes.size()),
      [&](int worker, int i) {
        EvaluatedPush& e = out[i];
        e.action = pushes[i];
        auto r = worlds_[worker]->Run(X_WO_aimed, e.action, &map_camera, &X_WC);
        if (!r.ok()) {
          errors[i] = r.status();
          return;
        }
        e.physics_ms = r->physics_ms;
        e.render_ms = r->render_ms;
        e.X_WO_sampled_after = r->X_WO_target_after;
        // Assumption 6.1: the particles near b* move as b* did.
        const Pose3 delta = r->X_WO_target_after * r->X_WO_target_before.inverse();
        const PoseMotion motion = [&](const Pose3& X) {
          if ((X.translation() - aimed).norm() > near) return X;
          Pose3 moved = delta * X;
          moved.linear() = Eigen::Quaterniond(moved.linear()).normalized().toRotationMatrix();
          return moved;
        };
        const auto te = std::chrono::steady_clock::now();
        auto h1 = filter_->HypotheticalEntropyBreakdown(r->expected_depth, X_WC, motion, options_.push_noise_scale,
                                                        *renderers_[worker]);
        e.entropy_ms = MsSince(te);
        if (!h1.ok()) {
          errors[i] = h1.status();
          return;
        }
        e.pose_gain_bits = h0.pose_bits - h1->pose_bits;
        e.occupancy_gain_bits = h0.occupancy_bits - h1->occupancy_bits;
        e.expected_gain_bits = e.pose_gain_bits + options_.occupancy_gain_weight * e.occupancy_gain_bits;
        e.utility = e.expected_gain_bits - options_.lambda * PushReach(e.action, options_.rollout.pusher);
        // A push that sends the target off the table (it falls) is never the best.
        if (r->X_WO_target_after.translation().z() < view_->table_height_m - kFallen_m)
          e.utility = -std::numeric_limits<double>::infinity();
        e.evaluated = true;
      },
      stop);
  for (const Status& st : errors) VANTAGE_RETURN_IF_ERROR(st);
  return out;
}

TargetBeliefSummary InteractiveSession::Belief() const {
  TargetBeliefSummary b;
  b.pushes = pushes_;
  if (!filter_ || !filter_->initialized()) return b;
  auto e = filter_->Estimate();
  if (e.ok()) b.estimate = *e;
  b.position_sd_m = std::sqrt(std::max(0.0, b.estimate.covariance.topLeftCorner<3, 3>().trace()));
  b.rotation_sd_rad = std::sqrt(std::max(0.0, b.estimate.covariance.bottomRightCorner<3, 3>().trace()));
  const EntropyParts h = filter_->EntropyBreakdown();
  b.entropy_bits = h.pose_bits;
  b.occupancy_entropy_bits = h.occupancy_bits;
  b.effective_sample_size = filter_->EffectiveSampleSize();
  b.particles = filter_->size();
  // Converged: the particles holding 90 % of the weight nearest the mean lie
  // within the stated spread. (Replenished samples, spread over the hidden
  // table, keep the whole set's spread large on purpose.)
  const auto& ps = filter_->particles();
  const std::vector<double> w = filter_->Weights();
  std::vector<int> order(ps.size());
  std::iota(order.begin(), order.end(), 0);
  const Vec3 mean = b.estimate.X_WO.translation();
  const Quat q_mean(b.estimate.X_WO.linear());
  std::sort(order.begin(), order.end(), [&](int a, int c) {
    return (ps[a].X_WO.translation() - mean).norm() < (ps[c].X_WO.translation() - mean).norm();
  });
  double mass = 0, pos2 = 0, rot2 = 0;
  for (int i : order) {
    if (mass >= 0.9) break;
    mass += w[i];
    pos2 += w[i] * (ps[i].X_WO.translation() - mean).squaredNorm();
    const double a = OrientationDistance(Quat(ps[i].X_WO.linear()), q_mean);
    rot2 += w[i] * a * a;
  }
  b.core_position_sd_m = mass > 0 ? std::sqrt(pos2 / mass) : 0;
  b.core_rotation_sd_rad = mass > 0 ? std::sqrt(rot2 / mass) : 0;
  b.converged = b.core_position_sd_m <= options_.converged_position_m &&
                b.core_rotation_sd_rad <= options_.converged_rotation_rad;
  return b;
}

std::string InteractiveSession::Snapshot() const {
  std::ostringstream out(std::ios::binary);
  BinaryWriter w(out);
  w.String(kSnapshotMagic);
  w.Pod(kSnapshotVersion);
  w.Pod<std::int32_t>(observations_);
  w.Pod<std::int32_t>(pushes_);
  std::ostringstream engine;
  engine << rng_;
  w.String(engine.str());
  w.Pod<std::uint8_t>(view_.has_value());
  if (view_) {
    const View& v = *view_;
    WriteFields(w, v.camera);
    w.Pod(v.X_WC.matrix());
    w.Pod<std::int32_t>(v.depth.width_px);
    w.Pod<std::int32_t>(v.depth.height_px);
    w.Vector(v.depth.depth_m);
    w.Pod(v.table_height_m);
    w.Vector(v.surface_W);
    w.Pod<std::uint64_t>(v.clusters_W.size());
    for (const auto& c : v.clusters_W) w.Vector(c);
  }
  w.Pod<std::uint8_t>(filter_ != nullptr);
  if (filter_) w.String(filter_->Snapshot());
  w.Pod<std::uint64_t>(scene_model_ ? scene_model_->objects.size() : 0);
  if (scene_model_)
    for (const auto& o : scene_model_->objects) w.Pod(o.X_WO.matrix());
  return out.str();
}

Status InteractiveSession::Restore(const std::string& bytes) {
  std::istringstream in(bytes, std::ios::binary);
  BinaryReader r(in, 1ull << 28);
  const auto bad = [](const std::string& why) { return DataLoss("interactive session snapshot: " + why); };
  if (r.String() != kSnapshotMagic) return bad("not an interactive session snapshot");
  if (const auto v = r.Pod<std::int32_t>(); v != kSnapshotVersion)
    return bad("format version " + std::to_string(v) + ", this build reads " + std::to_string(kSnapshotVersion));
  const int observations = r.Pod<std::int32_t>();
  const int pushes = r.Pod<std::int32_t>();
  RandomEngine engine;
  {
    std::istringstream e(r.String());
    e >> engine;
    if (e.fail()) return bad("the random engine's state does not parse");
  }
  std::optional<View> view;
  if (r.Pod<std::uint8_t>()) {
    View v;
    ReadFields(r, v.camera);
    v.X_WC.matrix() = r.Pod<Eigen::Matrix4d>();
    v.depth.width_px = r.Pod<std::int32_t>();
    v.depth.height_px = r.Pod<std::int32_t>();
    v.depth.depth_m = r.Vector<float>();
    v.table_height_m = r.Pod<double>();
    v.surface_W = r.Vector<Vec3>();
    const auto n = r.Pod<std::uint64_t>();
    if (!r.ok() || n > 100000) return bad("truncated or corrupt");
    for (std::uint64_t i = 0; i < n && r.ok(); ++i) v.clusters_W.push_back(r.Vector<Vec3>());
    if (!r.ok() || !v.camera.Validate().ok()) return bad("truncated or corrupt");
    view = std::move(v);
  }
  std::unique_ptr<ParticleFilter> filter;
  if (r.Pod<std::uint8_t>()) {
    const std::string fb = r.String();
    if (!r.ok() || !view) return bad("truncated or corrupt");
    VANTAGE_ASSIGN_OR_RETURN(auto renderer, EmbreeTargetRenderer::Create(
                                                 target_->mesh, DownsampledCamera(view->camera, options_.downsample)));
    VANTAGE_ASSIGN_OR_RETURN(ParticleFilter f, ParticleFilter::Create(options_.filter, std::move(renderer)));
    if (Status st = f.Restore(fb); !st.ok()) return bad(st.message());
    filter = std::make_unique<ParticleFilter>(std::move(f));
  }
  const auto n_objects = r.Pod<std::uint64_t>();
  std::vector<Pose3> poses;
  for (std::uint64_t i = 0; i < n_objects && r.ok() && i < 100000; ++i) {
    Pose3 X;
    X.matrix() = r.Pod<Eigen::Matrix4d>();
    poses.push_back(X);
  }
  if (!r.ok()) return bad("truncated or corrupt");
  if (poses.size() != (scene_model_ ? scene_model_->objects.size() : 0)) return bad("the scene model does not fit");
  observations_ = observations;
  pushes_ = pushes;
  rng_ = engine;
  view_ = std::move(view);
  filter_ = std::move(filter);
  for (size_t i = 0; i < poses.size(); ++i) scene_model_->objects[i].X_WO = poses[i];
  worlds_current_ = false;
  renderers_.clear();
  return Status::Ok();
}

}  // namespace vantage
