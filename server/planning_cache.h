#pragma once
// The planning models the session server shares between sessions (no gRPC
// here): an observation model per hypothesis set and costs, projected from
// the server's one nominal model and kept for reuse (least recently used
// ones that no session holds are evicted beyond `max_models`), and its
// solved NON_MYOPIC policy once a session asked for it — from memory, from a
// .policy file in `cache_dir`, or solved now and written there.
//
// The policy file's name is a hash of what decides the policy: the nominal
// model's key, the hypotheses and costs, and every field of
// ActivePlanningOptions (VisitFields: the backup budget and seed, not the
// wall-time cap), so a cached policy can never belong to other options. A
// solve stopped by the wall-time cap is not reproducible and is not written.
// The cache directory is bounded (files and bytes; oldest removed first).
// Policies a client names (CreateSession.pomdp_policy) come from a separate
// directory and are checked against the model.
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "core/active/active_pomdp.h"
#include "core/active/hypotheses.h"
#include "core/active/observation_model.h"
#include "core/active/planning_views.h"

namespace vantage::server {

// An observation model and, once solved, its POMDP policy.
struct PlanningModel {
  PlanningModel(std::string k, ObservationModel m) : key(std::move(k)), model(std::move(m)) {}
  const std::string key;
  const ObservationModel model;
  std::mutex solve_mutex;                  // one solve per model; later callers wait for it
  std::optional<ActivePomdpPolicy> pomdp;  // guarded by solve_mutex; never changes once set
  // Supplied policies by file name; guarded by solve_mutex; never removed.
  std::map<std::string, std::unique_ptr<const ActivePomdpPolicy>> supplied;
  std::atomic<std::int64_t> last_used{0};  // a use counter (LRU order)
};

struct PolicyHandle {
  const ActivePomdpPolicy* policy = nullptr;
  std::string source;  // "memory", "file", "solved" or "supplied"
};

struct PlanningCacheOptions {
  std::string cache_dir;  // solved policies are written here; "" = memory only
  int max_models = 16;    // observation models kept in memory (unused ones evicted beyond)
  // Bounds of the policy files in cache_dir: beyond either, the oldest go first.
  int max_policy_files = 32;
  std::size_t max_policy_bytes = std::size_t{1} << 30;
  // A solve's wall-time cap (0 = none) and memory bound (0 = none).
  double solve_max_seconds = 300;
  std::size_t solve_max_memory_bytes = std::size_t{2} << 30;
  std::string policy_dir;  // where supplied policies are looked up; "" = none allowed
  Status Validate() const;
};

class PlanningCache {
 public:
  // `db` must outlive the cache.
  static Result<std::unique_ptr<PlanningCache>> Create(std::shared_ptr<const NominalObservationModel> nominal,
                                                       const RecognitionDatabase& db,
                                                       const ActivePlanningOptions& planning,
                                                       PlanningCacheOptions options);

  // The shared model of a hypothesis set (built on first use, tens of ms).
  Result<std::shared_ptr<PlanningModel>> Model(HypothesisSet hypotheses);
  // Its solved policy (a solve takes planning.solve_backups backups, cut
  // short by the limits; `stop` ends it with its status — nothing is kept).
  Result<PolicyHandle> Policy(PlanningModel& model, const StopCheck& stop = {});
  // The policy in file `name` of the policy dir, checked against the model.
  Result<PolicyHandle> SuppliedPolicy(PlanningModel& model, const std::string& name);
  // The .policy file a model's policy is cached in ("" without a cache dir).
  std::string PolicyPath(const PlanningModel& model) const;

  const PlanningViews& views() const { return views_; }
  const ActivePlanningOptions& planning() const { return planning_; }

 private:
  PlanningCache() = default;

  std::shared_ptr<const NominalObservationModel> nominal_;
  const RecognitionDatabase* db_ = nullptr;
  ActivePlanningOptions planning_;
  PlanningViews views_;
  PlanningCacheOptions options_;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<PlanningModel>> models_;
  std::atomic<std::int64_t> uses_{0};
};

// Keeps at most `max_files` solved-policy files (active-policy-*.policy) of
// `dir`, of at most `max_bytes` together, removing the oldest first (by
// modification time); never removes `keep` (a path, may be empty). Other
// files are not touched. Returns the number removed.
int TrimPolicyCache(const std::string& dir, int max_files, std::size_t max_bytes, const std::string& keep);

// The exact identity of a hypothesis set and its costs (hex of a hash).
std::string HypothesisKey(const HypothesisSet& hypotheses);

}  // namespace vantage::server
