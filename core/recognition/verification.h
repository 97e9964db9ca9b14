#pragma once
// Global hypothesis verification (dissertation sec. 4.5, after Aldoma et al.
// 2012 and Papazov & Burschka 2011). Each hypothesis (model, X_CO) is rendered
// into the sensor and compared with the observed depth, pixel by pixel:
//   support    the model's pixels whose observed depth lies within ±ε of the
//              rendered depth (points it explains);
//   occlusion  the model's pixels where the rendered surface lies in front of
//              the observed one by more than δ: the object there would hide a
//              point the sensor did see, so the hypothesis is physically
//              impossible at those pixels.
// Acceptance: support / rendered pixels >= min_support_fraction and
//   score = support − w · occlusion > 0.
// Conflicts: two accepted hypotheses conflict when the pixels they explain
// overlap by more than max_overlap of the smaller set; non-maximum
// suppression over that conflict graph keeps the best-scoring ones.

#include <vector>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/render/depth_image.h"
#include "core/render/renderer.h"

namespace vantage {

struct VerificationOptions {
  double inlier_band_m = 0.006;        // ε
  double occlusion_margin_m = 0.02;    // δ
  double occlusion_weight = 2.0;       // w
  double min_support_fraction = 0.45;  // chosen on the validation scenes (0.35: 1 point less precision)
  double max_overlap = 0.3;
  int downsample = 2;                  // verify at 1/downsample resolution (speed)
  int num_threads = 1;                 // hypotheses rendered in parallel
  Status Validate() const;
};

struct HypothesisToVerify {
  int mesh_id = 0;   // in the Renderer passed to VerifyHypotheses
  Pose3 X_CO;
  // A sphere that contains the mesh, in the object frame. When given
  // (radius > 0), only the image window it projects to is rendered; the
  // result is the same, the cost proportional to the object's image size.
  Vec3 bounding_centre_O = Vec3::Zero();
  double bounding_radius_m = 0;
};

struct VerificationResult {
  int rendered_px = 0;
  int support_px = 0;
  int occluding_px = 0;
  double score = 0;
  bool accepted = false;      // passed the acceptance function
  bool kept = false;          // accepted and survived non-maximum suppression
  double support_fraction() const { return rendered_px ? static_cast<double>(support_px) / rendered_px : 0.0; }
};

// One result per hypothesis, in the input order.
Result<std::vector<VerificationResult>> VerifyHypotheses(const DepthImage& observed, const PinholeCamera& camera,
                                                         const Renderer& renderer,
                                                         const std::vector<HypothesisToVerify>& hypotheses,
                                                         const VerificationOptions& options = {});

}  // namespace vantage
