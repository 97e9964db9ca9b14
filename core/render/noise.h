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
//  kKinect          the structured-light model above plus what a Kinect v1 /
//                    Xtion does at depth edges and on awkward surfaces:
//                    - projector shadows: the projector sits baseline_m along
//                      projector_side·x of the camera, so background just beside
//                      a nearer surface is lit by no pattern and returns
//                      nothing; the shadow is f·B·(1/z_near − 1/z_far) pixels
//                      wide (the disparity step at the edge);
//                    - lateral noise: each pixel reports the depth of a pixel
//                      displaced by N(0, σ_L²) in u and v, σ_L(θ) = a + b·θ/(π/2 − θ)
//                      pixels (Nguyen et al. 2012; jagged edges);
//                    - mixed pixels: beside a depth jump of more than
//                      edge_jump_fraction·z, a pixel reports, with probability
//                      mixed_pixel_probability, a depth between the two sides
//                      (the correlation window straddles the edge);
//                    - the axial σ grows at grazing angles by
//                      axial_angle_m·θ²/(√z (π/2 − θ)²) (Nguyen et al. 2012);
//                    - missing returns: every pixel drops with
//                      dropout_probability (dark, shiny or translucent patches;
//                      the renderer has no albedo, so this is uniform).
//                    θ is the incidence angle when the render has it
//                    (want_incidence), else 0.
//
// Optional dropout: pixels whose surface is seen at a grazing angle (incidence
// angle above max_incidence_rad) return nothing, as real sensors do.

#include <cstdint>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/render/renderer.h"
#include "core/common/fields.h"

namespace vantage {

enum class NoiseKind { kNone, kGaussianRay, kStructuredLight, kKinect };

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
  // kKinect only (see above); 0 turns each effect off.
  double lateral_a_px = 0.8;            // σ_L = a + b·θ/(π/2 − θ), Nguyen et al. 2012
  double lateral_b_px = 0.035;
  double axial_angle_m = 0.0001;        // grazing-angle term of σ_z, Nguyen et al. 2012
  int projector_side = 1;               // +1: projector at +x of the camera, −1: at −x, 0: no shadows
  double edge_jump_fraction = 0.03;     // a depth jump of more than this share of z is an edge
  double mixed_pixel_probability = 0.5; // of a pixel beside an edge
  double dropout_probability = 0.002;   // of any pixel

  // The Kinect v1 / Xtion preset: kKinect, grazing returns beyond 77° dropped
  // (as the observation model's sensor).
  static NoiseOptions Kinect();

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
  io(o.lateral_a_px);
  io(o.lateral_b_px);
  io(o.axial_angle_m);
  io(o.projector_side);
  io(o.edge_jump_fraction);
  io(o.mixed_pixel_probability);
  io(o.dropout_probability);
}
VANTAGE_FIELDS_COUNTED(NoiseOptions, 120);

// Adds noise to out.depth in place (labels of dropped pixels become 0).
// Deterministic for a given seed.
Status ApplyDepthNoise(RenderOutput& out, const PinholeCamera& camera, const NoiseOptions& options,
                       std::uint64_t seed);

// Parses "none", "gaussian", "structured-light", "kinect" (for flags and files).
Result<NoiseKind> ParseNoiseKind(const std::string& name);
const char* NoiseKindName(NoiseKind kind);

}  // namespace vantage
