#include "core/render/noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/render/test/render_fixtures.h"

namespace vantage {
namespace {

RenderOutput RenderPlane(double d, const Pose3& X_WC = Pose3::Identity()) {
  static Renderer r;
  auto s = r.CreateScene();
  auto id = r.AddMesh(testing::FrontPlane(d));
  EXPECT_TRUE(s->AddInstance(*id, Pose3::Identity(), 1).ok());
  s->Commit();
  auto out = s->Render(PinholeCamera(), X_WC);
  EXPECT_TRUE(out.ok());
  return *out;
}

struct Moments {
  double mean = 0, sd = 0;
  int n = 0;
};

// Statistics of the range error along each ray (range = depth · |d|).
Moments RangeError(const RenderOutput& clean, const RenderOutput& noisy, const PinholeCamera& cam) {
  Moments m;
  double sum = 0, sum2 = 0;
  for (int v = 0; v < cam.height_px; ++v)
    for (int u = 0; u < cam.width_px; ++u) {
      const float a = clean.depth.at(u, v), b = noisy.depth.at(u, v);
      if (a <= 0 || b <= 0) continue;
      const double e = (b - a) * cam.RayDirection(u, v).norm();
      sum += e, sum2 += e * e, ++m.n;
    }
  m.mean = sum / m.n;
  m.sd = std::sqrt(sum2 / m.n - m.mean * m.mean);
  return m;
}

TEST(GaussianRayNoise, SampleStandardDeviationWithinFivePercent) {
  const PinholeCamera cam;
  const RenderOutput clean = RenderPlane(1.5);
  for (double sigma : {0.0005, 0.001, 0.01, 0.05}) {
    RenderOutput noisy = clean;
    NoiseOptions n;
    n.kind = NoiseKind::kGaussianRay;
    n.sigma_m = sigma;
    ASSERT_TRUE(ApplyDepthNoise(noisy, cam, n, 42).ok());
    const Moments m = RangeError(clean, noisy, cam);
    ASSERT_GE(m.n, 100000);  // >= 10^5 rays
    EXPECT_NEAR(m.sd, sigma, 0.05 * sigma) << "sigma " << sigma;
    EXPECT_NEAR(m.mean, 0.0, 5 * sigma / std::sqrt(m.n));
  }
}

TEST(GaussianRayNoise, SameSeedSameNoiseOtherSeedOtherNoise) {
  const PinholeCamera cam;
  const RenderOutput clean = RenderPlane(1.0);
  NoiseOptions n;
  n.kind = NoiseKind::kGaussianRay;
  RenderOutput a = clean, b = clean, c = clean;
  ASSERT_TRUE(ApplyDepthNoise(a, cam, n, 7).ok());
  ASSERT_TRUE(ApplyDepthNoise(b, cam, n, 7).ok());
  ASSERT_TRUE(ApplyDepthNoise(c, cam, n, 8).ok());
  EXPECT_EQ(a.depth.depth_m, b.depth.depth_m);
  EXPECT_NE(a.depth.depth_m, c.depth.depth_m);
}

TEST(StructuredLightNoise, GrowsWithDepthAsTheAxialModel) {
  const PinholeCamera cam;
  NoiseOptions n;
  n.kind = NoiseKind::kStructuredLight;
  n.disparity_step_px = 0;  // the smooth part only
  for (double d : {1.0, 2.5}) {
    const RenderOutput clean = RenderPlane(d);
    RenderOutput noisy = clean;
    ASSERT_TRUE(ApplyDepthNoise(noisy, cam, n, 1).ok());
    double sum2 = 0;
    int count = 0;
    for (size_t i = 0; i < clean.depth.depth_m.size(); ++i)
      if (noisy.depth.depth_m[i] > 0) {
        const double e = noisy.depth.depth_m[i] - clean.depth.depth_m[i];
        sum2 += e * e, ++count;
      }
    const double expected = n.axial_a_m + n.axial_b_per_m * (d - n.axial_c_m) * (d - n.axial_c_m);
    EXPECT_NEAR(std::sqrt(sum2 / count), expected, 0.05 * expected) << "depth " << d;
  }
}

TEST(StructuredLightNoise, QuantisesDisparity) {
  const PinholeCamera cam;
  NoiseOptions n;
  n.kind = NoiseKind::kStructuredLight;
  n.axial_a_m = n.axial_b_per_m = 0;  // quantisation alone
  RenderOutput out = RenderPlane(2.0);
  ASSERT_TRUE(ApplyDepthNoise(out, cam, n, 1).ok());
  // Every depth is f·B / (k · step) for an integer k.
  const double fb = cam.fx_px * n.baseline_m;
  for (size_t i = 0; i < out.depth.depth_m.size(); i += 997) {
    const double k = fb / out.depth.depth_m[i] / n.disparity_step_px;
    EXPECT_NEAR(k, std::round(k), 1e-2);
  }
}

TEST(GrazingDropout, DropsExactlyThePixelsSeenBeyondTheMaximumIncidence) {
  const PinholeCamera cam;
  const double max_incidence = 70.0 * std::numbers::pi / 180.0;
  NoiseOptions n;
  n.max_incidence_rad = max_incidence;
  // The plane seen head-on keeps every pixel (incidence <= 34° at the corners).
  RenderOutput head_on = RenderPlane(1.0);
  ASSERT_TRUE(ApplyDepthNoise(head_on, cam, n, 1).ok());
  EXPECT_EQ(head_on.depth.valid_count(), cam.pixel_count());
  // Tilted 75° about x, the incidence angle sweeps about 51°-99° over the rows:
  // a pixel survives exactly when its analytic incidence is below 70°.
  const Pose3 X_WC = MakePose(Mat3(Eigen::AngleAxisd(75.0 * std::numbers::pi / 180.0, Vec3::UnitX())), Vec3(0, 0, 0.9));
  const RenderOutput clean = RenderPlane(1.0, X_WC);
  RenderOutput dropped = clean;
  ASSERT_TRUE(ApplyDepthNoise(dropped, cam, n, 1).ok());
  int kept = 0, removed = 0, wrong = 0;
  for (int v = 0; v < cam.height_px; ++v)
    for (int u = 0; u < cam.width_px; ++u) {
      if (clean.depth.at(u, v) <= 0) continue;
      const Vec3 d_W = X_WC.linear() * cam.RayDirection(u, v);
      const double incidence = std::acos(std::abs(d_W.normalized().z()));  // plane normal is ±z
      if (std::abs(incidence - max_incidence) < 1e-3) continue;  // float rounding at the boundary
      const bool survives = dropped.depth.at(u, v) > 0;
      wrong += survives != (incidence < max_incidence);
      survives ? ++kept : ++removed;
    }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(kept, 1000);
  EXPECT_GT(removed, 1000);
}

TEST(NoiseOptions, RejectsBadValues) {
  const PinholeCamera cam;
  RenderOutput out = RenderPlane(1.0);
  NoiseOptions n;
  n.kind = NoiseKind::kGaussianRay;
  n.sigma_m = -1;
  EXPECT_EQ(ApplyDepthNoise(out, cam, n, 1).code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(ParseNoiseKind("pink").ok());
  EXPECT_EQ(*ParseNoiseKind("gaussian"), NoiseKind::kGaussianRay);
}

}  // namespace
}  // namespace vantage
