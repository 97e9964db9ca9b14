// vantage-recognition: the stateless gRPC recognition server
// (vantage.v1.RecognitionService, proto/vantage/v1/recognition.proto).
//
// Startup does not block: the gRPC server listens at once, with the standard
// health service (grpc.health.v1) reporting NOT_SERVING while the database is
// loaded or trained on a background thread, then SERVING. Server reflection is
// on. SIGTERM / SIGINT shut down gracefully (in-flight calls get
// --shutdown-grace-s to finish; then they are cancelled, which stops their
// work between pipeline stages).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <thread>

#include "server/database_loader.h"
#include "server/metrics.h"
#include "server/server_startup.h"
#include "server/recognition_service.h"
#include "server/server_runner.h"

namespace {

using namespace vantage;
using namespace vantage::server;

constexpr const char* kServiceName = "vantage.v1.RecognitionService";

struct Flags {
  ServingFlags serving{"127.0.0.1:50051", "127.0.0.1:9464"};
  std::string models_dir;
  double scale = 1.0;
  std::string database_file;
  std::string cache_dir = DefaultCacheDir();
  int viewpoints = 48;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
};

int Run(const Flags& flags) {
  BlockServerSignals();  // before any thread starts: signals go to RunServer's sigwait
  ConfigureLogging(flags.serving, "vantage-recognition");
  if (Status st = flags.serving.Validate(); !st.ok()) {
    spdlog::error("{}", st.message());
    return 2;
  }
  ServiceOptions so;
  so.max_message_bytes = flags.serving.max_message_bytes();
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

  Metrics metrics;
  LoadProgress progress;
  RecognitionServiceImpl service(so, &metrics, &progress);
  ServerSpec spec = ServingSpec(flags.serving, "vantage-recognition");
  spec.health_services = {kServiceName};
  spec.listening_note = "max message " + std::to_string(flags.serving.max_message_mb) + " MB, " +
                        std::to_string(flags.threads) + " workers";
  spec.metrics = &metrics;
  spec.service = &service;
  spec.load = [&](ServerControl&) -> Status {
    auto loaded = LoadOrTrainDatabase(source, &progress);
    if (!loaded.ok()) return Status(loaded.status().code(), "cannot load the recognition database: " +
                                                                loaded.status().message());
    const auto& db = *loaded;
    metrics.SetDatabase(true, db->load_seconds, static_cast<int>(db->database->templates().size()));
    service.SetDatabase(db);
    spdlog::info("SERVING: {} models, {} templates, database {} from {} in {:.1f} s", db->models.size(),
                 db->database->templates().size(), db->id, db->origin, db->load_seconds);
    return Status::Ok();
  };
  return RunServer(spec);
}

}  // namespace

int main(int argc, char** argv) {
  Flags f;
  CLI::App app{"vantage-recognition: the stateless gRPC recognition server (vantage.v1.RecognitionService).\n"
               "Health (grpc.health.v1) is NOT_SERVING until the database is loaded or trained, then SERVING."};
  app.add_option("--models", f.models_dir, "Directory of mesh files (default: the built-in database)");
  app.add_option("--scale", f.scale, "Scale of the mesh files (0.001 for millimetres)")->capture_default_str();
  app.add_option("--database", f.database_file, "A trained recognition database to load (`vantage train`)");
  app.add_option("--cache-dir", f.cache_dir,
                 "Where databases trained on start are cached (default: $VANTAGE_CACHE_DIR or ~/.cache/vantage; "
                 "empty = no cache)")
      ->capture_default_str();
  app.add_option("--viewpoints", f.viewpoints, "Training viewpoints per model when training")->capture_default_str();
  app.add_option("--threads", f.threads, "Recognitions computed at once, and training threads")->capture_default_str();
  AddServingOptions(app, &f.serving);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return Run(f);
}
