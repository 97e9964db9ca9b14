#include "core/render/image_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace vantage {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("vantage_image_io_" + name)).string();
}

TEST(DepthPng, RoundTripsInMillimetres) {
  DepthImage d;
  d.width_px = 7;
  d.height_px = 3;
  for (int i = 0; i < 21; ++i) d.depth_m.push_back(i == 4 ? 0.0f : 0.3f + 0.1234f * i);
  const std::string path = TempPath("depth.png");
  ASSERT_TRUE(WriteDepthPng(d, path).ok());
  auto back = ReadDepthPng(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->width_px, 7);
  ASSERT_EQ(back->height_px, 3);
  for (int i = 0; i < 21; ++i) EXPECT_NEAR(back->depth_m[i], d.depth_m[i], 0.0005 + 1e-6);
  EXPECT_EQ(back->depth_m[4], 0.0f);
}

TEST(DepthPng, MissingAndCorruptFilesAreClearErrors) {
  auto missing = ReadDepthPng("/nonexistent/depth.png");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("/nonexistent/depth.png"), std::string::npos);
  const std::string path = TempPath("corrupt.png");
  std::ofstream(path) << "not a png";
  EXPECT_EQ(ReadDepthPng(path).status().code(), StatusCode::kDataLoss);
}

TEST(DepthToCloud, PointsProjectBackToTheirPixels) {
  const PinholeCamera cam = PinholeCamera().Scaled(64, 48);
  DepthImage d;
  d.width_px = 64;
  d.height_px = 48;
  d.depth_m.assign(64 * 48, 1.25f);
  d.depth_m[10] = 0;
  const OrganisedCloud c = DepthToCloud(d, cam);
  EXPECT_EQ(c.valid_count(), 64 * 48 - 1);
  EXPECT_TRUE(std::isnan(c.points_C[10].z()));
  const auto px = cam.Project(c.points_C[5 * 64 + 17].cast<double>());
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(px->x(), 17, 1e-4);
  EXPECT_NEAR(px->y(), 5, 1e-4);
  EXPECT_FLOAT_EQ(c.points_C[5 * 64 + 17].z(), 1.25f);
}

TEST(CloudFiles, PcdHeaderDescribesTheOrganisedCloud) {
  OrganisedCloud c;
  c.width_px = 2;
  c.height_px = 1;
  c.points_C = {{0, 0, 1}, {NAN, NAN, NAN}};
  const std::string path = TempPath("cloud.pcd");
  ASSERT_TRUE(WriteCloudPcd(c, path).ok());
  std::ifstream f(path);
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("WIDTH 2\nHEIGHT 1\n"), std::string::npos);
  EXPECT_NE(all.find("POINTS 2\nDATA binary\n"), std::string::npos);
  ASSERT_TRUE(WriteCloudPly(c, TempPath("cloud.ply")).ok());
  EXPECT_EQ(WriteCloudPcd(c, "/nonexistent/dir/c.pcd").code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace vantage
