#include "core/recognition/features.h"

#include <pcl/console/print.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/shot_lrf_omp.h>
#include <pcl/features/shot_omp.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/point_types.h>
#include <pcl/search/search.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <random>

#include "core/common/random.h"
#include "core/recognition/radius_grid.h"

namespace vantage {

const char* DescriptorKindName(DescriptorKind kind) { return kind == DescriptorKind::kShot ? "shot" : "fpfh"; }

Result<DescriptorKind> ParseDescriptorKind(const std::string& name) {
  if (name == "shot") return DescriptorKind::kShot;
  if (name == "fpfh") return DescriptorKind::kFpfh;
  return InvalidArgument("unknown descriptor '" + name + "' (use shot or fpfh)");
}

int DescriptorDimension(DescriptorKind kind) { return kind == DescriptorKind::kShot ? 352 : 33; }

Status FeatureOptions::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!(std::isfinite(smoothing_radius_m) && smoothing_radius_m >= 0))
    return InvalidArgument("features.smoothing_radius_m must be >= 0");
  if (!positive(keypoint_spacing_m)) return InvalidArgument("features.keypoint_spacing_m must be > 0");
  if (!positive(normal_radius_m)) return InvalidArgument("features.normal_radius_m must be > 0");
  if (!positive(descriptor_radius_m)) return InvalidArgument("features.descriptor_radius_m must be > 0");
  if (max_keypoints < 0) return InvalidArgument("features.max_keypoints must be >= 0");
  if (num_threads < 1) return InvalidArgument("features.num_threads must be >= 1");
  return Status::Ok();
}

namespace {

// PCL's search interface over a RadiusGrid, so PCL's normal and descriptor
// estimators find their neighbours on the grid instead of a k-d tree (they
// only ask for radius searches). Same neighbours, in another order.
class GridSearch : public pcl::search::Search<pcl::PointXYZ> {
 public:
  explicit GridSearch(float cell_m) : pcl::search::Search<pcl::PointXYZ>("GridSearch", false), cell_m_(cell_m) {}

  void setInputCloud(const PointCloudConstPtr& cloud, const IndicesConstPtr& indices = IndicesConstPtr()) override {
    input_ = cloud;
    indices_ = indices;
    if (cloud == grid_cloud_ && indices == grid_indices_ && grid_) return;  // the same surface again
    const Eigen::Vector3f nan = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    std::vector<Eigen::Vector3f> pts(cloud->size(), indices ? nan : Eigen::Vector3f::Zero());
    if (indices) {
      for (auto i : *indices) pts[i] = (*cloud)[i].getVector3fMap();
    } else {
      for (size_t i = 0; i < cloud->size(); ++i) pts[i] = (*cloud)[i].getVector3fMap();
    }
    grid_ = std::make_unique<RadiusGrid>(pts, cell_m_);
    grid_cloud_ = cloud;
    grid_indices_ = indices;
  }

  // Unsorted unless setSortedResults(true): then nearest first, as PCL's
  // k-d tree returns them (SHOT's reference frames read the neighbours
  // around the median distance to settle an axis' sign).
  int radiusSearch(const pcl::PointXYZ& point, double radius, pcl::Indices& k_indices,
                   std::vector<float>& k_sqr_distances, unsigned int max_nn = 0) const override {
    const int n = grid_->Within(point.getVector3fMap(), static_cast<float>(radius), &k_indices, &k_sqr_distances,
                                sorted_results_ ? 0 : static_cast<int>(max_nn));
    if (!sorted_results_) return n;
    std::vector<std::pair<float, int>> by_distance(n);
    for (int i = 0; i < n; ++i) by_distance[i] = {k_sqr_distances[i], k_indices[i]};
    std::sort(by_distance.begin(), by_distance.end());
    const int kept = max_nn > 0 ? std::min(n, static_cast<int>(max_nn)) : n;
    k_indices.resize(kept);
    k_sqr_distances.resize(kept);
    for (int i = 0; i < kept; ++i) k_sqr_distances[i] = by_distance[i].first, k_indices[i] = by_distance[i].second;
    return kept;
  }

  // Not used by the estimators here (they search by radius); exact by brute force.
  int nearestKSearch(const pcl::PointXYZ& point, int k, pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override {
    std::vector<std::pair<float, int>> all;
    const Eigen::Vector3f q = point.getVector3fMap();
    auto consider = [&](int i) {
      const Eigen::Vector3f p = (*input_)[i].getVector3fMap();
      if (p.allFinite()) all.emplace_back((p - q).squaredNorm(), i);
    };
    if (indices_) {
      for (auto i : *indices_) consider(i);
    } else {
      for (size_t i = 0; i < input_->size(); ++i) consider(static_cast<int>(i));
    }
    const size_t n = std::min<size_t>(all.size(), static_cast<size_t>(std::max(0, k)));
    std::partial_sort(all.begin(), all.begin() + n, all.end());
    k_indices.resize(n);
    k_sqr_distances.resize(n);
    for (size_t j = 0; j < n; ++j) k_sqr_distances[j] = all[j].first, k_indices[j] = all[j].second;
    return static_cast<int>(n);
  }

 private:
  float cell_m_;
  std::unique_ptr<RadiusGrid> grid_;
  PointCloudConstPtr grid_cloud_;
  IndicesConstPtr grid_indices_;
};

template <typename Descriptor, int kDim, typename Get>
void CopyDescriptors(const pcl::PointCloud<Descriptor>& in, const pcl::PointCloud<pcl::PointXYZ>& keypoints, Get get,
                     Features& out) {
  std::vector<int> keep;
  for (size_t i = 0; i < in.size(); ++i) {
    const float* d = get(in[i]);
    bool finite = true, nonzero = false;
    for (int k = 0; k < kDim; ++k) finite &= std::isfinite(d[k]), nonzero |= d[k] != 0.0f;
    if (finite && nonzero) keep.push_back(static_cast<int>(i));
  }
  out.descriptors.resize(static_cast<Eigen::Index>(keep.size()), kDim);
  out.keypoints.clear();
  for (size_t r = 0; r < keep.size(); ++r) {
    const float* d = get(in[keep[r]]);
    for (int k = 0; k < kDim; ++k) out.descriptors(static_cast<Eigen::Index>(r), k) = d[k];
    const auto& p = keypoints[keep[r]];
    out.keypoints.emplace_back(p.x, p.y, p.z);
  }
}

// Runs a PCL descriptor estimator on the keypoints with the whole cloud as
// its support surface and keeps the finite, non-zero descriptors.
template <typename Descriptor, int kDim, typename Estimator, typename Get>
void Describe(Estimator& estimator, const pcl::PointCloud<pcl::PointXYZ>::Ptr& keypoints,
              const pcl::PointCloud<pcl::PointXYZ>::Ptr& surface, const pcl::PointCloud<pcl::Normal>::Ptr& normals,
              const pcl::search::Search<pcl::PointXYZ>::Ptr& tree, double radius_m, Get get, Features& out) {
  estimator.setInputCloud(keypoints);
  estimator.setSearchSurface(surface);
  estimator.setInputNormals(normals);
  estimator.setSearchMethod(tree);
  estimator.setRadiusSearch(radius_m);
  pcl::PointCloud<Descriptor> desc;
  estimator.compute(desc);
  CopyDescriptors<Descriptor, kDim>(desc, *keypoints, get, out);
}

}  // namespace

Result<Features> ComputeFeatures(const std::vector<Eigen::Vector3f>& points, const FeatureOptions& opt) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);  // SHOT warns per keypoint otherwise
  Features out;
  out.descriptors.resize(0, DescriptorDimension(opt.kind));

  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points)
    if (p.allFinite()) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  constexpr size_t kMinPoints = 10;
  if (cloud->size() < kMinPoints) return out;

  if (opt.smoothing_radius_m > 0) {
    std::vector<Eigen::Vector3f> pts;
    pts.reserve(cloud->size());
    for (const auto& p : *cloud) pts.push_back(p.getVector3fMap());
    const RadiusGrid grid(pts, static_cast<float>(opt.smoothing_radius_m / 2));
    pcl::PointCloud<pcl::PointXYZ>::Ptr smoothed(new pcl::PointCloud<pcl::PointXYZ>(*cloud));
    const float radius = static_cast<float>(opt.smoothing_radius_m);
    for (size_t i = 0; i < pts.size(); ++i) {
      Eigen::Vector3f sum;
      int n = 0;
      grid.SumWithin(pts[i], radius, &sum, &n);
      if (n > 1) (*smoothed)[i].getVector3fMap() = sum / static_cast<float>(n);
    }
    cloud = smoothed;
  }
  // One grid over the (smoothed) surface serves the normals and the descriptors.
  auto tree = pcl::make_shared<GridSearch>(static_cast<float>(std::min(opt.normal_radius_m, opt.descriptor_radius_m)));
  tree->setInputCloud(cloud);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(opt.num_threads);
  ne.setInputCloud(cloud);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(opt.normal_radius_m);
  ne.setViewPoint(0, 0, 0);  // the sensor is at the origin of the cloud's frame
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  ne.compute(*normals);

  pcl::PointCloud<pcl::PointXYZ>::Ptr keypoints(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::UniformSampling<pcl::PointXYZ> us;
  us.setInputCloud(cloud);
  us.setRadiusSearch(opt.keypoint_spacing_m);
  us.filter(*keypoints);
  if (opt.max_keypoints > 0 && static_cast<int>(keypoints->size()) > opt.max_keypoints) {
    std::vector<int> idx(keypoints->size());
    std::iota(idx.begin(), idx.end(), 0);
    RandomEngine rng = MakeEngine(opt.seed, 0x6b6579ULL);
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(opt.max_keypoints);
    std::sort(idx.begin(), idx.end());
    pcl::PointCloud<pcl::PointXYZ>::Ptr subset(new pcl::PointCloud<pcl::PointXYZ>);
    for (int i : idx) subset->push_back((*keypoints)[i]);
    keypoints = subset;
  }
  if (keypoints->empty()) return out;

  if (opt.kind == DescriptorKind::kShot) {
    // The local reference frames on the grid too (sorted, like the k-d tree
    // SHOT otherwise builds over the surface and searches again for them).
    pcl::SHOTLocalReferenceFrameEstimationOMP<pcl::PointXYZ, pcl::ReferenceFrame> lrf;
    lrf.setNumberOfThreads(static_cast<unsigned int>(opt.num_threads));
    lrf.setInputCloud(keypoints);
    lrf.setSearchSurface(cloud);
    lrf.setSearchMethod(tree);
    lrf.setRadiusSearch(opt.descriptor_radius_m);
    pcl::PointCloud<pcl::ReferenceFrame>::Ptr frames(new pcl::PointCloud<pcl::ReferenceFrame>);
    tree->setSortedResults(true);
    lrf.compute(*frames);
    tree->setSortedResults(false);
    pcl::SHOTEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> shot(opt.num_threads);
    shot.setInputReferenceFrames(frames);
    Describe<pcl::SHOT352, 352>(shot, keypoints, cloud, normals, tree, opt.descriptor_radius_m,
                                [](const pcl::SHOT352& d) { return d.descriptor; }, out);
  } else {
    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh(opt.num_threads);
    Describe<pcl::FPFHSignature33, 33>(fpfh, keypoints, cloud, normals, tree, opt.descriptor_radius_m,
                                       [](const pcl::FPFHSignature33& d) { return d.histogram; }, out);
  }
  return out;
}

}  // namespace vantage
