#include "server/server_startup.h"

#include <unistd.h>

#include <CLI/CLI.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace vantage::server {

std::string WithPort(const std::string& listen, int port) {
  const auto colon = listen.rfind(':');
  return (colon == std::string::npos ? listen : listen.substr(0, colon)) + ":" + std::to_string(port);
}

bool WritePortFile(const std::string& path, const std::string& address, int grpc_port, int metrics_port) {
  const nlohmann::json j = {{"address", address},
                            {"grpc_port", grpc_port},
                            {"metrics_port", metrics_port},
                            {"pid", static_cast<int>(getpid())}};
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    if (!(f << j.dump() << "\n")) return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  return !ec;
}

void AddServingOptions(CLI::App& app, int* max_message_mb, std::string* log_level, double* shutdown_grace_s,
                       std::string* port_file) {
  app.add_option("--max-message-mb", *max_message_mb, "Largest request accepted, MiB (RESOURCE_EXHAUSTED above)")
      ->capture_default_str();
  app.add_option("--log-level", *log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--shutdown-grace-s", *shutdown_grace_s,
                 "On SIGTERM/SIGINT, seconds in-flight calls get before they are cancelled")
      ->capture_default_str();
  app.add_option("--port-file", *port_file,
                 "Write {\"address\", \"grpc_port\", \"metrics_port\", \"pid\"} as JSON here once listening");
}

Result<DatabaseSource> DatabaseSourceFromFlags(const std::string& models_dir, double scale,
                                               const std::string& database_file, const std::string& cache_dir,
                                               int viewpoints, int threads) {
  DatabaseSource source;
  source.models_dir = models_dir;
  source.models_scale = scale;
  source.database_file = database_file;
  source.cache_dir = cache_dir;
  source.training.templates.num_viewpoints = viewpoints;
  source.training.num_threads = threads;
  source.training.templates.num_threads = threads;
  if (Status st = source.training.Validate(); !st.ok())
    return InvalidArgument("bad training options (--viewpoints, --threads): " + st.message());
  return source;
}

}  // namespace vantage::server
