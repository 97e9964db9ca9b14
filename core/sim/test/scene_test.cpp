#include "core/sim/scene.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace vantage {
namespace {

Scene TwoObjects() {
  Scene s;
  s.seed = 5;
  s.objects.push_back({"watercan", MakePose(RotationFromYawPitchRoll(0.5, 0, 0), Vec3(0.1, -0.2, 0)), ObjectRole::kTarget});
  s.objects.push_back({"pan", MakePose(Mat3::Identity(), Vec3(-0.3, 0.1, 0.001)), ObjectRole::kClutter});
  return s;
}

TEST(SceneFile, RoundTripsExactlyEnough) {
  const Scene s = TwoObjects();
  const std::string path = (std::filesystem::temp_directory_path() / ("vantage_scene_" + std::to_string(getpid()) + ".json")).string();
  ASSERT_TRUE(SaveScene(s, path).ok());
  auto back = LoadScene(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->objects.size(), 2u);
  EXPECT_EQ(back->seed, 5u);
  EXPECT_EQ(back->objects[0].model, "watercan");
  EXPECT_EQ(back->objects[0].role, ObjectRole::kTarget);
  EXPECT_LT((back->objects[0].X_WO.matrix() - s.objects[0].X_WO.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(back->Validate(ObjectDatabase::Builtin()).ok());
  std::filesystem::remove(path);
}

TEST(SceneFile, ErrorsNameTheFileAndField) {
  auto missing = LoadScene("/nonexistent/scene.json");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);

  EXPECT_EQ(SceneFromJson("{not json", "s").status().code(), StatusCode::kDataLoss);
  EXPECT_NE(SceneFromJson(R"({"format":"other"})", "s").status().message().find("format"), std::string::npos);
  EXPECT_NE(SceneFromJson(R"({"format":"vantage.scene","version":99,"objects":[]})", "s").status().message().find("version 99"),
            std::string::npos);
  auto bad_q = SceneFromJson(
      R"({"format":"vantage.scene","version":1,"objects":[{"model":"pan","X_WO":{"p_m":[0,0,0],"q_wxyz":[2,0,0,0]}}]})", "s");
  EXPECT_NE(bad_q.status().message().find("objects[0].X_WO.q_wxyz"), std::string::npos) << bad_q.status().message();
  auto no_pose = SceneFromJson(R"({"format":"vantage.scene","version":1,"objects":[{"model":"pan"}]})", "s");
  EXPECT_EQ(no_pose.status().code(), StatusCode::kDataLoss);
}

TEST(Scene, ValidateRejectsEmptyAndUnknownModels) {
  Scene empty;
  EXPECT_EQ(empty.Validate(ObjectDatabase::Builtin()).code(), StatusCode::kInvalidArgument);
  Scene s = TwoObjects();
  s.objects[1].model = "teapot";
  const Status st = s.Validate(ObjectDatabase::Builtin());
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("objects[1]"), std::string::npos);
}

TEST(TableMesh, TopIsAtZeroAndItIsClosed) {
  const TriangleMesh t = TableMesh(TableSpec());
  EXPECT_NEAR(t.Bounds().max_m.z(), 0.0, 1e-6);
  EXPECT_NEAR(t.Bounds().size_m().x(), TableSpec().length_m, 1e-6);
  EXPECT_TRUE(t.IsClosed());
}

}  // namespace
}  // namespace vantage
