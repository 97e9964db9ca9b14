// The radius grid and the bounded nearest-neighbour search against brute
// force: the same neighbours, exactly.
#include "core/recognition/radius_grid.h"

#include "core/recognition/point_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <random>

namespace vantage {
namespace {

std::vector<int> BruteForce(const std::vector<Eigen::Vector3f>& pts, const Eigen::Vector3f& q, float r) {
  std::vector<int> out;
  for (size_t i = 0; i < pts.size(); ++i)
    if (pts[i].allFinite() && (pts[i] - q).squaredNorm() <= r * r) out.push_back(static_cast<int>(i));
  return out;
}

void ExpectSameAsBruteForce(const std::vector<Eigen::Vector3f>& pts, float cell_m, std::mt19937& rng, float extent_m) {
  const RadiusGrid grid(pts, cell_m);
  std::uniform_real_distribution<float> u(-0.2f * extent_m, 1.2f * extent_m);  // some queries outside the cloud
  std::uniform_real_distribution<float> radius(0.0f, 0.3f * extent_m);
  std::vector<int> idx;
  std::vector<float> d2;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3f q(u(rng), u(rng), u(rng));
    const float r = radius(rng);
    grid.Within(q, r, &idx, &d2);
    ASSERT_EQ(idx.size(), d2.size());
    for (size_t k = 0; k < idx.size(); ++k) EXPECT_FLOAT_EQ(d2[k], (pts[idx[k]] - q).squaredNorm());
    // SumWithin: the same points, summed in the order they were visited.
    Eigen::Vector3f sum, visited_sum = Eigen::Vector3f::Zero();
    int count = -1;
    grid.SumWithin(q, r, &sum, &count);
    grid.ForEachWithin(q, r, [&](int j, float) { visited_sum += pts[j]; });
    EXPECT_EQ(count, static_cast<int>(idx.size()));
    EXPECT_EQ(sum, visited_sum);
    std::sort(idx.begin(), idx.end());
    ASSERT_EQ(idx, BruteForce(pts, q, r)) << "query " << q.transpose() << " radius " << r;
  }
}

TEST(RadiusGrid, FindsExactlyThePointsWithinTheRadius) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 0.3f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  for (float cell : {0.005f, 0.02f, 0.5f}) ExpectSameAsBruteForce(pts, cell, rng, 0.3f);
}

TEST(RadiusGrid, PointsOnASurfaceAndOnCellBorders) {
  // A plane of points on a regular lattice whose spacing equals the cell
  // size: many points lie exactly on cell borders and at exactly the radius.
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) pts.emplace_back(0.01f * i, 0.01f * j, 0.5f);
  const RadiusGrid grid(pts, 0.01f);
  std::vector<int> idx;
  grid.Within(pts[20 * 40 + 20], 0.02f, &idx, nullptr);
  EXPECT_EQ(idx.size(), BruteForce(pts, pts[20 * 40 + 20], 0.02f).size());
  EXPECT_GE(idx.size(), 9u);  // at least the 3×3 block around it
  std::mt19937 rng(3);
  ExpectSameAsBruteForce(pts, 0.01f, rng, 0.4f);
}

TEST(RadiusGrid, IgnoresNonFinitePointsAndQueries) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Eigen::Vector3f> pts{{0, 0, 0}, {nan, 0, 0}, {0.001f, 0, 0}, {0, std::numeric_limits<float>::infinity(), 0}};
  const RadiusGrid grid(pts, 0.01f);
  EXPECT_EQ(grid.size(), 2);
  std::vector<int> idx;
  grid.Within({0, 0, 0}, 0.01f, &idx, nullptr);
  std::sort(idx.begin(), idx.end());
  EXPECT_EQ(idx, (std::vector<int>{0, 2}));
  EXPECT_EQ(grid.Within({nan, 0, 0}, 0.01f, &idx, nullptr), 0);
  EXPECT_EQ(RadiusGrid({}, 0.01f).Within({0, 0, 0}, 1.0f, &idx, nullptr), 0);
  EXPECT_EQ(RadiusGrid({{nan, nan, nan}}, 0.01f).size(), 0);
}

TEST(RadiusGrid, AHugeExtentGrowsTheCellsButStaysExact) {
  // 1 mm cells over 100 m would be 10^15 cells; the grid coarsens itself.
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 100.0f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 2000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  const RadiusGrid grid(pts, 0.001f);
  EXPECT_GT(grid.cell_m(), 0.001f);
  ExpectSameAsBruteForce(pts, 0.001f, rng, 100.0f);
}

TEST(RadiusGrid, ALargeBoxKeepsOnlyItsOccupiedCells) {
  // Two clumps 2 m apart at 5 mm cells: 400^3 cells in the box, too many for
  // a dense grid, so the grid is sparse and keeps the requested cell size.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 0.1f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 1500; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 1500; ++i) pts.emplace_back(1.9f + u(rng), 1.9f + u(rng), 1.9f + u(rng));
  const RadiusGrid grid(pts, 0.005f);
  EXPECT_TRUE(grid.sparse());
  EXPECT_FLOAT_EQ(grid.cell_m(), 0.005f);
  EXPECT_FALSE(RadiusGrid(std::vector<Eigen::Vector3f>(pts.begin(), pts.begin() + 1500), 0.005f).sparse());
  ExpectSameAsBruteForce(pts, 0.005f, rng, 2.0f);
  // Queries inside the clumps, where the neighbours are.
  std::vector<int> idx;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3f q = pts[rng() % pts.size()];
    grid.Within(q, 0.02f, &idx, nullptr);
    std::sort(idx.begin(), idx.end());
    ASSERT_EQ(idx, BruteForce(pts, q, 0.02f));
  }
}

TEST(RadiusGrid, MaxResultsCapsTheCount) {
  std::vector<Eigen::Vector3f> pts(50, Eigen::Vector3f(0.1f, 0.1f, 0.1f));
  const RadiusGrid grid(pts, 0.01f);
  std::vector<int> idx;
  EXPECT_EQ(grid.Within({0.1f, 0.1f, 0.1f}, 0.001f, &idx, nullptr, 7), 7);
  EXPECT_EQ(grid.Within({0.1f, 0.1f, 0.1f}, 0.001f, &idx, nullptr), 50);
}

// Components by breadth-first search over brute-force neighbours, numbered
// by their first point: the definition Components must match.
std::vector<int> ComponentsByBfs(const std::vector<Eigen::Vector3f>& pts, float r) {
  std::vector<int> label(pts.size(), -1);
  int next = 0;
  for (size_t seed = 0; seed < pts.size(); ++seed) {
    if (label[seed] >= 0 || !pts[seed].allFinite()) continue;
    std::vector<int> queue{static_cast<int>(seed)};
    label[seed] = next;
    for (size_t k = 0; k < queue.size(); ++k)
      for (int j : BruteForce(pts, pts[queue[k]], r))
        if (label[j] < 0) label[j] = next, queue.push_back(j);
    ++next;
  }
  return label;
}

TEST(RadiusGrid, ComponentsAreTheClustersOfABreadthFirstSearch) {
  std::mt19937 rng(3);
  // Blobs and strands of points, some touching, plus scattered ones.
  std::vector<Eigen::Vector3f> pts;
  std::uniform_real_distribution<float> u(0.0f, 0.5f), jitter(-0.03f, 0.03f);
  for (int blob = 0; blob < 12; ++blob) {
    const Eigen::Vector3f c(u(rng), u(rng), u(rng) * 0.2f);
    for (int i = 0; i < 150; ++i) pts.push_back(c + Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng)));
  }
  for (int i = 0; i < 300; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  pts[17] = Eigen::Vector3f(nan, 0, 0);
  bool saw_sparse = false, saw_dense = false;
  for (float r : {0.004f, 0.012f, 0.03f}) {
    const std::vector<int> want = ComponentsByBfs(pts, r);
    const int want_count = *std::max_element(want.begin(), want.end()) + 1;
    // Cells small enough to link their points (the fast path), and larger
    // ones where points of one cell are compared pairwise.
    for (float cell : {r / std::sqrt(3.0f), r / 2, 2 * r}) {
      const RadiusGrid grid(pts, cell);
      (grid.sparse() ? saw_sparse : saw_dense) = true;
      std::vector<int> got;
      EXPECT_EQ(grid.Components(r, &got), want_count) << "radius " << r << " cell " << cell;
      EXPECT_EQ(got, want) << "radius " << r << " cell " << cell;
    }
  }
  EXPECT_TRUE(saw_sparse);  // the smallest cells over the 0.5 m box
  EXPECT_TRUE(saw_dense);
  std::vector<int> labels;
  EXPECT_EQ(RadiusGrid({}, 0.01f).Components(0.01f, &labels), 0);
  EXPECT_TRUE(labels.empty());
  EXPECT_EQ(RadiusGrid({{nan, nan, nan}, {0, 0, 0}}, 0.01f).Components(0.01f, &labels), 1);
  EXPECT_EQ(labels, (std::vector<int>{-1, 0}));
}

TEST(PointIndex, NearestWithinIsTheNearestPointInsideTheBound) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 0.2f), q(-0.1f, 0.3f), bound(0.0f, 0.05f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  const PointIndex index(pts);
  int found = 0, empty = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3f x(q(rng), q(rng), q(rng));
    const float r = bound(rng), r2 = r * r;
    const auto [j, d2] = index.NearestWithin(x, r2);
    const auto [jn, dn2] = index.Nearest(x);
    if (dn2 <= r2) {
      ++found;
      EXPECT_EQ(j, jn);
      EXPECT_FLOAT_EQ(d2, dn2);
    } else {
      ++empty;
      EXPECT_EQ(j, -1);
      EXPECT_TRUE(std::isinf(d2));
    }
  }
  EXPECT_GT(found, 200);
  EXPECT_GT(empty, 200);
  // A point exactly on the bound is inside it.
  const PointIndex one({{0.01f, 0.0f, 0.0f}});
  EXPECT_EQ(one.NearestWithin({0, 0, 0}, 0.01f * 0.01f).first, 0);
  EXPECT_EQ(one.NearestWithin({0, 0, 0}, 0.0f).first, -1);
  EXPECT_EQ(PointIndex({}).NearestWithin({0, 0, 0}, 1.0f).first, -1);
}

}  // namespace
}  // namespace vantage
