#include "core/recognition/range_denoise.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "core/common/random.h"
#include "core/recognition/radius_grid.h"

namespace vantage {

Status RangeDenoiseOptions::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!(std::isfinite(trigger_sigma_m) && trigger_sigma_m >= 0))
    return InvalidArgument("range_denoise.trigger_sigma_m must be >= 0");
  if (!positive(target_sigma_m)) return InvalidArgument("range_denoise.target_sigma_m must be > 0");
  if (!positive(max_radius_m)) return InvalidArgument("range_denoise.max_radius_m must be > 0");
  if (!positive(estimate_radius_m)) return InvalidArgument("range_denoise.estimate_radius_m must be > 0");
  if (estimate_samples < 1) return InvalidArgument("range_denoise.estimate_samples must be >= 1");
  if (!positive(inlier_sigmas)) return InvalidArgument("range_denoise.inlier_sigmas must be > 0");
  return Status::Ok();
}

namespace {

constexpr double kMadToSigma = 1.4826;  // σ of a Gaussian from its median absolute deviation
constexpr int kMinFitPoints = 12;  // a paraboloid fit needs twice its 6 coefficients

// The cloud seen as a range image: each usable point's lateral position (its
// direction scaled to the median depth, z = 0) and its range along the ray.
struct Rays {
  std::vector<int> usable;                 // indices into the input
  std::vector<Eigen::Vector3f> lateral_m;  // per input point (unusable: NaN, never found)
  std::vector<float> range_m;              // per input point
  double median_depth_m = 0;
};

Rays MakeRays(const std::vector<Eigen::Vector3f>& points) {
  Rays rays;
  rays.lateral_m.assign(points.size(), Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  rays.range_m.assign(points.size(), 0.0f);
  std::vector<float> depths;
  for (size_t i = 0; i < points.size(); ++i) {
    if (points[i].allFinite() && points[i].z() > 0) {
      rays.usable.push_back(static_cast<int>(i));
      depths.push_back(points[i].z());
    }
  }
  if (depths.empty()) return rays;
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  rays.median_depth_m = depths[depths.size() / 2];
  const float d0 = static_cast<float>(rays.median_depth_m);
  for (int i : rays.usable) {
    const Eigen::Vector3f& p = points[i];
    rays.lateral_m[i] = Eigen::Vector3f(p.x() / p.z() * d0, p.y() / p.z() * d0, 0.0f);
    rays.range_m[i] = p.norm();
  }
  return rays;
}

// Least-squares surface of the range over the lateral offsets (dx, dy) from
// `centre`: the plane a + b·dx + c·dy, or (quadratic) the paraboloid with
// dx², dx·dy, dy² added, which also absorbs the curvature of thin parts.
// coef[0] is the fitted range at the centre. False when too few points or
// degenerate.
struct RangeSurface {
  bool quadratic = false;
  Eigen::Matrix<double, 6, 1> coef = Eigen::Matrix<double, 6, 1>::Zero();

  static Eigen::Matrix<double, 6, 1> Basis(double dx, double dy) {
    Eigen::Matrix<double, 6, 1> row;
    row << 1.0, dx, dy, dx * dx, dx * dy, dy * dy;
    return row;
  }
  bool Fit(const Rays& rays, const std::vector<int>& idx, const Eigen::Vector3f& centre) {
    return quadratic ? FitFirst<6>(rays, idx, centre) : FitFirst<3>(rays, idx, centre);
  }
  double Residual(const Rays& rays, int j, const Eigen::Vector3f& centre) const {
    return rays.range_m[j] - coef.dot(Basis(rays.lateral_m[j].x() - centre.x(), rays.lateral_m[j].y() - centre.y()));
  }

 private:
  // Least squares on the first K basis functions (fixed sizes: no allocation).
  template <int K>
  bool FitFirst(const Rays& rays, const std::vector<int>& idx, const Eigen::Vector3f& centre) {
    if (static_cast<int>(idx.size()) < 2 * K) return false;
    Eigen::Matrix<double, K, K> A = Eigen::Matrix<double, K, K>::Zero();
    Eigen::Matrix<double, K, 1> b = Eigen::Matrix<double, K, 1>::Zero();
    for (int j : idx) {
      const Eigen::Matrix<double, K, 1> row =
          Basis(rays.lateral_m[j].x() - centre.x(), rays.lateral_m[j].y() - centre.y()).template head<K>();
      A.noalias() += row * row.transpose();
      b += row * rays.range_m[j];
    }
    Eigen::LDLT<Eigen::Matrix<double, K, K>> ldlt(A);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-18 * A(0, 0))) return false;
    coef.setZero();
    coef.template head<K>() = ldlt.solve(b);
    return coef.allFinite();
  }
};

double Median(std::vector<double>& v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

RangeNoiseEstimate Estimate(const Rays& rays, const RadiusGrid& grid, const RangeDenoiseOptions& opt) {
  RangeNoiseEstimate est;
  est.median_depth_m = rays.median_depth_m;
  std::vector<int> sample = rays.usable;
  if (static_cast<int>(sample.size()) > opt.estimate_samples) {
    RandomEngine rng = MakeEngine(opt.seed, 0x72616e6765ULL);
    std::shuffle(sample.begin(), sample.end(), rng);
    sample.resize(opt.estimate_samples);
  }
  const float radius = static_cast<float>(opt.estimate_radius_m);
  std::vector<double> sigmas, densities, residuals;
  std::vector<int> nbrs;
  for (int i : sample) {
    nbrs.clear();
    grid.ForEachWithin(rays.lateral_m[i], radius, [&](int j, float) { nbrs.push_back(j); });
    RangeSurface surface;
    surface.quadratic = true;
    if (!surface.Fit(rays, nbrs, rays.lateral_m[i])) continue;
    residuals.clear();
    for (int j : nbrs) residuals.push_back(std::abs(surface.Residual(rays, j, rays.lateral_m[i])));
    sigmas.push_back(kMadToSigma * Median(residuals));
    densities.push_back(static_cast<double>(nbrs.size()) / (M_PI * opt.estimate_radius_m * opt.estimate_radius_m));
  }
  est.samples = static_cast<int>(sigmas.size());
  if (est.samples > 0) {
    est.sigma_m = Median(sigmas);
    est.points_per_m2 = Median(densities);
  }
  return est;
}

}  // namespace

Result<RangeNoiseEstimate> EstimateRangeNoise(const std::vector<Eigen::Vector3f>& points_C,
                                              const RangeDenoiseOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  const Rays rays = MakeRays(points_C);
  if (rays.usable.size() < static_cast<size_t>(kMinFitPoints)) return RangeNoiseEstimate{};
  const RadiusGrid grid(rays.lateral_m, static_cast<float>(options.estimate_radius_m / 2));
  return Estimate(rays, grid, options);
}

Result<RangeDenoiseResult> DenoiseRanges(const std::vector<Eigen::Vector3f>& points_C,
                                         const RangeDenoiseOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  RangeDenoiseResult out;
  out.points_C = points_C;
  if (!options.enabled) return out;
  const Rays rays = MakeRays(points_C);
  if (rays.usable.size() < static_cast<size_t>(kMinFitPoints)) return out;
  {
    const RadiusGrid grid(rays.lateral_m, static_cast<float>(options.estimate_radius_m / 2));
    out.estimate = Estimate(rays, grid, options);
  }
  const RangeNoiseEstimate& est = out.estimate;
  if (est.samples == 0 || est.sigma_m <= options.trigger_sigma_m || est.points_per_m2 <= 0) return out;

  // About (σ̂ / target)² neighbours average the noise down to the target.
  const double wanted = std::pow(est.sigma_m / options.target_sigma_m, 2);
  out.radius_m = std::min(options.max_radius_m, std::sqrt(wanted / (M_PI * est.points_per_m2)));
  const float radius = static_cast<float>(out.radius_m);
  const RadiusGrid grid(rays.lateral_m, radius / 2);
  const double window_m = options.inlier_sigmas * est.sigma_m;
  std::vector<int> nbrs, inliers;
  std::vector<double> ranges;
  for (int i : rays.usable) {
    const Eigen::Vector3f& centre = rays.lateral_m[i];
    nbrs.clear();
    ranges.clear();
    grid.ForEachWithin(centre, radius, [&](int j, float) {
      nbrs.push_back(j);
      ranges.push_back(rays.range_m[j]);
    });
    const double median = Median(ranges);
    inliers.clear();
    double sum = 0;
    for (int j : nbrs) {
      if (std::abs(rays.range_m[j] - median) <= window_m) {
        inliers.push_back(j);
        sum += rays.range_m[j];
      }
    }
    RangeSurface surface;
    surface.quadratic = options.quadratic_fit;
    double range;
    if (surface.Fit(rays, inliers, centre))
      range = surface.coef[0];
    else
      range = inliers.empty() ? median : sum / static_cast<double>(inliers.size());
    out.points_C[i] = points_C[i] * static_cast<float>(range / rays.range_m[i]);
  }
  return out;
}

}  // namespace vantage
