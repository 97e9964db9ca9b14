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
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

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
#include "server/session_service.h"

namespace {

using namespace vantage;
using namespace vantage::server;

constexpr const char* kServiceName = "vantage.v1.SessionService";

struct Flags {
  std::string listen = "127.0.0.1:50052";
  std::string metrics_listen = "127.0.0.1:9092";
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
  double pomdp_seconds = 20;
  double session_idle_timeout_s = 600;
  int max_sessions = 64;
  int max_message_mb = 64;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string log_level = "info";
  double shutdown_grace_s = 5.0;
  std::string port_file;
};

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
    const grpc::Status st = CheckRecognitionServer(*stub, db, std::chrono::seconds(5), &remote_id);
    if (st.ok()) {
      if (remote_id != db.id)
        spdlog::warn(
            "the recognition server's database is {}, the session server's {}: the same models and "
            "viewpoints, but trained apart (check that both use the same training options)",
            remote_id, db.id);
      spdlog::info("the recognition server at {} serves the same models ({:.1f} s)", address, SecondsSince(t0));
      return true;
    }
    const bool mismatch = st.error_code() == grpc::StatusCode::FAILED_PRECONDITION;
    const std::string what = (mismatch ? "" : "waiting for the recognition server at " + address + ": ") +
                             std::string(GrpcCodeName(st.error_code())) + ": " + st.error_message();
    service.SetLoadingState(mismatch ? "not serving: " + st.error_message() : what);
    const auto now = std::chrono::steady_clock::now();
    if (what != last || now - last_log > std::chrono::seconds(mismatch ? 60 : 15)) {
      if (mismatch)
        spdlog::error("refusing to serve: {} (recognition server at {})", st.error_message(), address);
      else
        spdlog::info("{}", what);
      last = what;
      last_log = now;
    }
    for (int i = 0; i < (mismatch ? 50 : 10) && !stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

int Run(const Flags& flags) {
  spdlog::set_level(spdlog::level::from_str(flags.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [vantage-session] %v");

  if (flags.max_message_mb < 1 || flags.max_message_mb > 2047) {
    spdlog::error("--max-message-mb must be in 1..2047 (got {})", flags.max_message_mb);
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
  so.max_message_bytes = static_cast<std::size_t>(flags.max_message_mb) << 20;
  so.max_sessions = flags.max_sessions;
  so.idle_timeout_s = flags.session_idle_timeout_s;
  so.pomdp_seconds = flags.pomdp_seconds;
  so.cache_dir = flags.cache_dir;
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

  // Signals go to sigwait below, not to whichever thread runs: block them
  // before any thread is created (threads inherit the mask).
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);  // sent by the loader when it cannot load
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  SessionMetrics metrics;
  int metrics_port = 0;
  if (!flags.metrics_listen.empty()) {
    if (Status st = metrics.Serve(flags.metrics_listen); !st.ok()) {
      spdlog::error("{}", st.message());
      return 1;
    }
    metrics_port = metrics.port();
    spdlog::info("metrics on http://{}/metrics", WithPort(flags.metrics_listen, metrics_port));
  }

  SessionServiceImpl service(so, &metrics);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int grpc_port = 0;
  builder.AddListeningPort(flags.listen, grpc::InsecureServerCredentials(), &grpc_port);
  builder.SetMaxReceiveMessageSize(static_cast<int>(so.max_message_bytes));
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || grpc_port == 0) {
    spdlog::error("--listen: cannot listen on '{}'", flags.listen);
    return 1;
  }
  grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
  health->SetServingStatus(false);
  health->SetServingStatus(kServiceName, false);
  const std::string address = WithPort(flags.listen, grpc_port);
  spdlog::info(
      "listening on {} (health NOT_SERVING until the observation model is ready; recognition: {}; max {} "
      "sessions, idle timeout {} s)",
      address, flags.in_process ? std::string("in process") : flags.recognition, flags.max_sessions,
      flags.session_idle_timeout_s);
  if (!flags.port_file.empty() && !WritePortFile(flags.port_file, address, grpc_port, metrics_port))
    spdlog::warn("--port-file: cannot write '{}'", flags.port_file);

  // The database, the recognition server check and the observation model, on a background thread.
  std::atomic<bool> loader_done{false}, stopping{false};
  std::atomic<int> load_failed{0};
  std::thread loader([&] {
    const auto t0 = std::chrono::steady_clock::now();
    auto fail = [&](const std::string& message) {
      spdlog::error("{}", message);
      service.SetLoadingState("not serving: " + message);
      load_failed = 1;
      loader_done = true;
      kill(getpid(), SIGUSR1);
    };
    LoadProgress progress;
    auto loaded = LoadOrTrainDatabase(source, &progress);
    if (!loaded.ok()) return fail("cannot load the recognition database: " + loaded.status().ToString());
    const std::shared_ptr<const LoadedDatabase> db = *loaded;
    spdlog::info("recognition database {}: {} models, {} templates, from {}", db->id, db->models.size(),
                 db->database->templates().size(), db->origin);

    auto backend = std::make_shared<SessionBackend>();
    backend->db = db;
    if (flags.in_process) {
      backend->classifier = MakeInProcessClassifier(db);
    } else {
      grpc::ChannelArguments args;
      args.SetMaxSendMessageSize(-1);
      auto channel = grpc::CreateCustomChannel(flags.recognition, grpc::InsecureChannelCredentials(), args);
      service.SetLoadingState("waiting for the recognition server at " + flags.recognition);
      if (!WaitForRecognitionServer(channel, flags.recognition, *db, service, stopping)) {
        loader_done = true;
        return;
      }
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
    if (!nominal.ok()) return fail("cannot build the observation model: " + nominal.status().ToString());
    backend->nominal = *nominal;
    spdlog::info("observation model {} {} in {:.1f} s", (*nominal)->key(),
                 from_cache ? "loaded from the cache" : "built", SecondsSince(t_obs));
    const std::string classifier = backend->classifier->Describe();
    if (Status st = service.SetBackend(std::move(backend)); !st.ok()) return fail(st.ToString());
    metrics.SetModel(true, SecondsSince(t0));
    health->SetServingStatus(kServiceName, true);
    health->SetServingStatus(true);
    spdlog::info("SERVING: {} models, classifier {}, in {:.1f} s", db->models.size(), classifier, SecondsSince(t0));
    loader_done = true;
  });

  int sig = 0;
  sigwait(&signals, &sig);
  stopping = true;
  const int exit_code = load_failed ? 1 : 0;
  spdlog::info("{}; shutting down (grace {:.1f} s)", sig == SIGUSR1 ? "cannot serve" : strsignal(sig),
               flags.shutdown_grace_s);
  health->SetServingStatus(false);
  health->SetServingStatus(kServiceName, false);
  server->Shutdown(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<long>(flags.shutdown_grace_s * 1000)));
  server->Wait();
  if (!flags.port_file.empty()) {
    std::error_code ec;
    std::filesystem::remove(flags.port_file, ec);
  }
  // Training and the observation model build cannot be interrupted; their result is not needed any more.
  for (int i = 0; i < 20 && !loader_done; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!loader_done) {
    spdlog::info("stopped while loading; exiting without waiting for it");
    spdlog::shutdown();
    std::fflush(nullptr);
    std::_Exit(exit_code);
  }
  loader.join();
  spdlog::info("stopped");
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  Flags f;
  CLI::App app{
      "vantage-session: the stateful gRPC session server (vantage.v1.SessionService): active recognition\n"
      "sessions that hold the hypothesis belief of every object and return the next best view.\n"
      "Health (grpc.health.v1) is NOT_SERVING until the database and the observation model are ready."};
  app.add_option("--listen", f.listen, "gRPC address HOST:PORT (port 0: the OS picks one)")->capture_default_str();
  app.add_option("--metrics-listen", f.metrics_listen, "Prometheus /metrics address HOST:PORT; empty = off")
      ->capture_default_str();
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
  app.add_option("--pomdp-seconds", f.pomdp_seconds,
                 "Solve budget of a NON_MYOPIC policy, seconds (once per hypothesis set and costs; then cached)")
      ->capture_default_str();
  app.add_option("--session-idle-timeout-s", f.session_idle_timeout_s,
                 "A session without a call for this many seconds is closed")
      ->capture_default_str();
  app.add_option("--max-sessions", f.max_sessions, "Sessions open at once (CreateSession is RESOURCE_EXHAUSTED beyond)")
      ->capture_default_str();
  app.add_option("--threads", f.threads, "Training and observation-model threads")->capture_default_str();
  AddServingOptions(app, &f.max_message_mb, &f.log_level, &f.shutdown_grace_s, &f.port_file);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return Run(f);
}
