#include "server/session_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <random>

#include "server/rpc_scope.h"

namespace vantage::server {
namespace {

CallContext MakeCall(const grpc::ServerContext* context, const std::string& where) {
  CallContext call;
  call.deadline = CallDeadline(context);
  call.stop = [context, where] { return CallStopReason(context, where); };
  return call;
}

}  // namespace

Status SessionServiceOptions::Validate() const {
  if (max_message_bytes < 1024) return InvalidArgument("--max-message-mb must be > 0");
  VANTAGE_RETURN_IF_ERROR(registry.Validate());
  VANTAGE_RETURN_IF_ERROR(planning.Validate());
  if (max_hypotheses < 2) return InvalidArgument("max_hypotheses must be >= 2");
  VANTAGE_RETURN_IF_ERROR(policies.Validate());
  if (rollout_workers < 1 || rollout_workers > 256) return InvalidArgument("--rollout-workers must be in 1..256");
  if (max_particles < 1 || max_candidates < 1) return InvalidArgument("max_particles and max_candidates must be >= 1");
  VANTAGE_RETURN_IF_ERROR(interactive.Validate());
  return session.Validate();
}

// What SetBackend makes ready.
struct SessionServiceImpl::Ready {
  std::shared_ptr<const SessionBackend> backend;
  std::unique_ptr<PlanningCache> planning;
  ActiveBackend active;
  InteractiveBackend interactive;
};

SessionServiceImpl::SessionServiceImpl(const SessionServiceOptions& options, SessionMetrics* metrics,
                                       std::unique_ptr<SessionStore> store, WallClock clock)
    : options_(options),
      metrics_(metrics),
      rollout_pool_(options.rollout_workers),
      registry_(std::move(store), options.registry, std::move(clock), std::random_device{}()) {
  reaper_ = std::thread([this] { ReaperLoop(); });
}

SessionServiceImpl::~SessionServiceImpl() {
  {
    std::lock_guard lock(reaper_mutex_);
    stopping_ = true;
  }
  reaper_cv_.notify_all();
  reaper_.join();
}

Status SessionServiceImpl::SetBackend(std::shared_ptr<const SessionBackend> backend) {
  if (!backend || !backend->db || !backend->nominal || !backend->classifier)
    return Internal("session service: incomplete backend");
  auto ready = std::make_shared<Ready>();
  VANTAGE_ASSIGN_OR_RETURN(ready->planning,
                           PlanningCache::Create(backend->nominal, *backend->db->database, options_.planning,
                                                 options_.policies));
  ActiveBackend& a = ready->active;
  a.db = backend->db;
  a.classifier = backend->classifier;
  a.planning = ready->planning.get();
  a.observation.segmentation = backend->db->recognizer->options().segmentation;
  a.observation.sensor = backend->nominal->options().sensor();
  a.session = options_.session;
  a.max_hypotheses = options_.max_hypotheses;
  a.max_pixels = options_.max_message_bytes / 2;  // the smallest encoding: 2 bytes per pixel
  InteractiveBackend& i = ready->interactive;
  i.db = backend->db;
  i.pool = &rollout_pool_;
  i.defaults = options_.interactive;
  i.defaults.segmentation = backend->db->recognizer->options().segmentation;
  i.max_particles = options_.max_particles;
  i.max_candidates = options_.max_candidates;
  i.max_pixels = a.max_pixels;
  ready->backend = std::move(backend);
  std::shared_ptr<const Ready> shared = std::move(ready);
  registry_.SetRebuild([this, shared](const SessionRecord& record) -> Result<std::unique_ptr<ModeSession>> {
    v1::CreateSessionRequest request;
    if (!request.ParseFromString(record.config)) return DataLoss("its CreateSessionRequest does not parse");
    return MakeSession(*shared, request, {}, nullptr);
  });
  {
    std::lock_guard lock(ready_mutex_);
    ready_ = shared;
  }
  UpdateOpenSessions();
  return Status::Ok();
}

bool SessionServiceImpl::ready() const { return Backend() != nullptr; }

void SessionServiceImpl::SetLoadingState(const std::string& what) {
  std::lock_guard lock(ready_mutex_);
  loading_state_ = what;
}

std::shared_ptr<const SessionServiceImpl::Ready> SessionServiceImpl::Backend() const {
  std::lock_guard lock(ready_mutex_);
  return ready_;
}

Status SessionServiceImpl::Unavailable() const {
  std::lock_guard lock(ready_mutex_);
  return vantage::Unavailable(loading_state_ +
                              "; retry when the health service reports SERVING for vantage.v1.SessionService");
}

Result<std::unique_ptr<ModeSession>> SessionServiceImpl::MakeSession(const Ready& ready,
                                                                     const v1::CreateSessionRequest& request,
                                                                     const StopCheck& stop,
                                                                     v1::CreateSessionResponse* response) const {
  switch (request.mode()) {
    case v1::SESSION_MODE_ACTIVE:
      return CreateActiveSession(ready.active, request, stop, response);
    case v1::SESSION_MODE_INTERACTIVE:
      return CreateInteractiveSession(ready.interactive, request, response);
    case v1::SESSION_MODE_UNSPECIFIED:
      return InvalidArgument("mode is SESSION_MODE_UNSPECIFIED; set SESSION_MODE_ACTIVE or SESSION_MODE_INTERACTIVE");
    default:
      return InvalidArgument("mode " + std::to_string(request.mode()) + " is not a SessionMode");
  }
}

void SessionServiceImpl::UpdateOpenSessions() {
  if (!metrics_) return;
  if (auto n = registry_.Count(); n.ok()) metrics_->SetSessions(*n);
}


grpc::Status SessionServiceImpl::CreateSession(grpc::ServerContext* context, const v1::CreateSessionRequest* request,
                                               v1::CreateSessionResponse* response) {
  return ServeRpc("CreateSession", metrics_, [&](RpcScope& rpc) -> Status {
    const auto ready = Backend();
    if (!ready) return Unavailable();
    // Fail fast at the limit, before a solve (the store checks it again when storing).
    VANTAGE_ASSIGN_OR_RETURN(const int open, registry_.Count());
    if (open >= options_.registry.max_sessions)
      return ResourceExhausted(std::to_string(open) + " sessions are open, the server's limit (--max-sessions); " +
                               "close one (CloseSession) or wait for idle ones to expire");
    // A solve stops when the client goes or its deadline passes (nothing is
    // cached then); a session is opened only for a client still waiting.
    const CallContext call = MakeCall(context, "while the NON_MYOPIC policy was solved (nothing was cached)");
    VANTAGE_ASSIGN_OR_RETURN(std::unique_ptr<ModeSession> session, MakeSession(*ready, *request, call.stop, response));
    VANTAGE_RETURN_IF_ERROR(CallStopReason(context, "before the session was opened"));
    VANTAGE_ASSIGN_OR_RETURN(std::shared_ptr<LiveSession> live,
                             registry_.Create(request->mode(), request->SerializeAsString(), std::move(session)));
    response->set_session_id(live->id);
    response->set_database_id(ready->backend->db->id);
    response->set_idle_timeout_s(options_.registry.idle_timeout_s);
    response->set_total_ms(rpc.elapsed_ms());
    if (metrics_ && response->has_solve()) metrics_->PolicyProvided(response->solve().source());
    UpdateOpenSessions();
    spdlog::info("session {} opened: {}, {} hypotheses, seed {}, store {}", live->id,
                 v1::SessionMode_Name(request->mode()), response->hypotheses_size(), request->seed(),
                 registry_.DescribeStore());
    return Status::Ok();
  });
}

grpc::Status SessionServiceImpl::Observe(grpc::ServerContext* context, const v1::ObserveRequest* request,
                                         v1::ObserveResponse* response) {
  return ServeRpc("Observe", metrics_, [&](RpcScope& rpc) -> Status {
    if (!Backend()) return Unavailable();
    VANTAGE_ASSIGN_OR_RETURN(auto live, registry_.Find(request->session_id()));
    const CallContext call = MakeCall(context, "before a cluster was classified");
    std::int64_t version = 0;
    VANTAGE_RETURN_IF_ERROR(
        registry_.Change(*live, [&](ModeSession& s) { return s.Observe(*request, call, response); }, &version));
    response->set_session_version(static_cast<std::uint64_t>(version));
    response->set_total_ms(rpc.elapsed_ms());
    if (response->has_target())
      spdlog::info("Observe {}: target belief at ({:.3f}, {:.3f}, {:.3f}) m, core sd {:.1f} cm{} in {:.1f} ms", live->id,
                   response->target().mean_x_wo().translation_m().x(), response->target().mean_x_wo().translation_m().y(),
                   response->target().mean_x_wo().translation_m().z(), 100.0 * response->target().core_position_sd_m(),
                   response->target().converged() ? ", converged" : "", response->total_ms());
    else
      spdlog::info("Observe {}: {} clusters, {} objects updated, table {} in {:.1f} ms", live->id,
                   response->clusters_size(), response->objects_size(), response->table_found() ? "found" : "not found",
                   response->total_ms());
    return Status::Ok();
  });
}

grpc::Status SessionServiceImpl::NextBestView(grpc::ServerContext*, const v1::NextBestViewRequest* request,
                                              v1::NextBestViewResponse* response) {
  return ServeRpc("NextBestView", metrics_, [&](RpcScope& rpc) -> Status {
    if (!Backend()) return Unavailable();
    VANTAGE_ASSIGN_OR_RETURN(auto live, registry_.Find(request->session_id()));
    std::int64_t version = 0;
    VANTAGE_RETURN_IF_ERROR(
        registry_.Change(*live, [&](ModeSession& s) { return s.NextBestView(response); }, &version));
    response->set_session_version(static_cast<std::uint64_t>(version));
    for (const auto& d : response->decisions())
      spdlog::info("session {}: object {} decided: {} (p = {:.2f})", live->id, d.object_id(), d.hypothesis(),
                   d.probability());
    response->set_total_ms(rpc.elapsed_ms());
    return Status::Ok();
  });
}

grpc::Status SessionServiceImpl::NextBestPush(grpc::ServerContext* context, const v1::NextBestPushRequest* request,
                                              v1::NextBestPushResponse* response) {
  return ServeRpc("NextBestPush", metrics_, [&](RpcScope& rpc) -> Status {
    if (!Backend()) return Unavailable();
    VANTAGE_ASSIGN_OR_RETURN(auto live, registry_.Find(request->session_id()));
    const CallContext call = MakeCall(context, "during the push rollouts");
    std::int64_t version = 0;
    VANTAGE_RETURN_IF_ERROR(registry_.Change(
        *live, [&](ModeSession& s) { return s.NextBestPush(*request, call, response); }, &version));
    response->set_session_version(static_cast<std::uint64_t>(version));
    response->set_total_ms(rpc.elapsed_ms());
    spdlog::info("NextBestPush {}: {} of {} candidates rolled out{} in {:.1f} ms", live->id, response->evaluated(),
                 response->ranked_size(), response->partial() ? " (partial: the deadline came first)" : "",
                 response->total_ms());
    return Status::Ok();
  });
}

grpc::Status SessionServiceImpl::GetBelief(grpc::ServerContext*, const v1::GetBeliefRequest* request,
                                           v1::GetBeliefResponse* response) {
  return ServeRpc("GetBelief", metrics_, [&](RpcScope&) -> Status {
    if (!Backend()) return Unavailable();
    VANTAGE_ASSIGN_OR_RETURN(auto live, registry_.Find(request->session_id()));
    std::int64_t version = 0;
    VANTAGE_RETURN_IF_ERROR(
        registry_.Read(*live, [&](const ModeSession& s) { return s.GetBelief(*request, response); }, &version));
    response->set_session_version(static_cast<std::uint64_t>(version));
    return Status::Ok();
  });
}

grpc::Status SessionServiceImpl::CloseSession(grpc::ServerContext*, const v1::CloseSessionRequest* request,
                                              v1::CloseSessionResponse*) {
  return ServeRpc("CloseSession", metrics_, [&](RpcScope&) -> Status {
    if (!Backend()) return Unavailable();
    VANTAGE_RETURN_IF_ERROR(registry_.Close(request->session_id()));
    if (metrics_) metrics_->SessionEnded("closed");
    UpdateOpenSessions();
    spdlog::info("session {} closed", request->session_id());
    return Status::Ok();
  });
}

grpc::Status SessionServiceImpl::ListSessions(grpc::ServerContext*, const v1::ListSessionsRequest*,
                                              v1::ListSessionsResponse* response) {
  return ServeRpc("ListSessions", metrics_, [&](RpcScope&) -> Status {
    if (!Backend()) return Unavailable();
    VANTAGE_ASSIGN_OR_RETURN(auto listed, registry_.List());
    const double now = registry_.Now();
    for (const auto& [record, live] : listed) {
      v1::SessionInfo* info = response->add_sessions();
      info->set_session_id(record.id);
      info->set_mode(static_cast<v1::SessionMode>(record.mode));
      info->set_age_s(now - record.created_unix_s);
      info->set_idle_s(now - record.last_used_unix_s);
      if (live) {
        std::lock_guard lock(live->mutex);
        live->session->Describe(info);
      }
    }
    response->set_max_sessions(static_cast<std::uint32_t>(options_.registry.max_sessions));
    response->set_idle_timeout_s(options_.registry.idle_timeout_s);
    return Status::Ok();
  });
}

int SessionServiceImpl::ExpireIdleSessions() {
  auto expired = registry_.ExpireIdle();
  if (!expired.ok()) {
    spdlog::warn("expiring idle sessions: {}", expired.status().ToString());
    return 0;
  }
  for (const auto& id : *expired) {
    spdlog::info("session {} expired after {} s without a call", id, options_.registry.idle_timeout_s);
    if (metrics_) metrics_->SessionEnded("expired");
  }
  if (!expired->empty()) UpdateOpenSessions();
  return static_cast<int>(expired->size());
}

void SessionServiceImpl::ReaperLoop() {
  // Checks a few times per timeout, at most once a second.
  const auto period = std::chrono::duration<double>(std::clamp(options_.registry.idle_timeout_s / 4, 0.01, 1.0));
  std::unique_lock lock(reaper_mutex_);
  while (!stopping_) {
    reaper_cv_.wait_for(lock, period, [this] { return stopping_; });
    if (stopping_) break;
    lock.unlock();
    ExpireIdleSessions();
    lock.lock();
  }
}

}  // namespace vantage::server
