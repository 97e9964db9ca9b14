#include "core/render/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>

#include "core/mesh/primitives.h"
#include "core/render/test/render_fixtures.h"

namespace vantage {
namespace {

using testing::FrontPlane;

std::unique_ptr<RenderScene> SceneWith(Renderer& r, const TriangleMesh& m, const Pose3& X_WO = Pose3::Identity(),
                                       std::uint16_t label = 7) {
  auto s = r.CreateScene();
  auto id = r.AddMesh(m);
  EXPECT_TRUE(id.ok()) << id.status().ToString();
  EXPECT_TRUE(s->AddInstance(*id, X_WO, label).ok());
  s->Commit();
  return s;
}

TEST(Renderer, PlaneRendersAtItsDistanceInEveryPixel) {
  Renderer r;
  for (double d : {0.5, 1.0, 1.5, 3.0}) {
    auto s = SceneWith(r, FrontPlane(d));
    const PinholeCamera cam;
    auto out = s->Render(cam, Pose3::Identity());
    ASSERT_TRUE(out.ok()) << out.status().ToString();
    ASSERT_EQ(out->depth.depth_m.size(), 640u * 480u);
    double worst = 0;
    for (float z : out->depth.depth_m) worst = std::max(worst, std::abs(z - d));
    EXPECT_LT(worst, 1e-6) << "plane at " << d << " m";
    for (auto l : out->labels.labels) ASSERT_EQ(l, 7);
    // Facing the camera: incidence cosine = the cosine of each ray's angle to the axis.
    EXPECT_NEAR(out->cos_incidence[240 * 640 + 320], 1.0, 1e-4);
  }
}

TEST(Renderer, RotatedCameraSeesThePlaneAtItsOrthogonalDistance) {
  // The plane z = 2 seen by a camera at (0,0,0) tilted 20° about x: depth varies
  // along the rows as the analytic d / (cos t + y_n sin t).
  Renderer r;
  auto s = SceneWith(r, FrontPlane(2.0));
  const double t = 0.35;
  const Pose3 X_WC = MakePose(Mat3(Eigen::AngleAxisd(t, Vec3::UnitX())), Vec3::Zero());
  const PinholeCamera cam;
  auto out = s->Render(cam, X_WC);
  ASSERT_TRUE(out.ok());
  for (int v : {0, 100, 240, 479}) {
    const Vec3 d_C = cam.RayDirection(320, v);
    const Vec3 d_W = X_WC.linear() * d_C;
    const double expected_depth = 2.0 / d_W.z();  // t along d_C (d_C.z = 1)
    EXPECT_NEAR(out->depth.at(320, v), expected_depth, 2e-6 * expected_depth) << "row " << v;
  }
}

TEST(Renderer, SphereSilhouetteAndDepthMatchTheClosedForm) {
  Renderer r;
  const double radius = 0.2, D = 1.0;
  auto s = SceneWith(r, mesh::Sphere(radius, 96, 192), MakePose(Mat3::Identity(), Vec3(0, 0, D)), 3);
  const PinholeCamera cam;
  auto out = s->Render(cam, Pose3::Identity());
  ASSERT_TRUE(out.ok());
  int hits = 0, depth_checked = 0;
  double worst = 0;
  for (int v = 0; v < cam.height_px; ++v)
    for (int u = 0; u < cam.width_px; ++u) {
      const bool hit = out->labels.at(u, v) == 3;
      hits += hit;
      // Analytic ray-sphere: |t d − c|² = r², smallest t.
      const Vec3 d = cam.RayDirection(u, v);
      const Vec3 c(0, 0, D);
      const double a = d.squaredNorm(), b = -2 * d.dot(c), k = c.squaredNorm() - radius * radius;
      const double disc = b * b - 4 * a * k;
      const double miss_distance = c.cross(d).norm() / d.norm();
      if (miss_distance < radius - 0.005) {  // at least 5 mm inside the silhouette
        ASSERT_TRUE(hit) << u << "," << v;
        const double t = (-b - std::sqrt(disc)) / (2 * a);
        worst = std::max(worst, std::abs(out->depth.at(u, v) - t));
        ++depth_checked;
      }
    }
  // The silhouette of a sphere centred on the axis is a circle of image radius
  // f r / sqrt(D² − r²).
  const double R_px = cam.fx_px * radius / std::sqrt(D * D - radius * radius);
  EXPECT_NEAR(hits, M_PI * R_px * R_px, 0.01 * M_PI * R_px * R_px);
  EXPECT_GT(depth_checked, 0.9 * hits);
  // Tessellation error of the 96x192 sphere: r (1 − cos(π/96)) ≈ 0.1 mm.
  EXPECT_LT(worst, 2.5e-4);
}

TEST(Renderer, LabelsSayWhichInstanceWasHit) {
  Renderer r;
  auto s = r.CreateScene();
  auto box = r.AddMesh(mesh::Box({0.2, 0.2, 0.2}));
  ASSERT_TRUE(box.ok());
  ASSERT_TRUE(s->AddInstance(*box, MakePose(Mat3::Identity(), Vec3(-0.3, 0, 1.5)), 11).ok());
  ASSERT_TRUE(s->AddInstance(*box, MakePose(Mat3::Identity(), Vec3(0.3, 0, 1.5)), 12).ok());
  s->Commit();
  const PinholeCamera cam;
  auto out = s->Render(cam, Pose3::Identity());
  ASSERT_TRUE(out.ok());
  auto pixel_of = [&](const Vec3& p) { return cam.Project(p).value(); };
  const auto left = pixel_of(Vec3(-0.3, 0, 1.4)), right = pixel_of(Vec3(0.3, 0, 1.4));
  EXPECT_EQ(out->labels.at(std::lround(left.x()), std::lround(left.y())), 11);
  EXPECT_EQ(out->labels.at(std::lround(right.x()), std::lround(right.y())), 12);
  EXPECT_EQ(out->labels.at(320, 5), 0);  // background
  EXPECT_EQ(out->depth.at(320, 5), 0.0f);
  EXPECT_NEAR(out->depth.at(std::lround(left.x()), std::lround(left.y())), 1.4, 1e-5);
}

TEST(Renderer, MovingAnInstanceNeedsACommitAndMovesTheDepth) {
  Renderer r;
  auto s = SceneWith(r, FrontPlane(1.0));
  ASSERT_TRUE(s->SetPose(0, MakePose(Mat3::Identity(), Vec3(0, 0, 0.5))).ok());
  EXPECT_EQ(s->Render(PinholeCamera(), Pose3::Identity()).status().code(), StatusCode::kFailedPrecondition);
  s->Commit();
  auto out = s->Render(PinholeCamera(), Pose3::Identity());
  ASSERT_TRUE(out.ok());
  EXPECT_NEAR(out->depth.at(100, 100), 1.5, 1e-6);
  ASSERT_TRUE(s->SetVisible(0, false).ok());
  s->Commit();
  out = s->Render(PinholeCamera(), Pose3::Identity());
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->depth.valid_count(), 0);
}

TEST(Renderer, ThreadsGiveTheSameImageAndConcurrentRendersAreSafe) {
  Renderer r;
  auto s = r.CreateScene();
  auto sphere = r.AddMesh(mesh::Sphere(0.1));
  auto plane = r.AddMesh(FrontPlane(2.0));
  ASSERT_TRUE(s->AddInstance(*plane, Pose3::Identity(), 1).ok());
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(s->AddInstance(*sphere, MakePose(Mat3::Identity(), Vec3(-0.4 + 0.2 * i, 0.1 * i - 0.2, 1.0 + 0.1 * i)), 2 + i).ok());
  s->Commit();
  const PinholeCamera cam;
  auto single = s->Render(cam, Pose3::Identity());
  ASSERT_TRUE(single.ok());
  RenderOptions two;
  two.num_threads = 2;
  auto parallel = s->Render(cam, Pose3::Identity(), two);
  ASSERT_TRUE(parallel.ok());
  EXPECT_EQ(single->depth.depth_m, parallel->depth.depth_m);
  EXPECT_EQ(single->labels.labels, parallel->labels.labels);

  std::vector<std::thread> threads;
  std::vector<bool> same(4, false);
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      auto out = s->Render(cam, Pose3::Identity());
      same[t] = out.ok() && out->depth.depth_m == single->depth.depth_m;
    });
  for (auto& t : threads) t.join();
  for (int t = 0; t < 4; ++t) EXPECT_TRUE(same[t]) << "thread " << t;
}

TEST(Renderer, RejectsBadInput) {
  Renderer r;
  auto s = SceneWith(r, FrontPlane(1.0));
  PinholeCamera zero_f;
  zero_f.fx_px = 0;
  auto out = s->Render(zero_f, Pose3::Identity());
  EXPECT_EQ(out.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("fx_px"), std::string::npos);

  PinholeCamera zero_size;
  zero_size.width_px = 0;
  EXPECT_NE(s->Render(zero_size, Pose3::Identity()).status().message().find("width_px"), std::string::npos);

  Pose3 nan_pose = Pose3::Identity();
  nan_pose.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s->Render(PinholeCamera(), nan_pose).status().code(), StatusCode::kInvalidArgument);

  TriangleMesh bad = mesh::Box({1, 1, 1});
  bad.vertices_m[3].x() = std::numeric_limits<float>::quiet_NaN();
  auto id = r.AddMesh(bad);
  EXPECT_EQ(id.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(id.status().message().find("vertex 3"), std::string::npos) << id.status().message();
  EXPECT_EQ(r.AddMesh(TriangleMesh()).status().code(), StatusCode::kInvalidArgument);

  EXPECT_EQ(s->AddInstance(99, Pose3::Identity(), 1).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(s->AddInstance(0, Pose3::Identity(), 0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s->SetPose(5, Pose3::Identity()).code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace vantage
