// Range noise estimation and smoothing along the rays, on surfaces whose
// ranges are known exactly: planes, a sphere, a step between two planes.
#include "core/recognition/range_denoise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <optional>
#include <random>

namespace vantage {
namespace {

// Rays of a 525 px focal-length camera over a window of the image.
std::vector<Eigen::Vector3f> Rays(int half_width_px) {
  std::vector<Eigen::Vector3f> rays;
  for (int v = -half_width_px; v <= half_width_px; ++v)
    for (int u = -half_width_px; u <= half_width_px; ++u) rays.push_back(Eigen::Vector3f(u / 525.0f, v / 525.0f, 1.0f).normalized());
  return rays;
}

// The range of a surface along a unit ray, if the ray hits it.
using RangeOf = std::function<std::optional<double>(const Eigen::Vector3f&)>;

// The plane through `point_m` with `normal`.
RangeOf Plane(const Eigen::Vector3f& normal, const Eigen::Vector3f& point_m) {
  return [n = normal.normalized(), offset_m = normal.normalized().dot(point_m)](const Eigen::Vector3f& d) -> std::optional<double> {
    const double nd = n.dot(d);
    if (std::abs(nd) < 1e-6) return std::nullopt;
    const double t = offset_m / nd;
    return t > 0 ? std::optional<double>(t) : std::nullopt;
  };
}

RangeOf Sphere(const Eigen::Vector3f& centre, double radius_m) {
  return [centre, radius_m](const Eigen::Vector3f& d) -> std::optional<double> {
    const double b = d.dot(centre), c = centre.squaredNorm() - radius_m * radius_m;
    const double disc = b * b - c;
    if (disc < 0) return std::nullopt;
    return b - std::sqrt(disc);
  };
}

struct Observed {
  std::vector<Eigen::Vector3f> points_C;  // noisy
  std::vector<double> true_range_m;
};

Observed Observe(const std::vector<Eigen::Vector3f>& rays, const RangeOf& surface, double sigma_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m > 0 ? sigma_m : 1.0);
  Observed o;
  for (const auto& d : rays) {
    const auto t = surface(d);
    if (!t) continue;
    const double r = *t + (sigma_m > 0 ? noise(rng) : 0.0);
    o.points_C.push_back(d * static_cast<float>(r));
    o.true_range_m.push_back(*t);
  }
  return o;
}

double RmsRangeError(const std::vector<Eigen::Vector3f>& points, const std::vector<double>& truth) {
  double sum = 0;
  for (size_t i = 0; i < points.size(); ++i) sum += std::pow(points[i].norm() - truth[i], 2);
  return std::sqrt(sum / static_cast<double>(points.size()));
}

TEST(RangeDenoise, EstimatesTheNoiseOfATiltedPlane) {
  const auto rays = Rays(60);  // 121 x 121 pixels, about 23 cm at 1 m
  const RangeOf plane = Plane(Eigen::Vector3f(0.3f, -0.2f, -1.0f), Eigen::Vector3f(0, 0, 1));
  for (double sigma : {0.002, 0.005, 0.01, 0.03}) {
    const Observed o = Observe(rays, plane, sigma, 11);
    const auto est = EstimateRangeNoise(o.points_C, RangeDenoiseOptions{});
    ASSERT_TRUE(est.ok());
    EXPECT_GT(est->samples, 300);
    EXPECT_NEAR(est->sigma_m, sigma, 0.12 * sigma) << "sigma " << sigma;
    EXPECT_NEAR(est->median_depth_m, 1.0, 0.02);
    // 525 pixels per metre at 1 m: 525² points per m² (a disc of 5 pixels'
    // radius holds a little less than its area in pixels).
    EXPECT_NEAR(est->points_per_m2, 525.0 * 525.0, 0.15 * 525.0 * 525.0);
  }
}

TEST(RangeDenoise, ACurvedNoiseFreeSurfaceIsLeftAsItIs) {
  // A 2 cm ball (the thickness of a handle) at 1 m: curvature, not noise.
  const Observed o = Observe(Rays(25), Sphere(Eigen::Vector3f(0, 0, 1.0f), 0.02), 0.0, 1);
  ASSERT_GT(o.points_C.size(), 300u);
  const auto r = DenoiseRanges(o.points_C, RangeDenoiseOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->estimate.sigma_m, 0.5 * RangeDenoiseOptions{}.trigger_sigma_m);  // 0.44 mm: higher-order terms
  EXPECT_EQ(r->radius_m, 0.0);
  ASSERT_EQ(r->points_C.size(), o.points_C.size());
  for (size_t i = 0; i < o.points_C.size(); ++i) EXPECT_EQ(r->points_C[i], o.points_C[i]);
}

TEST(RangeDenoise, SmoothsACentimetreOfNoiseToAFewMillimetres) {
  const RangeOf plane = Plane(Eigen::Vector3f(0.3f, -0.2f, -1.0f), Eigen::Vector3f(0, 0, 1));
  const Observed o = Observe(Rays(60), plane, 0.01, 5);
  const auto r = DenoiseRanges(o.points_C, RangeDenoiseOptions{});
  ASSERT_TRUE(r.ok());
  EXPECT_GT(r->radius_m, 0.005);
  EXPECT_LE(r->radius_m, RangeDenoiseOptions{}.max_radius_m);
  EXPECT_NEAR(RmsRangeError(o.points_C, o.true_range_m), 0.01, 0.001);
  // The paraboloid fit (the default) keeps curvature and more of the noise
  // than a plane fit over the same (capped) radius.
  const double rms_quadratic = RmsRangeError(r->points_C, o.true_range_m);
  EXPECT_LT(rms_quadratic, 0.002);
  RangeDenoiseOptions planar;
  planar.quadratic_fit = false;
  const auto p = DenoiseRanges(o.points_C, planar);
  ASSERT_TRUE(p.ok());
  EXPECT_LT(RmsRangeError(p->points_C, o.true_range_m), 0.001);
  EXPECT_LT(RmsRangeError(p->points_C, o.true_range_m), rms_quadratic);
  // Every point stays on its ray.
  for (size_t i = 0; i < o.points_C.size(); ++i)
    EXPECT_LT((r->points_C[i].normalized() - o.points_C[i].normalized()).norm(), 1e-5);
}

TEST(RangeDenoise, KeepsTheTwoSidesOfAStepApart) {
  // Left half of the image at 1.0 m, right half at 1.15 m; 5 mm of noise.
  const RangeOf near_plane = Plane(Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, 0, 1.0f)), far_plane = Plane(Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, 0, 1.15f));
  const RangeOf step = [&](const Eigen::Vector3f& d) { return d.x() < 0 ? near_plane(d) : far_plane(d); };
  const Observed o = Observe(Rays(60), step, 0.005, 9);
  const auto r = DenoiseRanges(o.points_C, RangeDenoiseOptions{});
  ASSERT_TRUE(r.ok());
  ASSERT_GT(r->radius_m, 0.0);
  // No point is pulled towards the other side: every error stays within the noise.
  double worst = 0;
  for (size_t i = 0; i < o.points_C.size(); ++i)
    worst = std::max(worst, std::abs(r->points_C[i].norm() - o.true_range_m[i]));
  EXPECT_LT(worst, 0.02);
  EXPECT_LT(RmsRangeError(r->points_C, o.true_range_m), 0.0015);
}

TEST(RangeDenoise, PassesMissingPointsThroughAndValidates) {
  Observed o = Observe(Rays(40), Plane(Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0, 0, 1.0f)), 0.01, 3);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  o.points_C[10] = Eigen::Vector3f(nan, nan, nan);
  o.points_C[20] = Eigen::Vector3f(0.1f, 0.0f, -1.0f);  // behind the sensor
  const auto r = DenoiseRanges(o.points_C, RangeDenoiseOptions{});
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->points_C.size(), o.points_C.size());
  EXPECT_FALSE(r->points_C[10].allFinite());
  EXPECT_EQ(r->points_C[20], o.points_C[20]);

  RangeDenoiseOptions off;
  off.enabled = false;
  const auto same = DenoiseRanges(o.points_C, off);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->radius_m, 0.0);
  EXPECT_EQ(same->points_C[100], o.points_C[100]);

  EXPECT_TRUE(DenoiseRanges({}, RangeDenoiseOptions{}).ok());
  RangeDenoiseOptions bad;
  bad.target_sigma_m = 0;
  EXPECT_EQ(DenoiseRanges(o.points_C, bad).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage
