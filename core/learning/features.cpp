#include "core/learning/features.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/common/fnv1a.h"

namespace vantage::learning {
namespace {

constexpr int kMaxPatchRadius = 16;
constexpr int kMaxKnots = 64;

}  // namespace

Status FeatureOptions::Validate() const {
  if (patch_radius < 0 || patch_radius > kMaxPatchRadius)
    return InvalidArgument("features: patch_radius must be in [0, " + std::to_string(kMaxPatchRadius) + "] (got " +
                           std::to_string(patch_radius) + ")");
  if (centre_knots == 1 || centre_knots < 0 || centre_knots > kMaxKnots)
    return InvalidArgument("features: centre_knots must be 0 or in [2, " + std::to_string(kMaxKnots) + "] (got " +
                           std::to_string(centre_knots) + ")");
  return Status::Ok();
}

int FeatureOptions::Length() const {
  const int side = 2 * patch_radius + 1;
  return kNumChannels * side * side + centre_knots;
}

std::uint64_t FeatureOptions::Fingerprint() const {
  Fnv1a h;
  h.Pod(kFeatureVersion);
  h.Pod(patch_radius);
  h.Pod(centre_knots);
  return h.value();
}

FeatureSpec SpecOf(const FeatureOptions& options) {
  return {kFeatureVersion, static_cast<std::uint64_t>(options.Length()), options.Fingerprint()};
}

double HatBasis(double x, int j, int knots) {
  const double spacing = 1.0 / (knots - 1);
  const double t = std::abs(std::clamp(x, 0.0, 1.0) - j * spacing) / spacing;
  return t < 1.0 ? 1.0 - t : 0.0;
}

Result<FeatureExtractor> FeatureExtractor::Create(const GridWorld& world, const FeatureOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  FeatureExtractor fx;
  fx.world_ = &world;
  fx.options_ = options;
  const int n = world.num_cells();
  fx.pose_idt_.assign(static_cast<size_t>(world.num_poses()) * static_cast<size_t>(n), 0.0f);
  for (int p = 0; p < world.num_poses(); ++p) {
    float* row = &fx.pose_idt_[static_cast<size_t>(p) * static_cast<size_t>(n)];
    for (int i = 0; i < n; ++i) {
      const Cell c = world.CellAt(i);
      int best = std::numeric_limits<int>::max();
      for (int f : world.footprint(p)) {
        const Cell q = world.CellAt(f);
        best = std::min(best, (c.x - q.x) * (c.x - q.x) + (c.y - q.y) * (c.y - q.y));
      }
      row[i] = static_cast<float>(1.0 / (1.0 + std::sqrt(static_cast<double>(best))));
    }
  }
  return fx;
}

FeatureMap FeatureExtractor::Map(const GridState& state) const {
  const int n = world_->num_cells();
  FeatureMap m;
  m.idt.assign(static_cast<size_t>(n), 0.0);
  m.coverage.assign(static_cast<size_t>(n), 0.0);
  m.covered.assign(static_cast<size_t>(n), 0.0);
  const auto& cand = state.candidates();
  for (int p : cand) {
    const float* row = &pose_idt_[static_cast<size_t>(p) * static_cast<size_t>(n)];
    for (int i = 0; i < n; ++i) m.idt[static_cast<size_t>(i)] += row[i];
    for (int i : world_->footprint(p)) m.coverage[static_cast<size_t>(i)] += 1.0;
  }
  const double inv = cand.empty() ? 0.0 : 1.0 / static_cast<double>(cand.size());
  for (int i = 0; i < n; ++i) {
    const bool covered = state.cell(i) == CellState::kCovered;
    m.idt[static_cast<size_t>(i)] *= inv;
    m.coverage[static_cast<size_t>(i)] = covered ? m.coverage[static_cast<size_t>(i)] * inv : 0.0;
    m.covered[static_cast<size_t>(i)] = covered ? 1.0 : 0.0;
  }
  return m;
}

void FeatureExtractor::ActionFeatures(const FeatureMap& map, Cell target, double* out) const {
  const int r = options_.patch_radius;
  int k = 0;
  for (int ch = 0; ch < kNumChannels; ++ch) {
    const std::vector<double>& values = map.channel(ch);
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx) {
        const Cell c{target.x + dx, target.y + dy};
        out[k++] = world_->InGrid(c) ? values[static_cast<size_t>(world_->Index(c))] : 0.0;
      }
  }
  const double centre = world_->InGrid(target) ? map.coverage[static_cast<size_t>(world_->Index(target))] : 0.0;
  for (int j = 0; j < options_.centre_knots; ++j) out[k++] = HatBasis(centre, j, options_.centre_knots);
}

Eigen::MatrixXd FeatureExtractor::ActionMatrix(const FeatureMap& map, const GridState& state,
                                               const std::vector<int>& actions) const {
  // Row-major scratch so each action's features are contiguous.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows(static_cast<Eigen::Index>(actions.size()),
                                                                              length());
  for (size_t a = 0; a < actions.size(); ++a)
    ActionFeatures(map, state.Target(actions[a]), rows.row(static_cast<Eigen::Index>(a)).data());
  return rows;
}

}  // namespace vantage::learning
