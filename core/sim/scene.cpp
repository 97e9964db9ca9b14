#include "core/sim/scene.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/mesh/primitives.h"

namespace vantage {
using nlohmann::json;

Status TableSpec::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(length_m)) return InvalidArgument("table.length_m must be > 0");
  if (!positive(width_m)) return InvalidArgument("table.width_m must be > 0");
  if (!positive(thickness_m)) return InvalidArgument("table.thickness_m must be > 0");
  if (!(std::isfinite(height_m) && height_m >= thickness_m)) return InvalidArgument("table.height_m must be >= thickness_m");
  return Status::Ok();
}

const char* ObjectRoleName(ObjectRole role) {
  switch (role) {
    case ObjectRole::kClutter: return "clutter";
    case ObjectRole::kTarget: return "target";
    case ObjectRole::kOccluder: return "occluder";
  }
  return "clutter";
}

Result<ObjectRole> ParseObjectRole(const std::string& name) {
  if (name == "clutter") return ObjectRole::kClutter;
  if (name == "target") return ObjectRole::kTarget;
  if (name == "occluder") return ObjectRole::kOccluder;
  return InvalidArgument("unknown object role '" + name + "' (use clutter, target or occluder)");
}

Status Scene::Validate(const ObjectDatabase& db) const {
  VANTAGE_RETURN_IF_ERROR(table.Validate());
  if (objects.empty()) return InvalidArgument("scene has no objects");
  for (size_t i = 0; i < objects.size(); ++i) {
    const std::string where = "scene.objects[" + std::to_string(i) + "]";
    if (!IsValidPose(objects[i].X_WO)) return InvalidArgument(where + ".X_WO is not a finite rigid transform");
    if (!db.Find(objects[i].model)) {
      auto r = db.Get(objects[i].model);
      return NotFound(where + ".model: " + r.status().message());
    }
  }
  return Status::Ok();
}

int Scene::TargetIndex() const {
  for (size_t i = 0; i < objects.size(); ++i)
    if (objects[i].role == ObjectRole::kTarget) return static_cast<int>(i);
  return -1;
}

TriangleMesh TableMesh(const TableSpec& t) {
  TriangleMesh table = mesh::Box({t.length_m, t.width_m, t.thickness_m});
  table.Transform(MakePose(Mat3::Identity(), Vec3(0, 0, -t.thickness_m / 2)));
  const double leg = 0.05, leg_h = t.height_m - t.thickness_m;
  if (leg_h > 0)
    for (int sx : {-1, 1})
      for (int sy : {-1, 1}) {
        TriangleMesh l = mesh::Box({leg, leg, leg_h});
        const Vec3 at(sx * (t.length_m / 2 - leg), sy * (t.width_m / 2 - leg), -t.thickness_m - leg_h / 2);
        table.Append(l, MakePose(Mat3::Identity(), at));
      }
  return table;
}

namespace {

json PoseToJson(const Pose3& X) {
  const auto q = WxyzFromQuat(Quat(X.linear()));
  const Vec3 p = X.translation();
  return {{"p_m", {p.x(), p.y(), p.z()}}, {"q_wxyz", {q[0], q[1], q[2], q[3]}}};
}

// Throws json exceptions on structural errors; caught by the caller.
Result<Pose3> PoseFromJson(const json& j, const std::string& where) {
  const auto p = j.at("p_m").get<std::vector<double>>();
  const auto q = j.at("q_wxyz").get<std::vector<double>>();
  if (p.size() != 3) return DataLoss(where + ".p_m must have 3 numbers");
  if (q.size() != 4) return DataLoss(where + ".q_wxyz must have 4 numbers");
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!std::isfinite(qn) || std::abs(qn - 1.0) > 1e-3)
    return DataLoss(where + ".q_wxyz must be a unit quaternion (norm " + std::to_string(qn) + ")");
  for (double v : p)
    if (!std::isfinite(v)) return DataLoss(where + ".p_m must be finite");
  return MakePose(QuatFromWxyz({q[0], q[1], q[2], q[3]}), Vec3(p[0], p[1], p[2]));
}

}  // namespace

std::string SceneToJson(const Scene& scene) {
  json j;
  j["format"] = "vantage.scene";
  j["version"] = Scene::kFormatVersion;
  j["seed"] = scene.seed;
  j["database"] = scene.database;
  j["frame"] = "W: origin at the table-top centre, +z up, metres";
  j["table"] = {{"length_m", scene.table.length_m},
                {"width_m", scene.table.width_m},
                {"thickness_m", scene.table.thickness_m},
                {"height_m", scene.table.height_m}};
  j["objects"] = json::array();
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& o = scene.objects[i];
    j["objects"].push_back({{"model", o.model},
                            {"role", ObjectRoleName(o.role)},
                            {"label", Scene::LabelOfObject(static_cast<int>(i))},
                            {"X_WO", PoseToJson(o.X_WO)}});
  }
  return j.dump(2);
}

Result<Scene> SceneFromJson(const std::string& text, const std::string& what) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    return DataLoss(what + " is not valid JSON: " + e.what());
  }
  try {
    if (!j.is_object() || j.value("format", "") != "vantage.scene")
      return DataLoss(what + ": not a vantage scene file (\"format\" must be \"vantage.scene\")");
    const int version = j.at("version").get<int>();
    if (version != Scene::kFormatVersion)
      return DataLoss(what + ": scene format version " + std::to_string(version) + " is not supported (this build reads " +
                      std::to_string(Scene::kFormatVersion) + ")");
    Scene s;
    s.seed = j.value("seed", std::uint64_t{0});
    s.database = j.value("database", std::string("builtin"));
    if (j.contains("table")) {
      const json& t = j["table"];
      s.table.length_m = t.value("length_m", s.table.length_m);
      s.table.width_m = t.value("width_m", s.table.width_m);
      s.table.thickness_m = t.value("thickness_m", s.table.thickness_m);
      s.table.height_m = t.value("height_m", s.table.height_m);
    }
    Status table_ok = s.table.Validate();
    if (!table_ok.ok()) return DataLoss(what + ": " + table_ok.message());
    const json& objects = j.at("objects");
    if (!objects.is_array()) return DataLoss(what + ": \"objects\" must be an array");
    for (size_t i = 0; i < objects.size(); ++i) {
      const std::string where = what + ": objects[" + std::to_string(i) + "]";
      SceneObject o;
      o.model = objects[i].at("model").get<std::string>();
      auto role = ParseObjectRole(objects[i].value("role", std::string("clutter")));
      if (!role.ok()) return DataLoss(where + ".role: " + role.status().message());
      o.role = *role;
      VANTAGE_ASSIGN_OR_RETURN(o.X_WO, PoseFromJson(objects[i].at("X_WO"), where + ".X_WO"));
      s.objects.push_back(std::move(o));
    }
    return s;
  } catch (const json::exception& e) {
    return DataLoss(what + ": missing or mistyped field: " + e.what());
  }
}

Status SaveScene(const Scene& scene, const std::string& path) {
  std::ofstream f(path);
  if (!f) return NotFound("cannot open '" + path + "' for writing");
  f << SceneToJson(scene) << '\n';
  return f.good() ? Status::Ok() : Internal("error while writing '" + path + "'");
}

Result<Scene> LoadScene(const std::string& path) {
  std::ifstream f(path);
  if (!f) return NotFound("scene file '" + path + "' does not exist or cannot be read");
  std::stringstream ss;
  ss << f.rdbuf();
  return SceneFromJson(ss.str(), "scene file '" + path + "'");
}

}  // namespace vantage
