#pragma once
// Push candidates (dissertation sec. 6.4.2, Fig. 6.7): points of the
// observed surface from which a push towards a sampled pose of the target
// passes through it, and the path score of the dissertation's heuristic
// baseline (the push through the most pose samples).
#include <vector>

#include "core/common/random.h"
#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/interactive/rollout_world.h"

namespace vantage {

struct PushSamplingOptions {
  int candidates = 32;                  // pushes evaluated per decision
  double max_contact_distance_m = 0.35; // contact points within this horizontal distance of the aim
  double min_contact_distance_m = 0.02; // ... and at least this far (a push needs room to start)
  double min_height_m = 0.01;           // surface points at least this high above the table (on objects)
  Status Validate() const;
};

// Up to `options.candidates` pushes: contact points drawn (without
// repetition, uniformly) from `surface_W` — observed points in the world
// frame — within reach of `aim_W`, each pushing horizontally towards
// `aim_W` with the pusher's force and duration. Fewer when fewer points
// qualify; none when none does.
std::vector<PushAction> SamplePushes(const std::vector<Vec3>& surface_W, const Vec3& aim_W,
                                     const PusherOptions& pusher, const PushSamplingOptions& options,
                                     RandomEngine& rng);

// How many of `centres_W` lie within `radius_m` (horizontally) of the path
// the pusher sweeps: from the contact point `reach_m` along the direction.
int PointsOnPath(const PushAction& push, const std::vector<Vec3>& centres_W, double radius_m, double reach_m);

// How far the pusher travels under a constant force from rest for the
// push's duration, neglecting what it hits: F t² / (2 m), metres.
double PushReach(const PushAction& push, const PusherOptions& pusher);

}  // namespace vantage
