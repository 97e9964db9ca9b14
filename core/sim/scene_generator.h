#pragma once
// Tabletop scene generation: objects from a database are placed at random
// non-overlapping footprints on the table in their natural resting pose with a
// random yaw, dropped from a small height and settled with Bullet until every
// object is at rest. Optionally a target object at a given pose (e.g. the
// object of interest in the middle at a chosen yaw) and occluders between it
// and a viewing direction. Deterministic from the seed.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/mesh/object_database.h"
#include "core/sim/physics_world.h"
#include "core/sim/scene.h"

namespace vantage {

struct TargetPlacement {
  std::string model;         // database name
  double x_m = 0.0;          // footprint centre on the table, W frame
  double y_m = 0.0;
  double yaw_rad = 0.0;      // about +z, from the model's own frame
  bool fixed = false;        // keep it exactly at this pose (not simulated)
};

struct OccluderPlacement {
  int count = 0;                       // occluders to place (0 = none)
  double view_azimuth_rad = 3.14159265358979;  // direction of the viewer from the target, about +z from +x
  double min_distance_m = 0.12;        // from the target's footprint centre
  double max_distance_m = 0.22;
  double lateral_spread_m = 0.06;      // ± across the line of sight
  std::vector<std::string> models;     // empty: candidates with a footprint <= 0.3 m and a height >= 0.1 m
};

struct SceneGeneratorOptions {
  std::uint64_t seed = 0;
  int num_objects = 6;                    // clutter objects (besides target and occluders)
  std::vector<std::string> candidates;    // models to draw clutter from; empty = all
  std::optional<TargetPlacement> target;
  OccluderPlacement occluders;
  TableSpec table;
  PhysicsOptions physics;
  double edge_margin_m = 0.03;            // keep footprints this far inside the table edge
  double footprint_gap_m = 0.01;          // minimum gap between footprints at placement
  double drop_height_m = 0.01;            // above the table before settling
  int max_attempts_per_object = 300;      // placement tries before giving up on an object
  double settle_max_time_s = 5.0;         // simulated time limit
  double rest_linear_speed_m_s = 0.002;   // "at rest": below these speeds...
  double rest_angular_speed_rad_s = 0.02;
  double rest_hold_time_s = 0.25;         // ...for this long
  Status Validate(const ObjectDatabase& db) const;
};

struct SettleReport {
  bool settled = false;             // all objects came to rest within the time limit
  double simulated_time_s = 0;
  double max_linear_speed_m_s = 0;  // at the end
  double max_angular_speed_rad_s = 0;
  double max_penetration_m = 0;     // deepest contact at the end
  std::string worst_pair;           // the pair with that contact
  int placed = 0;                   // objects put on the table
  int not_placed = 0;               // objects for which no free footprint was found
  int fell_off = 0;                 // objects that left the table and were removed
};

// INVALID_ARGUMENT or NOT_FOUND for bad options (unknown model names, negative
// counts); FAILED_PRECONDITION if not a single object could be placed.
Result<Scene> GenerateScene(const ObjectDatabase& db, const SceneGeneratorOptions& options,
                            SettleReport* report = nullptr);

// Puts a scene into a fresh physics world, simulates it for `duration_s` and
// reports the speeds, penetration and the largest displacement of any object
// (metres) — a check that the scene is physically at rest.
struct RestCheck {
  double max_linear_speed_m_s = 0;
  double max_angular_speed_rad_s = 0;
  double max_displacement_m = 0;
  double max_penetration_m = 0;
  std::string worst_pair;
  std::string fastest_object;  // the model that moved the most
};
Result<RestCheck> CheckSceneAtRest(const ObjectDatabase& db, const Scene& scene, double duration_s = 0.5,
                                   const PhysicsOptions& physics = {});

}  // namespace vantage
