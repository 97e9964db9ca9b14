#include "core/active/pomdp.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace vantage {
namespace {

// Checks one sparse probability row over [0, size): indices in range and
// unique, every p in [0, 1], Σ p = 1 within kPomdpProbabilityTolerance.
Status CheckRow(const std::vector<SparseEntry>& row, int size, const std::string& name,
                const char* index_name) {
  std::vector<int> seen;
  seen.reserve(row.size());
  double sum = 0.0;
  for (const SparseEntry& e : row) {
    if (e.index < 0 || e.index >= size)
      return InvalidArgument(name + " has " + index_name + " index " + std::to_string(e.index) +
                             " outside [0, " + std::to_string(size) + ")");
    if (!std::isfinite(e.p) || e.p < 0.0 || e.p > 1.0)
      return InvalidArgument(name + " has probability " + std::to_string(e.p) + " for " + index_name +
                             "=" + std::to_string(e.index) + ", outside [0, 1]");
    seen.push_back(e.index);
    sum += e.p;
  }
  std::sort(seen.begin(), seen.end());
  if (std::adjacent_find(seen.begin(), seen.end()) != seen.end())
    return InvalidArgument(name + " repeats an index");
  if (std::abs(sum - 1.0) > kPomdpProbabilityTolerance)
    return InvalidArgument(name + " sums to " + std::to_string(sum) + ", not 1");
  return Status::Ok();
}

Status CheckNames(const std::vector<std::string>& names, int count, const char* what) {
  if (!names.empty() && static_cast<int>(names.size()) != count)
    return InvalidArgument(std::string(what) + " has " + std::to_string(names.size()) + " names for " +
                           std::to_string(count) + " entries");
  return Status::Ok();
}

}  // namespace

namespace {

// The observed part of s' must follow from (observed part of s, a, z).
Status CheckObservedPart(const PomdpModel& m) {
  if (m.observed_part.empty()) return Status::Ok();
  if (static_cast<int>(m.observed_part.size()) != m.num_states)
    return InvalidArgument("observed_part has " + std::to_string(m.observed_part.size()) + " entries, expected " +
                           std::to_string(m.num_states));
  int groups = 0;
  for (int s = 0; s < m.num_states; ++s) {
    if (m.observed_part[s] < 0 || m.observed_part[s] >= m.num_states)
      return InvalidArgument("observed_part[" + std::to_string(s) + "] = " + std::to_string(m.observed_part[s]) +
                             " is outside [0, num_states)");
    groups = std::max(groups, m.observed_part[s] + 1);
  }
  // next[(g · A + a) · Z + z] = the observed part after (g, a, z), −1 = not seen yet.
  std::vector<int> next(static_cast<std::size_t>(groups) * m.num_actions * m.num_observations, -1);
  for (int a = 0; a < m.num_actions; ++a)
    for (int s = 0; s < m.num_states; ++s)
      for (const SparseEntry& t : m.transition[a][s]) {
        if (t.p <= 0) continue;
        for (const SparseEntry& o : m.observation[a][t.index]) {
          if (o.p <= 0) continue;
          const int g = m.observed_part[s], g2 = m.observed_part[t.index];
          int& seen = next[(static_cast<std::size_t>(g) * m.num_actions + a) * m.num_observations + o.index];
          if (seen < 0) seen = g2;
          if (seen != g2)
            return InvalidArgument("observed_part is not observed: from observed part " + std::to_string(g) +
                                   ", action " + std::to_string(a) + " and observation " + std::to_string(o.index) +
                                   " the next state's observed part may be " + std::to_string(seen) + " or " +
                                   std::to_string(g2));
        }
      }
  return Status::Ok();
}

}  // namespace

Status PomdpModel::Validate() const {
  if (num_states < 1) return InvalidArgument("num_states must be >= 1 (got " + std::to_string(num_states) + ")");
  if (num_actions < 1) return InvalidArgument("num_actions must be >= 1 (got " + std::to_string(num_actions) + ")");
  if (num_observations < 1)
    return InvalidArgument("num_observations must be >= 1 (got " + std::to_string(num_observations) + ")");
  if (!(discount > 0.0 && discount < 1.0))
    return InvalidArgument("discount must be in (0, 1) (got " + std::to_string(discount) + ")");
  if (static_cast<int>(transition.size()) != num_actions)
    return InvalidArgument("transition has " + std::to_string(transition.size()) + " actions, expected " +
                           std::to_string(num_actions));
  if (static_cast<int>(observation.size()) != num_actions)
    return InvalidArgument("observation has " + std::to_string(observation.size()) + " actions, expected " +
                           std::to_string(num_actions));
  if (static_cast<int>(reward.size()) != num_actions)
    return InvalidArgument("reward has " + std::to_string(reward.size()) + " actions, expected " +
                           std::to_string(num_actions));
  for (int a = 0; a < num_actions; ++a) {
    const std::string as = std::to_string(a);
    if (static_cast<int>(transition[a].size()) != num_states)
      return InvalidArgument("transition[a=" + as + "] has " + std::to_string(transition[a].size()) +
                             " rows, expected " + std::to_string(num_states));
    if (static_cast<int>(observation[a].size()) != num_states)
      return InvalidArgument("observation[a=" + as + "] has " + std::to_string(observation[a].size()) +
                             " rows, expected " + std::to_string(num_states));
    if (static_cast<int>(reward[a].size()) != num_states)
      return InvalidArgument("reward[a=" + as + "] has " + std::to_string(reward[a].size()) +
                             " entries, expected " + std::to_string(num_states));
    for (int s = 0; s < num_states; ++s) {
      VANTAGE_RETURN_IF_ERROR(CheckRow(transition[a][s], num_states,
                                       "transition[a=" + as + "][s=" + std::to_string(s) + "]", "s'"));
      VANTAGE_RETURN_IF_ERROR(CheckRow(observation[a][s], num_observations,
                                       "observation[a=" + as + "][s'=" + std::to_string(s) + "]", "z"));
      if (!std::isfinite(reward[a][s]))
        return InvalidArgument("reward[a=" + as + "][s=" + std::to_string(s) + "] is not finite");
    }
  }
  VANTAGE_RETURN_IF_ERROR(CheckNames(state_names, num_states, "state_names"));
  VANTAGE_RETURN_IF_ERROR(CheckNames(action_names, num_actions, "action_names"));
  VANTAGE_RETURN_IF_ERROR(CheckNames(observation_names, num_observations, "observation_names"));
  if (static_cast<int>(initial_belief.size()) != num_states)
    return InvalidArgument("initial_belief has " + std::to_string(initial_belief.size()) + " entries, expected " +
                           std::to_string(num_states));
  std::vector<SparseEntry> b0;
  for (int s = 0; s < num_states; ++s) b0.push_back({s, initial_belief[s]});
  VANTAGE_RETURN_IF_ERROR(CheckRow(b0, num_states, "initial_belief", "s"));
  return CheckObservedPart(*this);
}

PomdpBelief PomdpBelief::FromDense(const std::vector<double>& dense) {
  PomdpBelief b;
  for (int s = 0; s < static_cast<int>(dense.size()); ++s)
    if (dense[s] > 0.0) b.entries.push_back({s, dense[s]});
  return b;
}

PomdpBelief PomdpBelief::PointMass(int state) { return PomdpBelief{{{state, 1.0}}}; }

std::vector<double> PomdpBelief::ToDense(int num_states) const {
  std::vector<double> dense(num_states, 0.0);
  for (const SparseEntry& e : entries)
    if (e.index >= 0 && e.index < num_states) dense[e.index] = e.p;
  return dense;
}

double PomdpBelief::Dot(const std::vector<double>& v) const {
  double sum = 0.0;
  for (const SparseEntry& e : entries) sum += e.p * v[e.index];
  return sum;
}

Status CheckBelief(const PomdpBelief& b, int num_states) {
  if (b.entries.empty()) return InvalidArgument("belief has no entries");
  double sum = 0.0;
  int previous = -1;
  for (const SparseEntry& e : b.entries) {
    if (e.index < 0 || e.index >= num_states)
      return InvalidArgument("belief has state index " + std::to_string(e.index) + " outside [0, " +
                             std::to_string(num_states) + ")");
    if (e.index <= previous) return InvalidArgument("belief indices must be strictly increasing");
    if (!std::isfinite(e.p) || e.p <= 0.0 || e.p > 1.0)
      return InvalidArgument("belief has p=" + std::to_string(e.p) + " for state " + std::to_string(e.index) +
                             ", outside (0, 1]");
    previous = e.index;
    sum += e.p;
  }
  if (std::abs(sum - 1.0) > kPomdpProbabilityTolerance)
    return InvalidArgument("belief sums to " + std::to_string(sum) + ", not 1");
  return Status::Ok();
}

Result<BeliefUpdate> UpdateBelief(const PomdpModel& model, const PomdpBelief& b, int a, int z) {
  if (a < 0 || a >= model.num_actions)
    return InvalidArgument("action " + std::to_string(a) + " outside [0, " + std::to_string(model.num_actions) + ")");
  if (z < 0 || z >= model.num_observations)
    return InvalidArgument("observation " + std::to_string(z) + " outside [0, " +
                           std::to_string(model.num_observations) + ")");
  VANTAGE_RETURN_IF_ERROR(CheckBelief(b, model.num_states));
  // Unnormalised posterior mass per next state, merged after sorting.
  std::vector<SparseEntry> mass;
  for (const SparseEntry& e : b.entries)
    for (const SparseEntry& t : model.transition[a][e.index]) {
      double o = 0.0;
      for (const SparseEntry& oz : model.observation[a][t.index])
        if (oz.index == z) o = oz.p;
      if (o > 0.0 && t.p > 0.0) mass.push_back({t.index, e.p * t.p * o});
    }
  std::sort(mass.begin(), mass.end(), [](const SparseEntry& x, const SparseEntry& y) { return x.index < y.index; });
  BeliefUpdate out;
  for (const SparseEntry& m : mass) {
    if (!out.posterior.entries.empty() && out.posterior.entries.back().index == m.index)
      out.posterior.entries.back().p += m.p;
    else
      out.posterior.entries.push_back(m);
    out.observation_probability += m.p;
  }
  if (!(out.observation_probability > 0.0))
    return FailedPrecondition("observation " + std::to_string(z) + " has probability 0 after action " +
                              std::to_string(a) + " from this belief");
  for (SparseEntry& e : out.posterior.entries) e.p /= out.observation_probability;
  return out;
}

}  // namespace vantage
