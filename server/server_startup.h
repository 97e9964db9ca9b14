#pragma once
// Start-up pieces both servers share: listen addresses, the port file that
// scripts and tests read when a server starts on port 0, and the recognition
// database source from the common flags.
#include <string>

#include "core/common/status.h"
#include "server/database_loader.h"

namespace CLI {
class App;
}

namespace vantage::server {

// The options every server has.
struct ServingFlags {
  std::string listen;          // --listen HOST:PORT
  std::string metrics_listen;  // --metrics-listen HOST:PORT, empty = off
  int max_message_mb = 64;
  std::string log_level = "info";
  double shutdown_grace_s = 5.0;
  std::string port_file;
  // INVALID_ARGUMENT naming the flag.
  Status Validate() const;
  std::size_t max_message_bytes() const { return static_cast<std::size_t>(max_message_mb) << 20; }
};
// Registers --listen, --metrics-listen (their defaults are the fields' values),
// --max-message-mb, --log-level, --shutdown-grace-s and --port-file.
void AddServingOptions(CLI::App& app, ServingFlags* flags);
// Sets spdlog's level and a pattern naming the server ("vantage-session").
void ConfigureLogging(const ServingFlags& flags, const std::string& server_name);

// "HOST:PORT" -> "HOST:<port>" (IPv6 "[::1]:0" too).
std::string WithPort(const std::string& listen, int port);

// {"address", "grpc_port", "metrics_port", "pid"} as JSON, written atomically
// (tmp + rename) once both ports are known. False when it cannot be written.
bool WritePortFile(const std::string& path, const std::string& address, int grpc_port, int metrics_port);

// The database source of --models, --scale, --database, --cache-dir,
// --viewpoints and --threads; INVALID_ARGUMENT for bad training options.
Result<DatabaseSource> DatabaseSourceFromFlags(const std::string& models_dir, double scale,
                                               const std::string& database_file, const std::string& cache_dir,
                                               int viewpoints, int threads);

}  // namespace vantage::server
