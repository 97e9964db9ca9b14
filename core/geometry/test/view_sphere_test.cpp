#include "core/geometry/view_sphere.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/common/random.h"

namespace vantage {
namespace {

double MinPairwiseAngle(const std::vector<Vec3>& d) {
  double best = 10;
  for (size_t i = 0; i < d.size(); ++i)
    for (size_t j = i + 1; j < d.size(); ++j) best = std::min(best, std::acos(std::clamp(d[i].dot(d[j]), -1.0, 1.0)));
  return best;
}

TEST(ViewSphere, HasNPointsAtRadiusLookingAtTheCentre) {
  for (int n : {42, 48, 128}) {
    ViewSphereOptions o;
    o.num_viewpoints = n;
    o.radius_m = 0.7;
    auto s = ViewSphere::Create(o);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    ASSERT_EQ(s->size(), n);
    for (const auto& v : s->viewpoints()) {
      EXPECT_NEAR(v.X_OC.translation().norm(), 0.7, 1e-9);
      EXPECT_NEAR(v.direction_O.norm(), 1.0, 1e-12);
      // The optical axis (+z of C) points at the centre.
      EXPECT_NEAR((v.X_OC.linear().col(2) + v.direction_O).norm(), 0.0, 1e-9);
      EXPECT_TRUE(IsValidPose(v.X_OC));
    }
  }
}

// The stated near-uniformity bound: the minimum pairwise angle is at least
// kFibonacciMinAngleFactor * sqrt(4π/N), on the sphere and the hemisphere.
TEST(ViewSphere, MinimumPairwiseAngleBound) {
  for (int n = 8; n <= 2000; n = n < 64 ? n + 1 : n * 5 / 4) {
    const double ideal = std::sqrt(4 * std::numbers::pi / n);
    EXPECT_GE(MinPairwiseAngle(FibonacciDirections(n)), kFibonacciMinAngleFactor * ideal) << "N = " << n;
    // The hemisphere has half the area: spacing sqrt(2π/N).
    const double ideal_half = std::sqrt(2 * std::numbers::pi / n);
    EXPECT_GE(MinPairwiseAngle(FibonacciDirections(n, true)), kFibonacciMinAngleFactor * ideal_half) << "N = " << n;
  }
}

TEST(ViewSphere, CoversTheSphere) {
  // Every random direction has a viewpoint within 1.5 ideal spacings.
  const int n = 48;
  const auto d = FibonacciDirections(n);
  RandomEngine rng = MakeEngine(5);
  std::normal_distribution<double> g;
  const double ideal = std::sqrt(4 * std::numbers::pi / n);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 q = Vec3(g(rng), g(rng), g(rng)).normalized();
    double nearest = 10;
    for (const auto& p : d) nearest = std::min(nearest, std::acos(std::clamp(p.dot(q), -1.0, 1.0)));
    EXPECT_LE(nearest, 1.5 * ideal);
  }
}

TEST(ViewSphere, UpperHemisphereStaysAboveTheMinimumElevation) {
  ViewSphereOptions o;
  o.num_viewpoints = 42;
  o.upper_hemisphere = true;
  o.min_elevation_rad = 0.2;
  auto s = ViewSphere::Create(o);
  ASSERT_TRUE(s.ok());
  for (const auto& v : s->viewpoints()) EXPECT_GE(v.direction_O.z(), std::sin(0.2) - 1e-12);
}

TEST(ViewSphere, GraphIsConnectedAndSymmetric) {
  for (bool hemi : {false, true}) {
    ViewSphereOptions o;
    o.num_viewpoints = 42;
    o.upper_hemisphere = hemi;
    auto s = ViewSphere::Create(o);
    ASSERT_TRUE(s.ok());
    EXPECT_TRUE(IsConnected(s->adjacency()));
    for (int i = 0; i < s->size(); ++i)
      for (auto [j, w] : s->adjacency()[i]) {
        EXPECT_NEAR(w, s->GreatCircleDistance(i, j), 1e-12);
        bool back = false;
        for (auto [k, w2] : s->adjacency()[j]) back |= (k == i);
        EXPECT_TRUE(back) << i << "->" << j;
      }
  }
}

TEST(FloydWarshall, EqualsDijkstraAndPathsAddUp) {
  ViewSphereOptions o;
  o.num_viewpoints = 42;
  o.upper_hemisphere = true;
  auto s = ViewSphere::Create(o);
  ASSERT_TRUE(s.ok());
  const AllPairsPaths all = FloydWarshall(s->adjacency());
  RandomEngine rng = MakeEngine(9);
  for (int trial = 0; trial < 50; ++trial) {
    const int a = static_cast<int>(rng() % s->size()), b = static_cast<int>(rng() % s->size());
    const auto dist = Dijkstra(s->adjacency(), a);
    EXPECT_NEAR(all.cost[a][b], dist[b], 1e-9);
    // A path is never shorter than the great circle, and its edges sum to its cost.
    EXPECT_GE(all.cost[a][b] + 1e-12, s->GreatCircleDistance(a, b));
    const auto path = all.Path(a, b);
    ASSERT_FALSE(path.empty());
    EXPECT_EQ(path.front(), a);
    EXPECT_EQ(path.back(), b);
    double sum = 0;
    for (size_t k = 1; k < path.size(); ++k) sum += s->GreatCircleDistance(path[k - 1], path[k]);
    EXPECT_NEAR(sum, all.cost[a][b], 1e-9);
  }
}

TEST(FloydWarshall, DisconnectedGraphHasInfiniteCost) {
  std::vector<std::vector<std::pair<int, double>>> g(3);
  g[0].emplace_back(1, 1.0);
  g[1].emplace_back(0, 1.0);
  const auto all = FloydWarshall(g);
  EXPECT_TRUE(std::isinf(all.cost[0][2]));
  EXPECT_TRUE(all.Path(0, 2).empty());
  EXPECT_FALSE(IsConnected(g));
}

TEST(ViewSphereOptions, RejectsBadValues) {
  ViewSphereOptions o;
  o.num_viewpoints = 0;
  EXPECT_EQ(ViewSphere::Create(o).status().code(), StatusCode::kInvalidArgument);
  o = ViewSphereOptions();
  o.radius_m = -1;
  EXPECT_NE(ViewSphere::Create(o).status().message().find("radius_m"), std::string::npos);
}

}  // namespace
}  // namespace vantage
