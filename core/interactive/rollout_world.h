#pragma once
// The world a push is simulated in (dissertation sec. 6.4.2, Algorithm 2
// lines 6–9): the table, the other objects of the scene, the target at a
// sampled pose, and the pusher — a sphere held by the robot (5 cm, 5 kg,
// pushed with a constant 5 N by default) — in a Bullet world, with the
// expected depth image of the scene after the push rendered with Embree.
//
// The scene comes either from the client (its models and poses: the
// dissertation's setting) or from the observation alone (the table plane
// and the convex hulls of the segmented clusters, ObservedSceneModel); both
// are a Scene over an ObjectDatabase that holds the target's model.
//
// Every rollout starts from the world as built (an exact snapshot: poses,
// velocities, contact caches and solver state restored), so its result
// depends only on (target pose, push), not on earlier rollouts, and a
// rollout run twice is bit-identical. Only the target and the objects the
// push could reach (near the pusher's path or the target) are simulated;
// the rest of the scene stays where it is, static for that rollout — a
// push that starts a chain reaching beyond them is cut short there. One RolloutWorld is used by one thread
// at a time: the planner gives each worker its own.
#include <memory>
#include <vector>

#include "core/common/fields.h"
#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/mesh/object_database.h"
#include "core/render/depth_image.h"
#include "core/sim/physics_world.h"
#include "core/sim/scene.h"

namespace vantage {

struct PusherOptions {
  double diameter_m = 0.05;  // a sphere of 5 cm (sec. 6.4.2)
  double mass_kg = 5.0;
  double force_n = 5.0;      // constant while it pushes
  double duration_s = 0.6;   // how long the force is applied (then the pusher is withdrawn)
  double settle_s = 0.3;     // the world settles this long after the push before it is seen
  double gap_m = 0.05;       // the pusher starts this far behind the contact point (it meets the surface moving)
  // The pusher's centre moves at the contact point's height, but no higher
  // than this above the table: a push near an object's base slides it rather
  // than tipping it over.
  double max_height_m = 0.05;
  Status Validate() const;
};

template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, PusherOptions>
void VisitFields(Io& io, S& o) {
  io(o.diameter_m);
  io(o.mass_kg);
  io(o.force_n);
  io(o.duration_s);
  io(o.settle_s);
  io(o.gap_m);
  io(o.max_height_m);
}
VANTAGE_FIELDS_COUNTED(PusherOptions, 56);

// A push: the pusher aims at `contact_W` (a point on the observed surface)
// and moves along `direction_W` (unit, parallel to the table).
struct PushAction {
  Vec3 contact_W = Vec3::Zero();
  Vec3 direction_W = Vec3::UnitX();
  double force_n = 5.0;
  double duration_s = 0.6;
  // INVALID_ARGUMENT naming the field: non-finite, zero or vertical direction,
  // force or duration out of (0, limit].
  Status Validate() const;
};

struct RolloutOptions {
  PhysicsOptions physics;        // with single_hull: rollouts collide convex hulls (fast, coarse)
  PusherOptions pusher;
  double place_settle_s = 0.1;   // a placed target settles this long before the push (resolves small overlaps)
  RolloutOptions() { physics.single_hull = true; }
  Status Validate() const;
};

struct RolloutResult {
  Pose3 X_WO_target_before = Pose3::Identity();  // after it settled, before the push
  Pose3 X_WO_target_after = Pose3::Identity();
  std::vector<Pose3> X_WO_objects_after;           // every object of the scene, in scene order
  DepthImage expected_depth;                       // when a camera was given
  double physics_ms = 0, render_ms = 0;
};

class RolloutWorld {
 public:
  // `scene`: the table and the objects, object `target_index` the target
  // (its pose is replaced by each rollout's); `objects` holds every model.
  static Result<std::unique_ptr<RolloutWorld>> Create(const Scene& scene, int target_index,
                                                      const ObjectDatabase& objects, const RolloutOptions& options);
  ~RolloutWorld();

  // The target at X_WO_target, settled, pushed, settled again; the depth the
  // camera (`camera` at X_WC, optional) would see afterwards.
  Result<RolloutResult> Run(const Pose3& X_WO_target, const PushAction& push, const PinholeCamera* camera = nullptr,
                            const Pose3* X_WC = nullptr);
  // Where the target comes to rest when placed at X_WO_target (no push):
  // far from X_WO_target when that pose overlaps an object or floats.
  Result<Pose3> Settle(const Pose3& X_WO_target);
  // The depth of the scene as built with the target at X_WO (no physics).
  Result<DepthImage> Render(const Pose3& X_WO_target, const PinholeCamera& camera, const Pose3& X_WC);

  const Scene& scene() const;
  int target_index() const;

 private:
  RolloutWorld();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The scene of an observation alone: the table (large enough for the
// points) and one object per cluster of points above it (world frame), its
// model the cluster's convex hull extruded down to the table, with the mass
// of its volume at `density_kg_m3`. The target's model is added to the
// database as `target.name`. Clusters closer than `clear_of_target_m` to
// `exclude_near_W` (the target's likely place, optional) are left out — they
// may be the target itself.
struct ObservedSceneModel {
  Scene scene;
  ObjectDatabase objects;
  int target_index = -1;
};
struct ObservedSceneOptions {
  double density_kg_m3 = 400;   // of the hull solids (household objects: mostly air)
  double clear_of_target_m = 0.0;
  int max_points_per_cluster = 400;
};
Result<ObservedSceneModel> BuildObservedScene(const std::vector<std::vector<Vec3>>& clusters_W,
                                              const ObjectModel& target, const Pose3& X_WO_target_guess,
                                              const ObservedSceneOptions& options = {});

}  // namespace vantage
