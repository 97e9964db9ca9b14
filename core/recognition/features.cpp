#include "core/recognition/features.h"

#include <pcl/console/print.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/shot_omp.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "core/common/random.h"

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
              const pcl::search::KdTree<pcl::PointXYZ>::Ptr& tree, double radius_m, Get get, Features& out) {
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

  auto tree = pcl::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  if (opt.smoothing_radius_m > 0) {
    tree->setInputCloud(cloud);
    pcl::PointCloud<pcl::PointXYZ>::Ptr smoothed(new pcl::PointCloud<pcl::PointXYZ>(*cloud));
    std::vector<int> idx;
    std::vector<float> d2;
    for (size_t i = 0; i < cloud->size(); ++i) {
      if (tree->radiusSearch((*cloud)[i], opt.smoothing_radius_m, idx, d2) <= 1) continue;
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      for (int j : idx) sum += (*cloud)[j].getVector3fMap();
      (*smoothed)[i].getVector3fMap() = sum / static_cast<float>(idx.size());
    }
    cloud = smoothed;
  }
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
    pcl::SHOTEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::SHOT352> shot(opt.num_threads);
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
