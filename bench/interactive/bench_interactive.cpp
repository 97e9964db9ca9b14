// bench/interactive: dissertation Fig. 6.10 — the pose error of the impact
// wrench, occluded on a cluttered table, over a sequence of pushes chosen by
// information gain, by the heuristic (the push through the most pose
// samples), and at random.
//
// Every run is a generated scene (seeded): the wrench in the middle of the
// table, occluders between it and the camera, clutter around. The camera is
// fixed (the sensor state does not change, sec. 6.4.1) and sees a noisy
// structured-light depth image. A ground-truth Bullet world plays the robot:
// it executes each chosen push on the true scene, and the next view is
// rendered from the result. The session (core/interactive) starts from the
// static recogniser's detections and the hidden parts of the table.
//
// Every policy runs on the same scenes with the same seeds. The information
// gain policy also runs with the rollout world built from the observation
// alone (no scene model). Errors after each push: position (cm) and
// orientation (deg, the quaternion metric) of the filter's mean pose against
// the truth; their mean and spread over the runs.
//
// Flags: --runs N (10), --pushes N (10), --db-cache DIR, --particles N,
// --candidates N, --seed S, --policies LIST, --json FILE.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "active_setup.h"
#include "bench_util.h"
#include "client/active_demo_world.h"
#include "core/common/worker_pool.h"
#include "core/interactive/interactive_session.h"
#include "core/recognition/recognizer.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;

namespace {

constexpr double kPi = 3.141592653589793;

struct Trace {
  std::vector<double> position_cm, orientation_deg, next_push_ms;
  bool converged = false;
};

struct Variant {
  std::string name;
  PushPolicy policy;
  bool scene_model;
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Mean(const std::vector<double>& v) { return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size(); }
double Sd(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 10, pushes = 10, particles = 200, candidates = 32;
  std::uint64_t seed = 1;
  std::string cache = "build/bench-cache", json_path, policies = "information-gain,heuristic,random,information-gain-observed";
  CLI::App app{"bench_interactive: Fig. 6.10, pose error per push for information-gain, heuristic and random pushes"};
  app.add_option("--runs", runs, "Scenes (runs) per policy")->capture_default_str();
  app.add_option("--pushes", pushes, "Pushes per run")->capture_default_str();
  app.add_option("--particles", particles, "Particles of the filter")->capture_default_str();
  app.add_option("--candidates", candidates, "Candidate pushes per decision")->capture_default_str();
  app.add_option("--seed", seed, "Seed of the scenes, the sensor noise and the sessions")->capture_default_str();
  app.add_option("--db-cache", cache, "Cache of the recognition database (the 22 built-in models)")->capture_default_str();
  app.add_option("--policies", policies,
                 "Comma-separated: information-gain, heuristic, random, information-gain-observed (the world built "
                 "from the observation)")
      ->capture_default_str();
  int first_run = 0;
  app.add_option("--first-run", first_run, "Index of the first run (runs first-run .. first-run + runs - 1)")
      ->capture_default_str();
  app.add_option("--json", json_path, "Write the figures as JSON");
  CLI11_PARSE(app, argc, argv);

  std::vector<Variant> variants;
  {
    std::stringstream in(policies);
    for (std::string name; std::getline(in, name, ',');) {
      if (name == "information-gain-observed") {
        variants.push_back({name, PushPolicy::kInformationGain, false});
      } else {
        auto p = ParsePushPolicy(name);
        if (!p.ok()) {
          std::fprintf(stderr, "--policies: %s\n", p.status().message().c_str());
          return 2;
        }
        variants.push_back({name, *p, true});
      }
    }
  }

  // The static recogniser for the first view (all built-in models, the wrench among them).
  const ObjectDatabase& objects = ObjectDatabase::Builtin();
  const auto db = bench::LoadOrBuildRecognitionDatabase(objects, RecognitionDatabaseOptions{}, cache);
  const auto recognizer = OrDie(Recognizer::Create(db, objects), "recognizer");
  const ObjectModel& wrench = *objects.Find("impactwrench");
  const PinholeCamera camera = PinholeCamera::AsusXtion();
  WorkerPool pool(2);

  std::map<std::string, std::vector<Trace>> traces;
  for (int run = first_run; run < first_run + runs; ++run) {
    const std::uint64_t run_seed = DeriveSeed(seed, run);
    const client::InteractiveDemoWorld world = OrDie(client::MakeInteractiveDemoWorld(objects, run_seed), "scene");
    const Scene& scene0 = world.scene;
    const int target = world.target;
    const Pose3 X_WC = world.X_WC;
    for (const Variant& v : variants) {
      Scene truth = scene0;
      const Scene others = world.Others();
      InteractiveOptions io;
      io.filter.num_particles = particles;
      io.sampling.candidates = candidates;
      io.seed = run_seed;
      io.filter.seed = DeriveSeed(run_seed, 2);
      auto session = OrDie(InteractiveSession::Create(wrench, v.scene_model ? &others : nullptr, &objects, io, &pool,
                                                      recognizer.get()),
                           "session");
      Trace trace;
      std::optional<PushAction> executed;
      for (int k = 0; k <= pushes; ++k) {
        auto renderer = OrDie(SceneRenderer::Create(truth, objects), "renderer");
        RenderOptions ro;
        ro.num_threads = 2;
        const RenderOutput view = OrDie(renderer->Render(camera, X_WC, ro, world.noise, world.NoiseSeed(k)), "render");
        std::vector<Pose3> now;
        for (size_t i = 0; i < truth.objects.size(); ++i)
          if (static_cast<int>(i) != target) now.push_back(truth.objects[i].X_WO);
        if (Status st = session->Observe(view.depth, camera, X_WC, executed, v.scene_model ? &now : nullptr); !st.ok()) {
          std::fprintf(stderr, "run %d %s push %d: Observe: %s\n", run, v.name.c_str(), k, st.ToString().c_str());
          return 1;
        }
        const TargetBeliefSummary b = session->Belief();
        const Pose3& X_true = truth.objects[target].X_WO;
        trace.position_cm.push_back(100 * (b.estimate.X_WO.translation() - X_true.translation()).norm());
        trace.orientation_deg.push_back(180 / kPi * OrientationDistance(Quat(b.estimate.X_WO.linear()), Quat(X_true.linear())));
        trace.converged = b.converged;
        if (k == pushes) break;
        const double t0 = bench::NowSeconds();
        auto plan = session->NextBestPush(v.policy);
        trace.next_push_ms.push_back(1000 * (bench::NowSeconds() - t0));
        if (!plan.ok()) {
          // No surface in reach of the sampled pose: the robot looks again.
          executed.reset();
          continue;
        }
        executed = plan->ranked[0].action;
        // The ground truth executes it.
        auto world = OrDie(RolloutWorld::Create(truth, target, objects, [] {
                             RolloutOptions o;
                             o.physics.single_hull = false;  // the truth collides the real shapes
                             return o;
                           }()),
                           "truth world");
        const RolloutResult r = OrDie(world->Run(truth.objects[target].X_WO, *executed), "truth rollout");
        for (size_t i = 0; i < truth.objects.size(); ++i) truth.objects[i].X_WO = r.X_WO_objects_after[i];
      }
      std::printf("run %2d %-26s position %5.1f -> %5.1f cm, orientation %5.1f -> %5.1f deg, NextBestPush %4.0f ms\n",
                  run, v.name.c_str(), trace.position_cm.front(), trace.position_cm.back(),
                  trace.orientation_deg.front(), trace.orientation_deg.back(), bench::Median(trace.next_push_ms));
      std::fflush(stdout);
      traces[v.name].push_back(std::move(trace));
    }
  }

  json out = {{"machine", bench::Machine()}, {"runs", runs}, {"pushes", pushes}, {"particles", particles},
              {"candidates", candidates}, {"seed", seed}};
  std::printf("\nmean (sd) and median over %d runs, after each push\n", runs);
  for (const Variant& v : variants) {
    const auto& ts = traces[v.name];
    json rows = json::array();
    std::printf("%-26s", v.name.c_str());
    std::vector<double> latency;
    for (int k = 0; k <= pushes; ++k) {
      std::vector<double> p, o;
      for (const auto& t : ts) {
        p.push_back(t.position_cm[k]);
        o.push_back(t.orientation_deg[k]);
      }
      int within = 0;  // runs within 2 cm and 10° of the truth
      for (size_t r = 0; r < p.size(); ++r) within += p[r] <= 2.0 && o[r] <= 10.0;
      rows.push_back({{"push", k}, {"position_cm_mean", Mean(p)}, {"position_cm_sd", Sd(p)},
                      {"position_cm_median", Median(p)}, {"orientation_deg_mean", Mean(o)},
                      {"orientation_deg_sd", Sd(o)}, {"orientation_deg_median", Median(o)},
                      {"runs_within_2cm_10deg", within}, {"position_cm", p}, {"orientation_deg", o}});
      if (k == 0 || k == pushes / 2 || k == pushes)
        std::printf("  k=%d: %.1f (%.1f) cm, median %.1f; %.1f (%.1f) deg, median %.1f; %d within 2 cm, 10 deg", k,
                    Mean(p), Sd(p), Median(p), Mean(o), Sd(o), Median(o), within);
    }
    for (const auto& t : ts) latency.insert(latency.end(), t.next_push_ms.begin(), t.next_push_ms.end());
    int converged = 0;
    for (const auto& t : ts) converged += t.converged;
    std::printf("  | NextBestPush median %.0f ms; converged %d/%zu\n", bench::Median(latency), converged, ts.size());
    out["policies"][v.name] = {{"per_push", rows}, {"next_best_push_median_ms", bench::Median(latency)},
                               {"converged_runs", converged}};
  }
  if (!json_path.empty()) {
    std::ofstream(json_path) << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
