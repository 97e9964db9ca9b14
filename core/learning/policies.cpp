#include "core/learning/policies.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vantage::learning {
namespace {

double XLog2X(double x) { return x > 0 ? x * std::log2(x) : 0.0; }

double IdtAt(const PolicyInput& in, int action) {
  const Cell c = in.state->Target(action);
  return in.map->idt[static_cast<size_t>(in.state->world().Index(c))];
}

class ExpertPolicy final : public GreedyPolicy {
 public:
  PolicyKind kind() const override { return PolicyKind::kExpert; }
  int Choose(const PolicyInput& in, RandomEngine&) const override { return ExpertChoice(in); }
};

// m_greedy of sec. 6.3.1: the largest feature value at the uncovered cell.
class HeuristicPolicy final : public GreedyPolicy {
 public:
  PolicyKind kind() const override { return PolicyKind::kHeuristic; }
  int Choose(const PolicyInput& in, RandomEngine&) const override {
    int best = in.valid->front();
    double best_value = -std::numeric_limits<double>::infinity();
    for (int a : *in.valid)
      if (const double v = IdtAt(in, a); v > best_value) best_value = v, best = a;
    return best;
  }
};

class RandomPolicy final : public GreedyPolicy {
 public:
  PolicyKind kind() const override { return PolicyKind::kRandom; }
  int Choose(const PolicyInput& in, RandomEngine& rng) const override {
    std::uniform_int_distribution<size_t> pick(0, in.valid->size() - 1);
    return (*in.valid)[pick(rng)];
  }
};

// m_w of eq. 6.1.
class LearnedPolicy final : public GreedyPolicy {
 public:
  LearnedPolicy(const FeatureExtractor& fx, Eigen::VectorXd w) : fx_(fx), w_(std::move(w)) {}
  PolicyKind kind() const override { return PolicyKind::kLearned; }
  int Choose(const PolicyInput& in, RandomEngine&) const override {
    const Eigen::VectorXd scores = fx_.ActionMatrix(*in.map, *in.state, *in.valid) * w_;
    Eigen::Index best = 0;
    for (Eigen::Index i = 1; i < scores.size(); ++i)
      if (scores(i) > scores(best)) best = i;
    return (*in.valid)[static_cast<size_t>(best)];
  }

 private:
  const FeatureExtractor& fx_;
  Eigen::VectorXd w_;
};

}  // namespace

double InformationGain(const GridState& state, Cell cell) {
  const GridWorld& world = state.world();
  if (!world.InGrid(cell) || state.cell(cell) != CellState::kCovered) return 0.0;
  const int index = world.Index(cell);
  const auto& cand = state.candidates();
  const double n = static_cast<double>(cand.size());
  if (n <= 1) return 0.0;
  double k = 0;
  for (int p : cand) {
    const auto& fp = world.footprint(p);
    if (std::find(fp.begin(), fp.end(), index) != fp.end()) k += 1;
  }
  // log2 n - (k/n) log2 k - ((n-k)/n) log2 (n-k)
  return std::log2(n) - (XLog2X(k) + XLog2X(n - k)) / n;
}

int ExpertChoice(const PolicyInput& in, std::vector<double>* gains) {
  int best = in.valid->front();
  double best_gain = -1.0, best_idt = -1.0;
  if (gains) gains->clear();
  for (int a : *in.valid) {
    const double g = InformationGain(*in.state, in.state->Target(a));
    const double idt = IdtAt(in, a);
    if (gains) gains->push_back(g);
    const bool better = g > best_gain + kGainTieBits || (std::abs(g - best_gain) <= kGainTieBits && idt > best_idt);
    if (better) best = a, best_gain = std::max(g, best_gain), best_idt = idt;
  }
  return best;
}

const char* PolicyKindName(PolicyKind kind) {
  switch (kind) {
    case PolicyKind::kExpert: return "expert";
    case PolicyKind::kHeuristic: return "heuristic";
    case PolicyKind::kLearned: return "learned";
    case PolicyKind::kRandom: return "random";
  }
  return "?";
}

std::unique_ptr<GreedyPolicy> MakeExpertPolicy() { return std::make_unique<ExpertPolicy>(); }
std::unique_ptr<GreedyPolicy> MakeHeuristicPolicy() { return std::make_unique<HeuristicPolicy>(); }
std::unique_ptr<GreedyPolicy> MakeRandomPolicy() { return std::make_unique<RandomPolicy>(); }

Result<std::unique_ptr<GreedyPolicy>> MakeLearnedPolicy(const FeatureExtractor& extractor, Eigen::VectorXd w) {
  if (w.size() != extractor.length())
    return InvalidArgument("learned policy: " + std::to_string(w.size()) + " weights for " +
                           std::to_string(extractor.length()) + " features");
  if (!w.allFinite()) return InvalidArgument("learned policy: weights must be finite");
  return std::unique_ptr<GreedyPolicy>(std::make_unique<LearnedPolicy>(extractor, std::move(w)));
}

Result<EpisodeResult> RunEpisode(const GridWorld& world, const FeatureExtractor& extractor, const GreedyPolicy& policy,
                                 int truth_pose, Cell start, std::uint64_t seed, const StepObserver& observer) {
  VANTAGE_ASSIGN_OR_RETURN(GridState state, GridState::Create(world, truth_pose, start));
  RandomEngine rng = MakeEngine(seed);
  EpisodeResult out;
  while (!state.Converged() && !state.AtStepLimit()) {
    const std::vector<int> valid = state.ValidActions();
    if (valid.empty()) return Internal("episode: no valid action before convergence");
    const FeatureMap map = extractor.Map(state);
    const PolicyInput input{&state, &map, &valid};
    const int action = policy.Choose(input, rng);
    if (observer) observer(state, map, valid, action);
    VANTAGE_ASSIGN_OR_RETURN(StepOutcome step, state.Step(action));
    (void)step;
    const auto& cand = state.candidates();
    if (std::find(cand.begin(), cand.end(), truth_pose) == cand.end())
      return Internal("episode: the pose set dropped the true pose");
    out.chosen.push_back(action);
    out.agents.push_back(state.agent());
    out.candidates_after.push_back(static_cast<int>(cand.size()));
  }
  out.success = state.Converged();
  out.actions = state.actions();
  out.walk_steps = state.walk_steps();
  out.final_candidates = static_cast<int>(state.candidates().size());
  return out;
}

}  // namespace vantage::learning
