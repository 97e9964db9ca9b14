#include "server/planning_cache.h"

#include <malloc.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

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

Status PlanningCacheOptions::Validate() const {
  if (max_models < 1) return InvalidArgument("planning cache: max_models must be >= 1");
  if (max_policy_files < 1) return InvalidArgument("planning cache: max_policy_files must be >= 1");
  if (!(solve_max_seconds >= 0) || !std::isfinite(solve_max_seconds))
    return InvalidArgument("planning cache: solve_max_seconds must be >= 0 (0 = no cap)");
  return Status::Ok();
}

Result<std::unique_ptr<PlanningCache>> PlanningCache::Create(std::shared_ptr<const NominalObservationModel> nominal,
                                                             const RecognitionDatabase& db,
                                                             const ActivePlanningOptions& planning,
                                                             PlanningCacheOptions options) {
  if (!nominal) return InvalidArgument("planning cache: no nominal observation model");
  VANTAGE_RETURN_IF_ERROR(planning.Validate());
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<PlanningCache> c(new PlanningCache());
  c->nominal_ = std::move(nominal);
  c->db_ = &db;
  c->planning_ = planning;
  VANTAGE_ASSIGN_OR_RETURN(c->views_, PlanningViews::Create(planning.views));
  c->options_ = std::move(options);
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
  while (static_cast<int>(models_.size()) > options_.max_models) {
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
  if (options_.cache_dir.empty()) return "";
  Fnv1a h;
  h.String(nominal_->key());
  h.String(pm.key);
  WriteFields(h, planning_);
  return (std::filesystem::path(options_.cache_dir) / ("active-policy-" + h.Hex() + ".policy")).string();
}

int TrimPolicyCache(const std::string& dir, int max_files, std::size_t max_bytes, const std::string& keep) {
  namespace fs = std::filesystem;
  struct File {
    fs::path path;
    fs::file_time_type time;
    std::uintmax_t bytes = 0;
  };
  std::vector<File> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("active-policy-", 0) != 0 || e.path().extension() != ".policy") continue;
    std::error_code fe;
    File f{e.path(), e.last_write_time(fe), e.file_size(fe)};
    if (!fe) files.push_back(std::move(f));
  }
  // Newest first; the kept file counts first of all.
  std::sort(files.begin(), files.end(), [&keep](const File& a, const File& b) {
    const bool ka = a.path.string() == keep, kb = b.path.string() == keep;
    return ka != kb ? ka : a.time > b.time;
  });
  std::size_t count = 0;
  std::uintmax_t bytes = 0;
  int removed = 0;
  for (const File& f : files) {
    if (f.path.string() == keep ||
        (count + 1 <= static_cast<std::size_t>(max_files) && bytes + f.bytes <= max_bytes)) {
      ++count;
      bytes += f.bytes;
      continue;
    }
    std::error_code re;
    fs::remove(f.path, re);
    if (re) continue;
    ++removed;
    spdlog::info("policy cache: removed '{}' ({} bytes; bounds {} files, {} bytes)", f.path.string(), f.bytes,
                 max_files, max_bytes);
  }
  return removed;
}

Result<PolicyHandle> PlanningCache::SuppliedPolicy(PlanningModel& pm, const std::string& name) {
  if (options_.policy_dir.empty())
    return FailedPrecondition("pomdp_policy '" + Clip(name) +
                              "': this server reads no supplied policies (start it with --policy-dir DIR)");
  if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos ||
      name.find('\\') != std::string::npos || name.find('\0') != std::string::npos)
    return InvalidArgument("pomdp_policy '" + Clip(name) + "' must be a plain file name in the server's --policy-dir");
  std::lock_guard lock(pm.solve_mutex);
  if (auto it = pm.supplied.find(name); it != pm.supplied.end()) return PolicyHandle{it->second.get(), "supplied"};
  const std::string path = (std::filesystem::path(options_.policy_dir) / name).string();
  auto loaded = LoadActivePolicy(pm.model, path, planning_.pomdp);
  if (!loaded.ok()) {
    const Status& st = loaded.status();
    return Status(st.code(), "pomdp_policy: " + st.message());
  }
  spdlog::info("supplied policy '{}' loaded: {} alpha vectors", path, loaded->policy.alpha_vectors.size());
  auto& slot = pm.supplied[name];
  slot = std::make_unique<const ActivePomdpPolicy>(std::move(loaded).value());
  return PolicyHandle{slot.get(), "supplied"};
}

Result<PolicyHandle> PlanningCache::Policy(PlanningModel& pm, const StopCheck& stop) {
  std::lock_guard lock(pm.solve_mutex);
  if (pm.pomdp) return PolicyHandle{&*pm.pomdp, "memory"};
  const std::string path = PolicyPath(pm);
  if (!path.empty() && std::filesystem::exists(path)) {
    auto loaded = LoadActivePolicy(pm.model, path, planning_.pomdp);
    if (loaded.ok()) {
      spdlog::info("non-myopic policy loaded from '{}'", path);
      pm.pomdp = std::move(loaded).value();
      return PolicyHandle{&*pm.pomdp, "file"};
    }
    spdlog::warn("the cached policy '{}' is unusable ({}); solving again", path, loaded.status().ToString());
  }
  spdlog::info("solving the POMDP of {} hypotheses x {} viewpoints ({} backups, cap {:.0f} s)...",
               pm.model.hypotheses().size(), pm.model.views().size(), planning_.solve_backups,
               options_.solve_max_seconds);
  PomdpSolveLimits limits;
  limits.max_seconds = options_.solve_max_seconds;
  limits.max_memory_bytes = options_.solve_max_memory_bytes;
  limits.stop = stop;
  auto solve = SolveActivePomdp(pm.model, planning_, limits);
  // The solver's memory goes back to the system now, not at the next allocation peak.
  malloc_trim(0);
  if (!solve.ok()) {
    const Status& st = solve.status();
    if (st.code() == StatusCode::kResourceExhausted)
      return ResourceExhausted(st.message() + " (--pomdp-max-memory-mb; fewer hypotheses fit)");
    return st;
  }
  ActivePomdpPolicy solved = std::move(solve).value();
  spdlog::info("POMDP solved in {:.1f} s, {} backups ({}): expected reward in [{:.2f}, {:.2f}]",
               solved.solve_seconds, solved.solve_backups, PomdpSolveStopName(solved.stop), solved.lower_bound,
               solved.upper_bound);
  if (!solved.reproducible()) {
    spdlog::warn("the solve hit its wall-time cap of {:.0f} s before its {} backups: the policy depends on this "
                 "machine's load and is kept in memory only (raise --pomdp-max-seconds or lower --pomdp-backups)",
                 options_.solve_max_seconds, planning_.solve_backups);
  } else if (!path.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options_.cache_dir, ec);
    const std::string tmp = path + ".tmp." + std::to_string(getpid());
    Status st = SaveActivePolicy(solved, tmp);
    if (st.ok()) {
      std::filesystem::rename(tmp, path, ec);
      if (ec) st = Internal(ec.message());
    }
    if (st.ok()) {
      spdlog::info("cached the policy as '{}'", path);
      TrimPolicyCache(options_.cache_dir, options_.max_policy_files, options_.max_policy_bytes, path);
    } else {
      std::filesystem::remove(tmp, ec);
      spdlog::warn("cannot cache the policy in '{}': {}", options_.cache_dir, st.ToString());
    }
  }
  pm.pomdp = std::move(solved);
  return PolicyHandle{&*pm.pomdp, "solved"};
}

}  // namespace vantage::server
