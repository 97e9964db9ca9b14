#include "core/interactive/rollout_world.h"

#include <chrono>
#include <algorithm>
#include <cmath>

#include "core/sim/convex_hull.h"
#include "core/sim/scene_renderer.h"

namespace vantage {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

int Steps(double seconds, double dt) { return std::max(0, static_cast<int>(std::lround(seconds / dt))); }

}  // namespace

Status PusherOptions::Validate() const {
  if (!(diameter_m > 0.005 && diameter_m < 0.5)) return InvalidArgument("pusher.diameter_m must be in (0.005, 0.5)");
  if (!(mass_kg > 0 && mass_kg < 1000)) return InvalidArgument("pusher.mass_kg must be in (0, 1000)");
  if (!(force_n > 0 && force_n <= 200)) return InvalidArgument("pusher.force_n must be in (0, 200]");
  if (!(duration_s > 0 && duration_s <= 10)) return InvalidArgument("pusher.duration_s must be in (0, 10]");
  if (!(settle_s >= 0 && settle_s <= 10)) return InvalidArgument("pusher.settle_s must be in [0, 10]");
  if (!(gap_m >= 0 && gap_m <= 0.2)) return InvalidArgument("pusher.gap_m must be in [0, 0.2]");
  if (!(max_height_m >= 0.5 * diameter_m && max_height_m <= 2))
    return InvalidArgument("pusher.max_height_m must be in [diameter_m / 2, 2]");
  return Status::Ok();
}

Status PushAction::Validate() const {
  if (!contact_W.allFinite()) return InvalidArgument("push.contact_W is not finite");
  if (!direction_W.allFinite() || direction_W.norm() < 1e-9)
    return InvalidArgument("push.direction_W must be a non-zero, finite vector");
  const Vec3 d = direction_W.normalized();
  if (std::abs(d.z()) > 0.5) return InvalidArgument("push.direction_W must be (roughly) parallel to the table");
  if (!(force_n > 0 && force_n <= 200)) return InvalidArgument("push.force_n must be in (0, 200] N");
  if (!(duration_s > 0 && duration_s <= 10)) return InvalidArgument("push.duration_s must be in (0, 10] s");
  return Status::Ok();
}

Status RolloutOptions::Validate() const {
  VANTAGE_RETURN_IF_ERROR(physics.Validate());
  VANTAGE_RETURN_IF_ERROR(pusher.Validate());
  if (!(place_settle_s >= 0 && place_settle_s <= 5)) return InvalidArgument("rollout.place_settle_s must be in [0, 5]");
  return Status::Ok();
}

struct RolloutWorld::Impl {
  RolloutOptions options;
  Scene scene;
  int target = -1;
  std::unique_ptr<PhysicsWorld> physics;
  std::vector<int> body_of_object;
  std::vector<double> radius_of_object;  // of each object's footprint about its origin, metres
  int pusher = -1;
  Vec3 pusher_parked_W = Vec3::Zero();
  PhysicsSnapshot built;
  std::unique_ptr<SceneRenderer> renderer;

  // Which bodies a rollout leaves static: every object but the target and
  // those the pusher's path, or the target where it is, could reach (within
  // their radius plus the target's and a margin). `push` null: all but the target.
  std::vector<bool> FixedFor(const Pose3& X_WO_target, const PushAction* push) const {
    std::vector<bool> fixed(physics->body_count(), false);
    const double margin = 0.05, r_target = radius_of_object[target];
    Vec3 d = push ? push->direction_W : Vec3::UnitX();
    d.z() = 0;
    d.normalize();
    const double r_pusher = 0.5 * options.pusher.diameter_m;
    const double reach = push ? push->force_n * push->duration_s * push->duration_s / (2 * options.pusher.mass_kg) : 0;
    const Eigen::Vector2d a = push ? Eigen::Vector2d((push->contact_W - (r_pusher + options.pusher.gap_m) * d).head<2>())
                                   : Eigen::Vector2d::Zero();
    const Eigen::Vector2d b = push ? Eigen::Vector2d((push->contact_W + reach * d).head<2>()) : a;
    auto distance_to_path = [&](const Eigen::Vector2d& p) {
      const Eigen::Vector2d ab = b - a;
      const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
      return (p - (a + t * ab)).norm();
    };
    // The target moves (and may push its neighbours) only when the path reaches it.
    const Eigen::Vector2d t = X_WO_target.translation().head<2>();
    const bool target_on_path = push && distance_to_path(t) < r_target + r_pusher + margin;
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      if (static_cast<int>(i) == target) continue;
      const Eigen::Vector2d p = scene.objects[i].X_WO.translation().head<2>();
      const double r = radius_of_object[i];
      const bool near_path = push && distance_to_path(p) < r + r_pusher + margin;
      const bool near_target = target_on_path && (p - t).norm() < r + 2 * r_target + margin;
      fixed[body_of_object[i]] = !(near_path || near_target);
    }
    return fixed;
  }

  Result<DepthImage> RenderNow(const PinholeCamera& camera, const Pose3& X_WC) {
    for (size_t i = 0; i < scene.objects.size(); ++i)
      VANTAGE_RETURN_IF_ERROR(renderer->SetObjectPose(static_cast<int>(i), physics->ObjectPose(body_of_object[i])));
    RenderOptions ro;
    ro.want_labels = false;
    ro.want_incidence = false;
    VANTAGE_ASSIGN_OR_RETURN(RenderOutput out, renderer->Render(camera, X_WC, ro));
    return std::move(out.depth);
  }
};

RolloutWorld::RolloutWorld() : impl_(std::make_unique<Impl>()) {}
RolloutWorld::~RolloutWorld() = default;
const Scene& RolloutWorld::scene() const { return impl_->scene; }
int RolloutWorld::target_index() const { return impl_->target; }

Result<std::unique_ptr<RolloutWorld>> RolloutWorld::Create(const Scene& scene, int target_index,
                                                           const ObjectDatabase& objects,
                                                           const RolloutOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  VANTAGE_RETURN_IF_ERROR(scene.Validate(objects));
  if (target_index < 0 || target_index >= static_cast<int>(scene.objects.size()))
    return InvalidArgument("rollout world: the target index " + std::to_string(target_index) + " is not an object");
  std::unique_ptr<RolloutWorld> w(new RolloutWorld());
  Impl& m = *w->impl_;
  m.options = options;
  m.scene = scene;
  m.target = target_index;
  m.physics = std::make_unique<PhysicsWorld>(options.physics);
  m.physics->AddTable(scene.table);
  for (const SceneObject& o : scene.objects) {
    VANTAGE_ASSIGN_OR_RETURN(const ObjectModel* model, objects.Get(o.model));
    VANTAGE_ASSIGN_OR_RETURN(int body, m.physics->AddObject(*model, o.X_WO));
    m.body_of_object.push_back(body);
    const Aabb box = model->mesh.Bounds();
    m.radius_of_object.push_back(std::max(box.min_m.head<2>().norm(), box.max_m.head<2>().norm()));
  }
  // The pusher waits far below the table until a push places it.
  const double r = 0.5 * options.pusher.diameter_m;
  m.pusher_parked_W = Vec3(0, 0, -10);
  VANTAGE_ASSIGN_OR_RETURN(m.pusher, m.physics->AddSphere(r, options.pusher.mass_kg, m.pusher_parked_W, true));
  // The scene is at rest: its bodies sleep until the pusher or the target wakes them.
  m.physics->SleepAll();
  m.built = m.physics->Snapshot();
  VANTAGE_ASSIGN_OR_RETURN(m.renderer, SceneRenderer::Create(scene, objects));
  return w;
}

Result<RolloutResult> RolloutWorld::Run(const Pose3& X_WO_target, const PushAction& push, const PinholeCamera* camera,
                                        const Pose3* X_WC) {
  VANTAGE_RETURN_IF_ERROR(push.Validate());
  if (!IsValidPose(X_WO_target)) return InvalidArgument("rollout: the target pose is not a finite rigid transform");
  if ((camera == nullptr) != (X_WC == nullptr)) return InvalidArgument("rollout: give both camera and X_WC, or neither");
  Impl& m = *impl_;
  const auto t0 = std::chrono::steady_clock::now();
  const double dt = m.options.physics.time_step_s;
  const std::vector<bool> fixed = m.FixedFor(X_WO_target, &push);
  VANTAGE_RETURN_IF_ERROR(m.physics->Restore(m.built, &fixed));
  VANTAGE_RETURN_IF_ERROR(m.physics->SetObjectPose(m.body_of_object[m.target], X_WO_target));
  m.physics->Step(Steps(m.options.place_settle_s, dt));
  RolloutResult out;
  out.X_WO_target_before = m.physics->ObjectPose(m.body_of_object[m.target]);
  // The pusher behind the contact point, at its height (at least its radius above the table).
  const double r = 0.5 * m.options.pusher.diameter_m;
  Vec3 d = push.direction_W;
  d.z() = 0;
  d.normalize();
  Vec3 start = push.contact_W - (r + m.options.pusher.gap_m) * d;
  // The table top is z = 0 (Scene's convention); just above it at the lowest.
  start.z() = std::clamp(push.contact_W.z(), r + 0.002, m.options.pusher.max_height_m);
  VANTAGE_RETURN_IF_ERROR(m.physics->SetObjectPose(m.pusher, MakePose(Mat3::Identity(), start)));
  m.physics->SetConstantForce(m.pusher, push.force_n * d);
  m.physics->Step(Steps(push.duration_s, dt));
  // Withdrawn: the robot lifts its gripper away.
  m.physics->SetConstantForce(m.pusher, Vec3::Zero());
  VANTAGE_RETURN_IF_ERROR(m.physics->SetObjectPose(m.pusher, MakePose(Mat3::Identity(), m.pusher_parked_W)));
  m.physics->Step(Steps(m.options.pusher.settle_s, dt));
  out.X_WO_target_after = m.physics->ObjectPose(m.body_of_object[m.target]);
  for (int body : m.body_of_object) out.X_WO_objects_after.push_back(m.physics->ObjectPose(body));
  out.physics_ms = MsSince(t0);
  if (camera) {
    const auto tr = std::chrono::steady_clock::now();
    VANTAGE_ASSIGN_OR_RETURN(out.expected_depth, m.RenderNow(*camera, *X_WC));
    out.render_ms = MsSince(tr);
  }
  return out;
}

Result<Pose3> RolloutWorld::Settle(const Pose3& X_WO_target) {
  if (!IsValidPose(X_WO_target)) return InvalidArgument("rollout: the target pose is not a finite rigid transform");
  Impl& m = *impl_;
  const std::vector<bool> fixed = m.FixedFor(X_WO_target, nullptr);
  VANTAGE_RETURN_IF_ERROR(m.physics->Restore(m.built, &fixed));
  VANTAGE_RETURN_IF_ERROR(m.physics->SetObjectPose(m.body_of_object[m.target], X_WO_target));
  m.physics->Step(Steps(m.options.place_settle_s, m.options.physics.time_step_s));
  return m.physics->ObjectPose(m.body_of_object[m.target]);
}

Result<DepthImage> RolloutWorld::Render(const Pose3& X_WO_target, const PinholeCamera& camera, const Pose3& X_WC) {
  Impl& m = *impl_;
  VANTAGE_RETURN_IF_ERROR(m.physics->Restore(m.built));
  VANTAGE_RETURN_IF_ERROR(m.physics->SetObjectPose(m.body_of_object[m.target], X_WO_target));
  return m.RenderNow(camera, X_WC);
}

Result<ObservedSceneModel> BuildObservedScene(const std::vector<std::vector<Vec3>>& clusters_W,
                                              const ObjectModel& target, const Pose3& X_WO_target_guess,
                                              const ObservedSceneOptions& options) {
  ObservedSceneModel out;
  VANTAGE_RETURN_IF_ERROR(out.objects.Add(target));
  Eigen::AlignedBox3d extent;
  extent.extend(X_WO_target_guess.translation());
  for (size_t c = 0; c < clusters_W.size(); ++c) {
    const auto& points = clusters_W[c];
    if (points.size() < 4) continue;
    Vec3 centroid = Vec3::Zero();
    for (const Vec3& p : points) centroid += p;
    centroid /= static_cast<double>(points.size());
    if (options.clear_of_target_m > 0 &&
        (centroid.head<2>() - X_WO_target_guess.translation().head<2>()).norm() < options.clear_of_target_m)
      continue;
    // The visible surface and its footprint on the table: a solid down to z = 0.
    std::vector<Eigen::Vector3f> hull_points;
    const size_t stride = std::max<size_t>(1, points.size() / static_cast<size_t>(options.max_points_per_cluster));
    for (size_t i = 0; i < points.size(); i += stride) {
      const Vec3 p_O = points[i] - Vec3(centroid.x(), centroid.y(), 0);
      hull_points.push_back(p_O.cast<float>());
      hull_points.push_back(Vec3(p_O.x(), p_O.y(), 0).cast<float>());
      extent.extend(points[i]);
    }
    auto mesh = ConvexHullMesh(hull_points);
    if (!mesh.ok()) continue;  // a flat patch: nothing to push
    ObjectModel m;
    m.name = "cluster" + std::to_string(c);
    m.description = "convex hull of an observed cluster";
    m.mesh = std::move(mesh).value();
    m.mass_kg = std::max(0.02, options.density_kg_m3 * m.mesh.Volume());
    m.source = "observation";
    VANTAGE_RETURN_IF_ERROR(out.objects.Add(m));
    out.scene.objects.push_back({m.name, MakePose(Mat3::Identity(), Vec3(centroid.x(), centroid.y(), 0)),
                                 ObjectRole::kClutter});
  }
  out.target_index = static_cast<int>(out.scene.objects.size());
  out.scene.objects.push_back({target.name, X_WO_target_guess, ObjectRole::kTarget});
  // A table under everything seen, with a margin.
  const double margin = 0.3;
  out.scene.table.length_m = 2 * (std::max(std::abs(extent.min().x()), std::abs(extent.max().x())) + margin);
  out.scene.table.width_m = 2 * (std::max(std::abs(extent.min().y()), std::abs(extent.max().y())) + margin);
  out.scene.database = "observation";
  return out;
}

}  // namespace vantage
