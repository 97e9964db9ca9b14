#include "core/mesh/mesh.h"

#include <cmath>
#include <unordered_map>

namespace vantage {

Status TriangleMesh::Validate(const std::string& what) const {
  if (triangles.empty()) return InvalidArgument(what + ": mesh has no triangles");
  const int n = static_cast<int>(vertices_m.size());
  for (int i = 0; i < n; ++i) {
    if (!vertices_m[i].allFinite())
      return InvalidArgument(what + ": vertex " + std::to_string(i) + " is not finite (NaN or Inf)");
  }
  for (size_t t = 0; t < triangles.size(); ++t) {
    const Eigen::Vector3i& f = triangles[t];
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || f[k] >= n)
        return InvalidArgument(what + ": triangle " + std::to_string(t) + " refers to vertex " + std::to_string(f[k]) +
                               " of " + std::to_string(n));
  }
  return Status::Ok();
}

Aabb TriangleMesh::Bounds() const {
  Aabb b;
  for (const auto& v : vertices_m) {
    b.min_m = b.min_m.cwiseMin(v.cast<double>());
    b.max_m = b.max_m.cwiseMax(v.cast<double>());
  }
  return b;
}

double TriangleMesh::Volume() const {
  double six_v = 0;
  for (const auto& f : triangles) {
    const Eigen::Vector3d a = vertices_m[f[0]].cast<double>(), b = vertices_m[f[1]].cast<double>(),
                          c = vertices_m[f[2]].cast<double>();
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

bool TriangleMesh::IsClosed() const {
  if (triangles.empty()) return false;
  std::unordered_map<std::uint64_t, int> directed;
  directed.reserve(triangles.size() * 3);
  auto key = [](int a, int b) { return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b); };
  for (const auto& f : triangles)
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      if (a == b) return false;
      if (++directed[key(a, b)] > 1) return false;  // edge used twice the same way
    }
  for (const auto& [k, count] : directed) {
    const int a = static_cast<int>(k >> 32), b = static_cast<int>(k & 0xffffffffu);
    if (!directed.count(key(b, a))) return false;  // boundary edge
  }
  return true;
}

void TriangleMesh::Append(const TriangleMesh& other) { Append(other, Pose3::Identity()); }

void TriangleMesh::Append(const TriangleMesh& other, const Pose3& X) {
  const int offset = static_cast<int>(vertices_m.size());
  const Eigen::Isometry3f Xf = X.cast<float>();
  for (const auto& v : other.vertices_m) vertices_m.push_back(Xf * v);
  for (const auto& f : other.triangles) triangles.push_back(f.array() + offset);
  for (const auto& piece : other.convex_pieces_m) {
    std::vector<Eigen::Vector3f> moved;
    moved.reserve(piece.size());
    for (const auto& v : piece) moved.push_back(Xf * v);
    convex_pieces_m.push_back(std::move(moved));
  }
}

void TriangleMesh::Transform(const Pose3& X) {
  const Eigen::Isometry3f Xf = X.cast<float>();
  for (auto& v : vertices_m) v = Xf * v;
  for (auto& piece : convex_pieces_m)
    for (auto& v : piece) v = Xf * v;
}

void TriangleMesh::Scale(double factor) {
  const float s = static_cast<float>(factor);
  for (auto& v : vertices_m) v *= s;
  for (auto& piece : convex_pieces_m)
    for (auto& v : piece) v *= s;
}

Eigen::Vector3d TriangleMesh::VolumeCentroid() const {
  double six_v = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& f : triangles) {
    const Eigen::Vector3d a = vertices_m[f[0]].cast<double>(), b = vertices_m[f[1]].cast<double>(),
                          c = vertices_m[f[2]].cast<double>();
    const double v = a.dot(b.cross(c));
    six_v += v;
    sum += v * (a + b + c);
  }
  if (std::abs(six_v) > 1e-12) return sum / (4.0 * six_v);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : vertices_m) mean += v.cast<double>();
  return vertices_m.empty() ? mean : Eigen::Vector3d(mean / static_cast<double>(vertices_m.size()));
}

Eigen::Vector3d TriangleMesh::SurfaceCentroid() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double area = 0;
  for (const auto& f : triangles) {
    const Eigen::Vector3d a = vertices_m[f[0]].cast<double>(), b = vertices_m[f[1]].cast<double>(),
                          c = vertices_m[f[2]].cast<double>();
    const double w = 0.5 * (b - a).cross(c - a).norm();
    sum += w * (a + b + c) / 3.0;
    area += w;
  }
  return area > 0 ? Eigen::Vector3d(sum / area) : Bounds().center_m();
}

TriangleMesh TriangleMesh::Subdivided(int levels) const {
  TriangleMesh m = *this;
  for (int l = 0; l < levels; ++l) {
    std::unordered_map<std::uint64_t, int> midpoint;
    std::vector<Eigen::Vector3i> tris;
    tris.reserve(m.triangles.size() * 4);
    auto mid = [&](int a, int b) {
      const std::uint64_t k = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint32_t>(std::max(a, b));
      auto it = midpoint.find(k);
      if (it != midpoint.end()) return it->second;
      m.vertices_m.push_back(0.5f * (m.vertices_m[a] + m.vertices_m[b]));
      const int id = static_cast<int>(m.vertices_m.size()) - 1;
      midpoint.emplace(k, id);
      return id;
    };
    for (const auto& f : m.triangles) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      tris.emplace_back(f[0], ab, ca);
      tris.emplace_back(ab, f[1], bc);
      tris.emplace_back(ca, bc, f[2]);
      tris.emplace_back(ab, bc, ca);
    }
    m.triangles = std::move(tris);
  }
  return m;
}

double TriangleMesh::Diameter() const {
  if (vertices_m.size() > 4000) return Bounds().size_m().norm();
  double best = 0;
  for (size_t i = 0; i < vertices_m.size(); ++i)
    for (size_t j = i + 1; j < vertices_m.size(); ++j)
      best = std::max(best, static_cast<double>((vertices_m[i] - vertices_m[j]).squaredNorm()));
  return std::sqrt(best);
}

}  // namespace vantage

#include <algorithm>
#include <random>

#include "core/common/random.h"

namespace vantage {

SurfaceSamples SampleSurface(const TriangleMesh& mesh, int count, std::uint64_t seed) {
  SurfaceSamples out;
  if (mesh.triangles.empty() || count <= 0) return out;
  std::vector<double> cumulative;
  cumulative.reserve(mesh.triangles.size());
  double total = 0;
  for (const auto& f : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices_m[f[0]], b = mesh.vertices_m[f[1]], c = mesh.vertices_m[f[2]];
    total += 0.5 * (b - a).cross(c - a).norm();
    cumulative.push_back(total);
  }
  RandomEngine rng = MakeEngine(seed, 0x73757266ULL);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  out.points_m.reserve(count);
  out.normals.reserve(count);
  for (int i = 0; i < count; ++i) {
    const double r = u(rng) * total;
    const size_t t = std::min<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin(),
                                      mesh.triangles.size() - 1);
    const auto& f = mesh.triangles[t];
    const Eigen::Vector3f a = mesh.vertices_m[f[0]], b = mesh.vertices_m[f[1]], c = mesh.vertices_m[f[2]];
    double s = u(rng), w = u(rng);
    if (s + w > 1) s = 1 - s, w = 1 - w;
    out.points_m.push_back(a + static_cast<float>(s) * (b - a) + static_cast<float>(w) * (c - a));
    const Eigen::Vector3f n = (b - a).cross(c - a);
    out.normals.push_back(n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::UnitZ());
  }
  return out;
}

}  // namespace vantage
