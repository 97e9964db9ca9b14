#include "core/geometry/view_sphere.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <string>

namespace vantage {

Status ViewSphereOptions::Validate() const {
  if (num_viewpoints < 1 || num_viewpoints > 100000)
    return InvalidArgument("view_sphere.num_viewpoints must be in 1..100000 (got " + std::to_string(num_viewpoints) + ")");
  if (!(std::isfinite(radius_m) && radius_m > 0))
    return InvalidArgument("view_sphere.radius_m must be finite and > 0 (got " + std::to_string(radius_m) + ")");
  if (!(min_elevation_rad >= 0 && min_elevation_rad < std::numbers::pi / 2))
    return InvalidArgument("view_sphere.min_elevation_rad must be in [0, pi/2)");
  if (neighbours < 1) return InvalidArgument("view_sphere.neighbours must be >= 1");
  if (!(up_O.allFinite() && up_O.norm() > 0)) return InvalidArgument("view_sphere.up_O must be a finite non-zero vector");
  return Status::Ok();
}

std::vector<Vec3> FibonacciDirections(int n, bool upper_hemisphere, double min_elevation_rad) {
  std::vector<Vec3> dirs;
  dirs.reserve(n);
  const double golden = (1.0 + std::sqrt(5.0)) / 2.0;
  // z is uniform in [z_lo, 1]: equal-area bands, so the points are uniform in area.
  const double z_lo = upper_hemisphere ? std::sin(min_elevation_rad) : -1.0;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (1.0 - z_lo) * (i + 0.5) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = 2.0 * std::numbers::pi * i / golden;
    dirs.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  return dirs;
}

Result<ViewSphere> ViewSphere::Create(const ViewSphereOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  ViewSphere s;
  s.options_ = options;
  for (const Vec3& d : FibonacciDirections(options.num_viewpoints, options.upper_hemisphere, options.min_elevation_rad)) {
    s.viewpoints_.push_back({d, LookAt(options.radius_m * d, Vec3::Zero(), options.up_O)});
  }
  const int n = s.size();
  const int k = std::min(options.neighbours, n - 1);
  s.adjacency_.assign(n, {});
  std::vector<std::vector<char>> linked(n, std::vector<char>(n, 0));
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> by_dist;
    for (int j = 0; j < n; ++j)
      if (j != i) by_dist.emplace_back(s.GreatCircleDistance(i, j), j);
    std::partial_sort(by_dist.begin(), by_dist.begin() + k, by_dist.end());
    for (int m = 0; m < k; ++m) linked[i][by_dist[m].second] = linked[by_dist[m].second][i] = 1;
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      if (linked[i][j]) s.adjacency_[i].emplace_back(j, s.GreatCircleDistance(i, j));
  return s;
}

double ViewSphere::GreatCircleDistance(int i, int j) const {
  const double c = std::clamp(viewpoints_[i].direction_O.dot(viewpoints_[j].direction_O), -1.0, 1.0);
  return options_.radius_m * std::acos(c);
}

int ViewSphere::Nearest(const Vec3& dir_O) const {
  int best = 0;
  double best_dot = -2;
  const Vec3 d = dir_O.normalized();
  for (int i = 0; i < size(); ++i) {
    const double c = viewpoints_[i].direction_O.dot(d);
    if (c > best_dot) best_dot = c, best = i;
  }
  return best;
}

AllPairsPaths FloydWarshall(const std::vector<std::vector<std::pair<int, double>>>& adjacency) {
  const int n = static_cast<int>(adjacency.size());
  constexpr double kInf = std::numeric_limits<double>::infinity();
  AllPairsPaths out;
  out.cost.assign(n, std::vector<double>(n, kInf));
  out.next.assign(n, std::vector<int>(n, -1));
  for (int i = 0; i < n; ++i) {
    out.cost[i][i] = 0;
    out.next[i][i] = i;
    for (auto [j, w] : adjacency[i]) {
      if (w < out.cost[i][j]) out.cost[i][j] = w, out.next[i][j] = j;
    }
  }
  for (int m = 0; m < n; ++m)
    for (int i = 0; i < n; ++i) {
      if (out.cost[i][m] == kInf) continue;
      for (int j = 0; j < n; ++j) {
        const double via = out.cost[i][m] + out.cost[m][j];
        if (via < out.cost[i][j]) out.cost[i][j] = via, out.next[i][j] = out.next[i][m];
      }
    }
  return out;
}

std::vector<int> AllPairsPaths::Path(int from, int to) const {
  if (next[from][to] < 0) return {};
  std::vector<int> path{from};
  while (from != to) {
    from = next[from][to];
    path.push_back(from);
  }
  return path;
}

std::vector<double> Dijkstra(const std::vector<std::vector<std::pair<int, double>>>& adjacency, int source) {
  const int n = static_cast<int>(adjacency.size());
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  dist[source] = 0;
  queue.emplace(0.0, source);
  while (!queue.empty()) {
    auto [d, i] = queue.top();
    queue.pop();
    if (d > dist[i]) continue;
    for (auto [j, w] : adjacency[i])
      if (d + w < dist[j]) dist[j] = d + w, queue.emplace(dist[j], j);
  }
  return dist;
}

bool IsConnected(const std::vector<std::vector<std::pair<int, double>>>& adjacency) {
  if (adjacency.empty()) return true;
  for (double d : Dijkstra(adjacency, 0))
    if (!std::isfinite(d)) return false;
  return true;
}

}  // namespace vantage
