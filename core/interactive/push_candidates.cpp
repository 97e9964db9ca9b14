#include "core/interactive/push_candidates.h"

#include <algorithm>
#include <numeric>

namespace vantage {

Status PushSamplingOptions::Validate() const {
  if (candidates < 1 || candidates > 1024) return InvalidArgument("sampling.candidates must be in 1..1024");
  if (!(max_contact_distance_m > min_contact_distance_m && min_contact_distance_m >= 0))
    return InvalidArgument("sampling: need 0 <= min_contact_distance_m < max_contact_distance_m");
  if (!(min_height_m >= 0)) return InvalidArgument("sampling.min_height_m must be >= 0");
  return Status::Ok();
}

std::vector<PushAction> SamplePushes(const std::vector<Vec3>& surface_W, const Vec3& aim_W,
                                     const PusherOptions& pusher, const PushSamplingOptions& options,
                                     RandomEngine& rng) {
  std::vector<int> eligible;
  for (size_t i = 0; i < surface_W.size(); ++i) {
    const Vec3& p = surface_W[i];
    if (!p.allFinite() || p.z() < options.min_height_m) continue;
    const double d = (p.head<2>() - aim_W.head<2>()).norm();
    if (d >= options.min_contact_distance_m && d <= options.max_contact_distance_m)
      eligible.push_back(static_cast<int>(i));
  }
  // A partial Fisher–Yates shuffle: the first `candidates` of a uniform permutation.
  const int n = std::min<int>(options.candidates, static_cast<int>(eligible.size()));
  for (int k = 0; k < n; ++k) {
    const int j = std::uniform_int_distribution<int>(k, static_cast<int>(eligible.size()) - 1)(rng);
    std::swap(eligible[k], eligible[j]);
  }
  std::vector<PushAction> out;
  for (int k = 0; k < n; ++k) {
    PushAction a;
    a.contact_W = surface_W[eligible[k]];
    Vec3 d = aim_W - a.contact_W;
    d.z() = 0;
    a.direction_W = d.normalized();
    a.force_n = pusher.force_n;
    a.duration_s = pusher.duration_s;
    out.push_back(a);
  }
  return out;
}

int PointsOnPath(const PushAction& push, const std::vector<Vec3>& centres_W, double radius_m, double reach_m) {
  Vec3 d = push.direction_W;
  d.z() = 0;
  if (d.norm() < 1e-12) return 0;
  d.normalize();
  int count = 0;
  for (const Vec3& c : centres_W) {
    const Eigen::Vector2d rel = (c - push.contact_W).head<2>();
    const double along = rel.dot(d.head<2>());
    const double across = std::abs(rel.x() * d.y() - rel.y() * d.x());
    count += along >= -radius_m && along <= reach_m + radius_m && across <= radius_m;
  }
  return count;
}

double PushReach(const PushAction& push, const PusherOptions& pusher) {
  return push.force_n * push.duration_s * push.duration_s / (2 * pusher.mass_kg);
}

}  // namespace vantage
