#pragma once
// The open sessions of a session server: the store (session_store.h) is the
// truth; the registry keeps the sessions it has used in memory, rebuilt from
// their store records on first use (after a restart, or one made by another
// replica), serialises the calls on each session, and commits every accepted
// change to the store before the call returns. No gRPC here.
//
// A change runs on the session under its lock: the handler changes the
// session, its new snapshot is saved naming the version it was read at, and
// only then is the call answered. When the save fails — the session was
// closed or expired meanwhile (NOT_FOUND), another replica wrote it first
// (ABORTED), the store is down (UNAVAILABLE) — the session is put back as it
// was and the call fails: an answer is never given for a change that was
// not kept.
//
// Times are wall-clock Unix seconds from an injected clock, so that tests can
// move time without sleeping and idle times mean the same after a restart.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "server/session_mode.h"
#include "server/session_store.h"

namespace vantage::server {

using WallClock = std::function<double()>;  // Unix seconds
double SystemUnixSeconds();

struct LiveSession {
  std::string id;
  int mode = 0;
  double created_unix_s = 0;
  std::mutex mutex;                      // serialises the calls on this session
  std::unique_ptr<ModeSession> session;  // guarded by mutex
  std::int64_t version = 0;              // the store version `session` is at (guarded by mutex)
};

struct RegistryOptions {
  int max_sessions = 64;        // open at once, across restarts (counted in the store)
  double idle_timeout_s = 600;  // a session without a call for this long expires
  Status Validate() const;
};

class SessionRegistry {
 public:
  // Rebuilds a session from its record's config (its state is restored by the registry).
  using RebuildFn = std::function<Result<std::unique_ptr<ModeSession>>(const SessionRecord& record)>;

  SessionRegistry(std::unique_ptr<SessionStore> store, const RegistryOptions& options, WallClock clock,
                  std::uint64_t id_seed);
  // Until it is set (the server's backend is ready), sessions are not rebuilt.
  void SetRebuild(RebuildFn rebuild);

  // Stores a new session (RESOURCE_EXHAUSTED at max_sessions) under a fresh id.
  Result<std::shared_ptr<LiveSession>> Create(int mode, std::string config, std::unique_ptr<ModeSession> session);
  // From memory or the store; NOT_FOUND says what is known of the id.
  Result<std::shared_ptr<LiveSession>> Find(const std::string& id);
  // Runs `change` on the session under its lock and commits it (see above);
  // *version (optional) gets the session's version after the change.
  Status Change(LiveSession& live, const std::function<Status(ModeSession&)>& change, std::int64_t* version = nullptr);
  // Runs `read` under the session's lock and marks the session used;
  // *version (optional) gets the version read.
  Status Read(LiveSession& live, const std::function<Status(const ModeSession&)>& read, std::int64_t* version = nullptr);
  Status Close(const std::string& id);
  // The stored records (oldest first) with the sessions they are.
  struct Listed {
    SessionRecord record;
    std::shared_ptr<LiveSession> live;  // null when it could not be rebuilt
  };
  Result<std::vector<Listed>> List();
  // Deletes the sessions idle for longer than the timeout; returns their ids.
  Result<std::vector<std::string>> ExpireIdle();

  Result<int> Count() { return store_->Count(); }
  double Now() const { return clock_(); }
  const RegistryOptions& options() const { return options_; }
  std::string DescribeStore() const { return store_->Describe(); }

 private:
  Status Gone(const std::string& id);  // the NOT_FOUND for an id without a record
  void Forget(const std::string& id);

  std::unique_ptr<SessionStore> store_;
  RegistryOptions options_;
  WallClock clock_;
  double started_unix_s_;
  std::mutex mutex_;  // guards everything below
  RebuildFn rebuild_;
  std::map<std::string, std::shared_ptr<LiveSession>> live_;
  std::mt19937_64 id_engine_;
};

}  // namespace vantage::server
