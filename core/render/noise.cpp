#include "core/render/noise.h"

#include <cmath>
#include <numbers>
#include <random>

#include "core/common/random.h"

namespace vantage {

Status NoiseOptions::Validate() const {
  if (!(std::isfinite(sigma_m) && sigma_m >= 0)) return InvalidArgument("noise.sigma_m must be finite and >= 0");
  if (!(axial_a_m >= 0 && axial_b_per_m >= 0)) return InvalidArgument("noise.axial_a_m and axial_b_per_m must be >= 0");
  if (!(baseline_m > 0)) return InvalidArgument("noise.baseline_m must be > 0");
  if (!(disparity_step_px >= 0)) return InvalidArgument("noise.disparity_step_px must be >= 0");
  if (!(max_incidence_rad > 0)) return InvalidArgument("noise.max_incidence_rad must be > 0");
  return Status::Ok();
}

Result<NoiseKind> ParseNoiseKind(const std::string& name) {
  if (name == "none") return NoiseKind::kNone;
  if (name == "gaussian") return NoiseKind::kGaussianRay;
  if (name == "structured-light") return NoiseKind::kStructuredLight;
  return InvalidArgument("unknown noise model '" + name + "' (use none, gaussian or structured-light)");
}

const char* NoiseKindName(NoiseKind kind) {
  switch (kind) {
    case NoiseKind::kNone: return "none";
    case NoiseKind::kGaussianRay: return "gaussian";
    case NoiseKind::kStructuredLight: return "structured-light";
  }
  return "none";
}

Status ApplyDepthNoise(RenderOutput& out, const PinholeCamera& camera, const NoiseOptions& options,
                       std::uint64_t seed) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  DepthImage& depth = out.depth;
  if (depth.width_px != camera.width_px || depth.height_px != camera.height_px)
    return InvalidArgument("noise: image size does not match the camera");
  const bool dropout = options.max_incidence_rad < std::numbers::pi / 2;
  if (dropout && out.cos_incidence.size() != depth.depth_m.size())
    return FailedPrecondition("noise: grazing-angle dropout needs a render with want_incidence");
  const double min_cos = dropout ? std::cos(options.max_incidence_rad) : -1.0;

  RandomEngine rng = MakeEngine(seed, /*stream=*/0x4e6f697365ULL);
  std::normal_distribution<double> normal(0.0, 1.0);
  const bool labels = out.labels.labels.size() == depth.depth_m.size();
  const double f = 0.5 * (camera.fx_px + camera.fy_px);

  for (int v = 0; v < depth.height_px; ++v)
    for (int u = 0; u < depth.width_px; ++u) {
      const size_t i = static_cast<size_t>(v) * depth.width_px + u;
      double z = depth.depth_m[i];
      if (z <= 0) continue;
      if (dropout && out.cos_incidence[i] < min_cos) {
        z = 0;
      } else if (options.kind == NoiseKind::kGaussianRay) {
        // Range r = z·|d| with d the pixel's ray (d_z = 1), so z' = z + n/|d|.
        const double ray_norm = camera.RayDirection(u, v).norm();
        z += options.sigma_m * normal(rng) / ray_norm;
      } else if (options.kind == NoiseKind::kStructuredLight) {
        const double sigma_z = options.axial_a_m + options.axial_b_per_m * (z - options.axial_c_m) * (z - options.axial_c_m);
        z += sigma_z * normal(rng);
        if (options.disparity_step_px > 0 && z > 0) {
          // Quantise disparity δ = f·B / z to the sensor's step.
          const double disparity = f * options.baseline_m / z;
          const double q = std::round(disparity / options.disparity_step_px) * options.disparity_step_px;
          z = q > 0 ? f * options.baseline_m / q : 0;
        }
      }
      if (!(z > camera.min_range_m && z < camera.max_range_m)) z = 0;
      depth.depth_m[i] = static_cast<float>(z);
      if (z == 0 && labels) out.labels.labels[i] = 0;
    }
  return Status::Ok();
}

}  // namespace vantage
