#pragma once
// SessionService (proto/vantage/v1/session.proto): the RPCs and nothing
// else. Each finds its session in the registry (session_registry.h: memory,
// then the durable store), runs the session's mode handler (active_mode.h)
// under the session's lock, and lets the registry commit the change before
// answering. Every RPC runs in an RpcScope (timing, metrics, exceptions, the
// one status mapping). Until SetBackend is called every RPC is UNAVAILABLE.
// INTERACTIVE sessions' push rollouts run on one worker pool the sessions
// share (a NextBestPush uses all of it; calls on other sessions wait their turn).
// A reaper thread expires idle sessions.
#include <grpcpp/grpcpp.h>

#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "core/active/active_pomdp.h"
#include "core/active/active_session.h"
#include "core/active/detector_sensor.h"
#include "core/active/observation_model.h"
#include "core/common/worker_pool.h"
#include "server/active_mode.h"
#include "server/interactive_mode.h"
#include "server/database_loader.h"
#include "server/metrics.h"
#include "server/planning_cache.h"
#include "server/session_registry.h"
#include "vantage/v1/session.grpc.pb.h"

namespace vantage::server {

// Everything sessions need, made ready on the server's loader thread.
struct SessionBackend {
  std::shared_ptr<const LoadedDatabase> db;
  std::shared_ptr<const NominalObservationModel> nominal;
  std::shared_ptr<const TemplateClassifier> classifier;
};

struct SessionServiceOptions {
  std::size_t max_message_bytes = 64u << 20;  // the gRPC limit; images declaring more pixels are RESOURCE_EXHAUSTED
  RegistryOptions registry;                   // --max-sessions, --session-idle-timeout-s
  ActivePlanningOptions planning;             // planning views, POMDP, solve budget and seed (--pomdp-backups)
  PlanningCacheOptions policies;              // policy cache dir and bounds, solve limits, --policy-dir
  ActiveSessionOptions session;               // per session; its seed is the request's
  int max_hypotheses = 512;                   // per session (RESOURCE_EXHAUSTED beyond)
  InteractiveOptions interactive;             // INTERACTIVE sessions' defaults (a request overrides some)
  int rollout_workers = 2;                    // threads of the push rollouts, shared by all sessions
  int max_particles = 2000;                   // per INTERACTIVE session (RESOURCE_EXHAUSTED beyond)
  int max_candidates = 256;                   // pushes per NextBestPush (RESOURCE_EXHAUSTED beyond)
  Status Validate() const;
};

class SessionServiceImpl final : public v1::SessionService::Service {
 public:
  // `metrics` (optional) must outlive the service. `clock` (default: the
  // system's) times sessions. Starts the reaper thread.
  SessionServiceImpl(const SessionServiceOptions& options, SessionMetrics* metrics,
                     std::unique_ptr<SessionStore> store, WallClock clock = {});
  ~SessionServiceImpl() override;

  // Makes the service ready (thread-safe).
  Status SetBackend(std::shared_ptr<const SessionBackend> backend);
  bool ready() const;
  // The UNAVAILABLE message until ready ("the database is loading", ...).
  void SetLoadingState(const std::string& what);

  grpc::Status CreateSession(grpc::ServerContext* context, const v1::CreateSessionRequest* request,
                             v1::CreateSessionResponse* response) override;
  grpc::Status Observe(grpc::ServerContext* context, const v1::ObserveRequest* request,
                       v1::ObserveResponse* response) override;
  grpc::Status NextBestView(grpc::ServerContext* context, const v1::NextBestViewRequest* request,
                            v1::NextBestViewResponse* response) override;
  grpc::Status GetBelief(grpc::ServerContext* context, const v1::GetBeliefRequest* request,
                         v1::GetBeliefResponse* response) override;
  grpc::Status NextBestPush(grpc::ServerContext* context, const v1::NextBestPushRequest* request,
                            v1::NextBestPushResponse* response) override;
  grpc::Status CloseSession(grpc::ServerContext* context, const v1::CloseSessionRequest* request,
                            v1::CloseSessionResponse* response) override;
  grpc::Status ListSessions(grpc::ServerContext* context, const v1::ListSessionsRequest* request,
                            v1::ListSessionsResponse* response) override;

  // Closes the sessions idle for longer than the timeout; returns how many.
  // (The reaper thread calls it; tests may too.)
  int ExpireIdleSessions();

 private:
  struct Ready;
  std::shared_ptr<const Ready> Backend() const;
  Status Unavailable() const;
  Result<std::unique_ptr<ModeSession>> MakeSession(const Ready& ready, const v1::CreateSessionRequest& request, const StopCheck& stop,
                                                   v1::CreateSessionResponse* response) const;
  void UpdateOpenSessions();
  void ReaperLoop();

  SessionServiceOptions options_;
  SessionMetrics* metrics_;
  WorkerPool rollout_pool_;
  SessionRegistry registry_;

  mutable std::mutex ready_mutex_;
  std::shared_ptr<const Ready> ready_;
  std::string loading_state_ = "the recognition database is loading";

  std::mutex reaper_mutex_;
  std::condition_variable reaper_cv_;
  bool stopping_ = false;
  std::thread reaper_;
};

}  // namespace vantage::server
