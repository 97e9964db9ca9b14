#include "core/sim/convex_hull.h"

#include <LinearMath/btConvexHullComputer.h>

#include <cmath>
#include <utility>

namespace vantage {

Result<TriangleMesh> ConvexHullMesh(const std::vector<Eigen::Vector3f>& points_m) {
  if (points_m.size() < 4) return InvalidArgument("convex hull: needs at least 4 points");
  std::vector<btScalar> coords;
  coords.reserve(points_m.size() * 3);
  for (const auto& p : points_m) {
    if (!p.allFinite()) return InvalidArgument("convex hull: a point is not finite");
    coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  }
  btConvexHullComputer hull;
  hull.compute(coords.data(), 3 * sizeof(btScalar), static_cast<int>(points_m.size()), 0, 0);
  if (hull.faces.size() < 4) return InvalidArgument("convex hull: the points span no volume");
  TriangleMesh mesh;
  for (int i = 0; i < hull.vertices.size(); ++i) {
    const btVector3& v = hull.vertices[i];
    mesh.vertices_m.emplace_back(v.x(), v.y(), v.z());
  }
  // Each face is a loop of edges; fan it into triangles (outward, CCW).
  for (int f = 0; f < hull.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &hull.edges[hull.faces[f]];
    const int a = first->getSourceVertex();
    const btConvexHullComputer::Edge* e = first->getNextEdgeOfFace();
    for (int guard = 0; e->getTargetVertex() != a && guard < 1000; ++guard) {
      mesh.triangles.emplace_back(a, e->getSourceVertex(), e->getTargetVertex());
      e = e->getNextEdgeOfFace();
    }
  }
  mesh.convex_pieces_m = {mesh.vertices_m};
  if (mesh.Volume() < 0)  // the faces came clockwise: turn them outwards
    for (auto& t : mesh.triangles) std::swap(t.y(), t.z());
  if (!(mesh.Volume() > 1e-12)) return InvalidArgument("convex hull: the points span no volume");
  return mesh;
}

}  // namespace vantage
