// SessionStore: the in-memory backend, the backend chooser and shared words.
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "server/session_store.h"

namespace vantage::server {
namespace {

constexpr std::size_t kMaxMemoryTombstones = 100000;

class MemorySessionStore final : public SessionStore {
 public:
  std::string Describe() const override { return "memory:"; }

  Status Create(const SessionRecord& record, int max_sessions) override {
    std::lock_guard lock(mutex_);
    if (static_cast<int>(records_.size()) >= max_sessions)
      return ResourceExhausted(std::to_string(records_.size()) + " sessions are open");
    if (records_.count(record.id)) return AlreadyExists("session '" + record.id + "' exists already");
    SessionRecord r = record;
    r.version = 1;
    records_[r.id] = std::move(r);
    tombstones_.erase(record.id);
    return Status::Ok();
  }

  Result<SessionRecord> Load(const std::string& id) override {
    std::lock_guard lock(mutex_);
    auto it = records_.find(id);
    if (it == records_.end()) return NotFound("no session '" + id + "' in the store");
    return it->second;
  }

  Result<std::int64_t> Save(const std::string& id, std::int64_t expected_version, const std::string& state,
                            double now_unix_s) override {
    std::lock_guard lock(mutex_);
    auto it = records_.find(id);
    if (it == records_.end()) return NotFound("no session '" + id + "' in the store");
    if (it->second.version != expected_version)
      return Aborted("session '" + id + "' is at version " + std::to_string(it->second.version) + ", not " +
                     std::to_string(expected_version));
    it->second.state = state;
    it->second.last_used_unix_s = now_unix_s;
    return ++it->second.version;
  }

  Status Touch(const std::string& id, double now_unix_s) override {
    std::lock_guard lock(mutex_);
    auto it = records_.find(id);
    if (it == records_.end()) return NotFound("no session '" + id + "' in the store");
    it->second.last_used_unix_s = std::max(it->second.last_used_unix_s, now_unix_s);
    return Status::Ok();
  }

  Result<std::vector<SessionRecord>> List() override {
    std::lock_guard lock(mutex_);
    std::vector<SessionRecord> out;
    for (const auto& [id, r] : records_) {
      SessionRecord light = r;
      light.config.clear();
      light.state.clear();
      out.push_back(std::move(light));
    }
    std::sort(out.begin(), out.end(), [](const SessionRecord& a, const SessionRecord& b) {
      return a.created_unix_s != b.created_unix_s ? a.created_unix_s < b.created_unix_s : a.id < b.id;
    });
    return out;
  }

  Result<int> Count() override {
    std::lock_guard lock(mutex_);
    return static_cast<int>(records_.size());
  }

  Status Delete(const std::string& id, const std::string& reason, double now_unix_s) override {
    std::lock_guard lock(mutex_);
    if (records_.erase(id) == 0) return NotFound("no session '" + id + "' in the store");
    AddTombstone(id, {reason, now_unix_s});
    return Status::Ok();
  }

  Result<std::vector<std::string>> ExpireIdle(double cutoff_unix_s, double now_unix_s) override {
    std::lock_guard lock(mutex_);
    std::vector<std::string> out;
    for (auto it = records_.begin(); it != records_.end();) {
      if (it->second.last_used_unix_s < cutoff_unix_s) {
        out.push_back(it->first);
        AddTombstone(it->first, {"expired", now_unix_s});
        it = records_.erase(it);
      } else {
        ++it;
      }
    }
    return out;
  }

  std::optional<SessionTombstone> Tombstone(const std::string& id) override {
    std::lock_guard lock(mutex_);
    auto it = tombstones_.find(id);
    if (it == tombstones_.end()) return std::nullopt;
    return it->second;
  }

 private:
  void AddTombstone(const std::string& id, SessionTombstone t) {
    if (tombstones_.size() >= kMaxMemoryTombstones) tombstones_.erase(tombstones_.begin());
    tombstones_[id] = std::move(t);
  }
  std::mutex mutex_;
  std::map<std::string, SessionRecord> records_;
  std::map<std::string, SessionTombstone> tombstones_;
};

}  // namespace

std::unique_ptr<SessionStore> MakeMemorySessionStore() { return std::make_unique<MemorySessionStore>(); }

Result<std::unique_ptr<SessionStore>> OpenSessionStore(const std::string& spec, std::string* notice) {
  if (notice) notice->clear();
  if (spec == "memory:" || spec == "memory") return MakeMemorySessionStore();
  if (spec.rfind("sqlite:", 0) == 0) return OpenSqliteSessionStore(spec.substr(7), notice);
  return InvalidArgument("--session-store '" + spec + "': give sqlite:PATH or memory:");
}

std::string DescribeTombstone(const SessionTombstone& t, double now_unix_s) {
  const double ago = std::max(0.0, now_unix_s - t.at_unix_s);
  return t.reason + " " + std::to_string(static_cast<long long>(std::llround(ago))) + " s ago";
}

}  // namespace vantage::server
