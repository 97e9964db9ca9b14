#pragma once
// Fixed-radius neighbour search in 3D on a uniform grid.
//
// Points are bucketed by cell (compressed rows: one contiguous run of points
// per cell), so a query visits the few cells that overlap the query's cube
// and tests contiguous memory. Small grids are dense (an offset per cell);
// a grid over a large box (a whole tabletop at 7 mm) keeps only its occupied
// cells, sorted, and finds a row's run by binary search, so that building it
// costs the points, not the box. For the radius searches of smoothing, normals
// and SHOT on an object-sized cloud (a few thousand points, radii of a few
// centimetres) this is several times faster than a k-d tree, which pays per
// result for its bookkeeping. Exact: every point within the radius is found,
// none beyond it. Built once, then safe to query from many threads.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace vantage {

class RadiusGrid {
 public:
  // cell_m: the grid spacing, best about half the most used query radius.
  // It grows only if the cloud's bounding box would need more than 2^27
  // cells (where a large query would visit too many rows).
  // Non-finite points are ignored (they are never returned).
  RadiusGrid(const std::vector<Eigen::Vector3f>& points, float cell_m);

  // Calls visit(index into the input, squared distance) for every point
  // within radius_m of q (distance <= radius_m), in no particular order.
  template <typename Visit>
  void ForEachWithin(const Eigen::Vector3f& q, float radius_m, Visit&& visit) const;

  // The sum of the points within radius_m of q and their number, in the
  // order ForEachWithin visits them (so the same float sum), without going
  // back to the input array.
  void SumWithin(const Eigen::Vector3f& q, float radius_m, Eigen::Vector3f* sum, int* count) const;

  // The indices and squared distances of the points within radius_m of q,
  // unsorted; at most max_results of them (0 = all). Returns their number.
  int Within(const Eigen::Vector3f& q, float radius_m, std::vector<int>* indices, std::vector<float>* sq_distances,
             int max_results = 0) const;

  // Connected components of the graph that links points within radius_m of
  // each other (Euclidean clustering): (*labels)[i] is the component of input
  // point i, numbered in the order of their first point; -1 for non-finite
  // points. Returns the number of components. Exact, like a breadth-first
  // search from every point, but works on cells: with cells no larger than
  // radius/√3 all points of a cell are linked, and two cells already in one
  // component are not compared again.
  int Components(float radius_m, std::vector<int>* labels) const;

  float cell_m() const { return cell_m_; }
  int size() const { return static_cast<int>(points_.size()); }
  bool sparse() const { return sparse_; }

 private:
  // ForEachWithin over slots of points_ instead of input indices.
  template <typename Visit>
  void ForEachRunWithin(const Eigen::Vector3f& q, float radius_m, Visit&& visit) const;

  // The slots [begin, end) of the points in cells x_lo..x_hi of the row
  // whose first cell has the linear index row (x fastest).
  void RowRun(std::uint64_t row, int x_lo, int x_hi, std::uint32_t* begin, std::uint32_t* end) const {
    if (!sparse_) {
      *begin = cell_start_[row + x_lo];
      *end = cell_start_[row + x_hi + 1];
      return;
    }
    const auto first = std::lower_bound(cell_key_.begin(), cell_key_.end(), row + x_lo);
    const auto last = std::upper_bound(first, cell_key_.end(), row + x_hi);
    *begin = cell_start_[first - cell_key_.begin()];
    *end = cell_start_[last - cell_key_.begin()];
  }
  std::uint64_t CellKey(const Eigen::Vector3f& p) const {
    return (static_cast<std::uint64_t>(CellCoord(p.z(), 2)) * dims_[1] + CellCoord(p.y(), 1)) * dims_[0] +
           CellCoord(p.x(), 0);
  }

  int CellCoord(float v, int axis) const {
    const int c = static_cast<int>(std::floor((v - origin_[axis]) * inv_cell_));
    return c < 0 ? 0 : (c >= dims_[axis] ? dims_[axis] - 1 : c);
  }

  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  float cell_m_ = 0, inv_cell_ = 0;
  int dims_[3] = {0, 0, 0};
  bool sparse_ = false;
  // Dense: one entry per cell of the box plus one; the points of cell c are
  // [cell_start_[c], cell_start_[c+1]). Sparse: one per occupied cell plus
  // one, the occupied cells' linear indices ascending in cell_key_.
  std::vector<std::uint32_t> cell_start_;
  std::vector<std::uint64_t> cell_key_;  // sparse only
  std::vector<Eigen::Vector3f> points_;    // sorted by cell
  std::vector<int> original_index_;        // input index of points_[i]
  int input_size_ = 0;                     // points given, finite or not
};

template <typename Visit>
void RadiusGrid::ForEachWithin(const Eigen::Vector3f& q, float radius_m, Visit&& visit) const {
  ForEachRunWithin(q, radius_m, [&](std::uint32_t i, float d2) { visit(original_index_[i], d2); });
}

template <typename Visit>
void RadiusGrid::ForEachRunWithin(const Eigen::Vector3f& q, float radius_m, Visit&& visit) const {
  if (points_.empty() || !q.allFinite() || !(radius_m >= 0)) return;
  const float r2 = radius_m * radius_m;
  int lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    // Queries beyond the grid clamp to its border cells; points are only ever
    // inside it, so nothing is missed.
    if (q[a] + radius_m < origin_[a] || q[a] - radius_m > origin_[a] + dims_[a] * cell_m_) return;
    lo[a] = CellCoord(q[a] - radius_m, a);
    hi[a] = CellCoord(q[a] + radius_m, a);
  }
  for (int z = lo[2]; z <= hi[2]; ++z) {
    for (int y = lo[1]; y <= hi[1]; ++y) {
      // Along x the cells of one row are contiguous in memory: one run.
      const std::uint64_t row = (static_cast<std::uint64_t>(z) * dims_[1] + y) * dims_[0];
      std::uint32_t begin, end;
      RowRun(row, lo[0], hi[0], &begin, &end);
      for (std::uint32_t i = begin; i < end; ++i) {
        const float d2 = (points_[i] - q).squaredNorm();
        if (d2 <= r2) visit(i, d2);
      }
    }
  }
}

}  // namespace vantage
