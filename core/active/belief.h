#pragma once
// Discrete beliefs over hypotheses and the Bayes update T(p, x, z, ψ) of
// dissertation sec. 5.5:
//   p_{t+1}(α, θ) = h_z(x, α, θ, ψ) p_t(α, θ) / Σ_{α', θ'} h_z(x, α', θ', ψ) p_t(α', θ')
// The hypotheses are static (the object does not move), so there is no
// prediction step.

#include <vector>

#include "core/common/status.h"

namespace vantage {

using Belief = std::vector<double>;

Belief UniformBelief(int size);
// INVALID_ARGUMENT for mismatched sizes, negative or non-finite values, or an
// observation that every hypothesis with prior mass gives zero likelihood.
// On error nothing is changed (the function is pure).
Result<Belief> BayesUpdate(const Belief& prior, const std::vector<double>& likelihood);
// Index of the most probable hypothesis (lowest index on ties).
int MostProbable(const Belief& belief);
double Entropy(const Belief& belief);  // bits
// Mutual information I(H; Z) in bits between the hypothesis and one
// observation with likelihood rows likelihood[h][z].
double MutualInformation(const Belief& belief, const std::vector<std::vector<float>>& likelihood);
// Checks that a belief is a distribution (sums to 1 within tol, entries >= 0).
Status ValidateBelief(const Belief& belief, double tol = 1e-6);

}  // namespace vantage
