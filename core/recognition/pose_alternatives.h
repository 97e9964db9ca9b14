#pragma once
// Poses a hypothesis may have been confused with. A frying pan's bowl or a
// watering can's body fits the observed points equally well at any turn
// about the object's own up axis; only the handle or spout says which turn is
// right, and ICP, started from a template of the wrong side, settles on the
// body and stays there. Box-like parts fit as well upside down. These
// alternatives turn the pose about the object's axes through the centre of
// the points it explains, refine each by a short ICP (the pivot is not the
// exact axis of the well-fitted part) and keep those that explain clearly
// more of the observed points. The caller refines them fully and lets
// verification choose. When the pose already explains nearly all the points,
// no turn can gain enough, and nothing is tried.

#include <Eigen/Core>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/recognition/icp.h"
#include "core/recognition/point_index.h"

namespace vantage {

struct PoseAlternativesOptions {
  int yaw_steps = 24;              // turns about the object's z axis, 360° / yaw_steps apart (0 = none)
  bool flips = true;               // and 180° about its x and y axes
  double inlier_distance_m = 0.008;
  // An alternative must explain this many more of the points than the pose
  // itself: max(min_gain_points, min_gain_fraction · points).
  double min_gain_fraction = 0.03;
  int min_gain_points = 5;
  int max_alternatives = 2;        // the best ones, most points explained first
  int screen_points = 150;         // the short ICP of each turn: an even subset of the points ...
  int screen_icp_iterations = 8;   // ... and this many iterations from a 3 cm inlier distance
  Status Validate() const;
};

struct PoseAlternative {
  Pose3 X_CO;
  int inliers = 0;  // points within inlier_distance_m of the model's samples
};

// How many of `points_C` lie within `inlier_distance_m` of the model
// (`model_O`, its surface samples) placed at X_CO; and, when `centre_C` is
// given, their mean (unchanged when there are none).
int CountInliers(const std::vector<Eigen::Vector3f>& points_C, const PointIndex& model_O, const Pose3& X_CO,
                 double inlier_distance_m, Eigen::Vector3d* centre_C = nullptr);

// The alternatives of X_CO that explain more of `points_C`, best first.
// Empty when the pose explains none of the points, or so many that no turn
// could gain enough. `normals_O` (optional, one per model sample) makes the
// short ICP point-to-plane. Turns that are symmetric twins of X_CO (X_CO · S
// for one of `symmetry_motions_O`, within 5° and 1 cm) are not tried: they
// explain the same points.
Result<std::vector<PoseAlternative>> BetterPoseAlternatives(const std::vector<Eigen::Vector3f>& points_C,
                                                            const PointIndex& model_O, const Pose3& X_CO,
                                                            const PoseAlternativesOptions& options = {},
                                                            const std::vector<Eigen::Vector3f>* normals_O = nullptr,
                                                            const std::vector<Pose3>* symmetry_motions_O = nullptr);

}  // namespace vantage
