#pragma once
// Depth sensor noise models applied to a rendered image.
//
//  kGaussianRay      the range r along each ray gets r + n, n ~ N(0, σ²): the
//                    model of the dissertation's noise sweep (Fig. 4.5,
//                    σ = 0.05 ... 5 cm).
//  kStructuredLight  axial noise of a Kinect/Xtion-type camera growing with
//                    depth, σ_z(z) = a + b (z − c)² (Nguyen, Izadi & Lovell,
//                    3DIMPVT 2012), followed by the disparity quantisation of a
//                    structured-light sensor: z is rounded to the depth step of
//                    one disparity unit, Δz = z² / (f·B) · q.
//
// Optional dropout: pixels whose surface is seen at a grazing angle (incidence
// angle above max_incidence_rad) return nothing, as real sensors do.

#include <cstdint>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/render/renderer.h"
#include "core/common/fields.h"

namespace vantage {

enum class NoiseKind { kNone, kGaussianRay, kStructuredLight };

struct NoiseOptions {
  NoiseKind kind = NoiseKind::kNone;
  double sigma_m = 0.005;  // kGaussianRay: σ of the range noise, metres (>= 0)
  // kStructuredLight, σ_z = a + b (z − c)²: defaults from Nguyen et al. 2012.
  double axial_a_m = 0.0012;
  double axial_b_per_m = 0.0019;
  double axial_c_m = 0.4;
  double baseline_m = 0.075;         // projector–camera baseline of the Xtion
  double disparity_step_px = 0.125;  // 1/8 pixel disparity quantisation (0 = off)
  // Grazing-angle dropout: a pixel whose incidence angle exceeds this returns
  // nothing. π/2 or more disables it. Needs RenderOptions::want_incidence.
  double max_incidence_rad = 1.5707963267948966;

  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, NoiseOptions>
void VisitFields(Io& io, S& o) {
  io(o.kind);
  io(o.sigma_m);
  io(o.axial_a_m);
  io(o.axial_b_per_m);
  io(o.axial_c_m);
  io(o.baseline_m);
  io(o.disparity_step_px);
  io(o.max_incidence_rad);
}
VANTAGE_FIELDS_COUNTED(NoiseOptions, 64);

// Adds noise to out.depth in place (labels of dropped pixels become 0).
// Deterministic for a given seed.
Status ApplyDepthNoise(RenderOutput& out, const PinholeCamera& camera, const NoiseOptions& options,
                       std::uint64_t seed);

// Parses "none", "gaussian", "structured-light" (for flags and files).
Result<NoiseKind> ParseNoiseKind(const std::string& name);
const char* NoiseKindName(NoiseKind kind);

}  // namespace vantage
