#pragma once
// SessionService (proto/vantage/v1/session.proto) over core/active: each
// method checks and translates the request, calls core, and translates the
// result back. Errors go through ToGrpcStatus (status_mapping.h); a request
// never crashes the server and a failed call never changes a session.
//
// A session is an ActiveSession (the multi-object loop of dissertation
// Algorithm 1, core/active/active_session.h) with its view policy and an
// observation model for its hypotheses. Observation models are projected
// from the server's one nominal model per hypothesis set and costs, and
// shared by the sessions that ask for the same set; a NON_MYOPIC policy is
// solved once per such model (SolveActivePomdp), kept in memory, and cached
// in `cache_dir` as a .policy file.
//
// Threads. The session map has its own mutex; each session has a mutex that
// serialises the calls on it, so different sessions run in parallel. Observe
// segments and classifies without holding the session's lock and takes it
// only to update the beliefs (ActiveSession::Observe is all-or-nothing). A
// reaper thread closes sessions idle for longer than `idle_timeout_s`.
//
// Until SetBackend is called every RPC returns UNAVAILABLE.

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/active/active_pomdp.h"
#include "core/active/active_session.h"
#include "core/active/observation_model.h"
#include "core/active/planning_views.h"
#include "server/database_loader.h"
#include "server/metrics.h"
#include "vantage/v1/recognition.grpc.pb.h"
#include "vantage/v1/session.grpc.pb.h"

namespace vantage::server {

// The VP-Tree's answer for the points of one cluster.
struct ClusterClassification {
  int top_template = -1;  // database template index of the best template, −1 = none
  int num_features = 0;   // query keypoints with a descriptor
  double score = 0;       // VP-Tree score of the best template (lower is better)
};

// Who ranks the templates: the recognition server (remote) or a Recognizer
// of the session server's own (in process). Thread-safe.
class ClusterClassifier {
 public:
  virtual ~ClusterClassifier() = default;
  // Points of one object in the camera frame, metres. Stops at `deadline`.
  virtual grpc::Status Classify(const std::vector<Eigen::Vector3f>& points_C,
                                std::chrono::system_clock::time_point deadline, ClusterClassification* out) const = 0;
  virtual std::string Describe() const = 0;  // for the log: "in-process", "recognition server at HOST:PORT"
};

std::unique_ptr<ClusterClassifier> MakeInProcessClassifier(std::shared_ptr<const LoadedDatabase> db);
// Calls RecognitionService.Classify on `channel`; template indices are
// looked up in `db` by (model, view), so the remote database must have the
// same models and viewpoints (CheckRecognitionServer).
std::unique_ptr<ClusterClassifier> MakeRemoteClassifier(std::shared_ptr<grpc::Channel> channel, std::string address,
                                                        std::shared_ptr<const LoadedDatabase> db);

// ListModels on the recognition server and a comparison with `db`: OK when
// the models (names, in order), the viewpoints per model and the descriptor
// agree; FAILED_PRECONDITION naming the difference otherwise; the RPC's own
// status (e.g. UNAVAILABLE while it loads) when the call fails.
// *remote_database_id gets the server's database id.
grpc::Status CheckRecognitionServer(v1::RecognitionService::StubInterface& stub, const LoadedDatabase& db,
                                    std::chrono::milliseconds timeout, std::string* remote_database_id);

// Everything a session needs, made ready on the server's loader thread.
struct SessionBackend {
  std::shared_ptr<const LoadedDatabase> db;
  std::shared_ptr<const NominalObservationModel> nominal;
  std::unique_ptr<ClusterClassifier> classifier;
};

struct SessionServiceOptions {
  std::size_t max_message_bytes = 64u << 20;  // the gRPC limit; images declaring more pixels are RESOURCE_EXHAUSTED
  int max_sessions = 64;                      // open at once; CreateSession is RESOURCE_EXHAUSTED beyond
  double idle_timeout_s = 600;                // a session without a call for this long expires
  double pomdp_seconds = 20;                  // wall-clock budget of a NON_MYOPIC solve
  std::uint64_t pomdp_seed = 0;               // the solver's seed (one per server: solves are cached)
  std::string cache_dir;                      // .policy files of solved POMDPs; empty = memory only
  ActivePomdpOptions pomdp;
  PlanningViewOptions planning_views;  // the 42 planning viewpoints of sec. 5.7.1
  ActiveSessionOptions session;        // per session; its seed is the request's
  int max_hypotheses = 512;            // per session (RESOURCE_EXHAUSTED beyond)
  int max_cached_models = 16;          // observation models kept for reuse (unused ones are evicted)
  Status Validate() const;
};

class SessionServiceImpl final : public v1::SessionService::Service {
 public:
  // `metrics` (optional) must outlive the service. Starts the reaper thread.
  SessionServiceImpl(const SessionServiceOptions& options, SessionMetrics* metrics);
  ~SessionServiceImpl() override;

  // Makes the service ready (thread-safe). INVALID_ARGUMENT when the
  // planning viewpoints cannot be made from the options.
  Status SetBackend(std::shared_ptr<const SessionBackend> backend);
  bool ready() const;
  // "the database is loading", "building the observation model (40%)": the
  // UNAVAILABLE message until ready.
  void SetLoadingState(const std::string& what);

  grpc::Status CreateSession(grpc::ServerContext* context, const v1::CreateSessionRequest* request,
                             v1::CreateSessionResponse* response) override;
  grpc::Status Observe(grpc::ServerContext* context, const v1::ObserveRequest* request,
                       v1::ObserveResponse* response) override;
  grpc::Status NextBestView(grpc::ServerContext* context, const v1::NextBestViewRequest* request,
                            v1::NextBestViewResponse* response) override;
  grpc::Status GetBelief(grpc::ServerContext* context, const v1::GetBeliefRequest* request,
                         v1::GetBeliefResponse* response) override;
  grpc::Status CloseSession(grpc::ServerContext* context, const v1::CloseSessionRequest* request,
                            v1::CloseSessionResponse* response) override;
  grpc::Status ListSessions(grpc::ServerContext* context, const v1::ListSessionsRequest* request,
                            v1::ListSessionsResponse* response) override;

  // Closes the sessions idle for longer than the timeout; returns how many.
  // (The reaper thread calls it; tests may too.)
  int ExpireIdleSessions();

  struct PlanningModel;
  struct Session;
  struct Ready;

 private:
  std::shared_ptr<const Ready> Backend() const;
  grpc::Status Unavailable() const;
  grpc::Status Finish(const char* rpc, std::chrono::steady_clock::time_point t0, const grpc::Status& status);
  // NOT_FOUND for an unknown id; touches the session's last-used time.
  grpc::Status FindSession(const std::string& id, std::shared_ptr<Session>* out);
  // The shared observation model for a hypothesis set (built on first use).
  Result<std::shared_ptr<PlanningModel>> GetPlanningModel(const Ready& ready, HypothesisSet hypotheses);
  // The solved POMDP of a model: from memory, the cache file, or solved now.
  Result<const ActivePomdpPolicy*> GetPomdpPolicy(const Ready& ready, PlanningModel& model, std::string* source);
  void ReaperLoop();

  SessionServiceOptions options_;
  SessionMetrics* metrics_;

  mutable std::mutex ready_mutex_;
  std::shared_ptr<const Ready> ready_;
  std::string loading_state_ = "the recognition database is loading";

  std::mutex models_mutex_;
  std::map<std::string, std::shared_ptr<PlanningModel>> models_;

  std::mutex sessions_mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::mt19937_64 id_engine_;  // session ids (guarded by sessions_mutex_)

  std::mutex reaper_mutex_;
  std::condition_variable reaper_cv_;
  bool stopping_ = false;
  std::thread reaper_;
};

}  // namespace vantage::server
