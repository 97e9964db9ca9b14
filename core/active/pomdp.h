#pragma once
// A general discrete POMDP (S, A, Z, T, O, R, γ, b0) with sparse transition and
// observation rows, sparse beliefs and the Bayes belief update.
//
// Conventions (Kaelbling, Littman & Cassandra 1998):
//   T(s, a, s')  = transition[a][s]   → entries (s', p)
//   O(a, s', z)  = observation[a][s'] → entries (z, p): the observation seen
//                  after arriving in s' by action a
//   R(a, s)      = reward[a][s]: the expected immediate reward of a in s
//                  (costs are negative rewards)
// The value of a policy is E[Σ_t γ^t R(a_t, s_t)].
//
// Beliefs are sparse: in the active-recognition model the viewpoint part of
// the state is known, so a belief over 295 states has at most 7 nonzeros.
// Every belief operation here costs O(nonzeros × successors), never O(|S|).

#include <string>
#include <vector>

#include "core/common/status.h"

namespace vantage {

// One nonzero of a sparse distribution or vector.
struct SparseEntry {
  int index = 0;   // state, next state or observation index
  double p = 0.0;  // probability (or value)
};

// Row sums and belief sums may differ from 1 by at most this much.
inline constexpr double kPomdpProbabilityTolerance = 1e-6;

struct PomdpModel {
  int num_states = 0;        // |S| ≥ 1
  int num_actions = 0;       // |A| ≥ 1
  int num_observations = 0;  // |Z| ≥ 1
  double discount = 0.95;    // γ in (0, 1)
  std::vector<std::vector<std::vector<SparseEntry>>> transition;   // [a][s] → (s', p)
  std::vector<std::vector<std::vector<SparseEntry>>> observation;  // [a][s'] → (z, p)
  std::vector<std::vector<double>> reward;                         // [a][s] expected immediate reward
  // Optional names; empty = numbered. When given, one per state/action/observation.
  std::vector<std::string> state_names, action_names, observation_names;
  std::vector<double> initial_belief;  // dense over states, sums to 1
  // Mixed observability (Ong, Png, Hsu & Lee 2010), optional: the fully
  // observed part of each state (e.g. the camera's viewpoint), a value ≥ 0
  // per state; empty = none. It must be known after every step: the observed
  // part of s' is decided by the observed part of s, the action and the
  // observation. The solver then keeps its alpha vectors per observed value
  // and computes each over that value's states only. The .pomdp export does
  // not carry it (SARSOP reads the plain model).
  std::vector<int> observed_part;

  // OK, or INVALID_ARGUMENT naming the first problem: a count < 1, an array of
  // the wrong size, an index out of range or repeated within a row, a
  // probability outside [0, 1] or not finite, a T or O row whose sum differs
  // from 1 by more than kPomdpProbabilityTolerance (the message names the row
  // as "transition[a=..][s=..]" or "observation[a=..][s'=..]"), a non-finite
  // reward, a bad initial belief, γ outside (0, 1), or an observed_part of
  // the wrong size, with a negative value, or not decided by (observed part
  // of s, a, z).
  Status Validate() const;
};

// A sparse belief: entries sorted by strictly increasing state index, every
// p > 0, Σ p = 1.
struct PomdpBelief {
  std::vector<SparseEntry> entries;

  // Keeps the positive entries of a dense distribution (no renormalisation).
  static PomdpBelief FromDense(const std::vector<double>& dense);
  // Point mass on one state.
  static PomdpBelief PointMass(int state);
  std::vector<double> ToDense(int num_states) const;
  // Σ_s b(s) v[s] over the nonzeros. Precondition: indices < v.size().
  double Dot(const std::vector<double>& v) const;
};

// OK, or INVALID_ARGUMENT if b is empty, has an index outside [0, num_states),
// unsorted or repeated indices, a p ≤ 0 or > 1 or not finite, or a sum that
// differs from 1 by more than kPomdpProbabilityTolerance.
Status CheckBelief(const PomdpBelief& b, int num_states);

struct BeliefUpdate {
  PomdpBelief posterior;                  // b' = τ(b, a, z)
  double observation_probability = 0.0;  // P(z | b, a)
};

// Bayes filter: b'(s') ∝ O(a, s', z) Σ_s T(s, a, s') b(s), and
// P(z | b, a) = Σ_s' O(a, s', z) Σ_s T(s, a, s') b(s).
// Precondition: model.Validate() is OK (not rechecked: this runs per step).
// INVALID_ARGUMENT for a or z out of range or a belief that fails CheckBelief;
// FAILED_PRECONDITION if P(z | b, a) = 0 (z cannot be observed).
Result<BeliefUpdate> UpdateBelief(const PomdpModel& model, const PomdpBelief& b, int a, int z);

}  // namespace vantage
