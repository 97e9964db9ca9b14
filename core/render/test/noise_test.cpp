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

// A synthetic step edge: a nearer rectangle (columns [kLeft, kRight), rows
// [kTop, kBottom)) at z_near in front of a wall at z_far. No incidence angles.
constexpr int kLeft = 300, kRight = 400, kTop = 200, kBottom = 280;
RenderOutput StepEdge(double z_near, double z_far) {
  const PinholeCamera cam;
  RenderOutput out;
  out.depth.width_px = out.labels.width_px = cam.width_px;
  out.depth.height_px = out.labels.height_px = cam.height_px;
  out.depth.depth_m.assign(static_cast<size_t>(cam.width_px) * cam.height_px, static_cast<float>(z_far));
  out.labels.labels.assign(out.depth.depth_m.size(), 1);
  for (int v = kTop; v < kBottom; ++v)
    for (int u = kLeft; u < kRight; ++u) {
      out.depth.depth_m[static_cast<size_t>(v) * cam.width_px + u] = static_cast<float>(z_near);
      out.labels.labels[static_cast<size_t>(v) * cam.width_px + u] = 2;
    }
  return out;
}

// The Kinect model with every effect off; tests turn one on.
NoiseOptions KinectOff() {
  NoiseOptions n = NoiseOptions::Kinect();
  n.max_incidence_rad = std::numbers::pi / 2;
  n.axial_a_m = n.axial_b_per_m = n.axial_angle_m = 0;
  n.disparity_step_px = 0;
  n.lateral_a_px = n.lateral_b_px = 0;
  n.projector_side = 0;
  n.mixed_pixel_probability = n.dropout_probability = 0;
  return n;
}

TEST(KinectNoise, ProjectorShadowIsTheDisparityStepWideOnTheProjectorsSide) {
  const PinholeCamera cam;
  const double z_near = 1.0, z_far = 1.5;
  for (int side : {1, -1}) {
    NoiseOptions n = KinectOff();
    n.projector_side = side;
    RenderOutput out = StepEdge(z_near, z_far);
    ASSERT_TRUE(ApplyDepthNoise(out, cam, n, 1).ok());
    // Width f·B·(1/z_near − 1/z_far) = 525 · 0.075 / 3 = 13.1 pixels.
    const int width = static_cast<int>(std::floor(cam.fx_px * n.baseline_m * (1 / z_near - 1 / z_far)));
    ASSERT_EQ(width, 13);
    // Projector at +x: shadow left of the rectangle; at −x: right of it.
    const int first = side > 0 ? kLeft - width : kRight, last = side > 0 ? kLeft - 1 : kRight + width - 1;
    int wrong = 0;
    for (int v = 0; v < cam.height_px; ++v)
      for (int u = 0; u < cam.width_px; ++u) {
        const bool shadowed = v >= kTop && v < kBottom && u >= first && u <= last;
        const float z = out.depth.at(u, v);
        wrong += shadowed ? (z != 0 || out.labels.at(u, v) != 0) : (z == 0);
      }
    EXPECT_EQ(wrong, 0) << "side " << side;
  }
}

TEST(KinectNoise, AxialSpreadFollowsTheFormulaWithDisparitySteps) {
  // A plane facing the camera: the depth error has σ_z(z)² plus the
  // quantisation's Δz²/12, Δz = z²·step / (f·B); a share dropout_probability
  // of the pixels is missing.
  const PinholeCamera cam;
  const NoiseOptions n = NoiseOptions::Kinect();
  for (double d : {1.0, 1.5}) {
    const RenderOutput clean = RenderPlane(d);
    RenderOutput noisy = clean;
    ASSERT_TRUE(ApplyDepthNoise(noisy, cam, n, 3).ok());
    double sum2 = 0;
    int count = 0, dropped = 0, total = 0;
    for (size_t i = 0; i < clean.depth.depth_m.size(); ++i) {
      if (clean.depth.depth_m[i] <= 0) continue;
      ++total;
      if (noisy.depth.depth_m[i] <= 0) {
        ++dropped;
        continue;
      }
      const double e = noisy.depth.depth_m[i] - clean.depth.depth_m[i];
      sum2 += e * e, ++count;
    }
    const double sigma_z = n.axial_a_m + n.axial_b_per_m * (d - n.axial_c_m) * (d - n.axial_c_m);
    const double step_m = d * d * n.disparity_step_px / (cam.fx_px * n.baseline_m);
    const double expected = std::sqrt(sigma_z * sigma_z + step_m * step_m / 12);
    EXPECT_NEAR(std::sqrt(sum2 / count), expected, 0.1 * expected) << "depth " << d;
    const double p = n.dropout_probability, sd = std::sqrt(p * (1 - p) / total);
    EXPECT_NEAR(static_cast<double>(dropped) / total, p, 5 * sd) << "depth " << d;
  }
}

TEST(KinectNoise, MixedPixelsLieBetweenTheSidesAndOnlyBesideEdges) {
  const PinholeCamera cam;
  for (double p : {0.0, 1.0}) {
    NoiseOptions n = KinectOff();
    n.mixed_pixel_probability = p;
    RenderOutput out = StepEdge(1.0, 1.5);
    ASSERT_TRUE(ApplyDepthNoise(out, cam, n, 5).ok());
    int mixed = 0, away = 0;
    for (int v = 0; v < cam.height_px; ++v)
      for (int u = 0; u < cam.width_px; ++u) {
        const float z = out.depth.at(u, v);
        if (z == 1.0f || z == 1.5f) continue;
        ++mixed;
        EXPECT_TRUE(z > 1.0f && z < 1.5f) << z;
        const bool beside = u >= kLeft - 1 && u <= kRight && v >= kTop - 1 && v <= kBottom;
        const bool inner = u >= kLeft + 1 && u < kRight - 1 && v >= kTop + 1 && v < kBottom - 1;
        away += !beside || inner;
      }
    EXPECT_EQ(away, 0);
    if (p == 0) EXPECT_EQ(mixed, 0);
    else EXPECT_GT(mixed, 2 * (kRight - kLeft + kBottom - kTop));  // both sides of the whole outline, about
  }
}

TEST(KinectNoise, LateralNoiseMakesEdgesJaggedAndLeavesFlatPartsAlone) {
  const PinholeCamera cam;
  NoiseOptions n = KinectOff();
  n.lateral_a_px = 0.8;
  const RenderOutput clean = StepEdge(1.0, 1.5);
  RenderOutput out = clean;
  ASSERT_TRUE(ApplyDepthNoise(out, cam, n, 9).ok());
  int changed = 0, far_from_edge = 0;
  for (int v = 0; v < cam.height_px; ++v)
    for (int u = 0; u < cam.width_px; ++u) {
      if (out.depth.at(u, v) == clean.depth.at(u, v)) continue;
      ++changed;
      // The label moves with the depth it was read from.
      EXPECT_EQ(out.labels.at(u, v), out.depth.at(u, v) == 1.0f ? 2 : 1);
      const int du = std::min(std::abs(u - kLeft), std::abs(u - kRight));
      const int dv = std::min(std::abs(v - kTop), std::abs(v - kBottom));
      far_from_edge += std::min(du, dv) > 6;  // 7.5 σ
    }
  EXPECT_GT(changed, 100);
  EXPECT_EQ(far_from_edge, 0);
  // Same seed, same image.
  RenderOutput again = clean;
  ASSERT_TRUE(ApplyDepthNoise(again, cam, n, 9).ok());
  EXPECT_EQ(again.depth.depth_m, out.depth.depth_m);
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
  EXPECT_EQ(*ParseNoiseKind("kinect"), NoiseKind::kKinect);
  EXPECT_STREQ(NoiseKindName(NoiseKind::kKinect), "kinect");
  NoiseOptions k = NoiseOptions::Kinect();
  k.projector_side = 2;
  EXPECT_EQ(ApplyDepthNoise(out, cam, k, 1).code(), StatusCode::kInvalidArgument);
  k = NoiseOptions::Kinect();
  k.mixed_pixel_probability = 1.5;
  EXPECT_EQ(ApplyDepthNoise(out, cam, k, 1).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage
