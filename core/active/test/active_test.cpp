// Hypotheses, decision costs, beliefs, occlusion states and planning views
// against hand computations and invariants.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/active/belief.h"
#include "core/active/hypotheses.h"
#include "core/active/occlusion.h"
#include "core/active/planning_views.h"
#include "core/common/random.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;

HypothesisSet BottleYaws() {
  auto set = HypothesisSet::Create({{"handlebottle", YawHypotheses(6)}});
  EXPECT_TRUE(set.ok());
  return std::move(set).value();
}

TEST(Hypotheses, SixYawsPlusNotOfInterest) {
  const HypothesisSet set = BottleYaws();
  ASSERT_EQ(set.size(), 7);
  EXPECT_EQ(set.hypothesis(1).name, "handlebottle@yaw=60");
  EXPECT_EQ(set.hypothesis(6).name, "not-of-interest");
  EXPECT_EQ(set.not_of_interest(), 6);
  EXPECT_EQ(set.Index(0, 5), 5);
  EXPECT_EQ(set.Index(1, 0), -1);
  EXPECT_NEAR(RotationAngle(set.R_WO(2), Mat3::Identity()), 2 * kPi / 3, 1e-9);
}

TEST(Hypotheses, RejectsBadInput) {
  EXPECT_FALSE(HypothesisSet::Create({}).ok());
  EXPECT_FALSE(HypothesisSet::Create({{"a", {}}}).ok());
  EXPECT_FALSE(HypothesisSet::Create({{"a", YawHypotheses(2)}, {"a", YawHypotheses(2)}}).ok());
  DecisionCosts bad;
  bad.lambda = -1;
  EXPECT_FALSE(HypothesisSet::Create({{"a", YawHypotheses(2)}}, bad).ok());
}

TEST(Hypotheses, DecisionCostsOfEquation57) {
  const HypothesisSet set = BottleYaws();
  for (int d = 0; d < 7; ++d)
    for (int t = 0; t < 7; ++t) EXPECT_DOUBLE_EQ(set.DecisionCost(d, t), d == t ? 0.0 : 75.0) << d << " " << t;
  // Two classes with κ+ = 2, κ− = 3, orientation cost 0.5: the matrix of sec. 5.3.2.
  DecisionCosts c;
  c.lambda = 1, c.false_positive = 2, c.false_negative = 3, c.wrong_orientation = 0.5;
  auto two = HypothesisSet::Create({{"chair", YawHypotheses(2)}, {"table", YawHypotheses(1)}}, c);
  ASSERT_TRUE(two.ok());
  const int chair0 = 0, chair1 = 1, table = 2, none = 3;
  EXPECT_DOUBLE_EQ(two->DecisionCost(chair1, chair0), 0.5);  // right class, wrong orientation
  EXPECT_DOUBLE_EQ(two->DecisionCost(chair0, none), 2.0);    // false positive
  EXPECT_DOUBLE_EQ(two->DecisionCost(none, table), 3.0);     // false negative
  EXPECT_DOUBLE_EQ(two->DecisionCost(table, chair0), 3.0);   // wrong class of interest
  EXPECT_DOUBLE_EQ(two->DecisionCost(none, none), 0.0);
}

TEST(Hypotheses, BestDecisionMinimisesExpectedCost) {
  const HypothesisSet set = BottleYaws();
  const Belief b = {0.1, 0.5, 0.1, 0.0, 0.0, 0.0, 0.3};
  double cost = 0;
  EXPECT_EQ(set.BestDecision(b, &cost), 1);
  EXPECT_NEAR(cost, 75.0 * 0.5, 1e-12);
}

TEST(Belief, BayesUpdateMatchesHandComputation) {
  // prior (0.5, 0.3, 0.2), likelihood (0.1, 0.4, 0.5):
  // unnormalised (0.05, 0.12, 0.10), sum 0.27.
  auto post = BayesUpdate({0.5, 0.3, 0.2}, {0.1, 0.4, 0.5});
  ASSERT_TRUE(post.ok());
  EXPECT_NEAR((*post)[0], 0.05 / 0.27, 1e-12);
  EXPECT_NEAR((*post)[1], 0.12 / 0.27, 1e-12);
  EXPECT_NEAR((*post)[2], 0.10 / 0.27, 1e-12);
  EXPECT_TRUE(ValidateBelief(*post).ok());
}

TEST(Belief, RepeatedUpdatesStayDistributions) {
  Belief b = UniformBelief(7);
  RandomEngine rng = MakeEngine(3);
  std::uniform_real_distribution<double> u(1e-3, 1.0);
  for (int i = 0; i < 200; ++i) {
    std::vector<double> l(7);
    for (double& x : l) x = u(rng);
    auto next = BayesUpdate(b, l);
    ASSERT_TRUE(next.ok());
    b = *next;
    ASSERT_TRUE(ValidateBelief(b, 1e-9).ok());
  }
}

TEST(Belief, BadUpdatesAreErrors) {
  EXPECT_FALSE(BayesUpdate({0.5, 0.5}, {0.1}).ok());
  EXPECT_FALSE(BayesUpdate({1.0, 0.0}, {0.0, 1.0}).ok());  // zero probability observation
  EXPECT_FALSE(BayesUpdate({0.5, 0.5}, {NAN, 1.0}).ok());
  EXPECT_FALSE(ValidateBelief({0.5, 0.6}).ok());
}

TEST(Belief, EntropyAndMutualInformation) {
  EXPECT_NEAR(Entropy(UniformBelief(8)), 3.0, 1e-12);
  // A perfect sensor over 4 hypotheses gives I = H = 2 bits; a useless one 0.
  std::vector<std::vector<float>> perfect(4, std::vector<float>(4, 0.f)), useless(4, std::vector<float>(4, 0.25f));
  for (int i = 0; i < 4; ++i) perfect[i][i] = 1.f;
  EXPECT_NEAR(MutualInformation(UniformBelief(4), perfect), 2.0, 1e-6);
  EXPECT_NEAR(MutualInformation(UniformBelief(4), useless), 0.0, 1e-6);
}

TEST(Occlusion, NamesRoundTrip) {
  for (int psi = 0; psi < kNumOcclusionStates; ++psi) {
    auto back = ParseOcclusionState(OcclusionStateName(psi));
    ASSERT_TRUE(back.ok()) << OcclusionStateName(psi);
    EXPECT_EQ(*back, psi);
  }
  EXPECT_EQ(OcclusionStateName(kOccludedLeft | kOccludedTop), "left+top");
}

TEST(Occlusion, RollMapsSides) {
  EXPECT_EQ(MapOcclusionState(kOccludedLeft | kOccludedTop, Mat3::Identity()), kOccludedLeft | kOccludedTop);
  // Camera B rolled by +90° about A's optical axis: x_B = +y_A (A's down) and
  // y_B = −x_A, so A's left is B's +y (bottom) and A's bottom is B's right.
  const Mat3 R_AB = Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_EQ(MapOcclusionState(kOccludedLeft, R_AB), kOccludedBottom);
  EXPECT_EQ(MapOcclusionState(kOccludedBottom, R_AB), kOccludedRight);
  const Mat3 R_half = Eigen::AngleAxisd(kPi, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_EQ(MapOcclusionState(kOccludedLeft | kOccludedTop, R_half), kOccludedRight | kOccludedBottom);
  EXPECT_EQ(MapOcclusionState(kFullyOccluded, R_AB), kFullyOccluded);
}

TEST(Occlusion, TrainingRegionsCutTheOuterShare) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i <= 10; ++i) pts.emplace_back(-0.1f + 0.02f * i, 0.f, 1.f);
  const ImageExtent e = ComputeImageExtent(pts);
  EXPECT_NEAR(e.x_min, -0.1, 1e-6);
  EXPECT_NEAR(e.x_max, 0.1, 1e-6);
  int cut = 0;
  for (const auto& p : pts) cut += InOccludedRegion(p, kOccludedLeft, e, 0.3);
  EXPECT_EQ(cut, 3);  // x < −0.1 + 0.06
  for (const auto& p : pts) EXPECT_FALSE(InOccludedRegion(p, kNotOccluded, e, 0.3));
}

TEST(Occlusion, DetectsANearerOccluderOnTheLeft) {
  const int w = 40, h = 30;
  DepthImage depth{w, h, std::vector<float>(w * h, 2.0f)};  // background wall at 2 m
  std::vector<std::uint8_t> mask(w * h, 0);
  for (int v = 10; v < 20; ++v)
    for (int u = 15; u < 25; ++u) depth.depth_m[v * w + u] = 1.0f, mask[v * w + u] = 1;
  OcclusionOptions o;
  o.min_points = 10;
  EXPECT_EQ(DetectOcclusionState(depth, mask, o), kNotOccluded);
  for (int v = 5; v < 25; ++v)
    for (int u = 5; u < 15; ++u) depth.depth_m[v * w + u] = 0.8f;  // occluder just left of the object
  EXPECT_EQ(DetectOcclusionState(depth, mask, o), kOccludedLeft);
  // Touching the image's bottom edge counts as cut off there.
  std::vector<std::uint8_t> low(w * h, 0);
  for (int v = 20; v < h; ++v)
    for (int u = 30; u < 35; ++u) low[v * w + u] = 1, depth.depth_m[v * w + u] = 1.0f;
  EXPECT_EQ(DetectOcclusionState(depth, low, o) & kOccludedBottom, kOccludedBottom);
  EXPECT_EQ(DetectOcclusionState(depth, std::vector<std::uint8_t>(w * h, 0), o), kFullyOccluded);
}

TEST(PlanningViews, FortyTwoUpperViewsWithMetricCosts) {
  auto views = PlanningViews::Create();
  ASSERT_TRUE(views.ok());
  ASSERT_EQ(views->size(), 42);
  for (int i = 0; i < views->size(); ++i) {
    EXPECT_GT(views->direction_W(i).z(), std::sin(0.2) - 1e-9);
    EXPECT_DOUBLE_EQ(views->MoveCost(i, i), 1.0);
    for (int j = 0; j < views->size(); ++j) {
      EXPECT_NEAR(views->PathLength(i, j), views->PathLength(j, i), 1e-12);
      // A path along the graph is never shorter than the great circle.
      const double angle = std::acos(std::clamp(views->direction_W(i).dot(views->direction_W(j)), -1.0, 1.0));
      EXPECT_GE(views->PathLength(i, j), angle - 1e-6);
      for (int k = 0; k < views->size(); ++k)
        EXPECT_LE(views->PathLength(i, k), views->PathLength(i, j) + views->PathLength(j, k) + 1e-9);
    }
  }
  const Pose3 X_WC = views->CameraPose(3, Vec3(1, 2, 0.5), 0.8);
  EXPECT_NEAR((X_WC.translation() - Vec3(1, 2, 0.5)).norm(), 0.8, 1e-12);
  EXPECT_EQ(views->Nearest(views->direction_W(7) * 3.0), 7);
}

}  // namespace
}  // namespace vantage
