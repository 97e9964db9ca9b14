#include "core/active/planning_views.h"

#include <cmath>
#include <limits>

namespace vantage {

Status PlanningViewOptions::Validate() const {
  if (num_viewpoints < 2) return InvalidArgument("planning.num_viewpoints must be >= 2");
  if (!(min_elevation_rad >= 0 && min_elevation_rad < 1.5)) return InvalidArgument("planning.min_elevation_rad must be in [0, 1.5)");
  if (neighbours < 1 || neighbours >= num_viewpoints) return InvalidArgument("planning.neighbours must be in [1, num_viewpoints)");
  if (!(measurement_cost > 0) || !std::isfinite(measurement_cost))
    return InvalidArgument("planning.measurement_cost (d0) must be > 0");
  return Status::Ok();
}

Result<PlanningViews> PlanningViews::Create(const PlanningViewOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  ViewSphereOptions sphere;
  sphere.num_viewpoints = options.num_viewpoints;
  sphere.radius_m = 1.0;
  sphere.upper_hemisphere = true;
  sphere.min_elevation_rad = options.min_elevation_rad;
  sphere.neighbours = options.neighbours;
  VANTAGE_ASSIGN_OR_RETURN(ViewSphere vs, ViewSphere::Create(sphere));
  if (!IsConnected(vs.adjacency())) return Internal("planning views: the movement graph is not connected");
  PlanningViews out;
  out.options_ = options;
  for (const auto& v : vs.viewpoints()) out.directions_W_.push_back(v.direction_O);
  out.paths_ = FloydWarshall(vs.adjacency());
  return out;
}

int PlanningViews::Nearest(const Vec3& dir_W) const {
  const Vec3 d = dir_W.normalized();
  int best = 0;
  double best_dot = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < size(); ++i) {
    const double dot = d.dot(directions_W_[i]);
    if (dot > best_dot) best_dot = dot, best = i;
  }
  return best;
}

Pose3 PlanningViews::CameraPose(int i, const Vec3& centre_W, double radius_m) const {
  return LookAt(centre_W + radius_m * directions_W_[i], centre_W, Vec3::UnitZ());
}

}  // namespace vantage
