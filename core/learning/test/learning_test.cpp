// The grid world of sec. 6.3.1, its features, the max-margin learner of
// eq. 6.2 and the greedy policies, against hand computations and invariants.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

#include "core/common/random.h"
#include "core/learning/features.h"
#include "core/learning/grid_world.h"
#include "core/learning/max_margin.h"
#include "core/learning/policies.h"
#include "core/learning/training.h"
#include "core/learning/weights_io.h"

namespace vantage::learning {
namespace {

double BinaryEntropy(double q) { return q <= 0 || q >= 1 ? 0.0 : -q * std::log2(q) - (1 - q) * std::log2(1 - q); }

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "learning_test_" + std::to_string(::getpid()) + "_" + name;
}

GridWorld DefaultWorld() {
  auto w = GridWorld::Create(GridWorldConfig{});
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

// A 3 x 3 H under a `cols` x 3 clutter block at (1, 1), one floor cell of
// margin around it: cols = 3 gives 2 hidden poses, cols = 4 gives 4.
GridWorld SmallWorld(int cols) {
  GridWorldConfig c;
  c.width = cols + 2;
  c.height = 5;
  c.shape = {3, 3};
  c.occluded = {1, 1, cols, 3};
  auto w = GridWorld::Create(c);
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  return std::move(w).value();
}

int HiddenIndex(const GridWorld& w, Pose p) {
  auto i = w.PoseIndex(p);
  EXPECT_TRUE(i.ok()) << i.status().ToString();
  return i.ok() ? *i : -1;
}

// --- Grid world ---------------------------------------------------------------

TEST(GridWorld, CatalogueOfDistinctFootprints) {
  const GridWorld w = DefaultWorld();
  // A 3 x 5 H is symmetric under a half turn: 2 distinct orientations,
  // 18 x 16 upright and 16 x 18 lying positions in the 20 x 20 grid.
  EXPECT_EQ(w.num_poses(), 18 * 16 + 16 * 18);
  // Under the 10 x 10 clutter: 8 x 6 + 6 x 8.
  EXPECT_EQ(static_cast<int>(w.hidden_poses().size()), 96);
  EXPECT_EQ(static_cast<int>(HShape{}.Cells().size()), 11);
  for (int p = 0; p < w.num_poses(); ++p) EXPECT_EQ(w.footprint(p).size(), 11u);
  EXPECT_FALSE(w.PoseIndex({0, 0, 2}).ok());  // repeats rotation 0
  EXPECT_TRUE(w.PoseIndex({0, 0, 1}).ok());
  // Starts: the 44 floor cells of the ring around the clutter.
  EXPECT_EQ(w.start_cells().size(), 44u);
}

TEST(GridWorld, RejectsBadConfigAndInput) {
  GridWorldConfig c;
  c.shape.width = 2;
  EXPECT_EQ(GridWorld::Create(c).status().code(), StatusCode::kInvalidArgument);
  c = {};
  c.occluded = {15, 15, 10, 10};
  EXPECT_EQ(GridWorld::Create(c).status().code(), StatusCode::kInvalidArgument);
  c = {};
  c.occluded = {0, 0, 20, 20};
  EXPECT_EQ(GridWorld::Create(c).status().code(), StatusCode::kInvalidArgument);
  c = {};
  c.max_actions = 0;
  EXPECT_EQ(GridWorld::Create(c).status().code(), StatusCode::kInvalidArgument);

  const GridWorld w = DefaultWorld();
  EXPECT_FALSE(GridState::Create(w, w.hidden_poses()[0], {7, 7}).ok());  // a covered cell
  EXPECT_FALSE(GridState::Create(w, 0, {0, 0}).ok());                   // pose 0 is not hidden
  auto s = GridState::Create(w, w.hidden_poses()[0], {4, 4});
  ASSERT_TRUE(s.ok());
  // From (4, 4) only NE, towards (5, 5), is covered.
  EXPECT_EQ(s->ValidActions(), std::vector<int>{1});
  EXPECT_EQ(s->Step(0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s->Step(9).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s->actions(), 0);
}

// Each candidate, checked from scratch: covers no empty cell and every target cell.
bool ConsistentFromScratch(const GridState& s, int pose) {
  const GridWorld& w = s.world();
  std::vector<bool> covers(static_cast<size_t>(w.num_cells()), false);
  for (int i : w.footprint(pose)) covers[static_cast<size_t>(i)] = true;
  for (int i = 0; i < w.num_cells(); ++i) {
    if (s.cell(i) == CellState::kEmpty && covers[static_cast<size_t>(i)]) return false;
    if (s.cell(i) == CellState::kTarget && !covers[static_cast<size_t>(i)]) return false;
  }
  return true;
}

TEST(GridWorld, BeliefNeverDropsTheTruePoseOverRandomEpisodes) {
  const GridWorld w = DefaultWorld();
  const auto& hidden = w.hidden_poses();
  int episodes = 0, steps = 0;
  for (int e = 0; e < 60; ++e) {
    RandomEngine rng = MakeEngine(42, static_cast<std::uint64_t>(e));
    const int truth = hidden[std::uniform_int_distribution<size_t>(0, hidden.size() - 1)(rng)];
    const Cell start = w.start_cells()[std::uniform_int_distribution<size_t>(0, w.start_cells().size() - 1)(rng)];
    auto st = GridState::Create(w, truth, start);
    ASSERT_TRUE(st.ok());
    GridState s = std::move(st).value();
    while (!s.Converged() && !s.AtStepLimit()) {
      const std::vector<int> valid = s.ValidActions();
      ASSERT_FALSE(valid.empty()) << "boxed in before convergence";  // the walk rule keeps an action open
      const int a = valid[std::uniform_int_distribution<size_t>(0, valid.size() - 1)(rng)];
      const Cell target = s.Target(a);
      ASSERT_TRUE(s.Step(a).ok());
      ++steps;
      EXPECT_NE(s.cell(target), CellState::kCovered);
      const auto& cand = s.candidates();
      ASSERT_NE(std::find(cand.begin(), cand.end(), truth), cand.end()) << "episode " << e;
      for (int p : cand) ASSERT_TRUE(ConsistentFromScratch(s, p));
    }
    // The pruned set is exactly the consistent subset of the hidden poses.
    int consistent = 0;
    for (int p : hidden) consistent += ConsistentFromScratch(s, p);
    EXPECT_EQ(consistent, static_cast<int>(s.candidates().size()));
    if (s.Converged()) {
      EXPECT_EQ(s.candidates().front(), truth);
    }
    ++episodes;
  }
  EXPECT_EQ(episodes, 60);
  EXPECT_GT(steps, 60);
}

TEST(GridWorld, BoxedInAgentWalksToTheFrontier) {
  const GridWorld w = DefaultWorld();
  // The true H far from the clutter's corner (5, 5): the corner cells are empty.
  auto st = GridState::Create(w, HiddenIndex(w, {10, 10, 0}), {4, 6});
  ASSERT_TRUE(st.ok());
  GridState s = std::move(st).value();
  for (int a : {0 /* E to (5, 6) */, 7 /* SE to (6, 5) */, 2 /* N to (6, 6) */}) {
    auto out = s.Step(a);
    ASSERT_TRUE(out.ok());
    EXPECT_FALSE(out->target);
    EXPECT_EQ(out->walk_steps, 0);
  }
  // SW into the corner (5, 5): its covered neighbours are all cleared, so
  // the agent walks one cell, to (6, 5) (first in breadth-first order).
  auto out = s.Step(5);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->walk_steps, 1);
  EXPECT_EQ(s.agent(), (Cell{6, 5}));
  EXPECT_EQ(s.walk_steps(), 1);
  EXPECT_EQ(s.actions(), 4);
  EXPECT_FALSE(s.ValidActions().empty());
}

TEST(GridWorld, ConvergesOnTheTruePose) {
  const GridWorld w = SmallWorld(3);
  auto st = GridState::Create(w, HiddenIndex(w, {1, 1, 0}), {0, 0});
  ASSERT_TRUE(st.ok());
  GridState s = std::move(st).value();
  ASSERT_TRUE(s.Step(1).ok());  // NE: (1, 1), a corner both poses cover
  EXPECT_EQ(s.cell(Cell{1, 1}), CellState::kTarget);
  EXPECT_EQ(s.candidates().size(), 2u);
  EXPECT_EQ(s.agent(), (Cell{1, 1}));
  ASSERT_TRUE(s.Step(2).ok());  // N: (1, 2), only the upright H covers it
  EXPECT_TRUE(s.Converged());
  EXPECT_EQ(s.candidates().front(), HiddenIndex(w, {1, 1, 0}));
  EXPECT_EQ(s.Step(0).status().code(), StatusCode::kFailedPrecondition);
}

// --- Information gain -----------------------------------------------------------

TEST(InformationGain, TwoPoseAnalyticCase) {
  // Upright H (columns 0 and 2, centre) and lying H (rows 0 and 2, centre).
  const GridWorld w = SmallWorld(3);
  ASSERT_EQ(w.hidden_poses().size(), 2u);
  auto st = GridState::Create(w, HiddenIndex(w, {1, 1, 0}), {0, 2});
  ASSERT_TRUE(st.ok());
  const GridState& s = *st;
  EXPECT_NEAR(InformationGain(s, {1, 2}), 1.0, 1e-12);  // left middle: upright only
  EXPECT_NEAR(InformationGain(s, {2, 1}), 1.0, 1e-12);  // bottom middle: lying only
  EXPECT_NEAR(InformationGain(s, {1, 1}), 0.0, 1e-12);  // corner: both
  EXPECT_NEAR(InformationGain(s, {2, 2}), 0.0, 1e-12);  // centre: both
  EXPECT_NEAR(InformationGain(s, {0, 0}), 0.0, 1e-12);  // floor: not covered
  // From (0, 2) the valid cells are (1, 2), (1, 3), (1, 1): the expert takes E.
  const FeatureExtractor fx = *FeatureExtractor::Create(w, {});
  const FeatureMap map = fx.Map(s);
  const std::vector<int> valid = s.ValidActions();
  std::vector<double> gains;
  EXPECT_EQ(valid, (std::vector<int>{0, 1, 7}));  // E (1, 2), NE (1, 3), SE (1, 1)
  EXPECT_EQ(ExpertChoice({&s, &map, &valid}, &gains), 0);
  ASSERT_EQ(gains.size(), 3u);
  EXPECT_NEAR(gains[0], 1.0, 1e-12);
  EXPECT_NEAR(gains[1], 0.0, 1e-12);
  EXPECT_NEAR(gains[2], 0.0, 1e-12);
}

TEST(InformationGain, FourPoseAnalyticCase) {
  // Clutter 4 x 3: upright and lying H at x = 1 and x = 2 (4 poses).
  const GridWorld w = SmallWorld(4);
  ASSERT_EQ(w.hidden_poses().size(), 4u);
  auto st = GridState::Create(w, HiddenIndex(w, {1, 1, 0}), {0, 2});
  ASSERT_TRUE(st.ok());
  GridState s = std::move(st).value();
  // Local (0, 1): only the upright H at x = 1 covers it: k/n = 1/4.
  EXPECT_NEAR(InformationGain(s, {1, 2}), BinaryEntropy(0.25), 1e-12);
  EXPECT_NEAR(InformationGain(s, {1, 2}), 0.8112781244591328, 1e-12);
  // Local (0, 0): the upright and the lying H at x = 1: 2/4, one bit.
  EXPECT_NEAR(InformationGain(s, {1, 1}), 1.0, 1e-12);
  // Local (1, 1): all but the lying H at x = 2: 3/4.
  EXPECT_NEAR(InformationGain(s, {2, 2}), BinaryEntropy(0.75), 1e-12);
  // The general formula equals the entropy drop: uncover (1, 1), the true
  // pose covers it, 2 poses remain: log2 4 - log2 2 = 1 bit realised.
  ASSERT_TRUE(s.Step(7).ok());  // SE from (0, 2): (1, 1)
  EXPECT_EQ(s.candidates().size(), 2u);
}

// --- Features --------------------------------------------------------------------

TEST(Features, MapInvariants) {
  const GridWorld w = DefaultWorld();
  const FeatureOptions opt;
  EXPECT_EQ(opt.Length(), 3 * 25 + 11);
  auto fx = FeatureExtractor::Create(w, opt);
  ASSERT_TRUE(fx.ok());
  auto st = GridState::Create(w, w.hidden_poses()[17], w.start_cells()[3]);
  ASSERT_TRUE(st.ok());
  const FeatureMap m = fx->Map(*st);
  // Σ_c coverage(c) = mean footprint size on covered cells = 11 before any action.
  double total = 0;
  for (double v : m.coverage) total += v;
  EXPECT_NEAR(total, 11.0, 1e-9);
  for (int i = 0; i < w.num_cells(); ++i) {
    EXPECT_GE(m.idt[i], m.coverage[i] - 1e-12);  // idt_p = 1 wherever p covers the cell
    EXPECT_LE(m.idt[i], 1.0 + 1e-12);
    EXPECT_GT(m.idt[i], 0.0);
  }
  // Hat basis: a partition of unity that interpolates linearly.
  for (double x : {0.0, 0.05, 0.33, 0.5, 0.99, 1.0}) {
    double sum = 0, first = 0;
    for (int j = 0; j < 11; ++j) sum += HatBasis(x, j, 11), first += j * 0.1 * HatBasis(x, j, 11);
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_NEAR(first, x, 1e-12);
  }
  FeatureOptions bad;
  bad.centre_knots = 1;
  EXPECT_FALSE(FeatureExtractor::Create(w, bad).ok());
}

TEST(Policies, HeuristicTakesTheLargestFeatureValue) {
  const GridWorld w = DefaultWorld();
  const FeatureExtractor fx = *FeatureExtractor::Create(w, {});
  auto st = GridState::Create(w, w.hidden_poses()[5], {4, 9});
  ASSERT_TRUE(st.ok());
  const FeatureMap m = fx.Map(*st);
  const std::vector<int> valid = st->ValidActions();
  ASSERT_EQ(valid.size(), 3u);
  RandomEngine rng = MakeEngine(1);
  const int a = MakeHeuristicPolicy()->Choose({&*st, &m, &valid}, rng);
  for (int b : valid) EXPECT_GE(m.idt[w.Index(st->Target(a))], m.idt[w.Index(st->Target(b))]);
}

// --- Max-margin learner ----------------------------------------------------------

// Separable toy problem: random features, the expert is the argmax of a
// hidden w* by a margin of at least kGap.
std::vector<Demonstration> ToyProblem(int n, int actions, int dims, std::uint64_t seed) {
  constexpr double kGap = 0.2;
  RandomEngine rng = MakeEngine(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd w_star(dims);
  for (int d = 0; d < dims; ++d) w_star(d) = g(rng);
  w_star.normalize();
  std::vector<Demonstration> demos;
  while (static_cast<int>(demos.size()) < n) {
    Demonstration d;
    d.features.resize(actions, dims);
    for (int a = 0; a < actions; ++a)
      for (int k = 0; k < dims; ++k) d.features(a, k) = g(rng);
    const Eigen::VectorXd s = d.features * w_star;
    Eigen::Index best;
    s.maxCoeff(&best);
    double second = -1e300;
    for (Eigen::Index a = 0; a < s.size(); ++a)
      if (a != best) second = std::max(second, s(a));
    if (s(best) - second < kGap) continue;  // keep a positive margin
    d.expert = static_cast<int>(best);
    d.loss = Eigen::VectorXd::Ones(actions);
    d.loss(best) = 0;
    demos.push_back(std::move(d));
  }
  return demos;
}

TEST(MaxMargin, SeparatesALinearlySeparableToyProblem) {
  const std::vector<Demonstration> demos = ToyProblem(200, 5, 6, 7);
  MaxMarginOptions opt;
  opt.alpha = 1000;  // nearly hard margin
  opt.epochs = 200;
  TrainingStats stats;
  auto w = TrainMaxMargin(demos, opt, &stats);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  double min_margin = 1e300;
  for (const Demonstration& d : demos) {
    const Eigen::VectorXd s = d.features * *w;
    for (Eigen::Index a = 0; a < s.size(); ++a)
      if (a != d.expert) min_margin = std::min(min_margin, s(d.expert) - s(a));
  }
  EXPECT_GT(min_margin, 0.0) << "some example is ranked wrong";
  const RankingStats r = EvaluateRanking(demos, *w);
  EXPECT_EQ(r.correct, 200);
  EXPECT_DOUBLE_EQ(r.accuracy, 1.0);
  EXPECT_NEAR(r.min_margin, min_margin, 1e-12);
  // Every example clears the unit margin of the 0/1 loss (measured: min
  // margin 11, hinge 0 — the subgradient method with a tiny λ stops at a
  // separating w larger than the minimum-norm one), and J(w) < J(0) = 1.
  EXPECT_GT(r.min_margin, 1.0);
  EXPECT_LT(r.mean_hinge, 1e-9);
  EXPECT_LT(stats.objective, 1.0);
  EXPECT_LE(stats.objective, stats.epoch_objective.front() + 1e-9);
}

TEST(MaxMargin, SameSeedSameWeights) {
  const std::vector<Demonstration> demos = ToyProblem(80, 4, 5, 3);
  MaxMarginOptions opt;
  opt.epochs = 10;
  const auto a = TrainMaxMargin(demos, opt), b = TrainMaxMargin(demos, opt);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);  // bit for bit
  opt.seed = 2;
  const auto c = TrainMaxMargin(demos, opt);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(*a, *c);  // the order of the steps depends on the seed
}

TEST(MaxMargin, RejectsBadInput) {
  EXPECT_EQ(TrainMaxMargin({}, {}).status().code(), StatusCode::kInvalidArgument);
  std::vector<Demonstration> demos = ToyProblem(4, 3, 2, 1);
  demos[2].expert = 3;
  EXPECT_EQ(TrainMaxMargin(demos, {}).status().code(), StatusCode::kInvalidArgument);
  demos = ToyProblem(4, 3, 2, 1);
  demos[1].features.conservativeResize(3, 3);
  EXPECT_EQ(TrainMaxMargin(demos, {}).status().code(), StatusCode::kInvalidArgument);
  demos = ToyProblem(4, 3, 2, 1);
  demos[0].loss(demos[0].expert) = 0.5;
  EXPECT_EQ(TrainMaxMargin(demos, {}).status().code(), StatusCode::kInvalidArgument);
  MaxMarginOptions bad;
  bad.alpha = 0;
  EXPECT_EQ(TrainMaxMargin(ToyProblem(4, 3, 2, 1), bad).status().code(), StatusCode::kInvalidArgument);
}

// --- Learning from the expert ----------------------------------------------------

TrainingOptions SmallTraining() {
  TrainingOptions t;
  t.starts_per_pose = 4;
  t.dagger_iterations = 1;
  t.dagger_starts_per_pose = 2;
  return t;
}

std::vector<int> TrainPoses(const GridWorld& w, int n) {
  std::vector<int> poses;
  for (int i = 0; i < n; ++i) poses.push_back(w.hidden_poses()[static_cast<size_t>(i * 7 % w.hidden_poses().size())]);
  return poses;
}

TEST(Learning, ReproducesTheExpertOnItsDemonstrations) {
  const GridWorld w = DefaultWorld();
  const FeatureExtractor fx = *FeatureExtractor::Create(w, {});
  auto tr = TrainLearnedPolicy(w, fx, TrainPoses(w, 12), SmallTraining());
  ASSERT_TRUE(tr.ok()) << tr.status().ToString();
  ASSERT_EQ(tr->rounds.size(), 2u);
  // Measured: 673 of 694 = 0.970 with these options (the bench's 40 poses
  // and 2 DAgger rounds: 0.965); 20 of the 21 misses tie the expert's gain
  // exactly and differ only in the expert's tie-break.
  const RankingStats r = EvaluateRanking(tr->library, tr->weights);
  EXPECT_GT(r.demonstrations, 200);
  EXPECT_GE(r.accuracy, 0.90) << r.correct << " of " << r.demonstrations;
  // The learned policy converges on every training episode it is run on.
  auto policy = MakeLearnedPolicy(fx, tr->weights);
  ASSERT_TRUE(policy.ok());
  for (int pose : TrainPoses(w, 12)) {
    auto ep = RunEpisode(w, fx, **policy, pose, StartFor(w, 9, 77, pose, 0), 0);
    ASSERT_TRUE(ep.ok()) << ep.status().ToString();
    EXPECT_TRUE(ep->success);
    EXPECT_EQ(ep->actions, static_cast<int>(ep->chosen.size()));
  }
}

TEST(Learning, SameSeedSameWeights) {
  const GridWorld w = DefaultWorld();
  const FeatureExtractor fx = *FeatureExtractor::Create(w, {});
  const auto a = TrainLearnedPolicy(w, fx, TrainPoses(w, 5), SmallTraining());
  const auto b = TrainLearnedPolicy(w, fx, TrainPoses(w, 5), SmallTraining());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->weights, b->weights);
  EXPECT_EQ(a->library.size(), b->library.size());
}

TEST(Learning, LearnedPolicyRejectsWrongLength) {
  const GridWorld w = DefaultWorld();
  const FeatureExtractor fx = *FeatureExtractor::Create(w, {});
  EXPECT_EQ(MakeLearnedPolicy(fx, Eigen::VectorXd::Zero(5)).status().code(), StatusCode::kInvalidArgument);
}

// --- Weight files ----------------------------------------------------------------

TEST(WeightsIo, RoundTrip) {
  const FeatureOptions opt;
  Eigen::VectorXd w(opt.Length());
  for (int i = 0; i < w.size(); ++i) w(i) = std::sin(i) * 1e3 + 1e-9 * i;
  const std::string path = TempPath("round_trip.bin");
  ASSERT_TRUE(SaveWeights(path, w, SpecOf(opt)).ok());
  auto back = LoadWeights(path, SpecOf(opt));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(*back, w);
  std::remove(path.c_str());
}

TEST(WeightsIo, RejectsOtherFeatureVersionLengthOrOptions) {
  const FeatureOptions opt;
  const Eigen::VectorXd w = Eigen::VectorXd::Ones(opt.Length());
  const std::string path = TempPath("version.bin");

  FeatureSpec other = SpecOf(opt);
  other.version = kFeatureVersion + 1;
  ASSERT_TRUE(SaveWeights(path, w, other).ok());
  auto r = LoadWeights(path, SpecOf(opt));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("feature version " + std::to_string(kFeatureVersion + 1)), std::string::npos)
      << r.status().message();

  FeatureOptions smaller;
  smaller.patch_radius = 1;
  ASSERT_TRUE(SaveWeights(path, Eigen::VectorXd::Ones(smaller.Length()), SpecOf(smaller)).ok());
  r = LoadWeights(path, SpecOf(opt));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("feature length " + std::to_string(smaller.Length())), std::string::npos)
      << r.status().message();

  // Same version and length but other options: forge the fingerprint.
  FeatureSpec forged = SpecOf(opt);
  forged.fingerprint ^= 1;
  ASSERT_TRUE(SaveWeights(path, w, forged).ok());
  r = LoadWeights(path, SpecOf(opt));
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("other feature options"), std::string::npos);

  EXPECT_EQ(SaveWeights(path, Eigen::VectorXd::Ones(3), SpecOf(opt)).code(), StatusCode::kInvalidArgument);
  std::remove(path.c_str());
}

TEST(WeightsIo, RejectsMissingCorruptAndTruncatedFiles) {
  const FeatureOptions opt;
  EXPECT_EQ(LoadWeights(TempPath("missing.bin"), SpecOf(opt)).status().code(), StatusCode::kNotFound);
  const std::string path = TempPath("corrupt.bin");
  {
    std::ofstream f(path, std::ios::binary);
    f << "not a weights file at all";
  }
  EXPECT_EQ(LoadWeights(path, SpecOf(opt)).status().code(), StatusCode::kDataLoss);
  // A good file cut short, and one with a flipped weight byte.
  ASSERT_TRUE(SaveWeights(path, Eigen::VectorXd::Ones(opt.Length()), SpecOf(opt)).ok());
  std::string bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size() - 20));
  }
  EXPECT_EQ(LoadWeights(path, SpecOf(opt)).status().code(), StatusCode::kDataLoss);
  bytes[bytes.size() - 30] ^= 0x40;
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  auto r = LoadWeights(path, SpecOf(opt));
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("checksum"), std::string::npos) << r.status().message();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace vantage::learning
