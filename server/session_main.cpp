// vantage-session: the stateful gRPC session server
// (vantage.v1.SessionService, proto/vantage/v1/session.proto).
//
// Startup does not block: the gRPC server listens at once, with the standard
// health service (grpc.health.v1) reporting NOT_SERVING while, on a
// background thread, the recognition database is loaded (the same one the
// recognition server uses: the session interprets its template indices),
// the recognition server is checked to serve the same models (--recognition;
// or --in-process: a Recognizer of its own), and the nominal observation
// model is loaded from --cache-dir or learned in simulation; then SERVING.
// Server reflection is on. SIGTERM / SIGINT shut down gracefully.
#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <thread>

#include "server/database_loader.h"
#include "server/metrics.h"
#include "server/server_startup.h"
#include "server/proto_convert.h"
#include "server/remote_classifier.h"
#include "server/server_runner.h"
#include "server/session_service.h"

namespace {

using namespace vantage;
using namespace vantage::server;

constexpr const char* kServiceName = "vantage.v1.SessionService";

struct Flags {
  ServingFlags serving{"127.0.0.1:50052", "127.0.0.1:9092"};
  std::string recognition = "127.0.0.1:50051";
  bool in_process = false;
  std::string models_dir;
  double scale = 1.0;
  std::string database_file;
  std::string cache_dir = DefaultCacheDir();
  int viewpoints = 48;
  // Observation model (dissertation sec. 5.4: 128 fine viewpoints, 20 detector
  // runs each). The build describes views × models × samples clouds once
  // (≈ 0.23 s each on 2 cores: 3 samples ≈ 33 min for the built-in models,
  // 20 ≈ 3.6 h) and is cached; see server/README.md.
  int obs_views = 128;
  int obs_samples = 3;
  std::int64_t pomdp_backups = kDefaultActiveSolveBackups;
  double pomdp_max_seconds = 300;
  double pomdp_max_memory_mb = 2048;
  std::string policy_dir;
  int policy_cache_max_files = 32;
  double policy_cache_max_mb = 1024;
  double session_idle_timeout_s = 600;
  std::string session_store;  // default: sqlite:<cache dir>/sessions.db, memory: without a cache dir
  int max_sessions = 64;
  double recognition_check_s = 2;
  int rollout_workers = 0;  // 0 = --threads
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
};

std::size_t MegabytesToBytes(double mb) { return static_cast<std::size_t>(mb * (1 << 20)); }

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Waits until the recognition server serves the session's database. Retries
// while it is unavailable (it may be training) and while it serves another
// database (it may be restarted with the right one), logging why.
bool WaitForRecognitionServer(const std::shared_ptr<grpc::Channel>& channel, const std::string& address,
                              const LoadedDatabase& db, SessionServiceImpl& service, const std::atomic<bool>& stop) {
  auto stub = v1::RecognitionService::NewStub(channel);
  std::string last;
  auto last_log = std::chrono::steady_clock::now() - std::chrono::hours(1);
  const auto t0 = std::chrono::steady_clock::now();
  while (!stop) {
    std::string remote_id;
    const Status st = CheckRecognitionServer(*stub, db, std::chrono::seconds(5), &remote_id);
    if (st.ok()) {
      if (remote_id != db.id)
        spdlog::warn(
            "the recognition server's database is {}, the session server's {}: the same models and "
            "viewpoints, but trained apart (check that both use the same training options)",
            remote_id, db.id);
      spdlog::info("the recognition server at {} serves the same models ({:.1f} s)", address, SecondsSince(t0));
      return true;
    }
    const bool mismatch = st.code() == StatusCode::kFailedPrecondition;
    const std::string what = (mismatch ? "" : "waiting for the recognition server at " + address + ": ") + st.ToString();
    service.SetLoadingState(mismatch ? "not serving: " + st.message() : what);
    const auto now = std::chrono::steady_clock::now();
    if (what != last || now - last_log > std::chrono::seconds(mismatch ? 60 : 15)) {
      if (mismatch)
        spdlog::error("refusing to serve: {} (recognition server at {})", st.message(), address);
      else
        spdlog::info("{}", what);
      last = what;
      last_log = now;
    }
    for (int i = 0; i < (mismatch ? 50 : 10) && !stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

// While the server runs: the recognition server's health, checked every
// `period`; "vantage.v1.SessionService" is NOT_SERVING while it is down (no
// Observe can succeed) and SERVING again once it answers; "" stays SERVING
// (the process is alive and its sessions can be read).
void MonitorRecognitionServer(const std::shared_ptr<grpc::Channel>& channel, const std::string& address,
                              const LoadedDatabase& db, ServerControl& control, std::chrono::milliseconds period) {
  auto stub = v1::RecognitionService::NewStub(channel);
  bool serving = true;
  while (!control.stopping()) {
    for (auto slept = std::chrono::milliseconds(0); slept < period && !control.stopping();
         slept += std::chrono::milliseconds(50))
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (control.stopping()) break;
    std::string remote_id;
    const Status st = CheckRecognitionServer(*stub, db, std::chrono::seconds(2), &remote_id);
    if (st.ok() != serving) {
      serving = st.ok();
      control.SetServing(kServiceName, serving);
      if (serving)
        spdlog::info("the recognition server at {} answers again: {} SERVING", address, kServiceName);
      else
        spdlog::error("the recognition server at {} does not answer ({}): {} NOT_SERVING until it does", address,
                      st.ToString(), kServiceName);
    }
  }
}

int Run(const Flags& flags) {
  BlockServerSignals();  // before any thread starts: signals go to RunServer's sigwait
  ConfigureLogging(flags.serving, "vantage-session");
  if (Status st = flags.serving.Validate(); !st.ok()) {
    spdlog::error("{}", st.message());
    return 2;
  }
  if (flags.threads < 1) {
    spdlog::error("--threads must be >= 1 (got {})", flags.threads);
    return 2;
  }
  if (!flags.in_process && flags.recognition.empty()) {
    spdlog::error("--recognition HOST:PORT is empty; give the recognition server's address or --in-process");
    return 2;
  }
  SessionServiceOptions so;
  so.max_message_bytes = flags.serving.max_message_bytes();
  so.registry.max_sessions = flags.max_sessions;
  so.registry.idle_timeout_s = flags.session_idle_timeout_s;
  so.planning.solve_backups = flags.pomdp_backups;
  so.policies.cache_dir = flags.cache_dir;
  so.policies.solve_max_seconds = flags.pomdp_max_seconds;
  so.policies.solve_max_memory_bytes = MegabytesToBytes(flags.pomdp_max_memory_mb);
  if (!flags.policy_dir.empty() && !std::filesystem::is_directory(flags.policy_dir)) {
    spdlog::error("--policy-dir '{}' is not a directory", flags.policy_dir);
    return 2;
  }
  so.policies.policy_dir = flags.policy_dir;
  so.policies.max_policy_files = flags.policy_cache_max_files;
  so.policies.max_policy_bytes = MegabytesToBytes(flags.policy_cache_max_mb);
  so.rollout_workers = flags.rollout_workers > 0 ? flags.rollout_workers : flags.threads;
  if (Status st = so.Validate(); !st.ok()) {
    spdlog::error("{}", st.message());
    return 2;
  }
  auto db_source = DatabaseSourceFromFlags(flags.models_dir, flags.scale, flags.database_file, flags.cache_dir,
                                           flags.viewpoints, flags.threads);
  if (!db_source.ok()) {
    spdlog::error("{}", db_source.status().message());
    return 2;
  }
  const DatabaseSource source = std::move(db_source).value();
  ObservationModelOptions obs;
  obs.num_fine_viewpoints = flags.obs_views;
  obs.samples = flags.obs_samples;
  obs.num_threads = flags.threads;
  if (Status st = obs.Validate(); !st.ok()) {
    spdlog::error("bad observation model options (--obs-views, --obs-samples): {}", st.message());
    return 2;
  }
  const std::string store_spec = !flags.session_store.empty() ? flags.session_store
                                 : flags.cache_dir.empty()    ? std::string("memory:")
                                                              : "sqlite:" + flags.cache_dir + "/sessions.db";
  std::string notice;
  auto store = OpenSessionStore(store_spec, &notice);
  if (!store.ok()) {
    spdlog::error("--session-store: {}", store.status().message());
    return 2;
  }
  if (!notice.empty()) spdlog::error("{}", notice);
  spdlog::info("sessions are kept in {}", (*store)->Describe());

  SessionMetrics metrics;
  SessionServiceImpl service(so, &metrics, std::move(store).value());
  ServerSpec spec = ServingSpec(flags.serving, "vantage-session");
  spec.health_services = {kServiceName};
  spec.listening_note = "recognition: " + (flags.in_process ? std::string("in process") : flags.recognition) +
                        "; max " + std::to_string(flags.max_sessions) + " sessions, idle timeout " +
                        Num(flags.session_idle_timeout_s) + " s";
  spec.metrics = &metrics;
  spec.service = &service;
  std::shared_ptr<grpc::Channel> channel;
  spec.load = [&](ServerControl& control) -> Status {
    const auto t0 = std::chrono::steady_clock::now();
    LoadProgress progress;
    auto loaded = LoadOrTrainDatabase(source, &progress);
    if (!loaded.ok())
      return Status(loaded.status().code(), "cannot load the recognition database: " + loaded.status().message());
    const std::shared_ptr<const LoadedDatabase> db = *loaded;
    spdlog::info("recognition database {}: {} models, {} templates, from {}", db->id, db->models.size(),
                 db->database->templates().size(), db->origin);

    auto backend = std::make_shared<SessionBackend>();
    backend->db = db;
    if (flags.in_process) {
      backend->classifier = MakeRecognizerClassifier(std::shared_ptr<const Recognizer>(db, db->recognizer.get()));
    } else {
      grpc::ChannelArguments args;
      args.SetMaxSendMessageSize(-1);
      // Reconnect within seconds once a restarted recognition server listens
      // again (gRPC's default backoff grows to two minutes).
      args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 250);
      args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 250);
      args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
      channel = grpc::CreateCustomChannel(flags.recognition, grpc::InsecureChannelCredentials(), args);
      service.SetLoadingState("waiting for the recognition server at " + flags.recognition);
      std::atomic<bool> stop{false};
      std::thread watch([&] {
        while (!stop && !control.stopping()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
        stop = true;
      });
      const bool up = WaitForRecognitionServer(channel, flags.recognition, *db, service, stop);
      stop = true;
      watch.join();
      if (!up) return Status::Ok();  // stopping
      backend->classifier = MakeRemoteClassifier(channel, flags.recognition, db);
    }

    const auto t_obs = std::chrono::steady_clock::now();
    service.SetLoadingState("loading or building the observation model");
    spdlog::info("observation model: {} fine viewpoints x {} models x {} samples (cache: {})", obs.num_fine_viewpoints,
                 db->database->models().size(), obs.samples, flags.cache_dir.empty() ? "off" : flags.cache_dir);
    std::mutex progress_mutex;
    int last_decile = -1;
    bool from_cache = false;
    auto nominal = LoadOrBuildNominalModel(
        *db->database, *db->objects, obs, flags.cache_dir,
        [&](int done, int total) {
          const int decile = total > 0 ? 10 * done / total : 10;
          std::lock_guard lock(progress_mutex);
          if (decile <= last_decile) return;
          last_decile = decile;
          service.SetLoadingState("building the observation model (" + std::to_string(10 * decile) + "%)");
          spdlog::info("observation model: {}% ({}/{} jobs, {:.1f} s)", 10 * decile, done, total, SecondsSince(t_obs));
        },
        &from_cache);
    if (!nominal.ok())
      return Status(nominal.status().code(), "cannot build the observation model: " + nominal.status().message());
    backend->nominal = *nominal;
    spdlog::info("observation model {} {} in {:.1f} s", (*nominal)->key(),
                 from_cache ? "loaded from the cache" : "built", SecondsSince(t_obs));
    const std::string classifier = backend->classifier->Describe();
    VANTAGE_RETURN_IF_ERROR(service.SetBackend(std::move(backend)));
    metrics.SetModel(true, SecondsSince(t0));
    spdlog::info("SERVING: {} models, classifier {}, in {:.1f} s", db->models.size(), classifier, SecondsSince(t0));
    if (channel)
      control.RunInBackground([&, db] {
        MonitorRecognitionServer(channel, flags.recognition, *db, control,
                                 std::chrono::milliseconds(static_cast<long>(flags.recognition_check_s * 1000)));
      });
    return Status::Ok();
  };
  return RunServer(spec);
}

}  // namespace

int main(int argc, char** argv) {
  Flags f;
  CLI::App app{
      "vantage-session: the stateful gRPC session server (vantage.v1.SessionService): active recognition\n"
      "sessions that hold the hypothesis belief of every object and return the next best view.\n"
      "Health (grpc.health.v1) is NOT_SERVING until the database and the observation model are ready."};
  auto* remote = app.add_option("--recognition", f.recognition,
                                "The recognition server HOST:PORT that ranks the templates of each cluster "
                                "(it must serve the same database)")
                     ->capture_default_str();
  app.add_flag("--in-process", f.in_process, "Rank templates with a Recognizer of this server instead")
      ->excludes(remote);
  app.add_option("--models", f.models_dir,
                 "Directory of mesh files (default: the built-in database); as the recognition server's");
  app.add_option("--scale", f.scale, "Scale of the mesh files (0.001 for millimetres)")->capture_default_str();
  app.add_option("--database", f.database_file, "A trained recognition database to load (`vantage train`)");
  app.add_option("--cache-dir", f.cache_dir,
                 "Trained databases, observation models and solved policies (default: $VANTAGE_CACHE_DIR or "
                 "~/.cache/vantage; empty = no cache)")
      ->capture_default_str();
  app.add_option("--viewpoints", f.viewpoints,
                 "Training viewpoints per model when training (as the recognition server's)")
      ->capture_default_str();
  app.add_option("--obs-views", f.obs_views, "Fine viewpoints of the observation model (dissertation: 128)")
      ->capture_default_str();
  app.add_option("--obs-samples", f.obs_samples,
                 "Detector runs per (fine viewpoint, model) of the observation model (dissertation: 20; the build "
                 "time grows linearly with it, see server/README.md)")
      ->capture_default_str();
  app.add_option("--pomdp-backups", f.pomdp_backups,
                 "Solve budget of a NON_MYOPIC policy, in backups (once per hypothesis set and costs; then cached). "
                 "The same budget and model give the same policy on any machine")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--pomdp-max-seconds", f.pomdp_max_seconds,
                 "Wall-time cap of a solve, seconds (0 = none); a solve it stops is used but not cached")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--pomdp-max-memory-mb", f.pomdp_max_memory_mb,
                 "Memory bound of a solve, MiB (0 = none): CreateSession is RESOURCE_EXHAUSTED before solving a model "
                 "whose solve could need more")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--policy-dir", f.policy_dir,
                 "Directory of .policy files (APPL/SARSOP XML) that CreateSession may name in pomdp_policy "
                 "(default: none allowed)");
  app.add_option("--policy-cache-max-files", f.policy_cache_max_files,
                 "Solved policies kept in the cache dir (oldest removed first)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--policy-cache-max-mb", f.policy_cache_max_mb,
                 "Bytes of solved policies kept in the cache dir, MiB (oldest removed first)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--session-idle-timeout-s", f.session_idle_timeout_s,
                 "A session without a call for this many seconds is closed")
      ->capture_default_str();
  app.add_option("--max-sessions", f.max_sessions,
                 "Sessions open at once, counted in the store (CreateSession is RESOURCE_EXHAUSTED beyond)")
      ->capture_default_str();
  app.add_option("--session-store", f.session_store,
                 "Where sessions are kept: sqlite:PATH (survives restarts and crashes) or memory: (default: "
                 "sqlite:<cache dir>/sessions.db; memory: when there is no cache dir)");
  app.add_option("--rollout-workers", f.rollout_workers,
                 "Threads that roll out candidate pushes of INTERACTIVE sessions (0 = --threads)")
      ->capture_default_str();
  app.add_option("--recognition-check-s", f.recognition_check_s,
                 "How often the recognition server's health is checked once serving, seconds")
      ->capture_default_str();
  app.add_option("--threads", f.threads, "Training and observation-model threads")->capture_default_str();
  AddServingOptions(app, &f.serving);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return Run(f);
}
