#include "core/active/belief.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace vantage {

Belief UniformBelief(int size) { return Belief(static_cast<size_t>(size), size > 0 ? 1.0 / size : 0.0); }

Result<Belief> BayesUpdate(const Belief& prior, const std::vector<double>& likelihood) {
  if (prior.size() != likelihood.size())
    return InvalidArgument("bayes update: " + std::to_string(likelihood.size()) + " likelihoods for " +
                           std::to_string(prior.size()) + " hypotheses");
  Belief post(prior.size());
  double total = 0.0;
  for (size_t h = 0; h < prior.size(); ++h) {
    if (!(likelihood[h] >= 0) || !std::isfinite(likelihood[h]))
      return InvalidArgument("bayes update: likelihood " + std::to_string(h) + " is negative or not finite");
    post[h] = prior[h] * likelihood[h];
    total += post[h];
  }
  if (!(total > 0)) return InvalidArgument("bayes update: the observation has zero probability under the belief");
  for (double& p : post) p /= total;
  return post;
}

int MostProbable(const Belief& belief) {
  int best = 0;
  for (int h = 1; h < static_cast<int>(belief.size()); ++h)
    if (belief[h] > belief[best]) best = h;
  return best;
}

double Entropy(const Belief& belief) {
  double e = 0.0;
  for (double p : belief)
    if (p > 0) e -= p * std::log2(p);
  return e;
}

double MutualInformation(const Belief& belief, const std::vector<std::vector<float>>& likelihood) {
  if (likelihood.empty()) return 0.0;
  const size_t nz = likelihood[0].size();
  // I(H;Z) = Σ_h p(h) Σ_z h(z|h) log2( h(z|h) / p(z) ),  p(z) = Σ_h p(h) h(z|h).
  std::vector<double> pz(nz, 0.0);
  for (size_t h = 0; h < belief.size(); ++h)
    if (belief[h] > 0)
      for (size_t z = 0; z < nz; ++z) pz[z] += belief[h] * likelihood[h][z];
  double mi = 0.0;
  for (size_t h = 0; h < belief.size(); ++h) {
    if (!(belief[h] > 0)) continue;
    for (size_t z = 0; z < nz; ++z) {
      const double l = likelihood[h][z];
      if (l > 0 && pz[z] > 0) mi += belief[h] * l * std::log2(l / pz[z]);
    }
  }
  return std::max(0.0, mi);
}

Status ValidateBelief(const Belief& belief, double tol) {
  double sum = 0.0;
  for (size_t h = 0; h < belief.size(); ++h) {
    if (!(belief[h] >= 0) || !std::isfinite(belief[h]))
      return InvalidArgument("belief[" + std::to_string(h) + "] is negative or not finite");
    sum += belief[h];
  }
  if (std::abs(sum - 1.0) > tol) return InvalidArgument("belief sums to " + std::to_string(sum) + ", not 1");
  return Status::Ok();
}

}  // namespace vantage
