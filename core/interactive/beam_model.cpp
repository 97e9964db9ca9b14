#include "core/interactive/beam_model.h"

#include <sstream>
#include <string>

namespace vantage {

namespace {

constexpr double kInvSqrt2Pi = 0.3989422804014327;

template <typename T>
std::string Got(const char* field, const char* need, T value) {
  std::ostringstream s;
  s << "beam." << field << " must be " << need << " (got " << value << ")";
  return s.str();
}

}  // namespace

double BinaryEntropy(double p) {
  if (!(p > 0.0) || !(p < 1.0)) return 0.0;
  return -p * std::log(p) - (1.0 - p) * std::log1p(-p);
}

Status BeamModelOptions::Validate() const {
  if (!(std::isfinite(sigma_a_m) && sigma_a_m > 0)) return InvalidArgument(Got("sigma_a_m", "finite and > 0", sigma_a_m));
  if (!(std::isfinite(sigma_b_per_m) && sigma_b_per_m >= 0))
    return InvalidArgument(Got("sigma_b_per_m", "finite and >= 0", sigma_b_per_m));
  if (!(std::isfinite(max_range_m) && max_range_m > 0))
    return InvalidArgument(Got("max_range_m", "finite and > 0", max_range_m));
  if (!(outlier_probability > 0 && outlier_probability < 1))
    return InvalidArgument(Got("outlier_probability", "in (0, 1)", outlier_probability));
  if (!(switch_after_look >= 0 && switch_after_look <= 0.5))
    return InvalidArgument(Got("switch_after_look", "in [0, 0.5]", switch_after_look));
  if (!(switch_after_push >= 0 && switch_after_push <= 0.5))
    return InvalidArgument(Got("switch_after_push", "in [0, 0.5]", switch_after_push));
  if (occluder_density != OccluderDensity::kUniformToTarget && occluder_density != OccluderDensity::kBackground)
    return InvalidArgument(Got("occluder_density", "kUniformToTarget or kBackground", static_cast<int>(occluder_density)));
  return Status::Ok();
}

Result<BeamModel> BeamModel::Create(const BeamModelOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  return BeamModel(options);
}

double BeamModel::VisibleDensity(double z, double d, double extra_variance_m2) const {
  const double eps = options_.outlier_probability;
  const double s = Sigma(d);
  const double var = s * s + extra_variance_m2;
  const double r = z - d;
  const double gauss = kInvSqrt2Pi / std::sqrt(var) * std::exp(-0.5 * r * r / var);
  return (1.0 - eps) * gauss + eps * BackgroundDensity();
}

double BeamModel::OccludedDensity(double z, double d) const {
  const double eps = options_.outlier_probability;
  const double in_front =
      z < d ? (options_.occluder_density == OccluderDensity::kUniformToTarget ? 1.0 / d : BackgroundDensity()) : 0.0;
  return (1.0 - eps) * in_front + eps * BackgroundDensity();
}

PixelUpdate BeamModel::Update(double z, double d, double prior_occupied, double extra_variance_m2) const {
  if (!Informative(z, d)) return {0.0, prior_occupied};
  // Both branches are at least ε/R > 0, so the marginal never vanishes.
  const double p1 = prior_occupied * OccludedDensity(z, d);
  const double p0 = (1.0 - prior_occupied) * VisibleDensity(z, d, extra_variance_m2);
  const double marginal = p0 + p1;
  return {std::log(marginal * options_.max_range_m), p1 / marginal};
}

double BeamModel::PixelLikelihood(double z, double d, double prior_occupied, double extra_variance_m2) const {
  if (!Informative(z, d)) return BackgroundDensity();
  return prior_occupied * OccludedDensity(z, d) + (1.0 - prior_occupied) * VisibleDensity(z, d, extra_variance_m2);
}

double BeamModel::OccupancyPosterior(double z, double d, double prior_occupied, double extra_variance_m2) const {
  return Update(z, d, prior_occupied, extra_variance_m2).posterior;
}

}  // namespace vantage
