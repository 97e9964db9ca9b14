#include "server/server_runner.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>

#include "server/server_startup.h"

namespace vantage::server {
namespace {

sigset_t ServerSignals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);  // sent by the loader when the server cannot serve
  return signals;
}

class Control final : public ServerControl {
 public:
  explicit Control(grpc::HealthCheckServiceInterface* health) : health_(health) {}
  void SetServing(const std::string& service, bool serving) override {
    if (service.empty())
      health_->SetServingStatus(serving);
    else
      health_->SetServingStatus(service, serving);
  }
  bool stopping() const override { return stopping_; }
  void RunInBackground(std::function<void()> task) override {
    std::lock_guard lock(mutex_);
    tasks_.emplace_back(std::move(task));
  }
  void JoinBackground() {
    std::vector<std::thread> tasks;
    {
      std::lock_guard lock(mutex_);
      tasks.swap(tasks_);
    }
    for (auto& t : tasks) t.join();
  }
  std::atomic<bool> stopping_{false};

 private:
  grpc::HealthCheckServiceInterface* health_;
  std::mutex mutex_;
  std::vector<std::thread> tasks_;
};

}  // namespace

void BlockServerSignals() {
  const sigset_t signals = ServerSignals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
}

ServerSpec ServingSpec(const ServingFlags& flags, const std::string& name) {
  ServerSpec spec;
  spec.name = name;
  spec.listen = flags.listen;
  spec.metrics_listen = flags.metrics_listen;
  spec.port_file = flags.port_file;
  spec.shutdown_grace_s = flags.shutdown_grace_s;
  spec.max_message_bytes = flags.max_message_bytes();
  return spec;
}

int RunServer(const ServerSpec& spec) {
  BlockServerSignals();
  int metrics_port = 0;
  if (spec.metrics && !spec.metrics_listen.empty()) {
    if (Status st = spec.metrics->Serve(spec.metrics_listen); !st.ok()) {
      spdlog::error("{}", st.message());
      return 1;
    }
    metrics_port = spec.metrics->port();
    spdlog::info("metrics on http://{}/metrics", WithPort(spec.metrics_listen, metrics_port));
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int grpc_port = 0;
  builder.AddListeningPort(spec.listen, grpc::InsecureServerCredentials(), &grpc_port);
  builder.SetMaxReceiveMessageSize(static_cast<int>(spec.max_message_bytes));
  builder.RegisterService(spec.service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || grpc_port == 0) {
    spdlog::error("--listen: cannot listen on '{}'", spec.listen);
    return 1;
  }
  Control control(server->GetHealthCheckService());
  auto set_all = [&](bool serving) {
    control.SetServing("", serving);
    for (const auto& name : spec.health_services) control.SetServing(name, serving);
  };
  set_all(false);
  const std::string address = WithPort(spec.listen, grpc_port);
  spdlog::info("listening on {} (health NOT_SERVING until ready{}{})", address, spec.listening_note.empty() ? "" : "; ",
               spec.listening_note);
  if (!spec.port_file.empty() && !WritePortFile(spec.port_file, address, grpc_port, metrics_port))
    spdlog::warn("--port-file: cannot write '{}'", spec.port_file);

  std::atomic<bool> load_done{false}, load_failed{false};
  std::thread loader([&] {
    const Status st = spec.load ? spec.load(control) : Status::Ok();
    if (st.ok() && !control.stopping()) {
      set_all(true);
    } else if (!st.ok()) {
      spdlog::error("{}", st.ToString());
      load_failed = true;
      kill(getpid(), SIGUSR1);
    }
    load_done = true;
  });

  const sigset_t signals = ServerSignals();
  int sig = 0;
  sigwait(&signals, &sig);
  control.stopping_ = true;
  const int exit_code = load_failed ? 1 : 0;
  spdlog::info("{}; shutting down (grace {:.1f} s)", sig == SIGUSR1 ? "cannot serve" : strsignal(sig),
               spec.shutdown_grace_s);
  set_all(false);
  server->Shutdown(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<long>(spec.shutdown_grace_s * 1000)));
  server->Wait();
  if (!spec.port_file.empty()) {
    std::error_code ec;
    std::filesystem::remove(spec.port_file, ec);
  }
  for (int i = 0; i < 20 && !load_done; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!load_done) {
    spdlog::info("stopped while loading; exiting without waiting for it");
    spdlog::shutdown();
    std::fflush(nullptr);
    std::_Exit(exit_code);
  }
  loader.join();
  control.JoinBackground();
  spdlog::info("stopped");
  return exit_code;
}

}  // namespace vantage::server
