#pragma once
// The rotational symmetries of a model, found from its mesh at training time.
//
// A motion S of the object frame (a rotation R about a centre c,
// p -> R (p - c) + c) is a symmetry when it maps the surface onto itself: 95 %
// of the moved surface samples lie within the tolerance (1 % of the
// diameter, at least 1 mm) of the surface. Candidate axes through the
// surface centroid c: the vertical (+z of O), horizontal axes every
// horizontal_step_deg, and the principal axes of the surface, each refined
// (turned in steps down to 0.25°) when it comes near passing. On each axis
// the finder tries a continuous symmetry (three unrelated angles must all
// pass) and then n-fold ones, n = max_order ... 2 (the largest that passes).
// The discrete generators are closed into a group (each element checked
// again); a continuous axis keeps one flip perpendicular to it (the others
// are that flip composed with turns about the axis). Two continuous axes
// make the model spherical.
//
// Used for pose errors that do not count a symmetric twin as wrong (ADD-S,
// MSSD of the BOP toolkit: Hodaň et al., "BOP challenge 2020"), for matching
// detections to objects, and to skip pose alternatives that are twins.

#include <cstdint>
#include <string>
#include <vector>

#include "core/geometry/pose.h"
#include "core/mesh/mesh.h"
#include "core/common/fields.h"

namespace vantage {

struct SymmetryOptions {
  // A motion is a symmetry when the `quantile` of the distances from the
  // moved surface to the surface is at most max(min_tolerance_m,
  // tolerance_fraction · diameter).
  double tolerance_fraction = 0.01;
  double min_tolerance_m = 0.001;
  double quantile = 0.95;
  int max_order = 12;                // n-fold orders tried: 2 .. max_order
  double horizontal_step_deg = 5.0;  // spacing of the horizontal candidate axes
  int query_samples = 1500;          // moved points per test
  int reference_samples = 60000;     // the surface they are compared with
  std::uint64_t seed = 0;
};

template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, SymmetryOptions>
void VisitFields(Io& io, S& o) {
  io(o.tolerance_fraction);
  io(o.min_tolerance_m);
  io(o.quantile);
  io(o.max_order);
  io(o.horizontal_step_deg);
  io(o.query_samples);
  io(o.reference_samples);
  io(o.seed);
}
VANTAGE_FIELDS_COUNTED(SymmetryOptions, 56);

struct ModelSymmetry {
  Vec3 centre_O = Vec3::Zero();       // every symmetry axis passes through it
  bool continuous = false;            // a body of revolution about axis_O
  bool spherical = false;             // continuous about every axis
  Vec3 axis_O = Vec3::UnitZ();        // when continuous
  std::vector<Mat3> rotations{Mat3::Identity()};  // the discrete group (with the identity)

  bool none() const { return !continuous && !spherical && rotations.size() <= 1; }
  // "none", "continuous about (0.00, 0.00, 1.00) + 1 flip", "8 rotations", "spherical".
  std::string Describe() const;
  // The symmetry motions of O (p -> X·p): the discrete group, each composed
  // with `continuous_steps` turns about the axis when continuous; for a
  // spherical model `continuous_steps`² rotations spread over SO(3).
  std::vector<Pose3> Motions(int continuous_steps = 36) const;
};

// Deterministic for options.seed.
ModelSymmetry FindSymmetry(const TriangleMesh& mesh_O, const SymmetryOptions& options = {});

// Pose errors up to symmetry (X_est, X_true: the object frame in any frame).
// MSSD: min over motions S of the max distance of the mesh samples.
double MssdError(const std::vector<Eigen::Vector3f>& points_O, const std::vector<Pose3>& motions, const Pose3& X_est,
                 const Pose3& X_true);
// The smallest rotation angle between R_est and R_true·S, radians.
double SymmetricRotationError(const std::vector<Pose3>& motions, const Pose3& X_est, const Pose3& X_true);
// The smallest distance between the origin of X_est and that of X_true·S.
double SymmetricOriginDistance(const std::vector<Pose3>& motions, const Pose3& X_est, const Pose3& X_true);

}  // namespace vantage
