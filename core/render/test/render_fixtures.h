#pragma once
// Analytic scenes for renderer tests.
#include "core/mesh/primitives.h"
#include "core/render/renderer.h"

namespace vantage::testing {

// A square slab whose front face is the plane z = distance_m in the world,
// facing a camera at the origin looking along +z (X_WC = identity).
inline TriangleMesh FrontPlane(double distance_m, double half_size_m = 50.0) {
  TriangleMesh m = mesh::Box({2 * half_size_m, 2 * half_size_m, 0.01});
  m.Transform(MakePose(Mat3::Identity(), Vec3(0, 0, distance_m + 0.005)));
  return m;
}

}  // namespace vantage::testing
