#pragma once
// Structured max-margin learning of the linear policy of eq. 6.1,
//   m_w(z) = argmax_u w^T n(z, u),
// from expert demonstrations {(z_i, u_i)}, i = 1..N (sec. 6.3).
//
// Formulation. Eq. 6.2 is written as a binary soft-margin SVM with a bias β
// (the expert's action scored >= 1 - δ_i, every other action <= -1 + δ_i).
// What the policy needs is a ranking (the argmax), so we solve the structured
// form of Tsochantaridis et al. (2005) with margin rescaling, n-slack, which is
// also the max-margin planning objective of Ratliff et al. (2006):
//   min_w  1/2 w^T w + α Σ_i ξ_i
//   s.t.   w^T n(z_i, u_i) >= w^T n(z_i, u) + Δ_i(u) - ξ_i   for all valid u,
//          ξ_i >= 0,
// where Δ_i(u) >= 0 is the loss of taking u instead of the expert's u_i
// (Δ_i(u_i) = 0). β cancels in the argmax and is dropped. With λ = 1 / (α N)
// this is  min_w J(w) = λ/2 |w|^2 + (1/N) Σ_i ℓ_i(w),
//   ℓ_i(w) = max_u [Δ_i(u) + w^T (n(z_i, u) - n(z_i, u_i))]  (>= 0).
//
// Solver: stochastic subgradient descent in the style of Pegasos
// (Shalev-Shwartz et al. 2007) — Ratliff's MMP subgradient method with its
// strongly-convex step size. Each step takes one demonstration, finds the
// loss-augmented best action û (the most violated constraint), and steps
// along λ w + n(z_i, û) - n(z_i, u_i) with η_t = 1 / (λ t), then projects onto
// the ball |w| <= sqrt(2 max Δ / λ) that holds the optimum. The returned
// weights are the average of the iterates of the last `average_fraction` of
// the epochs (suffix averaging, Rakhlin et al. 2012).
// Why not cutting planes: they need a QP solver over the working set; the
// subgradient method needs only Eigen, is O(N A k) per epoch (A actions,
// k features), and its result is a deterministic function of the seed.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/common/status.h"

namespace vantage::learning {

// One expert demonstration: a row of features n(z_i, u) per valid action u,
// which row the expert chose, and Δ_i(u) per row (0 on the expert's row).
struct Demonstration {
  Eigen::MatrixXd features;  // rows: valid actions; cols: the feature length k
  int expert = 0;            // row index of u_i
  Eigen::VectorXd loss;      // Δ_i per row
};

// INVALID_ARGUMENT (naming the demonstration) for an empty set, mismatched
// feature lengths, an expert row out of range, a loss vector of the wrong
// size, a nonzero loss on the expert row, or negative / non-finite values.
Status ValidateDemonstrations(const std::vector<Demonstration>& demos);

struct MaxMarginOptions {
  double alpha = 10.0;            // α of eq. 6.2 (soft-margin weight); λ = 1 / (α N)
  int epochs = 40;                // passes over the demonstrations
  double average_fraction = 0.5;  // average the iterates of the last half of the epochs
  std::uint64_t seed = 1;         // order of the demonstrations in each epoch
  Status Validate() const;
};

struct TrainingStats {
  double lambda = 0;                   // 1 / (α N)
  std::vector<double> epoch_objective; // J(w) after each epoch (of the current iterate)
  double objective = 0;                // J of the returned (averaged) weights
};

// Deterministic for a seed. Errors: invalid options or demonstrations.
Result<Eigen::VectorXd> TrainMaxMargin(const std::vector<Demonstration>& demos, const MaxMarginOptions& options,
                                       TrainingStats* stats = nullptr);

// How the weights rank the demonstrations.
struct RankingStats {
  int demonstrations = 0;
  int correct = 0;          // the expert's row is the unique argmax of w^T n
  double accuracy = 0;      // correct / demonstrations (those with >= 2 actions)
  double min_margin = 0;    // min_i [w^T n_i,expert - max_{u != expert} w^T n_i,u]
  double mean_hinge = 0;    // (1/N) Σ ℓ_i(w)
};
// Demonstrations with a single action are skipped (nothing to rank).
RankingStats EvaluateRanking(const std::vector<Demonstration>& demos, const Eigen::VectorXd& w);

// J(w) of the formulation above for a given λ.
double Objective(const std::vector<Demonstration>& demos, const Eigen::VectorXd& w, double lambda);

}  // namespace vantage::learning
