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

// A neighbour as the fits see it: its lateral offset from the centre point,
// in units of the neighbourhood's radius (so the fit is well conditioned in
// float), and its range relative to a reference range near the centre.
struct Sample {
  float x, y, r;
};

// Least-squares surface r ≈ c0 + c1 x + c2 y (+ c3 x² + c4 xy + c5 y² when
// quadratic; the paraboloid also absorbs the curvature of thin parts), built
// from the moments Σ xᵃ yᵇ (a + b ≤ 4) and Σ r xᵃ yᵇ: about 20 flops per
// sample and one 6×6 solve. c0 is the fitted range at the centre. False
// when too few samples (twice the coefficients) or degenerate.
struct RangeSurface {
  Eigen::Matrix<double, 6, 1> coef = Eigen::Matrix<double, 6, 1>::Zero();

  bool Fit(const std::vector<Sample>& samples, bool quadratic) {
    return quadratic ? FitFirst<6>(samples) : FitFirst<3>(samples);
  }
  double At(float x, float y) const {
    return coef[0] + coef[1] * x + coef[2] * y + coef[3] * x * x + coef[4] * x * y + coef[5] * y * y;
  }

 private:
  template <int K>
  bool FitFirst(const std::vector<Sample>& samples) {
    if (static_cast<int>(samples.size()) < 2 * K) return false;
    // m[a][b] = Σ xᵃ yᵇ; rm[k] = Σ r · basis_k.
    float m[5][5] = {}, rm[6] = {};
    for (const Sample& s : samples) {
      const float x = s.x, y = s.y, x2 = x * x, y2 = y * y, xy = x * y;
      m[0][0] += 1, m[1][0] += x, m[0][1] += y, m[2][0] += x2, m[1][1] += xy, m[0][2] += y2;
      rm[0] += s.r, rm[1] += s.r * x, rm[2] += s.r * y;
      if (K == 6) {
        m[3][0] += x2 * x, m[2][1] += x2 * y, m[1][2] += x * y2, m[0][3] += y2 * y;
        m[4][0] += x2 * x2, m[3][1] += x2 * xy, m[2][2] += x2 * y2, m[1][3] += xy * y2, m[0][4] += y2 * y2;
        rm[3] += s.r * x2, rm[4] += s.r * xy, rm[5] += s.r * y2;
      }
    }
    static constexpr int kPow[6][2] = {{0, 0}, {1, 0}, {0, 1}, {2, 0}, {1, 1}, {0, 2}};  // basis xᵃ yᵇ
    Eigen::Matrix<double, K, K> A;
    Eigen::Matrix<double, K, 1> b;
    for (int i = 0; i < K; ++i) {
      b[i] = rm[i];
      for (int j = 0; j < K; ++j) A(i, j) = m[kPow[i][0] + kPow[j][0]][kPow[i][1] + kPow[j][1]];
    }
    Eigen::LDLT<Eigen::Matrix<double, K, K>> ldlt(A);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-9 * A(0, 0))) return false;
    coef.setZero();
    coef.template head<K>() = ldlt.solve(b);
    return coef.allFinite();
  }
};

double Median(std::vector<double>& v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// The neighbours of point i within radius (lateral), as samples around it:
// ranges relative to point i's own range.
void Neighbourhood(const Rays& rays, const RadiusGrid& grid, int i, float radius, std::vector<Sample>* out) {
  out->clear();
  const Eigen::Vector3f& c = rays.lateral_m[i];
  const float inv = 1.0f / radius, r0 = rays.range_m[i];
  grid.ForEachWithin(c, radius, [&](int j, float) {
    out->push_back({(rays.lateral_m[j].x() - c.x()) * inv, (rays.lateral_m[j].y() - c.y()) * inv, rays.range_m[j] - r0});
  });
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
  std::vector<Sample> nbrs;
  for (int i : sample) {
    Neighbourhood(rays, grid, i, radius, &nbrs);
    RangeSurface surface;
    if (!surface.Fit(nbrs, /*quadratic=*/true)) continue;
    residuals.clear();
    for (const Sample& n : nbrs) residuals.push_back(std::abs(n.r - surface.At(n.x, n.y)));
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
  std::vector<Sample> nbrs;
  std::vector<double> ranges;
  for (int i : rays.usable) {
    Neighbourhood(rays, grid, i, radius, &nbrs);
    ranges.clear();
    for (const Sample& n : nbrs) ranges.push_back(n.r);
    const double median = Median(ranges);
    // Keep the neighbours near the local median range, centred on it.
    size_t kept = 0;
    double sum = 0;
    for (const Sample& n : nbrs) {
      if (std::abs(n.r - median) > window_m) continue;
      nbrs[kept++] = {n.x, n.y, static_cast<float>(n.r - median)};
      sum += n.r - median;
    }
    nbrs.resize(kept);
    RangeSurface surface;
    double offset;  // fitted range at the point, relative to the median
    if (surface.Fit(nbrs, options.quadratic_fit))
      offset = surface.coef[0];
    else
      offset = kept ? sum / static_cast<double>(kept) : 0.0;
    const double range = rays.range_m[i] + median + offset;
    out.points_C[i] = points_C[i] * static_cast<float>(range / rays.range_m[i]);
  }
  return out;
}

}  // namespace vantage
