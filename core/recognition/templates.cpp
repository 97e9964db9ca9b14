#include "core/recognition/templates.h"

#include <atomic>
#include <mutex>

#include "core/common/parallel.h"
#include "core/geometry/view_sphere.h"
#include "core/render/renderer.h"

namespace vantage {

Status TemplateOptions::Validate() const {
  if (num_viewpoints < 1 || num_viewpoints > 10000) return InvalidArgument("templates.num_viewpoints must be in 1..10000");
  if (!(radius_m > 0)) return InvalidArgument("templates.radius_m must be > 0");
  if (num_threads < 1) return InvalidArgument("templates.num_threads must be >= 1");
  return camera.Validate();
}

Vec3 TemplateCentre(const ObjectModel& model) { return model.mesh.Bounds().center_m(); }

Result<std::vector<TemplateView>> RenderTemplates(const ObjectDatabase& db, const TemplateOptions& options,
                                                  const ProgressFn& progress) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  ViewSphereOptions vs;
  vs.num_viewpoints = options.num_viewpoints;
  vs.radius_m = options.radius_m;
  VANTAGE_ASSIGN_OR_RETURN(ViewSphere sphere, ViewSphere::Create(vs));

  const int n_models = db.size();
  const int total = n_models * sphere.size();
  std::vector<TemplateView> out(total);
  Renderer renderer;
  std::vector<int> mesh_ids;
  for (const auto& m : db.models()) {
    VANTAGE_ASSIGN_OR_RETURN(int id, renderer.AddMesh(m.mesh));
    mesh_ids.push_back(id);
  }
  std::atomic<int> done{0};
  std::mutex status_mutex, progress_mutex;
  Status first_error;
  ParallelFor(n_models, options.num_threads, [&](int mi) {
    {
      std::lock_guard lock(status_mutex);
      if (!first_error.ok()) return;
    }
    auto scene = renderer.CreateScene();
    auto inst = scene->AddInstance(mesh_ids[mi], Pose3::Identity(), 1);
    if (!inst.ok()) {
      std::lock_guard lock(status_mutex);
      first_error = inst.status();
      return;
    }
    scene->Commit();
    const Pose3 X_OC0 = MakePose(Mat3::Identity(), TemplateCentre(db.models()[mi]));
    RenderOptions ro;
    ro.want_incidence = false;
    for (int v = 0; v < sphere.size(); ++v) {
      TemplateView& t = out[mi * sphere.size() + v];
      t.model_index = mi;
      t.view_index = v;
      t.X_OT = X_OC0 * sphere.viewpoint(v).X_OC;
      auto r = scene->Render(options.camera, t.X_OT, ro);
      if (!r.ok()) {
        std::lock_guard lock(status_mutex);
        first_error = r.status();
        return;
      }
      for (int y = 0; y < options.camera.height_px; ++y)
        for (int x = 0; x < options.camera.width_px; ++x) {
          const float z = r->depth.at(x, y);
          if (z > 0) t.points_T.push_back((options.camera.RayDirection(x, y) * z).cast<float>());
        }
      const int d = ++done;
      if (progress) {
        std::lock_guard lock(progress_mutex);
        progress(d, total);
      }
    }
  });
  if (!first_error.ok()) return first_error;
  return out;
}

}  // namespace vantage
