#include "core/geometry/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "core/common/random.h"

namespace vantage {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-9;

Quat RandomQuat(RandomEngine& rng) {
  std::normal_distribution<double> n;
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

TEST(OrientationDistance, ZeroForIdenticalAndForNegatedQuaternion) {
  RandomEngine rng = MakeEngine(1);
  for (int i = 0; i < 100; ++i) {
    const Quat q = RandomQuat(rng);
    EXPECT_NEAR(OrientationDistance(q, q), 0.0, 1e-6);
    const Quat neg(-q.w(), -q.x(), -q.y(), -q.z());
    EXPECT_NEAR(OrientationDistance(q, neg), 0.0, 1e-6);
  }
}

TEST(OrientationDistance, IsSymmetric) {
  RandomEngine rng = MakeEngine(2);
  for (int i = 0; i < 100; ++i) {
    const Quat a = RandomQuat(rng), b = RandomQuat(rng);
    EXPECT_NEAR(OrientationDistance(a, b), OrientationDistance(b, a), kTol);
  }
}

TEST(OrientationDistance, PiForAHalfTurn) {
  for (const Vec3& axis : std::vector<Vec3>{Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ(), Vec3(1, 1, 1).normalized()}) {
    const Quat half(Eigen::AngleAxisd(kPi, axis));
    EXPECT_NEAR(OrientationDistance(Quat::Identity(), half), kPi, 1e-6);
  }
}

TEST(OrientationDistance, EqualsTheRelativeRotationAngle) {
  RandomEngine rng = MakeEngine(3);
  std::uniform_real_distribution<double> angle(0.0, kPi);
  for (int i = 0; i < 100; ++i) {
    const Quat a = RandomQuat(rng);
    const double theta = angle(rng);
    const Quat b = a * Quat(Eigen::AngleAxisd(theta, RandomQuat(rng).vec().normalized()));
    EXPECT_NEAR(OrientationDistance(a, b), theta, 1e-6);
    EXPECT_NEAR(RotationAngle(a.toRotationMatrix(), b.toRotationMatrix()), theta, 1e-6);
  }
}

TEST(LookAt, PointsTheOpticalAxisAtTheTargetWithImageUpAlongWorldUp) {
  const Vec3 eye(1, 2, 3), target(0, 0, 0.5);
  const Pose3 X_WC = LookAt(eye, target);
  EXPECT_TRUE(IsValidPose(X_WC));
  const Vec3 p_C = X_WC.inverse() * target;
  EXPECT_NEAR(p_C.x(), 0, kTol);
  EXPECT_NEAR(p_C.y(), 0, kTol);
  EXPECT_GT(p_C.z(), 0);
  // A point above the target projects above the image centre (y < 0).
  EXPECT_LT((X_WC.inverse() * (target + Vec3(0, 0, 0.1))).y(), 0);
}

TEST(LookAt, StraightDownIsStillARotation) {
  const Pose3 X_WC = LookAt(Vec3(0, 0, 2), Vec3::Zero());
  EXPECT_TRUE(IsValidPose(X_WC));
  EXPECT_NEAR((X_WC.linear().col(2) - Vec3(0, 0, -1)).norm(), 0, kTol);
}

TEST(QuatWxyz, RoundTripsAndNormalises) {
  const Quat q = QuatFromWxyz({2, 0, 0, 0});
  EXPECT_NEAR(q.w(), 1, kTol);
  const auto w = WxyzFromQuat(Quat(Eigen::AngleAxisd(0.3, Vec3::UnitY())));
  EXPECT_NEAR(OrientationDistance(QuatFromWxyz(w), Quat(Eigen::AngleAxisd(0.3, Vec3::UnitY()))), 0, 1e-6);
}

TEST(IsValidPose, RejectsNanAndScaling) {
  Pose3 X = Pose3::Identity();
  EXPECT_TRUE(IsValidPose(X));
  X.translation().x() = std::nan("");
  EXPECT_FALSE(IsValidPose(X));
  Pose3 S = Pose3::Identity();
  S.linear() *= 2.0;
  EXPECT_FALSE(IsValidPose(S));
}

TEST(DeriveSeed, StreamsDifferAndRepeat) {
  EXPECT_EQ(DeriveSeed(7, 3), DeriveSeed(7, 3));
  EXPECT_NE(DeriveSeed(7, 3), DeriveSeed(7, 4));
  EXPECT_NE(DeriveSeed(7, 3), DeriveSeed(8, 3));
}

}  // namespace
}  // namespace vantage
