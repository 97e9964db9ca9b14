#pragma once
// Point-cloud templates (dissertation sec. 4.3): every model of a database
// seen by a simulated depth camera from the viewpoints of a view sphere of
// radius ρ around its centroid, the camera looking at the centroid.

#include <functional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/mesh/object_database.h"
#include "core/common/fields.h"

namespace vantage {

struct TemplateOptions {
  int num_viewpoints = 48;       // Γ, uniform on the sphere (sec. 4.3)
  double radius_m = 1.0;         // ρ
  PinholeCamera camera;          // 640x480, f = 525 px (Asus Xtion)
  int num_threads = 2;           // models rendered in parallel
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h);
// not num_threads, which does not change them.
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, TemplateOptions>
void VisitFields(Io& io, S& o) {
  io(o.num_viewpoints);
  io(o.radius_m);
  io(o.camera);
}
VANTAGE_FIELDS_COUNTED(TemplateOptions, 80);

struct TemplateView {
  int model_index = 0;
  int view_index = 0;
  Pose3 X_OT;                             // template camera T in the object frame O
  std::vector<Eigen::Vector3f> points_T;  // visible surface points in T, metres
};

// Called with (done, total) as work completes; may be empty.
using ProgressFn = std::function<void(int done, int total)>;

// Centre the camera looks at: the bounding-box centre of the model.
Vec3 TemplateCentre(const ObjectModel& model);

Result<std::vector<TemplateView>> RenderTemplates(const ObjectDatabase& db, const TemplateOptions& options,
                                                  const ProgressFn& progress = {});

}  // namespace vantage
