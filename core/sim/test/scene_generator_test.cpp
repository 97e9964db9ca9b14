#include "core/sim/scene_generator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/sim/scene_renderer.h"

namespace vantage {
namespace {

const ObjectDatabase& Db() { return ObjectDatabase::Builtin(); }

SceneGeneratorOptions Options(std::uint64_t seed, int n) {
  SceneGeneratorOptions o;
  o.seed = seed;
  o.num_objects = n;
  return o;
}

TEST(SceneGenerator, SettledScenesAreAtRestWithoutInterpenetration) {
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SettleReport report;
    auto scene = GenerateScene(Db(), Options(seed, 8), &report);
    ASSERT_TRUE(scene.ok()) << scene.status().ToString();
    EXPECT_TRUE(report.settled) << "simulated " << report.simulated_time_s << " s";
    EXPECT_GE(scene->objects.size(), 6u);
    EXPECT_LT(report.max_penetration_m, 0.002) << report.worst_pair;
    // Independently: put the settled scene into a fresh world and let it run.
    auto check = CheckSceneAtRest(Db(), *scene, 0.5);
    ASSERT_TRUE(check.ok());
    EXPECT_LT(check->max_penetration_m, 0.002) << check->worst_pair;
    // At rest: over half a second in a fresh world nothing moves more than 3 mm.
    EXPECT_LT(check->max_linear_speed_m_s, 0.02) << check->fastest_object;
    EXPECT_LT(check->max_displacement_m, 0.003) << check->fastest_object;
    for (const auto& o : scene->objects) {
      const Vec3 p = o.X_WO.translation();
      EXPECT_LT(std::abs(p.x()), scene->table.length_m / 2);
      EXPECT_LT(std::abs(p.y()), scene->table.width_m / 2);
      EXPECT_GT(p.z(), -0.01) << o.model << " sank into the table";
    }
  }
}

TEST(SceneGenerator, SameSeedSameSceneOtherSeedOtherScene) {
  auto a = GenerateScene(Db(), Options(11, 6));
  auto b = GenerateScene(Db(), Options(11, 6));
  auto c = GenerateScene(Db(), Options(12, 6));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(SceneToJson(*a), SceneToJson(*b));
  EXPECT_NE(SceneToJson(*a), SceneToJson(*c));
}

TEST(SceneGenerator, TargetAtTheRequestedPoseAndOccludersInFront) {
  SceneGeneratorOptions o = Options(21, 4);
  o.target = TargetPlacement{"handlebottle", 0.0, 0.0, 1.0, false};
  o.occluders.count = 2;
  o.occluders.view_azimuth_rad = M_PI;  // viewer on the -x side
  auto scene = GenerateScene(Db(), o);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const int t = scene->TargetIndex();
  ASSERT_GE(t, 0);
  const Pose3& X = scene->objects[t].X_WO;
  EXPECT_LT(X.translation().head<2>().norm(), 0.01);
  const double yaw = std::atan2(X.linear()(1, 0), X.linear()(0, 0));
  EXPECT_NEAR(yaw, 1.0, 0.05);
  int occluders = 0;
  for (const auto& obj : scene->objects)
    if (obj.role == ObjectRole::kOccluder) {
      ++occluders;
      EXPECT_LT(obj.X_WO.translation().x(), -0.05) << obj.model << " is not between the target and the viewer";
    }
  EXPECT_EQ(occluders, 2);

  // The occluders hide part of the target from a camera on that side.
  auto sr = SceneRenderer::Create(*scene, Db());
  ASSERT_TRUE(sr.ok());
  const PinholeCamera cam;
  const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.1), 1.0, M_PI, 0.35);
  auto with = (*sr)->Render(cam, X_WC);
  for (int i = 0; i < static_cast<int>(scene->objects.size()); ++i)
    if (i != t) {
      ASSERT_TRUE((*sr)->SetObjectVisible(i, false).ok());
    }
  auto alone = (*sr)->Render(cam, X_WC);
  ASSERT_TRUE(with.ok() && alone.ok());
  auto count = [&](const RenderOutput& out) {
    int n = 0;
    for (auto l : out.labels.labels) n += (l == Scene::LabelOfObject(t));
    return n;
  };
  EXPECT_GT(count(*alone), 0);
  EXPECT_LT(count(*with), count(*alone));
}

TEST(SceneGenerator, BadOptionsAreClearErrors) {
  SceneGeneratorOptions o = Options(1, 3);
  o.candidates = {"teapot"};
  auto r = GenerateScene(Db(), o);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_NE(r.status().message().find("teapot"), std::string::npos);

  o = Options(1, -1);
  EXPECT_EQ(GenerateScene(Db(), o).status().code(), StatusCode::kInvalidArgument);
  o = Options(1, 0);  // an empty scene
  EXPECT_EQ(GenerateScene(Db(), o).status().code(), StatusCode::kInvalidArgument);
  o = Options(1, 2);
  o.target = TargetPlacement{"broom", 0.55, 0, 0, false};  // hangs over the edge
  EXPECT_EQ(GenerateScene(Db(), o).status().code(), StatusCode::kInvalidArgument);
}

TEST(SceneRenderer, RendersTheTableAndObjectsWithTheirLabels) {
  auto scene = GenerateScene(Db(), Options(3, 5));
  ASSERT_TRUE(scene.ok());
  auto sr = SceneRenderer::Create(*scene, Db());
  ASSERT_TRUE(sr.ok()) << sr.status().ToString();
  auto out = (*sr)->Render(PinholeCamera(), CameraLookingAt(Vec3::Zero(), 1.6, 0.3, 0.9));
  ASSERT_TRUE(out.ok());
  std::set<int> seen;
  for (auto l : out->labels.labels) seen.insert(l);
  EXPECT_TRUE(seen.count(Scene::kTableLabel));
  int objects_seen = 0;
  for (size_t i = 0; i < scene->objects.size(); ++i) objects_seen += seen.count(Scene::LabelOfObject(static_cast<int>(i)));
  EXPECT_GE(objects_seen, static_cast<int>(scene->objects.size()) - 1);  // at most one hidden from above
}

}  // namespace
}  // namespace vantage
