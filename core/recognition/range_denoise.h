#pragma once
// Range noise: estimated from the cloud, and smoothed along the sensor's rays.
//
// A depth camera errs mostly along its rays (axial noise). With a few
// millimetres of it the feature stage's 2 cm surface smoothing copes; with a
// centimetre, normals and SHOT descriptors are noise (Fig. 4.5). This stage
// measures the noise first and smooths only as much as it needs:
//
//  1. Estimate: around a seeded sample of points, fit a paraboloid to the
//     range r as a function of the lateral position (the point's direction from the
//     sensor, in metres at the cloud's median depth). The robust spread of the
//     residuals (1.4826 × median |residual|), its median over the samples, is
//     the range noise σ̂. The paraboloid absorbs the curvature of thin parts
//     (a plane would read a 1 cm handle as 1.3 mm of noise); silhouettes and
//     folds are outvoted.
//  2. Smooth: when σ̂ exceeds trigger_sigma_m, every point keeps its ray and
//     takes the range of the plane fitted to its lateral neighbours within a
//     radius chosen so that about (σ̂ / target_sigma_m)² points average out;
//     neighbours more than inlier_sigmas·σ̂ from the local median range (the
//     other side of a fold, the background) are left out of the fit.
//
// The points are in the sensor's frame C (sensor at the origin, +z forward).
// Lateral position ignores depth, so this is the depth-image filter of an
// organised cloud, done on points (it works on any cloud seen from C).

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/common/status.h"
#include "core/common/fields.h"

namespace vantage {

struct RangeDenoiseOptions {
  bool enabled = true;
  double trigger_sigma_m = 0.002;   // smooth only when the estimated range noise exceeds this
  double target_sigma_m = 0.0005;   // the noise left after smoothing, about
  double max_radius_m = 0.015;      // lateral radius cap (shape detail is lost beyond it)
  double estimate_radius_m = 0.01;  // lateral neighbourhood of the noise estimate
  int estimate_samples = 400;       // seeded sample of points for the estimate
  double inlier_sigmas = 3.0;       // range window around the local median, in σ̂
  bool quadratic_fit = true;        // smooth with paraboloids (keep curvature) rather than planes (less variance)
  std::uint64_t seed = 0;
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, RangeDenoiseOptions>
void VisitFields(Io& io, S& o) {
  io(o.enabled);
  io(o.trigger_sigma_m);
  io(o.target_sigma_m);
  io(o.max_radius_m);
  io(o.estimate_radius_m);
  io(o.estimate_samples);
  io(o.inlier_sigmas);
  io(o.quadratic_fit);
  io(o.seed);
}
VANTAGE_FIELDS_COUNTED(RangeDenoiseOptions, 72);

struct RangeNoiseEstimate {
  double sigma_m = 0;              // robust σ of the range residuals
  double points_per_m2 = 0;        // lateral density at the median depth
  double median_depth_m = 0;
  int samples = 0;                 // neighbourhoods that gave a residual
};

// Step 1 alone. Needs at least a few dozen points in front of the sensor
// (z > 0); otherwise returns samples = 0.
Result<RangeNoiseEstimate> EstimateRangeNoise(const std::vector<Eigen::Vector3f>& points_C,
                                              const RangeDenoiseOptions& options);

struct RangeDenoiseResult {
  std::vector<Eigen::Vector3f> points_C;  // same order and count as the input
  RangeNoiseEstimate estimate;
  double radius_m = 0;  // lateral radius used; 0 = left as it was
};

// Steps 1 and 2. Points with z <= 0 or non-finite ones are passed through.
Result<RangeDenoiseResult> DenoiseRanges(const std::vector<Eigen::Vector3f>& points_C,
                                         const RangeDenoiseOptions& options);

}  // namespace vantage
