// Pose alternatives (pose_alternatives.h) on a mug: a cylinder about the
// object's z axis with a box handle on its side, seen from 45° above.
#include "core/recognition/pose_alternatives.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/mesh/mesh.h"
#include "core/mesh/primitives.h"
#include "core/render/depth_image.h"
#include "core/render/renderer.h"

namespace vantage {
namespace {

struct MugScene {
  TriangleMesh mug;
  PointIndex model_O{{}};
  std::vector<Eigen::Vector3f> normals_O;
  Pose3 X_CO;
  std::vector<Eigen::Vector3f> points_C;
  MugScene() {
    mug = mesh::Cylinder(0.05, 0.12, 48);
    mug.Append(mesh::Box({0.05, 0.02, 0.07}), MakePose(Mat3::Identity(), Vec3(0.07, 0, 0.06)));  // the handle
    const SurfaceSamples samples = SampleSurface(mug, 6000, 1);
    model_O = PointIndex(samples.points_m);
    normals_O = samples.normals;
    // The camera 0.8 m away, looking 45° down at the mug; the handle points to the camera's right.
    const Mat3 R_CO = Eigen::AngleAxisd(3 * M_PI / 4, Vec3::UnitX()).toRotationMatrix();  // object z: up in the image, away
    X_CO = MakePose(R_CO, Vec3(0, 0.05, 0.8));
    Renderer renderer;
    const int id = *renderer.AddMesh(mug);
    auto scene = renderer.CreateScene();
    EXPECT_TRUE(scene->AddInstance(id, X_CO, 1).ok());
    scene->Commit();
    const PinholeCamera camera;
    auto out = scene->Render(camera, Pose3::Identity());
    EXPECT_TRUE(out.ok());
    if (!out.ok()) return;
    for (const auto& p : DepthToCloud(out->depth, camera).points_C)
      if (std::isfinite(p.x())) points_C.push_back(p);
  }
  // X_CO turned by `angle` about the mug's own axis (through the body's centre line).
  Pose3 TurnedAboutTheBody(double angle_rad) const {
    const Vec3 axis_C = X_CO.linear().col(2);
    const Vec3 on_axis_C = X_CO.translation();
    const Mat3 R = Eigen::AngleAxisd(angle_rad, axis_C).toRotationMatrix();
    return MakePose(R * X_CO.linear(), on_axis_C + R * (X_CO.translation() - on_axis_C));
  }
};

TEST(PoseAlternatives, FindTheHandleOfAMugWhoseBodyFitsAtAnyTurn) {
  MugScene s;
  ASSERT_GT(s.points_C.size(), 1000u);
  const double r = 0.006;
  const int truth = CountInliers(s.points_C, s.model_O, s.X_CO, r);
  EXPECT_GT(truth, 0.99 * s.points_C.size());  // the true pose explains (nearly) every point
  for (double turn_deg : {135.0, -100.0, 180.0}) {
    SCOPED_TRACE(testing::Message() << "turned by " << turn_deg << "°");
    const Pose3 wrong = s.TurnedAboutTheBody(turn_deg * M_PI / 180);
    const int wrong_inliers = CountInliers(s.points_C, s.model_O, wrong, r);
    ASSERT_LT(wrong_inliers, 0.95 * truth);  // the handle's points are left unexplained
    auto alternatives = BetterPoseAlternatives(s.points_C, s.model_O, wrong, PoseAlternativesOptions(), &s.normals_O);
    ASSERT_TRUE(alternatives.ok()) << alternatives.status().ToString();
    ASSERT_FALSE(alternatives->empty());
    const PoseAlternative& best = alternatives->front();
    EXPECT_GT(best.inliers, wrong_inliers);
    EXPECT_LT(RotationAngle(best.X_CO.linear(), s.X_CO.linear()) * 180 / M_PI, 8.0);
    EXPECT_LT((best.X_CO.translation() - s.X_CO.translation()).norm(), 0.01);
    for (size_t i = 1; i < alternatives->size(); ++i) EXPECT_LE((*alternatives)[i].inliers, best.inliers);
  }
}

TEST(PoseAlternatives, TryNothingWhenThePoseExplainsAlmostEveryPoint) {
  MugScene s;
  ASSERT_GT(s.points_C.size(), 1000u);
  auto alternatives = BetterPoseAlternatives(s.points_C, s.model_O, s.X_CO, PoseAlternativesOptions(), &s.normals_O);
  ASSERT_TRUE(alternatives.ok());
  EXPECT_TRUE(alternatives->empty());
  // A pose that explains nothing has no pivot: nothing either.
  const Pose3 far = MakePose(Mat3::Identity(), Vec3(5, 5, 5));
  auto none = BetterPoseAlternatives(s.points_C, s.model_O, far);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
  PoseAlternativesOptions bad;
  bad.yaw_steps = -1;
  EXPECT_EQ(BetterPoseAlternatives(s.points_C, s.model_O, s.X_CO, bad).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage
