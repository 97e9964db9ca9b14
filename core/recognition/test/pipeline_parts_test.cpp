// Tests of the pipeline's parts on constructed cases with known answers.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>

#include "core/common/random.h"
#include "core/mesh/object_database.h"
#include "core/mesh/primitives.h"
#include "core/recognition/features.h"
#include "core/recognition/grouping.h"
#include "core/recognition/icp.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/verification.h"
#include "core/render/renderer.h"

namespace vantage {
namespace {

std::vector<Eigen::Vector3f> RenderPoints(const Renderer& r, int mesh, const Pose3& X_CO, const PinholeCamera& cam,
                                          DepthImage* depth_out = nullptr) {
  auto scene = r.CreateScene();
  EXPECT_TRUE(scene->AddInstance(mesh, X_CO, 1).ok());
  scene->Commit();
  auto out = scene->Render(cam, Pose3::Identity());
  EXPECT_TRUE(out.ok());
  if (depth_out) *depth_out = out->depth;
  std::vector<Eigen::Vector3f> pts;
  for (const auto& p : DepthToCloud(out->depth, cam).points_C)
    if (std::isfinite(p.z())) pts.push_back(p);
  return pts;
}

TEST(VoxelDownsample, CentroidsOfTheOccupiedVoxelsInLinearIndexOrder) {
  // The definition (PCL's VoxelGrid): voxel (i, j, k) = floor(p / leaf) minus
  // the floor of the cloud's minimum; one centroid per occupied voxel, in
  // ascending i + nx (j + ny k).
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-0.4f, 0.7f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 20000; ++i) pts.emplace_back(u(rng), 0.3f * u(rng), 1.0f + u(rng));
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3f near = pts[i] + Eigen::Vector3f(1e-4f, 0, 0);  // voxels shared by several points
    pts.push_back(near);
  }
  pts[5] = Eigen::Vector3f(std::numeric_limits<float>::quiet_NaN(), 0, 0);
  const float leaf = 0.01f, inv = 1.0f / leaf;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
  for (const auto& p : pts)
    if (p.allFinite()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  std::map<std::int64_t, std::pair<Eigen::Vector3d, int>> voxels;
  const Eigen::Vector3f min_b = (lo * inv).array().floor();
  const Eigen::Vector3f n = ((hi * inv).array().floor() - min_b.array()) + 1.0f;
  for (const auto& p : pts) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3f ijk = (p * inv).array().floor() - min_b.array();
    const std::int64_t index = static_cast<std::int64_t>(ijk.x() + n.x() * (ijk.y() + n.y() * ijk.z()));
    auto& v = voxels.try_emplace(index, Eigen::Vector3d::Zero(), 0).first->second;
    v.first += p.cast<double>();
    ++v.second;
  }
  const std::vector<Eigen::Vector3f> got = VoxelDownsample(pts, leaf);
  ASSERT_EQ(got.size(), voxels.size());
  size_t k = 0;
  for (const auto& [index, v] : voxels) {
    EXPECT_LT((got[k].cast<double>() - v.first / v.second).norm(), 1e-6) << "voxel " << index;
    ++k;
  }
  // Leaf 0: every finite point, in order.
  EXPECT_EQ(VoxelDownsample(pts, 0).size(), pts.size() - 1);
  EXPECT_TRUE(VoxelDownsample({}, leaf).empty());
}

TEST(Features, ShotAndFpfhOnARenderedObject) {
  Renderer r;
  const int mesh = *r.AddMesh(ObjectDatabase::Builtin().Find("watercan")->mesh);
  const auto pts = RenderPoints(r, mesh, MakePose(RotationFromYawPitchRoll(0.4, 0, -1.9), Vec3(0, 0, 0.9)), PinholeCamera());
  ASSERT_GT(pts.size(), 1000u);
  for (DescriptorKind kind : {DescriptorKind::kShot, DescriptorKind::kFpfh}) {
    FeatureOptions o;
    o.kind = kind;
    auto f = ComputeFeatures(VoxelDownsample(pts, 0.003), o);
    ASSERT_TRUE(f.ok()) << f.status().ToString();
    EXPECT_GT(f->size(), 20) << DescriptorKindName(kind);
    EXPECT_LE(f->size(), o.max_keypoints);
    EXPECT_EQ(f->descriptors.cols(), DescriptorDimension(kind));
    EXPECT_EQ(f->descriptors.rows(), f->size());
    EXPECT_TRUE(f->descriptors.allFinite());
  }
}

TEST(Features, EmptyCloudHasNoFeaturesAndBadOptionsAreErrors) {
  auto f = ComputeFeatures({}, FeatureOptions());
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f->size(), 0);
  FeatureOptions bad;
  bad.descriptor_radius_m = 0;
  EXPECT_EQ(ComputeFeatures({}, bad).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(ParseDescriptorKind("sift").ok());
}

TEST(Segmentation, FindsTheTableAndOneClusterPerObject) {
  // A table plane z = 0 seen from above-front, and two boxes standing on it.
  Renderer r;
  auto scene = r.CreateScene();
  const int table = *r.AddMesh(mesh::Box({2, 2, 0.02}));
  const int box = *r.AddMesh(mesh::Box({0.1, 0.1, 0.15}));
  ASSERT_TRUE(scene->AddInstance(table, MakePose(Mat3::Identity(), Vec3(0, 0, -0.01)), 1).ok());
  ASSERT_TRUE(scene->AddInstance(box, MakePose(Mat3::Identity(), Vec3(-0.2, 0, 0.075)), 2).ok());
  ASSERT_TRUE(scene->AddInstance(box, MakePose(Mat3::Identity(), Vec3(0.2, 0.1, 0.075)), 3).ok());
  scene->Commit();
  const PinholeCamera cam;
  const Pose3 X_WC = LookAt(Vec3(-0.9, 0, 0.7), Vec3(0, 0, 0));
  auto out = scene->Render(cam, X_WC);
  ASSERT_TRUE(out.ok());
  std::vector<Eigen::Vector3f> pts;
  for (const auto& p : DepthToCloud(out->depth, cam).points_C)
    if (std::isfinite(p.z())) pts.push_back(p);
  auto seg = SegmentTabletop(pts, SegmentationOptions());
  ASSERT_TRUE(seg.ok()) << seg.status().ToString();
  EXPECT_TRUE(seg->plane_found);
  // The plane normal in W is +z.
  const Vec3 n_W = X_WC.linear() * seg->plane.head<3>().cast<double>();
  EXPECT_GT(std::abs(n_W.z()), 0.99);
  ASSERT_EQ(seg->clusters.size(), 2u);
  for (const auto& c : seg->clusters) {
    const Vec3 c_W = X_WC * c.centroid.cast<double>();
    const bool left = (c_W.head<2>() - Eigen::Vector2d(-0.2, 0)).norm() < 0.06;
    const bool right = (c_W.head<2>() - Eigen::Vector2d(0.2, 0.1)).norm() < 0.06;
    EXPECT_TRUE(left || right) << c_W.transpose();
  }
}

TEST(Grouping, KeepsConsistentMatchesAndRecoversThePose) {
  RandomEngine rng = MakeEngine(3);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  std::vector<Eigen::Vector3f> model, scene;
  const Pose3 X_SM = MakePose(RotationFromYawPitchRoll(0.7, -0.3, 0.2), Vec3(0.1, -0.05, 0.8));
  for (int i = 0; i < 30; ++i) {
    model.emplace_back(u(rng), u(rng), u(rng));
    scene.push_back((X_SM.cast<float>() * model.back()));
  }
  std::vector<Correspondence> corrs;
  for (int i = 0; i < 20; ++i) corrs.push_back({i, i, 0.01f});
  // Ten wrong matches: model point i paired with an unrelated scene point.
  for (int i = 20; i < 30; ++i) corrs.push_back({i, (i * 7) % 20, 0.01f});
  GroupingOptions opt;
  opt.consistency_m = 0.005;
  auto groups = GroupCorrespondences(model, scene, corrs, opt);
  ASSERT_TRUE(groups.ok()) << groups.status().ToString();
  ASSERT_FALSE(groups->empty());
  const PoseGroup& best = groups->front();
  EXPECT_GE(best.members.size(), 18u);
  for (const auto& m : best.members) EXPECT_EQ(m.model, m.scene) << "an inconsistent match was kept";
  EXPECT_LT((best.X_SM.translation() - X_SM.translation()).norm(), 1e-3);
  EXPECT_LT(RotationAngle(best.X_SM.linear(), X_SM.linear()), 1e-3);
}

TEST(MatchDescriptors, FindsTheNearestAndDropsFarOnes) {
  Eigen::MatrixXf model(3, 2), scene(2, 2);
  model << 0, 0, 1, 0, 0, 1;
  scene << 0.9f, 0.1f, 5, 5;
  const auto c = MatchDescriptors(model, scene, 0.25f);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].model, 1);
  EXPECT_EQ(c[0].scene, 0);
  EXPECT_NEAR(c[0].descriptor_distance_sq, 0.02f, 1e-5);
}

TEST(Icp, RecoversAKnownPerturbation) {
  const ObjectModel& m = *ObjectDatabase::Builtin().Find("impactwrench");
  const SurfaceSamples samples = SampleSurface(m.mesh, 4000, 1);
  PointIndex target(samples.points_m);
  // Source: a partial view (points with x > 0) moved by a known transform.
  const Pose3 X_true = MakePose(RotationFromYawPitchRoll(0.08, -0.05, 0.06), Vec3(0.012, -0.008, 0.01));
  std::vector<Eigen::Vector3f> source;
  const Eigen::Isometry3f X_inv = X_true.inverse().cast<float>();
  for (const auto& p : SampleSurface(m.mesh, 1500, 2).points_m)
    if (p.x() > -0.02f) source.push_back(X_inv * p);
  auto r = AlignIcp(source, target, Pose3::Identity());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT((r->X_TS.translation() - X_true.translation()).norm(), 0.002);
  EXPECT_LT(RotationAngle(r->X_TS.linear(), X_true.linear()) * 180 / M_PI, 1.0);
  EXPECT_GT(r->inlier_fraction, 0.7);  // of source points within 4 mm of a (sparse, ~5 mm apart) target sample
  EXPECT_LT(r->rmse_m, 0.003);
}

TEST(Icp, RejectsBadInput) {
  PointIndex target({{0, 0, 0}});
  EXPECT_EQ(AlignIcp({}, target, Pose3::Identity()).status().code(), StatusCode::kInvalidArgument);
  Pose3 nan = Pose3::Identity();
  nan.translation().x() = NAN;
  std::vector<Eigen::Vector3f> pts(20, Eigen::Vector3f::Zero());
  EXPECT_EQ(AlignIcp(pts, PointIndex(pts), nan).status().code(), StatusCode::kInvalidArgument);
}

// The observed scene of the verification tests: the watercan in front of a
// back wall, seen by the default camera at the origin.
struct CanBeforeWall {
  Renderer renderer;
  int can = -1;
  Pose3 X_CO = MakePose(RotationFromYawPitchRoll(0.3, 0, -1.6), Vec3(0, 0.05, 1.0));
  PinholeCamera camera;
  DepthImage observed;
  CanBeforeWall() {
    can = *renderer.AddMesh(ObjectDatabase::Builtin().Find("watercan")->mesh);
    const int wall = *renderer.AddMesh(mesh::Box({3, 3, 0.02}));
    auto scene = renderer.CreateScene();
    EXPECT_TRUE(scene->AddInstance(can, X_CO, 1).ok());
    EXPECT_TRUE(scene->AddInstance(wall, MakePose(Mat3::Identity(), Vec3(0, 0, 1.6)), 2).ok());
    scene->Commit();
    auto out = scene->Render(camera, Pose3::Identity());
    EXPECT_TRUE(out.ok());
    if (out.ok()) observed = out->depth;
  }
};

TEST(Verification, AcceptsTheTruthAndRejectsAHypothesisThatHidesObservedPoints) {
  CanBeforeWall s;
  Renderer& r = s.renderer;
  const int can = s.can;
  const Pose3 X_CO = s.X_CO;
  const PinholeCamera& cam = s.camera;
  ASSERT_GT(s.observed.depth_m.size(), 0u);

  const Pose3 shifted = MakePose(X_CO.linear(), Vec3(0.3, 0.05, 1.0));    // beside the can, in front of the wall
  const Pose3 in_front = MakePose(X_CO.linear(), Vec3(0, 0.05, 0.7));     // 30 cm closer: would hide the can
  auto v = VerifyHypotheses(s.observed, cam, r, {{can, X_CO}, {can, shifted}, {can, in_front}});
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_TRUE((*v)[0].accepted);
  EXPECT_TRUE((*v)[0].kept);
  EXPECT_GT((*v)[0].support_fraction(), 0.9);
  EXPECT_FALSE((*v)[1].accepted);
  EXPECT_FALSE((*v)[2].accepted);
  EXPECT_GT((*v)[2].occluding_px, (*v)[2].rendered_px / 2);

  // Two copies of the true hypothesis conflict: only one survives.
  auto dup = VerifyHypotheses(s.observed, cam, r, {{can, X_CO}, {can, X_CO}});
  ASSERT_TRUE(dup.ok());
  EXPECT_NE((*dup)[0].kept, (*dup)[1].kept);

  DepthImage wrong = s.observed;
  wrong.width_px = 10;
  EXPECT_EQ(VerifyHypotheses(wrong, cam, r, {}).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage

namespace vantage {
namespace {
TEST(Icp, PointToPlaneRecoversAKnownPerturbationExactly) {
  const ObjectModel& m = *ObjectDatabase::Builtin().Find("watercan");
  const SurfaceSamples samples = SampleSurface(m.mesh, 8000, 1);
  PointIndex target(samples.points_m);
  const Pose3 X_true = MakePose(RotationFromYawPitchRoll(0.1, 0.05, -0.06), Vec3(-0.01, 0.015, 0.005));
  std::vector<Eigen::Vector3f> source;
  const Eigen::Isometry3f X_inv = X_true.inverse().cast<float>();
  for (const auto& p : SampleSurface(m.mesh, 1000, 2).points_m)
    if (p.y() > 0) source.push_back(X_inv * p);  // half the object, like one view
  auto r = AlignIcp(source, target, Pose3::Identity(), IcpOptions(), &samples.normals);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT((r->X_TS.translation() - X_true.translation()).norm(), 0.001);
  EXPECT_LT(RotationAngle(r->X_TS.linear(), X_true.linear()) * 180 / M_PI, 0.5);
  std::vector<Eigen::Vector3f> wrong_count(3, Eigen::Vector3f::UnitZ());
  EXPECT_EQ(AlignIcp(source, target, Pose3::Identity(), IcpOptions(), &wrong_count).status().code(),
            StatusCode::kInvalidArgument);
}
}  // namespace
}  // namespace vantage

namespace vantage {
namespace {
// Rendering only the window a hypothesis' bounding sphere projects to changes
// nothing: every count equals that of the whole-image rendering, also for a
// hypothesis cut by the image border, one close to the camera and one behind
// it, on one thread or several.
TEST(Verification, TheBoundingWindowGivesTheSameCountsAsTheWholeImage) {
  CanBeforeWall s;
  Renderer& r = s.renderer;
  const ObjectModel& model = *ObjectDatabase::Builtin().Find("watercan");
  const int can = s.can;
  const Pose3 X_CO = s.X_CO;
  const PinholeCamera& cam = s.camera;
  ASSERT_GT(s.observed.depth_m.size(), 0u);

  const auto box = model.mesh.Bounds();
  const Vec3 centre_O = box.center_m();
  const double radius = 0.5 * box.size_m().norm();
  const std::vector<Pose3> poses = {X_CO,
                                    MakePose(X_CO.linear(), Vec3(0.05, 0.0, 1.02)),
                                    MakePose(X_CO.linear(), Vec3(0.55, 0.05, 1.0)),   // cut by the right border
                                    MakePose(X_CO.linear(), Vec3(0, 0.05, 0.25)),     // the sphere nearly reaches the camera
                                    MakePose(X_CO.linear(), Vec3(0, 0.05, -1.0))};    // behind the camera
  std::vector<HypothesisToVerify> whole, windowed;
  for (const Pose3& p : poses) {
    whole.push_back({can, p});
    windowed.push_back({can, p, centre_O, radius});
  }
  for (int threads : {1, 2}) {
    VerificationOptions o;
    o.num_threads = threads;
    auto a = VerifyHypotheses(s.observed, cam, r, whole, o);
    auto b = VerifyHypotheses(s.observed, cam, r, windowed, o);
    ASSERT_TRUE(a.ok() && b.ok());
    for (size_t h = 0; h < poses.size(); ++h) {
      SCOPED_TRACE(testing::Message() << "hypothesis " << h << ", " << threads << " threads");
      EXPECT_EQ((*a)[h].rendered_px, (*b)[h].rendered_px);
      EXPECT_EQ((*a)[h].support_px, (*b)[h].support_px);
      EXPECT_EQ((*a)[h].occluding_px, (*b)[h].occluding_px);
      EXPECT_EQ((*a)[h].kept, (*b)[h].kept);
    }
    EXPECT_GT((*a)[0].rendered_px, 100);
    EXPECT_GT((*a)[2].rendered_px, 0);  // partly in the image
    EXPECT_EQ((*a)[4].rendered_px, 0);
  }
}
}  // namespace
}  // namespace vantage

namespace vantage {
namespace {
// A thin plate whose front face lies exactly on the wall explains every pixel
// it covers, but the wall goes on past all its edges: the continuation test
// rejects it. The can's edges step back to the wall: it passes.
TEST(Verification, RejectsAHypothesisWhoseExplainedSurfaceGoesOnPastItsEdges) {
  CanBeforeWall s;
  ASSERT_GT(s.observed.depth_m.size(), 0u);
  const int plate = *s.renderer.AddMesh(mesh::Box({0.2, 0.2, 0.02}));
  // The wall (2 cm thick, centred at 1.6 m) faces the camera at z = 1.59 m; so does the plate's front face.
  const Pose3 X_CP = MakePose(Mat3::Identity(), Vec3(-0.6, -0.2, 1.6));
  VerificationOptions off;
  off.max_continuation = 1.0;
  auto without = VerifyHypotheses(s.observed, s.camera, s.renderer, {{s.can, s.X_CO}, {plate, X_CP}}, off);
  ASSERT_TRUE(without.ok()) << without.status().ToString();
  EXPECT_GT((*without)[1].support_fraction(), 0.95);
  EXPECT_TRUE((*without)[1].accepted);  // support and occlusion alone cannot tell
  auto with = VerifyHypotheses(s.observed, s.camera, s.renderer, {{s.can, s.X_CO}, {plate, X_CP}});
  ASSERT_TRUE(with.ok());
  const VerificationOptions defaults;
  EXPECT_GT((*with)[1].continuation(defaults.min_edges), 0.9);
  EXPECT_FALSE((*with)[1].accepted);
  EXPECT_LT((*with)[0].continuation(defaults.min_edges), 0.05);
  EXPECT_TRUE((*with)[0].kept);
  // Counting is unchanged by the test.
  EXPECT_EQ((*with)[1].support_px, (*without)[1].support_px);
  EXPECT_EQ((*with)[1].edges, (*without)[1].edges);
}

// With the wall declared the "table" (plane z = 1.6 m in the camera frame,
// the camera on its positive side), a can pushed 5 cm past the true pose
// reaches through it by the depth its deepest vertex is behind the plane;
// the truth does not reach it, and a can centred behind the plane is not tested.
TEST(Verification, RejectsAHypothesisThatReachesThroughTheTable) {
  CanBeforeWall s;
  ASSERT_GT(s.observed.depth_m.size(), 0u);
  const ObjectModel& model = *ObjectDatabase::Builtin().Find("watercan");
  const std::vector<Eigen::Vector3f> samples = SampleSurface(model.mesh, 4000, 3).points_m;
  VerificationContext table;
  table.has_table_plane = true;
  table.table_plane_C = Eigen::Vector4f(0, 0, -1, 1.6f);
  const Pose3 through = MakePose(s.X_CO.linear(), s.X_CO.translation() + Vec3(0, 0, 0.57));
  const Pose3 behind = MakePose(s.X_CO.linear(), Vec3(0, 0.05, 2.2));
  const auto deepest = [&](const Pose3& X_CO) {
    float z = -1e9f;
    for (const auto& v : model.mesh.vertices_m) z = std::max(z, static_cast<float>((X_CO * v.cast<double>()).z()));
    return z - 1.6f;
  };
  Eigen::Vector3f centroid_O = Eigen::Vector3f::Zero();
  for (const auto& p : samples) centroid_O += p / static_cast<float>(samples.size());
  ASSERT_LT((through.cast<float>() * centroid_O).z(), 1.6f);  // centred in front of the plane: tested
  ASSERT_GT(deepest(through), 0.03f);
  ASSERT_LT(deepest(s.X_CO), 0.0f);
  auto v = VerifyHypotheses(s.observed, s.camera, s.renderer,
                            {{s.can, s.X_CO, Vec3::Zero(), 0, &samples},
                             {s.can, through, Vec3::Zero(), 0, &samples},
                             {s.can, behind, Vec3::Zero(), 0, &samples}},
                            VerificationOptions(), table);
  ASSERT_TRUE(v.ok()) << v.status().ToString();
  EXPECT_EQ((*v)[0].penetration_m, 0.0);
  EXPECT_TRUE((*v)[0].accepted);
  EXPECT_NEAR((*v)[1].penetration_m, deepest(through), 0.01);  // samples lie on the surface, vertices at its corners
  EXPECT_LE((*v)[1].penetration_m, deepest(through) + 1e-4);
  EXPECT_FALSE((*v)[1].accepted);
  EXPECT_EQ((*v)[2].penetration_m, 0.0);
  VerificationOptions bad;
  bad.max_continuation = 1.5;
  EXPECT_EQ(VerifyHypotheses(s.observed, s.camera, s.renderer, {}, bad).status().code(), StatusCode::kInvalidArgument);
}
}  // namespace
}  // namespace vantage
