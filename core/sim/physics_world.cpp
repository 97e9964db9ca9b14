#include "core/sim/physics_world.h"

#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <map>
#include <vector>

namespace vantage {

Status PhysicsOptions::Validate() const {
  if (!(time_step_s > 0 && time_step_s <= 0.1)) return InvalidArgument("physics.time_step_s must be in (0, 0.1]");
  if (!(collision_margin_m >= 0 && collision_margin_m < 0.05)) return InvalidArgument("physics.collision_margin_m must be in [0, 0.05)");
  if (!(friction >= 0)) return InvalidArgument("physics.friction must be >= 0");
  if (solver_iterations < 1 || solver_iterations > 1000) return InvalidArgument("physics.solver_iterations must be in 1..1000");
  return Status::Ok();
}

namespace {

btVector3 Bt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }

btTransform Bt(const Pose3& X) {
  const Mat3 R = X.linear();
  btMatrix3x3 b(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
  return btTransform(b, Bt(Vec3(X.translation())));
}

Pose3 FromBt(const btTransform& t) {
  Mat3 R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = t.getBasis()[r][c];
  const btVector3& p = t.getOrigin();
  return MakePose(R, Vec3(p.x(), p.y(), p.z()));
}

struct Body {
  std::unique_ptr<btRigidBody> rigid;
  std::unique_ptr<btCollisionShape> own_shape;  // spheres and hulls own theirs; models share ShapeFor's
  btVector3 force = btVector3(0, 0, 0);         // re-applied before every step
  double mass = 0;                              // as added (0: static)
  btVector3 inertia = btVector3(0, 0, 0);
  std::unique_ptr<btMotionState> motion;
  Pose3 X_OCom = Pose3::Identity();  // centre-of-mass frame in the object frame
  std::string name;
  bool removed = false;
};

struct ModelShape {
  std::unique_ptr<btCompoundShape> compound;
  std::vector<std::unique_ptr<btConvexHullShape>> hulls;
  Vec3 com_O;
};

}  // namespace

struct PhysicsWorld::Impl {
  PhysicsOptions options;
  // The collision and dynamics pipeline; Restore replaces it with a fresh
  // one (the broadphase tree, the contact caches and the solver's warm
  // start all depend on history).
  struct Dynamics {
    btDefaultCollisionConfiguration config;
    btCollisionDispatcher dispatcher{&config};
    btDbvtBroadphase broadphase;
    btSequentialImpulseConstraintSolver solver;
    btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  };
  std::unique_ptr<Dynamics> dynamics = std::make_unique<Dynamics>();
  btDiscreteDynamicsWorld& world() { return dynamics->world; }
  void ConfigureWorld() {
    world().setGravity(btVector3(0, 0, -options.gravity_m_s2));
    world().getSolverInfo().m_numIterations = options.solver_iterations;
  }
  std::vector<std::unique_ptr<btCollisionShape>> static_shapes;
  std::map<std::string, ModelShape> shapes;  // by model name
  std::vector<Body> bodies;
  double time_s = 0;

  ~Impl() {
    for (auto& b : bodies)
      if (!b.removed) world().removeRigidBody(b.rigid.get());
  }

  ModelShape& ShapeFor(const ObjectModel& model) {
    auto it = shapes.find(model.name);
    if (it != shapes.end()) return it->second;
    ModelShape s;
    s.com_O = model.mesh.VolumeCentroid();
    s.compound = std::make_unique<btCompoundShape>();
    auto add_piece = [&](const std::vector<Eigen::Vector3f>& pts) {
      auto hull = std::make_unique<btConvexHullShape>();
      for (const auto& p : pts) hull->addPoint(Bt(Vec3(p.cast<double>() - s.com_O)), false);
      hull->recalcLocalAabb();
      hull->optimizeConvexHull();
      hull->setMargin(options.collision_margin_m);
      s.compound->addChildShape(btTransform::getIdentity(), hull.get());
      s.hulls.push_back(std::move(hull));
    };
    if (model.mesh.convex_pieces_m.empty() || options.single_hull) {
      add_piece(model.mesh.vertices_m);
    } else {
      for (const auto& piece : model.mesh.convex_pieces_m) add_piece(piece);
    }
    s.compound->setMargin(options.collision_margin_m);
    return shapes.emplace(model.name, std::move(s)).first->second;
  }

  int AddBody(Body b, const btTransform& X_WCom, double mass, btCollisionShape* shape) {
    b.motion = std::make_unique<btDefaultMotionState>(X_WCom);
    btVector3 inertia(0, 0, 0);
    if (mass > 0) shape->calculateLocalInertia(mass, inertia);
    b.mass = mass;
    b.inertia = inertia;
    btRigidBody::btRigidBodyConstructionInfo info(mass, b.motion.get(), shape, inertia);
    info.m_linearDamping = options.linear_damping;
    info.m_angularDamping = options.angular_damping;
    b.rigid = std::make_unique<btRigidBody>(info);
    Configure(b.rigid.get());
    world().addRigidBody(b.rigid.get());
    bodies.push_back(std::move(b));
    return static_cast<int>(bodies.size()) - 1;
  }

  void Configure(btRigidBody* b) const {
    b->setFriction(options.friction);
    b->setRollingFriction(options.rolling_friction);
    b->setSpinningFriction(options.spinning_friction);
    b->setRestitution(options.restitution);
  }
};

PhysicsWorld::PhysicsWorld(const PhysicsOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->ConfigureWorld();
}

PhysicsWorld::~PhysicsWorld() = default;

const PhysicsOptions& PhysicsWorld::options() const { return impl_->options; }
double PhysicsWorld::time_s() const { return impl_->time_s; }

int PhysicsWorld::AddTable(const TableSpec& table) {
  auto shape = std::make_unique<btBoxShape>(btVector3(table.length_m / 2, table.width_m / 2, table.thickness_m / 2));
  shape->setMargin(impl_->options.collision_margin_m);
  Body b;
  b.name = "table";
  const btTransform X_WT(btQuaternion::getIdentity(), btVector3(0, 0, -table.thickness_m / 2));
  b.motion = std::make_unique<btDefaultMotionState>(X_WT);
  btRigidBody::btRigidBodyConstructionInfo info(0.0, b.motion.get(), shape.get());
  b.rigid = std::make_unique<btRigidBody>(info);
  impl_->Configure(b.rigid.get());
  impl_->world().addRigidBody(b.rigid.get());
  impl_->static_shapes.push_back(std::move(shape));
  impl_->bodies.push_back(std::move(b));
  return static_cast<int>(impl_->bodies.size()) - 1;
}

Result<int> PhysicsWorld::AddObject(const ObjectModel& model, const Pose3& X_WO, bool fixed) {
  if (!IsValidPose(X_WO)) return InvalidArgument("physics: pose of '" + model.name + "' is not a finite rigid transform");
  ModelShape& shape = impl_->ShapeFor(model);
  Body b;
  b.name = model.name;
  b.X_OCom = MakePose(Mat3::Identity(), shape.com_O);
  const btTransform X_WCom = Bt(X_WO * b.X_OCom);
  return impl_->AddBody(std::move(b), X_WCom, fixed ? 0.0 : model.mass_kg, shape.compound.get());
}

Result<int> PhysicsWorld::AddSphere(double radius_m, double mass_kg, const Vec3& p_W, bool held) {
  if (!(radius_m > 0 && radius_m < 10) || !(mass_kg > 0) || !std::isfinite(mass_kg))
    return InvalidArgument("physics: a sphere needs radius_m in (0, 10) and mass_kg > 0");
  if (!p_W.allFinite()) return InvalidArgument("physics: the sphere's position is not finite");
  Body b;
  b.name = "sphere";
  b.own_shape = std::make_unique<btSphereShape>(radius_m);
  b.own_shape->setMargin(std::min(impl_->options.collision_margin_m, 0.5 * radius_m));
  btCollisionShape* shape = b.own_shape.get();
  const int id = impl_->AddBody(std::move(b), btTransform(btQuaternion::getIdentity(), Bt(p_W)), mass_kg, shape);
  if (held) {
    btRigidBody* r = impl_->bodies[id].rigid.get();
    r->setFlags(r->getFlags() | BT_DISABLE_WORLD_GRAVITY);
    r->setGravity(btVector3(0, 0, 0));
    r->setLinearFactor(btVector3(1, 1, 0));
    r->setAngularFactor(btVector3(0, 0, 0));
    r->setFriction(0);
    r->setRollingFriction(0);
    r->setSpinningFriction(0);
  }
  return id;
}

Result<int> PhysicsWorld::AddConvexHull(const std::vector<Vec3>& points_W, double mass_kg, bool fixed) {
  if (points_W.size() < 4) return InvalidArgument("physics: a convex hull needs at least 4 points");
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : points_W) {
    if (!p.allFinite()) return InvalidArgument("physics: a convex hull point is not finite");
    centroid += p;
  }
  centroid /= static_cast<double>(points_W.size());
  if (!fixed && !(mass_kg > 0)) return InvalidArgument("physics: a dynamic convex hull needs mass_kg > 0");
  auto hull = std::make_unique<btConvexHullShape>();
  for (const Vec3& p : points_W) hull->addPoint(Bt(Vec3(p - centroid)), false);
  hull->recalcLocalAabb();
  hull->optimizeConvexHull();
  hull->setMargin(impl_->options.collision_margin_m);
  Body b;
  b.name = "hull";
  b.own_shape = std::move(hull);
  btCollisionShape* shape = b.own_shape.get();
  return impl_->AddBody(std::move(b), btTransform(btQuaternion::getIdentity(), Bt(centroid)), fixed ? 0.0 : mass_kg,
                        shape);
}

void PhysicsWorld::SleepAll() {
  for (Body& b : impl_->bodies)
    if (!b.removed && b.rigid->getInvMass() > 0) {
      b.rigid->setLinearVelocity(btVector3(0, 0, 0));
      b.rigid->setAngularVelocity(btVector3(0, 0, 0));
      b.rigid->forceActivationState(ISLAND_SLEEPING);
    }
}

int PhysicsWorld::body_count() const { return static_cast<int>(impl_->bodies.size()); }

Status PhysicsWorld::SetObjectPose(int body, const Pose3& X_WO) {
  if (body < 0 || body >= body_count()) return InvalidArgument("physics: no body " + std::to_string(body));
  if (!IsValidPose(X_WO)) return InvalidArgument("physics: the pose is not a finite rigid transform");
  Body& b = impl_->bodies[body];
  const btTransform X = Bt(X_WO * b.X_OCom);
  b.rigid->setWorldTransform(X);
  b.rigid->setInterpolationWorldTransform(X);
  b.motion->setWorldTransform(X);
  b.rigid->setLinearVelocity(btVector3(0, 0, 0));
  b.rigid->setAngularVelocity(btVector3(0, 0, 0));
  b.rigid->setInterpolationLinearVelocity(btVector3(0, 0, 0));
  b.rigid->setInterpolationAngularVelocity(btVector3(0, 0, 0));
  b.rigid->clearForces();
  b.rigid->activate(true);
  return Status::Ok();
}

void PhysicsWorld::SetConstantForce(int body, const Vec3& force_W_n) {
  Body& b = impl_->bodies.at(body);
  b.force = Bt(force_W_n);
  if (!force_W_n.isZero()) b.rigid->activate(true);
}

PhysicsSnapshot PhysicsWorld::Snapshot() const {
  PhysicsSnapshot s;
  s.time_s = impl_->time_s;
  for (const Body& b : impl_->bodies) {
    PhysicsSnapshot::BodyState st;
    st.X_WCom = FromBt(b.rigid->getWorldTransform());
    const btVector3 v = b.rigid->getLinearVelocity(), w = b.rigid->getAngularVelocity();
    st.v_W_m_s = Vec3(v.x(), v.y(), v.z());
    st.w_W_rad_s = Vec3(w.x(), w.y(), w.z());
    st.force_W_n = Vec3(b.force.x(), b.force.y(), b.force.z());
    st.activation_state = b.rigid->getActivationState();
    st.deactivation_time_s = b.rigid->getDeactivationTime();
    st.removed = b.removed;
    s.bodies.push_back(st);
  }
  return s;
}

Status PhysicsWorld::Restore(const PhysicsSnapshot& s, const std::vector<bool>* fixed) {
  if (fixed && fixed->size() != impl_->bodies.size())
    return InvalidArgument("physics: `fixed` has " + std::to_string(fixed->size()) + " entries, the world " +
                           std::to_string(impl_->bodies.size()) + " bodies");
  if (s.bodies.size() != impl_->bodies.size())
    return InvalidArgument("physics: the snapshot has " + std::to_string(s.bodies.size()) + " bodies, the world " +
                           std::to_string(impl_->bodies.size()));
  for (size_t i = 0; i < s.bodies.size(); ++i)
    if (s.bodies[i].removed != impl_->bodies[i].removed)
      return InvalidArgument("physics: body " + std::to_string(i) + " was added or removed since the snapshot");
  // A fresh pipeline, the bodies added again in their order: the same
  // broadphase tree, contact pairs and solver state as when they were first
  // added, whatever happened since.
  for (auto& b : impl_->bodies)
    if (!b.removed) impl_->world().removeRigidBody(b.rigid.get());
  impl_->dynamics = std::make_unique<Impl::Dynamics>();
  impl_->ConfigureWorld();
  for (size_t i = 0; i < s.bodies.size(); ++i) {
    const auto& st = s.bodies[i];
    Body& b = impl_->bodies[i];
    if (b.removed) continue;
    btRigidBody* r = b.rigid.get();
    const btTransform X = Bt(st.X_WCom);
    r->setWorldTransform(X);
    r->setInterpolationWorldTransform(X);
    b.motion->setWorldTransform(X);
    r->setLinearVelocity(Bt(st.v_W_m_s));
    r->setAngularVelocity(Bt(st.w_W_rad_s));
    r->setInterpolationLinearVelocity(Bt(st.v_W_m_s));
    r->setInterpolationAngularVelocity(Bt(st.w_W_rad_s));
    r->clearForces();
    // Static for this rollout, or as added.
    const bool make_fixed = b.mass > 0 && fixed && (*fixed)[i];
    r->setMassProps(make_fixed ? 0.0 : b.mass, make_fixed ? btVector3(0, 0, 0) : b.inertia);
    if (b.mass > 0) {
      if (make_fixed)
        r->setCollisionFlags(r->getCollisionFlags() | btCollisionObject::CF_STATIC_OBJECT);
      else
        r->setCollisionFlags(r->getCollisionFlags() & ~btCollisionObject::CF_STATIC_OBJECT);
    }
    r->updateInertiaTensor();
    b.force = Bt(st.force_W_n);
    const btVector3 gravity = r->getGravity();  // a held body keeps its own (none)
    impl_->world().addRigidBody(r);
    if (r->getFlags() & BT_DISABLE_WORLD_GRAVITY) r->setGravity(gravity);
    r->forceActivationState(make_fixed ? ISLAND_SLEEPING : st.activation_state);
    r->setDeactivationTime(static_cast<btScalar>(st.deactivation_time_s));
  }
  impl_->time_s = s.time_s;
  return Status::Ok();
}

void PhysicsWorld::Remove(int body) {
  Body& b = impl_->bodies.at(body);
  if (b.removed) return;
  impl_->world().removeRigidBody(b.rigid.get());
  b.removed = true;
}

void PhysicsWorld::Step(int steps) {
  const double dt = impl_->options.time_step_s;
  for (int i = 0; i < steps; ++i) {
    for (Body& b : impl_->bodies)
      if (!b.removed && !b.force.isZero()) b.rigid->applyCentralForce(b.force);
    impl_->world().stepSimulation(dt, 1, dt);
    impl_->time_s += dt;
  }
}

Pose3 PhysicsWorld::ObjectPose(int body) const {
  const Body& b = impl_->bodies.at(body);
  return FromBt(b.rigid->getWorldTransform()) * b.X_OCom.inverse();
}

double PhysicsWorld::LinearSpeed(int body) const {
  return impl_->bodies.at(body).rigid->getLinearVelocity().length();
}

double PhysicsWorld::AngularSpeed(int body) const {
  return impl_->bodies.at(body).rigid->getAngularVelocity().length();
}

bool PhysicsWorld::IsActive(int body) const { return !impl_->bodies.at(body).removed; }

double PhysicsWorld::MaxPenetration(std::string* pair_out) {
  impl_->world().performDiscreteCollisionDetection();
  double worst = 0;
  btDispatcher* d = impl_->world().getDispatcher();
  for (int m = 0; m < d->getNumManifolds(); ++m) {
    btPersistentManifold* manifold = d->getManifoldByIndexInternal(m);
    for (int c = 0; c < manifold->getNumContacts(); ++c) {
      const double depth = -manifold->getContactPoint(c).getDistance();
      if (depth > worst) {
        worst = depth;
        if (pair_out) {
          auto name = [&](const btCollisionObject* o) {
            for (const auto& b : impl_->bodies)
              if (b.rigid.get() == o) return b.name;
            return std::string("?");
          };
          *pair_out = name(manifold->getBody0()) + "/" + name(manifold->getBody1());
        }
      }
    }
  }
  return worst;
}

}  // namespace vantage
