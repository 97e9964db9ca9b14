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
// ActivePlanningOptions (VisitFields), so a cached policy can never belong
// to other options.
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
  std::atomic<std::int64_t> last_used{0};  // a use counter (LRU order)
};

struct PolicyHandle {
  const ActivePomdpPolicy* policy = nullptr;
  std::string source;  // "memory", "file" or "solved"
};

class PlanningCache {
 public:
  // `db` must outlive the cache.
  static Result<std::unique_ptr<PlanningCache>> Create(std::shared_ptr<const NominalObservationModel> nominal,
                                                       const RecognitionDatabase& db,
                                                       const ActivePlanningOptions& planning, std::string cache_dir,
                                                       int max_models);

  // The shared model of a hypothesis set (built on first use, tens of ms).
  Result<std::shared_ptr<PlanningModel>> Model(HypothesisSet hypotheses);
  // Its solved policy (solving takes planning.solve_seconds at most).
  Result<PolicyHandle> Policy(PlanningModel& model);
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
  std::string cache_dir_;
  int max_models_ = 16;
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<PlanningModel>> models_;
  std::atomic<std::int64_t> uses_{0};
};

// The exact identity of a hypothesis set and its costs (hex of a hash).
std::string HypothesisKey(const HypothesisSet& hypotheses);

}  // namespace vantage::server
