#pragma once
// Learning the greedy policy from demonstrations (sec. 6.3): build the
// library {(z_i, u_i)} from expert rollouts on training poses, solve the
// max-margin problem (max_margin.h), and optionally aggregate data DAgger
// style (Ross & Bagnell 2010; Ross et al. 2011): roll out the learned policy,
// label the states it visits with the expert, add them, retrain.
//
// The loss Δ_i(u) of the structured margin (our choice; the dissertation's
// eq. 6.2 has a unit margin for every non-expert action):
//   Δ_i(u) = floor + (1 - floor) (IG_i* - IG_i(u)) / IG_i*   for u != u_i,
// the expert's normalised regret in information gain with a floor, so a
// near-tie costs little and a useless action costs the full unit margin; when
// every action gains nothing (IG_i* = 0) Δ_i(u) = floor. Δ_i(u_i) = 0.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/common/status.h"
#include "core/learning/features.h"
#include "core/learning/grid_world.h"
#include "core/learning/max_margin.h"
#include "core/learning/policies.h"

namespace vantage::learning {

struct LossOptions {
  double floor = 0.25;  // Δ of a non-expert action whose gain ties the expert's
  Status Validate() const;
};
// Δ_i(u) for a non-expert action (see above).
double ActionLoss(double expert_gain, double gain, const LossOptions& options);

// The demonstration for one state: features of every valid action, the
// expert's row, and Δ per row.
Demonstration MakeDemonstration(const FeatureExtractor& extractor, const GridState& state, const FeatureMap& map,
                                const std::vector<int>& valid, const LossOptions& loss);

struct TrainingOptions {
  int starts_per_pose = 6;       // expert rollouts per training pose
  int dagger_iterations = 2;     // extra rounds of learned rollouts labelled by the expert (0 = plain imitation)
  int dagger_starts_per_pose = 6;
  LossOptions loss;
  MaxMarginOptions learner;
  std::uint64_t seed = 1;        // starts of every rollout; the learner's own seed is learner.seed
  Status Validate() const;
};

struct RoundReport {
  int round = 0;                 // 0: expert rollouts; r >= 1: DAgger round r
  int demonstrations = 0;        // in the aggregated library after this round
  RankingStats ranking;          // of the weights trained in this round, on that library
  double rollout_mean_actions = 0;   // of this round's rollouts (expert in round 0, learned after)
  int rollout_successes = 0;
  int rollouts = 0;
  double objective = 0;
  double seconds = 0;            // wall time of the round (rollouts + training)
};

struct TrainingResult {
  Eigen::VectorXd weights;       // of the last round
  std::vector<RoundReport> rounds;
  std::vector<Demonstration> library;
};

using ProgressFn = std::function<void(const std::string& line)>;

// Training poses are catalogue indices of hidden poses. Deterministic for
// options.seed and options.learner.seed.
Result<TrainingResult> TrainLearnedPolicy(const GridWorld& world, const FeatureExtractor& extractor,
                                          const std::vector<int>& train_poses, const TrainingOptions& options,
                                          const ProgressFn& progress = {});

// Start cell number `trial` for a pose: a seeded draw from world.start_cells()
// (stream (stream_base, pose, trial)), so every policy sees the same starts.
Cell StartFor(const GridWorld& world, std::uint64_t seed, std::uint64_t stream_base, int pose, int trial);

}  // namespace vantage::learning
