#pragma once
// The occupancy-aware depth sensor model of the interactive particle filter
// (dissertation sec. 6.4.1, "Occupancy Aware Stochastic Sensor Model"): a
// per-pixel beam model after Wüthrich et al. (IROS 2013), adapted, as the
// dissertation does, to an occupancy variable per pixel and without the heavy
// tail of the original.
//
// Pixel i of the filter's depth map has the observed depth z_i (metres, 0 = no
// return) and, for one particle's target pose b, the target's predicted depth
// d_i (0 = the ray misses the target). The binary occupancy o_i says whether
// something other than the target is in front of it on that ray:
//
//   o_i = 0  the target is seen:      p(z | d, o=0) = (1−ε) N(z; d, σ(d)²) + ε/R
//   o_i = 1  something is in front:   p(z | d, o=1) = (1−ε) U(z; 0, d)     + ε/R
//
// with σ(d) = a + b·d² growing with depth like a structured-light sensor
// (defaults: 2 mm + 3 mm/m²·d², i.e. 5 mm at 1 m, 14 mm at 2 m; Wüthrich et
// al. use 3 mm + 1.4 mm/m²·d²) and R = max_range_m.
//
// Uninformative pixels: where the target is not on the ray (d = 0), z does not
// depend on the pose or on o — it is explained by the background density
// U(0, R) — and a pixel without a return (z = 0, or z beyond R) is explained
// by the same constant. Neither carries pose information nor changes o.
//
// Departure from "no heavy tail": the outlier probability ε (default 0.01) is
// mixed into both branches. Without it a particle whose predicted surface
// lies where the sensor sees free space (z clearly beyond d) would get exactly
// zero likelihood from one pixel, and one bad pixel (a dropout, an edge of the
// downsampled map) would kill a particle for good; with it every pixel costs
// at most log(ε) ≈ −4.6 nats relative to the background.
//
// Eq. 6.4 (occupancy filter). Between filter steps o follows a symmetric
// Markov chain that switches with probability s (larger after a push, which
// moves things, than after a look):
//   π⁻ = p(o_{t+1} = 1 | Z_t) = (1−s) π + s (1−π)
// and an observation updates it by Bayes' rule,
//   p(o_{t+1} = 1 | z) = π⁻ p(z|d,1) / [ π⁻ p(z|d,1) + (1−π⁻) p(z|d,0) ],
// whose denominator — the likelihood of z marginalised over o — is the
// per-pixel factor of the particle's weight, p(z_{t+1} | Z_t, b_{t+1}).
//
// A property to know (inherent in U(0, d)): once the occupancy of a pixel is
// known (π⁻ ≈ 1), an occluded pixel explains z with density 1/d, more than the
// background's 1/R, so a pose hidden behind an occluder gains log(π⁻ R / d)
// per occluded pixel over a pose outside the view (≈ +1.2 nats at d = 1 m,
// R = 3.5 m), and hidden poses with larger silhouettes gain more. The option
// `occluder_density = kBackground` (departure, not in the dissertation) uses
// instead p(z | d, o=1) = (1−ε) 1[z < d] / R + ε/R — the background density
// restricted to the space in front of the target, not renormalised — under
// which an occluded pixel scores log π⁻ ≤ 0 (≈ 0 once the occupancy is
// known): hidden poses stay neutral, and the constraint z < d still rules out
// poses in observed free space.
//
// Densities are per metre. The functions are pure and thread-safe.

#include <cmath>
#include <cstdint>

#include "core/common/fields.h"
#include "core/common/status.h"

namespace vantage {

enum class OccluderDensity {
  kUniformToTarget,  // z ~ U(0, d): the dissertation's / Wüthrich's occluded branch (default)
  kBackground,       // z ~ background U(0, R) restricted to [0, d), not renormalised (see above)
};

struct BeamModelOptions {
  double sigma_a_m = 0.002;      // σ(d) = a + b d²: a, metres (> 0)
  double sigma_b_per_m = 0.003;  // b, 1/m (>= 0); 5 mm at 1 m with a = 2 mm
  double max_range_m = 3.5;      // R of the background U(0, R) (the Xtion's far limit); returns beyond are "no return"
  double outlier_probability = 0.01;  // ε in (0, 1)
  double switch_after_look = 0.02;    // s of the occupancy chain after a look, in [0, 0.5]
  double switch_after_push = 0.2;     // s after a push, in [0, 0.5]
  OccluderDensity occluder_density = OccluderDensity::kUniformToTarget;
  // OK, or INVALID_ARGUMENT naming the first bad field ("beam.sigma_a_m ...").
  Status Validate() const;
};

template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, BeamModelOptions>
void VisitFields(Io& io, S& o) {
  io(o.sigma_a_m);
  io(o.sigma_b_per_m);
  io(o.max_range_m);
  io(o.outlier_probability);
  io(o.switch_after_look);
  io(o.switch_after_push);
  io(o.occluder_density);
}
VANTAGE_FIELDS_COUNTED(BeamModelOptions, 56);

// One pixel's update: the log of the marginal likelihood relative to the
// background, log p(z | d, π⁻) − log(1/R) (0 for uninformative pixels), and
// the occupancy posterior p(o = 1 | z) (π⁻ for uninformative pixels).
struct PixelUpdate {
  double log_likelihood_ratio = 0.0;
  double posterior = 0.0;
};

// Binary entropy −p ln p − (1−p) ln(1−p), nats; 0 at p ∈ {0, 1}.
double BinaryEntropy(double p);

class BeamModel {
 public:
  BeamModel() = default;  // the default options
  static Result<BeamModel> Create(const BeamModelOptions& options);

  const BeamModelOptions& options() const { return options_; }

  // σ(d) = a + b d², metres.
  double Sigma(double d) const { return options_.sigma_a_m + options_.sigma_b_per_m * d * d; }
  double BackgroundDensity() const { return 1.0 / options_.max_range_m; }
  // True when the pixel can tell poses apart: the target is on the ray (d > 0)
  // and there is a return within range (0 < z <= R).
  bool Informative(double z, double d) const { return d > 0 && z > 0 && z <= options_.max_range_m; }

  // p(z | d, o = 0) and p(z | d, o = 1) for an informative pixel, outlier
  // included. `extra_variance_m2` widens the Gaussian: σ² → σ(d)² + extra
  // (the planner's allowance for process noise; 0 for a real update).
  double VisibleDensity(double z, double d, double extra_variance_m2 = 0.0) const;
  double OccludedDensity(double z, double d) const;

  // The occupancy chain: π⁻ = (1−s) π + s (1−π).
  static double Transition(double p_occupied, double switch_probability) {
    return p_occupied + switch_probability * (1.0 - 2.0 * p_occupied);
  }
  double SwitchProbability(bool after_push) const {
    return after_push ? options_.switch_after_push : options_.switch_after_look;
  }

  // Eq. 6.4's denominator: the likelihood of z marginalised over o given the
  // predicted prior π⁻ = p(o = 1) (already transitioned). For uninformative
  // pixels, the background constant 1/R.
  double PixelLikelihood(double z, double d, double prior_occupied, double extra_variance_m2 = 0.0) const;
  // p(o = 1 | z) given π⁻ (π⁻ itself for uninformative pixels).
  double OccupancyPosterior(double z, double d, double prior_occupied, double extra_variance_m2 = 0.0) const;
  // Both at once (what the filter calls).
  PixelUpdate Update(double z, double d, double prior_occupied, double extra_variance_m2 = 0.0) const;

 private:
  explicit BeamModel(const BeamModelOptions& options) : options_(options) {}
  BeamModelOptions options_;
};

}  // namespace vantage
