#include "core/active/pomdp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <utility>

#include "core/common/random.h"

namespace vantage {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kInf = std::numeric_limits<double>::infinity();
// FIB sweeps (at most; it converges long before on discounted models).
constexpr int kFibMaxSweeps = 100000;
// Sweeps of α ← R_a + γ T_a α for each blind-policy vector (at most).
constexpr int kBlindMaxIterations = 1000;
// Blind-policy and FIB iterations stop when the largest change of a sweep is
// below this times the value scale max(1, max|R|/(1−γ)).
constexpr double kIterationTolerance = 1e-10;
// A backup must improve a bound by more than this times max(1, |bound|) to be
// stored, so rounding noise does not add vectors or points.
constexpr double kImprovementTolerance = 1e-12;
// Alpha vectors are pruned when their number doubles, but not below this.
constexpr int kMinPruneSize = 64;

std::uint64_t HashEntries(const SparseEntry* e, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a over (index, bits of p)
  auto mix = [&h](std::uint64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= (v >> (8 * i)) & 0xffU;
      h *= 0x100000001b3ULL;
    }
  };
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &e[i].p, sizeof bits);
    mix(static_cast<std::uint64_t>(e[i].index));
    mix(bits);
  }
  return h;
}

bool SameEntries(const std::vector<SparseEntry>& x, const std::vector<SparseEntry>& y) {
  if (x.size() != y.size()) return false;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (x[i].index != y[i].index || x[i].p != y[i].p) return false;
  return true;
}

bool IndicesInRange(const PomdpBelief& b, int num_states) {
  for (const SparseEntry& e : b.entries)
    if (e.index < 0 || e.index >= num_states) return false;
  return true;
}

double AlphaDot(const AlphaVector& alpha, const PomdpBelief& b) {
  double sum = 0.0;
  for (const SparseEntry& e : b.entries) sum += e.p * alpha.values[e.index];
  return sum;
}

}  // namespace

// ---------------------------------------------------------------------------
// PomdpPolicy

double PomdpPolicy::Value(const PomdpBelief& b) const {
  if (!IndicesInRange(b, num_states)) return std::numeric_limits<double>::quiet_NaN();
  double best = -kInf;
  for (const AlphaVector& alpha : alpha_vectors)
    if (static_cast<int>(alpha.values.size()) == num_states) best = std::max(best, AlphaDot(alpha, b));
  return best;
}

int PomdpPolicy::BestAction(const PomdpBelief& b) const {
  if (!IndicesInRange(b, num_states)) return -1;
  int action = -1;
  double best = -kInf;
  for (const AlphaVector& alpha : alpha_vectors) {
    if (static_cast<int>(alpha.values.size()) != num_states) continue;
    const double v = AlphaDot(alpha, b);
    if (action < 0 || v > best) {
      best = v;
      action = alpha.action;
    }
  }
  return action;
}

int PomdpPolicy::BestAction(const PomdpBelief& b, const std::vector<bool>& allowed_actions) const {
  if (!IndicesInRange(b, num_states)) return -1;
  int action = -1;
  double best = -kInf;
  for (const AlphaVector& alpha : alpha_vectors) {
    if (static_cast<int>(alpha.values.size()) != num_states) continue;
    if (alpha.action < 0 || alpha.action >= static_cast<int>(allowed_actions.size()) ||
        !allowed_actions[alpha.action])
      continue;
    const double v = AlphaDot(alpha, b);
    if (action < 0 || v > best) {
      best = v;
      action = alpha.action;
    }
  }
  return action;
}

// ---------------------------------------------------------------------------
// PomdpUpperBound

PomdpUpperBound::PomdpUpperBound(std::vector<std::vector<double>> fib_q) {
  const int num_states = static_cast<int>(fib_q.size());
  num_actions_ = num_states > 0 ? static_cast<int>(fib_q[0].size()) : 0;
  fib_q_.reserve(static_cast<std::size_t>(num_states) * num_actions_);
  corner_.assign(num_states, -kInf);
  for (int s = 0; s < num_states; ++s)
    for (int a = 0; a < num_actions_; ++a) {
      fib_q_.push_back(fib_q[s][a]);
      corner_[s] = std::max(corner_[s], fib_q[s][a]);
    }
  by_first_state_.resize(num_states);
}

double PomdpUpperBound::Value(const PomdpBelief& b) const { return Value(b.entries.data(), b.entries.size()); }

double PomdpUpperBound::Value(const SparseEntry* b, std::size_t n) const {
  double corner_value = 0.0;
  for (std::size_t i = 0; i < n; ++i) corner_value += b[i].p * corner_[b[i].index];
  double best = corner_value;
  // The FIB planes: max_a Q_a·b.
  double fib = -kInf;
  for (int a = 0; a < num_actions_; ++a) {
    double q = 0.0;
    for (std::size_t i = 0; i < n; ++i) q += b[i].p * fib_q_[static_cast<std::size_t>(b[i].index) * num_actions_ + a];
    fib = std::max(fib, q);
  }
  best = std::min(best, fib);
  // Sawtooth over the points whose support lies inside supp(b); such a point's
  // smallest state is one of b's states, and b's states from there on cover it.
  for (std::size_t start = 0; start < n; ++start) {
    for (int index : by_first_state_[b[start].index]) {
      const Point& point = points_[index];
      double phi = kInf;
      double point_corner_value = 0.0;
      std::size_t j = start;
      bool contained = true;
      for (const SparseEntry& q : point.belief.entries) {
        while (j < n && b[j].index < q.index) ++j;
        if (j == n || b[j].index != q.index) {
          contained = false;
          break;
        }
        phi = std::min(phi, b[j].p / q.p);
        point_corner_value += q.p * corner_[q.index];
      }
      if (contained) best = std::min(best, corner_value + phi * (point.value - point_corner_value));
    }
  }
  return best;
}

int PomdpUpperBound::FindPoint(const PomdpBelief& b, std::uint64_t hash) const {
  const auto range = by_hash_.equal_range(hash);
  for (auto it = range.first; it != range.second; ++it)
    if (SameEntries(points_[it->second].belief.entries, b.entries)) return it->second;
  return -1;
}

bool PomdpUpperBound::Update(const PomdpBelief& b, double v) {
  const double current = Value(b);
  if (!(v < current - kImprovementTolerance * std::max(1.0, std::abs(current)))) return false;
  if (b.entries.size() == 1) {
    // A point mass is a corner; p differs from 1 by rounding at most, and V̄ is homogeneous.
    corner_[b.entries[0].index] = v / b.entries[0].p;
    return true;
  }
  const std::uint64_t hash = HashEntries(b.entries.data(), b.entries.size());
  const int found = FindPoint(b, hash);
  if (found >= 0) {
    points_[found].value = v;
    return true;
  }
  const int index = static_cast<int>(points_.size());
  points_.push_back({b, v});
  by_first_state_[b.entries[0].index].push_back(index);
  by_hash_.emplace(hash, index);
  return true;
}

// ---------------------------------------------------------------------------
// Options

Status PomdpSolverOptions::Validate() const {
  if (max_backups < 1) return InvalidArgument("max_backups must be >= 1 (got " + std::to_string(max_backups) + ")");
  if (!(target_gap > 0.0) || !std::isfinite(target_gap))
    return InvalidArgument("target_gap must be > 0 and finite (got " + std::to_string(target_gap) + ")");
  if (max_trial_depth < 1)
    return InvalidArgument("max_trial_depth must be >= 1 (got " + std::to_string(max_trial_depth) + ")");
  if (max_alpha_vectors < 1)
    return InvalidArgument("max_alpha_vectors must be >= 1 (got " + std::to_string(max_alpha_vectors) + ")");
  if (max_belief_points < 1)
    return InvalidArgument("max_belief_points must be >= 1 (got " + std::to_string(max_belief_points) + ")");
  if (!(trial_gap_fraction > 0.0 && trial_gap_fraction < 1.0))
    return InvalidArgument("trial_gap_fraction must be in (0, 1) (got " + std::to_string(trial_gap_fraction) + ")");
  return Status::Ok();
}

Status PomdpSolveLimits::Validate() const {
  if (!(max_seconds >= 0.0) || !std::isfinite(max_seconds))
    return InvalidArgument("max_seconds must be >= 0 and finite, 0 = no cap (got " + std::to_string(max_seconds) +
                           ")");
  return Status::Ok();
}

const char* PomdpSolveStopName(PomdpSolveStop stop) {
  switch (stop) {
    case PomdpSolveStop::kConverged:
      return "converged";
    case PomdpSolveStop::kBackupBudget:
      return "backup budget";
    case PomdpSolveStop::kAlphaVectorLimit:
      return "alpha-vector limit";
    case PomdpSolveStop::kBeliefPointLimit:
      return "belief-point limit";
    case PomdpSolveStop::kWallTimeCap:
      return "wall-time cap";
  }
  return "?";
}

// ---------------------------------------------------------------------------
// The solver

namespace {

// One reachable (s', z) from (a, s) with probability T(s,a,s') O(a,s',z).
struct Successor {
  int next_state = 0;
  int observation = 0;
  double p = 0.0;
};

// All one-step futures of a belief: for each action its expected reward and
// its observation branches, each with P(z|b,a) and the unnormalised posterior
// b_z(s') = P(z|b,a) τ(b,a,z)(s'), sorted by s'.
struct Expansion {
  struct Branch {
    int observation = 0;
    double probability = 0.0;
    int begin = 0, end = 0;  // into entries
  };
  struct Action {
    double reward = 0.0;
    int branch_begin = 0, branch_end = 0;  // into branches
  };
  std::vector<Action> actions;
  std::vector<Branch> branches;
  std::vector<SparseEntry> entries;
};

class Solver {
 public:
  Solver(const PomdpModel& model, const std::vector<PomdpRoot>& roots, const PomdpSolverOptions& options,
         const PomdpSolveLimits& limits)
      : model_(model),
        roots_(roots),
        options_(options),
        limits_(limits),
        S_(model.num_states),
        A_(model.num_actions),
        gamma_(model.discount),
        engine_(MakeEngine(options.seed)),
        start_(Clock::now()) {}

  Result<PomdpSolution> Run();

 private:
  double Elapsed() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  // True (and remembered) once the wall-time cap has passed.
  bool WallCapPassed() {
    if (limits_.max_seconds > 0 && !wall_cap_hit_ && Elapsed() >= limits_.max_seconds) wall_cap_hit_ = true;
    return wall_cap_hit_;
  }
  int num_alpha() const { return static_cast<int>(alpha_action_.size()); }
  const Successor* SuccBegin(int a, int s) const { return succ_.data() + succ_offset_[a * S_ + s]; }
  const Successor* SuccEnd(int a, int s) const { return succ_.data() + succ_offset_[a * S_ + s + 1]; }

  void BuildSuccessors();
  double ValueScale() const;
  void InitLowerBound();
  Status InitUpperBound(PomdpSolution* out);

  // max_k α_k·b over (possibly unnormalised) entries; *argmax gets k. With
  // mixed observability over the vectors listed for b's part.
  double LowerValue(const SparseEntry* b, std::size_t n, int* argmax);
  // The same over every vector.
  double LowerValueAll(const SparseEntry* b, std::size_t n, int* argmax);
  double LowerValue(const PomdpBelief& b) {
    int k = 0;
    return LowerValue(b.entries.data(), b.entries.size(), &k);
  }
  // Adds a vector of part `group` (−1 = every part); successors are the
  // vectors its plan continues with (empty = the new vector itself, for a
  // blind policy).
  void AddAlpha(int action, const std::vector<double>& values, const PomdpBelief* witness, std::vector<int> successors,
                int group);
  int GroupOf(int state) const { return mixed_ ? model_.observed_part[state] : 0; }
  void InitGroups();
  void RebuildGroupLists();
  void Prune();

  void Expand(const PomdpBelief& b, Expansion* e);
  // Upper backup at b; fills q[a] = Q̄(b, a) and stores the point.
  void BackupUpper(const PomdpBelief& b, const Expansion& e, std::vector<double>* q);
  void BackupLower(const PomdpBelief& b, const Expansion& e);
  // Index of the largest value; ties (within the improvement tolerance) are
  // broken at random.
  int ArgmaxWithTies(const std::vector<double>& values);

  void RootBounds(std::vector<double>* lower, std::vector<double>* upper);
  void Trial(const PomdpBelief& root, double epsilon);

  const PomdpModel& model_;
  const std::vector<PomdpRoot>& roots_;
  const PomdpSolverOptions& options_;
  const PomdpSolveLimits& limits_;
  bool wall_cap_hit_ = false;
  const int S_, A_;
  const double gamma_;
  RandomEngine engine_;
  const Clock::time_point start_;

  std::vector<int> succ_offset_;  // [a * S + s] .. [a * S + s + 1] into succ_
  std::vector<Successor> succ_;   // sorted by (z, s') within each (a, s)

  // Lower bound, stored state-major: alpha_cols_[s][k] = α_k(s).
  std::vector<std::vector<double>> alpha_cols_;
  std::vector<int> alpha_action_;
  std::vector<PomdpBelief> alpha_witness_;  // empty belief for the blind vectors
  std::vector<std::vector<int>> alpha_successors_;  // distinct α_{a,z} of each vector's plan
  int default_alpha_ = 0;  // the blind vector used for observations of probability 0
  // Mixed observability (model_.observed_part non-empty): a belief of
  // observed part g is evaluated against the vectors listed for g only. A
  // backed-up vector is listed for its witness's part; pruning also lists it
  // for every part at one of whose witnesses it is the best of all vectors
  // (every vector is a whole plan over all states, valid everywhere, so one
  // found at one viewpoint may serve others). The blind vectors are listed
  // for every part. Plain POMDP: one part, every vector in it.
  bool mixed_ = false;
  std::vector<std::vector<int>> alpha_groups_;  // [k] → the parts it is listed for; empty = every part
  std::vector<std::vector<int>> group_alphas_;  // [g] → vectors evaluated at its beliefs, ascending
  int next_prune_size_ = kMinPruneSize;
  bool alpha_limit_reached_ = false;

  PomdpUpperBound upper_;

  // Scratch.
  std::vector<double> acc_;
  std::vector<Successor> triples_;
  std::vector<int> chosen_alpha_;  // [z] → α_{a,z} during a lower backup; −1 = default_alpha_
  std::vector<double> q_;
  std::vector<Expansion> path_expansions_;
  std::vector<PomdpBelief> path_;

  std::int64_t num_backups_ = 0;
};

void Solver::BuildSuccessors() {
  succ_offset_.assign(static_cast<std::size_t>(A_) * S_ + 1, 0);
  for (int a = 0; a < A_; ++a)
    for (int s = 0; s < S_; ++s) {
      const std::size_t first = succ_.size();
      for (const SparseEntry& t : model_.transition[a][s]) {
        if (t.p <= 0.0) continue;
        for (const SparseEntry& o : model_.observation[a][t.index])
          if (o.p > 0.0) succ_.push_back({t.index, o.index, t.p * o.p});
      }
      std::sort(succ_.begin() + static_cast<std::ptrdiff_t>(first), succ_.end(),
                [](const Successor& x, const Successor& y) {
                  return x.observation != y.observation ? x.observation < y.observation
                                                        : x.next_state < y.next_state;
                });
      succ_offset_[a * S_ + s + 1] = static_cast<int>(succ_.size());
    }
}

double Solver::ValueScale() const {
  double max_abs = 0.0;
  for (const auto& row : model_.reward)
    for (double r : row) max_abs = std::max(max_abs, std::abs(r));
  return std::max(1.0, max_abs / (1.0 - gamma_));
}

void Solver::InitLowerBound() {
  alpha_cols_.assign(S_, {});
  const double tolerance = kIterationTolerance * ValueScale();
  double best_sum = -kInf;
  for (int a = 0; a < A_; ++a) {
    const auto& reward = model_.reward[a];
    const double min_reward = *std::min_element(reward.begin(), reward.end());
    std::vector<double> alpha(S_, min_reward / (1.0 - gamma_));
    for (int it = 0; it < kBlindMaxIterations; ++it) {
      double change = 0.0;
      for (int s = 0; s < S_; ++s) {
        // Gauss-Seidel with the self-loop solved exactly:
        // α(s) = (R + γ Σ_{s'≠s} T α(s')) / (1 − γ T(s,a,s)); from below the
        // fixed point every iterate stays below it, and absorbing states are
        // exact after one sweep.
        double v = reward[s];
        double self = 0.0;
        for (const SparseEntry& t : model_.transition[a][s]) {
          if (t.index == s)
            self += t.p;
          else
            v += gamma_ * t.p * alpha[t.index];
        }
        v /= 1.0 - gamma_ * self;
        change = std::max(change, std::abs(v - alpha[s]));
        alpha[s] = v;
      }
      if (change <= tolerance) break;
    }
    double sum = 0.0;
    for (double v : alpha) sum += v;
    if (sum > best_sum) {
      best_sum = sum;
      default_alpha_ = a;
    }
    AddAlpha(a, alpha, nullptr, {}, -1);
  }
}

Status Solver::InitUpperBound(PomdpSolution* out) {
  double max_reward = -kInf;
  for (const auto& row : model_.reward)
    for (double r : row) max_reward = std::max(max_reward, r);
  std::vector<double> q(static_cast<std::size_t>(S_) * A_, max_reward / (1.0 - gamma_));
  // An absorbing state (s → s under every action) has the exact FIB values
  // V(s) = max_a R(a,s)/(1−γ), Q(s,a) = R(a,s) + γ V(s): set them and never sweep them.
  std::vector<char> absorbing(S_, 0);
  for (int s = 0; s < S_; ++s) {
    bool all = true;
    double best = -kInf;
    for (int a = 0; a < A_ && all; ++a) {
      const auto& row = model_.transition[a][s];
      all = row.size() == 1 && row[0].index == s;
      best = std::max(best, model_.reward[a][s]);
    }
    if (!all) continue;
    absorbing[s] = 1;
    for (int a = 0; a < A_; ++a)
      q[static_cast<std::size_t>(s) * A_ + a] = model_.reward[a][s] + gamma_ * best / (1.0 - gamma_);
  }
  std::vector<double> acc(A_);
  const double tolerance = kIterationTolerance * ValueScale();
  while (out->fib_iterations < kFibMaxSweeps) {
    double change = 0.0;
    for (int s = 0; s < S_; ++s)
      for (int a = 0; a < A_ && !absorbing[s]; ++a) {
        double v = model_.reward[a][s];
        const Successor* it = SuccBegin(a, s);
        const Successor* end = SuccEnd(a, s);
        while (it != end) {
          const int z = it->observation;
          std::fill(acc.begin(), acc.end(), 0.0);
          for (; it != end && it->observation == z; ++it) {
            const double* q_next = q.data() + static_cast<std::size_t>(it->next_state) * A_;
            for (int a2 = 0; a2 < A_; ++a2) acc[a2] += it->p * q_next[a2];
          }
          v += gamma_ * *std::max_element(acc.begin(), acc.end());
        }
        double& current = q[static_cast<std::size_t>(s) * A_ + a];
        // The FIB operator is monotone and we start above its fixed point, so
        // v ≤ current up to rounding; min keeps every iterate an upper bound.
        change = std::max(change, current - v);
        current = std::min(current, v);
      }
    ++out->fib_iterations;
    if (change <= tolerance) {
      out->fib_converged = true;
      break;
    }
    if (limits_.stop) VANTAGE_RETURN_IF_ERROR(limits_.stop());
    if (WallCapPassed()) break;
  }
  std::vector<std::vector<double>> fib_q(S_, std::vector<double>(A_));
  for (int s = 0; s < S_; ++s)
    for (int a = 0; a < A_; ++a) fib_q[s][a] = q[static_cast<std::size_t>(s) * A_ + a];
  upper_ = PomdpUpperBound(std::move(fib_q));
  return Status::Ok();
}

double Solver::LowerValueAll(const SparseEntry* b, std::size_t n, int* argmax) {
  const int K = num_alpha();
  acc_.assign(K, 0.0);
  double* acc = acc_.data();
  for (std::size_t i = 0; i < n; ++i) {
    const double p = b[i].p;
    const double* col = alpha_cols_[b[i].index].data();
    for (int k = 0; k < K; ++k) acc[k] += p * col[k];
  }
  int best = 0;
  for (int k = 1; k < K; ++k)
    if (acc[k] > acc[best]) best = k;
  *argmax = best;
  return K > 0 ? acc[best] : -kInf;
}

double Solver::LowerValue(const SparseEntry* b, std::size_t n, int* argmax) {
  if (!mixed_) return LowerValueAll(b, n, argmax);
  // One observed part (a belief never spans two): only its vectors.
  const std::vector<int>& ids = group_alphas_[n > 0 ? GroupOf(b[0].index) : 0];
  const std::size_t K = ids.size();
  acc_.assign(K, 0.0);
  double* acc = acc_.data();
  const int* id = ids.data();
  for (std::size_t i = 0; i < n; ++i) {
    const double p = b[i].p;
    const double* col = alpha_cols_[b[i].index].data();
    for (std::size_t j = 0; j < K; ++j) acc[j] += p * col[id[j]];
  }
  std::size_t best = 0;
  for (std::size_t j = 1; j < K; ++j)
    if (acc[j] > acc[best]) best = j;
  *argmax = K > 0 ? id[best] : 0;
  return K > 0 ? acc[best] : -kInf;
}

void Solver::AddAlpha(int action, const std::vector<double>& values, const PomdpBelief* witness,
                      std::vector<int> successors, int group) {
  const int k = num_alpha();
  if (successors.empty()) successors.push_back(k);
  for (int s = 0; s < S_; ++s) alpha_cols_[s].push_back(values[s]);
  alpha_action_.push_back(action);
  alpha_witness_.push_back(witness != nullptr ? *witness : PomdpBelief{});
  alpha_successors_.push_back(std::move(successors));
  alpha_groups_.push_back(group < 0 ? std::vector<int>{} : std::vector<int>{group});
  if (group < 0) {
    for (auto& ids : group_alphas_) ids.push_back(k);
  } else {
    group_alphas_[group].push_back(k);
  }
}

void Solver::InitGroups() {
  mixed_ = !model_.observed_part.empty();
  int groups = 1;
  if (mixed_)
    for (int g : model_.observed_part) groups = std::max(groups, g + 1);
  group_alphas_.assign(groups, {});
}

void Solver::RebuildGroupLists() {
  for (auto& ids : group_alphas_) ids.clear();
  for (int k = 0; k < num_alpha(); ++k) {
    if (alpha_groups_[k].empty()) {
      for (auto& ids : group_alphas_) ids.push_back(k);
    } else {
      for (int g : alpha_groups_[k]) group_alphas_[g].push_back(k);
    }
  }
}

void Solver::Prune() {
  const int K = num_alpha();
  std::vector<char> keep(K, 0);
  std::unordered_multimap<std::uint64_t, int> seen;  // witness hash → alpha index, to skip repeats
  auto keep_best_at = [&](const PomdpBelief& b) {
    int k = 0;
    if (!mixed_) {
      LowerValue(b.entries.data(), b.entries.size(), &k);
    } else {
      // The best of all vectors here serves this part from now on.
      LowerValueAll(b.entries.data(), b.entries.size(), &k);
      std::vector<int>& groups = alpha_groups_[k];
      const int g = GroupOf(b.entries.front().index);
      if (!groups.empty() && std::find(groups.begin(), groups.end(), g) == groups.end()) groups.push_back(g);
    }
    keep[k] = 1;
  };
  for (const PomdpRoot& root : roots_) keep_best_at(root.belief);
  for (int k = 0; k < K; ++k) {
    const PomdpBelief& w = alpha_witness_[k];
    if (w.entries.empty()) continue;
    const std::uint64_t hash = HashEntries(w.entries.data(), w.entries.size());
    bool repeat = false;
    const auto range = seen.equal_range(hash);
    for (auto it = range.first; it != range.second && !repeat; ++it)
      repeat = SameEntries(alpha_witness_[it->second].entries, w.entries);
    if (repeat) continue;
    seen.emplace(hash, k);
    keep_best_at(w);
  }
  // Keep the plans of the kept vectors whole, so acting greedily on the
  // pruned set still earns at least V̲(b) (each step's vector is dominated at
  // the next belief by its successor, which stays).
  keep[default_alpha_] = 1;
  std::vector<int> stack;
  for (int k = 0; k < K; ++k)
    if (keep[k]) stack.push_back(k);
  while (!stack.empty()) {
    const int k = stack.back();
    stack.pop_back();
    for (int next : alpha_successors_[k])
      if (!keep[next]) {
        keep[next] = 1;
        stack.push_back(next);
      }
  }
  std::vector<int> new_index(K, -1);
  int kept = 0;
  for (int k = 0; k < K; ++k)
    if (keep[k]) new_index[k] = kept++;
  for (int k = 0; k < K; ++k) {
    const int to = new_index[k];
    if (to < 0) continue;
    if (to != k) {  // (a self-move would empty the vectors)
      for (int s = 0; s < S_; ++s) alpha_cols_[s][to] = alpha_cols_[s][k];
      alpha_action_[to] = alpha_action_[k];
      alpha_witness_[to] = std::move(alpha_witness_[k]);
      alpha_successors_[to] = std::move(alpha_successors_[k]);
      alpha_groups_[to] = std::move(alpha_groups_[k]);
    }
    for (int& next : alpha_successors_[to]) next = new_index[next];
  }
  default_alpha_ = new_index[default_alpha_];
  for (int s = 0; s < S_; ++s) alpha_cols_[s].resize(kept);
  alpha_action_.resize(kept);
  alpha_witness_.resize(kept);
  alpha_successors_.resize(kept);
  alpha_groups_.resize(kept);
  RebuildGroupLists();
  next_prune_size_ = std::max(kMinPruneSize, 2 * kept);
}

void Solver::Expand(const PomdpBelief& b, Expansion* e) {
  e->actions.resize(A_);
  e->branches.clear();
  e->entries.clear();
  for (int a = 0; a < A_; ++a) {
    Expansion::Action& act = e->actions[a];
    act.reward = b.Dot(model_.reward[a]);
    act.branch_begin = static_cast<int>(e->branches.size());
    triples_.clear();
    for (const SparseEntry& be : b.entries)
      for (const Successor* it = SuccBegin(a, be.index); it != SuccEnd(a, be.index); ++it)
        triples_.push_back({it->next_state, it->observation, be.p * it->p});
    std::sort(triples_.begin(), triples_.end(), [](const Successor& x, const Successor& y) {
      return x.observation != y.observation ? x.observation < y.observation : x.next_state < y.next_state;
    });
    for (const Successor& t : triples_) {
      if (e->branches.size() == static_cast<std::size_t>(act.branch_begin) ||
          e->branches.back().observation != t.observation) {
        const int at = static_cast<int>(e->entries.size());
        e->branches.push_back({t.observation, 0.0, at, at});
      }
      Expansion::Branch& branch = e->branches.back();
      if (branch.end > branch.begin && e->entries.back().index == t.next_state) {
        e->entries.back().p += t.p;
      } else {
        e->entries.push_back({t.next_state, t.p});
        ++branch.end;
      }
      branch.probability += t.p;
    }
    act.branch_end = static_cast<int>(e->branches.size());
  }
}

void Solver::BackupUpper(const PomdpBelief& b, const Expansion& e, std::vector<double>* q) {
  q->assign(A_, 0.0);
  double best = -kInf;
  for (int a = 0; a < A_; ++a) {
    const Expansion::Action& act = e.actions[a];
    double future = 0.0;
    for (int i = act.branch_begin; i < act.branch_end; ++i) {
      const Expansion::Branch& br = e.branches[i];
      // V̄ is homogeneous: V̄(b_z) = P(z) V̄(τ(b,a,z)).
      future += upper_.Value(e.entries.data() + br.begin, static_cast<std::size_t>(br.end - br.begin));
    }
    (*q)[a] = act.reward + gamma_ * future;
    best = std::max(best, (*q)[a]);
  }
  upper_.Update(b, best);
}

void Solver::BackupLower(const PomdpBelief& b, const Expansion& e) {
  int best_action = 0;
  double best = -kInf;
  for (int a = 0; a < A_; ++a) {
    const Expansion::Action& act = e.actions[a];
    double future = 0.0;
    for (int i = act.branch_begin; i < act.branch_end; ++i) {
      const Expansion::Branch& br = e.branches[i];
      int k = 0;
      future += LowerValue(e.entries.data() + br.begin, static_cast<std::size_t>(br.end - br.begin), &k);
    }
    const double q = act.reward + gamma_ * future;
    if (q > best) {
      best = q;
      best_action = a;
    }
  }
  const double current = LowerValue(b);
  if (!(best > current + kImprovementTolerance * std::max(1.0, std::abs(current)))) return;
  if (num_alpha() >= options_.max_alpha_vectors) {
    Prune();
    if (num_alpha() >= options_.max_alpha_vectors) {
      alpha_limit_reached_ = true;
      return;
    }
  }
  // α_{a,z} for the best action (found again: a prune renumbers the vectors).
  const Expansion::Action& act = e.actions[best_action];
  for (int i = act.branch_begin; i < act.branch_end; ++i) {
    const Expansion::Branch& br = e.branches[i];
    LowerValue(e.entries.data() + br.begin, static_cast<std::size_t>(br.end - br.begin),
               &chosen_alpha_[br.observation]);
  }
  // Over every state (a whole plan, valid at every part), listed for the
  // witness's part.
  const int group = mixed_ ? GroupOf(b.entries.front().index) : 0;
  std::vector<double> alpha(S_);
  std::vector<int> successors;
  bool uses_default = false;
  for (int s = 0; s < S_; ++s) {
    double v = model_.reward[best_action][s];
    for (const Successor* it = SuccBegin(best_action, s); it != SuccEnd(best_action, s); ++it) {
      int k = chosen_alpha_[it->observation];
      if (k < 0) {
        k = default_alpha_;
        uses_default = true;
      }
      v += gamma_ * it->p * alpha_cols_[it->next_state][k];
    }
    alpha[s] = v;
  }
  for (int i = act.branch_begin; i < act.branch_end; ++i) {
    int& k = chosen_alpha_[e.branches[i].observation];
    successors.push_back(k);
    k = -1;
  }
  if (uses_default) successors.push_back(default_alpha_);
  std::sort(successors.begin(), successors.end());
  successors.erase(std::unique(successors.begin(), successors.end()), successors.end());
  AddAlpha(best_action, alpha, &b, std::move(successors), group);
}

int Solver::ArgmaxWithTies(const std::vector<double>& values) {
  const double best = *std::max_element(values.begin(), values.end());
  const double tolerance = kImprovementTolerance * std::max(1.0, std::abs(best));
  int ties = 0;
  for (double v : values) ties += v >= best - tolerance ? 1 : 0;
  int pick = static_cast<int>(engine_() % static_cast<std::uint64_t>(ties));
  for (int i = 0; i < static_cast<int>(values.size()); ++i)
    if (values[i] >= best - tolerance && pick-- == 0) return i;
  return 0;
}

void Solver::RootBounds(std::vector<double>* lower, std::vector<double>* upper) {
  lower->resize(roots_.size());
  upper->resize(roots_.size());
  for (std::size_t r = 0; r < roots_.size(); ++r) {
    (*lower)[r] = LowerValue(roots_[r].belief);
    (*upper)[r] = upper_.Value(roots_[r].belief);
  }
}

void Solver::Trial(const PomdpBelief& root, double epsilon) {
  path_.clear();
  PomdpBelief b = root;
  std::vector<double> child_excess;
  for (int t = 0;; ++t) {
    const double gap = upper_.Value(b) - LowerValue(b);
    if (gap <= epsilon * std::pow(gamma_, -t) || t >= options_.max_trial_depth || WallCapPassed()) break;
    if (static_cast<int>(path_expansions_.size()) <= t) path_expansions_.resize(t + 1);
    Expansion& e = path_expansions_[t];
    Expand(b, &e);
    BackupUpper(b, e, &q_);
    const int a = ArgmaxWithTies(q_);
    // HSVI2: the observation with the largest weighted excess uncertainty.
    const double child_target = epsilon * std::pow(gamma_, -(t + 1));
    const Expansion::Action& act = e.actions[a];
    child_excess.clear();
    for (int i = act.branch_begin; i < act.branch_end; ++i) {
      const Expansion::Branch& br = e.branches[i];
      const SparseEntry* entries = e.entries.data() + br.begin;
      const std::size_t n = static_cast<std::size_t>(br.end - br.begin);
      int k = 0;
      // Both bounds are homogeneous, so this is P(z) · gap(τ(b,a,z)).
      const double weighted_gap = upper_.Value(entries, n) - LowerValue(entries, n, &k);
      child_excess.push_back(weighted_gap - br.probability * child_target);
    }
    const Expansion::Branch& br = e.branches[act.branch_begin + ArgmaxWithTies(child_excess)];
    path_.push_back(std::move(b));
    b = PomdpBelief{};
    for (int i = br.begin; i < br.end; ++i)
      b.entries.push_back({e.entries[i].index, e.entries[i].p / br.probability});
  }
  for (int t = static_cast<int>(path_.size()) - 1; t >= 0; --t) {
    BackupLower(path_[t], path_expansions_[t]);
    BackupUpper(path_[t], path_expansions_[t], &q_);
    ++num_backups_;
    if (alpha_limit_reached_) break;
  }
}

Result<PomdpSolution> Solver::Run() {
  PomdpSolution out;
  BuildSuccessors();
  InitGroups();
  chosen_alpha_.assign(model_.num_observations, -1);
  InitLowerBound();
  VANTAGE_RETURN_IF_ERROR(InitUpperBound(&out));

  double total_weight = 0.0;
  for (const PomdpRoot& r : roots_) total_weight += r.weight;
  std::vector<double> lower, upper;
  auto sample = [&](bool always) {
    RootBounds(&lower, &upper);
    PomdpBoundsSample s{Elapsed(), num_backups_, 0.0, 0.0};
    for (std::size_t r = 0; r < roots_.size(); ++r) {
      s.lower += roots_[r].weight * lower[r] / total_weight;
      s.upper += roots_[r].weight * upper[r] / total_weight;
    }
    if (always || out.history.empty() || s.lower != out.history.back().lower ||
        s.upper != out.history.back().upper)
      out.history.push_back(s);
  };
  sample(true);

  for (;;) {
    // The root with the largest weighted excess gap.
    int root = -1;
    double best_excess = 0.0;
    for (std::size_t r = 0; r < roots_.size(); ++r) {
      const double excess = roots_[r].weight * (upper[r] - lower[r] - options_.target_gap);
      if (excess > best_excess) {
        best_excess = excess;
        root = static_cast<int>(r);
      }
    }
    // The order decides the reported stop when several hold at once; only
    // the wall-time cap is checked last, so that a budget met exactly as the
    // cap passes still counts as reproducible.
    if (root < 0) {
      out.stop = PomdpSolveStop::kConverged;
      break;
    }
    if (num_backups_ >= options_.max_backups) {
      out.stop = PomdpSolveStop::kBackupBudget;
      break;
    }
    if (alpha_limit_reached_) {
      out.stop = PomdpSolveStop::kAlphaVectorLimit;
      break;
    }
    if (upper_.num_points() >= options_.max_belief_points) {
      out.stop = PomdpSolveStop::kBeliefPointLimit;
      break;
    }
    if (WallCapPassed()) {
      out.stop = PomdpSolveStop::kWallTimeCap;
      break;
    }
    if (limits_.stop) VANTAGE_RETURN_IF_ERROR(limits_.stop());
    const double gap = upper[root] - lower[root];
    Trial(roots_[root].belief, std::max(options_.target_gap, options_.trial_gap_fraction * gap));
    ++out.num_trials;
    if (num_alpha() >= next_prune_size_) Prune();
    sample(false);
  }
  // A trial cut short by the cap, or a FIB cut short by it, makes the result
  // depend on the machine even if another stop came first.
  if (wall_cap_hit_) out.stop = PomdpSolveStop::kWallTimeCap;
  sample(true);

  out.lower = out.history.back().lower;
  out.upper = out.history.back().upper;
  out.root_lower = lower;
  out.root_upper = upper;
  out.elapsed_s = out.history.back().elapsed_s;
  out.num_backups = num_backups_;
  out.num_alpha_vectors = num_alpha();
  out.num_belief_points = upper_.num_points();
  out.policy.num_states = S_;
  out.policy.alpha_vectors.resize(num_alpha());
  for (int k = 0; k < num_alpha(); ++k) {
    AlphaVector& alpha = out.policy.alpha_vectors[k];
    alpha.action = alpha_action_[k];
    alpha.values.resize(S_);
    for (int s = 0; s < S_; ++s) alpha.values[s] = alpha_cols_[s][k];
  }
  out.upper_bound = std::move(upper_);
  return out;
}

}  // namespace

PomdpSize MeasurePomdp(const PomdpModel& model, const std::vector<PomdpRoot>& roots) {
  PomdpSize size;
  size.states = static_cast<std::size_t>(model.num_states);
  size.actions = static_cast<std::size_t>(model.num_actions);
  for (std::size_t a = 0; a < size.actions; ++a)
    for (std::size_t s = 0; s < size.states; ++s)
      for (const SparseEntry& t : model.transition[a][s]) size.successor_triples += model.observation[a][t.index].size();
  for (const PomdpRoot& r : roots) size.belief_support = std::max(size.belief_support, r.belief.entries.size());
  return size;
}

std::size_t EstimatePomdpSolveBytes(const PomdpSize& size, const PomdpSolverOptions& options) {
  const std::size_t S = size.states, A = size.actions;
  const std::size_t belief_bytes = size.belief_support * sizeof(SparseEntry) + sizeof(PomdpBelief);
  const std::size_t alpha = static_cast<std::size_t>(options.max_alpha_vectors);
  // Vectors, witnesses and successor lists, times 2 for vector growth.
  const std::size_t per_alpha = 2 * (S * sizeof(double) + belief_bytes + 4 * sizeof(int) + sizeof(std::vector<int>));
  // Points: the belief, its value, the index entries and the hash map node.
  const std::size_t per_point = 2 * (belief_bytes + 64);
  return size.successor_triples * sizeof(Successor) + (A + 1) * sizeof(int) * S +  // successor table and offsets
         3 * S * A * sizeof(double) +                                               // FIB in place, its copy, the planes
         alpha * per_alpha + static_cast<std::size_t>(options.max_belief_points) * per_point;
}

std::string FormatMiB(std::size_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.0f MiB", static_cast<double>(bytes) / (1 << 20));
  return text;
}

Result<PomdpSolution> SolvePomdp(const PomdpModel& model, const std::vector<PomdpRoot>& roots,
                                 const PomdpSolverOptions& options, const PomdpSolveLimits& limits) {
  VANTAGE_RETURN_IF_ERROR(model.Validate());
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (roots.empty()) return InvalidArgument("SolvePomdp needs at least one root belief");
  for (std::size_t r = 0; r < roots.size(); ++r) {
    const Status st = CheckBelief(roots[r].belief, model.num_states);
    if (!st.ok()) return InvalidArgument("root " + std::to_string(r) + ": " + st.message());
    if (!model.observed_part.empty())
      for (const SparseEntry& e : roots[r].belief.entries)
        if (model.observed_part[e.index] != model.observed_part[roots[r].belief.entries.front().index])
          return InvalidArgument("root " + std::to_string(r) +
                                 " spans two observed parts: a belief of a mixed-observability model knows its "
                                 "observed part");
    if (!(roots[r].weight > 0.0) || !std::isfinite(roots[r].weight))
      return InvalidArgument("root " + std::to_string(r) + " has weight " + std::to_string(roots[r].weight) +
                             ", must be > 0 and finite");
  }
  VANTAGE_RETURN_IF_ERROR(limits.Validate());
  if (limits.max_memory_bytes > 0) {
    const std::size_t need = EstimatePomdpSolveBytes(model, roots, options);
    if (need > limits.max_memory_bytes)
      return ResourceExhausted("the POMDP solve would need up to " + FormatMiB(need) + " (" + std::to_string(model.num_states) +
                               " states, " + std::to_string(model.num_actions) + " actions, up to " +
                               std::to_string(options.max_alpha_vectors) + " alpha vectors), over its bound of " +
                               FormatMiB(limits.max_memory_bytes));
  }
  Solver solver(model, roots, options, limits);
  return solver.Run();
}

Result<PomdpSolution> SolvePomdp(const PomdpModel& model, const PomdpSolverOptions& options,
                                 const PomdpSolveLimits& limits) {
  VANTAGE_RETURN_IF_ERROR(model.Validate());
  return SolvePomdp(model, {PomdpRoot{PomdpBelief::FromDense(model.initial_belief), 1.0}}, options, limits);
}

}  // namespace vantage
