#pragma once
// The lifecycle both servers share (vantage-recognition, vantage-session):
//   1. SIGINT, SIGTERM and SIGUSR1 are blocked in every thread, so that the
//      main thread receives them in sigwait (BlockServerSignals: call it
//      before any thread starts);
//   2. /metrics is served (--metrics-listen), then gRPC listens at once, with
//      server reflection and the standard health service reporting
//      NOT_SERVING for "" and for every name in `health_services`; the port
//      file is written (--port-file);
//   3. `load` runs on a background thread (the database, the observation
//      model, ...); it may set health itself through ServerControl and
//      returns OK when the server is ready (health SERVING for all names) or
//      an error (logged; the server exits with 1);
//   4. on SIGTERM / SIGINT: health NOT_SERVING, in-flight calls get
//      `shutdown_grace_s` to finish, then the port file is removed. A load
//      still running is not waited for (training cannot be interrupted).
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <functional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "server/metrics.h"

namespace vantage::server {

void BlockServerSignals();

// What `load` (and later monitors) may do while the server runs.
class ServerControl {
 public:
  virtual ~ServerControl() = default;
  // Health of one service name ("" is the whole server).
  virtual void SetServing(const std::string& service, bool serving) = 0;
  // True once the server is shutting down: long loops should return.
  virtual bool stopping() const = 0;
  // Runs `task` on a thread of its own (a monitor); RunServer joins it on
  // shutdown, so it must return soon after stopping() turns true.
  virtual void RunInBackground(std::function<void()> task) = 0;
};

struct ServerSpec {
  std::string name;                          // "vantage-session", for the log
  std::string listen;                        // HOST:PORT (port 0: the OS picks)
  std::string metrics_listen;                // empty = no /metrics
  std::string port_file;                     // empty = none
  double shutdown_grace_s = 5;
  std::size_t max_message_bytes = 64u << 20;
  std::vector<std::string> health_services;  // full service names
  std::string listening_note;                // appended to the "listening on" log line
  MetricsEndpoint* metrics = nullptr;        // served when metrics_listen is set
  grpc::Service* service = nullptr;
  std::function<Status(ServerControl&)> load;
};

// The spec's serving part (listen addresses, port file, grace, message size) from the flags.
struct ServingFlags;
ServerSpec ServingSpec(const ServingFlags& flags, const std::string& name);

// Runs until a signal; returns the process exit code (0 after a signal, 1
// when listening or loading failed).
int RunServer(const ServerSpec& spec);

}  // namespace vantage::server
