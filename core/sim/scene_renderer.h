#pragma once
// Renders a Scene: uploads the table and every model the scene uses once, and
// keeps one render instance per scene object (labels as in scene.h), so a
// caller can move objects (SetObjectPose) and render again cheaply.

#include <map>
#include <memory>
#include <string>

#include "core/common/status.h"
#include "core/mesh/object_database.h"
#include "core/render/noise.h"
#include "core/render/renderer.h"
#include "core/sim/scene.h"

namespace vantage {

class SceneRenderer {
 public:
  static Result<std::unique_ptr<SceneRenderer>> Create(const Scene& scene, const ObjectDatabase& db);

  // Noise-free render, then the noise model with `noise_seed`.
  Result<RenderOutput> Render(const PinholeCamera& camera, const Pose3& X_WC, const RenderOptions& options = {},
                              const NoiseOptions& noise = {}, std::uint64_t noise_seed = 0) const;
  Status SetObjectPose(int object_index, const Pose3& X_WO);
  Status SetObjectVisible(int object_index, bool visible);

  Renderer& renderer() { return *renderer_; }
  RenderScene& render_scene() { return *scene_; }
  const Scene& scene() const { return scene_spec_; }

 private:
  SceneRenderer() = default;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<RenderScene> scene_;
  Scene scene_spec_;
  std::vector<int> instance_of_object_;
};

// A camera pose looking at `target_W` from a viewpoint at `distance_m`,
// `azimuth_rad` about +z (from +x) and `elevation_rad` above the table plane.
Pose3 CameraLookingAt(const Vec3& target_W, double distance_m, double azimuth_rad, double elevation_rad);

}  // namespace vantage
