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
  const std::vector<Eigen::Vector3f>& points() const;
  int size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vantage
