#include "server/server_startup.h"

#include <spdlog/spdlog.h>

#include <cmath>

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

void AddServingOptions(CLI::App& app, ServingFlags* f) {
  app.add_option("--listen", f->listen, "gRPC address HOST:PORT (port 0: the OS picks one)")->capture_default_str();
  app.add_option("--metrics-listen", f->metrics_listen, "Prometheus /metrics address HOST:PORT; empty = off")
      ->capture_default_str();
  app.add_option("--max-message-mb", f->max_message_mb, "Largest request accepted, MiB (RESOURCE_EXHAUSTED above)")
      ->capture_default_str();
  app.add_option("--log-level", f->log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_option("--shutdown-grace-s", f->shutdown_grace_s,
                 "On SIGTERM/SIGINT, seconds in-flight calls get before they are cancelled")
      ->capture_default_str();
  app.add_option("--port-file", f->port_file,
                 "Write {\"address\", \"grpc_port\", \"metrics_port\", \"pid\"} as JSON here once listening");
}

Status ServingFlags::Validate() const {
  if (max_message_mb < 1 || max_message_mb > 2047)
    return InvalidArgument("--max-message-mb must be in 1..2047 (got " + std::to_string(max_message_mb) + ")");
  if (!(shutdown_grace_s >= 0) || !std::isfinite(shutdown_grace_s))
    return InvalidArgument("--shutdown-grace-s must be finite and >= 0");
  return Status::Ok();
}

void ConfigureLogging(const ServingFlags& flags, const std::string& server_name) {
  spdlog::set_level(spdlog::level::from_str(flags.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [" + server_name + "] %v");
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
