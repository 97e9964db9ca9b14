#include "server/session_registry.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/common/status.h"

namespace vantage::server {

double SystemUnixSeconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Status RegistryOptions::Validate() const {
  if (max_sessions < 1) return InvalidArgument("--max-sessions must be >= 1 (got " + std::to_string(max_sessions) + ")");
  if (!(idle_timeout_s > 0) || !std::isfinite(idle_timeout_s))
    return InvalidArgument("--session-idle-timeout-s must be > 0 and finite");
  return Status::Ok();
}

SessionRegistry::SessionRegistry(std::unique_ptr<SessionStore> store, const RegistryOptions& options,
                                 WallClock clock, std::uint64_t id_seed)
    : store_(std::move(store)),
      options_(options),
      clock_(clock ? std::move(clock) : WallClock(SystemUnixSeconds)),
      started_unix_s_(clock_()),
      id_engine_(id_seed) {}

void SessionRegistry::SetRebuild(RebuildFn rebuild) {
  std::lock_guard lock(mutex_);
  rebuild_ = std::move(rebuild);
}

Result<std::shared_ptr<LiveSession>> SessionRegistry::Create(int mode, std::string config,
                                                             std::unique_ptr<ModeSession> session) {
  const double now = clock_();
  auto live = std::make_shared<LiveSession>();
  live->mode = mode;
  live->created_unix_s = now;
  SessionRecord r;
  r.mode = mode;
  r.config = std::move(config);
  r.state = session->Snapshot();
  r.created_unix_s = r.last_used_unix_s = now;
  for (int attempt = 0;; ++attempt) {
    {
      std::lock_guard lock(mutex_);
      char id[17];
      std::snprintf(id, sizeof id, "%016llx", static_cast<unsigned long long>(id_engine_()));
      r.id = id;
    }
    const Status st = store_->Create(r, options_.max_sessions);
    if (st.ok()) break;
    if (st.code() == StatusCode::kResourceExhausted)
      return ResourceExhausted(st.message() + ", the server's limit (--max-sessions " +
                               std::to_string(options_.max_sessions) +
                               "); close one (CloseSession) or wait for idle ones to expire (after " +
                               std::to_string(static_cast<long long>(options_.idle_timeout_s)) + " s)");
    if (st.code() != StatusCode::kAlreadyExists || attempt >= 8) return st;
  }
  live->id = r.id;
  live->session = std::move(session);
  live->version = 1;
  std::lock_guard lock(mutex_);
  live_[live->id] = live;
  return live;
}

Status SessionRegistry::Gone(const std::string& id) {
  const double now = clock_();
  const std::string name = "session_id: session '" + Clip(id) + "'";
  if (auto t = store_->Tombstone(id)) {
    if (t->reason == "expired")
      return NotFound(name + " " + DescribeTombstone(*t, now) + " after " +
                      std::to_string(static_cast<long long>(options_.idle_timeout_s)) + " s without a call");
    return NotFound(name + " was " + DescribeTombstone(*t, now));
  }
  if (store_->Describe() == "memory:")
    return NotFound(name + " is not known: never created on this server, or lost when the server restarted " +
                    std::to_string(static_cast<long long>(std::llround(now - started_unix_s_))) +
                    " s ago (its --session-store memory: keeps no sessions across restarts)");
  return NotFound(name + " is not in the session store " + store_->Describe() + ": it was never created there");
}

void SessionRegistry::Forget(const std::string& id) {
  std::lock_guard lock(mutex_);
  live_.erase(id);
}

Result<std::shared_ptr<LiveSession>> SessionRegistry::Find(const std::string& id) {
  if (id.empty()) return InvalidArgument("session_id is empty");
  RebuildFn rebuild;
  {
    std::lock_guard lock(mutex_);
    if (auto it = live_.find(id); it != live_.end()) return it->second;
    rebuild = rebuild_;
  }
  Result<SessionRecord> record = store_->Load(id);
  if (!record.ok()) return record.status().code() == StatusCode::kNotFound ? Gone(id) : record.status();
  if (!rebuild) return Unavailable("the session server is not ready to load session '" + Clip(id) + "' yet");
  const std::string what = "session '" + Clip(id) + "' in the store " + store_->Describe();
  Result<std::unique_ptr<ModeSession>> session = rebuild(*record);
  if (!session.ok())
    return Status(session.status().code(), what + " cannot be rebuilt: " + session.status().message());
  if (Status st = (*session)->Restore(record->state); !st.ok())
    return DataLoss(what + " cannot be restored: " + st.message());
  auto live = std::make_shared<LiveSession>();
  live->id = id;
  live->mode = record->mode;
  live->created_unix_s = record->created_unix_s;
  live->session = std::move(session).value();
  live->version = record->version;
  std::lock_guard lock(mutex_);
  auto [it, inserted] = live_.emplace(id, live);
  return it->second;  // a concurrent Find may have loaded it first
}

Status SessionRegistry::Change(LiveSession& live, const std::function<Status(ModeSession&)>& change,
                               std::int64_t* version_out) {
  std::lock_guard lock(live.mutex);
  const std::string before = live.session->Snapshot();
  auto put_back = [&] {
    if (live.session->Snapshot() != before) (void)live.session->Restore(before);
  };
  if (Status st = change(*live.session); !st.ok()) {
    put_back();
    return st;
  }
  const std::string after = live.session->Snapshot();
  Status saved;
  if (after == before) {
    saved = store_->Touch(live.id, clock_());
  } else {
    Result<std::int64_t> version = store_->Save(live.id, live.version, after, clock_());
    if (version.ok()) live.version = *version;
    saved = version.status();
  }
  if (saved.ok()) {
    if (version_out) *version_out = live.version;
    return Status::Ok();
  }
  put_back();
  switch (saved.code()) {
    case StatusCode::kNotFound:
      Forget(live.id);
      return Gone(live.id);
    case StatusCode::kAborted:
      Forget(live.id);  // the next call loads the newer version
      return Aborted("session '" + Clip(live.id) + "' was changed by another call meanwhile (" + saved.message() +
                     "); this call changed nothing: retry it");
    default:
      return Status(saved.code(), "the session store " + store_->Describe() + " did not keep the change: " +
                                      saved.message() + "; this call changed nothing");
  }
}

Status SessionRegistry::Read(LiveSession& live, const std::function<Status(const ModeSession&)>& read,
                             std::int64_t* version_out) {
  std::lock_guard lock(live.mutex);
  if (Status st = store_->Touch(live.id, clock_()); !st.ok()) {
    if (st.code() != StatusCode::kNotFound) return st;
    Forget(live.id);
    return Gone(live.id);
  }
  if (version_out) *version_out = live.version;
  return read(*live.session);
}

Status SessionRegistry::Close(const std::string& id) {
  if (id.empty()) return InvalidArgument("session_id is empty");
  if (Status st = store_->Delete(id, "closed", clock_()); !st.ok())
    return st.code() == StatusCode::kNotFound ? Gone(id) : st;
  Forget(id);
  return Status::Ok();
}

Result<std::vector<SessionRegistry::Listed>> SessionRegistry::List() {
  VANTAGE_ASSIGN_OR_RETURN(std::vector<SessionRecord> records, store_->List());
  std::vector<Listed> out;
  for (auto& r : records) {
    auto live = Find(r.id);
    out.push_back({std::move(r), live.ok() ? *live : nullptr});
  }
  return out;
}

Result<std::vector<std::string>> SessionRegistry::ExpireIdle() {
  const double now = clock_();
  VANTAGE_ASSIGN_OR_RETURN(std::vector<std::string> ids, store_->ExpireIdle(now - options_.idle_timeout_s, now));
  for (const auto& id : ids) Forget(id);
  return ids;
}

}  // namespace vantage::server
