#pragma once
// Where the session server keeps its sessions (no gRPC here).
//
// A session is stored as a record: what created it (the CreateSessionRequest's
// bytes, from which its models and policy are rebuilt), its mode's state
// snapshot (ActiveSession::Snapshot, ...), a version that grows by one with
// every accepted write, and its creation and last-use times in wall-clock
// (Unix) seconds, which mean the same after a restart. Writes are optimistic:
// Save names the version it read, and a record that moved on since (another
// call, another replica) is ABORTED; a record deleted meanwhile (closed,
// expired) is NOT_FOUND. Closed and expired sessions leave a tombstone, so a
// later call is told what happened to its session.
//
// Backends (OpenSessionStore):
//   sqlite:PATH   SQLite in WAL mode, one row per session: every accepted
//                 write is a committed transaction before the call returns,
//                 so sessions survive a crash (kill -9) of the server; with
//                 synchronous=NORMAL a power loss may lose the last writes.
//   memory:       a map in this process (tests, or sessions that need not
//                 survive a restart).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace vantage::server {

struct SessionRecord {
  std::string id;
  int mode = 0;                 // the API's SessionMode
  std::string config;           // what created it (serialized CreateSessionRequest)
  std::string state;            // the mode's snapshot
  std::int64_t version = 0;     // 1 after Create, +1 per accepted Save
  double created_unix_s = 0;
  double last_used_unix_s = 0;
};

// What is left of a session that was closed or expired.
struct SessionTombstone {
  std::string reason;  // "closed" or "expired"
  double at_unix_s = 0;
};

class SessionStore {
 public:
  virtual ~SessionStore() = default;
  // "sqlite:/var/lib/vantage/sessions.db", "memory:".
  virtual std::string Describe() const = 0;
  // Adds a new record (version 1). RESOURCE_EXHAUSTED when `max_sessions`
  // records exist already (checked in the same transaction), ALREADY_EXISTS
  // for a used id.
  virtual Status Create(const SessionRecord& record, int max_sessions) = 0;
  // NOT_FOUND for an id without a record (the message says whether a
  // tombstone is known: closed or expired, and when).
  virtual Result<SessionRecord> Load(const std::string& id) = 0;
  // Replaces the state when the stored version is `expected_version`, sets
  // last_used; returns the new version. ABORTED for another version,
  // NOT_FOUND when the record is gone.
  virtual Result<std::int64_t> Save(const std::string& id, std::int64_t expected_version, const std::string& state,
                                    double now_unix_s) = 0;
  // Sets last_used only (a call that read the session). NOT_FOUND when gone.
  virtual Status Touch(const std::string& id, double now_unix_s) = 0;
  // Every record, without its config and state; oldest first.
  virtual Result<std::vector<SessionRecord>> List() = 0;
  virtual Result<int> Count() = 0;
  // Deletes the record and leaves a tombstone; NOT_FOUND when there is none.
  virtual Status Delete(const std::string& id, const std::string& reason, double now_unix_s) = 0;
  // Deletes every record last used before `cutoff_unix_s` (tombstone
  // "expired"); returns their ids.
  virtual Result<std::vector<std::string>> ExpireIdle(double cutoff_unix_s, double now_unix_s) = 0;
  virtual std::optional<SessionTombstone> Tombstone(const std::string& id) = 0;
};

std::unique_ptr<SessionStore> MakeMemorySessionStore();
// Opens (or creates) the SQLite file. A file that is not a session store of
// this version — corrupt, another program's, another schema version — is
// moved aside to PATH.unusable-<unix time> and a fresh store is made; the
// move is described in *notice (empty otherwise), for the log. Errors:
// INVALID_ARGUMENT for a bad path, UNAVAILABLE when the file cannot be opened
// or created.
Result<std::unique_ptr<SessionStore>> OpenSqliteSessionStore(const std::string& path, std::string* notice);
// "sqlite:PATH" or "memory:".
Result<std::unique_ptr<SessionStore>> OpenSessionStore(const std::string& spec, std::string* notice);

// A tombstone's words for a NOT_FOUND message: "closed 12 s ago".
std::string DescribeTombstone(const SessionTombstone& t, double now_unix_s);

}  // namespace vantage::server
