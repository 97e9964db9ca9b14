#include "core/recognition/point_index.h"

#include <cmath>
#include <limits>
#include <nanoflann.hpp>

namespace vantage {

struct PointIndex::Impl {
  struct Adaptor {
    const std::vector<Eigen::Vector3f>* pts;
    size_t kdtree_get_point_count() const { return pts->size(); }
    float kdtree_get_pt(size_t i, size_t d) const { return (*pts)[i][static_cast<int>(d)]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const { return false; }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>, Adaptor, 3>;
  std::vector<Eigen::Vector3f> points;
  Adaptor adaptor;
  std::unique_ptr<Tree> tree;
};

PointIndex::PointIndex(std::vector<Eigen::Vector3f> points) : impl_(std::make_unique<Impl>()) {
  impl_->points = std::move(points);
  impl_->adaptor.pts = &impl_->points;
  impl_->tree = std::make_unique<Impl::Tree>(3, impl_->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
}
PointIndex::~PointIndex() = default;
PointIndex::PointIndex(PointIndex&&) noexcept = default;
PointIndex& PointIndex::operator=(PointIndex&&) noexcept = default;

std::pair<int, float> PointIndex::Nearest(const Eigen::Vector3f& q) const {
  if (impl_->points.empty()) return {-1, std::numeric_limits<float>::infinity()};
  std::uint32_t index = 0;
  float dist_sq = 0;
  nanoflann::KNNResultSet<float, std::uint32_t> result(1);
  result.init(&index, &dist_sq);
  impl_->tree->findNeighbors(result, q.data(), nanoflann::SearchParams());
  return {static_cast<int>(index), dist_sq};
}

std::pair<int, float> PointIndex::NearestWithin(const Eigen::Vector3f& q, float max_dist_sq) const {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  if (impl_->points.empty() || !(max_dist_sq >= 0)) return {-1, kInf};
  std::uint32_t index = 0;
  float dist_sq = 0;
  nanoflann::KNNResultSet<float, std::uint32_t> result(1);
  result.init(&index, &dist_sq);
  // The result set's worst distance is the search's pruning bound; nanoflann
  // keeps points strictly closer than it, so start just above the bound.
  dist_sq = std::nextafter(max_dist_sq, kInf);
  impl_->tree->findNeighbors(result, q.data(), nanoflann::SearchParams());
  if (result.size() == 0) return {-1, kInf};
  return {static_cast<int>(index), dist_sq};
}

const std::vector<Eigen::Vector3f>& PointIndex::points() const { return impl_->points; }
int PointIndex::size() const { return static_cast<int>(impl_->points.size()); }

}  // namespace vantage
