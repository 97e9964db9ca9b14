#pragma once
// View policies (dissertation sec. 5.7.1): each maps the current viewpoint,
// the visited set and the belief to the next viewpoint or to a decision.
//  - static:   one look, then the least-cost decision;
//  - random:   a random one of the closest unvisited viewpoints, stopping when
//              one hypothesis reaches `stop_probability` (0.6);
//  - greedy MI: the unvisited viewpoint maximising I(H; Z) / d(x, x'), with the
//              same stopping rule (sec. 5.7.1, "GMI");
//  - non-myopic: the POMDP of sec. 5.5 solved offline (active_pomdp.h), looked
//              up online (NonMyopicPolicy there).
// No policy revisits a viewpoint (the constraint of eq. 5.4); when every
// viewpoint has been visited a policy decides.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/active/belief.h"
#include "core/active/observation_model.h"
#include "core/common/random.h"
#include "core/common/status.h"

namespace vantage {

struct PolicyInput {
  int view = 0;                          // current planning viewpoint (already measured)
  const Belief* belief = nullptr;        // after the measurement at `view`
  const std::vector<bool>* visited = nullptr;  // per planning viewpoint
  int measurements = 0;                  // taken so far
};

struct PolicyAction {
  bool decide = false;
  int view = -1;        // next viewpoint when !decide
  int hypothesis = -1;  // decision when decide
};

enum class PolicyKind { kStatic, kRandom, kGreedyMi, kNonMyopic };
const char* PolicyKindName(PolicyKind kind);  // "static", "random", "greedy-mi", "non-myopic"
Result<PolicyKind> ParsePolicyKind(const std::string& name);

class ViewPolicy {
 public:
  virtual ~ViewPolicy() = default;
  virtual PolicyKind kind() const = 0;
  // Thread-safe (const); randomness only from `rng`.
  virtual PolicyAction Next(const PolicyInput& input, RandomEngine& rng) const = 0;
};

struct StoppingRule {
  double stop_probability = 0.6;  // decide once a hypothesis reaches this (sec. 5.7.1)
};

std::unique_ptr<ViewPolicy> MakeStaticPolicy(const ObservationModel& model);
// Among unvisited viewpoints, picks uniformly from those within `tie_factor`
// of the smallest path length from the current one (the lattice's nearest ring).
std::unique_ptr<ViewPolicy> MakeRandomPolicy(const ObservationModel& model, StoppingRule stop = {},
                                             double tie_factor = 1.25);
std::unique_ptr<ViewPolicy> MakeGreedyMiPolicy(const ObservationModel& model, StoppingRule stop = {});

// Decision helper shared by the policies: the least expected-cost hypothesis.
PolicyAction DecideNow(const ObservationModel& model, const Belief& belief);

// --- Episodes ---------------------------------------------------------------

// What the (real or simulated) sensor returns at a planning viewpoint: the
// observation z and the occlusion state ψ it was seen with, and the
// likelihood of z under every hypothesis for that camera.
struct Measurement {
  int z = 0;
  int psi = kNotOccluded;
  std::vector<double> likelihood;  // h(z | x, α, θ, ψ) per hypothesis
};
using MeasureFn = std::function<Result<Measurement>(int view)>;

struct EpisodeStep {
  int view = 0;
  int z = 0;
  int psi = 0;
  Belief belief;  // after this measurement
};

struct Episode {
  std::vector<EpisodeStep> steps;
  int decision = -1;
  double movement_cost = 0;     // Σ path lengths between successive viewpoints
  double measurement_cost = 0;  // d0 per measurement
  double decision_cost = 0;     // λ j_D(decision, truth), when the truth is known
  double total_cost() const { return movement_cost + measurement_cost + decision_cost; }
};

// Runs one episode: measure at `start_view`, then follow the policy until it
// decides. `truth` (or −1) fills decision_cost.
Result<Episode> RunEpisode(const ObservationModel& model, const ViewPolicy& policy, int start_view,
                           const MeasureFn& measure, int truth, RandomEngine& rng, const Belief& prior = {});

}  // namespace vantage
