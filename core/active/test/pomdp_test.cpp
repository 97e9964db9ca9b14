#include "core/active/pomdp.h"
#include "core/active/pomdp_io.h"
#include "core/active/pomdp_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/common/random.h"

namespace vantage {
namespace {

// Bounds are exact up to the solver's rounding; this is how far a bound may
// cross the true value.
constexpr double kBoundSlack = 1e-6;

using Rows = std::vector<std::vector<std::vector<SparseEntry>>>;

PomdpModel EmptyModel(int S, int A, int Z, double discount) {
  PomdpModel m;
  m.num_states = S;
  m.num_actions = A;
  m.num_observations = Z;
  m.discount = discount;
  m.transition.assign(A, std::vector<std::vector<SparseEntry>>(S));
  m.observation.assign(A, std::vector<std::vector<SparseEntry>>(S));
  m.reward.assign(A, std::vector<double>(S, 0.0));
  m.initial_belief.assign(S, 1.0 / S);
  return m;
}

// Kaelbling, Littman & Cassandra (1998): listen −1 (accuracy 0.85), the
// tiger's door −100, the other +10; opening resets the tiger uniformly.
PomdpModel Tiger() {
  PomdpModel m = EmptyModel(2, 3, 2, 0.95);
  m.state_names = {"tiger-left", "tiger-right"};
  m.action_names = {"listen", "open-left", "open-right"};
  m.observation_names = {"tiger-left", "tiger-right"};
  for (int s = 0; s < 2; ++s) {
    m.transition[0][s] = {{s, 1.0}};
    m.observation[0][s] = {{0, s == 0 ? 0.85 : 0.15}, {1, s == 0 ? 0.15 : 0.85}};
    for (int a = 1; a < 3; ++a) {
      m.transition[a][s] = {{0, 0.5}, {1, 0.5}};
      m.observation[a][s] = {{0, 0.5}, {1, 0.5}};
    }
  }
  m.reward[0] = {-1.0, -1.0};
  m.reward[1] = {-100.0, 10.0};
  m.reward[2] = {10.0, -100.0};
  return m;
}

// The well-known tiger.95.POMDP text (matrix forms, names and wildcards).
const char kTigerText[] = R"(# The tiger problem (Kaelbling, Littman & Cassandra 1998)
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: tiger-left tiger-right

T: listen
identity

T: open-left
uniform

T: open-right
uniform

O: listen
0.85 0.15
0.15 0.85

O: open-left
uniform

O: open-right
uniform

R: listen : * : * : * -1

R: open-left : tiger-left : * : * -100

R: open-left : tiger-right : * : * 10

R: open-right : tiger-left : * : * 10

R: open-right : tiger-right : * : * -100
)";

// Exact value iteration for a two-state POMDP: alpha vectors are lines over
// b = P(state 1) in [0, 1], pruned to their exact upper envelope.
using Line = std::pair<double, double>;  // (α(0), α(1))

std::vector<Line> UpperEnvelope(std::vector<Line> lines) {
  // value(b) = α0 + b (α1 − α0): sort by slope, keep the highest intercept per slope.
  std::sort(lines.begin(), lines.end(), [](const Line& x, const Line& y) {
    const double sx = x.second - x.first, sy = y.second - y.first;
    return sx != sy ? sx < sy : x.first > y.first;
  });
  std::vector<Line> hull;
  auto cross = [](const Line& l1, const Line& l2) {  // b where they are equal
    return (l1.first - l2.first) / ((l2.second - l2.first) - (l1.second - l1.first));
  };
  for (const Line& l : lines) {
    if (!hull.empty() && (hull.back().second - hull.back().first) == (l.second - l.first)) continue;
    while (hull.size() >= 2 && cross(hull[hull.size() - 2], l) <= cross(hull[hull.size() - 2], hull.back()))
      hull.pop_back();
    hull.push_back(l);
  }
  // Keep the lines that are the maximum on a part of [0, 1].
  std::vector<Line> out;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const double from = i == 0 ? -1e300 : cross(hull[i - 1], hull[i]);
    const double to = i + 1 == hull.size() ? 1e300 : cross(hull[i], hull[i + 1]);
    if (from < 1.0 && to > 0.0) out.push_back(hull[i]);
  }
  return out;
}

std::vector<Line> ExactValueIteration(const PomdpModel& m, int horizon) {
  std::vector<Line> gamma = {{0.0, 0.0}};
  for (int h = 0; h < horizon; ++h) {
    std::vector<Line> next;
    for (int a = 0; a < m.num_actions; ++a) {
      std::vector<Line> sum = {{m.reward[a][0], m.reward[a][1]}};
      for (int z = 0; z < m.num_observations; ++z) {
        // g(s) = γ Σ_s' T(s,a,s') O(a,s',z) α(s') for each α.
        std::vector<Line> projected;
        for (const Line& alpha : gamma) {
          double g[2] = {0.0, 0.0};
          for (int s = 0; s < 2; ++s)
            for (const SparseEntry& t : m.transition[a][s])
              for (const SparseEntry& o : m.observation[a][t.index])
                if (o.index == z) g[s] += m.discount * t.p * o.p * (t.index == 0 ? alpha.first : alpha.second);
          projected.push_back({g[0], g[1]});
        }
        std::vector<Line> cross_sum;
        for (const Line& x : sum)
          for (const Line& y : projected) cross_sum.push_back({x.first + y.first, x.second + y.second});
        sum = UpperEnvelope(cross_sum);
      }
      next.insert(next.end(), sum.begin(), sum.end());
    }
    gamma = UpperEnvelope(next);
  }
  return gamma;
}

double EnvelopeValue(const std::vector<Line>& lines, double b1) {
  double best = -1e300;
  for (const Line& l : lines) best = std::max(best, (1.0 - b1) * l.first + b1 * l.second);
  return best;
}

PomdpBelief TwoState(double b1) {
  PomdpBelief b;
  if (b1 < 1.0) b.entries.push_back({0, 1.0 - b1});
  if (b1 > 0.0) b.entries.push_back({1, b1});
  return b;
}

// Two hypotheses and a terminal state: `sense` costs 1 and reports the
// hypothesis with accuracy 0.9; `declare-h` ends the episode with +10 if right,
// −10 if wrong. γ = 0.9. By hand: sensing at b = 0.9 is worth at most
// −1 + 0.9·10 = 8 = the value of declaring, and strictly less because V < 10
// after a wrong reading, so V(0.9) = V(0.1) = 8; at b = 0.5 declaring is worth
// 0 and sensing −1 + 0.9·8 = 6.2, so V(0.5) = 6.2.
PomdpModel SensingModel() {
  PomdpModel m = EmptyModel(3, 3, 3, 0.9);  // states h0 h1 done; actions sense d0 d1; obs z0 z1 none
  m.state_names = {"h0", "h1", "done"};
  m.action_names = {"sense", "declare0", "declare1"};
  m.observation_names = {"z0", "z1", "none"};
  for (int s = 0; s < 2; ++s) {
    m.transition[0][s] = {{s, 1.0}};
    m.observation[0][s] = {{s, 0.9}, {1 - s, 0.1}};
    m.reward[0][s] = -1.0;
    for (int d = 0; d < 2; ++d) {
      m.transition[1 + d][s] = {{2, 1.0}};
      m.observation[1 + d][s] = {{2, 1.0}};
      m.reward[1 + d][s] = d == s ? 10.0 : -10.0;
    }
  }
  for (int a = 0; a < 3; ++a) {
    m.transition[a][2] = {{2, 1.0}};
    m.observation[a][2] = {{2, 1.0}};
  }
  m.initial_belief = {0.5, 0.5, 0.0};
  return m;
}

// Like the active-recognition model: a viewpoint v ∈ {0, 1} known, a
// hypothesis h ∈ {0, 1} hidden, and a terminal state. move-v goes to v
// (cost 1 to viewpoint 0, 2 to viewpoint 1); viewpoint 0 tells nothing, viewpoint
// 1 shows h exactly; decide-h ends with +10 / −10. γ = 0.9. States
// (v, h) = 2v + h, done = 4. By hand from viewpoint 0: at b = (0.5, 0.5)
// deciding is worth 0, moving to 1 then deciding −2 + 0.9·10 = 7, staying
// −1 + 0.9 V < V: V = 7. At b = (0.9, 0.1) deciding is worth 8 > 7: V = 8.
PomdpModel ViewpointModel() {
  PomdpModel m = EmptyModel(5, 4, 3, 0.9);  // actions move0 move1 decide0 decide1; obs o0 o1 none
  for (int a = 0; a < 4; ++a)
    for (int s = 0; s < 5; ++s) m.observation[a][s] = {{2, 1.0}};
  for (int s = 0; s < 4; ++s) {
    const int h = s % 2;
    for (int v = 0; v < 2; ++v) {
      m.transition[v][s] = {{2 * v + h, 1.0}};
      m.reward[v][s] = v == 0 ? -1.0 : -2.0;
    }
    for (int d = 0; d < 2; ++d) {
      m.transition[2 + d][s] = {{4, 1.0}};
      m.reward[2 + d][s] = d == h ? 10.0 : -10.0;
    }
  }
  // Observations on arrival by a move: uninformative at viewpoint 0, exact at 1.
  for (int v = 0; v < 2; ++v)
    for (int h = 0; h < 2; ++h) {
      m.observation[v][h] = {{0, 0.5}, {1, 0.5}};
      m.observation[v][2 + h] = {{h, 1.0}};
    }
  for (int a = 0; a < 4; ++a) m.transition[a][4] = {{4, 1.0}};
  m.initial_belief = {0.5, 0.5, 0.0, 0.0, 0.0};
  return m;
}

// A random model shaped like the real one: 42 viewpoints × 7 hypotheses + a
// terminal state, 42 moves + 7 decisions, 68 view observations + "none".
// Every hypothesis seen from viewpoint v emits the same kPool observations
// (shared with the neighbouring viewpoints) with random weights, so telling
// hypotheses apart takes several views; a wrong decision costs 20.
PomdpModel ActiveRecognitionLikeModel(std::uint64_t seed) {
  constexpr int kViews = 42, kHyp = 7, kViewObs = 68, kPool = 4;
  const int S = kViews * kHyp + 1, A = kViews + kHyp, Z = kViewObs + 1, done = S - 1;
  PomdpModel m = EmptyModel(S, A, Z, 0.95);
  RandomEngine rng = MakeEngine(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int a = 0; a < A; ++a)
    for (int s = 0; s < S; ++s) m.observation[a][s] = {{kViewObs, 1.0}};
  for (int v = 0; v < kViews; ++v)
    for (int h = 0; h < kHyp; ++h) {
      std::vector<double> weights(kViewObs, 0.0);
      double total = 0.0;
      for (int i = 0; i < kPool; ++i) {
        const double w = 0.05 + u(rng);
        weights[(v * 3 + i) % kViewObs] += w;
        total += w;
      }
      std::vector<SparseEntry> obs;
      for (int z = 0; z < kViewObs; ++z)
        if (weights[z] > 0.0) obs.push_back({z, weights[z] / total});
      for (int a = 0; a < kViews; ++a) m.observation[a][v * kHyp + h] = obs;
    }
  for (int s = 0; s < done; ++s) {
    const int v = s / kHyp, h = s % kHyp;
    for (int a = 0; a < kViews; ++a) {
      m.transition[a][s] = {{a * kHyp + h, 1.0}};
      m.reward[a][s] = -0.1 * (1 + std::abs(a - v) % 5);
    }
    for (int d = 0; d < kHyp; ++d) {
      m.transition[kViews + d][s] = {{done, 1.0}};
      m.reward[kViews + d][s] = d == h ? 0.0 : -20.0;
    }
  }
  for (int a = 0; a < A; ++a) m.transition[a][done] = {{done, 1.0}};
  m.initial_belief.assign(S, 0.0);
  for (int h = 0; h < kHyp; ++h) m.initial_belief[h] = 1.0 / kHyp;
  return m;
}

int SampleIndex(const std::vector<SparseEntry>& row, RandomEngine* rng) {
  double r = std::uniform_real_distribution<double>(0.0, 1.0)(*rng);
  for (const SparseEntry& e : row) {
    r -= e.p;
    if (r <= 0.0) return e.index;
  }
  return row.back().index;
}

void ExpectSameModel(const PomdpModel& x, const PomdpModel& y) {
  ASSERT_EQ(x.num_states, y.num_states);
  ASSERT_EQ(x.num_actions, y.num_actions);
  ASSERT_EQ(x.num_observations, y.num_observations);
  EXPECT_NEAR(x.discount, y.discount, 1e-12);
  EXPECT_EQ(x.state_names, y.state_names);
  EXPECT_EQ(x.action_names, y.action_names);
  EXPECT_EQ(x.observation_names, y.observation_names);
  ASSERT_EQ(x.initial_belief.size(), y.initial_belief.size());
  for (std::size_t s = 0; s < x.initial_belief.size(); ++s) EXPECT_NEAR(x.initial_belief[s], y.initial_belief[s], 1e-12);
  auto same_rows = [](const Rows& p, const Rows& q, const char* what) {
    for (std::size_t a = 0; a < p.size(); ++a)
      for (std::size_t s = 0; s < p[a].size(); ++s) {
        ASSERT_EQ(p[a][s].size(), q[a][s].size()) << what << " a=" << a << " s=" << s;
        for (std::size_t i = 0; i < p[a][s].size(); ++i) {
          EXPECT_EQ(p[a][s][i].index, q[a][s][i].index) << what;
          EXPECT_NEAR(p[a][s][i].p, q[a][s][i].p, 1e-12) << what;
        }
      }
  };
  same_rows(x.transition, y.transition, "T");
  same_rows(x.observation, y.observation, "O");
  for (int a = 0; a < x.num_actions; ++a)
    for (int s = 0; s < x.num_states; ++s) EXPECT_NEAR(x.reward[a][s], y.reward[a][s], 1e-12);
}

// A random valid model with sorted sparse rows.
PomdpModel RandomModel(std::uint64_t seed, bool names) {
  const int S = 5, A = 3, Z = 4;
  PomdpModel m = EmptyModel(S, A, Z, 0.9);
  RandomEngine rng = MakeEngine(seed);
  std::uniform_real_distribution<double> u(0.05, 1.0);
  auto random_row = [&](int size) {
    std::vector<SparseEntry> row;
    double total = 0.0;
    for (int i = 0; i < size; ++i)
      if (rng() % 2 == 0 || (i == size - 1 && row.empty())) {
        row.push_back({i, u(rng)});
        total += row.back().p;
      }
    for (SparseEntry& e : row) e.p /= total;
    return row;
  };
  for (int a = 0; a < A; ++a)
    for (int s = 0; s < S; ++s) {
      m.transition[a][s] = random_row(S);
      m.observation[a][s] = random_row(Z);
      m.reward[a][s] = rng() % 3 == 0 ? 0.0 : -10.0 + 20.0 * u(rng);
    }
  std::vector<SparseEntry> b0 = random_row(S);
  m.initial_belief = PomdpBelief{b0}.ToDense(S);
  if (names) {
    m.state_names = {"s-a", "s_b", "sc", "sD", "s5"};
    m.action_names = {"go", "look", "stop"};
    m.observation_names = {"o1", "o2", "o3", "nothing"};
  }
  return m;
}

void ExpectMonotoneHistory(const PomdpSolution& sol) {
  ASSERT_FALSE(sol.history.empty());
  for (std::size_t i = 1; i < sol.history.size(); ++i) {
    EXPECT_GE(sol.history[i].elapsed_s, sol.history[i - 1].elapsed_s);
    EXPECT_GE(sol.history[i].lower, sol.history[i - 1].lower) << "sample " << i;
    EXPECT_LE(sol.history[i].upper, sol.history[i - 1].upper) << "sample " << i;
    EXPECT_LE(sol.history[i].lower, sol.history[i].upper + kBoundSlack) << "sample " << i;
  }
}

// ---------------------------------------------------------------------------
// Model and belief update

TEST(PomdpModel, ValidModelsPass) {
  EXPECT_TRUE(Tiger().Validate().ok()) << Tiger().Validate().ToString();
  EXPECT_TRUE(SensingModel().Validate().ok());
  EXPECT_TRUE(ViewpointModel().Validate().ok());
  EXPECT_TRUE(ActiveRecognitionLikeModel(3).Validate().ok());
}

TEST(PomdpModel, ValidateNamesTheBadRow) {
  PomdpModel m = Tiger();
  m.transition[1][0] = {{0, 0.5}, {1, 0.4}};
  Status st = m.Validate();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("transition[a=1][s=0]"), std::string::npos) << st.message();

  m = Tiger();
  m.observation[0][1] = {{0, 0.15}, {1, 0.95}};
  st = m.Validate();
  EXPECT_NE(st.message().find("observation[a=0][s'=1]"), std::string::npos) << st.message();

  m = Tiger();
  m.transition[2][1] = {{0, 1.2}, {1, -0.2}};
  EXPECT_FALSE(m.Validate().ok());
  m = Tiger();
  m.transition[0][0] = {{2, 1.0}};
  EXPECT_NE(m.Validate().message().find("outside"), std::string::npos);
  m = Tiger();
  m.discount = 1.0;
  EXPECT_NE(m.Validate().message().find("discount"), std::string::npos);
  m = Tiger();
  m.reward[0].pop_back();
  EXPECT_NE(m.Validate().message().find("reward[a=0]"), std::string::npos);
  m = Tiger();
  m.initial_belief = {0.5, 0.6};
  EXPECT_NE(m.Validate().message().find("initial_belief"), std::string::npos);
  m = Tiger();
  m.state_names = {"only-one"};
  EXPECT_NE(m.Validate().message().find("state_names"), std::string::npos);
}

TEST(UpdateBelief, TigerListenMatchesHandComputation) {
  const PomdpModel m = Tiger();
  auto r = UpdateBelief(m, TwoState(0.5), 0, 0);  // listen, hear the tiger left
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NEAR(r->observation_probability, 0.5, 1e-15);
  ASSERT_EQ(r->posterior.entries.size(), 2u);
  EXPECT_NEAR(r->posterior.entries[0].p, 0.85, 1e-15);
  EXPECT_NEAR(r->posterior.entries[1].p, 0.15, 1e-15);

  // Again: P(left) = 0.85·0.85 + 0.15·0.15 = 0.745, b'(left) = 0.7225 / 0.745.
  r = UpdateBelief(m, r->posterior, 0, 0);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->observation_probability, 0.745, 1e-15);
  EXPECT_NEAR(r->posterior.entries[0].p, 0.7225 / 0.745, 1e-15);
  EXPECT_NEAR(r->posterior.entries[0].p + r->posterior.entries[1].p, 1.0, 1e-15);

  // Opening a door resets the tiger: uniform posterior whatever is heard.
  r = UpdateBelief(m, TwoState(0.9), 1, 1);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->observation_probability, 0.5, 1e-15);
  EXPECT_NEAR(r->posterior.entries[0].p, 0.5, 1e-15);
}

TEST(UpdateBelief, PosteriorSumsToOneOnALargeModel) {
  const PomdpModel m = ActiveRecognitionLikeModel(5);
  PomdpBelief b = PomdpBelief::FromDense(m.initial_belief);
  RandomEngine rng = MakeEngine(9);
  for (int step = 0; step < 20; ++step) {
    const int a = static_cast<int>(rng() % 42);
    // Sample an observation with positive probability.
    const int s = b.entries[rng() % b.entries.size()].index;
    const int next = m.transition[a][s][0].index;
    const auto& obs = m.observation[a][next];
    const int z = obs[rng() % obs.size()].index;
    auto r = UpdateBelief(m, b, a, z);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    double sum = 0.0;
    for (const SparseEntry& e : r->posterior.entries) sum += e.p;
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_LE(r->posterior.entries.size(), 7u);
    EXPECT_TRUE(CheckBelief(r->posterior, m.num_states).ok());
    b = r->posterior;
  }
}

TEST(UpdateBelief, RejectsImpossibleObservationsAndBadInput) {
  const PomdpModel m = ViewpointModel();
  // In the terminal state only "none" (2) can be seen.
  auto r = UpdateBelief(m, PomdpBelief::PointMass(4), 0, 0);
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(UpdateBelief(m, PomdpBelief::PointMass(4), 4, 2).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(UpdateBelief(m, PomdpBelief::PointMass(4), 0, 3).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(UpdateBelief(m, PomdpBelief::PointMass(5), 0, 2).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(UpdateBelief(m, PomdpBelief{{{0, 0.5}}}, 0, 2).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(UpdateBelief(m, PomdpBelief{{{1, 0.5}, {0, 0.5}}}, 0, 2).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(UpdateBelief(m, PomdpBelief{}, 0, 2).status().code(), StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------
// Solver

TEST(PomdpSolver, TigerBoundsBracketTheExactValue) {
  const PomdpModel m = Tiger();
  // γ^600 · 100/(1−γ) < 1e-10: the 600-step value is the infinite-horizon one.
  const std::vector<Line> exact = ExactValueIteration(m, 600);
  const double v_star = EnvelopeValue(exact, 0.5);
  EXPECT_NEAR(v_star, 19.37, 0.01);  // the value usually reported for tiger.95

  PomdpSolverOptions options;
  options.target_gap = 0.01;
  auto sol = SolvePomdp(m, options);
  ASSERT_TRUE(sol.ok()) << sol.status().ToString();
  EXPECT_EQ(sol->stop, PomdpSolveStop::kConverged);
  EXPECT_LE(sol->lower, v_star + kBoundSlack);
  EXPECT_GE(sol->upper, v_star - kBoundSlack);
  EXPECT_LT(sol->upper - sol->lower, 0.1);
  EXPECT_NEAR(sol->policy.Value(TwoState(0.5)), sol->lower, 1e-9);
  ExpectMonotoneHistory(*sol);
  // The bounds hold at every belief, not only at the root.
  for (int i = 0; i <= 100; ++i) {
    const double b1 = i / 100.0;
    const double v = EnvelopeValue(exact, b1);
    EXPECT_LE(sol->policy.Value(TwoState(b1)), v + kBoundSlack) << "b1=" << b1;
    EXPECT_GE(sol->UpperValue(TwoState(b1)), v - kBoundSlack) << "b1=" << b1;
  }
  // Listening is optimal in the uniform belief.
  EXPECT_EQ(sol->policy.BestAction(TwoState(0.5)), 0);
  std::printf("Tiger: V* = %.6f, lower %.6f, upper %.6f after %.3f s, %lld trials, %lld backups, %d vectors, "
              "%d points, %zu history samples\n",
              v_star, sol->lower, sol->upper, sol->elapsed_s, static_cast<long long>(sol->num_trials),
              static_cast<long long>(sol->num_backups), sol->num_alpha_vectors, sol->num_belief_points,
              sol->history.size());
  for (const PomdpBoundsSample& s : sol->history)
    if (s.upper - s.lower < 0.1) {
      std::printf("Tiger: gap < 0.1 after %.4f s\n", s.elapsed_s);
      break;
    }
}

TEST(PomdpSolver, SensingModelMatchesTheHandValue) {
  const PomdpModel m = SensingModel();
  PomdpSolverOptions options;
  options.target_gap = 1e-6;
  auto sol = SolvePomdp(m, options);
  ASSERT_TRUE(sol.ok()) << sol.status().ToString();
  EXPECT_EQ(sol->stop, PomdpSolveStop::kConverged);
  EXPECT_LE(sol->lower, 6.2 + kBoundSlack);
  EXPECT_GE(sol->upper, 6.2 - kBoundSlack);
  EXPECT_NEAR(sol->lower, 6.2, 1e-5);
  const PomdpBelief b09{{{0, 0.9}, {1, 0.1}}};
  EXPECT_LE(sol->policy.Value(b09), 8.0 + kBoundSlack);
  EXPECT_GE(sol->UpperValue(b09), 8.0 - kBoundSlack);
  EXPECT_NEAR(sol->policy.Value(b09), 8.0, 1e-5);
  EXPECT_EQ(sol->policy.BestAction(PomdpBelief{{{0, 0.5}, {1, 0.5}}}), 0);  // sense
  EXPECT_EQ(sol->policy.BestAction(b09), 1);                            // declare h0
  EXPECT_NEAR(sol->policy.Value(PomdpBelief::PointMass(2)), 0.0, 1e-9);
  ExpectMonotoneHistory(*sol);
}

TEST(PomdpSolver, TerminalModelWithSeveralWeightedRoots) {
  const PomdpModel m = ViewpointModel();
  const std::vector<PomdpRoot> roots = {{PomdpBelief{{{0, 0.5}, {1, 0.5}}}, 1.0}, {PomdpBelief{{{0, 0.9}, {1, 0.1}}}, 3.0}};
  PomdpSolverOptions options;
  options.target_gap = 1e-6;
  auto sol = SolvePomdp(m, roots, options);
  ASSERT_TRUE(sol.ok()) << sol.status().ToString();
  EXPECT_EQ(sol->stop, PomdpSolveStop::kConverged);
  ASSERT_EQ(sol->root_lower.size(), 2u);
  EXPECT_NEAR(sol->root_lower[0], 7.0, 1e-5);
  EXPECT_NEAR(sol->root_lower[1], 8.0, 1e-5);
  EXPECT_LE(sol->root_lower[0], 7.0 + kBoundSlack);
  EXPECT_GE(sol->root_upper[0], 7.0 - kBoundSlack);
  EXPECT_LE(sol->root_lower[1], 8.0 + kBoundSlack);
  EXPECT_GE(sol->root_upper[1], 8.0 - kBoundSlack);
  EXPECT_NEAR(sol->lower, (7.0 + 3.0 * 8.0) / 4.0, 1e-5);
  EXPECT_NEAR(sol->upper, (7.0 + 3.0 * 8.0) / 4.0, 1e-5);
  EXPECT_EQ(sol->policy.BestAction(roots[0].belief), 1);  // go to the informative viewpoint
  EXPECT_EQ(sol->policy.BestAction(roots[1].belief), 2);  // decide h0
  EXPECT_NEAR(sol->UpperValue(PomdpBelief::PointMass(4)), 0.0, 1e-9);
  ExpectMonotoneHistory(*sol);
}

TEST(PomdpSolver, AllowedMaskIsRespected) {
  const PomdpModel m = ViewpointModel();
  PomdpSolverOptions options;
  options.max_backups = 1000;
  auto sol = SolvePomdp(m, {{PomdpBelief{{{0, 0.5}, {1, 0.5}}}, 1.0}}, options);
  ASSERT_TRUE(sol.ok());
  RandomEngine rng = MakeEngine(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<bool> allowed(4);
    for (int a = 0; a < 4; ++a) allowed[a] = rng() % 2 == 0;
    const double p = 0.01 + 0.98 * u(rng);
    const int v = static_cast<int>(rng() % 2);
    const PomdpBelief b{{{2 * v, p}, {2 * v + 1, 1.0 - p}}};
    const int a = sol->policy.BestAction(b, allowed);
    bool any_allowed_vector = false;
    for (const AlphaVector& alpha : sol->policy.alpha_vectors) any_allowed_vector |= allowed[alpha.action];
    if (!any_allowed_vector) {
      EXPECT_EQ(a, -1);
    } else {
      ASSERT_GE(a, 0);
      EXPECT_TRUE(allowed[a]) << "returned disallowed action " << a;
    }
  }
  EXPECT_EQ(sol->policy.BestAction(PomdpBelief::PointMass(0), std::vector<bool>(4, false)), -1);
  EXPECT_EQ(sol->policy.BestAction(PomdpBelief::PointMass(0), std::vector<bool>{}), -1);
  // Forbidding the informative viewpoint: deciding (0) beats staying forever.
  std::vector<bool> no_move1 = {true, false, true, true};
  const int a = sol->policy.BestAction(PomdpBelief{{{0, 0.5}, {1, 0.5}}}, no_move1);
  EXPECT_NE(a, 1);
  // A belief index outside the model gives −1 / NaN, not a crash.
  EXPECT_EQ(sol->policy.BestAction(PomdpBelief::PointMass(99)), -1);
  EXPECT_TRUE(std::isnan(sol->policy.Value(PomdpBelief::PointMass(-1))));
}

// Uniform beliefs at viewpoints 0, 10 and 20 of the 42 × 7 model.
std::vector<PomdpRoot> ThreeViewRoots() {
  std::vector<PomdpRoot> roots;
  for (int v : {0, 10, 20}) {
    PomdpBelief b;
    for (int h = 0; h < 7; ++h) b.entries.push_back({v * 7 + h, 1.0 / 7});
    roots.push_back({b, 1.0});
  }
  return roots;
}

TEST(PomdpSolver, ActiveRecognitionSizedModelKeepsValidBounds) {
  const PomdpModel m = ActiveRecognitionLikeModel(11);
  const std::vector<PomdpRoot> roots = ThreeViewRoots();
  PomdpSolverOptions options;
  options.max_backups = 1000;
  auto sol = SolvePomdp(m, roots, options);
  ASSERT_TRUE(sol.ok()) << sol.status().ToString();
  EXPECT_GT(sol->num_backups, 0);
  for (std::size_t r = 0; r < roots.size(); ++r) EXPECT_LE(sol->root_lower[r], sol->root_upper[r] + kBoundSlack);
  ExpectMonotoneHistory(*sol);
  // Deciding at once is worth 20·(−6/7); the solver must do at least as well,
  // and no better than deciding right for free (0).
  EXPECT_GE(sol->lower, -20.0 * 6.0 / 7.0 - kBoundSlack);
  EXPECT_LE(sol->upper, kBoundSlack);
  // Lower ≤ upper at beliefs the solver never saw.
  RandomEngine rng = MakeEngine(2);
  for (int i = 0; i < 50; ++i) {
    const int v = static_cast<int>(rng() % 42);
    PomdpBelief b;
    double total = 0.0;
    for (int h = 0; h < 7; ++h) {
      b.entries.push_back({v * 7 + h, 1.0 + static_cast<double>(rng() % 100)});
      total += b.entries.back().p;
    }
    for (SparseEntry& e : b.entries) e.p /= total;
    EXPECT_LE(sol->policy.Value(b), sol->UpperValue(b) + kBoundSlack);
  }
  // Acting greedily on the (pruned) vectors earns at least the lower bound:
  // pruning keeps every kept vector's plan. Monte Carlo from root 0.
  constexpr int kEpisodes = 3000;
  constexpr int kMaxSteps = 300;  // γ^300 · 20/(1−γ) < 1e-4, inside the 1e-3 slack below
  double sum = 0.0, sum_sq = 0.0;
  for (int episode = 0; episode < kEpisodes; ++episode) {
    int state = roots[0].belief.entries[rng() % 7].index;
    PomdpBelief b = roots[0].belief;
    double ret = 0.0, discount = 1.0;
    for (int t = 0; t < kMaxSteps && state != m.num_states - 1; ++t) {
      const int a = sol->policy.BestAction(b);
      ASSERT_GE(a, 0);
      ret += discount * m.reward[a][state];
      discount *= m.discount;
      state = SampleIndex(m.transition[a][state], &rng);
      auto next = UpdateBelief(m, b, a, SampleIndex(m.observation[a][state], &rng));
      ASSERT_TRUE(next.ok()) << next.status().ToString();
      b = std::move(next->posterior);
    }
    sum += ret;
    sum_sq += ret * ret;
  }
  const double mean = sum / kEpisodes;
  const double standard_error = std::sqrt(std::max(0.0, sum_sq / kEpisodes - mean * mean) / kEpisodes);
  EXPECT_GE(mean, sol->root_lower[0] - 4.0 * standard_error - 1e-3);
  std::printf("295-state model: greedy policy earns %.4f ± %.4f from root 0 (bounds %.4f, %.4f)\n", mean,
              standard_error, sol->root_lower[0], sol->root_upper[0]);
  const double ms_per_backup = sol->num_backups > 0 ? 1e3 * sol->elapsed_s / sol->num_backups : 0.0;
  std::printf("295-state model: lower %.4f, upper %.4f, %lld trials, %lld backups (%.3f ms each, "
              "trial time / backups), %d vectors, %d points, FIB %d sweeps%s\n",
              sol->lower, sol->upper, static_cast<long long>(sol->num_trials),
              static_cast<long long>(sol->num_backups), ms_per_backup, sol->num_alpha_vectors,
              sol->num_belief_points, sol->fib_iterations, sol->fib_converged ? "" : " (cut short)");
}

TEST(PomdpSolver, AlphaVectorLimitStopsTheSolve) {
  PomdpSolverOptions options;
  options.target_gap = 1e-9;
  options.max_alpha_vectors = 4;
  auto sol = SolvePomdp(Tiger(), options);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->stop, PomdpSolveStop::kAlphaVectorLimit);
  EXPECT_LE(sol->num_alpha_vectors, 4);
  EXPECT_LE(sol->lower, sol->upper + kBoundSlack);
}

// Mixed observability: the viewpoint as an observed part.

PomdpModel WithObservedViewpoint(PomdpModel m, int hypotheses) {
  m.observed_part.resize(m.num_states);
  for (int s = 0; s < m.num_states; ++s) m.observed_part[s] = s / hypotheses;  // the terminal state: its own part
  return m;
}

TEST(MixedObservability, GivesThePlainSolversValueWhenBothConverge) {
  const PomdpModel plain = ViewpointModel();
  const PomdpModel mixed = WithObservedViewpoint(plain, 2);
  ASSERT_TRUE(mixed.Validate().ok()) << mixed.Validate().ToString();
  PomdpSolverOptions options;
  options.target_gap = 1e-8;
  auto a = SolvePomdp(plain, options);
  auto b = SolvePomdp(mixed, options);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->stop, PomdpSolveStop::kConverged);
  ASSERT_EQ(b->stop, PomdpSolveStop::kConverged);
  EXPECT_NEAR(a->lower, b->lower, 1e-6);
  EXPECT_NEAR(a->upper, b->upper, 1e-6);
  // The same values at the beliefs a run can reach: the start and, after the
  // exact viewpoint, certainty (the mixed solver's vectors of a viewpoint are
  // backed up at its reachable beliefs only; elsewhere they are looser).
  for (const PomdpBelief& x : {PomdpBelief{{{0, 0.5}, {1, 0.5}}}, PomdpBelief::PointMass(2), PomdpBelief::PointMass(3)})
    EXPECT_NEAR(a->policy.Value(x), b->policy.Value(x), 1e-6) << x.entries.front().index;
  EXPECT_EQ(a->policy.BestAction(PomdpBelief{{{0, 0.5}, {1, 0.5}}}),
            b->policy.BestAction(PomdpBelief{{{0, 0.5}, {1, 0.5}}}));
  // One part for every state is the plain POMDP.
  PomdpModel one_part = Tiger();
  one_part.observed_part.assign(one_part.num_states, 0);
  auto c = SolvePomdp(one_part, options);
  auto d = SolvePomdp(Tiger(), options);
  ASSERT_TRUE(c.ok() && d.ok());
  EXPECT_NEAR(c->lower, d->lower, 1e-6);
}

TEST(MixedObservability, BoundsBracketThePlainSolversOnTheActiveRecognitionShape) {
  const PomdpModel plain = ActiveRecognitionLikeModel(11);
  const PomdpModel mixed = WithObservedViewpoint(plain, 7);
  ASSERT_TRUE(mixed.Validate().ok()) << mixed.Validate().ToString();
  const std::vector<PomdpRoot> roots = ThreeViewRoots();
  PomdpSolverOptions options;
  options.max_backups = 600;
  auto a = SolvePomdp(plain, roots, options);
  auto b = SolvePomdp(mixed, roots, options);
  ASSERT_TRUE(a.ok() && b.ok());
  // Both bracket the same V*.
  EXPECT_LE(b->lower, a->upper + kBoundSlack);
  EXPECT_LE(a->lower, b->upper + kBoundSlack);
  EXPECT_LE(b->lower, b->upper + kBoundSlack);
  ExpectMonotoneHistory(*b);
  std::printf("600 backups: plain [%.4f, %.4f] in %.2f s, mixed [%.4f, %.4f] in %.2f s\n", a->lower, a->upper,
              a->elapsed_s, b->lower, b->upper, b->elapsed_s);
  // Every vector is a whole plan: finite at every state.
  for (const AlphaVector& alpha : b->policy.alpha_vectors)
    for (double v : alpha.values) EXPECT_TRUE(std::isfinite(v));
}

TEST(MixedObservability, ModelsAndRootsThatBreakItAreRejected) {
  PomdpModel m = WithObservedViewpoint(ViewpointModel(), 2);
  m.observed_part[1] = 1;  // hypothesis 1 at viewpoint 0 claims viewpoint 1: a move's arrival then is ambiguous
  const Status st = m.Validate();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("observed_part is not observed"), std::string::npos) << st.message();
  m = WithObservedViewpoint(ViewpointModel(), 2);
  m.observed_part.pop_back();
  EXPECT_NE(m.Validate().message().find("observed_part has 4 entries"), std::string::npos);
  m = WithObservedViewpoint(ViewpointModel(), 2);
  auto sol = SolvePomdp(m, {{PomdpBelief{{{0, 0.5}, {2, 0.5}}}, 1.0}}, PomdpSolverOptions{});
  EXPECT_EQ(sol.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(sol.status().message().find("spans two observed parts"), std::string::npos) << sol.status().message();
}

// Budgets, caps and bounds.

TEST(PomdpSolver, TheSameBudgetGivesTheSamePolicyBytesOnABusyMachine) {
  const PomdpModel m = ActiveRecognitionLikeModel(11);
  const auto roots = ThreeViewRoots();
  PomdpSolverOptions options;
  options.max_backups = 400;
  options.seed = 5;
  auto idle = SolvePomdp(m, roots, options);
  ASSERT_TRUE(idle.ok()) << idle.status().ToString();
  EXPECT_EQ(idle->stop, PomdpSolveStop::kBackupBudget);
  EXPECT_TRUE(idle->reproducible());
  EXPECT_GE(idle->num_backups, 400);
  EXPECT_LE(idle->num_backups, 400 + options.max_trial_depth);  // stops after the trial that reached it
  // Again beside threads that keep both cores busy.
  std::atomic<bool> done{false};
  std::vector<std::thread> busy;
  for (int i = 0; i < 2; ++i)
    busy.emplace_back([&done] {
      volatile double x = 1;
      while (!done) x = x * 1.0000001 + 1e-9;
    });
  auto loaded = SolvePomdp(m, roots, options);
  done = true;
  for (auto& t : busy) t.join();
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->num_backups, idle->num_backups);
  EXPECT_EQ(*FormatPolicy(loaded->policy), *FormatPolicy(idle->policy));
  EXPECT_EQ(loaded->lower, idle->lower);
  EXPECT_EQ(loaded->upper, idle->upper);
  // History counts backups, never down.
  for (std::size_t i = 1; i < idle->history.size(); ++i)
    EXPECT_GE(idle->history[i].backups, idle->history[i - 1].backups);
  EXPECT_EQ(idle->history.back().backups, idle->num_backups);
  // Another seed is another solve (ties broken otherwise), still a valid one.
  options.seed = 6;
  auto other = SolvePomdp(m, roots, options);
  ASSERT_TRUE(other.ok());
  EXPECT_LE(other->lower, other->upper + kBoundSlack);
}

TEST(PomdpSolver, TheWallTimeCapStopsASolveAndSaysItIsNotReproducible) {
  const PomdpModel m = ActiveRecognitionLikeModel(11);
  PomdpSolverOptions options;
  options.max_backups = 1'000'000'000;
  PomdpSolveLimits limits;
  limits.max_seconds = 0.05;
  auto sol = SolvePomdp(m, ThreeViewRoots(), options, limits);
  ASSERT_TRUE(sol.ok()) << sol.status().ToString();
  EXPECT_EQ(sol->stop, PomdpSolveStop::kWallTimeCap);
  EXPECT_FALSE(sol->reproducible());
  EXPECT_STREQ(PomdpSolveStopName(sol->stop), "wall-time cap");
  EXPECT_LE(sol->lower, sol->upper + kBoundSlack);
}

TEST(PomdpSolver, AStopCheckEndsTheSolveWithItsStatus) {
  const PomdpModel m = ActiveRecognitionLikeModel(11);
  int calls = 0;
  PomdpSolveLimits limits;
  limits.stop = [&calls] { return ++calls > 20 ? Cancelled("the client went away") : Status::Ok(); };
  PomdpSolverOptions options;
  options.max_backups = 1'000'000'000;
  auto sol = SolvePomdp(m, ThreeViewRoots(), options, limits);
  ASSERT_FALSE(sol.ok());
  EXPECT_EQ(sol.status().code(), StatusCode::kCancelled);
  EXPECT_EQ(sol.status().message(), "the client went away");
  EXPECT_EQ(calls, 21);
}

TEST(PomdpSolver, AModelThatCannotFitIsRefusedBeforeSolving) {
  const PomdpModel m = ActiveRecognitionLikeModel(11);
  const auto roots = ThreeViewRoots();
  PomdpSolverOptions options;
  const std::size_t need = EstimatePomdpSolveBytes(m, roots, options);
  // At least the vectors at their cap.
  EXPECT_GE(need, static_cast<std::size_t>(options.max_alpha_vectors) * m.num_states * sizeof(double));
  PomdpSolverOptions fewer = options;
  fewer.max_alpha_vectors = options.max_alpha_vectors / 2;
  EXPECT_LT(EstimatePomdpSolveBytes(m, roots, fewer), need);
  PomdpSolveLimits limits;
  limits.max_memory_bytes = need - 1;
  auto refused = SolvePomdp(m, roots, options, limits);
  ASSERT_EQ(refused.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(refused.status().message().find("over its bound of"), std::string::npos) << refused.status().message();
  EXPECT_NE(refused.status().message().find(std::to_string(m.num_states) + " states"), std::string::npos);
  limits.max_memory_bytes = need;
  options.max_backups = 50;
  EXPECT_TRUE(SolvePomdp(m, roots, options, limits).ok());
}

TEST(PomdpSolver, TheBeliefPointLimitStopsTheSolve) {
  PomdpSolverOptions options;
  options.target_gap = 1e-9;
  options.max_belief_points = 5;
  auto sol = SolvePomdp(ActiveRecognitionLikeModel(11), ThreeViewRoots(), options);
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->stop, PomdpSolveStop::kBeliefPointLimit);
  EXPECT_GE(sol->num_belief_points, 5);
  EXPECT_TRUE(sol->reproducible());
}

TEST(PomdpSolver, RejectsBadInput) {
  const PomdpModel m = Tiger();
  PomdpSolverOptions options;
  options.max_backups = 0;
  EXPECT_NE(SolvePomdp(m, options).status().message().find("max_backups"), std::string::npos);
  options = PomdpSolverOptions{};
  PomdpSolveLimits limits;
  limits.max_seconds = -1;
  EXPECT_NE(SolvePomdp(m, options, limits).status().message().find("max_seconds"), std::string::npos);
  options = PomdpSolverOptions{};
  options.target_gap = -1.0;
  EXPECT_NE(SolvePomdp(m, options).status().message().find("target_gap"), std::string::npos);
  options = PomdpSolverOptions{};
  options.max_trial_depth = 0;
  EXPECT_NE(SolvePomdp(m, options).status().message().find("max_trial_depth"), std::string::npos);
  options = PomdpSolverOptions{};
  options.trial_gap_fraction = 1.0;
  EXPECT_NE(SolvePomdp(m, options).status().message().find("trial_gap_fraction"), std::string::npos);
  options = PomdpSolverOptions{};
  EXPECT_EQ(SolvePomdp(m, {}, options).status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(SolvePomdp(m, {{TwoState(0.5), 0.0}}, options).status().message().find("weight"), std::string::npos);
  EXPECT_NE(SolvePomdp(m, {{PomdpBelief{{{0, 0.3}}}, 1.0}}, options).status().message().find("root 0"),
            std::string::npos);
  PomdpModel bad = m;
  bad.observation[0][0] = {{0, 0.85}};
  EXPECT_NE(SolvePomdp(bad, options).status().message().find("observation[a=0][s'=0]"), std::string::npos);
}

// ---------------------------------------------------------------------------
// .pomdp IO

TEST(PomdpIo, ParsesTheStandardTigerText) {
  auto parsed = ParsePomdpString(kTigerText);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  ExpectSameModel(*parsed, Tiger());
}

TEST(PomdpIo, WriteThenParseGivesTheSameModel) {
  for (bool names : {true, false})
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const PomdpModel m = RandomModel(seed, names);
      ASSERT_TRUE(m.Validate().ok()) << m.Validate().ToString();
      auto text = FormatPomdp(m);
      ASSERT_TRUE(text.ok()) << text.status().ToString();
      auto parsed = ParsePomdpString(*text);
      ASSERT_TRUE(parsed.ok()) << parsed.status().ToString() << "\n" << *text;
      ExpectSameModel(*parsed, m);
    }
  // Through a file, with the terminal state's self-loops.
  const PomdpModel m = ViewpointModel();
  const std::string path = testing::TempDir() + "/viewpoint.pomdp";
  ASSERT_TRUE(WritePomdpFile(m, path).ok());
  auto parsed = ParsePomdpFile(path);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  ExpectSameModel(*parsed, m);
  std::remove(path.c_str());
}

TEST(PomdpIo, WritesNegativeRewardsAndOnlyNonzeros) {
  auto text = FormatPomdp(ViewpointModel());
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("values: reward"), std::string::npos);
  EXPECT_NE(text->find("R: 1 : 0 : * : * -2\n"), std::string::npos) << *text;
  EXPECT_NE(text->find("T: 0 : 4 : 4 1\n"), std::string::npos);
  EXPECT_EQ(text->find(" : 4 : * : *"), std::string::npos);  // the terminal state's reward is 0: not written
  EXPECT_NE(text->find("start: 0.5 0.5 0 0 0\n"), std::string::npos);
}

TEST(PomdpIo, ParsesRowsMatricesWildcardsAndStarts) {
  const char text[] = R"(
discount: 0.9
values: cost
states: 3
actions: a b
observations: x y
start include: 0 2
T: * : * : * 0          # cleared, then overridden below
T: a
identity
T: b : 0
0.2 0.3 0.5
T: b : 1 : 1 1.0
T: b : 2
uniform
O: * : * : x 1.0
O: b : 2
0.25 0.75
R: * : * : * : * 1
R: b : 2 : * : y 4
)";
  auto parsed = ParsePomdpString(text);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  const PomdpModel& m = *parsed;
  EXPECT_EQ(m.initial_belief, (std::vector<double>{0.5, 0.0, 0.5}));
  ASSERT_EQ(m.transition[0][1].size(), 1u);
  EXPECT_EQ(m.transition[0][1][0].index, 1);
  ASSERT_EQ(m.transition[1][0].size(), 3u);
  EXPECT_DOUBLE_EQ(m.transition[1][0][2].p, 0.5);
  EXPECT_NEAR(m.transition[1][2][1].p, 1.0 / 3, 1e-15);
  EXPECT_EQ(m.observation[1][2].size(), 2u);
  // cost: rewards negated. From state 2, b moves uniformly; only on arriving
  // in 2 can y (R = 4) be seen: R(b, 2) = −(1/3 + 1/3 + (0.25·1 + 0.75·4)/3).
  EXPECT_DOUBLE_EQ(m.reward[0][0], -1.0);
  EXPECT_NEAR(m.reward[1][2], -(2.0 + 0.25 + 0.75 * 4.0) / 3.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.reward[1][1], -1.0);
}

TEST(PomdpIo, ErrorsNameTheLine) {
  std::string text = kTigerText;
  text.replace(text.find("R: listen"), 9, "R: listne");
  auto parsed = ParsePomdpString(text);
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("line 27"), std::string::npos) << parsed.status().message();
  EXPECT_NE(parsed.status().message().find("listne"), std::string::npos);

  parsed = ParsePomdpString("discount: 0.9\nstates: 2\nactions: 1\nobservations: 1\nT: 0 : 0 : 2 1.0\n");
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("line 5"), std::string::npos) << parsed.status().message();

  parsed = ParsePomdpString("discount: 0.9\nstates: 2\nactions: 1\nobservations: 1\nT: 0 : 0\n0.5 0.5\nT: 0 : 1\n0.5\n");
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("expected 2 numbers"), std::string::npos) << parsed.status().message();

  parsed = ParsePomdpString("discount: 0.9\nT: 0 : 0 : 0 1\n");
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("line 2"), std::string::npos);

  // Parses, but a T row does not sum to 1: the validation message names it.
  parsed = ParsePomdpString("discount: 0.9\nstates: 2\nactions: 1\nobservations: 1\nT: 0 : 0 : 0 0.7\n"
                            "T: 0 : 1 : 1 1\nO: * : * : 0 1\n");
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("transition[a=0][s=0]"), std::string::npos) << parsed.status().message();

  EXPECT_EQ(ParsePomdpFile("/nonexistent/x.pomdp").status().code(), StatusCode::kNotFound);
  PomdpModel bad_names = Tiger();
  bad_names.state_names[0] = "tiger left";
  EXPECT_EQ(FormatPomdp(bad_names).status().code(), StatusCode::kInvalidArgument);
  bad_names.state_names[0] = "uniform";
  EXPECT_EQ(FormatPomdp(bad_names).status().code(), StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------------------
// .policy IO

TEST(PolicyIo, WriteThenReadGivesTheSameVectors) {
  PomdpSolverOptions options;
  options.target_gap = 0.01;
  auto sol = SolvePomdp(Tiger(), options);
  ASSERT_TRUE(sol.ok());
  const std::string path = testing::TempDir() + "/tiger.policy";
  ASSERT_TRUE(WritePolicyFile(sol->policy, path, "tiger").ok());
  auto read = ReadPolicyFile(path, 2);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->alpha_vectors.size(), sol->policy.alpha_vectors.size());
  for (std::size_t k = 0; k < read->alpha_vectors.size(); ++k) {
    EXPECT_EQ(read->alpha_vectors[k].action, sol->policy.alpha_vectors[k].action);
    EXPECT_EQ(read->alpha_vectors[k].values, sol->policy.alpha_vectors[k].values);
  }
  std::ifstream in(path);
  std::string first_line;
  std::getline(in, first_line);
  EXPECT_EQ(first_line, "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>");
  std::remove(path.c_str());
}

TEST(PolicyIo, ReadsSparseVectorsAndLooseLayouts) {
  const char text[] = R"(<?xml version="1.0" encoding="ISO-8859-1"?>
<!-- written by hand -->
<Policy version="0.1" type="value" model="x">
  <AlphaVector numVectors = "2"
      vectorLength='3' numObsValue="1" >
    <Vector obsValue="0" action="1">
       1.5
       -2 3e-1
    </Vector>
    <SparseVector action="0" obsValue="0"><Entry>2 7.25</Entry>
      <Entry> 0 -1 </Entry></SparseVector>
  </AlphaVector>
</Policy>)";
  auto p = ParsePolicy(text, 3);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  ASSERT_EQ(p->alpha_vectors.size(), 2u);
  EXPECT_EQ(p->alpha_vectors[0].action, 1);
  EXPECT_EQ(p->alpha_vectors[0].values, (std::vector<double>{1.5, -2.0, 0.3}));
  EXPECT_EQ(p->alpha_vectors[1].action, 0);
  EXPECT_EQ(p->alpha_vectors[1].values, (std::vector<double>{-1.0, 0.0, 7.25}));
  EXPECT_EQ(p->BestAction(PomdpBelief::PointMass(2)), 0);
  EXPECT_EQ(p->BestAction(PomdpBelief::PointMass(2), {false, true}), 1);
}

TEST(PolicyIo, RejectsMalformedPolicies) {
  const std::string head = "<Policy><AlphaVector vectorLength=\"2\" numObsValue=\"1\"";
  auto p = ParsePolicy(head + "><Vector action=\"0\">1 2</Vector></AlphaVector></Policy>", 3);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(p.status().message().find("vectorLength 2"), std::string::npos) << p.status().message();
  p = ParsePolicy(head + "><Vector action=\"0\">1 2 3</Vector></AlphaVector></Policy>", 2);
  EXPECT_NE(p.status().message().find("3 values"), std::string::npos) << p.status().message();
  p = ParsePolicy(head + "><Vector>1 2</Vector></AlphaVector></Policy>", 2);
  EXPECT_NE(p.status().message().find("action"), std::string::npos);
  p = ParsePolicy(head + " numVectors=\"2\"><Vector action=\"0\">1 2</Vector></AlphaVector></Policy>", 2);
  EXPECT_NE(p.status().message().find("numVectors"), std::string::npos);
  p = ParsePolicy(head + "><SparseVector action=\"0\"><Entry>5 1</Entry></SparseVector></AlphaVector>", 2);
  EXPECT_NE(p.status().message().find("index 5"), std::string::npos);
  p = ParsePolicy(head + "><Vector action=\"0\">1 x</Vector></AlphaVector></Policy>", 2);
  EXPECT_EQ(p.status().code(), StatusCode::kDataLoss);
  p = ParsePolicy(head + "><Vector action=\"0\">1 2</AlphaVector>", 2);
  EXPECT_EQ(p.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(ParsePolicy("<Policy></Policy>", 2).status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(ParsePolicy("", 0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadPolicyFile("/nonexistent/x.policy", 2).status().code(), StatusCode::kNotFound);

  PomdpPolicy bad;
  bad.num_states = 2;
  bad.alpha_vectors = {{0, {1.0}}};
  EXPECT_EQ(FormatPolicy(bad).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage
