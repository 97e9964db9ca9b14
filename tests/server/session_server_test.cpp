// Integration test of vantage-session with vantage-recognition: both server
// binaries run as subprocesses on 127.0.0.1 (ports chosen by the OS, read
// from --port-file) with a small world — 3 exported built-in models, 16
// training viewpoints, an observation model of 16 fine viewpoints x 2
// samples, a 2 s POMDP solve — trained and built on start into a fresh cache
// directory. The test is the robot: it renders a generated tabletop scene
// (core/sim) from the poses the session returns and talks to the servers
// only through the C++ client libraries; it scrapes /metrics. The servers are
// stopped by the test and die with it.
//
// $VANTAGE_RECOGNITION_SERVER and $VANTAGE_SESSION_SERVER give the binaries.
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "client/active_demo_world.h"
#include "client/recognition_client.h"
#include "client/session_client.h"
#include "core/common/random.h"
#include "core/mesh/mesh_io.h"
#include "core/sim/scene_generator.h"
#include "core/interactive/rollout_world.h"
#include "core/sim/scene_renderer.h"
#include "proto/grpc_code_name.h"
#include "tests/server/server_process.h"

namespace vantage {
namespace {

namespace fs = std::filesystem;
using client::RecognitionClient;
using client::SessionClient;
using client::Timeout;
using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::ServerProcess;
using C = grpc::StatusCode;

constexpr double kPi = 3.141592653589793;
const std::vector<std::string> kModels = {"bottles", "handlebottle", "vases"};
constexpr int kViewpoints = 16;
constexpr int kTrueYawBin = 2;  // the handlebottle stands at 120°
constexpr int kMaxMeasurements = 6;

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  if (!v) ADD_FAILURE() << "set " << name;
  return v ? v : "";
}

// The world of the tests: the models exported to a directory (the servers'
// --models), a tabletop scene with the handlebottle in the middle and a
// renderer for it.
struct World {
  std::string dir;
  ObjectDatabase objects;
  Scene scene;
  std::unique_ptr<SceneRenderer> renderer;
  PinholeCamera camera = PinholeCamera::AsusXtion();
  NoiseOptions noise;
  Pose3 X_WC0;  // the first camera, looking at the table
};

World& TheWorld() {
  static World* w = [] {
    auto* w = new World;
    w->dir = (fs::temp_directory_path() / ("vantage_session_test_" + std::to_string(getpid()))).string();
    fs::create_directories(w->dir + "/models");
    for (const auto& n : kModels)
      EXPECT_TRUE(SaveMesh(ObjectDatabase::Builtin().Find(n)->mesh, w->dir + "/models/" + n + ".ply").ok());
    w->objects = std::move(LoadObjectDirectory(w->dir + "/models")).value();
    SceneGeneratorOptions so;
    so.seed = 11;
    so.num_objects = 2;
    so.candidates = {"bottles", "vases"};
    so.table.length_m = 1.0;
    so.table.width_m = 0.8;
    so.target = TargetPlacement{"handlebottle", 0, 0, 2 * kPi * kTrueYawBin / 6, true};
    w->scene = std::move(GenerateScene(w->objects, so)).value();
    w->renderer = std::move(SceneRenderer::Create(w->scene, w->objects)).value();
    w->noise.kind = NoiseKind::kStructuredLight;
    w->noise.max_incidence_rad = 1.35;
    w->X_WC0 = CameraLookingAt(Vec3(0, 0, 0.1), 0.9, kPi + 0.4, 0.7);
    return w;
  }();
  return *w;
}

v1::CameraIntrinsics Intrinsics(const PinholeCamera& c) {
  return client::MakeIntrinsics(c.width_px, c.height_px, c.fx_px, c.fy_px, c.cx_px, c.cy_px);
}

v1::Pose ToProto(const Pose3& X_WC) {
  const auto q = WxyzFromQuat(Quat(X_WC.linear()));
  const double p[3] = {X_WC.translation().x(), X_WC.translation().y(), X_WC.translation().z()};
  const double qa[4] = {q[0], q[1], q[2], q[3]};
  return client::MakeCameraPose(p, qa);
}

Pose3 FromProto(const v1::Pose& p) {
  const auto& q = p.rotation();
  const auto& t = p.translation_m();
  return MakePose(QuatFromWxyz({q.w(), q.x(), q.y(), q.z()}), Vec3(t.x(), t.y(), t.z()));
}

std::vector<std::uint16_t> RenderMm(const Pose3& X_WC, std::uint64_t noise_seed) {
  World& w = TheWorld();
  auto out = w.renderer->Render(w.camera, X_WC, {}, w.noise, noise_seed);
  EXPECT_TRUE(out.ok()) << out.status().ToString();
  std::vector<std::uint16_t> mm(out->depth.depth_m.size());
  for (size_t i = 0; i < mm.size(); ++i)
    mm[i] = static_cast<std::uint16_t>(std::lround(out->depth.depth_m[i] * 1000.0));
  return mm;
}

void SetPoseProto(const Pose3& X, v1::Pose* out) {
  *out = ToProto(X);
  out->set_child_frame("object");
}

v1::ObserveRequest Observation(const std::string& session, const Pose3& X_WC, std::uint64_t noise_seed) {
  v1::ObserveRequest r;
  r.set_session_id(session);
  *r.mutable_depth_image() = client::MakeDepthImageMm(RenderMm(X_WC, noise_seed), Intrinsics(TheWorld().camera));
  *r.mutable_depth_image()->mutable_x_wc() = ToProto(X_WC);
  return r;
}

v1::CreateSessionRequest ActiveRequest(v1::ViewPolicy policy, std::uint64_t seed = 1) {
  v1::CreateSessionRequest r = client::MakeActiveSessionRequest("handlebottle", 6, policy, seed);
  r.set_max_measurements_per_object(kMaxMeasurements);
  return r;
}

std::string Describe(const grpc::Status& st) { return client::ToString(st); }

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

// Bucket counts {le → cumulative count} of one RPC's latency histogram.
std::map<double, double> LatencyBuckets(const std::string& metrics, const std::string& rpc) {
  std::map<double, double> out;
  std::istringstream in(metrics);
  const std::string name = "vantage_session_request_duration_seconds_bucket{";
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(name, 0) != 0 || line.find("rpc=\"" + rpc + "\"") == std::string::npos) continue;
    const auto le = line.find("le=\"");
    if (le == std::string::npos) continue;
    const std::string bound = line.substr(le + 4, line.find('"', le + 4) - le - 4);
    const double b = bound == "+Inf" ? INFINITY : std::stod(bound);
    out[b] = std::stod(line.substr(line.rfind(' ') + 1));
  }
  return out;
}

// The servers shared by the tests below, started once, in order.
class SessionServers : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    World& w = TheWorld();
    cache_dir_ = w.dir + "/cache";
    recognition_ = std::make_unique<ServerProcess>(
        Env("VANTAGE_RECOGNITION_SERVER"),
        std::vector<std::string>{"--models", w.dir + "/models", "--viewpoints", std::to_string(kViewpoints),
                                 "--cache-dir", cache_dir_, "--threads", "2"},
        w.dir, "recognition");
    recognition_client_ = RecognitionClient::Connect(recognition_->address());
    const grpc::Status st = recognition_client_->WaitForServing(seconds(300));
    ASSERT_TRUE(st.ok()) << Describe(st) << "\n" << recognition_->log();
    session_ = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), SessionArgs({}), w.dir, "session");
    client_ = SessionClient::Connect(session_->address());
  }
  static void TearDownTestSuite() {
    client_.reset();
    session_.reset();
    recognition_client_.reset();
    recognition_.reset();
    std::error_code ec;
    fs::remove_all(TheWorld().dir, ec);
  }
  // The flags of a session server of the test world; each server keeps its
  // sessions in its own store (`store`.db) unless `extra` names one.
  static std::vector<std::string> SessionArgs(std::vector<std::string> extra, const std::string& store = "session") {
    World& w = TheWorld();
    std::vector<std::string> a = {"--models",        w.dir + "/models",
                                  "--viewpoints",    std::to_string(kViewpoints),
                                  "--cache-dir",     cache_dir_,
                                  "--obs-views",     "16",
                                  "--obs-samples",   "2",
                                  "--pomdp-backups", "1500",
                                  "--threads",       "2"};
    a.insert(a.end(), extra.begin(), extra.end());
    if (std::find(a.begin(), a.end(), "--session-store") == a.end())
      a.insert(a.end(), {"--session-store", "sqlite:" + w.dir + "/" + store + ".db"});
    if (std::find(a.begin(), a.end(), "--in-process") == a.end())
      a.insert(a.end(), {"--recognition", recognition_->address()});
    return a;
  }
  static std::string NewSession(v1::ViewPolicy policy = v1::VIEW_POLICY_STATIC, SessionClient* c = nullptr) {
    v1::CreateSessionResponse r;
    const grpc::Status st = (c ? c : client_.get())->CreateSession(ActiveRequest(policy), &r, seconds(120));
    EXPECT_TRUE(st.ok()) << Describe(st);
    return r.session_id();
  }
  static v1::GetBeliefResponse Belief(const std::string& id, SessionClient* c = nullptr) {
    v1::GetBeliefResponse r;
    const grpc::Status st = (c ? c : client_.get())->GetBelief(id, &r, 0, seconds(10));
    EXPECT_TRUE(st.ok()) << Describe(st);
    return r;
  }

  static std::string cache_dir_;
  static std::unique_ptr<ServerProcess> recognition_, session_;
  static std::unique_ptr<RecognitionClient> recognition_client_;
  static std::unique_ptr<SessionClient> client_;
};
std::string SessionServers::cache_dir_;
std::unique_ptr<ServerProcess> SessionServers::recognition_;
std::unique_ptr<ServerProcess> SessionServers::session_;
std::unique_ptr<RecognitionClient> SessionServers::recognition_client_;
std::unique_ptr<SessionClient> SessionServers::client_;

TEST_F(SessionServers, IsNotServingWhileBuildingTheObservationModelThenServes) {
  ASSERT_FALSE(session_->address().empty());
  // 16 views x 3 models x 2 samples take seconds: it answers at once, but not yet serving.
  bool serving = true;
  const grpc::Status health = client_->IsServing(&serving);
  EXPECT_FALSE(serving) << Describe(health);
  v1::CreateSessionResponse early;
  const grpc::Status st = client_->CreateSession(ActiveRequest(v1::VIEW_POLICY_STATIC), &early, seconds(5));
  EXPECT_EQ(st.error_code(), C::UNAVAILABLE) << Describe(st);
  EXPECT_EQ(session_->Metric("vantage_session_model_ready"), 0);

  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status ready = client_->WaitForServing(seconds(300));
  ASSERT_TRUE(ready.ok()) << Describe(ready) << "\nsession log:\n" << session_->log();
  std::printf("session server SERVING after %.1f s (observation model built)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  EXPECT_EQ(session_->Metric("vantage_session_model_ready"), 1);
  const std::string log = session_->log();
  EXPECT_NE(log.find("serves the same models"), std::string::npos) << log;
  EXPECT_NE(log.find("observation model: 100%"), std::string::npos) << log;
}

TEST_F(SessionServers, CreateSessionFillsInTheDefaults) {
  v1::CreateSessionRequest req = client::MakeActiveSessionRequest("handlebottle", 6, v1::VIEW_POLICY_STATIC, 42);
  v1::CreateSessionResponse r;
  const grpc::Status st = client_->CreateSession(req, &r, seconds(30));
  ASSERT_TRUE(st.ok()) << Describe(st);
  EXPECT_EQ(r.session_id().size(), 16u);
  ASSERT_EQ(r.hypotheses_size(), 7);
  EXPECT_EQ(r.hypotheses(0).name(), "handlebottle@yaw=0");
  EXPECT_EQ(r.hypotheses(2).name(), "handlebottle@yaw=120");
  EXPECT_NEAR(r.hypotheses(2).yaw_rad(), 2 * kPi / 3, 1e-12);
  EXPECT_EQ(r.hypotheses(6).name(), "not-of-interest");
  EXPECT_FALSE(r.hypotheses(6).of_interest());
  EXPECT_EQ(r.policy(), v1::VIEW_POLICY_STATIC);
  EXPECT_EQ(r.costs().lambda(), 75);
  EXPECT_EQ(r.costs().false_positive(), 1);
  EXPECT_EQ(r.costs().false_negative(), 1);
  EXPECT_EQ(r.costs().wrong_orientation(), 1);
  EXPECT_EQ(r.stop_probability(), 0.6);
  EXPECT_EQ(r.seed(), 42u);
  EXPECT_EQ(r.planning_views(), 42u);
  EXPECT_EQ(r.max_measurements_per_object(), 42u);
  EXPECT_FALSE(r.has_solve());
  v1::ListModelsResponse models;
  ASSERT_TRUE(recognition_client_->ListModels(&models, seconds(5)).ok());
  EXPECT_EQ(r.database_id(), models.database_id());  // the same cache file
  // Explicit orientations (yaw, roll) and costs are taken as given.
  v1::CreateSessionRequest explicit_req;
  explicit_req.set_mode(v1::SESSION_MODE_ACTIVE);
  auto* c = explicit_req.add_classes_of_interest();
  c->set_model("vases");
  auto* o = c->add_orientations();
  o->set_yaw_rad(kPi / 2);
  o->set_roll_rad(kPi / 2);
  explicit_req.mutable_costs()->set_lambda(10);
  explicit_req.set_policy(v1::VIEW_POLICY_GREEDY_MI);
  explicit_req.set_stop_probability(0.9);
  ASSERT_TRUE(client_->CreateSession(explicit_req, &r, seconds(30)).ok());
  ASSERT_EQ(r.hypotheses_size(), 2);
  EXPECT_EQ(r.hypotheses(0).name(), "vases@yaw=90,roll=90");
  EXPECT_EQ(r.costs().lambda(), 10);
  EXPECT_EQ(r.stop_probability(), 0.9);
  EXPECT_EQ(r.policy(), v1::VIEW_POLICY_GREEDY_MI);
}

struct BadCase {
  std::string name;
  C code;
  std::string message_has;  // the field named in the message
  std::function<grpc::Status()> call;
};

void CheckBadCases(const std::vector<BadCase>& cases, const std::function<void(const std::string&)>& after) {
  for (const BadCase& bc : cases) {
    const grpc::Status st = bc.call();
    EXPECT_EQ(st.error_code(), bc.code) << bc.name << ": " << Describe(st);
    EXPECT_NE(st.error_message().find(bc.message_has), std::string::npos)
        << bc.name << ": the message does not name '" << bc.message_has << "': " << st.error_message();
    after(bc.name);
  }
}

TEST_F(SessionServers, BadSessionRequestsAreRejectedNamingTheField) {
  auto create = [](std::function<void(v1::CreateSessionRequest&)> edit) {
    return [edit] {
      v1::CreateSessionRequest r = ActiveRequest(v1::VIEW_POLICY_STATIC);
      edit(r);
      v1::CreateSessionResponse out;
      return client_->CreateSession(r, &out, seconds(30));
    };
  };
  v1::ListSessionsResponse before;
  ASSERT_TRUE(client_->ListSessions(&before, seconds(5)).ok());
  const std::vector<BadCase> cases = {
      {"no mode", C::INVALID_ARGUMENT, "mode", create([](auto& r) { r.clear_mode(); })},
      {"interactive mode without its settings", C::INVALID_ARGUMENT, "interactive.target_model",
       create([](auto& r) { r.set_mode(v1::SESSION_MODE_INTERACTIVE); })},
      {"no class", C::INVALID_ARGUMENT, "classes_of_interest", create([](auto& r) { r.clear_classes_of_interest(); })},
      {"unknown class", C::NOT_FOUND, "classes_of_interest[1].model",
       create([](auto& r) { r.add_classes_of_interest()->set_model("teapot"); })},
      {"empty class name", C::INVALID_ARGUMENT, "classes_of_interest[1].model",
       create([](auto& r) { r.add_classes_of_interest(); })},
      {"class twice", C::INVALID_ARGUMENT, "classes_of_interest[1].model",
       create([](auto& r) { r.add_classes_of_interest()->set_model("handlebottle"); })},
      {"orientations and bins", C::INVALID_ARGUMENT, "classes_of_interest[0]",
       create([](auto& r) { r.mutable_classes_of_interest(0)->add_orientations(); })},
      {"NaN yaw", C::INVALID_ARGUMENT, "classes_of_interest[0].orientations[0].yaw_rad", create([](auto& r) {
         r.mutable_classes_of_interest(0)->clear_yaw_bins();
         r.mutable_classes_of_interest(0)->add_orientations()->set_yaw_rad(NAN);
       })},
      {"too many yaw bins", C::INVALID_ARGUMENT, "classes_of_interest[0].yaw_bins",
       create([](auto& r) { r.mutable_classes_of_interest(0)->set_yaw_bins(100000); })},
      {"too many hypotheses", C::RESOURCE_EXHAUSTED, "hypotheses", create([](auto& r) {
         r.mutable_classes_of_interest(0)->set_yaw_bins(360);
         r.mutable_classes_of_interest(0)->set_roll_bins(360);
       })},
      {"negative lambda", C::INVALID_ARGUMENT, "costs.lambda",
       create([](auto& r) { r.mutable_costs()->set_lambda(-1); })},
      {"infinite false-positive cost", C::INVALID_ARGUMENT, "costs.false_positive",
       create([](auto& r) { r.mutable_costs()->set_false_positive(INFINITY); })},
      {"stop probability above 1", C::INVALID_ARGUMENT, "stop_probability",
       create([](auto& r) { r.set_stop_probability(1.5); })},
      {"unknown policy", C::INVALID_ARGUMENT, "policy",
       create([](auto& r) { r.set_policy(static_cast<v1::ViewPolicy>(99)); })},
  };
  CheckBadCases(cases, [](const std::string&) {});
  v1::ListSessionsResponse after;
  ASSERT_TRUE(client_->ListSessions(&after, seconds(5)).ok());
  EXPECT_EQ(after.sessions_size(), before.sessions_size()) << "a failed CreateSession opened a session";
}

TEST_F(SessionServers, UnknownSessionsAreNotFound) {
  v1::ObserveResponse o;
  v1::NextBestViewResponse n;
  v1::GetBeliefResponse b;
  const std::vector<BadCase> cases = {
      {"Observe", C::NOT_FOUND, "session_id",
       [&] { return client_->Observe(Observation("0123456789abcdef", TheWorld().X_WC0, 0), &o, seconds(30)); }},
      {"NextBestView", C::NOT_FOUND, "session_id", [&] { return client_->NextBestView("nope", &n, seconds(5)); }},
      {"GetBelief", C::NOT_FOUND, "session_id", [&] { return client_->GetBelief("nope", &b, 0, seconds(5)); }},
      {"CloseSession", C::NOT_FOUND, "session_id", [&] { return client_->CloseSession("nope", seconds(5)); }},
      {"empty id", C::INVALID_ARGUMENT, "session_id is empty",
       [&] { return client_->GetBelief("", &b, 0, seconds(5)); }},
  };
  CheckBadCases(cases, [](const std::string&) {});
}

TEST_F(SessionServers, NextBestViewBeforeAnyObservationIsAFailedPrecondition) {
  // The first NON_MYOPIC session: its policy is solved now (--pomdp-backups 1500) and cached.
  v1::CreateSessionResponse created;
  ASSERT_TRUE(client_->CreateSession(ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC), &created, seconds(120)).ok());
  EXPECT_EQ(created.solve().source(), "solved");
  EXPECT_GE(created.total_ms(), 1000 * created.solve().solve_seconds());
  const std::string id = created.session_id();
  v1::NextBestViewResponse n;
  const grpc::Status st = client_->NextBestView(id, &n, seconds(5));
  EXPECT_EQ(st.error_code(), C::FAILED_PRECONDITION) << Describe(st);
  EXPECT_NE(st.error_message().find("no observation"), std::string::npos) << st.error_message();
  const v1::GetBeliefResponse b = Belief(id);
  EXPECT_EQ(b.objects_size(), 0);
  EXPECT_EQ(b.observations(), 0);
  EXPECT_EQ(b.hypotheses_size(), 7);
  EXPECT_TRUE(client_->CloseSession(id, seconds(5)).ok());
}

TEST_F(SessionServers, BadObservationsAreRejectedAndNeverChangeABelief) {
  World& w = TheWorld();
  const std::string id = NewSession();
  v1::ObserveResponse first;
  const grpc::Status ok = client_->Observe(Observation(id, w.X_WC0, 1), &first, seconds(60));
  ASSERT_TRUE(ok.ok()) << Describe(ok);
  ASSERT_GE(first.objects_size(), 1) << first.DebugString();
  const v1::GetBeliefResponse before = Belief(id);
  const v1::ObserveRequest good = Observation(id, w.X_WC0, 2);
  auto observe = [&](std::function<void(v1::ObserveRequest&)> edit) {
    return [&good, edit] {
      v1::ObserveRequest r = good;
      edit(r);
      v1::ObserveResponse out;
      return client_->Observe(r, &out, seconds(60));
    };
  };
  const std::vector<BadCase> cases = {
      {"NaN camera position", C::INVALID_ARGUMENT, "depth_image.X_WC.translation_m",
       observe([](auto& r) { r.mutable_depth_image()->mutable_x_wc()->mutable_translation_m()->set_y(NAN); })},
      {"NaN camera rotation", C::INVALID_ARGUMENT, "depth_image.X_WC.rotation",
       observe([](auto& r) { r.mutable_depth_image()->mutable_x_wc()->mutable_rotation()->set_w(NAN); })},
      {"non-unit quaternion", C::INVALID_ARGUMENT, "depth_image.X_WC.rotation",
       observe([](auto& r) { r.mutable_depth_image()->mutable_x_wc()->mutable_rotation()->set_w(3); })},
      {"no camera pose", C::INVALID_ARGUMENT, "depth_image.X_WC is missing",
       observe([](auto& r) { r.mutable_depth_image()->clear_x_wc(); })},
      {"pose in another frame", C::INVALID_ARGUMENT, "depth_image.X_WC.parent_frame",
       observe([](auto& r) { r.mutable_depth_image()->mutable_x_wc()->set_parent_frame("map"); })},
      {"pose of another frame", C::INVALID_ARGUMENT, "depth_image.X_WC.child_frame",
       observe([](auto& r) { r.mutable_depth_image()->mutable_x_wc()->set_child_frame("gripper"); })},
      {"no intrinsics", C::INVALID_ARGUMENT, "depth_image.intrinsics is missing",
       observe([](auto& r) { r.mutable_depth_image()->clear_intrinsics(); })},
      {"zero focal length", C::INVALID_ARGUMENT, "depth_image.intrinsics.fx_px",
       observe([](auto& r) { r.mutable_depth_image()->mutable_intrinsics()->set_fx_px(0); })},
      {"depth size != width x height", C::INVALID_ARGUMENT, "depth_image.depth_mm_u16",
       observe([](auto& r) { r.mutable_depth_image()->mutable_intrinsics()->set_width_px(639); })},
      {"no depth data", C::INVALID_ARGUMENT, "depth_image has no data",
       observe([](auto& r) { r.mutable_depth_image()->clear_depth_mm_u16(); })},
      {"no input", C::INVALID_ARGUMENT, "ObserveRequest.input", observe([](auto& r) { r.clear_depth_image(); })},
      {"cloud without intrinsics", C::INVALID_ARGUMENT, "cloud_intrinsics", observe([](auto& r) {
         r.clear_depth_image();
         *r.mutable_cloud() = client::MakePointCloud(std::vector<float>(12, 1.0f), 2, 2);
       })},
      {"image over the size limit", C::RESOURCE_EXHAUSTED, "depth_image.intrinsics", observe([](auto& r) {
         r.mutable_depth_image()->mutable_intrinsics()->set_width_px(100000);
         r.mutable_depth_image()->mutable_intrinsics()->set_height_px(100000);
       })},
  };
  CheckBadCases(cases, [&](const std::string& name) {
    const v1::GetBeliefResponse now = Belief(id);
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(before, now))
        << "'" << name << "' changed the belief:\nbefore " << before.DebugString() << "\nafter " << now.DebugString();
  });
  // A bad object id is NOT_FOUND; the session still accepts a good observation.
  v1::GetBeliefResponse b;
  EXPECT_EQ(client_->GetBelief(id, &b, 999, seconds(5)).error_code(), C::NOT_FOUND);
  v1::ObserveResponse again;
  ASSERT_TRUE(client_->Observe(good, &again, seconds(60)).ok());
  EXPECT_EQ(again.observations(), 2);
  EXPECT_GE(session_->Metric("vantage_session_requests_total{code=\"INVALID_ARGUMENT\",rpc=\"Observe\"}"), 10);
  EXPECT_TRUE(client_->CloseSession(id, seconds(5)).ok());
}

TEST_F(SessionServers, AnActiveEpisodeDecidesTheObjectOfInterest) {
  World& w = TheWorld();
  v1::CreateSessionResponse created;
  const auto tc = std::chrono::steady_clock::now();
  grpc::Status st = client_->CreateSession(ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC, 7), &created, seconds(120));
  ASSERT_TRUE(st.ok()) << Describe(st) << "\n" << session_->log();
  std::printf("CreateSession (non-myopic, solve %s): %.1f s\n", created.solve().source().c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count());
  // Solved by the first NON_MYOPIC session of this hypothesis set (an earlier test's), then from memory.
  EXPECT_EQ(created.solve().source(), "memory");
  EXPECT_GT(created.solve().solve_seconds(), 0);
  EXPECT_LE(created.solve().lower_bound(), created.solve().upper_bound() + 1e-9);
  const std::string id = created.session_id();

  Pose3 X_WC = w.X_WC0;
  bool done = false;
  std::map<int, v1::Decision> decisions;
  int steps = 0;
  for (; steps < 60 && !done; ++steps) {
    v1::ObserveResponse observed;
    st = client_->Observe(Observation(id, X_WC, 100 + steps), &observed, seconds(60));
    ASSERT_TRUE(st.ok()) << Describe(st);
    EXPECT_EQ(observed.observations(), steps + 1);
    v1::NextBestViewResponse next;
    st = client_->NextBestView(id, &next, seconds(5));
    ASSERT_TRUE(st.ok()) << Describe(st);
    std::printf("step %2d: %d clusters, %d objects updated; next %s", steps, observed.clusters_size(),
                observed.objects_size(), v1::NextBestViewResponse::Kind_Name(next.kind()).c_str());
    if (next.kind() == v1::NextBestViewResponse::MOVE)
      std::printf(" object #%d view %d", next.object_id(), next.view_index());
    for (const auto& d : next.decisions()) {
      std::printf("; decided #%d %s (p %.2f)", d.object_id(), d.hypothesis().c_str(), d.probability());
      EXPECT_FALSE(decisions.count(d.object_id())) << "object " << d.object_id() << " decided twice";
      decisions[d.object_id()] = d;
    }
    std::printf("\n");
    if (next.kind() == v1::NextBestViewResponse::DONE) {
      done = true;
      EXPECT_FALSE(next.has_x_wc());
      break;
    }
    // The pose to move to: world -> camera, a unit quaternion, a finite position.
    ASSERT_TRUE(next.has_x_wc());
    EXPECT_EQ(next.x_wc().parent_frame(), "world");
    EXPECT_EQ(next.x_wc().child_frame(), "camera");
    const auto& q = next.x_wc().rotation();
    EXPECT_NEAR(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z(), 1.0, 1e-9);
    X_WC = FromProto(next.x_wc());
    ASSERT_TRUE(X_WC.translation().allFinite());
    if (next.kind() == v1::NextBestViewResponse::MOVE) {
      EXPECT_GT(next.object_id(), 0);
      EXPECT_GE(next.view_index(), 0);
      EXPECT_LT(next.view_index(), 42);
    }
  }
  ASSERT_TRUE(done) << "no DONE within " << steps << " steps\n" << Belief(id).DebugString();
  // Every object is decided, and the one in the middle of the table is the handlebottle's.
  const v1::GetBeliefResponse final_belief = Belief(id);
  const v1::ObjectBelief* target = nullptr;
  for (const auto& o : final_belief.objects()) {
    EXPECT_TRUE(o.decided()) << o.DebugString();
    double sum = 0;
    for (const auto& h : o.hypotheses()) sum += h.probability();
    EXPECT_NEAR(sum, 1.0, 1e-9);
    const double d = std::hypot(o.centroid_w_m().x(), o.centroid_w_m().y());
    if (d < 0.08 && (!target || o.measurements() > target->measurements())) target = &o;
  }
  ASSERT_NE(target, nullptr) << "no object at the handlebottle's place\n" << final_belief.DebugString();
  ASSERT_TRUE(target->decided());
  const std::string truth = "handlebottle@yaw=" + std::to_string(60 * kTrueYawBin);
  std::printf("object of interest #%d: decided %s (p = %.2f) after %d measurements; truth %s: %s\n",
              target->object_id(), target->decision().hypothesis().c_str(), target->decision().probability(),
              target->measurements(), truth.c_str(), target->decision().hypothesis() == truth ? "correct" : "wrong");
  EXPECT_TRUE(decisions.count(target->object_id()));
  EXPECT_GT(target->decision().probability(), 0);
  // A second session with the same hypotheses and costs reuses the solved policy.
  v1::CreateSessionResponse second;
  ASSERT_TRUE(client_->CreateSession(ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC, 8), &second, seconds(30)).ok());
  EXPECT_EQ(second.solve().source(), "memory");
  EXPECT_EQ(session_->Metric("vantage_session_policies_total{source=\"solved\"}"), 1);
  int policy_files = 0;
  for (const auto& e : fs::directory_iterator(cache_dir_)) policy_files += e.path().extension() == ".policy";
  EXPECT_EQ(policy_files, 1);
  EXPECT_TRUE(client_->CloseSession(id, seconds(5)).ok());
  EXPECT_TRUE(client_->CloseSession(second.session_id(), seconds(5)).ok());
}

// How long NextBestView takes is measured by bench/session; here: the
// answers come from the solved policy and every call is in the histogram.
TEST_F(SessionServers, NextBestViewAnswersFromThePolicyAndIsCounted) {
  World& w = TheWorld();
  const std::string id = NewSession(v1::VIEW_POLICY_NON_MYOPIC);
  v1::ObserveResponse observed;
  ASSERT_TRUE(client_->Observe(Observation(id, w.X_WC0, 3), &observed, seconds(60)).ok());
  const auto before = LatencyBuckets(session_->Metrics(), "NextBestView");
  std::map<std::string, int> kinds;
  std::set<std::uint64_t> versions;
  for (int i = 0; i < 400; ++i) {
    v1::NextBestViewResponse next;
    ASSERT_TRUE(client_->NextBestView(id, &next, seconds(5)).ok());
    ++kinds[v1::NextBestViewResponse::Kind_Name(next.kind())];
    versions.insert(next.session_version());
  }
  for (const auto& [kind, n] : kinds) std::printf("NextBestView answered %s %d times\n", kind.c_str(), n);
  EXPECT_GT(kinds["MOVE"], 300);  // mostly the policy's lookup, not the trivial DONE
  // The first call picks the object under evaluation; asking again changes nothing.
  EXPECT_LE(versions.size(), 2u);
  const auto after = LatencyBuckets(session_->Metrics(), "NextBestView");
  ASSERT_TRUE(after.count(INFINITY)) << session_->Metrics();
  EXPECT_EQ(after.at(INFINITY) - (before.count(INFINITY) ? before.at(INFINITY) : 0), 400);
  EXPECT_TRUE(client_->CloseSession(id, seconds(5)).ok());
}

TEST_F(SessionServers, SessionsAreIsolatedAndListed) {
  World& w = TheWorld();
  const std::string a = NewSession(v1::VIEW_POLICY_GREEDY_MI), b = NewSession(v1::VIEW_POLICY_GREEDY_MI);
  ASSERT_NE(a, b);
  v1::ObserveResponse observed;
  ASSERT_TRUE(client_->Observe(Observation(a, w.X_WC0, 4), &observed, seconds(60)).ok());
  EXPECT_GE(Belief(a).objects_size(), 1);
  EXPECT_EQ(Belief(b).objects_size(), 0);
  v1::NextBestViewResponse next;
  EXPECT_EQ(client_->NextBestView(b, &next, seconds(5)).error_code(), C::FAILED_PRECONDITION);
  ASSERT_TRUE(client_->NextBestView(a, &next, seconds(5)).ok());

  v1::ListSessionsResponse list;
  ASSERT_TRUE(client_->ListSessions(&list, seconds(5)).ok());
  EXPECT_EQ(list.max_sessions(), 64u);
  EXPECT_EQ(list.idle_timeout_s(), 600);
  std::map<std::string, v1::SessionInfo> by_id;
  for (const auto& s : list.sessions()) by_id[s.session_id()] = s;
  ASSERT_TRUE(by_id.count(a) && by_id.count(b)) << list.DebugString();
  EXPECT_EQ(by_id[a].observations(), 1);
  EXPECT_GE(by_id[a].objects(), 1);
  EXPECT_EQ(by_id[b].observations(), 0);
  EXPECT_EQ(by_id[a].policy(), v1::VIEW_POLICY_GREEDY_MI);
  EXPECT_EQ(by_id[a].mode(), v1::SESSION_MODE_ACTIVE);
  ASSERT_EQ(by_id[a].classes_of_interest_size(), 1);
  EXPECT_EQ(by_id[a].classes_of_interest(0), "handlebottle");
  EXPECT_EQ(by_id[a].num_hypotheses(), 7u);
  EXPECT_GE(by_id[a].age_s(), by_id[a].idle_s());

  const double closed_before = session_->Metric("vantage_session_sessions_ended_total{reason=\"closed\"}");
  ASSERT_TRUE(client_->CloseSession(a, seconds(5)).ok());
  EXPECT_EQ(client_->CloseSession(a, seconds(5)).error_code(), C::NOT_FOUND);
  v1::GetBeliefResponse gone;
  EXPECT_EQ(client_->GetBelief(a, &gone, 0, seconds(5)).error_code(), C::NOT_FOUND);
  EXPECT_EQ(Belief(b).objects_size(), 0);  // b is untouched
  ASSERT_TRUE(client_->ListSessions(&list, seconds(5)).ok());
  for (const auto& s : list.sessions()) EXPECT_NE(s.session_id(), a);
  EXPECT_EQ(session_->Metric("vantage_session_sessions_ended_total{reason=\"closed\"}"), closed_before + 1);
  EXPECT_TRUE(client_->CloseSession(b, seconds(5)).ok());
}

TEST_F(SessionServers, AnInProcessServerAgreesWithTheRemoteOneAndExpiresIdleSessions) {
  World& w = TheWorld();
  // Everything comes from the cache now: the database, the observation model.
  ServerProcess local(Env("VANTAGE_SESSION_SERVER"),
                      SessionArgs({"--in-process", "--session-idle-timeout-s", "5"}, "in-process"), w.dir,
                      "session-in-process");
  auto c = SessionClient::Connect(local.address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << local.log();
  EXPECT_NE(local.log().find("loaded from the cache"), std::string::npos) << local.log();
  EXPECT_NE(local.log().find("classifier in-process"), std::string::npos) << local.log();

  // The same observation in both: the same clusters, templates and beliefs.
  const std::string remote_id = NewSession(v1::VIEW_POLICY_STATIC);
  const std::string local_id = NewSession(v1::VIEW_POLICY_STATIC, c.get());
  v1::ObserveResponse r1, r2;
  ASSERT_TRUE(client_->Observe(Observation(remote_id, w.X_WC0, 5), &r1, seconds(60)).ok());
  ASSERT_TRUE(c->Observe(Observation(local_id, w.X_WC0, 5), &r2, seconds(60)).ok());
  ASSERT_EQ(r1.clusters_size(), r2.clusters_size());
  for (int i = 0; i < r1.clusters_size(); ++i) {
    EXPECT_EQ(r1.clusters(i).top_model(), r2.clusters(i).top_model()) << i;
    EXPECT_EQ(r1.clusters(i).top_view_index(), r2.clusters(i).top_view_index()) << i;
    EXPECT_EQ(r1.clusters(i).occlusion(), r2.clusters(i).occlusion()) << i;
  }
  const v1::GetBeliefResponse b1 = Belief(remote_id), b2 = Belief(local_id, c.get());
  ASSERT_EQ(b1.objects_size(), b2.objects_size());
  for (int i = 0; i < b1.objects_size(); ++i)
    for (int h = 0; h < b1.objects(i).hypotheses_size(); ++h)
      EXPECT_NEAR(b1.objects(i).hypotheses(h).probability(), b2.objects(i).hypotheses(h).probability(), 1e-12);
  EXPECT_TRUE(client_->CloseSession(remote_id, seconds(5)).ok());
  // This server solved no POMDP: its first non-myopic session loads the other's from the cache directory.
  v1::CreateSessionResponse from_file;
  ASSERT_TRUE(c->CreateSession(ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC), &from_file, seconds(60)).ok());
  EXPECT_EQ(from_file.solve().source(), "file");
  EXPECT_EQ(local.Metric("vantage_session_policies_total{source=\"file\"}"), 1);
  ASSERT_TRUE(c->CloseSession(from_file.session_id(), seconds(5)).ok());

  // The reaper expires idle sessions (5 s here, long enough that a loaded
  // machine does not expire them between the calls above; the rule itself is tested
  // on an injected clock in session_registry_test): wait until it has.
  const auto end = std::chrono::steady_clock::now() + seconds(60);
  v1::ListSessionsResponse list;
  do {
    std::this_thread::sleep_for(milliseconds(100));
    ASSERT_TRUE(c->ListSessions(&list, seconds(5)).ok());
  } while (list.sessions_size() > 0 && std::chrono::steady_clock::now() < end);
  EXPECT_EQ(list.sessions_size(), 0) << list.DebugString();
  v1::GetBeliefResponse gone;
  const grpc::Status st = c->GetBelief(local_id, &gone, 0, seconds(5));
  EXPECT_EQ(st.error_code(), C::NOT_FOUND) << Describe(st);
  EXPECT_NE(st.error_message().find("expired"), std::string::npos) << st.error_message();
  EXPECT_EQ(local.Metric("vantage_session_sessions_ended_total{reason=\"expired\"}"), 1);
  EXPECT_EQ(local.Metric("vantage_session_sessions"), 0);
  EXPECT_NE(local.log().find("session " + local_id + " expired"), std::string::npos) << local.log();
  EXPECT_EQ(local.Stop(seconds(15)), 0) << local.log();
}

// --- Durable sessions -------------------------------------------------------

// One step of an episode as the robot saw it.
struct Step {
  std::string kind;
  int object_id = 0, view = -1;
  std::vector<double> X_WC;  // the proposed camera pose, exactly
  std::vector<std::string> decisions;
  bool operator==(const Step&) const = default;
};

// The `vantage active-demo` world of seed 3 on the test's models.
const client::ActiveDemoWorld& DemoWorld() {
  static const client::ActiveDemoWorld* w = [] {
    client::ActiveDemoWorldOptions o;
    o.seed = 3;
    o.clutter = {"bottles", "vases"};
    auto made = client::MakeActiveDemoWorld(TheWorld().objects, o);
    EXPECT_TRUE(made.ok()) << made.status().ToString();
    return new client::ActiveDemoWorld(std::move(made).value());
  }();
  return *w;
}

// Drives an active episode on the demo world through `server` (created
// there), killing the server with SIGKILL after step `kill_after` (−1: never)
// and starting it again with the same flags before the next step.
std::vector<Step> DemoEpisode(std::unique_ptr<ServerProcess>& server, const std::vector<std::string>& args,
                              const std::string& name, int kill_after) {
  const client::ActiveDemoWorld& demo = DemoWorld();
  auto renderer = std::move(SceneRenderer::Create(demo.scene, TheWorld().objects)).value();
  auto c = SessionClient::Connect(server->address());
  EXPECT_TRUE(c->WaitForServing(seconds(120)).ok()) << server->log();
  v1::CreateSessionRequest req = client::MakeActiveSessionRequest("handlebottle", 6, v1::VIEW_POLICY_NON_MYOPIC, 3);
  req.set_max_measurements_per_object(kMaxMeasurements);
  v1::CreateSessionResponse created;
  const grpc::Status st = c->CreateSession(req, &created, seconds(120));
  EXPECT_TRUE(st.ok()) << Describe(st);
  const std::string id = created.session_id();
  std::vector<Step> steps;
  Pose3 X_WC = demo.X_WC0;
  for (int k = 0; k < 40; ++k) {
    auto view = renderer->Render(TheWorld().camera, X_WC, {}, demo.noise, demo.NoiseSeed(k));
    EXPECT_TRUE(view.ok());
    std::vector<std::uint16_t> mm(view->depth.depth_m.size());
    for (size_t i = 0; i < mm.size(); ++i) mm[i] = static_cast<std::uint16_t>(std::lround(view->depth.depth_m[i] * 1000));
    v1::ObserveResponse observed;
    grpc::Status ost = c->ObserveDepthMm(id, mm, Intrinsics(TheWorld().camera), ToProto(X_WC), &observed, seconds(60));
    if (!ost.ok()) {
      ADD_FAILURE() << "step " << k << ": Observe " << Describe(ost) << "\n" << server->log();
      break;
    }
    v1::NextBestViewResponse next;
    grpc::Status nst = c->NextBestView(id, &next, seconds(10));
    if (!nst.ok()) {
      ADD_FAILURE() << "step " << k << ": NextBestView " << Describe(nst);
      break;
    }
    Step s;
    s.kind = v1::NextBestViewResponse::Kind_Name(next.kind());
    s.object_id = next.object_id();
    s.view = next.view_index();
    const auto& p = next.x_wc();
    s.X_WC = {p.translation_m().x(), p.translation_m().y(), p.translation_m().z(), p.rotation().w(),
              p.rotation().x(),      p.rotation().y(),      p.rotation().z()};
    for (const auto& d : next.decisions()) s.decisions.push_back(std::to_string(d.object_id()) + ":" + d.hypothesis());
    steps.push_back(s);
    if (next.kind() == v1::NextBestViewResponse::DONE) break;
    X_WC = FromProto(next.x_wc());
    if (k == kill_after) {
      EXPECT_EQ(server->Kill(), 128 + SIGKILL);
      server = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, name + "-again");
      c = SessionClient::Connect(server->address());
      EXPECT_TRUE(c->WaitForServing(seconds(120)).ok()) << server->log();
    }
  }
  return steps;
}

TEST_F(SessionServers, AnEpisodeKilledWithSigkillContinuesExactlyAfterARestart) {
  const auto uninterrupted_args = SessionArgs({}, "crash-none");
  auto plain = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), uninterrupted_args, TheWorld().dir,
                                               "crash-none");
  const std::vector<Step> reference = DemoEpisode(plain, uninterrupted_args, "crash-none", -1);
  ASSERT_GE(reference.size(), 7u) << "the episode must outlast the last kill";
  ASSERT_EQ(reference.back().kind, "DONE");
  std::printf("uninterrupted: %zu steps\n", reference.size());
  for (int k : {1, 3, 6}) {
    const std::string name = "crash-" + std::to_string(k);
    const auto args = SessionArgs({}, name);
    auto server = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, name);
    const std::vector<Step> steps = DemoEpisode(server, args, name, k);
    EXPECT_EQ(steps.size(), reference.size()) << "killed after step " << k;
    for (size_t i = 0; i < std::min(steps.size(), reference.size()); ++i)
      EXPECT_TRUE(steps[i] == reference[i]) << "killed after step " << k << ": step " << i << " differs";
    EXPECT_NE(server->log().find("sessions are kept in sqlite:"), std::string::npos);
  }
}

TEST_F(SessionServers, AMemoryStoreSaysSoWhenASessionIsLostInARestart) {
  const auto args = SessionArgs({"--session-store", "memory:"});
  auto server = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, "memory");
  auto c = SessionClient::Connect(server->address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server->log();
  const std::string id = NewSession(v1::VIEW_POLICY_STATIC, c.get());
  EXPECT_EQ(server->Stop(seconds(15)), 0);
  server = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, "memory-again");
  c = SessionClient::Connect(server->address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server->log();
  v1::GetBeliefResponse gone;
  const grpc::Status st = c->GetBelief(id, &gone, 0, seconds(5));
  EXPECT_EQ(st.error_code(), C::NOT_FOUND);
  EXPECT_NE(st.error_message().find("restarted"), std::string::npos) << st.error_message();
}

TEST_F(SessionServers, ACorruptStoreFileIsReportedByNameAndNewSessionsAreServed) {
  const std::string path = TheWorld().dir + "/corrupt.db";
  {
    std::ofstream f(path, std::ios::binary);
    f << "this is not a database" << std::string(4096, '\x01');
  }
  ServerProcess server(Env("VANTAGE_SESSION_SERVER"), SessionArgs({"--session-store", "sqlite:" + path}),
                       TheWorld().dir, "corrupt");
  auto c = SessionClient::Connect(server.address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server.log();
  const std::string log = server.log();
  EXPECT_NE(log.find("the session store '" + path + "' is unusable"), std::string::npos) << log;
  const std::string id = NewSession(v1::VIEW_POLICY_STATIC, c.get());
  EXPECT_EQ(Belief(id, c.get()).observations(), 0);
}

// 8 clients drive one session at once; the calls are applied one at a time,
// each changing call with the next version. Replaying the accepted changing
// calls in version order on a fresh session gives the same belief.
TEST_F(SessionServers, EightClientsOnOneSessionAreSerialisedAndReplayExactly) {
  ASSERT_TRUE(client_->WaitForServing(seconds(300)).ok()) << session_->log();
  std::vector<v1::ObserveRequest> views;
  for (int i = 0; i < 4; ++i)
    views.push_back(Observation("", CameraLookingAt(Vec3(0, 0, 0.1), 0.9, kPi + 0.4 + 0.5 * i, 0.7), 700 + i));
  const std::string id = NewSession(v1::VIEW_POLICY_GREEDY_MI);
  struct Call {
    std::uint64_t version;
    int view;  // −1 = NextBestView
    std::string answer;
  };
  std::mutex mutex;
  std::vector<Call> calls;
  std::map<std::string, int> errors;
  std::atomic<int> reads{0};
  {  // the first look, before the clients start (NextBestView needs one)
    v1::ObserveRequest r = views[0];
    r.set_session_id(id);
    v1::ObserveResponse res;
    ASSERT_TRUE(client_->Observe(r, &res, seconds(60)).ok());
    calls.push_back({res.session_version(), 0, ""});
  }
  const auto end = std::chrono::steady_clock::now() + seconds(20);
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t)
    threads.emplace_back([&, t] {
      auto c = SessionClient::Connect(session_->address());
      RandomEngine rng = MakeEngine(t);
      while (std::chrono::steady_clock::now() < end) {
        const int op = std::uniform_int_distribution<int>(0, 9)(rng);
        grpc::Status st;
        if (op < 4) {
          const int v = op;
          v1::ObserveRequest r = views[v];
          r.set_session_id(id);
          v1::ObserveResponse res;
          st = c->Observe(r, &res, seconds(60));
          if (st.ok()) {
            std::lock_guard lock(mutex);
            calls.push_back({res.session_version(), v, ""});
          }
        } else if (op < 7) {
          v1::NextBestViewResponse res;
          st = c->NextBestView(id, &res, seconds(10));
          res.clear_total_ms();
          if (st.ok()) {
            std::lock_guard lock(mutex);
            calls.push_back({res.session_version(), -1, res.SerializeAsString()});
          }
        } else {
          v1::GetBeliefResponse res;
          st = c->GetBelief(id, &res, 0, seconds(10));
          if (st.ok()) ++reads;
        }
        if (!st.ok()) {
          std::lock_guard lock(mutex);
          ++errors[GrpcCodeName(st.error_code())];
        }
      }
    });
  for (auto& th : threads) th.join();
  for (const auto& [code, n] : errors) ADD_FAILURE() << n << " calls failed with " << code;
  // Within one version, the call that changed the session came first (an Observe always changes it).
  std::stable_sort(calls.begin(), calls.end(), [](const Call& a, const Call& b) {
    return a.version != b.version ? a.version < b.version : (a.view >= 0) > (b.view >= 0);
  });
  int observes = 0;
  for (const Call& call : calls) observes += call.view >= 0;
  std::printf("8 clients, 20 s: %zu changing calls accepted (%d Observe), %d reads, final version %llu\n",
              calls.size(), observes, reads.load(), static_cast<unsigned long long>(calls.back().version));
  ASSERT_GT(observes, 10);
  // Replayed one version at a time. Within a version the NextBestView calls
  // are compared as a set: one of them may have changed the session (an
  // EXPLORE step) and the others not, and the order in which their answers
  // reached this test says nothing about the order the server served them.
  const std::string replay = NewSession(v1::VIEW_POLICY_GREEDY_MI);
  for (std::size_t i = 0; i < calls.size();) {
    std::size_t j = i;
    while (j < calls.size() && calls[j].version == calls[i].version) ++j;
    std::vector<std::string> expected, got;
    for (std::size_t k = i; k < j; ++k) {
      if (calls[k].view < 0) {
        expected.push_back(calls[k].answer);
        continue;
      }
      v1::ObserveRequest r = views[calls[k].view];
      r.set_session_id(replay);
      v1::ObserveResponse res;
      ASSERT_TRUE(client_->Observe(r, &res, seconds(60)).ok());
      EXPECT_EQ(res.session_version(), calls[k].version);
    }
    for (std::size_t n = 0; n < expected.size(); ++n) {
      v1::NextBestViewResponse res;
      ASSERT_TRUE(client_->NextBestView(replay, &res, seconds(10)).ok());
      res.clear_total_ms();
      got.push_back(res.SerializeAsString());
    }
    std::sort(expected.begin(), expected.end());
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, expected) << "version " << calls[i].version;
    i = j;
  }
  v1::GetBeliefResponse a = Belief(id), b = Belief(replay);
  EXPECT_EQ(a.session_version(), b.session_version());
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a, b)) << a.DebugString() << "\nvs\n"
                                                                        << b.DebugString();
  EXPECT_TRUE(client_->CloseSession(id, seconds(5)).ok());
  EXPECT_TRUE(client_->CloseSession(replay, seconds(5)).ok());
}

// The session server follows its recognition server's health: NOT_SERVING
// (for vantage.v1.SessionService) while it is down, SERVING again by itself.
TEST_F(SessionServers, FollowsTheRecognitionServerDownAndBackUp) {
  World& w = TheWorld();
  const std::vector<std::string> rec_args = {"--models",    w.dir + "/models", "--viewpoints", std::to_string(kViewpoints),
                                             "--cache-dir", cache_dir_,        "--threads",    "2"};
  auto rec = std::make_unique<ServerProcess>(Env("VANTAGE_RECOGNITION_SERVER"), rec_args, w.dir, "recognition-2");
  ASSERT_TRUE(RecognitionClient::Connect(rec->address())->WaitForServing(seconds(120)).ok()) << rec->log();
  std::vector<std::string> args = SessionArgs({"--recognition-check-s", "0.2"}, "health");
  args[std::find(args.begin(), args.end(), "--recognition") - args.begin() + 1] = rec->address();
  ServerProcess server(Env("VANTAGE_SESSION_SERVER"), args, w.dir, "health");
  auto c = SessionClient::Connect(server.address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server.log();
  const std::string id = NewSession(v1::VIEW_POLICY_STATIC, c.get());
  auto serving_within = [&](bool want, std::chrono::seconds limit) {
    const auto end = std::chrono::steady_clock::now() + limit;
    bool serving = !want;
    while (std::chrono::steady_clock::now() < end) {
      const grpc::Status st = c->IsServing(&serving);  // UNAVAILABLE "health: NOT_SERVING" when it answered so
      const bool answered = st.ok() || st.error_message().rfind("health: ", 0) == 0;
      if (answered && serving == want) return true;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return false;
  };
  const int port = rec->port();
  EXPECT_EQ(rec->Stop(seconds(15)), 0);
  EXPECT_TRUE(serving_within(false, seconds(30))) << server.log();
  v1::ObserveResponse observed;
  const grpc::Status down = c->Observe(Observation(id, w.X_WC0, 9), &observed, seconds(30));
  EXPECT_EQ(down.error_code(), C::UNAVAILABLE) << Describe(down);
  EXPECT_NE(down.error_message().find("recognition server"), std::string::npos) << down.error_message();
  EXPECT_EQ(Belief(id, c.get()).observations(), 0);  // the session is untouched and still readable
  std::vector<std::string> again = rec_args;
  again.insert(again.end(), {"--listen", "127.0.0.1:" + std::to_string(port)});
  rec = std::make_unique<ServerProcess>(Env("VANTAGE_RECOGNITION_SERVER"), again, w.dir, "recognition-2-again");
  EXPECT_TRUE(serving_within(true, seconds(60))) << server.log();
  const grpc::Status up = c->Observe(Observation(id, w.X_WC0, 9), &observed, seconds(60));
  EXPECT_TRUE(up.ok()) << Describe(up);
  EXPECT_NE(server.log().find("answers again"), std::string::npos) << server.log();
}

// --- Interactive sessions ----------------------------------------------------

// The handlebottle hidden behind a vase, the camera fixed; the others as the
// scene model the client knows.
struct PushWorld {
  Scene truth;
  int target = 0;
  Pose3 X_WC;
};

const PushWorld& ThePushWorld() {
  static const PushWorld* w = [] {
    auto* p = new PushWorld;
    p->truth.table.length_m = 1.0;
    p->truth.table.width_m = 0.8;
    p->truth.objects.push_back({"handlebottle", MakePose(Mat3::Identity(), Vec3(0, 0, 0)), ObjectRole::kTarget});
    p->truth.objects.push_back({"vases", MakePose(Mat3::Identity(), Vec3(0.17, 0.02, 0)), ObjectRole::kOccluder});
    p->truth.objects.push_back({"bottles", MakePose(Mat3::Identity(), Vec3(-0.05, 0.22, 0)), ObjectRole::kClutter});
    p->X_WC = LookAt(Vec3(0.95, 0.05, 0.40), Vec3(0, 0, 0.1));
    return p;
  }();
  return *w;
}

v1::SceneModel SceneModelOf(const Scene& s) {
  v1::SceneModel m;
  for (size_t i = 1; i < s.objects.size(); ++i) {
    auto* o = m.add_objects();
    o->set_model(s.objects[i].model);
    SetPoseProto(s.objects[i].X_WO, o->mutable_x_wo());
  }
  m.set_table_length_m(s.table.length_m);
  m.set_table_width_m(s.table.width_m);
  return m;
}

v1::CreateSessionRequest InteractiveRequest(std::uint64_t seed = 5) {
  v1::CreateSessionRequest r;
  r.set_mode(v1::SESSION_MODE_INTERACTIVE);
  r.set_seed(seed);
  auto* in = r.mutable_interactive();
  in->set_target_model("handlebottle");
  *in->mutable_scene_model() = SceneModelOf(ThePushWorld().truth);
  in->set_particles(100);
  in->set_candidates(8);
  return r;
}

v1::ObserveRequest PushView(const std::string& id, const Scene& scene, const v1::Push* executed) {
  World& w = TheWorld();
  auto renderer = std::move(SceneRenderer::Create(scene, w.objects)).value();
  auto out = renderer->Render(w.camera, ThePushWorld().X_WC, {});
  std::vector<std::uint16_t> mm(out->depth.depth_m.size());
  for (size_t i = 0; i < mm.size(); ++i) mm[i] = static_cast<std::uint16_t>(std::lround(out->depth.depth_m[i] * 1000));
  v1::ObserveRequest r;
  r.set_session_id(id);
  *r.mutable_depth_image() = client::MakeDepthImageMm(mm, Intrinsics(w.camera));
  *r.mutable_depth_image()->mutable_x_wc() = ToProto(ThePushWorld().X_WC);
  if (executed) {
    *r.mutable_executed_push() = *executed;
    *r.mutable_scene_model() = SceneModelOf(scene);
  }
  return r;
}

// Executes a push on the truth (the real shapes) and returns the scene after it.
Scene Execute(const Scene& scene, const v1::Push& p) {
  RolloutOptions o;
  o.physics.single_hull = false;
  auto world = std::move(RolloutWorld::Create(scene, 0, TheWorld().objects, o)).value();
  PushAction a;
  a.contact_W = Vec3(p.contact_w_m().x(), p.contact_w_m().y(), p.contact_w_m().z());
  a.direction_W = Vec3(p.direction_w().x(), p.direction_w().y(), p.direction_w().z());
  a.force_n = p.force_n();
  a.duration_s = p.duration_s();
  auto r = world->Run(scene.objects[0].X_WO, a);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  Scene after = scene;
  for (size_t i = 0; i < after.objects.size(); ++i) after.objects[i].X_WO = r->X_WO_objects_after[i];
  return after;
}

// A push episode: Observe, then NextBestPush → execute → Observe, `pushes`
// times; kill -9 after push `kill_after` (−1: never) and restart.
std::vector<std::string> PushEpisode(std::unique_ptr<ServerProcess>& server, const std::vector<std::string>& args,
                                     const std::string& name, int pushes, int kill_after, v1::GetBeliefResponse* last) {
  auto c = SessionClient::Connect(server->address());
  EXPECT_TRUE(c->WaitForServing(seconds(120)).ok()) << server->log();
  v1::CreateSessionResponse created;
  grpc::Status st = c->CreateSession(InteractiveRequest(), &created, seconds(60));
  EXPECT_TRUE(st.ok()) << Describe(st);
  EXPECT_EQ(created.rollout_world(), "scene model");
  const std::string id = created.session_id();
  Scene scene = ThePushWorld().truth;
  v1::ObserveResponse observed;
  st = c->Observe(PushView(id, scene, nullptr), &observed, seconds(60));
  EXPECT_TRUE(st.ok()) << Describe(st);
  std::vector<std::string> chosen;
  for (int k = 0; k < pushes; ++k) {
    v1::NextBestPushResponse next;
    st = c->NextBestPush(id, &next, seconds(60));
    if (!st.ok()) {
      ADD_FAILURE() << "push " << k << ": " << Describe(st) << "\n" << server->log();
      break;
    }
    EXPECT_FALSE(next.partial());
    EXPECT_EQ(next.evaluated(), 8u);
    EXPECT_EQ(next.ranked_size(), 8);
    chosen.push_back(next.push().SerializeAsString());
    scene = Execute(scene, next.push());
    if (k == kill_after) {
      EXPECT_EQ(server->Kill(), 128 + SIGKILL);
      server = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, name + "-again");
      c = SessionClient::Connect(server->address());
      EXPECT_TRUE(c->WaitForServing(seconds(120)).ok()) << server->log();
    }
    v1::ObserveResponse after;
    const v1::Push executed = next.push();
    st = c->Observe(PushView(id, scene, &executed), &after, seconds(60));
    EXPECT_TRUE(st.ok()) << Describe(st);
    EXPECT_EQ(after.target().pushes(), static_cast<std::uint32_t>(k + 1));
  }
  if (last) {
    EXPECT_TRUE(c->GetBelief(id, last, 0, seconds(10)).ok());
  }
  return chosen;
}

TEST_F(SessionServers, AnInteractiveEpisodeSurvivesAKillAndChoosesTheSamePushes) {
  const auto plain_args = SessionArgs({}, "push-none");
  auto plain = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), plain_args, TheWorld().dir, "push-none");
  v1::GetBeliefResponse reference_belief;
  const auto reference = PushEpisode(plain, plain_args, "push-none", 3, -1, &reference_belief);
  ASSERT_EQ(reference.size(), 3u);
  const v1::TargetBelief& t = reference_belief.target();
  EXPECT_EQ(t.particles(), 100u);
  EXPECT_EQ(t.pushes(), 3u);
  EXPECT_EQ(t.covariance_size(), 36);
  EXPECT_GT(t.samples_size(), 0);
  const auto& p = t.mean_x_wo().translation_m();
  std::printf("after 3 pushes: mean (%.3f, %.3f, %.3f) m, sd %.3f m / %.1f deg, ESS %.1f\n", p.x(), p.y(), p.z(),
              t.position_sd_m(), t.rotation_sd_rad() * 180 / kPi, t.effective_sample_size());
  const auto args = SessionArgs({}, "push-kill");
  auto server = std::make_unique<ServerProcess>(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, "push-kill");
  v1::GetBeliefResponse belief;
  const auto chosen = PushEpisode(server, args, "push-kill", 3, 0, &belief);
  EXPECT_EQ(chosen, reference);
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(belief.target(), reference_belief.target()))
      << belief.target().DebugString() << "\nvs\n" << reference_belief.target().DebugString();
}

TEST_F(SessionServers, BadInteractiveRequestsNameTheFieldAndChangeNothing) {
  const auto args = SessionArgs({}, "push-bad");
  ServerProcess server(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, "push-bad");
  auto c = SessionClient::Connect(server.address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server.log();
  auto create = [&](std::function<void(v1::CreateSessionRequest&)> change) {
    v1::CreateSessionRequest r = InteractiveRequest();
    change(r);
    v1::CreateSessionResponse res;
    return c->CreateSession(r, &res, seconds(30));
  };
  std::vector<BadCase> bad = {
      {"no target", C::INVALID_ARGUMENT, "interactive.target_model",
       [&] { return create([](auto& r) { r.mutable_interactive()->clear_target_model(); }); }},
      {"unknown target", C::NOT_FOUND, "interactive.target_model",
       [&] { return create([](auto& r) { r.mutable_interactive()->set_target_model("anvil"); }); }},
      {"too many particles", C::RESOURCE_EXHAUSTED, "interactive.particles",
       [&] { return create([](auto& r) { r.mutable_interactive()->set_particles(100000); }); }},
      {"too many candidates", C::RESOURCE_EXHAUSTED, "interactive.candidates",
       [&] { return create([](auto& r) { r.mutable_interactive()->set_candidates(100000); }); }},
      {"NaN pose in the scene model", C::INVALID_ARGUMENT, "scene_model.objects[0].X_WO",
       [&] {
         return create([](auto& r) {
           r.mutable_interactive()->mutable_scene_model()->mutable_objects(0)->mutable_x_wo()->mutable_translation_m()->set_x(NAN);
         });
       }},
      {"negative force", C::INVALID_ARGUMENT, "interactive.pusher.force_n",
       [&] { return create([](auto& r) { r.mutable_interactive()->mutable_pusher()->set_force_n(-1); }); }},
  };
  CheckBadCases(bad, [](const std::string&) {});
  v1::CreateSessionResponse created;
  ASSERT_TRUE(c->CreateSession(InteractiveRequest(), &created, seconds(30)).ok());
  const std::string id = created.session_id();
  v1::NextBestPushResponse next;
  EXPECT_EQ(c->NextBestPush(id, &next, seconds(10)).error_code(), C::FAILED_PRECONDITION);  // no view yet
  v1::ObserveResponse observed;
  ASSERT_TRUE(c->Observe(PushView(id, ThePushWorld().truth, nullptr), &observed, seconds(60)).ok());
  const v1::GetBeliefResponse before = Belief(id, c.get());
  auto observe = [&](std::function<void(v1::ObserveRequest&)> change) {
    v1::ObserveRequest r = PushView(id, ThePushWorld().truth, nullptr);
    change(r);
    v1::ObserveResponse res;
    return c->Observe(r, &res, seconds(30));
  };
  std::vector<BadCase> bad_observe = {
      {"zero push direction", C::INVALID_ARGUMENT, "executed_push.direction_W",
       [&] {
         return observe([](auto& r) {
           r.mutable_executed_push()->mutable_contact_w_m()->set_x(0.1);
           r.mutable_executed_push()->set_force_n(5);
           r.mutable_executed_push()->set_duration_s(0.5);
         });
       }},
      {"NaN camera pose", C::INVALID_ARGUMENT, "depth_image.X_WC",
       [&] { return observe([](auto& r) { r.mutable_depth_image()->mutable_x_wc()->mutable_translation_m()->set_y(NAN); }); }},
      {"depth of the wrong size", C::INVALID_ARGUMENT, "depth_image",
       [&] { return observe([](auto& r) { r.mutable_depth_image()->mutable_depth_mm_u16()->resize(100); }); }},
  };
  CheckBadCases(bad_observe, [&](const std::string& name) {
    const v1::GetBeliefResponse after = Belief(id, c.get());
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(before, after)) << name;
  });
  // The modes keep to their RPCs.
  v1::NextBestViewResponse view;
  EXPECT_EQ(c->NextBestView(id, &view, seconds(5)).error_code(), C::FAILED_PRECONDITION);
  const std::string active = NewSession(v1::VIEW_POLICY_STATIC, c.get());
  EXPECT_EQ(c->NextBestPush(active, &next, seconds(5)).error_code(), C::FAILED_PRECONDITION);
  // A deadline too short for the rollouts gives the best so far, or DEADLINE_EXCEEDED; never a wrong answer.
  v1::NextBestPushResponse quick;
  const grpc::Status st = c->NextBestPush(id, &quick, milliseconds(40));
  if (st.ok()) {
    EXPECT_TRUE(quick.partial() || quick.evaluated() == 8u);
  } else {
    EXPECT_EQ(st.error_code(), C::DEADLINE_EXCEEDED) << Describe(st);
  }
}

// The cached policy files of the handlebottle × 6 yaws model (42 · 7 + 1 states).
std::vector<std::filesystem::path> CachedPolicies(const std::string& dir, const std::string& vector_length = "") {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".policy") continue;
    std::ifstream f(e.path());
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (vector_length.empty() || text.find("vectorLength=\"" + vector_length + "\"") != std::string::npos)
      out.push_back(e.path());
  }
  return out;
}

TEST_F(SessionServers, APolicyFileFromAnotherSolverIsCheckedAndUsed) {
  ASSERT_TRUE(client_->WaitForServing(seconds(300)).ok()) << session_->log();
  // Without --policy-dir a session may not name one.
  v1::CreateSessionRequest named = ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC);
  named.set_pomdp_policy("good.policy");
  v1::CreateSessionResponse created;
  grpc::Status st = client_->CreateSession(named, &created, seconds(30));
  EXPECT_EQ(st.error_code(), C::FAILED_PRECONDITION) << Describe(st);
  EXPECT_NE(st.error_message().find("--policy-dir"), std::string::npos) << st.error_message();

  // A policy of this model (the server's own solve, as SARSOP would write it) and a wrong one.
  ASSERT_TRUE(client_->CreateSession(ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC), &created, seconds(120)).ok());
  const auto own = CachedPolicies(cache_dir_, "295");
  ASSERT_FALSE(own.empty()) << "no cached 295-state policy in " << cache_dir_;
  const std::string dir = TheWorld().dir + "/policies";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(own.front(), dir + "/good.policy", std::filesystem::copy_options::overwrite_existing);
  {
    std::ofstream f(dir + "/short.policy");
    f << "<Policy><AlphaVector vectorLength=\"3\" numObsValue=\"1\" numVectors=\"1\">"
         "<Vector action=\"0\" obsValue=\"0\">0 0 0</Vector></AlphaVector></Policy>";
  }
  ServerProcess server(Env("VANTAGE_SESSION_SERVER"), SessionArgs({"--policy-dir", dir}, "supplied"), TheWorld().dir,
                       "supplied");
  auto c = SessionClient::Connect(server.address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server.log();
  struct Case {
    std::string file;
    v1::ViewPolicy policy;
    grpc::StatusCode code;
    std::string says;
  };
  const std::vector<Case> cases = {
      {"short.policy", v1::VIEW_POLICY_NON_MYOPIC, C::INVALID_ARGUMENT, "vectorLength 3 does not match the model's 295"},
      {"../good.policy", v1::VIEW_POLICY_NON_MYOPIC, C::INVALID_ARGUMENT, "plain file name"},
      {"missing.policy", v1::VIEW_POLICY_NON_MYOPIC, C::NOT_FOUND, "missing.policy"},
      {"good.policy", v1::VIEW_POLICY_GREEDY_MI, C::INVALID_ARGUMENT, "pomdp_policy is for VIEW_POLICY_NON_MYOPIC"},
  };
  for (const Case& k : cases) {
    v1::CreateSessionRequest r = ActiveRequest(k.policy);
    r.set_pomdp_policy(k.file);
    st = c->CreateSession(r, &created, seconds(30));
    EXPECT_EQ(st.error_code(), k.code) << k.file << ": " << Describe(st);
    EXPECT_NE(st.error_message().find(k.says), std::string::npos) << k.file << ": " << st.error_message();
  }
  // The good one drives an episode step.
  v1::CreateSessionRequest r = ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC);
  r.set_pomdp_policy("good.policy");
  st = c->CreateSession(r, &created, seconds(30));
  ASSERT_TRUE(st.ok()) << Describe(st) << "\n" << server.log();
  EXPECT_EQ(created.solve().source(), "supplied");
  v1::ObserveResponse observed;
  ASSERT_TRUE(c->Observe(Observation(created.session_id(), TheWorld().X_WC0, 1), &observed, seconds(60)).ok());
  v1::NextBestViewResponse next;
  st = c->NextBestView(created.session_id(), &next, seconds(10));
  EXPECT_TRUE(st.ok()) << Describe(st);
}

TEST_F(SessionServers, ANonMyopicModelTooBigForTheMemoryBoundIsRefusedBeforeSolving) {
  ASSERT_TRUE(client_->WaitForServing(seconds(300)).ok()) << session_->log();
  // 73 yaws x 7 rolls = 511 orientations: 512 hypotheses, the server's limit.
  v1::CreateSessionRequest r = ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC);
  r.mutable_classes_of_interest(0)->set_yaw_bins(73);
  r.mutable_classes_of_interest(0)->set_roll_bins(7);
  v1::CreateSessionResponse created;
  const auto t0 = std::chrono::steady_clock::now();
  const grpc::Status st = client_->CreateSession(r, &created, seconds(60));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(st.error_code(), C::RESOURCE_EXHAUSTED) << Describe(st);
  EXPECT_NE(st.error_message().find("512 hypotheses x 42 viewpoints"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("over its bound of 2048 MiB"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("--pomdp-max-memory-mb"), std::string::npos) << st.error_message();
  std::printf("511 orientations refused in %.2f s: %s\n", s, st.error_message().c_str());
  // The same hypotheses with a policy that needs no solve are served.
  r.set_policy(v1::VIEW_POLICY_GREEDY_MI);
  EXPECT_TRUE(client_->CreateSession(r, &created, seconds(60)).ok());
}

TEST_F(SessionServers, ASolveWhoseClientGaveUpStopsAndIsNotCached) {
  // A budget no solve meets in seconds and no wall-time cap: only the client's deadline can stop it.
  std::vector<std::string> args = SessionArgs({"--pomdp-max-seconds", "0"}, "gave-up");
  const auto budget = std::find(args.begin(), args.end(), "--pomdp-backups");
  ASSERT_NE(budget, args.end());
  *std::next(budget) = "1000000000";
  ServerProcess server(Env("VANTAGE_SESSION_SERVER"), args, TheWorld().dir, "gave-up");
  auto c = SessionClient::Connect(server.address());
  ASSERT_TRUE(c->WaitForServing(seconds(120)).ok()) << server.log();
  const std::size_t cached_before = CachedPolicies(cache_dir_).size();
  v1::CreateSessionResponse created;
  const grpc::Status st = c->CreateSession(ActiveRequest(v1::VIEW_POLICY_NON_MYOPIC), &created, seconds(3));
  EXPECT_EQ(st.error_code(), C::DEADLINE_EXCEEDED) << Describe(st);
  // The server notices at its next trial and says so.
  const auto t0 = std::chrono::steady_clock::now();
  while (server.log().find("while the NON_MYOPIC policy was solved") == std::string::npos &&
         std::chrono::steady_clock::now() - t0 < seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_NE(server.log().find("while the NON_MYOPIC policy was solved"), std::string::npos) << server.log();
  EXPECT_EQ(CachedPolicies(cache_dir_).size(), cached_before);
  // And it serves on.
  EXPECT_TRUE(c->CreateSession(ActiveRequest(v1::VIEW_POLICY_GREEDY_MI), &created, seconds(30)).ok());
}

TEST_F(SessionServers, StopsOnSigterm) {
  auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(session_->Stop(seconds(15)), 0) << session_->log();
  EXPECT_NE(session_->log().find("stopped"), std::string::npos);
  std::printf("session server stopped in %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(recognition_->Stop(seconds(15)), 0) << recognition_->log();
  std::printf("recognition server stopped in %.2f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

}  // namespace
}  // namespace vantage
