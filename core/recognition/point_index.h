#pragma once
// Exact nearest-neighbour search in 3D (nanoflann k-d tree, hidden here).
// Built once, then safe to query from many threads.

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace vantage {

class PointIndex {
 public:
  explicit PointIndex(std::vector<Eigen::Vector3f> points);
  ~PointIndex();
  PointIndex(PointIndex&&) noexcept;
  PointIndex& operator=(PointIndex&&) noexcept;

  // Index of the nearest point and its squared distance; (-1, inf) if empty.
  std::pair<int, float> Nearest(const Eigen::Vector3f& query) const;
  // The same, but only among points within sqrt(max_dist_sq) of the query
  // (distance <= the bound); (-1, inf) if there is none. Exact, and much
  // cheaper than Nearest for queries far from every point: the search stops
  // descending into cells beyond the bound.
  std::pair<int, float> NearestWithin(const Eigen::Vector3f& query, float max_dist_sq) const;
  const std::vector<Eigen::Vector3f>& points() const;
  int size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vantage
