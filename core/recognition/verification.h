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
//   continuation  (an addition to the dissertation's function, after the
//              clutter term of Aldoma et al.) the silhouette edges of the
//              model where the observed surface it explains goes on, smoothly
//              and off the table, past the edge: the sign of a small model
//              fitted into part of a larger object, or across two touching
//              ones. At the true object's edges the observed depth jumps (to
//              the background or the table behind it).
//   penetration  (given the table plane and the model's surface samples) how
//              deep the model reaches below the table: a hypothesis whose
//              centre is above the table but whose surface goes through it
//              cannot be (a jerry can upside down on its handle, a vase on
//              its neck). Hypotheses centred below the plane (the floor past
//              the table's edge) are not tested.
// Acceptance: support / rendered pixels >= min_support_fraction,
//   score = support − w · occlusion > 0, continuation <= max_continuation and
//   penetration <= max_table_penetration_m.
// Conflicts: two accepted hypotheses conflict when the pixels they explain
// overlap by more than max_overlap of the smaller set; non-maximum
// suppression over that conflict graph keeps the best-scoring ones.

#include <Eigen/Core>
#include <algorithm>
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
  // The continuation test. An edge of the model is a (support pixel,
  // direction) pair whose neighbour in that direction (one of 8) is not
  // rendered; it continues when the observed depth steps by at most
  // continuity_step_m from it to the pixels 2 and 4 steps out (beyond ICP's
  // misalignment), neither of them rendered nor on the table plane.
  // Chosen on the validation scenes: 0.1 and 0.05 give the same recall,
  // 0.02 loses 3 points of it; without the test precision is 3.7 points lower.
  double max_continuation = 0.1;       // share of the edges that may continue (1 = test off)
  double continuity_step_m = 0.012;    // largest depth step, per 2 pixels of the verification image, of a smooth surface
  double table_band_m = 0.010;         // points this close to the table plane are the table
  int min_edges = 12;                  // fewer edges than this: the share is not measured (0)
  // 99 % of true positives on the validation scenes reach < 2 mm below the
  // table; wrongly flipped poses 4–10 cm. 1e9 turns the test off.
  double max_table_penetration_m = 0.015;
  int downsample = 2;                  // verify at 1/downsample resolution (speed)
  int num_threads = 1;                 // hypotheses rendered in parallel
  Status Validate() const;
};

// The table plane n·p + d = 0 in the camera frame (segmentation.h), when one
// was found: its pixels are background for the continuation test.
struct VerificationContext {
  bool has_table_plane = false;
  Eigen::Vector4f table_plane_C = Eigen::Vector4f::Zero();
};

struct HypothesisToVerify {
  int mesh_id = 0;   // in the Renderer passed to VerifyHypotheses
  Pose3 X_CO;
  // A sphere that contains the mesh, in the object frame. When given
  // (radius > 0), only the image window it projects to is rendered; the
  // result is the same, the cost proportional to the object's image size.
  Vec3 bounding_centre_O = Vec3::Zero();
  double bounding_radius_m = 0;
  // The model's surface samples in O, for the penetration test (optional;
  // not owned, must outlive the call).
  const std::vector<Eigen::Vector3f>* samples_O = nullptr;
};

struct VerificationResult {
  int rendered_px = 0;
  int support_px = 0;
  int occluding_px = 0;
  int edges = 0;              // silhouette edges at support pixels (see VerificationOptions)
  int continuing_edges = 0;   // of those, where the observed surface goes on
  double penetration_m = 0;   // deepest sample below the table plane (0 when not tested)
  double score = 0;
  bool accepted = false;      // passed the acceptance function
  bool kept = false;          // accepted and survived non-maximum suppression
  double support_fraction() const { return rendered_px ? static_cast<double>(support_px) / rendered_px : 0.0; }
  double continuation(int min_edges) const {
    return edges >= std::max(1, min_edges) ? static_cast<double>(continuing_edges) / edges : 0.0;
  }
};

// One result per hypothesis, in the input order.
Result<std::vector<VerificationResult>> VerifyHypotheses(const DepthImage& observed, const PinholeCamera& camera,
                                                         const Renderer& renderer,
                                                         const std::vector<HypothesisToVerify>& hypotheses,
                                                         const VerificationOptions& options = {},
                                                         const VerificationContext& context = {});

}  // namespace vantage
