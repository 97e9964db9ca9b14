// bench/learning: Table 6.1 of the dissertation (sec. 6.3.1). A learned
// greedy policy (eq. 6.1, weights from the max-margin problem of eq. 6.2 on
// expert demonstrations) against the greedy heuristic, in the 2D grid world
// with a fully occluded H. Trains on expert rollouts (plus DAgger rounds) from
// training poses, then evaluates on held-out target poses (never seen in
// training) x agent starts: actions to convergence (mean and sample standard
// deviation over successful trials), success counts, the per-pose table, and
// the expert and a random policy for reference.
//
// --validation-trials N also evaluates on the training poses from fresh starts
// (what the options were tuned on); --no-held-out skips the held-out
// evaluation. See docs/learned-policies.md.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/common/random.h"
#include "core/learning/features.h"
#include "core/learning/grid_world.h"
#include "core/learning/policies.h"
#include "core/learning/training.h"
#include "core/learning/weights_io.h"

using namespace vantage;
using namespace vantage::learning;
using nlohmann::json;

namespace {

constexpr std::uint64_t kSplitStream = 1;     // which hidden poses are held out / trained on
constexpr std::uint64_t kEvalStream = 3000;   // agent starts of the held-out evaluation
constexpr std::uint64_t kValidStream = 4000;  // agent starts of the validation on training poses
constexpr std::uint64_t kPolicySeedStream = 5000;

template <typename T>
T OrDie(Result<T> r, const char* what) {
  if (!r.ok()) {
    std::fprintf(stderr, "bench_learning: %s: %s\n", what, r.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(r).value();
}

struct Summary {
  int trials = 0;
  int successes = 0;
  double mean = 0;
  double sd = 0;  // sample standard deviation (n - 1)
};

Summary Summarise(const std::vector<int>& actions, const std::vector<bool>& success) {
  Summary s;
  s.trials = static_cast<int>(actions.size());
  std::vector<double> ok;
  for (size_t i = 0; i < actions.size(); ++i)
    if (success[i]) ok.push_back(actions[i]);
  s.successes = static_cast<int>(ok.size());
  if (ok.empty()) return s;
  s.mean = std::accumulate(ok.begin(), ok.end(), 0.0) / static_cast<double>(ok.size());
  double ss = 0;
  for (double v : ok) ss += (v - s.mean) * (v - s.mean);
  s.sd = ok.size() > 1 ? std::sqrt(ss / static_cast<double>(ok.size() - 1)) : 0.0;
  return s;
}

json SummaryJson(const Summary& s) {
  return {{"trials", s.trials}, {"successes", s.successes}, {"mean_actions", s.mean}, {"sd_actions", s.sd}};
}

struct PolicyRun {
  std::string name;
  const GreedyPolicy* policy = nullptr;
  std::vector<std::vector<int>> actions;    // [pose][trial]
  std::vector<std::vector<bool>> success;   // [pose][trial]
  std::vector<std::vector<int>> walks;      // [pose][trial]
};

// Runs every policy on poses x trials from the same starts.
void Evaluate(const GridWorld& world, const FeatureExtractor& fx, const std::vector<int>& poses, int trials,
              std::uint64_t seed, std::uint64_t stream, std::vector<PolicyRun>& runs) {
  for (PolicyRun& run : runs) {
    run.actions.assign(poses.size(), {});
    run.success.assign(poses.size(), {});
    run.walks.assign(poses.size(), {});
  }
  for (size_t j = 0; j < poses.size(); ++j)
    for (int t = 0; t < trials; ++t) {
      const Cell start = StartFor(world, seed, stream, poses[j], t);
      for (PolicyRun& run : runs) {
        const std::uint64_t policy_seed = DeriveSeed(seed, kPolicySeedStream + j * 1024 + static_cast<std::uint64_t>(t));
        const EpisodeResult ep = OrDie(RunEpisode(world, fx, *run.policy, poses[j], start, policy_seed), "episode");
        run.actions[j].push_back(ep.actions);
        run.success[j].push_back(ep.success);
        run.walks[j].push_back(ep.walk_steps);
      }
    }
}

Summary Overall(const PolicyRun& run) {
  std::vector<int> a;
  std::vector<bool> s;
  for (size_t j = 0; j < run.actions.size(); ++j) {
    a.insert(a.end(), run.actions[j].begin(), run.actions[j].end());
    s.insert(s.end(), run.success[j].begin(), run.success[j].end());
  }
  return Summarise(a, s);
}

void PrintTable(const char* title, const std::vector<PolicyRun>& runs, size_t num_poses) {
  std::printf("\n%s: mean actions to convergence over successful trials (successes)\n", title);
  std::printf("%-10s", "pose");
  for (size_t j = 0; j < num_poses; ++j) std::printf(" %8zu", j + 1);
  std::printf(" | %14s %7s\n", "mean +- sd", "success");
  for (const PolicyRun& run : runs) {
    std::printf("%-10s", run.name.c_str());
    for (size_t j = 0; j < num_poses; ++j) {
      const Summary s = Summarise(run.actions[j], run.success[j]);
      char cell[32];
      if (s.successes == 0)
        std::snprintf(cell, sizeof cell, "-(0)");
      else if (s.successes == s.trials)
        std::snprintf(cell, sizeof cell, "%.1f", s.mean);
      else
        std::snprintf(cell, sizeof cell, "%.1f(%d)", s.mean, s.successes);
      std::printf(" %8s", cell);
    }
    const Summary all = Overall(run);
    std::printf(" | %6.2f +- %5.2f %3d/%d\n", all.mean, all.sd, all.successes, all.trials);
  }
}

json RunsJson(const std::vector<PolicyRun>& runs) {
  json out = json::object();
  for (const PolicyRun& run : runs) {
    json per_pose = json::array();
    for (size_t j = 0; j < run.actions.size(); ++j)
      per_pose.push_back({{"summary", SummaryJson(Summarise(run.actions[j], run.success[j]))},
                          {"actions", run.actions[j]},
                          {"success", run.success[j]},
                          {"walk_steps", run.walks[j]}});
    out[run.name] = {{"overall", SummaryJson(Overall(run))}, {"per_pose", per_pose}};
  }
  return out;
}

// One episode, step by step, for bench/learning/plot_learning.py.
json EpisodeTrace(const GridWorld& world, const FeatureExtractor& fx, const GreedyPolicy& policy, int pose,
                  Cell start, std::uint64_t seed) {
  json steps = json::array();
  const StepObserver observe = [&](const GridState& s, const FeatureMap& m, const std::vector<int>&, int chosen) {
    json candidate_cells = json::array();
    for (int i = 0; i < world.num_cells(); ++i)
      if (m.coverage[static_cast<size_t>(i)] > 0) candidate_cells.push_back(i);
    std::vector<int> cells(s.cells().size());
    for (size_t i = 0; i < cells.size(); ++i) cells[i] = static_cast<int>(s.cells()[i]);
    steps.push_back({{"agent", {s.agent().x, s.agent().y}},
                     {"action", chosen},
                     {"uncovers", {s.Target(chosen).x, s.Target(chosen).y}},
                     {"candidates", s.candidates().size()},
                     {"candidate_cells", candidate_cells},
                     {"cells", cells}});
  };
  const EpisodeResult ep = OrDie(RunEpisode(world, fx, policy, pose, start, seed, observe), "trace episode");
  // The final state, replayed.
  GridState s = OrDie(GridState::Create(world, pose, start), "trace state");
  for (int a : ep.chosen) OrDie(s.Step(a), "trace replay");
  std::vector<int> cells(s.cells().size());
  for (size_t i = 0; i < cells.size(); ++i) cells[i] = static_cast<int>(s.cells()[i]);
  return {{"policy", PolicyKindName(policy.kind())},
          {"width", world.width()},
          {"height", world.height()},
          {"truth", world.footprint(pose)},
          {"truth_pose", PoseName(world.pose(pose))},
          {"start", {start.x, start.y}},
          {"success", ep.success},
          {"actions", ep.actions},
          {"steps", steps},
          {"final", {{"agent", {s.agent().x, s.agent().y}}, {"cells", cells}, {"candidates", s.candidates().size()}}}};
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t seed = 1;
  std::string json_path, weights_out, weights_in;
  int train_poses = 40, eval_poses = 10, trials = 10, validation_trials = 0;
  bool no_held_out = false;
  GridWorldConfig grid;
  FeatureOptions features;
  TrainingOptions training;

  CLI::App app{"bench_learning: Table 6.1 (dissertation sec. 6.3.1), learned greedy policy vs greedy heuristic "
               "in the 2D grid world with a fully occluded H."};
  app.add_option("--seed", seed, "Seed of the pose split, agent starts and policies")->capture_default_str();
  app.add_option("--json", json_path, "Write the results as JSON to FILE");
  app.add_option("--train-poses", train_poses, "Training target poses (disjoint from the held-out ones)")
      ->capture_default_str();
  app.add_option("--eval-poses", eval_poses, "Held-out target poses (dissertation: 10)")->capture_default_str();
  app.add_option("--trials", trials, "Agent starts per held-out pose (dissertation: 10)")->capture_default_str();
  app.add_option("--validation-trials", validation_trials,
                 "Also evaluate on the training poses from this many fresh starts each (for tuning)")
      ->capture_default_str();
  app.add_flag("--no-held-out", no_held_out, "Skip the held-out evaluation (tuning runs)");
  app.add_option("--starts-per-pose", training.starts_per_pose, "Expert rollouts per training pose")
      ->capture_default_str();
  app.add_option("--dagger", training.dagger_iterations, "DAgger rounds after the expert rollouts (0 = off)")
      ->capture_default_str();
  app.add_option("--dagger-starts", training.dagger_starts_per_pose, "Learned rollouts per training pose per round")
      ->capture_default_str();
  app.add_option("--alpha", training.learner.alpha, "Soft-margin weight α of eq. 6.2")->capture_default_str();
  app.add_option("--epochs", training.learner.epochs, "Subgradient epochs")->capture_default_str();
  app.add_option("--loss-floor", training.loss.floor, "Δ of a non-expert action that ties the expert's gain")
      ->capture_default_str();
  app.add_option("--patch-radius", features.patch_radius, "Template patch radius r ((2r+1)^2 cells)")
      ->capture_default_str();
  app.add_option("--centre-knots", features.centre_knots, "Hat basis knots on the centre coverage (0 = off)")
      ->capture_default_str();
  app.add_option("--max-actions", grid.max_actions, "Step limit per episode")->capture_default_str();
  app.add_option("--weights-out", weights_out, "Save the learned weights to FILE");
  app.add_option("--weights-in", weights_in, "Load weights from FILE instead of training");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  training.seed = seed;
  training.learner.seed = seed;

  const GridWorld world = OrDie(GridWorld::Create(grid), "grid world");
  const FeatureExtractor fx = OrDie(FeatureExtractor::Create(world, features), "features");
  // The split: shuffle the hidden poses; the first eval_poses are held out.
  std::vector<int> hidden = world.hidden_poses();
  RandomEngine split = MakeEngine(seed, kSplitStream);
  std::shuffle(hidden.begin(), hidden.end(), split);
  if (eval_poses <= 0 || train_poses <= 0 || trials <= 0 ||
      static_cast<size_t>(eval_poses + train_poses) > hidden.size()) {
    std::fprintf(stderr, "bench_learning: need 0 < eval + train poses <= %zu hidden poses\n", hidden.size());
    return 1;
  }
  const std::vector<int> held_out(hidden.begin(), hidden.begin() + eval_poses);
  const std::vector<int> train(hidden.begin() + eval_poses, hidden.begin() + eval_poses + train_poses);
  std::printf("grid %dx%d, clutter %dx%d at (%d, %d), H %dx%d: %d distinct poses, %d hidden under the clutter; "
              "%zu start cells; step limit %d\n",
              grid.width, grid.height, grid.occluded.width, grid.occluded.height, grid.occluded.x, grid.occluded.y,
              grid.shape.width, grid.shape.height, world.num_poses(), static_cast<int>(hidden.size()),
              world.start_cells().size(), grid.max_actions);
  std::printf("features: %d (patch radius %d, %d centre knots, version %u); held-out poses %d, training poses %d\n",
              fx.length(), features.patch_radius, features.centre_knots, kFeatureVersion, eval_poses, train_poses);

  json out;
  out["bench"] = "learning";
  out["machine"] = bench::Machine();
  out["config"] = {{"seed", seed},
                   {"grid", {grid.width, grid.height}},
                   {"occluded", {grid.occluded.x, grid.occluded.y, grid.occluded.width, grid.occluded.height}},
                   {"h_shape", {grid.shape.width, grid.shape.height}},
                   {"max_actions", grid.max_actions},
                   {"distinct_poses", world.num_poses()},
                   {"hidden_poses", hidden.size()},
                   {"feature_version", kFeatureVersion},
                   {"feature_length", fx.length()},
                   {"patch_radius", features.patch_radius},
                   {"centre_knots", features.centre_knots},
                   {"train_poses", train_poses},
                   {"starts_per_pose", training.starts_per_pose},
                   {"dagger_rounds", training.dagger_iterations},
                   {"dagger_starts_per_pose", training.dagger_starts_per_pose},
                   {"alpha", training.learner.alpha},
                   {"epochs", training.learner.epochs},
                   {"loss_floor", training.loss.floor},
                   {"eval_poses", eval_poses},
                   {"trials", trials}};

  Eigen::VectorXd weights;
  const double t_train = bench::NowSeconds();
  if (!weights_in.empty()) {
    weights = OrDie(LoadWeights(weights_in, SpecOf(features)), "loading weights");
    std::printf("loaded %s\n", weights_in.c_str());
  } else {
    std::printf("training on %d poses x %d expert starts, %d DAgger rounds x %d starts ...\n", train_poses,
                training.starts_per_pose, training.dagger_iterations, training.dagger_starts_per_pose);
    std::fflush(stdout);
    const TrainingResult tr = OrDie(
        TrainLearnedPolicy(world, fx, train, training, [](const std::string& line) {
          std::printf("  %s\n", line.c_str());
          std::fflush(stdout);
        }),
        "training");
    weights = tr.weights;
    json rounds = json::array();
    for (const RoundReport& r : tr.rounds)
      rounds.push_back({{"round", r.round},
                        {"rollouts", r.rollouts},
                        {"rollout_successes", r.rollout_successes},
                        {"rollout_mean_actions", r.rollout_mean_actions},
                        {"demonstrations", r.demonstrations},
                        {"training_accuracy", r.ranking.accuracy},
                        {"training_mean_hinge", r.ranking.mean_hinge},
                        {"objective", r.objective},
                        {"seconds", r.seconds}});
    out["training"] = {{"rounds", rounds}};
  }
  const double train_seconds = bench::NowSeconds() - t_train;
  out["training_seconds"] = train_seconds;
  std::printf("training time %.2f s\n", train_seconds);
  if (!weights_out.empty()) {
    const Status s = SaveWeights(weights_out, weights, SpecOf(features));
    if (!s.ok()) return std::fprintf(stderr, "bench_learning: %s\n", s.ToString().c_str()), 1;
    std::printf("wrote %s\n", weights_out.c_str());
  }

  const auto learned = OrDie(MakeLearnedPolicy(fx, weights), "learned policy");
  const auto heuristic = MakeHeuristicPolicy();
  const auto expert = MakeExpertPolicy();
  const auto random = MakeRandomPolicy();
  const auto make_runs = [&] {
    return std::vector<PolicyRun>{{"learned", learned.get(), {}, {}, {}},
                                  {"heuristic", heuristic.get(), {}, {}, {}},
                                  {"expert", expert.get(), {}, {}, {}},
                                  {"random", random.get(), {}, {}, {}}};
  };

  if (validation_trials > 0) {
    std::printf("validation on the %d training poses x %d fresh starts ...\n", train_poses, validation_trials);
    std::fflush(stdout);
    std::vector<PolicyRun> runs = make_runs();
    Evaluate(world, fx, train, validation_trials, seed, kValidStream, runs);
    std::printf("validation (training poses, fresh starts):\n");
    for (const PolicyRun& run : runs) {
      const Summary s = Overall(run);
      std::printf("  %-10s %6.2f +- %5.2f  (%d/%d converged)\n", run.name.c_str(), s.mean, s.sd, s.successes, s.trials);
    }
    json v = json::object();
    for (const PolicyRun& run : runs) v[run.name] = SummaryJson(Overall(run));
    out["validation"] = v;
  }

  if (!no_held_out) {
    std::printf("evaluating on %d held-out poses x %d starts ...\n", eval_poses, trials);
    std::fflush(stdout);
    const double t_eval = bench::NowSeconds();
    std::vector<PolicyRun> runs = make_runs();
    Evaluate(world, fx, held_out, trials, seed, kEvalStream, runs);
    std::printf("held-out poses:");
    json poses = json::array();
    for (size_t j = 0; j < held_out.size(); ++j) {
      std::printf(" %zu=%s", j + 1, PoseName(world.pose(held_out[j])).c_str());
      poses.push_back(PoseName(world.pose(held_out[j])));
    }
    std::printf("\n");
    PrintTable("held-out evaluation (Table 6.1)", runs, held_out.size());
    std::printf("evaluation time %.2f s\n", bench::NowSeconds() - t_eval);
    out["held_out_poses"] = poses;
    out["evaluation"] = RunsJson(runs);
    out["dissertation"] = {{"learned", {{"mean", 9.73}, {"sd", 2.29}}},
                           {"heuristic", {{"mean", 13.58}, {"sd", 8.34}}},
                           {"learned_per_pose", {12.3, 8.4, 8.1, 10.1, 7.1, 8.3, 7.1, 10.1, 12.6, 13.2}},
                           {"heuristic_per_pose", {25.6, 9.3, 8, 6.4, 7.8, 13.8, 8.3, 7.1, 28.5, 21}}};
    const Cell start = StartFor(world, seed, kEvalStream, held_out.front(), 0);
    out["episodes"] = {EpisodeTrace(world, fx, *learned, held_out.front(), start, 0),
                       EpisodeTrace(world, fx, *heuristic, held_out.front(), start, 0)};
  }

  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(1) << "\n";
    if (!f) return std::fprintf(stderr, "bench_learning: cannot write %s\n", json_path.c_str()), 1;
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
