// bench/session: what keeping sessions durable costs. The session service
// (server/session_service.h) runs in this process with the built-in
// 21-class database, an in-process classifier and the observation model
// cached in --db-cache, once over a SQLite store and once over memory:, and
// the same sequence of calls — CreateSession, then Observe of a rendered
// 640×480 view of a cluttered table followed by NextBestView, `--views` times
// per session, `--sessions` sessions — goes to both, interleaved call by call
// so that the machine's drift hits both alike. The calls go to the service
// methods directly (no network): the times are the server's own, with the
// store's commit inside every changing call.
//
// Flags: --db-cache DIR, --obs-samples N (the cached observation model's,
// default 20), --obs-views N, --sessions N, --views N, --policy P,
// --pomdp-backups N, --store-dir DIR, --seed S, --json FILE.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>

#include "active_setup.h"
#include "bench_util.h"
#include "core/active/detector_sensor.h"
#include "core/recognition/recognizer.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"
#include "server/session_service.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;

namespace {

constexpr double kPi = 3.141592653589793;

v1::Pose ToProto(const Pose3& X) {
  v1::Pose p;
  p.set_parent_frame("world");
  p.set_child_frame("camera");
  const Quat q(X.linear());
  p.mutable_translation_m()->set_x(X.translation().x());
  p.mutable_translation_m()->set_y(X.translation().y());
  p.mutable_translation_m()->set_z(X.translation().z());
  p.mutable_rotation()->set_w(q.w());
  p.mutable_rotation()->set_x(q.x());
  p.mutable_rotation()->set_y(q.y());
  p.mutable_rotation()->set_z(q.z());
  return p;
}

v1::DepthImage ToProto(const DepthImage& d, const PinholeCamera& c, const Pose3& X_WC) {
  v1::DepthImage out;
  auto* k = out.mutable_intrinsics();
  k->set_width_px(c.width_px);
  k->set_height_px(c.height_px);
  k->set_fx_px(c.fx_px);
  k->set_fy_px(c.fy_px);
  k->set_cx_px(c.cx_px);
  k->set_cy_px(c.cy_px);
  std::string bytes(d.depth_m.size() * 2, '\0');
  for (size_t i = 0; i < d.depth_m.size(); ++i) {
    const auto mm = static_cast<std::uint16_t>(std::lround(d.depth_m[i] * 1000.0));
    bytes[2 * i] = static_cast<char>(mm & 0xff);
    bytes[2 * i + 1] = static_cast<char>(mm >> 8);
  }
  out.set_depth_mm_u16(bytes);
  *out.mutable_x_wc() = ToProto(X_WC);
  return out;
}

struct Timings {
  std::vector<double> create_ms, observe_ms, next_ms;
  json Summary() const {
    auto row = [](const std::vector<double>& v) {
      return json{{"n", v.size()}, {"p50_ms", bench::Percentile(v, 0.5)}, {"p99_ms", bench::Percentile(v, 0.99)},
                  {"mean_ms", v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size()}};
    };
    return {{"CreateSession", row(create_ms)}, {"Observe", row(observe_ms)}, {"NextBestView", row(next_ms)}};
  }
};

double Ms(double t0) { return 1000 * (bench::NowSeconds() - t0); }

}  // namespace

int main(int argc, char** argv) {
  std::string cache = "build/bench-cache", store_dir = "/tmp/vantage-bench-session", json_path, policy_name = "non-myopic";
  int obs_samples = 20, obs_views = 128, sessions = 4, views = 12;
  std::int64_t pomdp_backups = kDefaultActiveSolveBackups;
  std::uint64_t seed = 1;
  CLI::App app{"bench_session: Observe and NextBestView in the session service, durable store against memory:"};
  app.add_option("--db-cache", cache, "Cache of the recognition database and observation model")->capture_default_str();
  app.add_option("--obs-samples", obs_samples, "Samples of the cached observation model")->capture_default_str();
  app.add_option("--obs-views", obs_views, "Fine viewpoints of the cached observation model")->capture_default_str();
  app.add_option("--sessions", sessions, "Sessions per store")->capture_default_str();
  app.add_option("--views", views, "Observe + NextBestView calls per session")->capture_default_str();
  app.add_option("--policy", policy_name, "View policy of the sessions (static, random, greedy-mi, non-myopic)")
      ->capture_default_str();
  app.add_option("--pomdp-backups", pomdp_backups, "Solve budget of a non-myopic policy, backups (solved once, then cached)")
      ->capture_default_str();
  app.add_option("--store-dir", store_dir, "Where the SQLite store is made (emptied first)")->capture_default_str();
  app.add_option("--seed", seed, "Seed of the scenes, cameras and sensor noise")->capture_default_str();
  app.add_option("--json", json_path, "Write the figures as JSON");
  CLI11_PARSE(app, argc, argv);
  v1::ViewPolicy policy;
  if (policy_name == "static") policy = v1::VIEW_POLICY_STATIC;
  else if (policy_name == "random") policy = v1::VIEW_POLICY_RANDOM;
  else if (policy_name == "greedy-mi") policy = v1::VIEW_POLICY_GREEDY_MI;
  else if (policy_name == "non-myopic") policy = v1::VIEW_POLICY_NON_MYOPIC;
  else {
    std::fprintf(stderr, "--policy: unknown policy '%s'\n", policy_name.c_str());
    return 2;
  }

  ObservationModelOptions obs;
  obs.samples = obs_samples;
  obs.num_fine_viewpoints = obs_views;
  const bench::ActiveSetup setup = bench::LoadActiveSetup(cache, obs);
  auto loaded = std::make_shared<server::LoadedDatabase>();
  loaded->database = setup.db;
  loaded->recognizer = OrDie(Recognizer::Create(setup.db, setup.objects), "recognizer");
  loaded->objects = std::make_shared<const ObjectDatabase>(setup.objects);
  loaded->id = "bench";
  auto backend = std::make_shared<server::SessionBackend>();
  backend->db = loaded;
  backend->nominal = setup.nominal;
  backend->classifier =
      MakeRecognizerClassifier(std::shared_ptr<const Recognizer>(loaded, loaded->recognizer.get()));

  namespace fs = std::filesystem;
  fs::remove_all(store_dir);
  fs::create_directories(store_dir);
  server::SessionServiceOptions so;
  so.planning.solve_backups = pomdp_backups;
  so.policies.cache_dir = cache;
  const std::string sqlite_path = store_dir + "/sessions.db";
  std::string notice;
  server::SessionServiceImpl durable(so, nullptr, OrDie(server::OpenSessionStore("sqlite:" + sqlite_path, &notice), "store"));
  server::SessionServiceImpl memory(so, nullptr, server::MakeMemorySessionStore());
  for (auto* s : {&durable, &memory})
    if (Status st = s->SetBackend(backend); !st.ok()) {
      std::fprintf(stderr, "%s\n", st.ToString().c_str());
      return 1;
    }

  // The scenes and the views the robot sends.
  const PinholeCamera camera = PinholeCamera::AsusXtion();
  const NoiseOptions noise = ObservationModelOptions::DefaultSensorNoise();
  std::vector<std::vector<std::pair<Pose3, DepthImage>>> scene_views;
  for (int s = 0; s < sessions; ++s) {
    SceneGeneratorOptions go;
    go.seed = seed * 1000 + s;
    go.num_objects = 6;
    go.target = TargetPlacement{"handlebottle", 0, 0, 0.7 * s, false};
    const Scene scene = OrDie(GenerateScene(setup.objects, go), "scene");
    auto renderer = OrDie(SceneRenderer::Create(scene, setup.objects), "renderer");
    RandomEngine rng = MakeEngine(seed, s);
    std::vector<std::pair<Pose3, DepthImage>> vs;
    for (int v = 0; v < views; ++v) {
      const double az = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
      const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.05), 1.0, az, 0.6);
      RenderOptions ro;
      ro.num_threads = 2;
      vs.push_back({X_WC, OrDie(renderer->Render(camera, X_WC, ro, noise, DeriveSeed(seed, 100 * s + v)), "render").depth});
    }
    scene_views.push_back(std::move(vs));
  }

  Timings t_durable, t_memory;
  std::printf("%d sessions x %d views, policy %s, stores %s and memory:\n", sessions, views, policy_name.c_str(),
              ("sqlite:" + sqlite_path).c_str());
  for (int s = 0; s < sessions; ++s) {
    v1::CreateSessionRequest create;
    create.set_mode(v1::SESSION_MODE_ACTIVE);
    auto* c = create.add_classes_of_interest();
    c->set_model("handlebottle");
    c->set_yaw_bins(6);
    create.set_policy(policy);
    create.set_seed(seed + s);
    std::string ids[2];
    server::SessionServiceImpl* services[2] = {&durable, &memory};
    Timings* timings[2] = {&t_durable, &t_memory};
    for (int k = 0; k < 2; ++k) {
      v1::CreateSessionResponse res;
      const double t0 = bench::NowSeconds();
      const grpc::Status st = services[k]->CreateSession(nullptr, &create, &res);
      timings[k]->create_ms.push_back(Ms(t0));
      if (!st.ok()) {
        std::fprintf(stderr, "CreateSession: %s\n", st.error_message().c_str());
        return 1;
      }
      ids[k] = res.session_id();
    }
    for (int v = 0; v < views; ++v) {
      const auto& [X_WC, depth] = scene_views[s][v];
      for (int k0 = 0; k0 < 2; ++k0) {
        const int k = (v + k0) % 2;  // alternate which store goes first
        v1::ObserveRequest req;
        req.set_session_id(ids[k]);
        *req.mutable_depth_image() = ToProto(depth, camera, X_WC);
        v1::ObserveResponse ores;
        double t0 = bench::NowSeconds();
        grpc::Status st = services[k]->Observe(nullptr, &req, &ores);
        timings[k]->observe_ms.push_back(Ms(t0));
        if (!st.ok()) {
          std::fprintf(stderr, "Observe: %s\n", st.error_message().c_str());
          return 1;
        }
        v1::NextBestViewRequest nreq;
        nreq.set_session_id(ids[k]);
        v1::NextBestViewResponse nres;
        t0 = bench::NowSeconds();
        st = services[k]->NextBestView(nullptr, &nreq, &nres);
        timings[k]->next_ms.push_back(Ms(t0));
        if (!st.ok()) {
          std::fprintf(stderr, "NextBestView: %s\n", st.error_message().c_str());
          return 1;
        }
      }
    }
    std::printf("  session %d done\n", s);
    std::fflush(stdout);
  }
  const json d = t_durable.Summary(), m = t_memory.Summary();
  std::printf("\n%-14s %22s %22s %10s\n", "call", "sqlite p50 / p99 ms", "memory p50 / p99 ms", "p50 extra");
  for (const char* rpc : {"CreateSession", "Observe", "NextBestView"}) {
    const double dp50 = d[rpc]["p50_ms"], dp99 = d[rpc]["p99_ms"], mp50 = m[rpc]["p50_ms"], mp99 = m[rpc]["p99_ms"];
    std::printf("%-14s %10.3f / %9.3f %10.3f / %9.3f %9.1f%%\n", rpc, dp50, dp99, mp50, mp99,
                mp50 > 0 ? 100 * (dp50 - mp50) / mp50 : 0.0);
  }
  const double overhead = 100 * (d["Observe"]["p50_ms"].get<double>() - m["Observe"]["p50_ms"].get<double>()) /
                          m["Observe"]["p50_ms"].get<double>();
  std::printf("store overhead on Observe (p50): %+.1f %% (target <= 10 %%)\n", overhead);
  if (!json_path.empty()) {
    json out = {{"machine", bench::Machine()},
                {"sessions", sessions},
                {"views_per_session", views},
                {"policy", policy_name},
                {"sqlite", d},
                {"memory", m},
                {"observe_p50_overhead_percent", overhead}};
    std::ofstream(json_path) << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
