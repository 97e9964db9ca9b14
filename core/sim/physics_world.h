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
  Status Validate() const;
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
  // Removes a body from the simulation (its id stays reserved).
  void Remove(int body);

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
