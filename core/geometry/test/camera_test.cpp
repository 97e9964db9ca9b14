#include "core/geometry/camera.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vantage {
namespace {

TEST(PinholeCamera, DefaultIsTheXtionAtVga) {
  const PinholeCamera c = PinholeCamera::AsusXtion();
  EXPECT_EQ(c.width_px, 640);
  EXPECT_EQ(c.height_px, 480);
  EXPECT_DOUBLE_EQ(c.fx_px, 525.0);
  EXPECT_DOUBLE_EQ(c.fy_px, 525.0);
  EXPECT_TRUE(c.Validate().ok());
}

TEST(PinholeCamera, ProjectInvertsRayDirection) {
  const PinholeCamera c;
  for (double u : {0.0, 100.5, 639.0})
    for (double v : {0.0, 240.0, 479.0}) {
      const auto px = c.Project(2.5 * c.RayDirection(u, v));
      ASSERT_TRUE(px.has_value());
      EXPECT_NEAR(px->x(), u, 1e-9);
      EXPECT_NEAR(px->y(), v, 1e-9);
    }
  EXPECT_FALSE(c.Project(Eigen::Vector3d(0, 0, -1)).has_value());
}

TEST(PinholeCamera, ScaledKeepsTheFieldOfView) {
  const PinholeCamera c;
  const PinholeCamera s = c.Scaled(160, 120);
  // The image edges see the same rays.
  EXPECT_NEAR(s.RayDirection(-0.5, -0.5).x(), c.RayDirection(-0.5, -0.5).x(), 1e-12);
  EXPECT_NEAR(s.RayDirection(159.5, 119.5).y(), c.RayDirection(639.5, 479.5).y(), 1e-12);
}

TEST(PinholeCamera, ValidateNamesTheBadField) {
  PinholeCamera c;
  c.fx_px = 0;
  Status st = c.Validate();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("fx_px"), std::string::npos) << st.message();

  c = PinholeCamera();
  c.width_px = 0;
  st = c.Validate();
  EXPECT_NE(st.message().find("width_px"), std::string::npos) << st.message();

  c = PinholeCamera();
  c.height_px = 0;
  EXPECT_NE(c.Validate().message().find("height_px"), std::string::npos);

  c = PinholeCamera();
  c.cy_px = std::nan("");
  EXPECT_NE(c.Validate().message().find("cy_px"), std::string::npos);

  c = PinholeCamera();
  c.max_range_m = c.min_range_m;
  EXPECT_NE(c.Validate().message().find("max_range_m"), std::string::npos);
}

}  // namespace
}  // namespace vantage
