// bench/rollouts: the push rollouts of interactive recognition (dissertation
// sec. 6.4.2, which ran them serially in Gazebo and called it slow).
//
//  1. Candidate rollouts per second on 1 and 2 workers (WorkerPool, one
//     RolloutWorld each: restore the world exactly, place the target, push,
//     settle), beside a bare Bullet loop over the same world in the same run:
//     a PhysicsWorld with the same shapes and bodies, stepped the same number
//     of steps per rollout, "restored" the usual way — every object put back
//     at its pose and put to sleep, no fresh pipeline — which is cheaper and
//     not deterministic (Bullet's contact caches and broadphase remember).
//  2. The split of a NextBestPush's worker time: physics, rendering the
//     expected depth, and the filter's likelihood and entropy.
//  3. NextBestPush end to end: `--candidates` (32) pushes and `--particles`
//     (200) particles on 2 workers, median and p90 over `--decisions` calls.
//
// Scene: the impact wrench hidden behind occluders on a cluttered table
// (seeded), the camera fixed 1 m away. Flags: --seed, --rollouts, --candidates,
// --particles, --decisions, --json FILE.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "active_setup.h"
#include "bench_util.h"
#include "core/common/worker_pool.h"
#include "core/interactive/interactive_session.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;

namespace {

constexpr double kPi = 3.141592653589793;

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t seed = 1;
  int rollouts = 64, candidates = 32, particles = 200, decisions = 10;
  std::string json_path;
  CLI::App app{"bench_rollouts: push rollouts per second on 1 and 2 workers against a bare Bullet loop, and NextBestPush"};
  app.add_option("--seed", seed, "Seed of the scene and the pushes")->capture_default_str();
  app.add_option("--rollouts", rollouts, "Rollouts per throughput measurement")->capture_default_str();
  app.add_option("--candidates", candidates, "Candidate pushes per NextBestPush")->capture_default_str();
  app.add_option("--particles", particles, "Particles of the filter")->capture_default_str();
  app.add_option("--decisions", decisions, "NextBestPush calls timed")->capture_default_str();
  app.add_option("--json", json_path, "Write the figures as JSON");
  CLI11_PARSE(app, argc, argv);

  const ObjectDatabase& db = ObjectDatabase::Builtin();
  SceneGeneratorOptions go;
  go.seed = seed;
  go.num_objects = 8;
  go.table.length_m = 1.2;
  go.table.width_m = 0.9;
  go.target = TargetPlacement{"impactwrench", 0, 0, 0.5, false};
  go.occluders.count = 2;
  go.occluders.view_azimuth_rad = 0;
  const Scene scene = OrDie(GenerateScene(db, go), "scene");
  const int target = scene.TargetIndex();
  const Pose3 X_target = scene.objects[target].X_WO;
  const PinholeCamera camera = PinholeCamera::AsusXtion();
  const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.05), 1.0, 0, 35 * kPi / 180);
  std::printf("scene: %zu objects, the impact wrench at (%.2f, %.2f)\n", scene.objects.size(), X_target.translation().x(),
              X_target.translation().y());

  // Pushes at the objects near the target, towards it.
  RolloutOptions ro;
  std::vector<PushAction> pushes;
  {
    RandomEngine rng = MakeEngine(seed, 7);
    std::vector<Vec3> surface;
    for (const auto& o : scene.objects) surface.push_back(o.X_WO.translation() + Vec3(0, 0, 0.05));
    PushSamplingOptions so;
    so.candidates = 1024;
    so.max_contact_distance_m = 0.6;
    std::vector<PushAction> base = SamplePushes(surface, X_target.translation(), ro.pusher, so, rng);
    if (base.empty()) {
      std::fprintf(stderr, "no pushes\n");
      return 1;
    }
    for (int i = 0; i < rollouts; ++i) {
      PushAction p = base[i % base.size()];
      const double a = std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
      p.direction_W = Eigen::AngleAxisd(a, Vec3::UnitZ()) * p.direction_W;
      pushes.push_back(p);
    }
  }
  const int steps = static_cast<int>(std::lround((ro.place_settle_s + ro.pusher.duration_s + ro.pusher.settle_s) /
                                                 ro.physics.time_step_s));

  json out = {{"machine", bench::Machine()}, {"seed", seed}, {"rollouts", rollouts}, {"steps_per_rollout", steps}};
  // 1. Throughput: ours against the bare loop, 1 and 2 workers.
  for (int workers : {1, 2}) {
    WorkerPool pool(workers);
    std::vector<std::unique_ptr<RolloutWorld>> worlds;
    std::vector<std::unique_ptr<PhysicsWorld>> bare;
    std::vector<int> bare_target(workers), bare_pusher(workers);
    std::vector<std::vector<int>> bare_bodies(workers);
    for (int w = 0; w < workers; ++w) {
      worlds.push_back(OrDie(RolloutWorld::Create(scene, target, db, ro), "rollout world"));
      auto pw = std::make_unique<PhysicsWorld>(ro.physics);
      pw->AddTable(scene.table);
      for (size_t i = 0; i < scene.objects.size(); ++i) {
        const int body = OrDie(pw->AddObject(*db.Find(scene.objects[i].model), scene.objects[i].X_WO), "body");
        bare_bodies[w].push_back(body);
        if (static_cast<int>(i) == target) bare_target[w] = body;
      }
      bare_pusher[w] = OrDie(pw->AddSphere(0.5 * ro.pusher.diameter_m, ro.pusher.mass_kg, Vec3(0, 0, -10), true), "pusher");
      pw->SleepAll();
      bare.push_back(std::move(pw));
    }
    // Warm up both.
    pool.Run(workers, [&](int w, int i) { (void)worlds[w]->Run(X_target, pushes[i % pushes.size()]); });
    double t0 = bench::NowSeconds();
    pool.Run(rollouts, [&](int w, int i) { (void)worlds[w]->Run(X_target, pushes[i]); });
    const double ours_s = bench::NowSeconds() - t0;
    t0 = bench::NowSeconds();
    pool.Run(rollouts, [&](int w, int i) {
      PhysicsWorld& pw = *bare[w];
      for (size_t o = 0; o < scene.objects.size(); ++o) (void)pw.SetObjectPose(bare_bodies[w][o], scene.objects[o].X_WO);
      (void)pw.SetObjectPose(bare_pusher[w], MakePose(Mat3::Identity(), Vec3(0, 0, -10)));
      pw.SleepAll();
      (void)pw.SetObjectPose(bare_target[w], X_target);
      Vec3 d = pushes[i].direction_W;
      d.z() = 0;
      d.normalize();
      const double r = 0.5 * ro.pusher.diameter_m;
      Vec3 start = pushes[i].contact_W - (r + ro.pusher.gap_m) * d;
      start.z() = std::max(start.z(), r + 0.002);
      (void)pw.SetObjectPose(bare_pusher[w], MakePose(Mat3::Identity(), start));
      pw.SetConstantForce(bare_pusher[w], ro.pusher.force_n * d);
      pw.Step(steps);
      pw.SetConstantForce(bare_pusher[w], Vec3::Zero());
    });
    const double bare_s = bench::NowSeconds() - t0;
    const double ours_per_s = rollouts / ours_s, bare_per_s = rollouts / bare_s;
    std::printf("%d worker%s: %.1f rollouts/s (Vantage, exact restore), %.1f rollouts/s (bare Bullet loop): %.2f of bare\n",
                workers, workers > 1 ? "s" : "", ours_per_s, bare_per_s, ours_per_s / bare_per_s);
    out["throughput"][std::to_string(workers)] = {
        {"vantage_rollouts_per_s", ours_per_s}, {"bare_rollouts_per_s", bare_per_s}, {"ratio", ours_per_s / bare_per_s}};
  }
  const double s1 = out["throughput"]["1"]["vantage_rollouts_per_s"], s2 = out["throughput"]["2"]["vantage_rollouts_per_s"];
  std::printf("scaling 1 -> 2 workers: %.2fx\n", s2 / s1);
  out["scaling_1_to_2"] = s2 / s1;

  // 2–3. NextBestPush with the filter on the scene seen from the camera.
  WorkerPool pool(2);
  InteractiveOptions io;
  io.filter.num_particles = particles;
  io.sampling.candidates = candidates;
  io.seed = seed;
  Scene others = scene;
  others.objects.erase(others.objects.begin() + target);
  const ObjectModel& wrench = *db.Find("impactwrench");
  auto session = OrDie(InteractiveSession::Create(wrench, &others, &db, io, &pool, nullptr), "session");
  auto renderer = OrDie(SceneRenderer::Create(scene, db), "renderer");
  const RenderOutput view = OrDie(renderer->Render(camera, X_WC, {}, ObservationModelOptions::DefaultSensorNoise(), seed), "render");
  double t0 = bench::NowSeconds();
  if (Status st = session->Observe(view.depth, camera, X_WC, std::nullopt, nullptr); !st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  const double first_observe_ms = 1000 * (bench::NowSeconds() - t0);
  std::vector<double> total_ms, physics_ms, render_ms, entropy_ms;
  for (int k = 0; k < decisions; ++k) {
    auto plan = OrDie(session->NextBestPush(PushPolicy::kInformationGain), "NextBestPush");
    total_ms.push_back(plan.total_ms);
    double p = 0, r = 0, e = 0;
    for (const auto& c : plan.ranked) p += c.physics_ms, r += c.render_ms, e += c.entropy_ms;
    physics_ms.push_back(p);
    render_ms.push_back(r);
    entropy_ms.push_back(e);
  }
  const double worker = bench::Median(physics_ms) + bench::Median(render_ms) + bench::Median(entropy_ms);
  std::printf("NextBestPush, %d candidates, %d particles, 2 workers: median %.0f ms, p90 %.0f ms (target <= 500 ms)\n",
              candidates, particles, bench::Percentile(total_ms, 0.5), bench::Percentile(total_ms, 0.9));
  std::printf("  worker time per decision: physics %.0f ms (%.0f%%), rendering %.1f ms (%.1f%%), likelihood and entropy "
              "%.0f ms (%.0f%%)\n",
              bench::Median(physics_ms), 100 * bench::Median(physics_ms) / worker, bench::Median(render_ms),
              100 * bench::Median(render_ms) / worker, bench::Median(entropy_ms), 100 * bench::Median(entropy_ms) / worker);
  std::printf("  first Observe (initialisation and update): %.0f ms\n", first_observe_ms);
  out["next_best_push"] = {{"candidates", candidates},
                           {"particles", particles},
                           {"workers", 2},
                           {"median_ms", bench::Percentile(total_ms, 0.5)},
                           {"p90_ms", bench::Percentile(total_ms, 0.9)},
                           {"physics_ms", bench::Median(physics_ms)},
                           {"render_ms", bench::Median(render_ms)},
                           {"likelihood_entropy_ms", bench::Median(entropy_ms)},
                           {"first_observe_ms", first_observe_ms}};
  if (!json_path.empty()) {
    std::ofstream(json_path) << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
