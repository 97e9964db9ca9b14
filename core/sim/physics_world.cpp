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
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  std::vector<std::unique_ptr<btCollisionShape>> static_shapes;
  std::map<std::string, ModelShape> shapes;  // by model name
  std::vector<Body> bodies;
  double time_s = 0;

  ~Impl() {
    for (auto& b : bodies)
      if (!b.removed) world.removeRigidBody(b.rigid.get());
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
    if (model.mesh.convex_pieces_m.empty()) {
      add_piece(model.mesh.vertices_m);
    } else {
      for (const auto& piece : model.mesh.convex_pieces_m) add_piece(piece);
    }
    s.compound->setMargin(options.collision_margin_m);
    return shapes.emplace(model.name, std::move(s)).first->second;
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
  impl_->world.setGravity(btVector3(0, 0, -options.gravity_m_s2));
  impl_->world.getSolverInfo().m_numIterations = options.solver_iterations;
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
  impl_->world.addRigidBody(b.rigid.get());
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
  b.motion = std::make_unique<btDefaultMotionState>(Bt(X_WO * b.X_OCom));
  const double mass = fixed ? 0.0 : model.mass_kg;
  btVector3 inertia(0, 0, 0);
  if (!fixed) shape.compound->calculateLocalInertia(mass, inertia);
  btRigidBody::btRigidBodyConstructionInfo info(mass, b.motion.get(), shape.compound.get(), inertia);
  info.m_linearDamping = impl_->options.linear_damping;
  info.m_angularDamping = impl_->options.angular_damping;
  b.rigid = std::make_unique<btRigidBody>(info);
  impl_->Configure(b.rigid.get());
  impl_->world.addRigidBody(b.rigid.get());
  impl_->bodies.push_back(std::move(b));
  return static_cast<int>(impl_->bodies.size()) - 1;
}

void PhysicsWorld::Remove(int body) {
  Body& b = impl_->bodies.at(body);
  if (b.removed) return;
  impl_->world.removeRigidBody(b.rigid.get());
  b.removed = true;
}

void PhysicsWorld::Step(int steps) {
  const double dt = impl_->options.time_step_s;
  for (int i = 0; i < steps; ++i) {
    impl_->world.stepSimulation(dt, 1, dt);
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
  impl_->world.performDiscreteCollisionDetection();
  double worst = 0;
  btDispatcher* d = impl_->world.getDispatcher();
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
