// Push rollouts: determinism of a restored world, what a push does to the
// target, bad pushes, the world built from an observation, and the worker pool.
#include "core/interactive/rollout_world.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>

#include "core/common/worker_pool.h"
#include "core/mesh/primitives.h"
#include "core/sim/convex_hull.h"
#include "core/sim/scene_generator.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;

// The impact wrench in the middle of a small table, settled, with clutter.
struct World {
  Scene scene;
  int target = -1;
};

const World& TheWorld() {
  static const World w = [] {
    SceneGeneratorOptions o;
    o.seed = 5;
    o.num_objects = 4;
    o.table.length_m = 1.0;
    o.table.width_m = 0.8;
    o.candidates = {"gastank", "vases", "cups", "bottles"};
    o.target = TargetPlacement{"impactwrench", 0.0, 0.0, 0.3, false};
    auto scene = GenerateScene(ObjectDatabase::Builtin(), o);
    EXPECT_TRUE(scene.ok()) << scene.status().ToString();
    World out{std::move(scene).value(), -1};
    out.target = out.scene.TargetIndex();
    return out;
  }();
  return w;
}

std::unique_ptr<RolloutWorld> MakeWorld() {
  auto w = RolloutWorld::Create(TheWorld().scene, TheWorld().target, ObjectDatabase::Builtin(), {});
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

// A push at the target's side, towards its centre.
PushAction PushAt(const Pose3& X_WO, const Vec3& from_dir) {
  PushAction p;
  const Vec3 c = X_WO.translation() + Vec3(0, 0, 0.04);
  p.direction_W = -from_dir.normalized();
  p.contact_W = c + 0.08 * from_dir.normalized();
  return p;
}

TEST(RolloutWorld, ARestoredRolloutIsBitIdenticalToTheFirst) {
  auto world = MakeWorld();
  const Pose3 X = TheWorld().scene.objects[TheWorld().target].X_WO;
  const PushAction a = PushAt(X, Vec3(1, 0.2, 0)), b = PushAt(X, Vec3(-0.3, 1, 0));
  const PinholeCamera camera = PinholeCamera::AsusXtion().Scaled(80, 60);
  const Pose3 X_WC = LookAt(Vec3(-0.7, -0.4, 0.6), Vec3(0, 0, 0.05));
  auto first = world->Run(X, a, &camera, &X_WC);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  auto other = world->Run(X, b, &camera, &X_WC);
  ASSERT_TRUE(other.ok());
  auto again = world->Run(X, a, &camera, &X_WC);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(first->X_WO_target_after.matrix() == again->X_WO_target_after.matrix());
  ASSERT_EQ(first->X_WO_objects_after.size(), again->X_WO_objects_after.size());
  for (size_t i = 0; i < first->X_WO_objects_after.size(); ++i)
    EXPECT_TRUE(first->X_WO_objects_after[i].matrix() == again->X_WO_objects_after[i].matrix()) << i;
  EXPECT_EQ(first->expected_depth.depth_m, again->expected_depth.depth_m);
  EXPECT_FALSE(first->X_WO_target_after.matrix() == other->X_WO_target_after.matrix());
  // A fresh world gives the same numbers as the restored one.
  auto fresh = MakeWorld()->Run(X, a, &camera, &X_WC);
  ASSERT_TRUE(fresh.ok());
  EXPECT_TRUE(first->X_WO_target_after.matrix() == fresh->X_WO_target_after.matrix());
}

TEST(RolloutWorld, APushThroughTheTargetMovesItAlongThePushAndAPushElsewhereDoesNot) {
  auto world = MakeWorld();
  const Pose3 X = TheWorld().scene.objects[TheWorld().target].X_WO;
  const Vec3 from(0.9, -0.4, 0);
  auto hit = world->Run(X, PushAt(X, from));
  ASSERT_TRUE(hit.ok());
  const Vec3 moved = hit->X_WO_target_after.translation() - hit->X_WO_target_before.translation();
  EXPECT_GT(moved.dot(-from.normalized()), 0.01) << moved.transpose();
  // The same push moved to a free corner of the table, away from everything.
  PushAction away = PushAt(X, from);
  away.contact_W = Vec3(0.45, 0.35, 0.04);
  away.direction_W = Vec3(1, 1, 0).normalized();
  auto miss = world->Run(X, away);
  ASSERT_TRUE(miss.ok());
  EXPECT_LT((miss->X_WO_target_after.translation() - miss->X_WO_target_before.translation()).norm(), 0.002);
  EXPECT_GT(hit->physics_ms, 0);
}

TEST(RolloutWorld, BadPushesAreRejectedNamingTheField) {
  auto world = MakeWorld();
  const Pose3 X = TheWorld().scene.objects[TheWorld().target].X_WO;
  PushAction p = PushAt(X, Vec3(1, 0, 0));
  p.direction_W = Vec3::Zero();
  auto r = world->Run(X, p);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("direction_W"), std::string::npos);
  p = PushAt(X, Vec3(1, 0, 0));
  p.force_n = std::nan("");
  EXPECT_NE(world->Run(X, p).status().message().find("force_n"), std::string::npos);
  p = PushAt(X, Vec3(1, 0, 0));
  p.direction_W = Vec3(0, 0, 1);
  EXPECT_EQ(world->Run(X, p).status().code(), StatusCode::kInvalidArgument);
  Pose3 bad = X;
  bad.translation().x() = NAN;
  EXPECT_EQ(world->Run(bad, PushAt(X, Vec3(1, 0, 0))).status().code(), StatusCode::kInvalidArgument);
}

TEST(ConvexHullMesh, ACubeOfPointsGivesAClosedCube) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 200; ++i) {
    const float a = static_cast<float>(i % 7) / 6, b = static_cast<float>(i % 11) / 10, c = static_cast<float>(i % 13) / 12;
    pts.emplace_back(0.1f * a, 0.1f * b, 0.1f * c);
  }
  for (int k = 0; k < 8; ++k) pts.emplace_back(0.1f * (k & 1), 0.1f * ((k >> 1) & 1), 0.1f * ((k >> 2) & 1));
  auto mesh = ConvexHullMesh(pts);
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_TRUE(mesh->IsClosed());
  EXPECT_NEAR(mesh->Volume(), 1e-3, 1e-6);
  EXPECT_EQ(ConvexHullMesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}).status().code(), StatusCode::kInvalidArgument);
}

TEST(ObservedScene, ClustersBecomeHullsOnATableAndCanBePushed) {
  // Two box-shaped clusters of surface points, one 25 cm from the target guess.
  auto box_points = [](const Vec3& centre, double half) {
    std::vector<Vec3> pts;
    for (int i = -4; i <= 4; ++i)
      for (int j = -4; j <= 4; ++j) {
        pts.push_back(centre + Vec3(half * i / 4, half * j / 4, 2 * half));
        pts.push_back(centre + Vec3(-half, half * i / 4, half + half * j / 4));
      }
    return pts;
  };
  const ObjectModel& wrench = *ObjectDatabase::Builtin().Find("impactwrench");
  const Pose3 guess = MakePose(Mat3::Identity(), Vec3(0, 0, 0));
  auto model = BuildObservedScene({box_points(Vec3(0.25, 0, 0), 0.04), box_points(Vec3(-0.3, 0.2, 0), 0.03)}, wrench,
                                  guess);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  ASSERT_EQ(model->scene.objects.size(), 3u);
  EXPECT_EQ(model->target_index, 2);
  EXPECT_GT(model->scene.table.length_m, 0.6);
  const ObjectModel* hull = model->objects.Find("cluster0");
  ASSERT_NE(hull, nullptr);
  EXPECT_NEAR(hull->mesh.Volume(), 0.08 * 0.08 * 0.08, 2e-5);
  auto world = RolloutWorld::Create(model->scene, model->target_index, model->objects, {});
  ASSERT_TRUE(world.ok()) << world.status().ToString();
  PushAction p;
  p.contact_W = Vec3(0.33, 0, 0.04);
  p.direction_W = Vec3(-1, 0, 0);
  auto r = (*world)->Run(guess, p);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_LT(r->X_WO_objects_after[0].translation().x(), 0.25 - 0.01);  // the hull was pushed towards -x
}

TEST(WorkerPool, RunsEveryItemOnceOnItsWorkersAndStopsWhenAsked) {
  WorkerPool pool(2);
  for (int batch = 0; batch < 3; ++batch) {
    std::vector<std::atomic<int>> hits(100);
    std::set<int> workers;
    std::mutex m;
    EXPECT_EQ(pool.Run(100, [&](int worker, int item) {
      ++hits[item];
      std::lock_guard lock(m);
      workers.insert(worker);
    }), 100);
    for (auto& h : hits) EXPECT_EQ(h.load(), 1);
    for (int w : workers) EXPECT_TRUE(w == 0 || w == 1);
  }
  std::atomic<int> ran{0};
  const int done = pool.Run(1000, [&](int, int) { ++ran; }, [&] { return ran.load() >= 10; });
  EXPECT_GE(done, 10);
  EXPECT_LT(done, 1000);
  EXPECT_EQ(done, ran.load());
}

}  // namespace
}  // namespace vantage
