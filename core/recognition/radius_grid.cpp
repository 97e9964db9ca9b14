#include "core/recognition/radius_grid.h"

#include <algorithm>
#include <limits>

namespace vantage {
namespace {
constexpr double kMaxCells = 1 << 22;  // 4M cells: 16 MB of offsets at most
}  // namespace

RadiusGrid::RadiusGrid(const std::vector<Eigen::Vector3f>& points, float cell_m) {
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

}  // namespace vantage
