#include "server/planning_cache.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <filesystem>

#include "core/common/fnv1a.h"

namespace vantage::server {

std::string HypothesisKey(const HypothesisSet& h) {
  Fnv1a k;
  k.Pod<std::uint64_t>(h.classes().size());
  for (const auto& c : h.classes()) {
    k.String(c.model);
    k.Pod<std::uint64_t>(c.orientations.size());
    for (const auto& o : c.orientations) {
      k.Pod(o.yaw_rad);
      k.Pod(o.roll_rad);
    }
  }
  const DecisionCosts& costs = h.costs();
  for (double v : {costs.lambda, costs.false_positive, costs.false_negative, costs.wrong_orientation}) k.Pod(v);
  return k.Hex();
}

Result<std::unique_ptr<PlanningCache>> PlanningCache::Create(std::shared_ptr<const NominalObservationModel> nominal,
                                                             const RecognitionDatabase& db,
                                                             const ActivePlanningOptions& planning,
                                                             std::string cache_dir, int max_models) {
  if (!nominal) return InvalidArgument("planning cache: no nominal observation model");
  VANTAGE_RETURN_IF_ERROR(planning.Validate());
  if (max_models < 1) return InvalidArgument("planning cache: max_models must be >= 1");
  std::unique_ptr<PlanningCache> c(new PlanningCache());
  c->nominal_ = std::move(nominal);
  c->db_ = &db;
  c->planning_ = planning;
  VANTAGE_ASSIGN_OR_RETURN(c->views_, PlanningViews::Create(planning.views));
  c->cache_dir_ = std::move(cache_dir);
  c->max_models_ = max_models;
  return c;
}

Result<std::shared_ptr<PlanningModel>> PlanningCache::Model(HypothesisSet hypotheses) {
  const std::string key = HypothesisKey(hypotheses);
  {
    std::lock_guard lock(mutex_);
    if (auto it = models_.find(key); it != models_.end()) {
      it->second->last_used = ++uses_;
      return it->second;
    }
  }
  // Built outside the lock; a concurrent twin is dropped.
  VANTAGE_ASSIGN_OR_RETURN(ObservationModel model,
                           ObservationModel::Create(nominal_, *db_, std::move(hypotheses), views_));
  auto built = std::make_shared<PlanningModel>(key, std::move(model));
  built->last_used = ++uses_;
  std::lock_guard lock(mutex_);
  auto [it, inserted] = models_.emplace(key, built);
  if (!inserted) return it->second;
  while (static_cast<int>(models_.size()) > max_models_) {
    auto victim = models_.end();
    for (auto m = models_.begin(); m != models_.end(); ++m)
      if (m->second.use_count() == 1 && m->first != key &&
          (victim == models_.end() || m->second->last_used < victim->second->last_used))
        victim = m;
    if (victim == models_.end()) break;
    models_.erase(victim);
  }
  return it->second;
}

std::string PlanningCache::PolicyPath(const PlanningModel& pm) const {
  if (cache_dir_.empty()) return "";
  Fnv1a h;
  h.String(nominal_->key());
  h.String(pm.key);
  WriteFields(h, planning_);
  return (std::filesystem::path(cache_dir_) / ("active-policy-" + h.Hex() + ".policy")).string();
}

Result<PolicyHandle> PlanningCache::Policy(PlanningModel& pm) {
  std::lock_guard lock(pm.solve_mutex);
  if (pm.pomdp) return PolicyHandle{&*pm.pomdp, "memory"};
  const std::string path = PolicyPath(pm);
  if (!path.empty() && std::filesystem::exists(path)) {
    auto loaded = LoadActivePolicy(pm.model, path);
    if (loaded.ok()) {
      spdlog::info("non-myopic policy loaded from '{}'", path);
      pm.pomdp = std::move(loaded).value();
      return PolicyHandle{&*pm.pomdp, "file"};
    }
    spdlog::warn("the cached policy '{}' is unusable ({}); solving again", path, loaded.status().ToString());
  }
  spdlog::info("solving the POMDP of {} hypotheses x {} viewpoints ({:.1f} s budget)...", pm.model.hypotheses().size(),
               pm.model.views().size(), planning_.solve_seconds);
  VANTAGE_ASSIGN_OR_RETURN(ActivePomdpPolicy solved, SolveActivePomdp(pm.model, planning_));
  spdlog::info("POMDP solved in {:.1f} s: expected reward in [{:.2f}, {:.2f}]", solved.solve_seconds,
               solved.lower_bound, solved.upper_bound);
  if (!path.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_dir_, ec);
    const std::string tmp = path + ".tmp." + std::to_string(getpid());
    Status st = SaveActivePolicy(solved, tmp);
    if (st.ok()) {
      std::filesystem::rename(tmp, path, ec);
      if (ec) st = Internal(ec.message());
    }
    if (st.ok()) {
      spdlog::info("cached the policy as '{}'", path);
    } else {
      std::filesystem::remove(tmp, ec);
      spdlog::warn("cannot cache the policy in '{}': {}", cache_dir_, st.ToString());
    }
  }
  pm.pomdp = std::move(solved);
  return PolicyHandle{&*pm.pomdp, "solved"};
}

}  // namespace vantage::server
