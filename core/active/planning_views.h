#pragma once
// Planning viewpoints X_ρ (dissertation sec. 5.3.3, eq. 5.7): viewpoints in
// the upper hemisphere of a view sphere around the object, cameras looking at
// its centre; a movement graph joins each viewpoint to its nearest neighbours
// and Floyd–Warshall gives all-pairs path lengths. The cost of moving from x
// to x' and measuring there is
//   d(x, x') = gcd(x, x') + d0
// with gcd the great-circle path length on the unit sphere (radians; the
// dissertation's sphere has ρ = 1 m, so this is metres there) and d0 the
// measurement cost. Costs stay on the unit sphere when the radius is adapted
// to an object (Algorithm 1, line 9), so a policy does not depend on it.

#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/geometry/view_sphere.h"
#include "core/common/fields.h"

namespace vantage {

struct PlanningViewOptions {
  int num_viewpoints = 42;          // |X_ρ| (sec. 5.7.1)
  double min_elevation_rad = 0.2;   // lowest camera elevation above the table plane (≈ 11°)
  int neighbours = 6;               // k of the k-nearest-neighbour movement graph
  double measurement_cost = 1.0;    // d0 (eq. 5.7)
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, PlanningViewOptions>
void VisitFields(Io& io, S& o) {
  io(o.num_viewpoints);
  io(o.min_elevation_rad);
  io(o.neighbours);
  io(o.measurement_cost);
}
VANTAGE_FIELDS_COUNTED(PlanningViewOptions, 32);

class PlanningViews {
 public:
  static Result<PlanningViews> Create(const PlanningViewOptions& options = {});
  const PlanningViewOptions& options() const { return options_; }
  int size() const { return static_cast<int>(directions_W_.size()); }
  // Unit direction from the object centre to viewpoint i, world frame W (z up).
  const Vec3& direction_W(int i) const { return directions_W_[i]; }
  // Great-circle path length on the unit sphere along the movement graph.
  double PathLength(int i, int j) const { return paths_.cost[i][j]; }
  // d(i, j) = PathLength(i, j) + d0.
  double MoveCost(int i, int j) const { return paths_.cost[i][j] + options_.measurement_cost; }
  // Viewpoint whose direction is closest to dir_W (need not be unit length).
  int Nearest(const Vec3& dir_W) const;
  // Camera at centre_W + radius·direction_W(i) looking at centre_W, up = +z.
  Pose3 CameraPose(int i, const Vec3& centre_W, double radius_m) const;
  const AllPairsPaths& paths() const { return paths_; }

 private:
  PlanningViewOptions options_;
  std::vector<Vec3> directions_W_;
  AllPairsPaths paths_;
};

}  // namespace vantage
