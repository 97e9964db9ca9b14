#include "core/learning/training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/common/random.h"

namespace vantage::learning {
namespace {

// Seed streams, so expert rollouts, DAgger rounds and evaluation never share starts.
constexpr std::uint64_t kExpertStream = 1000;
constexpr std::uint64_t kDaggerStream = 2000;  // + round
// Stream of start `trial` for `pose`: base * kStreamsPerBase + pose * kTrialsPerPose + trial
// (distinct for up to kTrialsPerPose trials and kStreamsPerBase / kTrialsPerPose poses).
constexpr std::uint64_t kTrialsPerPose = 1u << 10;
constexpr std::uint64_t kStreamsPerBase = 1u << 20;

double Seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

Status LossOptions::Validate() const {
  if (!(floor >= 0 && floor <= 1)) return InvalidArgument("loss: floor must be in [0, 1]");
  return Status::Ok();
}

double ActionLoss(double expert_gain, double gain, const LossOptions& options) {
  if (!(expert_gain > kGainTieBits)) return options.floor;
  const double regret = std::clamp((expert_gain - gain) / expert_gain, 0.0, 1.0);
  return options.floor + (1.0 - options.floor) * regret;
}

Status TrainingOptions::Validate() const {
  if (starts_per_pose <= 0) return InvalidArgument("training: starts_per_pose must be > 0");
  if (dagger_iterations < 0) return InvalidArgument("training: dagger_iterations must be >= 0");
  if (dagger_iterations > 0 && dagger_starts_per_pose <= 0)
    return InvalidArgument("training: dagger_starts_per_pose must be > 0");
  VANTAGE_RETURN_IF_ERROR(loss.Validate());
  return learner.Validate();
}

Demonstration MakeDemonstration(const FeatureExtractor& extractor, const GridState& state, const FeatureMap& map,
                                const std::vector<int>& valid, const LossOptions& loss) {
  std::vector<double> gains;
  const PolicyInput input{&state, &map, &valid};
  const int expert = ExpertChoice(input, &gains);
  Demonstration d;
  d.features = extractor.ActionMatrix(map, state, valid);
  d.loss.resize(static_cast<Eigen::Index>(valid.size()));
  const double best_gain = *std::max_element(gains.begin(), gains.end());
  for (size_t r = 0; r < valid.size(); ++r) {
    if (valid[r] == expert) {
      d.expert = static_cast<int>(r);
      d.loss(static_cast<Eigen::Index>(r)) = 0.0;
    } else {
      d.loss(static_cast<Eigen::Index>(r)) = ActionLoss(best_gain, gains[r], loss);
    }
  }
  return d;
}

Cell StartFor(const GridWorld& world, std::uint64_t seed, std::uint64_t stream_base, int pose, int trial) {
  RandomEngine rng = MakeEngine(seed, stream_base * kStreamsPerBase + static_cast<std::uint64_t>(pose) * kTrialsPerPose +
                                          static_cast<std::uint64_t>(trial));
  const auto& starts = world.start_cells();
  std::uniform_int_distribution<size_t> pick(0, starts.size() - 1);
  return starts[pick(rng)];
}

Result<TrainingResult> TrainLearnedPolicy(const GridWorld& world, const FeatureExtractor& extractor,
                                          const std::vector<int>& train_poses, const TrainingOptions& options,
                                          const ProgressFn& progress) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (train_poses.empty()) return InvalidArgument("training: no training poses");
  TrainingResult result;
  const auto expert = MakeExpertPolicy();

  for (int round = 0; round <= options.dagger_iterations; ++round) {
    const double t0 = Seconds();
    RoundReport report;
    report.round = round;
    std::unique_ptr<GreedyPolicy> learned;
    if (round > 0) {
      VANTAGE_ASSIGN_OR_RETURN(learned, MakeLearnedPolicy(extractor, result.weights));
    }
    const GreedyPolicy& roller = round == 0 ? *expert : *learned;
    const int starts = round == 0 ? options.starts_per_pose : options.dagger_starts_per_pose;
    const std::uint64_t stream = round == 0 ? kExpertStream : kDaggerStream + static_cast<std::uint64_t>(round);
    // Every visited state is labelled by the expert (in round 0 the rollout
    // is the expert's own, so the label is its choice there).
    const StepObserver record = [&](const GridState& s, const FeatureMap& m, const std::vector<int>& valid, int) {
      result.library.push_back(MakeDemonstration(extractor, s, m, valid, options.loss));
    };
    double actions = 0;
    for (int pose : train_poses)
      for (int trial = 0; trial < starts; ++trial) {
        const Cell start = StartFor(world, options.seed, stream, pose, trial);
        VANTAGE_ASSIGN_OR_RETURN(EpisodeResult ep,
                                 RunEpisode(world, extractor, roller, pose, start,
                                            DeriveSeed(options.seed, stream + static_cast<std::uint64_t>(trial)), record));
        ++report.rollouts;
        if (ep.success) ++report.rollout_successes, actions += ep.actions;
      }
    report.rollout_mean_actions = report.rollout_successes ? actions / report.rollout_successes : 0.0;
    TrainingStats stats;
    VANTAGE_ASSIGN_OR_RETURN(result.weights, TrainMaxMargin(result.library, options.learner, &stats));
    report.demonstrations = static_cast<int>(result.library.size());
    report.ranking = EvaluateRanking(result.library, result.weights);
    report.objective = stats.objective;
    report.seconds = Seconds() - t0;
    result.rounds.push_back(report);
    if (progress) {
      char line[256];
      std::snprintf(line, sizeof line,
                    "round %d (%s rollouts): %d/%d converged, mean %.2f actions; library %d demos, "
                    "training accuracy %.3f, objective %.4f, %.1f s",
                    round, round == 0 ? "expert" : "learned", report.rollout_successes, report.rollouts,
                    report.rollout_mean_actions, report.demonstrations, report.ranking.accuracy, report.objective,
                    report.seconds);
      progress(line);
    }
  }
  return result;
}

}  // namespace vantage::learning
