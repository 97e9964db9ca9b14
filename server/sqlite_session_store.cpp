// SessionStore on SQLite (libsqlite3, Debian's): one file, WAL journal, one
// row per session. The file says what it is in its header: application_id
// 'VSES' and user_version = the schema version below.
#include <sqlite3.h>

#include <chrono>
#include <filesystem>
#include <mutex>

#include "server/session_store.h"

namespace vantage::server {
namespace {

constexpr int kApplicationId = 0x56534553;  // "VSES"
constexpr int kSchemaVersion = 1;
constexpr double kTombstoneDays = 7;        // tombstones older than this are dropped

// A prepared statement, finalised on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) { rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr); }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  bool ok() const { return rc_ == SQLITE_OK; }
  Statement& Text(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& Blob(int i, const std::string& v) {
    sqlite3_bind_blob(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& Int(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Statement& Real(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step() { return rc_ = sqlite3_step(stmt_); }
  std::string ColumnText(int i) const {
    const auto* p = sqlite3_column_blob(stmt_, i);
    return p ? std::string(static_cast<const char*>(p), sqlite3_column_bytes(stmt_, i)) : std::string();
  }
  std::int64_t ColumnInt(int i) const { return sqlite3_column_int64(stmt_, i); }
  double ColumnReal(int i) const { return sqlite3_column_double(stmt_, i); }
  int rc() const { return rc_; }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
};

class SqliteSessionStore final : public SessionStore {
 public:
  SqliteSessionStore(std::string path, sqlite3* db) : path_(std::move(path)), db_(db) {}
  ~SqliteSessionStore() override { sqlite3_close(db_); }

  std::string Describe() const override { return "sqlite:" + path_; }

  Status Create(const SessionRecord& r, int max_sessions) override {
    std::lock_guard lock(mutex_);
    VANTAGE_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
    Status st = [&]() -> Status {
      Statement count(db_, "SELECT COUNT(*) FROM sessions");
      if (!count.ok() || count.Step() != SQLITE_ROW) return Error("counting sessions");
      if (count.ColumnInt(0) >= max_sessions)
        return ResourceExhausted(std::to_string(count.ColumnInt(0)) + " sessions are open");
      Statement insert(db_,
                       "INSERT INTO sessions(id, mode, config, state, version, created, last_used) "
                       "VALUES(?1, ?2, ?3, ?4, 1, ?5, ?6)");
      insert.Text(1, r.id).Int(2, r.mode).Blob(3, r.config).Blob(4, r.state).Real(5, r.created_unix_s);
      insert.Real(6, r.last_used_unix_s);
      const int rc = insert.Step();
      if (rc == SQLITE_CONSTRAINT) return AlreadyExists("session '" + r.id + "' exists already");
      if (rc != SQLITE_DONE) return Error("creating session '" + r.id + "'");
      Statement drop(db_, "DELETE FROM tombstones WHERE id = ?1");
      drop.Text(1, r.id);
      if (drop.Step() != SQLITE_DONE) return Error("creating session '" + r.id + "'");
      return Status::Ok();
    }();
    return Finish(st);
  }

  Result<SessionRecord> Load(const std::string& id) override {
    std::lock_guard lock(mutex_);
    Statement q(db_, "SELECT mode, config, state, version, created, last_used FROM sessions WHERE id = ?1");
    q.Text(1, id);
    const int rc = q.Step();
    if (rc == SQLITE_DONE) return NotFound("no session '" + id + "' in the store");
    if (rc != SQLITE_ROW) return Error("reading session '" + id + "'");
    SessionRecord r;
    r.id = id;
    r.mode = static_cast<int>(q.ColumnInt(0));
    r.config = q.ColumnText(1);
    r.state = q.ColumnText(2);
    r.version = q.ColumnInt(3);
    r.created_unix_s = q.ColumnReal(4);
    r.last_used_unix_s = q.ColumnReal(5);
    return r;
  }

  Result<std::int64_t> Save(const std::string& id, std::int64_t expected_version, const std::string& state,
                            double now_unix_s) override {
    std::lock_guard lock(mutex_);
    Statement u(db_, "UPDATE sessions SET state = ?1, version = version + 1, last_used = ?2 WHERE id = ?3 AND version = ?4");
    u.Blob(1, state).Real(2, now_unix_s).Text(3, id).Int(4, expected_version);
    if (u.Step() != SQLITE_DONE) return Error("saving session '" + id + "'");
    if (sqlite3_changes(db_) == 1) return expected_version + 1;
    Statement q(db_, "SELECT version FROM sessions WHERE id = ?1");
    q.Text(1, id);
    const int rc = q.Step();
    if (rc == SQLITE_DONE) return NotFound("no session '" + id + "' in the store");
    if (rc != SQLITE_ROW) return Error("saving session '" + id + "'");
    return Aborted("session '" + id + "' is at version " + std::to_string(q.ColumnInt(0)) + ", not " +
                   std::to_string(expected_version));
  }

  Status Touch(const std::string& id, double now_unix_s) override {
    std::lock_guard lock(mutex_);
    Statement u(db_, "UPDATE sessions SET last_used = MAX(last_used, ?1) WHERE id = ?2");
    u.Real(1, now_unix_s).Text(2, id);
    if (u.Step() != SQLITE_DONE) return Error("touching session '" + id + "'");
    if (sqlite3_changes(db_) == 0) return NotFound("no session '" + id + "' in the store");
    return Status::Ok();
  }

  Result<std::vector<SessionRecord>> List() override {
    std::lock_guard lock(mutex_);
    Statement q(db_, "SELECT id, mode, version, created, last_used FROM sessions ORDER BY created, id");
    std::vector<SessionRecord> out;
    int rc;
    while ((rc = q.Step()) == SQLITE_ROW) {
      SessionRecord r;
      r.id = q.ColumnText(0);
      r.mode = static_cast<int>(q.ColumnInt(1));
      r.version = q.ColumnInt(2);
      r.created_unix_s = q.ColumnReal(3);
      r.last_used_unix_s = q.ColumnReal(4);
      out.push_back(std::move(r));
    }
    if (rc != SQLITE_DONE) return Error("listing sessions");
    return out;
  }

  Result<int> Count() override {
    std::lock_guard lock(mutex_);
    Statement q(db_, "SELECT COUNT(*) FROM sessions");
    if (q.Step() != SQLITE_ROW) return Error("counting sessions");
    return static_cast<int>(q.ColumnInt(0));
  }

  Status Delete(const std::string& id, const std::string& reason, double now_unix_s) override {
    std::lock_guard lock(mutex_);
    VANTAGE_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
    Status st = [&]() -> Status {
      Statement d(db_, "DELETE FROM sessions WHERE id = ?1");
      d.Text(1, id);
      if (d.Step() != SQLITE_DONE) return Error("deleting session '" + id + "'");
      if (sqlite3_changes(db_) == 0) return NotFound("no session '" + id + "' in the store");
      return AddTombstone(id, reason, now_unix_s);
    }();
    return Finish(st);
  }

  Result<std::vector<std::string>> ExpireIdle(double cutoff_unix_s, double now_unix_s) override {
    std::lock_guard lock(mutex_);
    VANTAGE_RETURN_IF_ERROR(Exec("BEGIN IMMEDIATE"));
    std::vector<std::string> ids;
    Status st = [&]() -> Status {
      {
        Statement q(db_, "SELECT id FROM sessions WHERE last_used < ?1");
        q.Real(1, cutoff_unix_s);
        int rc;
        while ((rc = q.Step()) == SQLITE_ROW) ids.push_back(q.ColumnText(0));
        if (rc != SQLITE_DONE) return Error("finding idle sessions");
      }
      for (const auto& id : ids) {
        Statement d(db_, "DELETE FROM sessions WHERE id = ?1");
        d.Text(1, id);
        if (d.Step() != SQLITE_DONE) return Error("expiring session '" + id + "'");
        VANTAGE_RETURN_IF_ERROR(AddTombstone(id, "expired", now_unix_s));
      }
      Statement prune(db_, "DELETE FROM tombstones WHERE at < ?1");
      prune.Real(1, now_unix_s - kTombstoneDays * 86400);
      if (prune.Step() != SQLITE_DONE) return Error("pruning tombstones");
      return Status::Ok();
    }();
    VANTAGE_RETURN_IF_ERROR(Finish(st));
    return ids;
  }

  std::optional<SessionTombstone> Tombstone(const std::string& id) override {
    std::lock_guard lock(mutex_);
    Statement q(db_, "SELECT reason, at FROM tombstones WHERE id = ?1");
    q.Text(1, id);
    if (q.Step() != SQLITE_ROW) return std::nullopt;
    return SessionTombstone{q.ColumnText(0), q.ColumnReal(1)};
  }

 private:
  Status AddTombstone(const std::string& id, const std::string& reason, double at) {
    Statement t(db_, "INSERT OR REPLACE INTO tombstones(id, reason, at) VALUES(?1, ?2, ?3)");
    t.Text(1, id).Text(2, reason).Real(3, at);
    return t.Step() == SQLITE_DONE ? Status::Ok() : Error("writing the tombstone of '" + id + "'");
  }
  Status Exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) == SQLITE_OK) return Status::Ok();
    const std::string what = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    return Unavailable("session store '" + path_ + "': " + sql + ": " + what);
  }
  // COMMIT after a good transaction body, ROLLBACK after a failed one.
  Status Finish(const Status& body) {
    if (!body.ok()) {
      (void)Exec("ROLLBACK");
      return body;
    }
    return Exec("COMMIT");
  }
  Status Error(const std::string& what) const {
    return Unavailable("session store '" + path_ + "': " + what + ": " + sqlite3_errmsg(db_));
  }

  const std::string path_;
  sqlite3* db_;
  std::mutex mutex_;
};

double NowUnix() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Opens PATH and checks that it is a session store of this schema (or a new,
// empty file, which it makes one). On failure *why says what is wrong.
sqlite3* OpenAndCheck(const std::string& path, std::string* why) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    *why = db ? sqlite3_errmsg(db) : "cannot open";
    sqlite3_close(db);
    return nullptr;
  }
  sqlite3_busy_timeout(db, 5000);
  auto exec = [&](const std::string& sql) {
    char* err = nullptr;
    const bool ok = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) == SQLITE_OK;
    if (!ok) *why = err ? err : sqlite3_errmsg(db);
    sqlite3_free(err);
    return ok;
  };
  auto pragma_int = [&](const char* name, int* value) {
    Statement q(db, (std::string("PRAGMA ") + name).c_str());
    if (!q.ok() || q.Step() != SQLITE_ROW) {
      *why = sqlite3_errmsg(db);
      return false;
    }
    *value = static_cast<int>(q.ColumnInt(0));
    return true;
  };
  int app = 0, version = 0, tables = 0;
  bool ok = pragma_int("application_id", &app) && pragma_int("user_version", &version);
  if (ok) {
    Statement q(db, "SELECT COUNT(*) FROM sqlite_master");
    ok = q.ok() && q.Step() == SQLITE_ROW;
    if (ok) tables = static_cast<int>(q.ColumnInt(0));
    else *why = sqlite3_errmsg(db);
  }
  if (ok && tables == 0 && app == 0) {  // a new file
    ok = exec("PRAGMA journal_mode=WAL") &&
         exec("PRAGMA application_id=" + std::to_string(kApplicationId)) &&
         exec("PRAGMA user_version=" + std::to_string(kSchemaVersion)) &&
         exec("CREATE TABLE sessions(id TEXT PRIMARY KEY, mode INTEGER NOT NULL, config BLOB NOT NULL, "
              "state BLOB NOT NULL, version INTEGER NOT NULL, created REAL NOT NULL, last_used REAL NOT NULL)") &&
         exec("CREATE INDEX sessions_last_used ON sessions(last_used)") &&
         exec("CREATE TABLE tombstones(id TEXT PRIMARY KEY, reason TEXT NOT NULL, at REAL NOT NULL)");
    app = kApplicationId;
    version = kSchemaVersion;
  }
  if (ok && app != kApplicationId) {
    *why = "it is not a Vantage session store (application_id " + std::to_string(app) + ")";
    ok = false;
  }
  if (ok && version != kSchemaVersion) {
    *why = "its schema version is " + std::to_string(version) + "; this build reads version " +
           std::to_string(kSchemaVersion);
    ok = false;
  }
  // Reads every page's structure: a damaged file fails here rather than mid-session.
  if (ok) {
    Statement q(db, "PRAGMA quick_check");
    if (!q.ok() || q.Step() != SQLITE_ROW || q.ColumnText(0) != "ok") {
      *why = "its integrity check failed: " + (q.ok() ? q.ColumnText(0) : std::string(sqlite3_errmsg(db)));
      ok = false;
    }
  }
  ok = ok && exec("PRAGMA journal_mode=WAL") && exec("PRAGMA synchronous=NORMAL");
  if (!ok) {
    sqlite3_close(db);
    return nullptr;
  }
  return db;
}

}  // namespace

Result<std::unique_ptr<SessionStore>> OpenSqliteSessionStore(const std::string& path, std::string* notice) {
  namespace fs = std::filesystem;
  if (notice) notice->clear();
  if (path.empty()) return InvalidArgument("--session-store sqlite:PATH: the path is empty");
  std::error_code ec;
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  std::string why;
  sqlite3* db = OpenAndCheck(path, &why);
  if (!db && fs::exists(path)) {
    // Keep the unusable file for whoever wants to look at it; start afresh.
    const std::string aside = path + ".unusable-" + std::to_string(static_cast<long long>(NowUnix()));
    fs::rename(path, aside, ec);
    for (const char* suffix : {"-wal", "-shm"}) fs::rename(path + suffix, aside + suffix, ec);
    if (notice)
      *notice = "the session store '" + path + "' is unusable (" + why + "); moved it to '" + aside +
                "' and started a new one: its sessions are lost";
    db = OpenAndCheck(path, &why);
  }
  if (!db) return Unavailable("cannot open the session store '" + path + "': " + why);
  return std::unique_ptr<SessionStore>(std::make_unique<SqliteSessionStore>(path, db));
}

}  // namespace vantage::server
