#pragma once
// The multi-object view-planning loop of dissertation Algorithm 1, as a
// state machine a server can hold per session (no gRPC here).
//
// Every observation is a depth image's clusters with the camera pose X_WC.
// Clusters are associated with objects through a table occupancy grid (sec.
// 5.6.1): every object owns the grid cells its points have covered (their
// projection on the table plane, z up); a cluster joins the object whose
// cells it overlaps most (at least `min_overlap_fraction` of its own cells,
// one cell of slack), else the nearest object whose centroid lies within
// `association_radius_m`, else it becomes a new object. Cells, not centroids,
// because the centroid of the visible surface moves by up to the object's
// radius when the camera goes round it. Each undecided object seen is updated by Bayes' rule
// with the observation model at the planning viewpoint nearest the camera's
// direction from the object (lines 7–13; the camera is not turned to face
// every object — its own orientation is used for the occlusion mapping). A
// priority queue orders undecided objects by their probability of being of
// interest (line 15). NextBestView pops the most likely object and asks the
// policy for its next viewpoint or a decision (lines 18–31); when no object is
// left it proposes views of unexplored parts of the table (line 25) — around
// the objects seen, or, when none was seen, around the point where the first
// camera's axis meets the table plane — and then reports that the scene is
// done.

#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/active/belief.h"
#include "core/active/detector_sensor.h"
#include "core/active/observation_model.h"
#include "core/active/policies.h"
#include "core/common/random.h"
#include "core/geometry/camera.h"
#include "core/render/depth_image.h"

namespace vantage {

struct ActiveSessionOptions {
  double association_radius_m = 0.06;  // cluster ↔ object centroids, on the table plane (fallback)
  double min_overlap_fraction = 0.2;   // of a cluster's cells that must overlap an object's
  double grid_cell_m = 0.02;           // occupancy grid resolution
  double default_radius_m = 1.0;       // view sphere radius when a camera distance is unusable
  double min_radius_m = 0.4, max_radius_m = 2.0;  // adapted radius ρ = distance camera–object, clamped
  int explore_views = 6;               // azimuth steps of the exploration ring around the scene
  double explore_elevation_rad = 0.6;
  int max_steps_per_object = 0;        // 0 = as many as there are planning viewpoints
  std::uint64_t seed = 0;              // for the random policy
  Status Validate() const;
};

// One segmented cluster of an observation.
struct ClusterObservation {
  Vec3 centroid_W;
  int top_template = -1;       // the VP-Tree's best template, −1 = no detection
  int psi = kNotOccluded;      // occlusion state in the observing camera
  int num_points = 0;
  std::vector<Vec3> footprint_W;  // points of the cluster (any subset), for the occupancy grid; empty = centroid only
};

struct TrackedObject {
  int id = 0;
  Vec3 centroid_W = Vec3::Zero();
  Belief belief;
  std::vector<bool> visited;   // planning viewpoints measured from
  int measurements = 0;
  bool decided = false;
  int decision = -1;           // hypothesis, when decided
  double decision_probability = 0;
  int last_view = -1;
  double radius_m = 1.0;
  std::set<std::pair<int, int>> cells;  // occupancy grid cells covered so far
};

struct ObserveOutcome {
  std::vector<int> updated_ids;  // objects created or updated, in the order of objects()
  int unseen_object_id = 0;      // the object the unseen-object rule measured, 0 = none
};

struct NextView {
  enum class Kind { kMove, kExplore, kDone };
  Kind kind = Kind::kDone;
  Pose3 X_WC = Pose3::Identity();  // where to put the camera (kMove, kExplore)
  int object_id = -1;              // the object under evaluation (kMove)
  int view = -1;                   // its planning viewpoint
  std::vector<int> decided_now;    // objects decided while answering this call
};

class ActiveSession {
 public:
  // `model` and `policy` must outlive the session.
  static Result<ActiveSession> Create(const ObservationModel& model, const ViewPolicy& policy,
                                      const ActiveSessionOptions& options = {});

  // Updates every object the clusters belong to, seen by `camera` at X_WC
  // (the camera's intrinsics decide what was in its field of view).
  // INVALID_ARGUMENT for a bad pose or cluster (non-finite, template out of
  // range, bad ψ); on error nothing changes.
  //
  // The unseen-object rule: when the object under evaluation is in the field
  // of view (its centroid projects into the image in front of the camera) but
  // no cluster joined it — hidden behind another object, or segmented into a
  // neighbour — it gets a fully occluded "no detection" measurement from this
  // viewpoint: no information about its class, but the view counts as
  // visited, so the policy does not propose it again and again.
  Result<ObserveOutcome> Observe(const Pose3& X_WC, const PinholeCamera& camera,
                                 const std::vector<ClusterObservation>& clusters);
  // FAILED_PRECONDITION before the first observation.
  Result<NextView> NextBestView();

  const std::vector<TrackedObject>& objects() const { return objects_; }
  const TrackedObject* Find(int id) const;
  int current_object() const { return current_; }
  int observations() const { return num_observations_; }
  const ObservationModel& model() const { return *model_; }

  // The session's state as bytes (objects, beliefs, the queue's position,
  // the exploration step, the random engine) and back, for a store that
  // keeps sessions across restarts. Restore needs a session made by Create
  // with the same model, policy and options; DATA_LOSS for bytes that are
  // truncated, of another format version, or do not fit the model. A
  // restored session continues exactly as the saved one would have.
  std::string Snapshot() const;
  Status Restore(const std::string& bytes);

 private:
  Status ApplyClusters(const Pose3& X_WC, const std::vector<ClusterObservation>& clusters,
                       std::vector<TrackedObject>& objects) const;
  std::set<std::pair<int, int>> CellsOf(const ClusterObservation& c) const;
  int Associate(const ClusterObservation& c, const std::set<std::pair<int, int>>& cells,
                const std::vector<TrackedObject>& objects) const;
  const ObservationModel* model_ = nullptr;
  const ViewPolicy* policy_ = nullptr;
  ActiveSessionOptions options_;
  std::vector<TrackedObject> objects_;
  int current_ = -1;                         // object under evaluation (id), −1 = unassigned
  int num_observations_ = 0;
  int explored_ = 0;
  Pose3 X_WC_first_ = Pose3::Identity();  // the first observation's camera (where exploration starts)
  RandomEngine rng_;
};

}  // namespace vantage
