#pragma once
// The active hypothesis-testing POMDP of dissertation sec. 5.5 and the
// non-myopic view policy that looks it up online.
//
// States (x, h) for planning viewpoint x and hypothesis h, index x·M + h, and
// one terminal state (index X·M) reached by deciding. Actions: move to
// viewpoint x' and measure there (a = x'), or decide hypothesis h
// (a = X + h). Observations: the VP-Tree observations z of sec. 5.4
// (observation model with ψ = none, as the dissertation plans), plus one
// "decided" observation emitted on reaching the terminal state. Rewards are
// negative costs:
//   move x → x':  −d(x, x') = −(gcd + d0)                       (eq. 5.7)
//   decide ĥ in state (x, h):  −λ j_D(ĥ, h)
//   terminal: 0 under every action (self-loop).
// Measuring again at the same viewpoint is priced at d0 + `revisit_penalty`
// so that the solved policy does not count on repeated looks at one view;
// online the policy is also forbidden to revisit (eq. 5.4). The discount
// γ < 1 is a solver requirement (the dissertation's problem is undiscounted).
//
// Roots of the offline solve: for every starting viewpoint x and observation
// z, the belief after the first measurement, T(p0, x, z), weighted by
// P(z | x, p0) / X. The reported bound is the expected value at the start.

#include <memory>
#include <string>

#include "core/active/observation_model.h"
#include "core/active/planning_views.h"
#include "core/active/policies.h"
#include "core/active/pomdp.h"
#include "core/active/pomdp_solver.h"
#include "core/common/fields.h"

namespace vantage {

struct ActivePomdpOptions {
  double discount = 0.99;
  double revisit_penalty = 10.0;     // extra cost of measuring at the current viewpoint again
  double min_root_probability = 1e-4;  // first observations rarer than this are not roots
  // Tell the solver that the viewpoint is observed (PomdpModel::observed_part):
  // alpha vectors per viewpoint over its 7-or-so hypotheses, not over all
  // states. The same POMDP; false solves it as a plain one.
  bool mixed_observability = true;
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, ActivePomdpOptions>
void VisitFields(Io& io, S& o) {
  io(o.discount);
  io(o.revisit_penalty);
  io(o.min_root_probability);
  io(o.mixed_observability);
}
VANTAGE_FIELDS_COUNTED(ActivePomdpOptions, 32);

Result<PomdpModel> BuildActivePomdp(const ObservationModel& model, const ActivePomdpOptions& options = {});

struct ActivePomdpPolicy {
  PomdpPolicy policy;
  int num_views = 0;
  int num_hypotheses = 0;
  double lower_bound = 0;  // expected discounted reward from the start (−cost), at the end of the solve
  double upper_bound = 0;
  std::vector<PomdpBoundsSample> history;
  double solve_seconds = 0;
  std::int64_t solve_backups = 0;
  PomdpSolveStop stop = PomdpSolveStop::kBackupBudget;
  bool reproducible() const { return stop != PomdpSolveStop::kWallTimeCap; }
};

// The solver's budget in backups by default: about 20 s on one core of the
// 2-core reference machine for the Table 5.1 model (docs/BENCHMARKS.md).
inline constexpr std::int64_t kDefaultActiveSolveBackups = 4000;

// Everything that decides a non-myopic policy besides the observation model,
// from a server's flags (or a bench's) to the solver in one piece; a policy
// cache keys on these fields. Wall-time caps and memory bounds are
// PomdpSolveLimits: they do not decide a policy (one they cut short is not
// reproducible and is not cached).
struct ActivePlanningOptions {
  PlanningViewOptions views;         // the 42 planning viewpoints of sec. 5.7.1
  ActivePomdpOptions pomdp;
  std::int64_t solve_backups = kDefaultActiveSolveBackups;  // the solver's budget (PomdpSolverOptions::max_backups)
  std::uint64_t solve_seed = 0;
  Status Validate() const;
};

template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, ActivePlanningOptions>
void VisitFields(Io& io, S& o) {
  io(o.views);
  io(o.pomdp);
  io(o.solve_backups);
  io(o.solve_seed);
}
VANTAGE_FIELDS_COUNTED(ActivePlanningOptions, 80);

// Builds and solves the POMDP with a budget of `backups` (the same inputs
// give the same policy), cut short by `limits` if they bind.
Result<ActivePomdpPolicy> SolveActivePomdp(const ObservationModel& model, const ActivePomdpOptions& options,
                                           std::int64_t backups, std::uint64_t seed = 0,
                                           const PomdpSolveLimits& limits = {});
// The same with the budget and seed of `planning` (its views must be the model's).
Result<ActivePomdpPolicy> SolveActivePomdp(const ObservationModel& model, const ActivePlanningOptions& planning,
                                           const PomdpSolveLimits& limits = {});

// An upper estimate of a solve's peak memory for this model, without
// building it: the POMDP's own rows plus EstimatePomdpSolveBytes under the
// solver's caps. SolveActivePomdp refuses (RESOURCE_EXHAUSTED, naming both
// parts and the bound) before building anything when it exceeds
// limits.max_memory_bytes.
struct ActiveSolveBytes {
  std::size_t model = 0, solver = 0;
  std::size_t total() const { return model + solver; }
};
ActiveSolveBytes EstimateActiveSolveBytes(const ObservationModel& model, const PomdpSolverOptions& solver = {});

// OK if `policy` can drive `pomdp`: every vector as long as the state count
// and every action in range; INVALID_ARGUMENT naming the first mismatch
// (vector index, its length or action, and the model's counts) otherwise.
Status CheckPolicyFits(const PomdpPolicy& policy, const PomdpModel& pomdp);

// Policies beside the database: APPL .policy XML of the alpha vectors.
Status SaveActivePolicy(const ActivePomdpPolicy& policy, const std::string& path);
// A .policy file (this solver's or SARSOP's `pomdpsol` output for the
// exported model) for `model`: NOT_FOUND if unreadable, DATA_LOSS if it does
// not parse, INVALID_ARGUMENT naming the mismatch when its vector length or
// actions do not fit the model built with `options`.
Result<ActivePomdpPolicy> LoadActivePolicy(const ObservationModel& model, const std::string& path,
                                           const ActivePomdpOptions& options = {});

// The POMDP belief of (viewpoint, hypothesis belief).
PomdpBelief ActiveBelief(int view, const Belief& belief);

// Non-myopic view planning (NVP): the allowed action (unvisited viewpoint or
// decision) of the best alpha vector at (x, p). `policy` must outlive it.
std::unique_ptr<ViewPolicy> MakeNonMyopicPolicy(const ObservationModel& model, const ActivePomdpPolicy& policy);

}  // namespace vantage
