// Integration test of vantage-recognition: the server binary runs as a
// subprocess on 127.0.0.1 (ports chosen by the OS, reported in --port-file)
// with a small database (4 exported built-in models, 32 viewpoints) trained
// on start into a fresh cache directory; the test talks to it through the C++
// client library and scrapes its /metrics. The server is stopped by the test
// (SIGTERM, then SIGKILL after a timeout) and dies with it (PR_SET_PDEATHSIG).
//
// The binary is given by $VANTAGE_RECOGNITION_SERVER.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "client/recognition_client.h"
#include "core/mesh/mesh_io.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"
#include "tests/server/server_process.h"

namespace vantage {
namespace {

namespace fs = std::filesystem;
using client::RecognitionClient;
using client::Timeout;
using std::chrono::milliseconds;
using std::chrono::seconds;

const std::vector<std::string> kModels = {"cups", "gastank", "handlebottle", "watercan"};
constexpr int kViewpoints = 32;
constexpr int kMaxMessageMb = 8;  // a 640x480 float cloud (3.7 MB) fits; the oversize test sends more

using testing::ReadFile;
using testing::ServerProcess;

// The vantage-recognition binary under test ($VANTAGE_RECOGNITION_SERVER).
std::string ServerBinary() {
  const char* binary = std::getenv("VANTAGE_RECOGNITION_SERVER");
  if (!binary) ADD_FAILURE() << "set VANTAGE_RECOGNITION_SERVER to the vantage-recognition binary";
  return binary ? binary : "";
}

// The world of the tests: the models exported to a directory (the server's
// --models), a rendered tabletop scene with the watercan in the middle.
struct World {
  std::string dir;
  ObjectDatabase objects;
  Scene scene;
  PinholeCamera camera;
  Pose3 X_WC;
  RenderOutput view;
  std::vector<float> watercan_points;  // xyz of the watercan's pixels, for Classify
};

World& TheWorld() {
  static World* w = [] {
    auto* w = new World;
    w->dir = (fs::temp_directory_path() / ("vantage_server_test_" + std::to_string(getpid()))).string();
    fs::create_directories(w->dir + "/models");
    for (const auto& n : kModels)
      EXPECT_TRUE(SaveMesh(ObjectDatabase::Builtin().Find(n)->mesh, w->dir + "/models/" + n + ".ply").ok());
    w->objects = std::move(LoadObjectDirectory(w->dir + "/models")).value();
    SceneGeneratorOptions so;
    so.seed = 100;
    so.num_objects = 2;
    so.candidates = {"cups", "gastank"};
    so.target = TargetPlacement{"watercan", 0, 0, 0.0, false};
    w->scene = std::move(GenerateScene(w->objects, so)).value();
    auto sr = std::move(SceneRenderer::Create(w->scene, w->objects)).value();
    w->X_WC = CameraLookingAt(Vec3(0, 0, 0.1), 1.0, M_PI + 0.3, 0.6);
    w->view = std::move(sr->Render(w->camera, w->X_WC)).value();
    // The watercan's visible points, by label, in the camera frame.
    const OrganisedCloud cloud = DepthToCloud(w->view.depth, w->camera);
    const auto label = static_cast<std::uint16_t>(Scene::LabelOfObject(w->scene.TargetIndex()));
    for (size_t i = 0; i < cloud.points_C.size(); ++i)
      if (w->view.labels.labels[i] == label && std::isfinite(cloud.points_C[i].z()))
        w->watercan_points.insert(w->watercan_points.end(),
                                  {cloud.points_C[i].x(), cloud.points_C[i].y(), cloud.points_C[i].z()});
    return w;
  }();
  return *w;
}

v1::CameraIntrinsics Intrinsics(const PinholeCamera& c) {
  return client::MakeIntrinsics(c.width_px, c.height_px, c.fx_px, c.fy_px, c.cx_px, c.cy_px);
}

v1::Pose CameraPose(const Pose3& X_WC) {
  const auto q = WxyzFromQuat(Quat(X_WC.linear()));
  const double p[3] = {X_WC.translation().x(), X_WC.translation().y(), X_WC.translation().z()};
  const double qa[4] = {q[0], q[1], q[2], q[3]};
  return client::MakeCameraPose(p, qa);
}

std::vector<std::uint16_t> DepthMm(const DepthImage& d) {
  std::vector<std::uint16_t> mm(d.depth_m.size());
  for (size_t i = 0; i < mm.size(); ++i) mm[i] = static_cast<std::uint16_t>(std::lround(d.depth_m[i] * 1000.0));
  return mm;
}

std::vector<float> CloudXyz(const DepthImage& d, const PinholeCamera& c, bool drop_missing) {
  std::vector<float> xyz;
  for (const auto& p : DepthToCloud(d, c).points_C) {
    if (drop_missing && !std::isfinite(p.z())) continue;
    xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
  }
  return xyz;
}

Pose3 FromProto(const v1::Pose& p) {
  const auto& q = p.rotation();
  const auto& t = p.translation_m();
  return MakePose(QuatFromWxyz({q.w(), q.x(), q.y(), q.z()}), Vec3(t.x(), t.y(), t.z()));
}

// The server shared by the tests below, started once.
class RecognitionServer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    World& w = TheWorld();
    cache_dir_ = w.dir + "/cache";
    server_ = std::make_unique<ServerProcess>(
        ServerBinary(), std::vector<std::string>{"--models", w.dir + "/models", "--viewpoints", std::to_string(kViewpoints),
                                 "--cache-dir", cache_dir_, "--max-message-mb", std::to_string(kMaxMessageMb),
                                 "--threads", "2"},
        w.dir, "first");
    client_ = RecognitionClient::Connect(server_->address());
  }
  static void TearDownTestSuite() {
    client_.reset();
    server_.reset();
    std::error_code ec;
    fs::remove_all(TheWorld().dir, ec);
  }
  static std::string cache_dir_;
  static std::unique_ptr<ServerProcess> server_;
  static std::unique_ptr<RecognitionClient> client_;
  static std::string database_id_;
};
std::string RecognitionServer::cache_dir_;
std::unique_ptr<ServerProcess> RecognitionServer::server_;
std::unique_ptr<RecognitionClient> RecognitionServer::client_;
std::string RecognitionServer::database_id_;

// The tests run in this order (gtest keeps declaration order).

TEST_F(RecognitionServer, IsNotServingWhileTrainingThenServes) {
  ASSERT_FALSE(server_->address().empty());
  // Training 4 x 32 views takes seconds: the server answers at once, but not yet serving.
  bool serving = true;
  const grpc::Status health = client_->IsServing(&serving);
  EXPECT_FALSE(serving) << client::ToString(health);
  v1::ListModelsResponse models;
  const grpc::Status early = client_->ListModels(&models, Timeout(5000));
  EXPECT_EQ(early.error_code(), grpc::StatusCode::UNAVAILABLE) << client::ToString(early);
  EXPECT_NE(early.error_message().find("loading"), std::string::npos) << early.error_message();
  EXPECT_EQ(server_->Metric("vantage_recognition_database_ready"), 0);

  const grpc::Status st = client_->WaitForServing(seconds(300));
  ASSERT_TRUE(st.ok()) << client::ToString(st) << "\nserver log:\n" << server_->log();
  EXPECT_EQ(server_->Metric("vantage_recognition_database_ready"), 1);
  EXPECT_GT(server_->Metric("vantage_recognition_database_load_seconds"), 0);
  EXPECT_EQ(server_->Metric("vantage_recognition_database_templates"), kModels.size() * kViewpoints);
  EXPECT_NE(server_->log().find("training: 100%"), std::string::npos) << server_->log();
}

TEST_F(RecognitionServer, ListModelsListsTheModels) {
  v1::ListModelsResponse r;
  ASSERT_TRUE(client_->ListModels(&r, Timeout(5000)).ok());
  ASSERT_EQ(r.models_size(), static_cast<int>(kModels.size()));
  for (size_t i = 0; i < kModels.size(); ++i) {
    EXPECT_EQ(r.models(i).name(), kModels[i]);  // LoadObjectDirectory sorts by name
    EXPECT_GT(r.models(i).triangle_count(), 0u);
    EXPECT_GT(r.models(i).size_m().z(), 0.05);
    // The files hold the built-in meshes, already in the object frame.
    EXPECT_EQ(r.models(i).x_mo().parent_frame(), "model/" + kModels[i]);
    EXPECT_EQ(r.models(i).x_mo().child_frame(), "object/" + kModels[i]);
    EXPECT_TRUE(FromProto(r.models(i).x_mo()).isApprox(Pose3::Identity(), 1e-6));
  }
  EXPECT_EQ(r.viewpoints_per_model(), static_cast<unsigned>(kViewpoints));
  EXPECT_EQ(r.num_templates(), kModels.size() * kViewpoints);
  EXPECT_EQ(r.descriptor_kind(), "shot");
  EXPECT_EQ(r.database_id().rfind("fnv1a64:", 0), 0u) << r.database_id();
  database_id_ = r.database_id();
}

TEST_F(RecognitionServer, RecognizeFindsTheWatercanAndItsPose) {
  World& w = TheWorld();
  const v1::Pose X_WC = CameraPose(w.X_WC);
  v1::RecognizeResponse r;
  const grpc::Status st = client_->RecognizeDepthMm(DepthMm(w.view.depth), Intrinsics(w.camera), &X_WC, &r, seconds(60));
  ASSERT_TRUE(st.ok()) << client::ToString(st);
  EXPECT_TRUE(r.table_found());
  EXPECT_EQ(r.database_id(), database_id_);
  EXPECT_GE(r.clusters_size(), 1);
  EXPECT_GT(r.times().total_ms(), 0);
  EXPECT_GT(r.times().segmentation_ms(), 0);
  const Pose3 X_WO_true = w.scene.objects[w.scene.TargetIndex()].X_WO;
  const Pose3 X_CO_true = w.X_WC.inverse() * X_WO_true;
  bool found = false;
  std::map<std::string, int> seen;
  for (const auto& d : r.detections()) {
    // Frames: camera -> object/<model>#<i>, world -> the same child.
    const std::string child = "object/" + d.model() + "#" + std::to_string(seen[d.model()]++);
    EXPECT_EQ(d.x_co().parent_frame(), "camera");
    EXPECT_EQ(d.x_co().child_frame(), child);
    ASSERT_TRUE(d.has_x_wo());
    EXPECT_EQ(d.x_wo().parent_frame(), "world");
    EXPECT_EQ(d.x_wo().child_frame(), child);
    EXPECT_TRUE((w.X_WC * FromProto(d.x_co())).isApprox(FromProto(d.x_wo()), 1e-9));
    // The model (file) frame: here the same as the object frame.
    const std::string in_model = "model/" + child.substr(std::string("object/").size());
    EXPECT_EQ(d.x_cm().parent_frame(), "camera");
    EXPECT_EQ(d.x_cm().child_frame(), in_model);
    EXPECT_EQ(d.x_wm().child_frame(), in_model);
    EXPECT_TRUE(FromProto(d.x_cm()).isApprox(FromProto(d.x_co()), 1e-5));
    EXPECT_TRUE((w.X_WC * FromProto(d.x_cm())).isApprox(FromProto(d.x_wm()), 1e-9));
    EXPECT_GT(d.score(), 0);
    EXPECT_GE(d.cluster(), 0);
    EXPECT_LT(d.cluster(), r.clusters_size());
    if (d.model() != "watercan") continue;
    const Pose3 X_CO = FromProto(d.x_co());
    const double dt = (X_CO.translation() - X_CO_true.translation()).norm();
    const double dr = RotationAngle(X_CO.linear(), X_CO_true.linear());
    if (dt < 0.02 && dr < 10 * M_PI / 180) found = true;
  }
  EXPECT_TRUE(found) << "no watercan within 2 cm / 10 deg; response:\n" << r.DebugString();
  // The per-stage histograms saw this call.
  EXPECT_GE(server_->Metric("vantage_recognition_stage_duration_seconds_count{stage=\"icp\"}"), 1);
  EXPECT_GE(server_->Metric("vantage_recognition_requests_total{code=\"OK\",rpc=\"Recognize\"}"), 1);
}

TEST_F(RecognitionServer, AFloatDepthImageAndTheSameOrganisedCloudGiveTheSameAnswer) {
  World& w = TheWorld();
  v1::RecognizeRequest a;
  *a.mutable_depth_image()->mutable_intrinsics() = Intrinsics(w.camera);
  a.mutable_depth_image()->set_depth_m_f32(
      std::string(reinterpret_cast<const char*>(w.view.depth.depth_m.data()), w.view.depth.depth_m.size() * 4));
  v1::RecognizeRequest b;
  *b.mutable_cloud() = client::MakePointCloud(CloudXyz(w.view.depth, w.camera, false), w.camera.width_px,
                                              w.camera.height_px, "camera");
  *b.mutable_cloud_intrinsics() = Intrinsics(w.camera);
  b.add_model_filter("watercan");
  v1::RecognizeResponse ra, rb;
  ASSERT_TRUE(client_->Recognize(a, &ra, seconds(60)).ok());
  const grpc::Status st = client_->Recognize(b, &rb, seconds(60));
  ASSERT_TRUE(st.ok()) << client::ToString(st);
  // b is filtered to the watercan: the same watercan detections, nothing else.
  std::vector<const v1::Detection*> cans;
  for (const auto& d : ra.detections())
    if (d.model() == "watercan") cans.push_back(&d);
  ASSERT_EQ(static_cast<int>(cans.size()), rb.detections_size());
  ASSERT_FALSE(cans.empty());
  for (size_t i = 0; i < cans.size(); ++i) {
    EXPECT_TRUE(FromProto(cans[i]->x_co()).isApprox(FromProto(rb.detections(i).x_co()), 1e-6));
    EXPECT_FALSE(rb.detections(i).has_x_wo());  // no X_WC given
  }
  for (const auto& c : rb.clusters())
    for (const auto& m : c.ranking()) EXPECT_EQ(m.model(), "watercan");
}

TEST_F(RecognitionServer, ClassifyRanksTheWatercanFirst) {
  World& w = TheWorld();
  v1::ClassifyRequest req;
  const std::vector<float>& xyz = w.watercan_points;
  ASSERT_GT(xyz.size(), 3000u);
  *req.mutable_cloud() = client::MakePointCloud(xyz, static_cast<std::uint32_t>(xyz.size() / 3), 1, "camera");
  req.set_top_k(5);
  v1::ClassifyResponse r;
  const grpc::Status st = client_->Classify(req, &r, seconds(30));
  ASSERT_TRUE(st.ok()) << client::ToString(st);
  ASSERT_EQ(r.ranking_size(), 5);
  EXPECT_EQ(r.ranking(0).model(), "watercan");
  EXPECT_EQ(r.ranking(0).x_ot().parent_frame(), "object/watercan");
  EXPECT_EQ(r.ranking(0).x_ot().child_frame(), "template/watercan/" + std::to_string(r.ranking(0).view_index()));
  // Template cameras are on the 1 m view sphere around the model.
  EXPECT_GT(FromProto(r.ranking(0).x_ot()).translation().norm(), 0.8);
  for (int i = 1; i < r.ranking_size(); ++i) EXPECT_LE(r.ranking(i - 1).score(), r.ranking(i).score());
  EXPECT_GT(r.num_features(), 10);
  // A noise-free rendering: the measured range noise (curvature only) stays
  // under the level at which the server smooths.
  EXPECT_GT(r.range_noise_m(), 0.0);
  EXPECT_LT(r.range_noise_m(), 0.002);
  EXPECT_EQ(r.database_id(), database_id_);
  // With a filter, only the named models; top_k still holds.
  req.add_model_filter("cups");
  ASSERT_TRUE(client_->Classify(req, &r, seconds(30)).ok());
  ASSERT_EQ(r.ranking_size(), 5);
  for (const auto& m : r.ranking()) EXPECT_EQ(m.model(), "cups");
}

struct BadCase {
  std::string name;
  grpc::StatusCode code;
  std::string message_has;  // the field named in the message
  std::function<grpc::Status(RecognitionClient&)> call;
};

grpc::Status Call(RecognitionClient& c, const v1::RecognizeRequest& req) {
  v1::RecognizeResponse r;
  return c.Recognize(req, &r, seconds(30));
}
grpc::Status Call(RecognitionClient& c, const v1::ClassifyRequest& req) {
  v1::ClassifyResponse r;
  return c.Classify(req, &r, seconds(30));
}

v1::RecognizeRequest SmallDepth(std::uint32_t w = 64, std::uint32_t h = 48) {
  v1::RecognizeRequest req;
  *req.mutable_depth_image() = client::MakeDepthImageMm(std::vector<std::uint16_t>(w * h, 1000),
                                                        client::MakeIntrinsics(w, h, 52.5, 52.5, 31.5, 23.5));
  return req;
}

v1::RecognizeRequest SmallCloud(std::uint32_t w = 64, std::uint32_t h = 48) {
  v1::RecognizeRequest req;
  std::vector<float> xyz(3 * w * h, 0.0f);
  for (size_t i = 2; i < xyz.size(); i += 3) xyz[i] = 1.0f;
  *req.mutable_cloud() = client::MakePointCloud(xyz, w, h, "camera");
  *req.mutable_cloud_intrinsics() = client::MakeIntrinsics(w, h, 52.5, 52.5, 31.5, 23.5);
  return req;
}

v1::ClassifyRequest SomePoints(std::vector<float> xyz, std::uint32_t w = 0, std::uint32_t h = 0) {
  v1::ClassifyRequest req;
  *req.mutable_cloud() = client::MakePointCloud(xyz, w ? w : static_cast<std::uint32_t>(xyz.size() / 3), h ? h : 1);
  return req;
}

TEST_F(RecognitionServer, BadInputIsRejectedNamingTheFieldAndTheServerKeepsServing) {
  using C = grpc::StatusCode;
  const float nan = NAN, inf = INFINITY;
  std::vector<BadCase> cases = {
      {"empty request", C::INVALID_ARGUMENT, "RecognizeRequest.input",
       [](auto& c) { return Call(c, v1::RecognizeRequest()); }},
      {"no intrinsics", C::INVALID_ARGUMENT, "depth_image.intrinsics is missing",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->clear_intrinsics();
         return Call(c, r);
       }},
      {"zero focal length", C::INVALID_ARGUMENT, "depth_image.intrinsics.fx_px",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_intrinsics()->set_fx_px(0);
         return Call(c, r);
       }},
      {"zero width", C::INVALID_ARGUMENT, "depth_image.intrinsics.width_px",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_intrinsics()->set_width_px(0);
         return Call(c, r);
       }},
      {"NaN principal point", C::INVALID_ARGUMENT, "depth_image.intrinsics.cy_px",
       [nan](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_intrinsics()->set_cy_px(nan);
         return Call(c, r);
       }},
      {"depth size != width x height", C::INVALID_ARGUMENT, "depth_image.depth_mm_u16",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_intrinsics()->set_width_px(65);
         return Call(c, r);
       }},
      {"no depth data", C::INVALID_ARGUMENT, "depth_image has no data",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->clear_depth_mm_u16();
         return Call(c, r);
       }},
      {"infinite float depth", C::INVALID_ARGUMENT, "depth_image.depth_m_f32",
       [inf](auto& c) {
         auto r = SmallDepth();
         std::vector<float> d(64 * 48, 1.0f);
         d[100] = inf;
         r.mutable_depth_image()->set_depth_m_f32(std::string(reinterpret_cast<char*>(d.data()), d.size() * 4));
         return Call(c, r);
       }},
      {"negative float depth", C::INVALID_ARGUMENT, "depth_image.depth_m_f32",
       [](auto& c) {
         auto r = SmallDepth();
         std::vector<float> d(64 * 48, 1.0f);
         d[7] = -1;
         r.mutable_depth_image()->set_depth_m_f32(std::string(reinterpret_cast<char*>(d.data()), d.size() * 4));
         return Call(c, r);
       }},
      {"bad X_WC quaternion", C::INVALID_ARGUMENT, "depth_image.X_WC.rotation",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_x_wc()->mutable_rotation()->set_w(2);
         return Call(c, r);
       }},
      {"X_WC of another frame", C::INVALID_ARGUMENT, "depth_image.X_WC.child_frame",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_x_wc()->mutable_rotation()->set_w(1);
         r.mutable_depth_image()->mutable_x_wc()->set_child_frame("gripper");
         return Call(c, r);
       }},
      {"image over the size limit", C::RESOURCE_EXHAUSTED, "depth_image.intrinsics",
       [](auto& c) {
         auto r = SmallDepth();
         r.mutable_depth_image()->mutable_intrinsics()->set_width_px(100000);
         r.mutable_depth_image()->mutable_intrinsics()->set_height_px(100000);
         return Call(c, r);
       }},
      {"message over the size limit", C::RESOURCE_EXHAUSTED, "",
       [](auto& c) {
         const std::uint32_t w = 2048, h = 1100;  // 9 MB of float depth > --max-message-mb 8
         v1::RecognizeRequest r;
         *r.mutable_depth_image()->mutable_intrinsics() = client::MakeIntrinsics(w, h, 1000, 1000, 1023.5, 549.5);
         r.mutable_depth_image()->set_depth_m_f32(std::string(std::size_t{w} * h * 4, '\0'));
         return Call(c, r);
       }},
      {"unknown model", C::NOT_FOUND, "model_filter[1]",
       [](auto& c) {
         auto r = SmallDepth();
         r.add_model_filter("watercan");
         r.add_model_filter("teapot");
         return Call(c, r);
       }},
      {"cloud without intrinsics", C::INVALID_ARGUMENT, "cloud_intrinsics",
       [](auto& c) {
         auto r = SmallCloud();
         r.clear_cloud_intrinsics();
         return Call(c, r);
       }},
      {"cloud in another frame", C::INVALID_ARGUMENT, "cloud.frame",
       [](auto& c) {
         auto r = SmallCloud();
         r.mutable_cloud()->set_frame("world");
         return Call(c, r);
       }},
      {"cloud size != intrinsics", C::INVALID_ARGUMENT, "cloud_intrinsics",
       [](auto& c) {
         auto r = SmallCloud();
         r.mutable_cloud_intrinsics()->set_height_px(47);
         return Call(c, r);
       }},
      {"cloud points != width x height", C::INVALID_ARGUMENT, "cloud.xyz_f32",
       [](auto& c) {
         auto r = SmallCloud();
         r.mutable_cloud()->mutable_xyz_f32()->resize(64 * 47 * 12);
         return Call(c, r);
       }},
      {"cloud bytes not whole points", C::INVALID_ARGUMENT, "cloud.xyz_f32",
       [](auto& c) {
         auto r = SmallCloud();
         r.mutable_cloud()->mutable_xyz_f32()->push_back('x');
         return Call(c, r);
       }},
      {"empty cloud", C::INVALID_ARGUMENT, "cloud.xyz_f32 is empty",
       [](auto& c) {
         auto r = SmallCloud();
         r.mutable_cloud()->clear_xyz_f32();
         return Call(c, r);
       }},
      {"infinite cloud point", C::INVALID_ARGUMENT, "cloud.xyz_f32: point 5 ",
       [inf](auto& c) {
         auto r = SmallCloud();
         std::memcpy(r.mutable_cloud()->mutable_xyz_f32()->data() + 5 * 12, &inf, 4);
         return Call(c, r);
       }},
      {"classify: no cloud", C::INVALID_ARGUMENT, "cloud is missing",
       [](auto& c) { return Call(c, v1::ClassifyRequest()); }},
      {"classify: empty cloud", C::INVALID_ARGUMENT, "cloud.xyz_f32 is empty",
       [](auto& c) { return Call(c, SomePoints({})); }},
      {"classify: NaN in an unorganised cloud", C::INVALID_ARGUMENT, "cloud.xyz_f32: point 1 is NaN",
       [nan](auto& c) { return Call(c, SomePoints({0, 0, 1, nan, 0, 1, 0, 1, 1})); }},
      {"classify: Inf in a cloud", C::INVALID_ARGUMENT, "cloud.xyz_f32: point 2 is infinite",
       [inf](auto& c) { return Call(c, SomePoints({0, 0, 1, 0, 0, 1, 0, inf, 1})); }},
      {"classify: only NaN in an organised cloud", C::INVALID_ARGUMENT, "no finite point",
       [nan](auto& c) { return Call(c, SomePoints(std::vector<float>(12, nan), 2, 2)); }},
      {"classify: width x height != points", C::INVALID_ARGUMENT, "cloud.width x cloud.height",
       [](auto& c) { return Call(c, SomePoints(std::vector<float>(12, 1.0f), 3, 2)); }},
      {"classify: unknown model", C::NOT_FOUND, "model_filter[0]",
       [](auto& c) {
         auto r = SomePoints({0, 0, 1, 0, 0.01f, 1, 0.01f, 0, 1});
         r.add_model_filter("teapot");
         return Call(c, r);
       }},
  };
  for (const BadCase& bc : cases) {
    const grpc::Status st = bc.call(*client_);
    EXPECT_EQ(st.error_code(), bc.code) << bc.name << ": " << client::ToString(st);
    EXPECT_NE(st.error_message().find(bc.message_has), std::string::npos)
        << bc.name << ": the message does not name '" << bc.message_has << "': " << st.error_message();
    // Still serving after every bad request.
    v1::ListModelsResponse models;
    ASSERT_TRUE(client_->ListModels(&models, Timeout(5000)).ok()) << "after '" << bc.name << "':\n" << server_->log();
  }
  // A valid but empty scene (a flat wall) is fine: no detections.
  v1::RecognizeResponse r;
  const grpc::Status st = client_->Recognize(SmallCloud(), &r, seconds(30));
  EXPECT_TRUE(st.ok()) << client::ToString(st);
  EXPECT_EQ(r.detections_size(), 0);
  EXPECT_GE(server_->Metric("vantage_recognition_requests_total{code=\"INVALID_ARGUMENT\",rpc=\"Recognize\"}"), 10);
  EXPECT_GE(server_->Metric("vantage_recognition_requests_total{code=\"NOT_FOUND\",rpc=\"Classify\"}"), 1);
}

TEST_F(RecognitionServer, ATooShortDeadlineStopsTheWorkWithDeadlineExceeded) {
  World& w = TheWorld();
  const std::string sample = "vantage_recognition_requests_total{code=\"DEADLINE_EXCEEDED\",rpc=\"Recognize\"}";
  const double before = std::max(0.0, server_->Metric(sample));
  v1::RecognizeResponse r;
  // A quarter of the time the whole call takes: the request has arrived by
  // then (a VGA image over loopback takes a few ms), and the work is not done.
  auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(client_->RecognizeDepthMm(DepthMm(w.view.depth), Intrinsics(w.camera), nullptr, &r, seconds(60)).ok());
  const auto whole = std::chrono::duration_cast<milliseconds>(std::chrono::steady_clock::now() - t0);
  const milliseconds deadline = std::clamp(whole / 4, milliseconds(5), milliseconds(100));
  t0 = std::chrono::steady_clock::now();
  const grpc::Status st =
      client_->RecognizeDepthMm(DepthMm(w.view.depth), Intrinsics(w.camera), nullptr, &r, deadline);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED)
      << client::ToString(st) << " (deadline " << deadline.count() << " ms; the whole call took " << whole.count()
      << " ms)";
  EXPECT_LT(std::chrono::steady_clock::now() - t0, seconds(2));
  // The server noticed and stopped between stages, with DEADLINE_EXCEEDED of its own.
  double after = before;
  for (int i = 0; i < 100 && after <= before; ++i) {
    std::this_thread::sleep_for(milliseconds(50));
    after = std::max(0.0, server_->Metric(sample));
  }
  EXPECT_EQ(after, before + 1) << server_->log();
  EXPECT_NE(server_->log().find("stopped by the caller before"), std::string::npos) << server_->log();
  // And it still serves full requests.
  ASSERT_TRUE(client_->RecognizeDepthMm(DepthMm(w.view.depth), Intrinsics(w.camera), nullptr, &r, seconds(60)).ok());
  EXPECT_GE(r.detections_size(), 1);
}

TEST_F(RecognitionServer, StopsOnSigtermAndARestartLoadsTheCache) {
  EXPECT_EQ(server_->Stop(seconds(15)), 0) << server_->log();
  EXPECT_NE(server_->log().find("stopped"), std::string::npos);
  // The trained database is in the cache directory.
  int cached = 0;
  for (const auto& e : fs::directory_iterator(cache_dir_)) cached += e.path().extension() == ".vdb";
  EXPECT_EQ(cached, 1);

  World& w = TheWorld();
  ServerProcess again(ServerBinary(), {"--models", w.dir + "/models", "--viewpoints", std::to_string(kViewpoints), "--cache-dir",
                       cache_dir_, "--metrics-listen", ""},
                      w.dir, "second");
  auto c = RecognitionClient::Connect(again.address());
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << again.log();
  EXPECT_NE(again.log().find("loading the cached recognition database"), std::string::npos) << again.log();
  EXPECT_EQ(again.log().find("training: "), std::string::npos) << again.log();
  v1::ListModelsResponse r;
  ASSERT_TRUE(c->ListModels(&r, Timeout(5000)).ok());
  EXPECT_EQ(r.database_id(), database_id_);
  std::printf("restart from the cache: SERVING after %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  EXPECT_EQ(again.Stop(seconds(15)), 0) << again.log();
}

}  // namespace
}  // namespace vantage
