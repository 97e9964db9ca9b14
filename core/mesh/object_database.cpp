#include "core/mesh/object_database.h"

#include <algorithm>

namespace vantage {

const ObjectDatabase& ObjectDatabase::Builtin() {
  static const ObjectDatabase db = [] {
    ObjectDatabase d;
    for (ObjectModel& m : BuildBuiltinObjects()) {
      Status st = d.Add(std::move(m));
      (void)st;  // built-in models are checked by the tests
    }
    return d;
  }();
  return db;
}

Status ObjectDatabase::Add(ObjectModel model) {
  if (model.name.empty()) return InvalidArgument("object model has an empty name");
  if (Find(model.name)) return InvalidArgument("object model '" + model.name + "' is already in the database");
  VANTAGE_RETURN_IF_ERROR(model.mesh.Validate("model '" + model.name + "'"));
  if (!(model.mass_kg > 0)) return InvalidArgument("model '" + model.name + "': mass_kg must be > 0");
  models_.push_back(std::move(model));
  return Status::Ok();
}

const ObjectModel* ObjectDatabase::Find(std::string_view name) const {
  auto it = std::find_if(models_.begin(), models_.end(), [&](const ObjectModel& m) { return m.name == name; });
  return it == models_.end() ? nullptr : &*it;
}

Result<const ObjectModel*> ObjectDatabase::Get(std::string_view name) const {
  if (const ObjectModel* m = Find(name)) return m;
  std::string known;
  for (const auto& m : models_) known += (known.empty() ? "" : ", ") + m.name;
  return NotFound("no object model named '" + std::string(name) + "' (known: " + known + ")");
}

std::vector<std::string> ObjectDatabase::names() const {
  std::vector<std::string> out;
  for (const auto& m : models_) out.push_back(m.name);
  return out;
}

Pose3 PlaceOnGround(TriangleMesh& mesh) {
  const Aabb b = mesh.Bounds();
  const Eigen::Vector3d shift(-b.center_m().x(), -b.center_m().y(), -b.min_m.z());
  const Pose3 X_OM = MakePose(Mat3::Identity(), shift);
  mesh.Transform(X_OM);
  return X_OM;
}

}  // namespace vantage
