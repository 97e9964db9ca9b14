#include "core/recognition/radius_grid.h"

#include <algorithm>
#include <limits>

namespace vantage {
namespace {
constexpr double kMaxDenseCells = 1 << 22;  // 16 MB of offsets at most
constexpr double kMaxCells = 1 << 27;       // beyond this the cells grow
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

  const double cells = static_cast<double>(dims_[0]) * dims_[1] * dims_[2];
  // Dense while the offsets cost no more than a few times the points.
  sparse_ = cells > std::min(kMaxDenseCells, 16.0 * finite + 4096);
  points_.resize(finite);
  original_index_.resize(finite);
  if (sparse_) {
    // Sort the points by (cell, input index); keep the occupied cells only.
    std::vector<std::pair<std::uint64_t, std::uint32_t>> order;
    order.reserve(finite);
    for (std::size_t i = 0; i < points.size(); ++i)
      if (points[i].allFinite()) order.emplace_back(CellKey(points[i]), static_cast<std::uint32_t>(i));
    std::sort(order.begin(), order.end());
    for (std::size_t slot = 0; slot < order.size(); ++slot) {
      if (slot == 0 || order[slot].first != order[slot - 1].first) {
        cell_key_.push_back(order[slot].first);
        cell_start_.push_back(static_cast<std::uint32_t>(slot));
      }
      points_[slot] = points[order[slot].second];
      original_index_[slot] = static_cast<int>(order[slot].second);
    }
    cell_start_.push_back(static_cast<std::uint32_t>(finite));
    return;
  }
  // Dense: a counting sort of the points by cell (x fastest).
  std::vector<std::uint32_t> cell_of(points.size(), 0);
  cell_start_.assign(static_cast<std::size_t>(cells) + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const std::uint64_t c = CellKey(points[i]);
    cell_of[i] = static_cast<std::uint32_t>(c);
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c + 1 < cell_start_.size(); ++c) cell_start_[c + 1] += cell_start_[c];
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
  // Calls visit(x, linear index, first slot, end slot) for the occupied
  // cells x_lo..x_hi of a row. Sparse grids find the row's first cell from
  // *cursor, which only moves forward: for a fixed offset (dz, dy) the first
  // key wanted grows with the current cell.
  const auto for_each_cell_in_row = [&](std::uint64_t row, int x_lo, int x_hi, std::size_t* cursor, auto&& visit) {
    if (!sparse_) {
      for (int x = x_lo; x <= x_hi; ++x)
        if (cell_start_[row + x] != cell_start_[row + x + 1])
          visit(x, row + x, cell_start_[row + x], cell_start_[row + x + 1]);
      return;
    }
    std::size_t k = *cursor;
    while (k < cell_key_.size() && cell_key_[k] < row + x_lo) ++k;
    *cursor = k;
    for (; k < cell_key_.size() && cell_key_[k] <= row + x_hi; ++k)
      visit(static_cast<int>(cell_key_[k] - row), cell_key_[k], cell_start_[k], cell_start_[k + 1]);
  };
  std::vector<std::size_t> cursors((reach + 1) * (2 * reach + 1), 0);  // per (dz, dy)
  std::size_t occupied = 0;  // the ordinal of the current cell among the occupied ones (sparse)
  for (std::uint32_t a0 = 0; a0 < static_cast<std::uint32_t>(n); ++occupied) {
    const std::uint64_t c = sparse_ ? cell_key_[occupied] : CellKey(points_[a0]);
    const std::uint32_t a1 = sparse_ ? cell_start_[occupied + 1] : cell_start_[c + 1];
    if (cells_linked) {
      for (std::uint32_t i = a0 + 1; i < a1; ++i) sets.Union(a0, i);
    } else {
      for (std::uint32_t i = a0; i < a1; ++i) link(i, i + 1, i + 1, a1, false);
    }
    const int cx = static_cast<int>(c % dims_[0]), cy = static_cast<int>((c / dims_[0]) % dims_[1]),
              cz = static_cast<int>(c / (static_cast<std::uint64_t>(dims_[0]) * dims_[1]));
    const auto gap = [&](int d) { return std::max(0, std::abs(d) - 1) * cell_m_; };  // closest two points can be
    // Only cells after this one (each pair of cells once): rows below or
    // behind it hold none.
    for (int dz = 0; dz <= reach; ++dz) {
      const int z = cz + dz;
      if (z >= dims_[2]) break;
      for (int dy = dz == 0 ? 0 : -reach; dy <= reach; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= dims_[1]) continue;
        if (gap(dy) * gap(dy) + gap(dz) * gap(dz) > r2) continue;
        const std::uint64_t row = (static_cast<std::uint64_t>(z) * dims_[1] + y) * dims_[0];
        const int x_lo = dz == 0 && dy == 0 ? cx + 1 : std::max(0, cx - reach);
        for_each_cell_in_row(row, x_lo, std::min(dims_[0] - 1, cx + reach),
                             &cursors[dz * (2 * reach + 1) + dy + reach],
                             [&](int x, std::uint64_t b, std::uint32_t b0, std::uint32_t b1) {
                               const int dx = x - cx;
                               if (gap(dx) * gap(dx) + gap(dy) * gap(dy) + gap(dz) * gap(dz) > r2) return;
                               if (cells_linked && sets.Find(a0) == sets.Find(b0)) return;
                               link(a0, a1, b0, b1, cells_linked);
                             });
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
