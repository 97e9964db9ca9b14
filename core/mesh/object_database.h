#pragma once
// Object models and the database that holds them: user meshes imported from
// files, or the built-in procedural database of the dissertation's 21 training
// classes plus an impact wrench (sec. 4.3, Fig. 5.1; sec. 6.4).
//
// Object frame O of every model: +z up in the model's natural resting pose on
// a table, origin at the centre of the footprint (the bounding box centre in x
// and y, the lowest point in z = 0). Model frame M: the frame of the mesh file
// a model came from (its axes and origin, in metres after the import scale);
// O is M moved so that the rules above hold (no rotation: the file's +z is up).
// Built-in models have M = O. Poses in core are of O; X_MO converts.

#include <string>
#include <string_view>
#include <vector>

#include "core/common/status.h"
#include "core/mesh/mesh.h"

namespace vantage {

struct ObjectModel {
  std::string name;            // unique id, lower case ("watercan")
  std::string description;     // one line for `vantage objects list`
  TriangleMesh mesh;           // closed mesh, metres, object frame O
  Eigen::Vector3d stated_size_m = Eigen::Vector3d::Zero();  // documented x, y, z extents
  double mass_kg = 0.5;        // for physics
  bool symmetric_about_z = false;  // a body of revolution about +z (ADD-S applies)
  std::string source = "builtin";  // "builtin" or the file it came from
  Pose3 X_MO = Pose3::Identity();  // the object frame in the model (file) frame; X_CM = X_CO · X_MO⁻¹
};

class ObjectDatabase {
 public:
  // The procedural database, built once on first use (thread-safe).
  static const ObjectDatabase& Builtin();

  // Adds a model; INVALID_ARGUMENT for an empty name, a duplicate or a mesh
  // that fails TriangleMesh::Validate.
  Status Add(ObjectModel model);

  const ObjectModel* Find(std::string_view name) const;
  // NOT_FOUND naming the known models when there is no such model.
  Result<const ObjectModel*> Get(std::string_view name) const;
  const std::vector<ObjectModel>& models() const { return models_; }
  std::vector<std::string> names() const;
  int size() const { return static_cast<int>(models_.size()); }

 private:
  std::vector<ObjectModel> models_;
};

// Builds the built-in models (deterministic: the same meshes on every call).
// Defined in builtin_objects.cpp.
std::vector<ObjectModel> BuildBuiltinObjects();

// Moves a mesh into the object-frame convention above (footprint centre at
// the origin, lowest point at z = 0) and returns the move, X_OM (a pure
// translation): p_O = X_OM · p_M for every vertex p_M of the mesh as given.
Pose3 PlaceOnGround(TriangleMesh& mesh);

}  // namespace vantage
