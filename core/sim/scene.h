#pragma once
// A tabletop scene: a table and objects from a database at poses X_WO.
//
// World frame W: origin at the centre of the table top, +z up; the table top
// is the plane z = 0. Labels in rendered images: 0 nothing, 1 the table,
// 2 + i object i of Scene::objects. The file format is in docs/scene-format.md.

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/mesh/mesh.h"
#include "core/mesh/object_database.h"

namespace vantage {

struct TableSpec {
  double length_m = 1.6;     // extent along x
  double width_m = 1.0;      // extent along y
  double thickness_m = 0.04; // of the top slab; the top surface is z = 0
  double height_m = 0.72;    // from the floor to the top surface (legs)
  Status Validate() const;
};

enum class ObjectRole { kClutter, kTarget, kOccluder };
const char* ObjectRoleName(ObjectRole role);
Result<ObjectRole> ParseObjectRole(const std::string& name);

struct SceneObject {
  std::string model;  // name in the object database
  Pose3 X_WO = Pose3::Identity();
  ObjectRole role = ObjectRole::kClutter;
};

struct Scene {
  static constexpr int kFormatVersion = 1;
  static constexpr std::uint16_t kTableLabel = 1;
  static std::uint16_t LabelOfObject(int index) { return static_cast<std::uint16_t>(2 + index); }

  std::uint64_t seed = 0;              // the seed it was generated from
  std::string database = "builtin";    // which database the model names refer to
  TableSpec table;
  std::vector<SceneObject> objects;

  // INVALID_ARGUMENT for a bad table, an object with a non-rigid pose, or an
  // empty scene; NOT_FOUND for a model that `db` does not have.
  Status Validate(const ObjectDatabase& db) const;
  int TargetIndex() const;  // first object with role kTarget, or -1
};

// The table as a closed mesh in W (top slab and four legs).
TriangleMesh TableMesh(const TableSpec& table);

// Scene files (JSON, docs/scene-format.md). LoadScene checks the format name
// and version and the structure (DATA_LOSS with the file and field on error);
// model names are checked later by Scene::Validate against a database.
Status SaveScene(const Scene& scene, const std::string& path);
Result<Scene> LoadScene(const std::string& path);
std::string SceneToJson(const Scene& scene);
Result<Scene> SceneFromJson(const std::string& json, const std::string& what = "scene");

}  // namespace vantage
