#pragma once
// Features of sec. 6.3.1: "inverse distance transform features computed on
// the environment from the current distribution of poses", and template
// patches of that representation around each action as the observation z.
// n(z, u) is the feature vector of eq. 6.1 for action u.
//
// The feature map (one value per grid cell, per channel):
//  - idt(c)      = (1 / |P|) sum_{p in P} 1 / (1 + d_p(c)), the inverse
//                  distance transform averaged over the consistent pose set P,
//                  where d_p(c) is the Euclidean distance (in cells) from c
//                  to the nearest cell of p's footprint. It is 1 on cells
//                  every candidate covers (e.g. the found part of the target)
//                  and decays with the distance from where the target can be.
//  - coverage(c) = |{p in P : c in footprint(p)}| / |P| on covered cells, the
//                  probability that uncovering c reveals target; 0 on
//                  uncovered cells (they cannot be uncovered again).
//  - covered(c)  = 1 on covered cells, else 0 (where the agent can still act,
//                  so the learner can see when a move leads into a dead end).
// The dissertation gives no formula for its transform; this is one sensible
// reading (the per-pose average makes the map graded inside the candidate
// region, where a plain distance transform of the union would be flat).
//
// n(z, u), for the cell c_u that action u uncovers:
//  - the (2r+1) x (2r+1) template patch of each channel centred on c_u, in
//    grid axes, row by row (cells outside the grid read 0);
//  - optionally, `centre_knots` hat (piecewise-linear) basis functions of
//    coverage(c_u) with knots evenly spaced on [0, 1]: a linear score over
//    them is any piecewise-linear function of the centre coverage (our
//    addition; the dissertation's templates are the patches alone).
// No bias feature: a constant is the same for every action and cancels in the
// argmax of eq. 6.1 (the β of eq. 6.2 belongs to its binary form).

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/common/status.h"
#include "core/learning/grid_world.h"

namespace vantage::learning {

// Bump when the meaning or layout of n(z, u) changes: weight files record it.
inline constexpr std::uint32_t kFeatureVersion = 1;

inline constexpr int kNumChannels = 3;  // idt, coverage, covered
enum Channel : int { kIdtChannel = 0, kCoverageChannel = 1, kCoveredChannel = 2 };

struct FeatureOptions {
  int patch_radius = 2;   // r: patches are (2r+1) x (2r+1) = 5 x 5
  int centre_knots = 11;  // hat basis knots on the centre coverage (0 = patches only)
  Status Validate() const;
  int Length() const;                // k of eq. 6.1
  std::uint64_t Fingerprint() const; // FNV-1a of the options, for weight files
};

// What a weights file must match: the feature version, the length k, and the
// options that produced it.
struct FeatureSpec {
  std::uint32_t version = kFeatureVersion;
  std::uint64_t length = 0;
  std::uint64_t fingerprint = 0;
};
FeatureSpec SpecOf(const FeatureOptions& options);

// Channels of the map, each num_cells() long, row-major like GridWorld::Index.
struct FeatureMap {
  std::vector<double> idt;
  std::vector<double> coverage;
  std::vector<double> covered;
  const std::vector<double>& channel(int c) const { return c == kIdtChannel ? idt : c == kCoverageChannel ? coverage : covered; }
};

// Computes maps and action features for one world, which must outlive it.
// Precomputes each pose's inverse distance transform once (num_poses x
// num_cells floats). Immutable after Create; safe to share between threads.
class FeatureExtractor {
 public:
  static Result<FeatureExtractor> Create(const GridWorld& world, const FeatureOptions& options);

  const FeatureOptions& options() const { return options_; }
  int length() const { return options_.Length(); }
  FeatureMap Map(const GridState& state) const;
  // n(z, u) for the cell `target` into `out` (length() values).
  void ActionFeatures(const FeatureMap& map, Cell target, double* out) const;
  // One row per action in `actions`.
  Eigen::MatrixXd ActionMatrix(const FeatureMap& map, const GridState& state, const std::vector<int>& actions) const;

 private:
  const GridWorld* world_ = nullptr;
  FeatureOptions options_;
  std::vector<float> pose_idt_;  // [pose][cell]
};

// Hat basis: value of knot j (of `knots` evenly spaced on [0, 1]) at x.
double HatBasis(double x, int j, int knots);

}  // namespace vantage::learning
