#include "core/sim/scene_generator.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "core/common/random.h"

namespace vantage {
namespace {

constexpr double kMaxOccluderFootprint_m = 0.3;  // default occluders: compact ...
constexpr double kMinOccluderHeight_m = 0.1;     // ... and at least this tall

// An oriented rectangle on the table: the footprint of an object.
struct Footprint {
  Eigen::Vector2d center;
  Eigen::Vector2d half;  // half extents along the rectangle's own axes
  double yaw;
  Eigen::Vector2d axis(int k) const {
    return k == 0 ? Eigen::Vector2d(std::cos(yaw), std::sin(yaw)) : Eigen::Vector2d(-std::sin(yaw), std::cos(yaw));
  }
};

// Separating-axis test for two oriented rectangles grown by `gap` / 2 each.
bool Overlap(const Footprint& a, const Footprint& b, double gap) {
  const Eigen::Vector2d d = b.center - a.center;
  for (const Footprint* f : {&a, &b})
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector2d axis = f->axis(k);
      auto radius = [&](const Footprint& r) {
        return r.half.x() * std::abs(r.axis(0).dot(axis)) + r.half.y() * std::abs(r.axis(1).dot(axis));
      };
      if (std::abs(d.dot(axis)) > radius(a) + radius(b) + gap) return false;
    }
  return true;
}

Footprint FootprintOf(const ObjectModel& m, double x, double y, double yaw) {
  const Aabb b = m.mesh.Bounds();
  // The object frame puts the footprint centre at the origin (PlaceOnGround),
  // but user models may not be exactly centred: rotate the box centre too.
  const Eigen::Vector2d c0 = b.center_m().head<2>();
  const Eigen::Rotation2Dd R(yaw);
  return {Eigen::Vector2d(x, y) + R * c0, 0.5 * b.size_m().head<2>(), yaw};
}

bool InsideTable(const Footprint& f, const TableSpec& t, double margin) {
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) {
      const Eigen::Vector2d corner = f.center + sx * f.half.x() * f.axis(0) + sy * f.half.y() * f.axis(1);
      if (std::abs(corner.x()) > t.length_m / 2 - margin || std::abs(corner.y()) > t.width_m / 2 - margin) return false;
    }
  return true;
}

Pose3 RestingPose(const ObjectModel& m, double x, double y, double yaw, double z) {
  return MakePose(RotationFromYawPitchRoll(yaw, 0, 0), Vec3(x, y, z - m.mesh.Bounds().min_m.z()));
}

}  // namespace

Status SceneGeneratorOptions::Validate(const ObjectDatabase& db) const {
  if (num_objects < 0 || num_objects > 200) return InvalidArgument("scene.num_objects must be in 0..200");
  if (occluders.count < 0 || occluders.count > 20) return InvalidArgument("scene.occluders.count must be in 0..20");
  if (!(occluders.min_distance_m > 0 && occluders.max_distance_m >= occluders.min_distance_m))
    return InvalidArgument("scene.occluders distances must satisfy 0 < min_distance_m <= max_distance_m");
  if (num_objects == 0 && !target && occluders.count == 0) return InvalidArgument("scene would have no objects");
  VANTAGE_RETURN_IF_ERROR(table.Validate());
  VANTAGE_RETURN_IF_ERROR(physics.Validate());
  if (!(settle_max_time_s > 0)) return InvalidArgument("scene.settle_max_time_s must be > 0");
  auto check = [&](const std::string& name, const char* field) -> Status {
    if (!db.Find(name)) return NotFound(std::string(field) + ": " + db.Get(name).status().message());
    return Status::Ok();
  };
  for (const auto& c : candidates) VANTAGE_RETURN_IF_ERROR(check(c, "scene.candidates"));
  for (const auto& c : occluders.models) VANTAGE_RETURN_IF_ERROR(check(c, "scene.occluders.models"));
  if (target) {
    VANTAGE_RETURN_IF_ERROR(check(target->model, "scene.target.model"));
    if (!std::isfinite(target->x_m) || !std::isfinite(target->y_m) || !std::isfinite(target->yaw_rad))
      return InvalidArgument("scene.target pose must be finite");
  }
  if (db.size() == 0) return InvalidArgument("the object database is empty");
  return Status::Ok();
}

Result<Scene> GenerateScene(const ObjectDatabase& db, const SceneGeneratorOptions& opt, SettleReport* report_out) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate(db));
  RandomEngine rng = MakeEngine(opt.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  constexpr double kTwoPi = 2 * std::numbers::pi;

  std::vector<const ObjectModel*> pool;
  if (opt.candidates.empty()) {
    for (const auto& m : db.models()) pool.push_back(&m);
  } else {
    for (const auto& n : opt.candidates) pool.push_back(db.Find(n));
  }

  SettleReport report;
  Scene scene;
  scene.seed = opt.seed;
  scene.table = opt.table;
  std::vector<Footprint> taken;
  std::vector<const ObjectModel*> models;  // parallel to scene.objects
  std::vector<bool> fixed;

  auto try_place = [&](const ObjectModel& m, ObjectRole role, auto&& sample_xy) -> bool {
    for (int attempt = 0; attempt < opt.max_attempts_per_object; ++attempt) {
      const auto [x, y] = sample_xy();
      const double yaw = kTwoPi * unit(rng);
      const Footprint f = FootprintOf(m, x, y, yaw);
      if (!InsideTable(f, opt.table, opt.edge_margin_m)) continue;
      if (std::any_of(taken.begin(), taken.end(), [&](const Footprint& t) { return Overlap(f, t, opt.footprint_gap_m); }))
        continue;
      taken.push_back(f);
      scene.objects.push_back({m.name, RestingPose(m, x, y, yaw, opt.drop_height_m), role});
      models.push_back(&m);
      fixed.push_back(false);
      ++report.placed;
      return true;
    }
    ++report.not_placed;
    return false;
  };

  // 1. The target, exactly where asked.
  if (opt.target) {
    const ObjectModel& m = *db.Find(opt.target->model);
    const Footprint f = FootprintOf(m, opt.target->x_m, opt.target->y_m, opt.target->yaw_rad);
    if (!InsideTable(f, opt.table, 0.0)) return InvalidArgument("scene.target: the target does not fit on the table there");
    taken.push_back(f);
    const double z = opt.target->fixed ? 0.0 : opt.drop_height_m;
    scene.objects.push_back({m.name, RestingPose(m, opt.target->x_m, opt.target->y_m, opt.target->yaw_rad, z),
                             ObjectRole::kTarget});
    models.push_back(&m);
    fixed.push_back(opt.target->fixed);
    ++report.placed;
  }
  // 2. Occluders on the line of sight between the target and the viewer.
  const Eigen::Vector2d target_xy = opt.target ? Eigen::Vector2d(opt.target->x_m, opt.target->y_m) : Eigen::Vector2d::Zero();
  const Eigen::Vector2d towards(std::cos(opt.occluders.view_azimuth_rad), std::sin(opt.occluders.view_azimuth_rad));
  const Eigen::Vector2d across(-towards.y(), towards.x());
  // Default occluders: compact objects tall enough to hide part of a target.
  std::vector<const ObjectModel*> occluder_pool;
  for (const auto& n : opt.occluders.models) occluder_pool.push_back(db.Find(n));
  if (occluder_pool.empty()) {
    for (const ObjectModel* m : pool) {
      const Eigen::Vector3d size = m->mesh.Bounds().size_m();
      if (size.head<2>().maxCoeff() <= kMaxOccluderFootprint_m && size.z() >= kMinOccluderHeight_m) occluder_pool.push_back(m);
    }
    if (occluder_pool.empty()) occluder_pool = pool;
  }
  for (int i = 0; i < opt.occluders.count; ++i) {
    const ObjectModel& m = *occluder_pool[rng() % occluder_pool.size()];
    try_place(m, ObjectRole::kOccluder, [&] {
      const double d = opt.occluders.min_distance_m + (opt.occluders.max_distance_m - opt.occluders.min_distance_m) * unit(rng);
      const double s = opt.occluders.lateral_spread_m * (2 * unit(rng) - 1);
      const Eigen::Vector2d p = target_xy + d * towards + s * across;
      return std::pair{p.x(), p.y()};
    });
  }
  // 3. Clutter anywhere on the table, largest footprints first (they are the
  // hardest to fit).
  std::vector<const ObjectModel*> clutter;
  for (int i = 0; i < opt.num_objects; ++i) clutter.push_back(pool[rng() % pool.size()]);
  std::stable_sort(clutter.begin(), clutter.end(), [](const ObjectModel* a, const ObjectModel* b) {
    return a->mesh.Bounds().size_m().head<2>().prod() > b->mesh.Bounds().size_m().head<2>().prod();
  });
  for (const ObjectModel* pm : clutter) {
    const ObjectModel& m = *pm;
    try_place(m, ObjectRole::kClutter, [&] {
      return std::pair{(unit(rng) - 0.5) * opt.table.length_m, (unit(rng) - 0.5) * opt.table.width_m};
    });
  }
  if (scene.objects.empty()) return FailedPrecondition("no object fits on the table; use a larger table or fewer objects");

  // 4. Drop and settle.
  PhysicsWorld world(opt.physics);
  world.AddTable(opt.table);
  std::vector<int> body(scene.objects.size(), -1);
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    VANTAGE_ASSIGN_OR_RETURN(body[i], world.AddObject(*models[i], scene.objects[i].X_WO, fixed[i]));
  }
  const int hold_steps = std::max(1, static_cast<int>(std::ceil(opt.rest_hold_time_s / opt.physics.time_step_s)));
  const int max_steps = static_cast<int>(std::ceil(opt.settle_max_time_s / opt.physics.time_step_s));
  int calm = 0, step = 0;
  for (; step < max_steps && calm < hold_steps; ++step) {
    world.Step();
    bool all_calm = true;
    for (size_t i = 0; i < body.size() && all_calm; ++i) {
      if (fixed[i] || !world.IsActive(body[i])) continue;
      if (world.ObjectPose(body[i]).translation().z() < -0.1) {  // fell off the table
        world.Remove(body[i]);
        ++report.fell_off;
        continue;
      }
      all_calm = world.LinearSpeed(body[i]) < opt.rest_linear_speed_m_s &&
                 world.AngularSpeed(body[i]) < opt.rest_angular_speed_rad_s;
    }
    calm = all_calm ? calm + 1 : 0;
  }
  report.settled = calm >= hold_steps;
  report.simulated_time_s = world.time_s();

  Scene settled = scene;
  settled.objects.clear();
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    if (!world.IsActive(body[i])) continue;
    SceneObject o = scene.objects[i];
    if (!fixed[i]) {
      o.X_WO = world.ObjectPose(body[i]);
      report.max_linear_speed_m_s = std::max(report.max_linear_speed_m_s, world.LinearSpeed(body[i]));
      report.max_angular_speed_rad_s = std::max(report.max_angular_speed_rad_s, world.AngularSpeed(body[i]));
    }
    settled.objects.push_back(o);
  }
  report.max_penetration_m = world.MaxPenetration(&report.worst_pair);
  if (report_out) *report_out = report;
  if (settled.objects.empty()) return FailedPrecondition("every object fell off the table while settling");
  return settled;
}

Result<RestCheck> CheckSceneAtRest(const ObjectDatabase& db, const Scene& scene, double duration_s,
                                   const PhysicsOptions& physics) {
  VANTAGE_RETURN_IF_ERROR(scene.Validate(db));
  PhysicsWorld world(physics);
  world.AddTable(scene.table);
  std::vector<int> body;
  for (const auto& o : scene.objects) {
    VANTAGE_ASSIGN_OR_RETURN(int id, world.AddObject(*db.Find(o.model), o.X_WO));
    body.push_back(id);
  }
  RestCheck check;
  check.max_penetration_m = world.MaxPenetration(&check.worst_pair);
  world.Step(std::max(1, static_cast<int>(std::round(duration_s / physics.time_step_s))));
  for (size_t i = 0; i < body.size(); ++i) {
    check.max_linear_speed_m_s = std::max(check.max_linear_speed_m_s, world.LinearSpeed(body[i]));
    check.max_angular_speed_rad_s = std::max(check.max_angular_speed_rad_s, world.AngularSpeed(body[i]));
    const double moved = (world.ObjectPose(body[i]).translation() - scene.objects[i].X_WO.translation()).norm();
    if (moved > check.max_displacement_m) check.fastest_object = scene.objects[i].model;
    check.max_displacement_m = std::max(check.max_displacement_m, moved);
  }
  return check;
}

}  // namespace vantage
