#include "core/active/policies.h"

#include <algorithm>
#include <limits>

namespace vantage {
namespace {

bool ReachedStop(const Belief& b, const StoppingRule& stop) {
  return *std::max_element(b.begin(), b.end()) >= stop.stop_probability;
}

PolicyAction DecideMostProbable(const Belief& b) { return {true, -1, MostProbable(b)}; }

bool AnyUnvisited(const std::vector<bool>& visited) {
  return std::find(visited.begin(), visited.end(), false) != visited.end();
}

class StaticPolicy final : public ViewPolicy {
 public:
  explicit StaticPolicy(const ObservationModel& m) : model_(m) {}
  PolicyKind kind() const override { return PolicyKind::kStatic; }
  PolicyAction Next(const PolicyInput& in, RandomEngine&) const override { return DecideNow(model_, *in.belief); }

 private:
  const ObservationModel& model_;
};

class RandomPolicy final : public ViewPolicy {
 public:
  RandomPolicy(const ObservationModel& m, StoppingRule s, double tie) : model_(m), stop_(s), tie_(tie) {}
  PolicyKind kind() const override { return PolicyKind::kRandom; }
  PolicyAction Next(const PolicyInput& in, RandomEngine& rng) const override {
    const auto& visited = *in.visited;
    if (ReachedStop(*in.belief, stop_)) return DecideMostProbable(*in.belief);
    if (!AnyUnvisited(visited)) return DecideNow(model_, *in.belief);
    const PlanningViews& views = model_.views();
    double nearest = std::numeric_limits<double>::infinity();
    for (int v = 0; v < views.size(); ++v)
      if (!visited[v]) nearest = std::min(nearest, views.PathLength(in.view, v));
    std::vector<int> ring;
    for (int v = 0; v < views.size(); ++v)
      if (!visited[v] && views.PathLength(in.view, v) <= tie_ * nearest + 1e-12) ring.push_back(v);
    std::uniform_int_distribution<size_t> pick(0, ring.size() - 1);
    return {false, ring[pick(rng)], -1};
  }

 private:
  const ObservationModel& model_;
  StoppingRule stop_;
  double tie_;
};

class GreedyMiPolicy final : public ViewPolicy {
 public:
  GreedyMiPolicy(const ObservationModel& m, StoppingRule s) : model_(m), stop_(s) {}
  PolicyKind kind() const override { return PolicyKind::kGreedyMi; }
  PolicyAction Next(const PolicyInput& in, RandomEngine&) const override {
    const auto& visited = *in.visited;
    if (ReachedStop(*in.belief, stop_)) return DecideMostProbable(*in.belief);
    if (!AnyUnvisited(visited)) return DecideNow(model_, *in.belief);
    const PlanningViews& views = model_.views();
    int best = -1;
    double best_score = -std::numeric_limits<double>::infinity();
    for (int v = 0; v < views.size(); ++v) {
      if (visited[v]) continue;
      const double score = MutualInformation(*in.belief, model_.PlanningTable(v)) / views.MoveCost(in.view, v);
      if (score > best_score) best_score = score, best = v;
    }
    return {false, best, -1};
  }

 private:
  const ObservationModel& model_;
  StoppingRule stop_;
};

}  // namespace

const char* PolicyKindName(PolicyKind kind) {
  switch (kind) {
    case PolicyKind::kStatic: return "static";
    case PolicyKind::kRandom: return "random";
    case PolicyKind::kGreedyMi: return "greedy-mi";
    case PolicyKind::kNonMyopic: return "non-myopic";
  }
  return "?";
}

Result<PolicyKind> ParsePolicyKind(const std::string& name) {
  for (PolicyKind k : {PolicyKind::kStatic, PolicyKind::kRandom, PolicyKind::kGreedyMi, PolicyKind::kNonMyopic})
    if (name == PolicyKindName(k)) return k;
  return InvalidArgument("unknown policy '" + name + "' (static, random, greedy-mi, non-myopic)");
}

PolicyAction DecideNow(const ObservationModel& model, const Belief& belief) {
  return {true, -1, model.hypotheses().BestDecision(belief)};
}

std::unique_ptr<ViewPolicy> MakeStaticPolicy(const ObservationModel& model) {
  return std::make_unique<StaticPolicy>(model);
}
std::unique_ptr<ViewPolicy> MakeRandomPolicy(const ObservationModel& model, StoppingRule stop, double tie_factor) {
  return std::make_unique<RandomPolicy>(model, stop, tie_factor);
}
std::unique_ptr<ViewPolicy> MakeGreedyMiPolicy(const ObservationModel& model, StoppingRule stop) {
  return std::make_unique<GreedyMiPolicy>(model, stop);
}

Result<Episode> RunEpisode(const ObservationModel& model, const ViewPolicy& policy, int start_view,
                           const MeasureFn& measure, int truth, RandomEngine& rng, const Belief& prior) {
  const PlanningViews& views = model.views();
  const int n_hyp = model.hypotheses().size();
  if (start_view < 0 || start_view >= views.size())
    return InvalidArgument("episode: start view " + std::to_string(start_view) + " is not a planning viewpoint");
  Belief belief = prior.empty() ? UniformBelief(n_hyp) : prior;
  VANTAGE_RETURN_IF_ERROR(ValidateBelief(belief));
  if (static_cast<int>(belief.size()) != n_hyp) return InvalidArgument("episode: prior size does not match hypotheses");
  std::vector<bool> visited(views.size(), false);
  Episode ep;
  int view = start_view;
  for (;;) {
    VANTAGE_ASSIGN_OR_RETURN(Measurement m, measure(view));
    VANTAGE_ASSIGN_OR_RETURN(belief, BayesUpdate(belief, m.likelihood));
    visited[view] = true;
    ep.measurement_cost += views.options().measurement_cost;
    ep.steps.push_back({view, m.z, m.psi, belief});
    const PolicyInput in{view, &belief, &visited, static_cast<int>(ep.steps.size())};
    const PolicyAction a = policy.Next(in, rng);
    if (a.decide) {
      ep.decision = a.hypothesis;
      break;
    }
    if (a.view < 0 || a.view >= views.size() || visited[a.view])
      return Internal(std::string("episode: policy ") + PolicyKindName(policy.kind()) + " chose view " +
                      std::to_string(a.view) + " (visited or out of range)");
    ep.movement_cost += views.PathLength(view, a.view);
    view = a.view;
  }
  if (truth >= 0) ep.decision_cost = model.hypotheses().DecisionCost(ep.decision, truth);
  return ep;
}

}  // namespace vantage
