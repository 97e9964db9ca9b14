#include "core/sim/scene_renderer.h"

#include <cmath>

namespace vantage {

Result<std::unique_ptr<SceneRenderer>> SceneRenderer::Create(const Scene& scene, const ObjectDatabase& db) {
  VANTAGE_RETURN_IF_ERROR(scene.Validate(db));
  std::unique_ptr<SceneRenderer> r(new SceneRenderer());
  r->scene_spec_ = scene;
  r->renderer_ = std::make_unique<Renderer>();
  r->scene_ = r->renderer_->CreateScene();
  VANTAGE_ASSIGN_OR_RETURN(int table_mesh, r->renderer_->AddMesh(TableMesh(scene.table)));
  VANTAGE_RETURN_IF_ERROR(r->scene_->AddInstance(table_mesh, Pose3::Identity(), Scene::kTableLabel).status());
  std::map<std::string, int> mesh_of_model;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    auto it = mesh_of_model.find(o.model);
    if (it == mesh_of_model.end()) {
      VANTAGE_ASSIGN_OR_RETURN(int id, r->renderer_->AddMesh(db.Find(o.model)->mesh));
      it = mesh_of_model.emplace(o.model, id).first;
    }
    VANTAGE_ASSIGN_OR_RETURN(int inst, r->scene_->AddInstance(it->second, o.X_WO, Scene::LabelOfObject(static_cast<int>(i))));
    r->instance_of_object_.push_back(inst);
  }
  r->scene_->Commit();
  return r;
}

Result<RenderOutput> SceneRenderer::Render(const PinholeCamera& camera, const Pose3& X_WC, const RenderOptions& options,
                                           const NoiseOptions& noise, std::uint64_t noise_seed) const {
  VANTAGE_ASSIGN_OR_RETURN(RenderOutput out, scene_->Render(camera, X_WC, options));
  if (noise.kind != NoiseKind::kNone || noise.max_incidence_rad < 1.5707963267948966)
    VANTAGE_RETURN_IF_ERROR(ApplyDepthNoise(out, camera, noise, noise_seed));
  return out;
}

Status SceneRenderer::SetObjectPose(int i, const Pose3& X_WO) {
  if (i < 0 || i >= static_cast<int>(instance_of_object_.size()))
    return NotFound("scene has no object " + std::to_string(i));
  VANTAGE_RETURN_IF_ERROR(scene_->SetPose(instance_of_object_[i], X_WO));
  scene_spec_.objects[i].X_WO = X_WO;
  scene_->Commit();
  return Status::Ok();
}

Status SceneRenderer::SetObjectVisible(int i, bool visible) {
  if (i < 0 || i >= static_cast<int>(instance_of_object_.size()))
    return NotFound("scene has no object " + std::to_string(i));
  VANTAGE_RETURN_IF_ERROR(scene_->SetVisible(instance_of_object_[i], visible));
  scene_->Commit();
  return Status::Ok();
}

Pose3 CameraLookingAt(const Vec3& target_W, double distance_m, double azimuth_rad, double elevation_rad) {
  const Vec3 dir(std::cos(elevation_rad) * std::cos(azimuth_rad), std::cos(elevation_rad) * std::sin(azimuth_rad),
                 std::sin(elevation_rad));
  return LookAt(target_W + distance_m * dir, target_W, Vec3::UnitZ());
}

}  // namespace vantage
