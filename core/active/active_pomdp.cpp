#include "core/active/active_pomdp.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <limits>
#include <cmath>

#include "core/active/pomdp_io.h"

namespace vantage {

Status ActivePomdpOptions::Validate() const {
  if (!(discount > 0 && discount < 1)) return InvalidArgument("pomdp.discount must be in (0, 1)");
  if (!(revisit_penalty >= 0) || !std::isfinite(revisit_penalty))
    return InvalidArgument("pomdp.revisit_penalty must be finite and >= 0");
  if (!(min_root_probability >= 0 && min_root_probability < 1))
    return InvalidArgument("pomdp.min_root_probability must be in [0, 1)");
  return Status::Ok();
}

Result<PomdpModel> BuildActivePomdp(const ObservationModel& model, const ActivePomdpOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  const PlanningViews& views = model.views();
  const HypothesisSet& hyps = model.hypotheses();
  const int X = views.size(), M = hyps.size(), Z = model.num_observations();
  const int terminal = X * M, decided = Z;
  PomdpModel p;
  p.num_states = X * M + 1;
  p.num_actions = X + M;
  p.num_observations = Z + 1;
  p.discount = options.discount;
  p.transition.assign(p.num_actions, std::vector<std::vector<SparseEntry>>(p.num_states));
  p.observation.assign(p.num_actions, std::vector<std::vector<SparseEntry>>(p.num_states));
  p.reward.assign(p.num_actions, std::vector<double>(p.num_states, 0.0));
  for (int x = 0; x < X; ++x)
    for (int h = 0; h < M; ++h) p.state_names.push_back("v" + std::to_string(x) + "_" + hyps.hypothesis(h).name);
  p.state_names.push_back("done");
  for (int x = 0; x < X; ++x) p.action_names.push_back("move_v" + std::to_string(x));
  for (int h = 0; h < M; ++h) p.action_names.push_back("decide_" + hyps.hypothesis(h).name);
  for (int z = 0; z < Z; ++z) p.observation_names.push_back(model.space().Name(z));
  p.observation_names.push_back("decided");
  // Names in .pomdp files are identifiers: letters, digits and '_'.
  for (auto* names : {&p.state_names, &p.action_names, &p.observation_names})
    for (auto& n : *names)
      for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';

  for (int a = 0; a < p.num_actions; ++a) {
    p.transition[a][terminal] = {{terminal, 1.0}};
    p.observation[a][terminal] = {{decided, 1.0}};
  }
  for (int x = 0; x < X; ++x)
    for (int h = 0; h < M; ++h) {
      const int s = x * M + h;
      for (int x2 = 0; x2 < X; ++x2) {
        const int s2 = x2 * M + h;
        p.transition[x2][s] = {{s2, 1.0}};
        p.reward[x2][s] = -(views.MoveCost(x, x2) + (x2 == x ? options.revisit_penalty : 0.0));
      }
      for (int d = 0; d < M; ++d) {
        p.transition[X + d][s] = {{terminal, 1.0}};
        p.reward[X + d][s] = -hyps.DecisionCost(d, h);
      }
    }
  // Observations on arriving at (x', h) by a move; decisions only reach the terminal state.
  for (int x2 = 0; x2 < X; ++x2)
    for (int h = 0; h < M; ++h) {
      const auto& row = model.PlanningTable(x2)[h];
      std::vector<SparseEntry> obs;
      double sum = 0;
      for (int z = 0; z < Z; ++z) sum += row[z];
      for (int z = 0; z < Z; ++z) obs.push_back({z, row[z] / sum});  // renormalised in double
      p.observation[x2][x2 * M + h] = obs;
    }
  // Rows of states an action cannot reach still need a distribution.
  for (int a = 0; a < p.num_actions; ++a)
    for (int s = 0; s < p.num_states; ++s)
      if (p.observation[a][s].empty()) p.observation[a][s] = {{decided, 1.0}};
  if (options.mixed_observability) {
    p.observed_part.resize(p.num_states);
    for (int s = 0; s < terminal; ++s) p.observed_part[s] = s / M;  // the viewpoint
    p.observed_part[terminal] = X;
  }
  p.initial_belief.assign(p.num_states, 0.0);
  for (int x = 0; x < X; ++x)
    for (int h = 0; h < M; ++h) p.initial_belief[x * M + h] = 1.0 / (X * M);
  VANTAGE_RETURN_IF_ERROR(p.Validate());
  return p;
}

PomdpBelief ActiveBelief(int view, const Belief& belief) {
  PomdpBelief b;
  const int M = static_cast<int>(belief.size());
  for (int h = 0; h < M; ++h)
    if (belief[h] > 0) b.entries.push_back({view * M + h, belief[h]});
  return b;
}

Status ActivePlanningOptions::Validate() const {
  VANTAGE_RETURN_IF_ERROR(views.Validate());
  VANTAGE_RETURN_IF_ERROR(pomdp.Validate());
  if (solve_backups < 1)
    return InvalidArgument("planning.solve_backups must be >= 1 (got " + std::to_string(solve_backups) + ")");
  return Status::Ok();
}

Result<ActivePomdpPolicy> SolveActivePomdp(const ObservationModel& model, const ActivePlanningOptions& planning,
                                           const PomdpSolveLimits& limits) {
  return SolveActivePomdp(model, planning.pomdp, planning.solve_backups, planning.solve_seed, limits);
}

ActiveSolveBytes EstimateActiveSolveBytes(const ObservationModel& model, const PomdpSolverOptions& solver) {
  const std::size_t X = model.views().size(), M = model.hypotheses().size(), Z = model.num_observations();
  const std::size_t S = X * M + 1, A = X + M;
  // A std::vector row with one heap block (header + allocator overhead), per (a, s).
  constexpr std::size_t kRow = sizeof(std::vector<SparseEntry>) + 32;
  ActiveSolveBytes out;
  out.model = 2 * A * S * kRow +                    // transition and observation rows
              A * S * sizeof(SparseEntry) +        // one transition entry each
              X * M * Z * sizeof(SparseEntry) +    // the observation rows of arrivals
              A * S * sizeof(double) +             // rewards
              (S + A + Z) * 48;                    // names
  PomdpSize size;
  size.states = S;
  size.actions = A;
  size.successor_triples = X * M * X * Z + X * M * M + A;  // moves, decisions, the terminal state
  size.belief_support = M;
  out.solver = EstimatePomdpSolveBytes(size, solver);
  return out;
}

Result<ActivePomdpPolicy> SolveActivePomdp(const ObservationModel& model, const ActivePomdpOptions& options,
                                           std::int64_t backups, std::uint64_t seed, const PomdpSolveLimits& limits) {
  PomdpSolverOptions so;
  so.max_backups = backups;
  so.seed = seed;
  so.target_gap = 1e-2;
  PomdpSolveLimits solver_limits = limits;
  if (limits.max_memory_bytes > 0) {
    const ActiveSolveBytes need = EstimateActiveSolveBytes(model, so);
    if (need.total() > limits.max_memory_bytes)
      return ResourceExhausted(
          "the non-myopic POMDP of " + std::to_string(model.hypotheses().size()) + " hypotheses x " +
          std::to_string(model.views().size()) + " viewpoints (" +
          std::to_string(model.views().size() * model.hypotheses().size() + 1) + " states) would need up to " +
          FormatMiB(need.total()) + " to solve (model " + FormatMiB(need.model) + ", solver " +
          FormatMiB(need.solver) + "), over its bound of " + FormatMiB(limits.max_memory_bytes));
    solver_limits.max_memory_bytes = limits.max_memory_bytes - need.model;
  }
  VANTAGE_ASSIGN_OR_RETURN(PomdpModel pomdp, BuildActivePomdp(model, options));
  const int X = model.views().size(), M = model.hypotheses().size(), Z = model.num_observations();
  std::vector<PomdpRoot> roots;
  const Belief prior = UniformBelief(M);
  for (int x = 0; x < X; ++x)
    for (int z = 0; z < Z; ++z) {
      const auto l = model.PlanningLikelihoods(x, z);
      double pz = 0;
      for (int h = 0; h < M; ++h) pz += prior[h] * l[h];
      if (pz < options.min_root_probability) continue;
      VANTAGE_ASSIGN_OR_RETURN(Belief post, BayesUpdate(prior, l));
      roots.push_back({ActiveBelief(x, post), pz / X});
    }
  VANTAGE_ASSIGN_OR_RETURN(PomdpSolution sol, SolvePomdp(pomdp, roots, so, solver_limits));
  ActivePomdpPolicy out;
  out.policy = std::move(sol.policy);
  out.num_views = X;
  out.num_hypotheses = M;
  out.lower_bound = sol.lower;
  out.upper_bound = sol.upper;
  out.history = std::move(sol.history);
  out.solve_seconds = sol.elapsed_s;
  out.solve_backups = sol.num_backups;
  out.stop = sol.stop;
  return out;
}

Status CheckPolicyFits(const PomdpPolicy& policy, const PomdpModel& pomdp) {
  if (policy.alpha_vectors.empty()) return InvalidArgument("the policy has no alpha vectors");
  for (std::size_t k = 0; k < policy.alpha_vectors.size(); ++k) {
    const AlphaVector& a = policy.alpha_vectors[k];
    if (static_cast<int>(a.values.size()) != pomdp.num_states)
      return InvalidArgument("policy vector " + std::to_string(k) + " has " + std::to_string(a.values.size()) +
                             " values; the model has " + std::to_string(pomdp.num_states) + " states");
    if (a.action < 0 || a.action >= pomdp.num_actions)
      return InvalidArgument("policy vector " + std::to_string(k) + " has action " + std::to_string(a.action) +
                             "; the model has " + std::to_string(pomdp.num_actions) + " actions (0.." +
                             std::to_string(pomdp.num_actions - 1) + ")");
  }
  return Status::Ok();
}

Status SaveActivePolicy(const ActivePomdpPolicy& policy, const std::string& path) {
  return WritePolicyFile(policy.policy, path, "vantage-active");
}

Result<ActivePomdpPolicy> LoadActivePolicy(const ObservationModel& model, const std::string& path,
                                           const ActivePomdpOptions& options) {
  VANTAGE_ASSIGN_OR_RETURN(PomdpModel pomdp, BuildActivePomdp(model, options));
  auto read = ReadPolicyFile(path, pomdp.num_states);
  if (!read.ok()) return Status(read.status().code(), "policy '" + path + "': " + read.status().message());
  const Status fits = CheckPolicyFits(*read, pomdp);
  if (!fits.ok())
    return InvalidArgument("policy '" + path + "' does not fit the model of " +
                           std::to_string(model.hypotheses().size()) + " hypotheses x " +
                           std::to_string(model.views().size()) + " viewpoints: " + fits.message());
  ActivePomdpPolicy out;
  out.policy = std::move(read).value();
  out.num_views = model.views().size();
  out.num_hypotheses = model.hypotheses().size();
  return out;
}

namespace {
class NonMyopicPolicy final : public ViewPolicy {
 public:
  NonMyopicPolicy(const ObservationModel& m, const ActivePomdpPolicy& p) : model_(m), policy_(p) {}
  PolicyKind kind() const override { return PolicyKind::kNonMyopic; }
  PolicyAction Next(const PolicyInput& in, RandomEngine&) const override {
    const int X = policy_.num_views, M = policy_.num_hypotheses;
    std::vector<bool> allowed(X + M, true);
    for (int x = 0; x < X; ++x) allowed[x] = !(*in.visited)[x];
    // Deciding is terminal, so its value is exact: −min_d λ E[j_D(d, ·)].
    // Moves are valued by their best alpha vector (a lower bound). Pruning
    // keeps vectors that are best somewhere, not best among the allowed
    // actions, so the decision is compared explicitly.
    double decide_cost = 0;
    const int decision = model_.hypotheses().BestDecision(*in.belief, &decide_cost);
    std::fill(allowed.begin() + X, allowed.end(), false);
    const PomdpBelief b = ActiveBelief(in.view, *in.belief);
    const int a = policy_.policy.BestAction(b, allowed);
    if (a < 0) return {true, -1, decision};
    double move_value = -std::numeric_limits<double>::infinity();
    for (const auto& alpha : policy_.policy.alpha_vectors)
      if (alpha.action == a) move_value = std::max(move_value, b.Dot(alpha.values));
    if (-decide_cost >= move_value) return {true, -1, decision};
    return {false, a, -1};
  }

 private:
  const ObservationModel& model_;
  const ActivePomdpPolicy& policy_;
};
}  // namespace

std::unique_ptr<ViewPolicy> MakeNonMyopicPolicy(const ObservationModel& model, const ActivePomdpPolicy& policy) {
  return std::make_unique<NonMyopicPolicy>(model, policy);
}

}  // namespace vantage
