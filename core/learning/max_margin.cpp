#include "core/learning/max_margin.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "core/common/random.h"

namespace vantage::learning {
namespace {

// The loss-augmented argmax of ℓ_i: the row maximising Δ_i(u) + w^T n(z_i, u).
// The expert's row (violation 0) is kept unless another row is strictly more
// violated; among those, the lowest row wins a tie. Writes ℓ_i to *hinge.
int MostViolated(const Demonstration& d, const Eigen::VectorXd& w, double* hinge) {
  const Eigen::VectorXd scores = d.features * w;
  const double expert_score = scores(d.expert);
  int best = d.expert;
  double best_value = 0.0;  // the expert row: Δ = 0, no violation
  for (Eigen::Index u = 0; u < scores.size(); ++u) {
    const double v = d.loss(u) + scores(u) - expert_score;
    if (v > best_value) best_value = v, best = static_cast<int>(u);
  }
  if (hinge) *hinge = best_value;
  return best;
}

}  // namespace

Status ValidateDemonstrations(const std::vector<Demonstration>& demos) {
  if (demos.empty()) return InvalidArgument("max margin: no demonstrations");
  const Eigen::Index k = demos.front().features.cols();
  if (k <= 0) return InvalidArgument("max margin: demonstration 0 has no features");
  for (size_t i = 0; i < demos.size(); ++i) {
    const Demonstration& d = demos[i];
    const std::string name = "max margin: demonstration " + std::to_string(i);
    if (d.features.rows() == 0) return InvalidArgument(name + " has no actions");
    if (d.features.cols() != k)
      return InvalidArgument(name + " has " + std::to_string(d.features.cols()) + " features, expected " +
                             std::to_string(k));
    if (d.expert < 0 || d.expert >= d.features.rows())
      return InvalidArgument(name + ": expert row " + std::to_string(d.expert) + " out of range");
    if (d.loss.size() != d.features.rows())
      return InvalidArgument(name + ": " + std::to_string(d.loss.size()) + " losses for " +
                             std::to_string(d.features.rows()) + " actions");
    if (d.loss(d.expert) != 0.0) return InvalidArgument(name + ": the loss of the expert's action must be 0");
    if (!d.features.allFinite() || !d.loss.allFinite() || d.loss.minCoeff() < 0.0)
      return InvalidArgument(name + ": features and losses must be finite, losses >= 0");
  }
  return Status::Ok();
}

Status MaxMarginOptions::Validate() const {
  if (!(alpha > 0) || !std::isfinite(alpha)) return InvalidArgument("max margin: alpha must be finite and > 0");
  if (epochs <= 0) return InvalidArgument("max margin: epochs must be > 0");
  if (!(average_fraction > 0 && average_fraction <= 1))
    return InvalidArgument("max margin: average_fraction must be in (0, 1]");
  return Status::Ok();
}

double Objective(const std::vector<Demonstration>& demos, const Eigen::VectorXd& w, double lambda) {
  double total = 0.0;
  for (const Demonstration& d : demos) {
    double hinge = 0.0;
    MostViolated(d, w, &hinge);
    total += hinge;
  }
  return 0.5 * lambda * w.squaredNorm() + (demos.empty() ? 0.0 : total / static_cast<double>(demos.size()));
}

// Pegasos-style subgradient descent on J(w) (see the header).
Result<Eigen::VectorXd> TrainMaxMargin(const std::vector<Demonstration>& demos, const MaxMarginOptions& options,
                                       TrainingStats* stats) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  VANTAGE_RETURN_IF_ERROR(ValidateDemonstrations(demos));
  const size_t n = demos.size();
  const Eigen::Index k = demos.front().features.cols();
  const double lambda = 1.0 / (options.alpha * static_cast<double>(n));
  double max_loss = 0.0;
  for (const Demonstration& d : demos) max_loss = std::max(max_loss, d.loss.maxCoeff());
  // J(0) <= max Δ and λ/2 |w*|^2 <= J(w*) <= J(0) bound the optimum.
  const double radius = std::sqrt(2.0 * std::max(max_loss, 1e-12) / lambda);

  const int first_averaged = options.epochs - std::max(1, static_cast<int>(std::lround(options.average_fraction * options.epochs)));
  Eigen::VectorXd w = Eigen::VectorXd::Zero(k);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(k);
  long averaged = 0;
  long t = 0;
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  if (stats) stats->epoch_objective.clear();
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    RandomEngine rng = MakeEngine(options.seed, static_cast<std::uint64_t>(epoch));
    std::shuffle(order.begin(), order.end(), rng);
    for (size_t idx : order) {
      ++t;
      const Demonstration& d = demos[idx];
      const double eta = 1.0 / (lambda * static_cast<double>(t));
      const int u = MostViolated(d, w, nullptr);
      w *= (1.0 - eta * lambda);
      if (u != d.expert) w -= eta * (d.features.row(u) - d.features.row(d.expert)).transpose();
      const double norm = w.norm();
      if (norm > radius) w *= radius / norm;
      if (epoch >= first_averaged) sum += w, ++averaged;
    }
    if (stats) stats->epoch_objective.push_back(Objective(demos, w, lambda));
  }
  Eigen::VectorXd result = sum / static_cast<double>(std::max(averaged, 1L));
  if (stats) {
    stats->lambda = lambda;
    stats->objective = Objective(demos, result, lambda);
  }
  return result;
}

RankingStats EvaluateRanking(const std::vector<Demonstration>& demos, const Eigen::VectorXd& w) {
  RankingStats s;
  double min_margin = std::numeric_limits<double>::infinity();
  double hinge_sum = 0.0;
  for (const Demonstration& d : demos) {
    if (d.features.rows() < 2) continue;
    ++s.demonstrations;
    const Eigen::VectorXd scores = d.features * w;
    double best_other = -std::numeric_limits<double>::infinity();
    for (Eigen::Index u = 0; u < scores.size(); ++u)
      if (u != d.expert) best_other = std::max(best_other, scores(u));
    const double margin = scores(d.expert) - best_other;
    if (margin > 0) ++s.correct;
    min_margin = std::min(min_margin, margin);
    double hinge = 0.0;
    MostViolated(d, w, &hinge);
    hinge_sum += hinge;
  }
  if (s.demonstrations > 0) {
    s.accuracy = static_cast<double>(s.correct) / s.demonstrations;
    s.min_margin = min_margin;
    s.mean_hinge = hinge_sum / s.demonstrations;
  }
  return s;
}

}  // namespace vantage::learning
