#include "core/render/noise.h"

#include <algorithm>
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
  if (!(lateral_a_px >= 0 && lateral_b_px >= 0 && axial_angle_m >= 0))
    return InvalidArgument("noise.lateral_a_px, lateral_b_px and axial_angle_m must be >= 0");
  if (projector_side < -1 || projector_side > 1) return InvalidArgument("noise.projector_side must be -1, 0 or +1");
  if (!(edge_jump_fraction > 0)) return InvalidArgument("noise.edge_jump_fraction must be > 0");
  if (!(mixed_pixel_probability >= 0 && mixed_pixel_probability <= 1 && dropout_probability >= 0 &&
        dropout_probability <= 1))
    return InvalidArgument("noise.mixed_pixel_probability and dropout_probability must be in [0, 1]");
  return Status::Ok();
}

NoiseOptions NoiseOptions::Kinect() {
  NoiseOptions n;
  n.kind = NoiseKind::kKinect;
  n.max_incidence_rad = 1.35;
  return n;
}

Result<NoiseKind> ParseNoiseKind(const std::string& name) {
  if (name == "none") return NoiseKind::kNone;
  if (name == "gaussian") return NoiseKind::kGaussianRay;
  if (name == "structured-light") return NoiseKind::kStructuredLight;
  if (name == "kinect") return NoiseKind::kKinect;
  return InvalidArgument("unknown noise model '" + name + "' (use none, gaussian, structured-light or kinect)");
}

const char* NoiseKindName(NoiseKind kind) {
  switch (kind) {
    case NoiseKind::kNone: return "none";
    case NoiseKind::kGaussianRay: return "gaussian";
    case NoiseKind::kStructuredLight: return "structured-light";
    case NoiseKind::kKinect: return "kinect";
  }
  return "none";
}

namespace {

double IncidenceAt(const RenderOutput& out, size_t i) {
  if (out.cos_incidence.size() != out.depth.depth_m.size()) return 0.0;
  return std::acos(std::clamp(static_cast<double>(out.cos_incidence[i]), 0.0, 1.0));
}

// Background beside a nearer surface that the projector cannot see. With the
// projector at side·B along x, a pixel at u is in shadow when a pixel at
// u + side·k (k >= 1) is nearer by at least k pixels of disparity:
// d(u + side·k) − k >= d(u), d = f·B / z. One pass per row keeps
// reach(u) = max_k d(u + side·k) − k.
std::vector<std::uint8_t> ProjectorShadow(const DepthImage& depth, double f_times_b, int side) {
  std::vector<std::uint8_t> shadow(depth.depth_m.size(), 0);
  if (side == 0) return shadow;
  const int W = depth.width_px;
  for (int v = 0; v < depth.height_px; ++v) {
    double reach = -1e30;
    for (int k = 0; k < W; ++k) {
      const int u = side > 0 ? W - 1 - k : k;
      const size_t i = static_cast<size_t>(v) * W + u;
      const float z = depth.depth_m[i];
      const double d = z > 0 ? f_times_b / z : 0.0;
      reach -= 1.0;  // one pixel further from every pixel already passed
      if (z > 0 && reach >= d + 1e-9) shadow[i] = 1;
      reach = std::max(reach, d);  // this pixel, for the ones after it (k counts from 1 there)
    }
  }
  return shadow;
}

// Shadows, lateral displacement and mixed pixels of kKinect, on the clean image.
void KinectEdgeEffects(RenderOutput& out, const PinholeCamera& camera, const NoiseOptions& o, RandomEngine& rng) {
  DepthImage& depth = out.depth;
  const int W = depth.width_px, H = depth.height_px;
  const bool labels = out.labels.labels.size() == depth.depth_m.size();
  const double f = 0.5 * (camera.fx_px + camera.fy_px);
  const std::vector<std::uint8_t> shadow = ProjectorShadow(depth, f * o.baseline_m, o.projector_side);
  std::vector<float> lit = depth.depth_m;
  for (size_t i = 0; i < lit.size(); ++i)
    if (shadow[i]) lit[i] = 0;
  std::vector<std::uint16_t> lit_labels = labels ? out.labels.labels : std::vector<std::uint16_t>{};
  if (labels)
    for (size_t i = 0; i < lit.size(); ++i)
      if (shadow[i]) lit_labels[i] = 0;

  // Lateral noise: each pixel reads a displaced pixel of the lit image.
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<float> moved(lit.size(), 0.0f);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const size_t i = static_cast<size_t>(v) * W + u;
      const double theta = std::min(IncidenceAt(out, i), 1.5);
      const double sigma_px = o.lateral_a_px + o.lateral_b_px * theta / (std::numbers::pi / 2 - theta);
      int su = u, sv = v;
      if (sigma_px > 0) {
        su = std::clamp(static_cast<int>(std::lround(u + sigma_px * normal(rng))), 0, W - 1);
        sv = std::clamp(static_cast<int>(std::lround(v + sigma_px * normal(rng))), 0, H - 1);
      }
      const size_t j = static_cast<size_t>(sv) * W + su;
      moved[i] = lit[j];
      if (labels) out.labels.labels[i] = lit_labels[j];
    }

  // Mixed pixels beside depth jumps.
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  depth.depth_m = moved;
  if (o.mixed_pixel_probability > 0)
    for (int v = 1; v + 1 < H; ++v)
      for (int u = 1; u + 1 < W; ++u) {
        const size_t i = static_cast<size_t>(v) * W + u;
        const float z = moved[i];
        if (z <= 0) continue;
        float near = z, far = z;
        for (size_t j : {i - 1, i + 1, i - W, i + W}) {
          if (moved[j] <= 0) continue;
          near = std::min(near, moved[j]);
          far = std::max(far, moved[j]);
        }
        if (far - near <= o.edge_jump_fraction * near) continue;
        if (uniform(rng) >= o.mixed_pixel_probability) continue;
        depth.depth_m[i] = static_cast<float>(near + uniform(rng) * (far - near));
      }
}

}  // namespace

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
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const bool labels = out.labels.labels.size() == depth.depth_m.size();
  const double f = 0.5 * (camera.fx_px + camera.fy_px);
  const bool kinect = options.kind == NoiseKind::kKinect;
  if (kinect) KinectEdgeEffects(out, camera, options, rng);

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
      } else if (kinect && options.dropout_probability > 0 && uniform(rng) < options.dropout_probability) {
        z = 0;
      } else if (options.kind == NoiseKind::kStructuredLight || kinect) {
        double sigma_z = options.axial_a_m + options.axial_b_per_m * (z - options.axial_c_m) * (z - options.axial_c_m);
        if (kinect && options.axial_angle_m > 0) {
          const double theta = std::min(IncidenceAt(out, i), 1.5);
          const double g = theta / (std::numbers::pi / 2 - theta);
          sigma_z += options.axial_angle_m / std::sqrt(z) * g * g;
        }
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
