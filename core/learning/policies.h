#pragma once
// Greedy control policies of sec. 6.3.1 and the episodes that compare them.
//  - expert:    the action whose cell has the largest one-step expected
//               information gain over the consistent pose set (the expert of
//               sec. 6.3 maximises the single-step decision utility);
//  - heuristic: m_greedy, u = argmax_{l in U} n(z, l) — the largest value of
//               the feature map (the pose-averaged inverse distance transform,
//               features.h) at the cell the action uncovers;
//  - learned:   m_w(z) = argmax_u w^T n(z, u) (eq. 6.1), w from max_margin.h;
//  - random:    a uniformly random valid action.
// Ties go to the lowest action index, except the expert's (below).

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/random.h"
#include "core/common/status.h"
#include "core/learning/features.h"
#include "core/learning/grid_world.h"

namespace vantage::learning {

// Expected information gain, in bits, of uncovering `cell` under the uniform
// belief over the n consistent poses, of which k cover the cell:
//   IG = H(P) - E_o H(P | o) = log2 n - (k/n) log2 k - ((n-k)/n) log2 (n-k),
// o in {target, empty} (the outcome is determined by the pose, so this is
// also the binary entropy of k/n). 0 for a cell that is not covered.
double InformationGain(const GridState& state, Cell cell);

struct PolicyInput {
  const GridState* state = nullptr;
  const FeatureMap* map = nullptr;         // of *state
  const std::vector<int>* valid = nullptr; // state->ValidActions(), non-empty
};

enum class PolicyKind { kExpert, kHeuristic, kLearned, kRandom };
const char* PolicyKindName(PolicyKind kind);  // "expert", "heuristic", "learned", "random"

class GreedyPolicy {
 public:
  virtual ~GreedyPolicy() = default;
  virtual PolicyKind kind() const = 0;
  // One of *input.valid. Thread-safe (const); randomness only from `rng`.
  virtual int Choose(const PolicyInput& input, RandomEngine& rng) const = 0;
};

// Expert tie-break: when gains are equal within kGainTieBits (e.g. all zero,
// far from every candidate), the larger inverse distance transform value
// (moving toward the candidates), then the lowest action index.
inline constexpr double kGainTieBits = 1e-12;
// The expert's choice and every valid action's gain (same order as valid).
int ExpertChoice(const PolicyInput& input, std::vector<double>* gains = nullptr);

std::unique_ptr<GreedyPolicy> MakeExpertPolicy();
std::unique_ptr<GreedyPolicy> MakeHeuristicPolicy();
std::unique_ptr<GreedyPolicy> MakeRandomPolicy();
// INVALID_ARGUMENT when w's length differs from the extractor's. The
// extractor must outlive the policy.
Result<std::unique_ptr<GreedyPolicy>> MakeLearnedPolicy(const FeatureExtractor& extractor, Eigen::VectorXd w);

// --- Episodes ---------------------------------------------------------------

struct EpisodeResult {
  bool success = false;      // converged to one pose within the step limit
  int actions = 0;           // uncoverings (the measure of Table 6.1)
  int walk_steps = 0;        // cells walked when boxed in (not actions)
  int final_candidates = 0;  // size of the pose set at the end
  std::vector<int> chosen;   // action per step
  std::vector<Cell> agents;  // agent location after each step
  std::vector<int> candidates_after;  // pose-set size after each step
};

// Called before each step with the state, its feature map, the valid actions
// and the policy's choice (e.g. to record expert labels for DAgger).
using StepObserver =
    std::function<void(const GridState& state, const FeatureMap& map, const std::vector<int>& valid, int chosen)>;

// Runs `policy` from `start` until the pose set has one pose (success) or the
// step limit is reached. `seed` drives the policy's randomness. INVALID_ARGUMENT
// for a bad pose or start; INTERNAL if the belief ever drops the true pose.
Result<EpisodeResult> RunEpisode(const GridWorld& world, const FeatureExtractor& extractor, const GreedyPolicy& policy,
                                 int truth_pose, Cell start, std::uint64_t seed, const StepObserver& observer = {});

}  // namespace vantage::learning
