#pragma once
// A point-based POMDP solver that keeps a lower and an upper bound on the
// optimal value V* and refines both along heuristic trials: the search of
// HSVI2 (Smith & Simmons 2005, "Point-based POMDP algorithms: improved
// analysis and implementation") with ideas from SARSOP (Kurniawati, Hsu & Lee
// 2008): a trial precision tied to the current root gap, and pruning of alpha
// vectors at sampled beliefs. Written for sparse beliefs (the
// active-recognition model: 295 states, ≤ 7 nonzeros per belief).
//
// Lower bound V̲(b) = max_k α_k·b over alpha vectors, each the value of a
// conditional plan starting with its action. Initialised with the blind
// policies: for each action a, α_a = the value of repeating a forever,
// iterated α ← R_a + γ T_a α (Gauss-Seidel, self-loops solved exactly, so an
// absorbing state is exact at once) from the constant min_s R(a,s)/(1−γ);
// every iterate stays below the fixed point.
// Point-based backup at b (Pineau et al. 2003):
//   α_{a,z} = argmax_k α_k·τ(b,a,z),
//   α_a(s)  = R(a,s) + γ Σ_{s',z} T(s,a,s') O(a,s',z) α_{a,z}(s'),
// keeping α_a for the a with the largest α_a·b if it raises V̲(b). For an
// observation of probability 0 at b any vector is valid; we use the blind
// vector with the largest sum.
//
// Upper bound V̄. Corner values from the Fast Informed Bound (Hauskrecht 2000):
//   Q(s,a) = R(a,s) + γ Σ_z max_a' Σ_s' T(s,a,s') O(a,s',z) Q(s',a'),
// iterated in place from the constant max R/(1−γ) (every iterate is an upper
// bound, so a sweep cut short by the wall-time cap is still one), with
// absorbing states (s → s under every action) set exactly:
// Q(s,a) = R(a,s) + γ max_a' R(a',s)/(1−γ). C(s) = max_a Q(s,a). PomdpBelief points (b_i, v_i) are interpolated by
// the sawtooth rule (Hauskrecht 2000; HSVI):
//   V̄(b) = min( C·b, min_i [ C·b + φ_i (v_i − C·b_i) ], max_a Q_a·b ),
//   φ_i  = min_{s: b_i(s)>0} b(s)/b_i(s),
// where the last term (the FIB planes themselves, also an upper bound) is our
// addition to HSVI2's corner-only initialisation. A point only matters when
// supp(b_i) ⊆ supp(b), so points are indexed by their smallest state. Upper
// backup: V̄(b) ← max_a [R_a·b + γ Σ_z P(z|b,a) V̄(τ(b,a,z))], stored as a
// point when it lowers V̄(b).
//
// Trials (HSVI2). From the root r with the largest weighted excess gap,
// with trial precision ε = max(target_gap, trial_gap_fraction · gap(r))
// (SARSOP-like: early trials are shallow), at depth t:
//   stop if V̄(b) − V̲(b) ≤ ε γ^{-t} or t = max_trial_depth;
//   a* = argmax_a Q̄(b,a) (the upper bound's greedy action),
//   z* = argmax_z P(z|b,a*) [gap(τ(b,a*,z)) − ε γ^{-(t+1)}],
// then both bounds are backed up at every belief of the path in reverse.
// Pruning (SARSOP-like, at sampled beliefs): whenever the set doubles, and
// when it reaches max_alpha_vectors, a vector is kept only if it is the
// maximum at a root or at the witness belief of some vector (the belief it
// was backed up at), or if it is an α_{a,z} of a kept vector's plan (kept
// transitively). The last rule departs from plain "max at a point" pruning: it
// keeps acting greedily on the policy worth at least V̲(b) (each step's
// α_{a,z} stays available at the next belief), which pruning plans apart
// loses — on a 295-state test model the greedy policy fell from −1.40 to
// −2.03 against a bound of −1.66.
//
// Mixed observability (PomdpModel::observed_part; Ong, Png, Hsu & Lee 2010):
// a belief lies in one observed part and is evaluated only against the
// vectors listed for that part (plus the blind vectors, listed for all). A
// backed-up vector is still a whole plan over all states; it is listed for its
// witness's part, and every prune lists the best of all vectors at each
// witness for that witness's part, so plans found in one part serve others.
// The upper bound needs no change: a sawtooth point only informs beliefs whose
// support contains its own, i.e. beliefs of its part.
//
// Budgets: max_backups decides the result (checked between trials, so the
// same inputs give the same policy bytes on any machine); the wall-time cap,
// the memory bound and the stop check of PomdpSolveLimits only cut it short.
//
// Cost: all dot products run over a belief's nonzeros; for each (a, s) the
// reachable (s', z, T·O) triples are precomputed, sorted by (z, s'); alpha
// vectors are stored state-major so max_k α_k·b is |supp b| vector sweeps.
// A backup (both bounds at one belief) costs O(|A| · branches · (|Γ| + points
// in the bucket) · |supp b|): on a 295-state, 49-action model with 7-state
// beliefs, 1–2.5 ms with 1000–6000 vectors (one core, -O2). Tiger (γ = 0.95)
// reaches a root gap of 1e-3 in about 10 ms.

#include <cstddef>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/active/pomdp.h"
#include "core/common/status.h"

namespace vantage {

// The value of a conditional plan that starts with `action`, one entry per state.
struct AlphaVector {
  int action = 0;
  std::vector<double> values;
};

// A value-function policy: V(b) = max_k α_k·b, act with the argmax's action.
struct PomdpPolicy {
  int num_states = 0;
  std::vector<AlphaVector> alpha_vectors;

  // max_k α_k·b; −∞ without vectors, NaN if b has a state index outside
  // [0, num_states).
  double Value(const PomdpBelief& b) const;
  // The action of the best vector at b; −1 without vectors or for a bad index.
  // Ties go to the first vector.
  int BestAction(const PomdpBelief& b) const;
  // The same, over the vectors whose action is allowed (allowed_actions[a];
  // actions beyond its size are not allowed); −1 if none is. This is how a
  // caller forbids an action, e.g. revisiting a viewpoint.
  int BestAction(const PomdpBelief& b, const std::vector<bool>& allowed_actions) const;
};

// The upper bound V̄ described above: FIB planes and corner values plus
// sawtooth-interpolated belief points.
class PomdpUpperBound {
 public:
  PomdpUpperBound() = default;
  // fib_q[s][a] = Q(s, a) of the Fast Informed Bound (or any upper bound on Q*).
  explicit PomdpUpperBound(std::vector<std::vector<double>> fib_q);

  // V̄(b). Precondition: indices in [0, num_states()), Σ b = 1 (the rule is
  // homogeneous, so an unnormalised b gives the scaled value).
  double Value(const PomdpBelief& b) const;
  // The same over n sparse entries sorted by state.
  double Value(const SparseEntry* entries, std::size_t n) const;
  // Records the upper bound v at b (a point, or a corner for a point mass).
  // Returns true if it lowers V̄(b).
  bool Update(const PomdpBelief& b, double v);

  int num_states() const { return static_cast<int>(corner_.size()); }
  int num_points() const { return static_cast<int>(points_.size()); }
  const std::vector<double>& corner_values() const { return corner_; }

 private:
  struct Point {
    PomdpBelief belief;
    double value = 0.0;
  };
  // The point at exactly b, or −1.
  int FindPoint(const PomdpBelief& b, std::uint64_t hash) const;

  int num_actions_ = 0;
  std::vector<double> fib_q_;   // [s * num_actions_ + a]
  std::vector<double> corner_;  // C(s)
  std::vector<Point> points_;
  std::vector<std::vector<int>> by_first_state_;  // [s] → points whose smallest state is s
  std::unordered_multimap<std::uint64_t, int> by_hash_;
};

// What decides the result. A solve with the same model, roots, options and
// seed gives the same policy bytes on any machine load: the budget counts
// backups, not seconds.
struct PomdpSolverOptions {
  // The budget: the solve stops after the trial in which the number of
  // backups reaches this (≥ 1). One backup is both bounds at one belief.
  std::int64_t max_backups = 100000;
  double target_gap = 1e-3;      // stop when every root has V̄ − V̲ ≤ this (absolute, value units; > 0)
  int max_trial_depth = 100;     // steps per trial (≥ 1)
  std::uint64_t seed = 0;        // breaks ties between equally good actions/observations in trials
  int max_alpha_vectors = 20000; // stop (after pruning) when the lower bound reaches this many vectors (≥ 1)
  int max_belief_points = 200000;  // stop when the upper bound holds this many points (≥ 1)
  // Trial precision ε = max(target_gap, trial_gap_fraction · root gap), in (0, 1].
  double trial_gap_fraction = 0.5;
  Status Validate() const;
};

// What may cut a solve short without deciding its result: a wall-clock cap
// (a solve it stops is reported as kWallTimeCap and is not reproducible), a
// memory bound checked before solving, and a stop check (a client gone, a
// deadline passed).
struct PomdpSolveLimits {
  double max_seconds = 0;              // wall-clock cap for the whole solve; 0 = none
  std::size_t max_memory_bytes = 0;    // RESOURCE_EXHAUSTED before solving above EstimatePomdpSolveBytes; 0 = none
  StopCheck stop;                      // polled between trials and FIB sweeps; a non-OK status ends the solve with it
  Status Validate() const;
};

// A root of the search and its weight (> 0) in the reported root value.
struct PomdpRoot {
  PomdpBelief belief;
  double weight = 1.0;
};

// Weighted-mean root bounds at one moment of the solve.
struct PomdpBoundsSample {
  double elapsed_s = 0.0;
  std::int64_t backups = 0;  // backups done by then (the deterministic clock)
  double lower = 0.0;
  double upper = 0.0;
};

enum class PomdpSolveStop {
  kConverged,         // every root's gap ≤ target_gap
  kBackupBudget,      // max_backups reached
  kAlphaVectorLimit,  // max_alpha_vectors reached even after pruning
  kBeliefPointLimit,  // max_belief_points reached
  kWallTimeCap,       // PomdpSolveLimits::max_seconds elapsed: the only stop that depends on the machine
};
// "converged", "backup budget", ...
const char* PomdpSolveStopName(PomdpSolveStop stop);

struct PomdpSolution {
  PomdpPolicy policy;            // the lower bound's alpha vectors
  PomdpUpperBound upper_bound;   // V̄, for reporting gaps at any belief
  double lower = 0.0;            // Σ_r w_r V̲(b_r) / Σ_r w_r
  double upper = 0.0;            // Σ_r w_r V̄(b_r) / Σ_r w_r
  std::vector<double> root_lower, root_upper;  // per root, in input order
  // (elapsed, lower, upper) after initialisation, after every trial that
  // changed a bound, and at the end. lower never decreases, upper never increases.
  std::vector<PomdpBoundsSample> history;
  PomdpSolveStop stop = PomdpSolveStop::kBackupBudget;
  double elapsed_s = 0.0;
  std::int64_t num_trials = 0;
  std::int64_t num_backups = 0;  // beliefs at which both bounds were backed up
  int num_alpha_vectors = 0;
  int num_belief_points = 0;     // upper-bound points
  int fib_iterations = 0;        // FIB sweeps done
  bool fib_converged = false;    // false if the FIB was cut short by the wall-time cap (still an upper bound)
  // True unless the wall-time cap stopped the solve: then the same inputs
  // give the same policy on any machine.
  bool reproducible() const { return stop != PomdpSolveStop::kWallTimeCap; }

  double UpperValue(const PomdpBelief& b) const { return upper_bound.Value(b); }
};

// What the solver's memory depends on.
struct PomdpSize {
  std::size_t states = 0, actions = 0;
  std::size_t successor_triples = 0;  // Σ_{a,s,s'∈T(s,a)} |O(a,s')|
  std::size_t belief_support = 1;     // nonzeros of the largest root belief
};
PomdpSize MeasurePomdp(const PomdpModel& model, const std::vector<PomdpRoot>& roots);
// An upper estimate of the solver's peak memory under these caps (the model
// itself not included): the successor table, the FIB, max_alpha_vectors
// vectors with their witnesses and max_belief_points points.
std::size_t EstimatePomdpSolveBytes(const PomdpSize& size, const PomdpSolverOptions& options);
inline std::size_t EstimatePomdpSolveBytes(const PomdpModel& model, const std::vector<PomdpRoot>& roots,
                                           const PomdpSolverOptions& options) {
  return EstimatePomdpSolveBytes(MeasurePomdp(model, roots), options);
}
// "123 MiB".
std::string FormatMiB(std::size_t bytes);

// Solves from several roots. INVALID_ARGUMENT for an invalid model, invalid
// options or limits, no roots, a root belief that fails CheckBelief or a
// weight ≤ 0 or not finite; RESOURCE_EXHAUSTED (naming the estimate and the
// bound) before solving when the estimate exceeds limits.max_memory_bytes;
// the stop check's status when it ends the solve.
Result<PomdpSolution> SolvePomdp(const PomdpModel& model, const std::vector<PomdpRoot>& roots,
                                 const PomdpSolverOptions& options, const PomdpSolveLimits& limits = {});
// Solves from the model's initial belief.
Result<PomdpSolution> SolvePomdp(const PomdpModel& model, const PomdpSolverOptions& options,
                                 const PomdpSolveLimits& limits = {});

}  // namespace vantage
