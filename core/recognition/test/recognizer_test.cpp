// The whole static pipeline on a small database and rendered scenes.
#include "core/recognition/recognizer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "core/mesh/mesh_io.h"
#include "core/render/noise.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

namespace vantage {
namespace {

const std::vector<std::string> kModels = {"watercan", "handlebottle", "gastank", "cups"};

const ObjectDatabase& SmallObjects() {
  static const ObjectDatabase db = [] {
    ObjectDatabase d;
    for (const auto& n : kModels) EXPECT_TRUE(d.Add(*ObjectDatabase::Builtin().Find(n)).ok());
    return d;
  }();
  return db;
}

std::shared_ptr<const RecognitionDatabase> SmallDatabase() {
  static std::shared_ptr<const RecognitionDatabase> db = [] {
    RecognitionDatabaseOptions o;
    o.templates.num_viewpoints = 32;
    auto built = RecognitionDatabase::Build(SmallObjects(), o);
    EXPECT_TRUE(built.ok()) << built.status().ToString();
    return std::make_shared<const RecognitionDatabase>(std::move(built).value());
  }();
  return db;
}

std::string TempFile(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("vantage_" + std::to_string(getpid()) + "_" + name)).string();
}

TEST(RecognitionDatabase, BuildsTemplatesForEveryModelAndView) {
  const auto db = SmallDatabase();
  ASSERT_EQ(db->models().size(), kModels.size());
  EXPECT_EQ(db->templates().size(), kModels.size() * 32);
  EXPECT_EQ(db->tree().num_templates(), static_cast<int>(db->templates().size()));
  for (const auto& t : db->templates()) {
    EXPECT_GT(t.features.size(), 5) << db->models()[t.model_index].name << " view " << t.view_index;
    // The template camera is 1 m from the model's centre and looks at it.
    const Vec3 centre = TemplateCentre(*SmallObjects().Find(db->models()[t.model_index].name));
    EXPECT_NEAR((t.X_OT.translation() - centre).norm(), 1.0, 1e-6);
  }
}

TEST(RecognitionDatabase, SaveLoadGivesIdenticalRankings) {
  const auto db = SmallDatabase();
  const std::string path = TempFile("db.bin");
  ASSERT_TRUE(db->Save(path).ok());
  auto loaded = RecognitionDatabase::Load(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ASSERT_EQ(loaded->templates().size(), db->templates().size());
  ASSERT_EQ(loaded->models().size(), db->models().size());
  for (size_t m = 0; m < db->models().size(); ++m) {
    const ModelSymmetry &a = db->models()[m].symmetry, &b = loaded->models()[m].symmetry;
    EXPECT_EQ(a.Describe(), b.Describe());
    EXPECT_EQ(a.rotations.size(), b.rotations.size());
    EXPECT_TRUE(a.centre_O.isApprox(b.centre_O));
  }
  // The gastank has its 180° flip, found from the mesh.
  EXPECT_FALSE(db->models()[db->ModelIndex("gastank")].symmetry.none());
  for (int i : {0, 17, 40, 100}) {
    const auto& q = db->templates()[i].features.descriptors;
    auto a = db->tree().Query(q, 10);
    auto b = loaded->tree().Query(q, 10);
    ASSERT_TRUE(a.ok() && b.ok());
    ASSERT_EQ(a->size(), b->size());
    for (size_t k = 0; k < a->size(); ++k) {
      EXPECT_EQ((*a)[k].template_index, (*b)[k].template_index);
      EXPECT_EQ((*a)[k].score, (*b)[k].score);
    }
  }
  // A truncated copy and a file of the wrong kind are DATA_LOSS.
  {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(TempFile("cut.bin"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    std::ofstream(TempFile("junk.bin")) << "hello";
  }
  EXPECT_EQ(RecognitionDatabase::Load(TempFile("cut.bin")).status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(RecognitionDatabase::Load(TempFile("junk.bin")).status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(RecognitionDatabase::Load(TempFile("none.bin")).status().code(), StatusCode::kNotFound);
  for (const char* f : {"db.bin", "cut.bin", "junk.bin"}) std::filesystem::remove(TempFile(f));
}

TEST(RecognitionDatabase, QuantisedDescriptorsAreWithinHalfAStepAndLoadAsTrained) {
  ObjectDatabase one;
  ASSERT_TRUE(one.Add(*ObjectDatabase::Builtin().Find("watercan")).ok());
  RecognitionDatabaseOptions o;
  o.templates.num_viewpoints = 6;
  auto plain = RecognitionDatabase::Build(one, o);
  o.quantize_descriptors = true;
  auto quantised = RecognitionDatabase::Build(one, o);
  ASSERT_TRUE(plain.ok() && quantised.ok());
  ASSERT_EQ(plain->templates().size(), quantised->templates().size());
  for (size_t i = 0; i < plain->templates().size(); ++i) {
    const Eigen::MatrixXf& a = plain->templates()[i].features.descriptors;
    const Eigen::MatrixXf& b = quantised->templates()[i].features.descriptors;
    ASSERT_EQ(a.rows(), b.rows());
    for (Eigen::Index r = 0; r < a.rows(); ++r) {
      const float half_step = (a.row(r).maxCoeff() - a.row(r).minCoeff()) / 510.0f;
      EXPECT_LE((a.row(r) - b.row(r)).cwiseAbs().maxCoeff(), half_step * 1.001f + 1e-7f) << "template " << i;
    }
  }
  const std::string p_plain = TempFile("plain.vdb"), p_quantised = TempFile("quantised.vdb");
  ASSERT_TRUE(plain->Save(p_plain).ok() && quantised->Save(p_quantised).ok());
  EXPECT_LT(std::filesystem::file_size(p_quantised), 0.4 * std::filesystem::file_size(p_plain));
  auto loaded = RecognitionDatabase::Load(p_quantised);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  for (size_t i = 0; i < quantised->templates().size(); ++i)
    EXPECT_EQ(loaded->templates()[i].features.descriptors, quantised->templates()[i].features.descriptors);
  std::filesystem::remove(p_plain);
  std::filesystem::remove(p_quantised);
}

TEST(Recognizer, ClassifiesEveryModelFromANewViewpoint) {
  auto rec = Recognizer::Create(SmallDatabase(), SmallObjects());
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  Renderer r;
  for (size_t m = 0; m < kModels.size(); ++m) {
    const int mesh = *r.AddMesh(SmallObjects().Find(kModels[m])->mesh);
    auto scene = r.CreateScene();
    ASSERT_TRUE(scene->AddInstance(mesh, Pose3::Identity(), 1).ok());
    scene->Commit();
    // A viewpoint between the template viewpoints.
    const Vec3 centre = SmallObjects().Find(kModels[m])->mesh.Bounds().center_m();
    auto out = scene->Render(PinholeCamera(), LookAt(centre + Vec3(-0.62, -0.55, 0.55), centre));
    ASSERT_TRUE(out.ok());
    std::vector<Eigen::Vector3f> pts;
    for (const auto& p : DepthToCloud(out->depth, PinholeCamera()).points_C)
      if (std::isfinite(p.z())) pts.push_back(p);
    auto ranking = (*rec)->Classify(pts, 3);
    ASSERT_TRUE(ranking.ok());
    ASSERT_FALSE(ranking->ranking.empty());
    EXPECT_EQ(ranking->ranking.front().model_index, static_cast<int>(m)) << kModels[m];
    EXPECT_LT(ranking->range_noise_m, RangeDenoiseOptions{}.trigger_sigma_m) << kModels[m];  // noise-free
  }
}

TEST(Recognizer, ClassifiesThroughACentimetreOfRangeNoise) {
  // σ = 1 cm along the ray (Fig. 4.5): the noise is measured and smoothed
  // along the rays before the object is described.
  auto rec = Recognizer::Create(SmallDatabase(), SmallObjects());
  ASSERT_TRUE(rec.ok()) << rec.status().ToString();
  Renderer r;
  NoiseOptions noise;
  noise.kind = NoiseKind::kGaussianRay;
  noise.sigma_m = 0.01;
  for (size_t m = 0; m < kModels.size(); ++m) {
    const int mesh = *r.AddMesh(SmallObjects().Find(kModels[m])->mesh);
    auto scene = r.CreateScene();
    ASSERT_TRUE(scene->AddInstance(mesh, Pose3::Identity(), 1).ok());
    scene->Commit();
    const Vec3 centre = SmallObjects().Find(kModels[m])->mesh.Bounds().center_m();
    auto out = scene->Render(PinholeCamera(), LookAt(centre + Vec3(0.55, -0.62, 0.55), centre));
    ASSERT_TRUE(out.ok());
    ASSERT_TRUE(ApplyDepthNoise(*out, PinholeCamera(), noise, 40 + m).ok());
    std::vector<Eigen::Vector3f> pts;
    for (const auto& p : DepthToCloud(out->depth, PinholeCamera()).points_C)
      if (std::isfinite(p.z())) pts.push_back(p);
    auto ranking = (*rec)->Classify(pts, 3);
    ASSERT_TRUE(ranking.ok());
    EXPECT_NEAR(ranking->range_noise_m, 0.01, 0.0015) << kModels[m];
    ASSERT_FALSE(ranking->ranking.empty());
    EXPECT_EQ(ranking->ranking.front().model_index, static_cast<int>(m)) << kModels[m];
  }
}

TEST(Recognizer, FindsTheTargetOnATableWithItsPose) {
  auto rec = Recognizer::Create(SmallDatabase(), SmallObjects());
  ASSERT_TRUE(rec.ok());
  int found = 0;
  const int trials = 4;
  for (int trial = 0; trial < trials; ++trial) {
    SceneGeneratorOptions so;
    so.seed = 100 + trial;
    so.num_objects = 2;
    so.candidates = {"cups", "gastank"};
    so.target = TargetPlacement{"watercan", 0, 0, 0.8 * trial, false};
    auto scene = GenerateScene(SmallObjects(), so);
    ASSERT_TRUE(scene.ok()) << scene.status().ToString();
    auto sr = SceneRenderer::Create(*scene, SmallObjects());
    ASSERT_TRUE(sr.ok());
    const PinholeCamera cam;
    const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.1), 1.0, M_PI + 0.3, 0.6);
    auto out = (*sr)->Render(cam, X_WC);
    ASSERT_TRUE(out.ok());
    auto result = (*rec)->Recognize(out->depth, cam);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_TRUE(result->table_found);
    const Pose3 X_CO_true = X_WC.inverse() * scene->objects[scene->TargetIndex()].X_WO;
    for (const Detection& d : result->detections) {
      if (d.model != "watercan") continue;
      const double dt = (d.X_CO.translation() - X_CO_true.translation()).norm();
      const double dr = RotationAngle(d.X_CO.linear(), X_CO_true.linear());
      if (dt < 0.02 && dr < 10 * M_PI / 180) ++found;
    }
  }
  EXPECT_GE(found, trials - 1) << "the watercan's pose was recovered in " << found << " of " << trials << " scenes";
}

TEST(Recognizer, PosesOfAnImportedModelAreInItsFilesFrame) {
  // The watercan written to files that move and turn it. Whatever frame a
  // file uses, the pose reported in it (X_CM) is the true pose of the object
  // moved and turned by the same transform: X_CM = X_CO_true · T⁻¹. The
  // pipeline itself misses some views of the watercan (from behind, azimuths
  // 2.4-4 rad here, it often takes a flipped pose), so each file is tried from
  // three views on its spout side and must be found in two.
  const ObjectModel& can = *ObjectDatabase::Builtin().Find("watercan");
  const std::vector<std::pair<std::string, Pose3>> files = {
      {"moved", MakePose(Mat3::Identity(), Vec3(0.12, -0.3, 0.05))},
      {"turned", MakePose(Mat3(Eigen::AngleAxisd(0.9, Vec3::UnitZ())), Vec3(-0.4, 0.25, -0.1))}};
  SceneGeneratorOptions so;
  so.seed = 100;
  so.num_objects = 0;
  so.target = TargetPlacement{"watercan", 0, 0, 0.0, false};
  auto scene = GenerateScene(SmallObjects(), so);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto sr = SceneRenderer::Create(*scene, SmallObjects());
  ASSERT_TRUE(sr.ok());
  const PinholeCamera cam;
  const Pose3 X_WO_true = scene->objects[scene->TargetIndex()].X_WO;

  for (const auto& [name, T_FO] : files) {
    TriangleMesh in_file = can.mesh;
    in_file.Transform(T_FO);  // p_F = T · p_O
    const std::string path = TempFile(name + ".ply");
    ASSERT_TRUE(SaveMesh(in_file, path).ok());
    auto model = LoadObjectModel(path);
    std::filesystem::remove(path);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    ObjectDatabase objects;
    ASSERT_TRUE(objects.Add(*model).ok());
    RecognitionDatabaseOptions o;
    auto built = RecognitionDatabase::Build(objects, o);  // the default 48 views
    ASSERT_TRUE(built.ok()) << built.status().ToString();
    EXPECT_TRUE(built->models()[0].X_MO.isApprox(model->X_MO));
    auto rec = Recognizer::Create(std::make_shared<const RecognitionDatabase>(std::move(built).value()), objects);
    ASSERT_TRUE(rec.ok()) << rec.status().ToString();
    int found = 0;
    for (double azimuth : {0.4, 0.8, 1.6}) {
      const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.1), 1.0, azimuth, 0.6);
      auto out = (*sr)->Render(cam, X_WC);
      ASSERT_TRUE(out.ok());
      auto result = (*rec)->Recognize(out->depth, cam);
      ASSERT_TRUE(result.ok()) << result.status().ToString();
      const Pose3 X_CF_true = X_WC.inverse() * X_WO_true * T_FO.inverse();
      bool hit = false;
      for (const Detection& d : result->detections) {
        EXPECT_TRUE(d.X_CM.isApprox(d.X_CO * model->X_MO.inverse())) << name;
        hit |= (d.X_CM.translation() - X_CF_true.translation()).norm() < 0.02 &&
               RotationAngle(d.X_CM.linear(), X_CF_true.linear()) < 10 * M_PI / 180;
      }
      found += hit;
    }
    EXPECT_GE(found, 2) << name << ": the pose in the file's frame was right from " << found << " of 3 views";
  }
}

TEST(Recognizer, RejectsADepthImageThatDoesNotMatchTheCamera) {
  auto rec = Recognizer::Create(SmallDatabase(), SmallObjects());
  ASSERT_TRUE(rec.ok());
  DepthImage d;
  d.width_px = 640;
  d.height_px = 480;
  d.depth_m.assign(100, 1.0f);
  auto r = (*rec)->Recognize(d, PinholeCamera());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("does not match"), std::string::npos);
}

TEST(Recognizer, ShouldStopEndsTheCallBetweenStages) {
  // A tiny database (one model, few views) keeps this test fast.
  ObjectDatabase one;
  ASSERT_TRUE(one.Add(*ObjectDatabase::Builtin().Find("watercan")).ok());
  RecognitionDatabaseOptions o;
  o.templates.num_viewpoints = 6;
  auto built = RecognitionDatabase::Build(one, o);
  ASSERT_TRUE(built.ok()) << built.status().ToString();
  auto rec = Recognizer::Create(std::make_shared<const RecognitionDatabase>(std::move(built).value()), one);
  ASSERT_TRUE(rec.ok());
  SceneGeneratorOptions so;
  so.seed = 3;
  so.num_objects = 0;
  so.target = TargetPlacement{"watercan", 0, 0, 0.3, false};
  auto scene = GenerateScene(one, so);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  auto sr = SceneRenderer::Create(*scene, one);
  ASSERT_TRUE(sr.ok());
  const PinholeCamera cam;
  auto out = (*sr)->Render(cam, CameraLookingAt(Vec3(0, 0, 0.1), 1.0, M_PI, 0.6));
  ASSERT_TRUE(out.ok());

  // A hook that never stops changes nothing; it is asked between the stages.
  int asked = 0;
  auto plain = (*rec)->Recognize(out->depth, cam);
  auto hooked = (*rec)->Recognize(out->depth, cam, [&] { return ++asked < 0; });
  ASSERT_TRUE(plain.ok() && hooked.ok());
  ASSERT_EQ(plain->detections.size(), hooked->detections.size());
  for (size_t i = 0; i < plain->detections.size(); ++i)
    EXPECT_TRUE(plain->detections[i].X_CO.isApprox(hooked->detections[i].X_CO));
  ASSERT_FALSE(plain->clusters.empty());
  EXPECT_GE(asked, 3);  // before segmentation, before the first cluster, before its first template

  // Stopping at the first question or at a later one is CANCELLED, naming where.
  auto first = (*rec)->Recognize(out->depth, cam, [] { return true; });
  EXPECT_EQ(first.status().code(), StatusCode::kCancelled);
  EXPECT_NE(first.status().message().find("before segmentation"), std::string::npos) << first.status().message();
  int n = 0;
  auto second = (*rec)->Recognize(out->depth, cam, [&] { return ++n == 2; });
  EXPECT_EQ(second.status().code(), StatusCode::kCancelled);
  EXPECT_NE(second.status().message().find("cluster 0"), std::string::npos) << second.status().message();
  EXPECT_EQ(n, 2);  // not asked again after it said stop
  int m = 0;
  auto last = (*rec)->Recognize(out->depth, cam, [&] { return ++m == asked; });
  EXPECT_EQ(last.status().code(), StatusCode::kCancelled);
  EXPECT_STREQ(StatusCodeName(StatusCode::kCancelled), "CANCELLED");
  EXPECT_STREQ(StatusCodeName(StatusCode::kDeadlineExceeded), "DEADLINE_EXCEEDED");
}

TEST(Recognizer, CreateNeedsTheMeshesOfTheDatabase) {
  ObjectDatabase other;
  ASSERT_TRUE(other.Add(*ObjectDatabase::Builtin().Find("pan")).ok());
  EXPECT_EQ(Recognizer::Create(SmallDatabase(), other).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace vantage
