#pragma once
// Closed primitive solids for building procedural objects. Every function
// returns a closed, outward-oriented mesh in metres together with its convex
// pieces for physics (see TriangleMesh::convex_pieces_m).

#include <Eigen/Core>
#include <vector>

#include "core/mesh/mesh.h"

namespace vantage::mesh {

// Axis-aligned box of the given full extents, centred at the origin.
TriangleMesh Box(const Eigen::Vector3d& size_m);

// Solid of revolution about +z. `profile_rz` is a polyline of (radius, z)
// points. If it starts and ends on the axis (r = 0) the solid is closed by the
// poles; otherwise it is treated as a closed loop (a ring, e.g. a pipe wall).
// A profile may go up the outside and back down the inside to make a cavity
// (a cup). The physics piece is the convex hull of the solid.
TriangleMesh Revolve(const std::vector<Eigen::Vector2d>& profile_rz, int segments = 32);

// Cylinder of radius r from z = 0 to z = height.
TriangleMesh Cylinder(double radius_m, double height_m, int segments = 32);
// Truncated cone: radius r0 at z = 0, r1 at z = height.
TriangleMesh Frustum(double r0_m, double r1_m, double height_m, int segments = 32);
// Sphere centred at the origin.
TriangleMesh Sphere(double radius_m, int rings = 12, int segments = 24);

// A capped tube of constant radius swept along a polyline (>= 2 points) with
// rotation-minimising frames: handles, spouts, hoses, bent bars. Each segment
// of the polyline becomes one convex physics piece.
TriangleMesh Tube(const std::vector<Eigen::Vector3d>& path_m, double radius_m, int segments = 16);

// A tube along a circular arc in the xz-plane, centred at the origin, from
// angle a0 to a1 (radians, measured from +x towards +z): a handle loop.
TriangleMesh ArcTube(double arc_radius_m, double tube_radius_m, double a0_rad, double a1_rad, int steps = 12,
                     int segments = 12);

// A convex polygon (CCW in the xy-plane) extruded from z = 0 to z = height.
TriangleMesh Prism(const std::vector<Eigen::Vector2d>& polygon_xy, double height_m);

// Two convex polygons (CCW in the xy-plane, the same number of vertices >= 3)
// joined vertex by vertex: `bottom_xy` at z = 0, `top_xy` at z = height. A
// tapered prism: wedges, tapering handles, bristle blocks, squashed tubes.
// The physics piece is the convex hull of both polygons.
TriangleMesh Loft(const std::vector<Eigen::Vector2d>& bottom_xy, const std::vector<Eigen::Vector2d>& top_xy,
                  double height_m);

// A hollow tube (annular cross-section, outer radius > inner radius) swept
// along a polyline (>= 2 points) like Tube, with flat ring-shaped end faces:
// pipes. Each segment of the polyline becomes one convex physics piece (the
// hull of its outer rings).
TriangleMesh HollowTube(const std::vector<Eigen::Vector3d>& path_m, double outer_radius_m, double inner_radius_m,
                        int segments = 24);

// A box like Box whose faces are split into a grid of divisions.x() x
// divisions.y() x divisions.z() cells (each >= 1): the same solid with more,
// smaller triangles (large flat objects). The physics piece is the 8 corners.
TriangleMesh GridBox(const Eigen::Vector3d& size_m, const Eigen::Vector3i& divisions);

// Flips every triangle if the signed volume is negative.
void OrientOutward(TriangleMesh& mesh);

}  // namespace vantage::mesh
