// vantage-recognition: the stateless gRPC recognition server
// (vantage.v1.RecognitionService, proto/vantage/v1/recognition.proto).
//
// Startup does not block: the gRPC server listens at once, with the standard
// health service (grpc.health.v1) reporting NOT_SERVING while the database is
// loaded or trained on a background thread, then SERVING. Server reflection is
// on. SIGTERM / SIGINT shut down gracefully (in-flight calls get
// --shutdown-grace-s to finish; then they are cancelled, which stops their
// work between pipeline stages).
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
#include <thread>

#include "server/database_loader.h"
#include "server/metrics.h"
#include "server/server_startup.h"
#include "server/recognition_service.h"

namespace {

using namespace vantage;
using namespace vantage::server;

constexpr const char* kServiceName = "vantage.v1.RecognitionService";

struct Flags {
  std::string listen = "127.0.0.1:50051";
  std::string metrics_listen = "127.0.0.1:9464";
  std::string models_dir;
  double scale = 1.0;
  std::string database_file;
  std::string cache_dir = DefaultCacheDir();
  int viewpoints = 48;
  int max_message_mb = 64;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string log_level = "info";
  double shutdown_grace_s = 5.0;
  std::string port_file;
};

int Run(const Flags& flags) {
  spdlog::set_level(spdlog::level::from_str(flags.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [vantage-recognition] %v");

  if (flags.max_message_mb < 1 || flags.max_message_mb > 2047) {
    spdlog::error("--max-message-mb must be in 1..2047 (got {})", flags.max_message_mb);
    return 2;
  }
  ServiceOptions so;
  so.max_message_bytes = static_cast<std::size_t>(flags.max_message_mb) << 20;
  so.max_concurrent = flags.threads;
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

  // Signals go to sigwait below, not to whichever thread runs: block them
  // before any thread is created (threads inherit the mask).
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);  // sent by the loader when the database cannot be loaded
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  Metrics metrics;
  int metrics_port = 0;
  if (!flags.metrics_listen.empty()) {
    if (Status st = metrics.Serve(flags.metrics_listen); !st.ok()) {
      spdlog::error("{}", st.message());
      return 1;
    }
    metrics_port = metrics.port();
    spdlog::info("metrics on http://{}/metrics", WithPort(flags.metrics_listen, metrics_port));
  }

  LoadProgress progress;
  RecognitionServiceImpl service(so, &metrics, &progress);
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
  spdlog::info("listening on {} (health NOT_SERVING until the database is ready; max message {} MB, {} workers)",
               address, flags.max_message_mb, flags.threads);
  if (!flags.port_file.empty() && !WritePortFile(flags.port_file, address, grpc_port, metrics_port))
    spdlog::warn("--port-file: cannot write '{}'", flags.port_file);

  // The database, on a background thread.
  std::atomic<bool> loader_done{false};
  std::atomic<int> load_failed{0};
  std::thread loader([&] {
    auto loaded = LoadOrTrainDatabase(source, &progress);
    if (!loaded.ok()) {
      spdlog::error("cannot load the recognition database: {}", loaded.status().ToString());
      load_failed = 1;
      loader_done = true;
      kill(getpid(), SIGUSR1);
      return;
    }
    const auto& db = *loaded;
    metrics.SetDatabase(true, db->load_seconds, static_cast<int>(db->database->templates().size()));
    service.SetDatabase(db);
    health->SetServingStatus(kServiceName, true);
    health->SetServingStatus(true);
    spdlog::info("SERVING: {} models, {} templates, database {} from {} in {:.1f} s", db->models.size(),
                 db->database->templates().size(), db->id, db->origin, db->load_seconds);
    loader_done = true;
  });

  int sig = 0;
  sigwait(&signals, &sig);
  const int exit_code = load_failed ? 1 : 0;
  spdlog::info("{}; shutting down (grace {:.1f} s)", sig == SIGUSR1 ? "no database" : strsignal(sig),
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
  if (!loader_done) {
    // Training cannot be interrupted; its result is not needed any more.
    spdlog::info("stopped while the database was loading; exiting without waiting for it");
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
  CLI::App app{"vantage-recognition: the stateless gRPC recognition server (vantage.v1.RecognitionService).\n"
               "Health (grpc.health.v1) is NOT_SERVING until the database is loaded or trained, then SERVING."};
  app.add_option("--listen", f.listen, "gRPC address HOST:PORT (port 0: the OS picks one)")->capture_default_str();
  app.add_option("--metrics-listen", f.metrics_listen, "Prometheus /metrics address HOST:PORT; empty = off")
      ->capture_default_str();
  app.add_option("--models", f.models_dir, "Directory of mesh files (default: the built-in database)");
  app.add_option("--scale", f.scale, "Scale of the mesh files (0.001 for millimetres)")->capture_default_str();
  app.add_option("--database", f.database_file, "A trained recognition database to load (`vantage train`)");
  app.add_option("--cache-dir", f.cache_dir,
                 "Where databases trained on start are cached (default: $VANTAGE_CACHE_DIR or ~/.cache/vantage; "
                 "empty = no cache)")
      ->capture_default_str();
  app.add_option("--viewpoints", f.viewpoints, "Training viewpoints per model when training")->capture_default_str();
  app.add_option("--threads", f.threads, "Recognitions computed at once, and training threads")->capture_default_str();
  AddServingOptions(app, &f.max_message_mb, &f.log_level, &f.shutdown_grace_s, &f.port_file);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return Run(f);
}
