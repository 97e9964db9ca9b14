// The symmetry finder on shapes whose symmetry groups are known.
#include "core/recognition/symmetry.h"

#include <gtest/gtest.h>

#include <numbers>

#include "core/mesh/primitives.h"

namespace vantage {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(FindSymmetry, ACylinderIsContinuousAboutItsAxisWithOneFlip) {
  TriangleMesh m = mesh::Cylinder(0.04, 0.12, 64);
  const ModelSymmetry s = FindSymmetry(m);
  EXPECT_TRUE(s.continuous);
  EXPECT_FALSE(s.spherical);
  EXPECT_GT(std::abs(s.axis_O.z()), 0.999);
  ASSERT_EQ(s.rotations.size(), 2u);  // the identity and a flip upside down
  EXPECT_NEAR(Eigen::AngleAxisd(s.rotations[1]).angle(), kPi, 1e-6);
  EXPECT_NEAR(s.centre_O.z(), 0.06, 0.002);  // half way up
  EXPECT_EQ(s.Motions(36).size(), 72u);
}

TEST(FindSymmetry, ABoxWithASquareSectionHasTheEightRotationsOfASquarePrism) {
  // 5 x 5 cm section, 14 cm tall: 4-fold about z and four 180° flips.
  const ModelSymmetry s = FindSymmetry(mesh::Box({0.05, 0.05, 0.14}));
  EXPECT_FALSE(s.continuous);
  EXPECT_EQ(s.rotations.size(), 8u) << s.Describe();
}

TEST(FindSymmetry, ACubeHasAllTwentyFourRotations) {
  const ModelSymmetry s = FindSymmetry(mesh::Box({0.08, 0.08, 0.08}));
  EXPECT_FALSE(s.continuous);
  EXPECT_EQ(s.rotations.size(), 24u) << s.Describe();
  // Every element maps the cube's corners onto corners.
  for (const Mat3& R : s.rotations) {
    const Vec3 corner = R * Vec3(0.04, 0.04, 0.04);
    EXPECT_NEAR(std::abs(corner.x()), 0.04, 1e-3);
    EXPECT_NEAR(std::abs(corner.y()), 0.04, 1e-3);
    EXPECT_NEAR(std::abs(corner.z()), 0.04, 1e-3);
  }
}

TEST(FindSymmetry, AMugWithAHandleHasNone) {
  // A revolved cup (the body alone would be continuous) with a handle.
  TriangleMesh mug = mesh::Revolve({{0, 0}, {0.04, 0}, {0.04, 0.1}, {0.035, 0.1}, {0.035, 0.005}, {0, 0.005}}, 48);
  mug.Append(mesh::Box({0.012, 0.02, 0.06}), MakePose(Mat3::Identity(), Vec3(0.05, 0, 0.02)));
  const ModelSymmetry s = FindSymmetry(mug);
  EXPECT_TRUE(s.none()) << s.Describe();
  EXPECT_EQ(s.Motions().size(), 1u);
}

TEST(FindSymmetry, ASphereIsSpherical) {
  const ModelSymmetry s = FindSymmetry(mesh::Sphere(0.05, 32, 64));
  EXPECT_TRUE(s.spherical) << s.Describe();
}

TEST(FindSymmetry, NoToleranceFindsNothing) {
  SymmetryOptions o;
  o.tolerance_fraction = o.min_tolerance_m = 0;
  EXPECT_TRUE(FindSymmetry(mesh::Box({0.08, 0.08, 0.08}), o).none());
}

TEST(SymmetricErrors, ATwinHasNoErrorAndAnotherPoseHasItsError) {
  const TriangleMesh box = mesh::Box({0.05, 0.05, 0.14});
  const ModelSymmetry s = FindSymmetry(box);
  const std::vector<Pose3> motions = s.Motions();
  const auto points = SampleSurface(box, 500, 3).points_m;
  const Pose3 X_true = MakePose(Mat3(Eigen::AngleAxisd(0.3, Vec3::UnitX())), Vec3(0.1, 0.2, 0.9));
  // Turned a quarter about the box's own axis: the same box.
  const Pose3 twin = X_true * MakePose(Mat3(Eigen::AngleAxisd(kPi / 2, Vec3::UnitZ())), Vec3::Zero());
  EXPECT_LT(MssdError(points, motions, twin, X_true), 1e-4);
  EXPECT_LT(SymmetricRotationError(motions, twin, X_true), 1e-4);
  EXPECT_LT(SymmetricOriginDistance(motions, twin, X_true), 1e-4);
  // Without the symmetries the quarter turn is an error of up to the section's diagonal.
  EXPECT_GT(MssdError(points, {}, twin, X_true), 0.03);
  // A real error stays: 2 cm off along x.
  const Pose3 moved = MakePose(X_true.linear(), X_true.translation() + Vec3(0.02, 0, 0));
  EXPECT_NEAR(MssdError(points, motions, moved, X_true), 0.02, 1e-4);
  EXPECT_NEAR(SymmetricOriginDistance(motions, moved, X_true), 0.02, 1e-6);
}

}  // namespace
}  // namespace vantage
