#pragma once
// Rigid-body physics for tabletop scenes (Bullet, hidden behind this header).
//
// Bodies are a static table and dynamic objects. An object's collision shape
// is the compound of the convex hulls of its model's convex pieces
// (TriangleMesh::convex_pieces_m), with its centre of mass at the mesh's
// volume centroid. Poses in and out are object-frame poses X_WO (not the
// centre-of-mass frame). Deterministic: the same calls give the same numbers.

#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/mesh/object_database.h"
#include "core/sim/scene.h"

namespace vantage {

struct PhysicsOptions {
  double time_step_s = 1.0 / 240.0;  // fixed step
  double gravity_m_s2 = 9.81;
  // Bullet's default 4 cm margin is huge for objects of a few centimetres.
  double collision_margin_m = 0.001;
  double friction = 0.6;
  double rolling_friction = 0.002;   // keeps round objects from rolling forever
  double spinning_friction = 0.002;
  double restitution = 0.0;
  double linear_damping = 0.05;      // per second (Bullet's damping factor)
  double angular_damping = 0.2;
  int solver_iterations = 20;        // sequential-impulse iterations per step (Bullet's default: 10)
  // Collide each object as the one convex hull of its mesh rather than the
  // compound of its convex pieces: several times cheaper, coarser (a mug's
  // handle fills in). For fast rollouts; scenes are settled with the pieces.
  bool single_hull = false;
  Status Validate() const;
};

// The dynamic state of every body of a world (poses, velocities, constant
// forces, sleeping states) and its clock: PhysicsWorld::Restore makes a world
// continue bit-identically from it.
struct PhysicsSnapshot {
  struct BodyState {
    Pose3 X_WCom = Pose3::Identity();  // the centre-of-mass frame in W
    Vec3 v_W_m_s = Vec3::Zero();
    Vec3 w_W_rad_s = Vec3::Zero();
    Vec3 force_W_n = Vec3::Zero();     // the constant force (SetConstantForce)
    int activation_state = 0;
    double deactivation_time_s = 0;
    bool removed = false;
  };
  std::vector<BodyState> bodies;
  double time_s = 0;
};

class PhysicsWorld {
 public:
  explicit PhysicsWorld(const PhysicsOptions& options = {});
  ~PhysicsWorld();
  PhysicsWorld(const PhysicsWorld&) = delete;
  PhysicsWorld& operator=(const PhysicsWorld&) = delete;

  // The table top slab (static). Returns its body id.
  int AddTable(const TableSpec& table);
  // An object at X_WO: dynamic, or static (never moves) when `fixed`.
  // INVALID_ARGUMENT for a bad pose.
  Result<int> AddObject(const ObjectModel& model, const Pose3& X_WO, bool fixed = false);
  // A sphere, dynamic with `mass_kg`, centred at p_W. `held` makes it the
  // pusher of interactive recognition — a gripper held by the robot: no
  // gravity, no rotation, moving only parallel to the table.
  // INVALID_ARGUMENT for a bad size or position.
  Result<int> AddSphere(double radius_m, double mass_kg, const Vec3& p_W, bool held = false);
  // A convex body: the hull of points given in W (an object seen only as a
  // cluster of points), dynamic with `mass_kg` or static when `fixed`; its
  // object frame is W translated to the points' centroid (ObjectPose reports
  // it). INVALID_ARGUMENT for fewer than 4 points or non-finite ones.
  Result<int> AddConvexHull(const std::vector<Vec3>& points_W, double mass_kg, bool fixed = false);
  // Removes a body from the simulation (its id stays reserved).
  void Remove(int body);
  // Moves a body to X_WO at rest (velocities zeroed). INVALID_ARGUMENT for a
  // bad pose or body.
  Status SetObjectPose(int body, const Pose3& X_WO);
  // A force (newtons, in W) on the body's centre of mass in every step until
  // it is changed (Bullet clears forces after each step; this re-applies it).
  void SetConstantForce(int body, const Vec3& force_W_n);
  // Puts every dynamic body to sleep (at rest, as a settled scene is): a
  // sleeping body costs nothing until something moving touches it, which
  // wakes it. SetObjectPose and SetConstantForce wake the bodies they move.
  void SleepAll();
  int body_count() const;

  PhysicsSnapshot Snapshot() const;
  // Restores a snapshot of this world (same bodies): poses, velocities,
  // forces, sleeping states, the clock; also forgets cached contact pairs and
  // warm-started solver state, so the continuation is bit-identical to the
  // one after the snapshot was taken. INVALID_ARGUMENT for another world's.
  // `fixed` (optional, one per body) makes the marked dynamic bodies static
  // until the next Restore: a rollout that can only disturb a few bodies
  // simulates only those (bodies whose bounding boxes overlap are simulated
  // together by Bullet even when they do not touch).
  Status Restore(const PhysicsSnapshot& snapshot, const std::vector<bool>* fixed = nullptr);

  void Step(int steps = 1);
  double time_s() const;

  Pose3 ObjectPose(int body) const;
  double LinearSpeed(int body) const;   // m/s of the centre of mass
  double AngularSpeed(int body) const;  // rad/s
  bool IsActive(int body) const;        // false once removed
  // Deepest penetration between any two bodies (>= 0, metres), from a fresh
  // collision pass; *pair_out (if given) names the worst pair "a/b".
  double MaxPenetration(std::string* pair_out = nullptr);

  const PhysicsOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vantage
