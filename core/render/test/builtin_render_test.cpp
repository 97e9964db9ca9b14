// Every built-in object renders: seen from four sides it covers a plausible
// number of pixels, and its depth lies within its bounding sphere.
#include <gtest/gtest.h>

#include "core/geometry/view_sphere.h"
#include "core/mesh/object_database.h"
#include "core/render/renderer.h"

namespace vantage {
namespace {

TEST(BuiltinObjects, EveryModelRendersFromEverySide) {
  Renderer r;
  const PinholeCamera cam = PinholeCamera().Scaled(320, 240);
  for (const ObjectModel& m : ObjectDatabase::Builtin().models()) {
    SCOPED_TRACE(m.name);
    auto id = r.AddMesh(m.mesh);
    ASSERT_TRUE(id.ok());
    auto scene = r.CreateScene();
    ASSERT_TRUE(scene->AddInstance(*id, Pose3::Identity(), 5).ok());
    scene->Commit();
    const Vec3 centre = m.mesh.Bounds().center_m();
    const double radius = 0.5 * m.mesh.Bounds().size_m().norm();
    const double distance = 2.5 * radius + 0.3;
    for (double az : {0.0, 1.57, 3.14, 4.71}) {
      const Vec3 eye = centre + distance * Vec3(std::cos(az) * 0.8, std::sin(az) * 0.8, 0.6);
      auto out = scene->Render(cam, LookAt(eye, centre));
      ASSERT_TRUE(out.ok());
      int hits = 0;
      for (size_t i = 0; i < out->depth.depth_m.size(); ++i) {
        if (out->labels.labels[i] != 5) continue;
        ++hits;
        const float z = out->depth.depth_m[i];
        EXPECT_GT(z, distance - radius - 1e-3);
        EXPECT_LT(z, distance + radius + 1e-3);
      }
      EXPECT_GT(hits, 200) << "azimuth " << az;
    }
  }
}

}  // namespace
}  // namespace vantage
