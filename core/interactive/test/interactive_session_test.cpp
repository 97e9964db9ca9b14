// Interactive recognition end to end in core: the impact wrench hidden behind
// a cardboard panel, a fixed camera, the ground-truth world playing the robot.
#include "core/interactive/interactive_session.h"

#include <gtest/gtest.h>

#include "core/mesh/primitives.h"
#include "core/sim/scene_renderer.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;

// The world: the wrench at the origin, a 30 cm tall panel between it and the camera.
struct World {
  ObjectDatabase objects;
  Scene truth;           // wrench (target) and panel
  Scene others;          // the panel alone: the scene model a client would give
  PinholeCamera camera = PinholeCamera::AsusXtion();
  Pose3 X_WC = LookAt(Vec3(1.0, 0.05, 0.45), Vec3(0, 0, 0.1));
};

const World& TheWorld() {
  static const World w = [] {
    World out;
    EXPECT_TRUE(out.objects.Add(*ObjectDatabase::Builtin().Find("impactwrench")).ok());
    ObjectModel panel;
    panel.name = "panel";
    panel.description = "a cardboard panel";
    panel.mesh = mesh::Box(Vec3(0.05, 0.30, 0.30));
    PlaceOnGround(panel.mesh);
    panel.mass_kg = 0.3;
    EXPECT_TRUE(out.objects.Add(panel).ok());
    out.truth.table.length_m = 1.2;
    out.truth.table.width_m = 1.0;
    out.truth.objects.push_back({"impactwrench", MakePose(Eigen::AngleAxisd(0.4, Vec3::UnitZ()).toRotationMatrix(),
                                                          Vec3(0, 0, 0)),
                                 ObjectRole::kTarget});
    out.truth.objects.push_back({"panel", MakePose(Mat3::Identity(), Vec3(0.14, 0, 0)), ObjectRole::kOccluder});
    out.others = out.truth;
    out.others.objects.erase(out.others.objects.begin());
    return out;
  }();
  return w;
}

DepthImage View(const Scene& scene) {
  const World& w = TheWorld();
  auto renderer = SceneRenderer::Create(scene, w.objects);
  EXPECT_TRUE(renderer.ok());
  auto out = (*renderer)->Render(w.camera, w.X_WC);
  EXPECT_TRUE(out.ok());
  return out->depth;
}

InteractiveOptions SmallOptions() {
  InteractiveOptions o;
  o.filter.num_particles = 100;
  o.sampling.candidates = 8;
  o.seed = 3;
  return o;
}

std::unique_ptr<InteractiveSession> NewSession(WorkerPool& pool, const InteractiveOptions& o = SmallOptions()) {
  const World& w = TheWorld();
  auto s = InteractiveSession::Create(*w.objects.Find("impactwrench"), &w.others, &w.objects, o, &pool, nullptr);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

TEST(InteractiveSession, APushThatUncoversTheTargetGainsMoreThanAPushIntoEmptyTable) {
  WorkerPool pool(2);
  auto session = NewSession(pool);
  const World& w = TheWorld();
  ASSERT_TRUE(session->Observe(View(w.truth), w.camera, w.X_WC, std::nullopt, nullptr).ok());
  const Pose3 X_true = w.truth.objects[0].X_WO;
  PushAction uncover;  // the panel pushed sideways, out of the line of sight
  uncover.contact_W = Vec3(0.14, -0.16, 0.12);
  uncover.direction_W = Vec3(0, 1, 0);
  PushAction nothing;  // into the empty far corner of the table
  nothing.contact_W = Vec3(-0.45, 0.40, 0.05);
  nothing.direction_W = Vec3(-1, 0, 0);
  auto gains = session->EvaluatePushes({uncover, nothing}, X_true);
  ASSERT_TRUE(gains.ok()) << gains.status().ToString();
  ASSERT_TRUE((*gains)[0].evaluated && (*gains)[1].evaluated);
  std::printf("gain uncovering %.3f bits, into empty table %.3f bits\n", (*gains)[0].expected_gain_bits,
              (*gains)[1].expected_gain_bits);
  EXPECT_GT((*gains)[0].expected_gain_bits, (*gains)[1].expected_gain_bits + 0.1);
  // The panel did move in the uncovering rollout, and the target stayed.
  EXPECT_LT(((*gains)[0].X_WO_sampled_after.translation() - X_true.translation()).norm(), 0.05);
}

TEST(InteractiveSession, AnEpisodeOfPushesOnTheTruthWorldAndASnapshotThatContinuesExactly) {
  WorkerPool pool(2);
  auto session = NewSession(pool);
  const World& w = TheWorld();
  // The ground truth plays the robot: its own rollout world executes the pushes.
  auto truth = RolloutWorld::Create(w.truth, 0, w.objects, {});
  ASSERT_TRUE(truth.ok());
  Scene now = w.truth;
  ASSERT_TRUE(session->Observe(View(now), w.camera, w.X_WC, std::nullopt, nullptr).ok());
  const double h0 = session->Belief().entropy_bits;
  std::string snapshot;
  std::vector<PushAction> chosen;
  for (int step = 0; step < 3; ++step) {
    if (step == 1) snapshot = session->Snapshot();
    auto plan = session->NextBestPush(PushPolicy::kInformationGain);
    ASSERT_TRUE(plan.ok()) << plan.status().ToString();
    ASSERT_FALSE(plan->ranked.empty());
    EXPECT_EQ(plan->evaluated, static_cast<int>(plan->ranked.size()));
    EXPECT_FALSE(plan->partial);
    for (size_t i = 1; i < plan->ranked.size(); ++i) EXPECT_GE(plan->ranked[i - 1].utility, plan->ranked[i].utility);
    const PushAction push = plan->ranked[0].action;
    chosen.push_back(push);
    // Execute it in the truth, observe the result.
    {
      auto r = (*truth)->Run(now.objects[0].X_WO, push);
      ASSERT_TRUE(r.ok());
      for (size_t i = 0; i < now.objects.size(); ++i) now.objects[i].X_WO = r->X_WO_objects_after[i];
      auto fresh = RolloutWorld::Create(now, 0, w.objects, {});
      ASSERT_TRUE(fresh.ok());
      truth = std::move(fresh);
    }
    std::vector<Pose3> others = {now.objects[1].X_WO};
    ASSERT_TRUE(session->Observe(View(now), w.camera, w.X_WC, push, &others).ok());
  }
  EXPECT_EQ(session->pushes(), 3);
  const TargetBeliefSummary b = session->Belief();
  std::printf("entropy %.2f -> %.2f bits; estimate error %.3f m; sd %.3f m, %.1f deg\n", h0, b.entropy_bits,
              (b.estimate.X_WO.translation() - now.objects[0].X_WO.translation()).norm(), b.position_sd_m,
              b.rotation_sd_rad * 180 / kPi);
  // The filter follows the target through the pushes (this seeded scene: 2.6 cm).
  EXPECT_LT((b.estimate.X_WO.translation() - now.objects[0].X_WO.translation()).norm(), 0.05);
  EXPECT_GT(h0, 0);
  // A session restored from the snapshot after step 0 chooses the same pushes.
  auto restored = NewSession(pool);
  ASSERT_TRUE(restored->Restore(snapshot).ok());
  auto again = restored->NextBestPush(PushPolicy::kInformationGain);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->ranked[0].action.contact_W == chosen[1].contact_W);
  EXPECT_TRUE(again->ranked[0].action.direction_W == chosen[1].direction_W);
}

TEST(InteractiveSession, BadInputIsRejectedAndChangesNothing) {
  WorkerPool pool(1);
  auto session = NewSession(pool);
  const World& w = TheWorld();
  EXPECT_EQ(session->NextBestPush(PushPolicy::kHeuristic).status().code(), StatusCode::kFailedPrecondition);
  PushAction p;
  p.contact_W = Vec3(0.1, 0, 0.1);
  p.direction_W = Vec3(-1, 0, 0);
  EXPECT_EQ(session->Observe(View(w.truth), w.camera, w.X_WC, p, nullptr).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(session->Observe(View(w.truth), w.camera, w.X_WC, std::nullopt, nullptr).ok());
  const std::string before = session->Snapshot();
  PushAction zero = p;
  zero.direction_W = Vec3::Zero();
  const Status st = session->Observe(View(w.truth), w.camera, w.X_WC, zero, nullptr);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("direction_W"), std::string::npos) << st.message();
  DepthImage small = View(w.truth);
  small.width_px = 10;
  EXPECT_EQ(session->Observe(small, w.camera, w.X_WC, std::nullopt, nullptr).code(), StatusCode::kInvalidArgument);
  Pose3 nan = w.X_WC;
  nan.translation().x() = NAN;
  EXPECT_EQ(session->Observe(View(w.truth), w.camera, nan, std::nullopt, nullptr).code(), StatusCode::kInvalidArgument);
  std::vector<Pose3> wrong_count = {Pose3::Identity(), Pose3::Identity()};
  EXPECT_EQ(session->Observe(View(w.truth), w.camera, w.X_WC, std::nullopt, &wrong_count).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(session->Snapshot(), before);
  // The heuristic and random baselines need no rollouts.
  auto h = session->NextBestPush(PushPolicy::kHeuristic);
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  EXPECT_EQ(h->evaluated, 0);
  for (size_t i = 1; i < h->ranked.size(); ++i)
    EXPECT_GE(h->ranked[i - 1].particles_on_path, h->ranked[i].particles_on_path);
  EXPECT_TRUE(session->NextBestPush(PushPolicy::kRandom).ok());
}

}  // namespace
}  // namespace vantage
