#include "core/mesh/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/mesh/primitives.h"

namespace vantage {
namespace {

TEST(Primitives, AreClosedWithTheAnalyticVolume) {
  const double pi = std::numbers::pi;
  struct Case {
    const char* name;
    TriangleMesh mesh;
    double volume, tol;
  };
  const std::vector<Case> cases = {
      {"box", mesh::Box({0.1, 0.2, 0.3}), 0.006, 1e-6},  // float vertices
      {"cylinder", mesh::Cylinder(0.05, 0.2, 64), pi * 0.05 * 0.05 * 0.2, 0.01},
      {"frustum", mesh::Frustum(0.05, 0.02, 0.1, 64), pi * 0.1 / 3 * (0.0025 + 0.001 + 0.0004), 0.01},
      {"sphere", mesh::Sphere(0.1, 32, 64), 4.0 / 3 * pi * 0.001, 0.01},
      {"ring", mesh::Revolve({{0.04, 0}, {0.05, 0}, {0.05, 0.3}, {0.04, 0.3}}, 64), pi * (0.0025 - 0.0016) * 0.3, 0.01},
      {"tube", mesh::Tube({{0, 0, 0}, {0.1, 0, 0}, {0.2, 0.05, 0}}, 0.01, 32), -1, 0},
      {"prism", mesh::Prism({{0, 0}, {0.1, 0}, {0.05, 0.08}}, 0.02), 0.5 * 0.1 * 0.08 * 0.02, 1e-6},
  };
  for (const auto& c : cases) {
    EXPECT_TRUE(c.mesh.IsClosed()) << c.name;
    EXPECT_TRUE(c.mesh.Validate().ok()) << c.name;
    EXPECT_GT(c.mesh.Volume(), 0) << c.name << " must be oriented outward";
    if (c.volume > 0) {
      EXPECT_NEAR(c.mesh.Volume(), c.volume, c.tol * c.volume + 1e-12) << c.name;
    }
    EXPECT_FALSE(c.mesh.convex_pieces_m.empty()) << c.name;
  }
}

TEST(TriangleMesh, OpenMeshIsNotClosed) {
  TriangleMesh m = mesh::Box({1, 1, 1});
  m.triangles.pop_back();
  EXPECT_FALSE(m.IsClosed());
}

TEST(TriangleMesh, ValidateNamesNanVertexAndBadIndex) {
  TriangleMesh m = mesh::Box({1, 1, 1});
  m.vertices_m[2].y() = std::nanf("");
  Status st = m.Validate("part.ply");
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("part.ply"), std::string::npos);
  EXPECT_NE(st.message().find("vertex 2"), std::string::npos);
  m = mesh::Box({1, 1, 1});
  m.triangles[0][1] = 100;
  EXPECT_NE(m.Validate().message().find("triangle 0"), std::string::npos);
  EXPECT_FALSE(TriangleMesh().Validate().ok());
}

TEST(TriangleMesh, AppendTransformsAndKeepsClosedness) {
  TriangleMesh a = mesh::Box({1, 1, 1});
  a.Append(mesh::Box({1, 1, 1}), MakePose(Mat3::Identity(), Vec3(3, 0, 0)));
  EXPECT_TRUE(a.IsClosed());
  EXPECT_NEAR(a.Volume(), 2.0, 1e-9);
  EXPECT_NEAR(a.Bounds().size_m().x(), 4.0, 1e-6);
  EXPECT_EQ(a.convex_pieces_m.size(), 2u);
}

TEST(TriangleMesh, VolumeCentroidOfAnOffsetBoxAndACone) {
  TriangleMesh box = mesh::Box({0.2, 0.4, 0.1});
  box.Transform(MakePose(Mat3::Identity(), Vec3(1, -2, 3)));
  EXPECT_LT((box.VolumeCentroid() - Vec3(1, -2, 3)).norm(), 1e-6);
  // A solid cone's centroid is a quarter of its height above the base.
  const TriangleMesh cone = mesh::Frustum(0.1, 0.0, 0.4, 128);
  EXPECT_NEAR(cone.VolumeCentroid().z(), 0.1, 1e-4);
}

TEST(TriangleMesh, SubdividedStaysClosedWithFourTimesTheTriangles) {
  const TriangleMesh m = mesh::Sphere(0.1, 8, 16);
  const TriangleMesh s = m.Subdivided(2);
  EXPECT_EQ(s.triangles.size(), 16 * m.triangles.size());
  EXPECT_TRUE(s.IsClosed());
  EXPECT_NEAR(s.Volume(), m.Volume(), 1e-9);  // midpoints lie on the flat faces
}

}  // namespace
}  // namespace vantage
