#include "core/recognition/radius_grid.h"

#include <algorithm>
#include <limits>

namespace vantage {
namespace {
constexpr double kMaxCells = 1 << 22;  // 4M cells: 16 MB of offsets at most
}  // namespace

RadiusGrid::RadiusGrid(const std::vector<Eigen::Vector3f>& points, float cell_m)
    : input_size_(static_cast<int>(points.size())) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(std::numeric_limits<float>::lowest());
  int finite = 0;
  for (const auto& p : points) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    ++finite;
  }
  if (finite == 0) return;
  cell_m_ = cell_m > 0 && std::isfinite(cell_m) ? cell_m : 0.01f;
  const Eigen::Vector3f extent = hi - lo;
  auto cells_for = [&](float cell) {
    double n = 1;
    for (int a = 0; a < 3; ++a) n *= std::floor(extent[a] / cell) + 1;
    return n;
  };
  while (cells_for(cell_m_) > kMaxCells) cell_m_ *= 2;
  inv_cell_ = 1.0f / cell_m_;
  origin_ = lo;
  for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int>(std::floor(extent[a] * inv_cell_)) + 1;

  // Counting sort of the points by cell (x fastest).
  const std::size_t cells = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
  std::vector<std::uint32_t> cell_of(points.size(), 0);
  cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    if (!p.allFinite()) continue;
    const std::size_t c = (static_cast<std::size_t>(CellCoord(p.z(), 2)) * dims_[1] + CellCoord(p.y(), 1)) * dims_[0] +
                          CellCoord(p.x(), 0);
    cell_of[i] = static_cast<std::uint32_t>(c);
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  points_.resize(finite);
  original_index_.resize(finite);
  std::vector<std::uint32_t> next(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const std::uint32_t slot = next[cell_of[i]]++;
    points_[slot] = points[i];
    original_index_[slot] = static_cast<int>(i);
  }
}

void RadiusGrid::SumWithin(const Eigen::Vector3f& q, float radius_m, Eigen::Vector3f* sum, int* count) const {
  Eigen::Vector3f s = Eigen::Vector3f::Zero();
  int n = 0;
  ForEachRunWithin(q, radius_m, [&](std::uint32_t i, float) { s += points_[i], ++n; });
  *sum = s;
  *count = n;
}

int RadiusGrid::Within(const Eigen::Vector3f& q, float radius_m, std::vector<int>* indices,
                       std::vector<float>* sq_distances, int max_results) const {
  indices->clear();
  if (sq_distances) sq_distances->clear();
  ForEachWithin(q, radius_m, [&](int i, float d2) {
    if (max_results > 0 && static_cast<int>(indices->size()) >= max_results) return;
    indices->push_back(i);
    if (sq_distances) sq_distances->push_back(d2);
  });
  return static_cast<int>(indices->size());
}

namespace {
// Union-find over indices with path halving.
struct DisjointSets {
  explicit DisjointSets(int n) : parent(n) {
    for (int i = 0; i < n; ++i) parent[i] = i;
  }
  int Find(int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  }
  void Union(int a, int b) {
    a = Find(a), b = Find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<int> parent;
};
}  // namespace

int RadiusGrid::Components(float radius_m, std::vector<int>* labels) const {
  labels->assign(input_size_, -1);
  const int n = size();
  if (n == 0) return 0;
  DisjointSets sets(n);  // over the slots of points_ (sorted by cell)
  const float r = std::isfinite(radius_m) && radius_m > 0 ? radius_m : 0.0f;
  const float r2 = r * r;
  // Cells this small hold only linked points.
  const bool cells_linked = cell_m_ * std::sqrt(3.0f) <= r;
  const int reach = static_cast<int>(std::ceil(r * inv_cell_));
  const auto cell_index = [&](const Eigen::Vector3f& p) {
    return (static_cast<std::size_t>(CellCoord(p.z(), 2)) * dims_[1] + CellCoord(p.y(), 1)) * dims_[0] + CellCoord(p.x(), 0);
  };
  // Links the points of cell runs [a0, a1) and [b0, b1); returns on the
  // first link when both runs are linked inside.
  const auto link = [&](std::uint32_t a0, std::uint32_t a1, std::uint32_t b0, std::uint32_t b1, bool first_is_enough) {
    for (std::uint32_t i = a0; i < a1; ++i) {
      for (std::uint32_t j = b0; j < b1; ++j) {
        if ((points_[i] - points_[j]).squaredNorm() > r2 || sets.Find(i) == sets.Find(j)) continue;
        sets.Union(i, j);
        if (first_is_enough) return;
      }
    }
  };
  for (std::uint32_t a0 = 0; a0 < static_cast<std::uint32_t>(n);) {
    const std::size_t c = cell_index(points_[a0]);
    const std::uint32_t a1 = cell_start_[c + 1];
    if (cells_linked) {
      for (std::uint32_t i = a0 + 1; i < a1; ++i) sets.Union(a0, i);
    } else {
      for (std::uint32_t i = a0; i < a1; ++i) link(i, i + 1, i + 1, a1, false);
    }
    const int cx = static_cast<int>(c % dims_[0]), cy = static_cast<int>((c / dims_[0]) % dims_[1]),
              cz = static_cast<int>(c / (static_cast<std::size_t>(dims_[0]) * dims_[1]));
    for (int dz = -reach; dz <= reach; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= dims_[2]) continue;
      for (int dy = -reach; dy <= reach; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= dims_[1]) continue;
        for (int dx = -reach; dx <= reach; ++dx) {
          const int x = cx + dx;
          if (x < 0 || x >= dims_[0]) continue;
          const std::size_t b = (static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0] + x;
          if (b <= c) continue;  // each pair of cells once
          const std::uint32_t b0 = cell_start_[b], b1 = cell_start_[b + 1];
          if (b0 == b1) continue;
          // The closest two points of the cells can be.
          const auto gap = [&](int d) { return std::max(0, std::abs(d) - 1) * cell_m_; };
          if (gap(dx) * gap(dx) + gap(dy) * gap(dy) + gap(dz) * gap(dz) > r2) continue;
          if (cells_linked && sets.Find(a0) == sets.Find(b0)) continue;
          link(a0, a1, b0, b1, cells_linked);
        }
      }
    }
    a0 = a1;
  }
  // Number the components by their first input point.
  std::vector<int> slot_of(input_size_, -1);
  for (int s = 0; s < n; ++s) slot_of[original_index_[s]] = s;
  std::vector<int> id_of_root(n, -1);
  int count = 0;
  for (int i = 0; i < input_size_; ++i) {
    if (slot_of[i] < 0) continue;
    const int root = sets.Find(slot_of[i]);
    if (id_of_root[root] < 0) id_of_root[root] = count++;
    (*labels)[i] = id_of_root[root];
  }
  return count;
}

}  // namespace vantage
