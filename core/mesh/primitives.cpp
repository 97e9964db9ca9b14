#include "core/mesh/primitives.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace vantage::mesh {
namespace {

constexpr double kPi = std::numbers::pi;

void AddQuad(TriangleMesh& m, int a, int b, int c, int d) {
  m.triangles.emplace_back(a, b, c);
  m.triangles.emplace_back(a, c, d);
}

void HullPieceFromVertices(TriangleMesh& m) { m.convex_pieces_m = {m.vertices_m}; }

// One convex physics piece per segment of a swept tube: the vertices of two
// consecutive rings (vertex indices into m).
void AddSegmentPieces(TriangleMesh& m, const std::vector<std::vector<int>>& rings) {
  for (size_t i = 0; i + 1 < rings.size(); ++i) {
    std::vector<Eigen::Vector3f> piece;
    for (size_t k : {i, i + 1})
      for (int idx : rings[k]) piece.push_back(m.vertices_m[idx]);
    m.convex_pieces_m.push_back(std::move(piece));
  }
}

}  // namespace

void OrientOutward(TriangleMesh& mesh) {
  if (mesh.Volume() < 0)
    for (auto& f : mesh.triangles) std::swap(f[1], f[2]);
}

TriangleMesh Box(const Eigen::Vector3d& size_m) {
  TriangleMesh m;
  const Eigen::Vector3f h = (0.5 * size_m).cast<float>();
  for (int i = 0; i < 8; ++i)
    m.vertices_m.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  // Faces as quads (CCW from outside).
  AddQuad(m, 0, 2, 3, 1);  // -z
  AddQuad(m, 4, 5, 7, 6);  // +z
  AddQuad(m, 0, 1, 5, 4);  // -y
  AddQuad(m, 2, 6, 7, 3);  // +y
  AddQuad(m, 0, 4, 6, 2);  // -x
  AddQuad(m, 1, 3, 7, 5);  // +x
  OrientOutward(m);
  HullPieceFromVertices(m);
  return m;
}

TriangleMesh Revolve(const std::vector<Eigen::Vector2d>& profile, int segments) {
  TriangleMesh m;
  const int n = static_cast<int>(profile.size());
  if (n < 2 || segments < 3) return m;
  const bool poles = profile.front().x() <= 1e-12 && profile.back().x() <= 1e-12;
  // Vertex index of profile point i at angle step s; pole points have one vertex.
  std::vector<int> first(n);
  for (int i = 0; i < n; ++i) {
    first[i] = static_cast<int>(m.vertices_m.size());
    const bool on_axis = poles && (i == 0 || i == n - 1);
    const int count = on_axis ? 1 : segments;
    for (int s = 0; s < count; ++s) {
      const double a = 2 * kPi * s / segments;
      const double r = on_axis ? 0.0 : profile[i].x();
      m.vertices_m.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)),
                                static_cast<float>(profile[i].y()));
    }
  }
  auto vid = [&](int i, int s) {
    const bool on_axis = poles && (i == 0 || i == n - 1);
    return on_axis ? first[i] : first[i] + (s % segments);
  };
  const int rows = poles ? n - 1 : n;  // a ring profile also joins last to first
  for (int i = 0; i < rows; ++i) {
    const int j = (i + 1) % n;
    for (int s = 0; s < segments; ++s) {
      const int a = vid(i, s), b = vid(i, s + 1), c = vid(j, s + 1), d = vid(j, s);
      if (a == b) {
        m.triangles.emplace_back(a, c, d);
      } else if (c == d) {
        m.triangles.emplace_back(a, b, c);
      } else {
        AddQuad(m, a, b, c, d);
      }
    }
  }
  OrientOutward(m);
  HullPieceFromVertices(m);
  return m;
}

TriangleMesh Cylinder(double r, double h, int segments) { return Frustum(r, r, h, segments); }

TriangleMesh Frustum(double r0, double r1, double h, int segments) {
  return Revolve({{0, 0}, {r0, 0}, {r1, h}, {0, h}}, segments);
}

TriangleMesh Sphere(double radius, int rings, int segments) {
  std::vector<Eigen::Vector2d> profile;
  for (int i = 0; i <= rings; ++i) {
    const double a = -kPi / 2 + kPi * i / rings;
    profile.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  profile.front().x() = 0;
  profile.back().x() = 0;
  return Revolve(profile, segments);
}

TriangleMesh Tube(const std::vector<Eigen::Vector3d>& path, double radius, int segments) {
  TriangleMesh m;
  const int n = static_cast<int>(path.size());
  if (n < 2 || segments < 3) return m;
  // Tangents (averaged at inner points) and rotation-minimising frames.
  std::vector<Eigen::Vector3d> tangent(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d prev = path[std::max(i - 1, 0)], next = path[std::min(i + 1, n - 1)];
    tangent[i] = (next - prev).normalized();
  }
  Eigen::Vector3d normal = tangent[0].unitOrthogonal();
  std::vector<std::vector<int>> ring(n);
  for (int i = 0; i < n; ++i) {
    if (i > 0) {  // parallel transport of the normal
      normal = (normal - normal.dot(tangent[i]) * tangent[i]).normalized();
    }
    const Eigen::Vector3d binormal = tangent[i].cross(normal);
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * kPi * s / segments;
      const Eigen::Vector3d offset = radius * (std::cos(a) * normal + std::sin(a) * binormal);
      ring[i].push_back(static_cast<int>(m.vertices_m.size()));
      m.vertices_m.push_back((path[i] + offset).cast<float>());
    }
  }
  for (int i = 0; i + 1 < n; ++i)
    for (int s = 0; s < segments; ++s)
      AddQuad(m, ring[i][s], ring[i][(s + 1) % segments], ring[i + 1][(s + 1) % segments], ring[i + 1][s]);
  // Caps: a fan around a centre vertex at each end.
  for (int end : {0, n - 1}) {
    const int c = static_cast<int>(m.vertices_m.size());
    m.vertices_m.push_back(path[end].cast<float>());
    for (int s = 0; s < segments; ++s) {
      if (end == 0)
        m.triangles.emplace_back(c, ring[end][(s + 1) % segments], ring[end][s]);
      else
        m.triangles.emplace_back(c, ring[end][s], ring[end][(s + 1) % segments]);
    }
  }
  OrientOutward(m);
  AddSegmentPieces(m, ring);
  return m;
}

TriangleMesh ArcTube(double arc_radius, double tube_radius, double a0, double a1, int steps, int segments) {
  std::vector<Eigen::Vector3d> path;
  for (int i = 0; i <= steps; ++i) {
    const double a = a0 + (a1 - a0) * i / steps;
    path.emplace_back(arc_radius * std::cos(a), 0.0, arc_radius * std::sin(a));
  }
  return Tube(path, tube_radius, segments);
}

TriangleMesh Prism(const std::vector<Eigen::Vector2d>& polygon, double height) {
  return Loft(polygon, polygon, height);  // a loft whose top equals its bottom
}

TriangleMesh Loft(const std::vector<Eigen::Vector2d>& bottom, const std::vector<Eigen::Vector2d>& top, double height) {
  TriangleMesh m;
  const int n = static_cast<int>(bottom.size());
  if (n < 3 || static_cast<int>(top.size()) != n) return m;
  for (const auto& p : bottom) m.vertices_m.emplace_back(p.x(), p.y(), 0.0f);
  for (const auto& p : top) m.vertices_m.emplace_back(p.x(), p.y(), static_cast<float>(height));
  for (int i = 1; i + 1 < n; ++i) {
    m.triangles.emplace_back(0, i + 1, i);          // bottom, facing -z
    m.triangles.emplace_back(n, n + i, n + i + 1);  // top, facing +z
  }
  for (int i = 0; i < n; ++i) AddQuad(m, i, (i + 1) % n, n + (i + 1) % n, n + i);
  OrientOutward(m);
  HullPieceFromVertices(m);
  return m;
}

TriangleMesh HollowTube(const std::vector<Eigen::Vector3d>& path, double outer_radius, double inner_radius,
                        int segments) {
  TriangleMesh m;
  const int n = static_cast<int>(path.size());
  if (n < 2 || segments < 3 || !(outer_radius > inner_radius) || !(inner_radius > 0)) return m;
  std::vector<Eigen::Vector3d> tangent(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d prev = path[std::max(i - 1, 0)], next = path[std::min(i + 1, n - 1)];
    tangent[i] = (next - prev).normalized();
  }
  Eigen::Vector3d normal = tangent[0].unitOrthogonal();
  std::vector<std::vector<int>> outer(n), inner(n);
  for (int i = 0; i < n; ++i) {
    if (i > 0) normal = (normal - normal.dot(tangent[i]) * tangent[i]).normalized();
    const Eigen::Vector3d binormal = tangent[i].cross(normal);
    for (int s = 0; s < segments; ++s) {
      const double a = 2 * kPi * s / segments;
      const Eigen::Vector3d dir = std::cos(a) * normal + std::sin(a) * binormal;
      outer[i].push_back(static_cast<int>(m.vertices_m.size()));
      m.vertices_m.push_back((path[i] + outer_radius * dir).cast<float>());
      inner[i].push_back(static_cast<int>(m.vertices_m.size()));
      m.vertices_m.push_back((path[i] + inner_radius * dir).cast<float>());
    }
  }
  for (int i = 0; i + 1 < n; ++i)
    for (int s = 0; s < segments; ++s) {
      const int t = (s + 1) % segments;
      AddQuad(m, outer[i][s], outer[i][t], outer[i + 1][t], outer[i + 1][s]);
      AddQuad(m, inner[i][s], inner[i + 1][s], inner[i + 1][t], inner[i][t]);  // facing the bore
    }
  // Ring-shaped end faces.
  for (int s = 0; s < segments; ++s) {
    const int t = (s + 1) % segments;
    AddQuad(m, outer[0][t], outer[0][s], inner[0][s], inner[0][t]);
    AddQuad(m, outer[n - 1][s], outer[n - 1][t], inner[n - 1][t], inner[n - 1][s]);
  }
  OrientOutward(m);
  AddSegmentPieces(m, outer);
  return m;
}

TriangleMesh GridBox(const Eigen::Vector3d& size, const Eigen::Vector3i& divisions) {
  TriangleMesh m;
  const Eigen::Vector3i d = divisions.cwiseMax(1);
  // One vertex per surface lattice point (i, j, k), 0 <= i <= d.x() etc.
  std::vector<int> index((d.x() + 1) * (d.y() + 1) * (d.z() + 1), -1);
  auto vid = [&](const Eigen::Vector3i& q) {
    int& id = index[(q.z() * (d.y() + 1) + q.y()) * (d.x() + 1) + q.x()];
    if (id < 0) {
      id = static_cast<int>(m.vertices_m.size());
      const Eigen::Vector3d p = size.cwiseProduct(q.cast<double>().cwiseQuotient(d.cast<double>())) - 0.5 * size;
      m.vertices_m.push_back(p.cast<float>());
    }
    return id;
  };
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;  // u x v = axis
    for (int side = 0; side < 2; ++side) {
      for (int i = 0; i < d[u]; ++i)
        for (int j = 0; j < d[v]; ++j) {
          Eigen::Vector3i q[4];
          const int du[4] = {0, 1, 1, 0}, dv[4] = {0, 0, 1, 1};
          for (int c = 0; c < 4; ++c) {
            q[c][axis] = side ? d[axis] : 0;
            q[c][u] = i + du[c];
            q[c][v] = j + dv[c];
          }
          // CCW seen from +axis; reversed on the -axis side.
          if (side)
            AddQuad(m, vid(q[0]), vid(q[1]), vid(q[2]), vid(q[3]));
          else
            AddQuad(m, vid(q[0]), vid(q[3]), vid(q[2]), vid(q[1]));
        }
    }
  }
  OrientOutward(m);
  const Eigen::Vector3f h = (0.5 * size).cast<float>();
  std::vector<Eigen::Vector3f> corners;
  for (int i = 0; i < 8; ++i)
    corners.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  m.convex_pieces_m = {corners};
  return m;
}

}  // namespace vantage::mesh
