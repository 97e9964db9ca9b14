#pragma once
// Triangle meshes in metres, in the object frame O. Triangles wind
// counter-clockwise seen from outside (outward normals).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"

namespace vantage {

struct Aabb {
  Eigen::Vector3d min_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max_m = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  Eigen::Vector3d size_m() const { return max_m - min_m; }
  Eigen::Vector3d center_m() const { return 0.5 * (min_m + max_m); }
  bool empty() const { return !(min_m.array() <= max_m.array()).all(); }
};

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices_m;  // vertex positions, metres
  std::vector<Eigen::Vector3i> triangles;   // vertex indices, CCW from outside
  // Optional decomposition into convex pieces (vertex clouds, object frame) for
  // physics. Empty: the convex hull of all vertices is used.
  std::vector<std::vector<Eigen::Vector3f>> convex_pieces_m;

  bool empty() const { return triangles.empty(); }
  // OK, or INVALID_ARGUMENT naming what is wrong (no triangles, a NaN/Inf
  // vertex, an index out of range, a degenerate index triple). `what` names
  // the mesh in the message (e.g. its file).
  Status Validate(const std::string& what = "mesh") const;

  Aabb Bounds() const;
  // Enclosed volume, m^3, by the divergence theorem (closed meshes only).
  double Volume() const;
  // Closed, consistently oriented 2-manifold: every directed edge (a, b) is
  // used exactly once and its reverse (b, a) exactly once.
  bool IsClosed() const;

  // Appends another mesh (and its convex pieces), optionally transformed.
  void Append(const TriangleMesh& other);
  void Append(const TriangleMesh& other, const Pose3& X_thisOther);
  void Transform(const Pose3& X_newOld);
  void Scale(double factor);
  // Centroid of the enclosed solid (divergence theorem; overlapping closed
  // parts count twice, as in the physics); the vertex mean when the mesh
  // encloses no volume.
  Eigen::Vector3d VolumeCentroid() const;
  // Centroid of the surface (area-weighted), metres.
  Eigen::Vector3d SurfaceCentroid() const;
  // Each triangle split into four at its edge midpoints, `levels` times
  // (shared midpoints, so a closed mesh stays closed). Convex pieces are kept.
  TriangleMesh Subdivided(int levels) const;
  // Largest distance between two vertices (diameter), metres; O(V^2) above 4k
  // vertices uses the AABB diagonal as an upper bound.
  double Diameter() const;
};

}  // namespace vantage

namespace vantage {

// Points on the surface of a mesh, uniform by area, with the outward normal
// of the triangle each came from. Deterministic for a seed.
struct SurfaceSamples {
  std::vector<Eigen::Vector3f> points_m;
  std::vector<Eigen::Vector3f> normals;
};
SurfaceSamples SampleSurface(const TriangleMesh& mesh, int count, std::uint64_t seed = 0);

}  // namespace vantage
