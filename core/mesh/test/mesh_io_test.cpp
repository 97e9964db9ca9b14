#include "core/mesh/mesh_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "core/mesh/primitives.h"

namespace vantage {
namespace {
namespace fs = std::filesystem;

class MeshIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("vantage_mesh_io_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(MeshIoTest, EveryWrittenFormatReadsBackClosedWithTheSameVolume) {
  const TriangleMesh cup = mesh::Revolve({{0, 0}, {0.04, 0}, {0.04, 0.1}, {0.035, 0.1}, {0.035, 0.005}, {0, 0.005}}, 32);
  ASSERT_TRUE(cup.IsClosed());
  for (const char* ext : {".ply", ".obj", ".stl"}) {
    const std::string p = Path(std::string("cup") + ext);
    ASSERT_TRUE(SaveMesh(cup, p).ok()) << ext;
    auto back = LoadMesh(p);
    ASSERT_TRUE(back.ok()) << ext << ": " << back.status().ToString();
    EXPECT_EQ(back->triangles.size(), cup.triangles.size()) << ext;
    EXPECT_TRUE(back->IsClosed()) << ext;
    EXPECT_NEAR(back->Volume(), cup.Volume(), 1e-6 * std::abs(cup.Volume()) + 1e-12) << ext;
  }
}

TEST_F(MeshIoTest, HandWrittenAsciiFilesImport) {
  // A unit tetrahedron in three text formats.
  std::ofstream(Path("t.obj")) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  std::ofstream(Path("t.ply")) << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                                  "property float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n"
                                  "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  std::ofstream(Path("t.stl")) << "solid t\n"
                                  "facet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 1 0 0\nendloop\nendfacet\n"
                                  "facet normal 0 -1 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 0 1\nendloop\nendfacet\n"
                                  "facet normal -1 0 0\nouter loop\nvertex 0 0 0\nvertex 0 0 1\nvertex 0 1 0\nendloop\nendfacet\n"
                                  "facet normal 1 1 1\nouter loop\nvertex 1 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\nendfacet\n"
                                  "endsolid t\n";
  for (const char* name : {"t.obj", "t.ply", "t.stl"}) {
    auto m = LoadMesh(Path(name));
    ASSERT_TRUE(m.ok()) << name << ": " << m.status().ToString();
    EXPECT_EQ(m->triangles.size(), 4u) << name;
    EXPECT_TRUE(m->IsClosed()) << name;
    EXPECT_NEAR(m->Volume(), 1.0 / 6.0, 1e-6) << name;
  }
}

TEST_F(MeshIoTest, ScaleConvertsMillimetreFiles) {
  ASSERT_TRUE(SaveMesh(mesh::Box({100, 50, 20}), Path("mm.stl")).ok());
  MeshImportOptions opt;
  opt.scale = 0.001;
  opt.place_on_ground = true;
  auto m = LoadMesh(Path("mm.stl"), opt);
  ASSERT_TRUE(m.ok());
  EXPECT_NEAR(m->Bounds().size_m().x(), 0.1, 1e-6);
  EXPECT_NEAR(m->Bounds().min_m.z(), 0.0, 1e-7);
  opt.scale = 0;
  EXPECT_EQ(LoadMesh(Path("mm.stl"), opt).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(MeshIoTest, MissingFileIsNotFoundAndNamesIt) {
  auto m = LoadMesh(Path("nope.ply"));
  EXPECT_EQ(m.status().code(), StatusCode::kNotFound);
  EXPECT_NE(m.status().message().find("nope.ply"), std::string::npos);
}

TEST_F(MeshIoTest, CorruptFileIsDataLossAndNamesIt) {
  std::ofstream(Path("bad.ply")) << "ply\nformat ascii 1.0\nelement vertex 3\nthis is not a ply header\n";
  auto m = LoadMesh(Path("bad.ply"));
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss) << m.status().ToString();
  EXPECT_NE(m.status().message().find("bad.ply"), std::string::npos);
  std::ofstream(Path("garbage.obj")) << "\x01\x02 hello\n";
  EXPECT_FALSE(LoadMesh(Path("garbage.obj")).ok());
}

TEST_F(MeshIoTest, NanVertexIsInvalidArgument) {
  std::ofstream(Path("nan.obj")) << "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  auto m = LoadMesh(Path("nan.obj"));
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument) << m.status().ToString();
  EXPECT_NE(m.status().message().find("not finite"), std::string::npos);
}

TEST_F(MeshIoTest, DirectoryBecomesADatabase) {
  ASSERT_TRUE(SaveMesh(mesh::Box({0.1, 0.1, 0.1}), Path("Cube.ply")).ok());
  ASSERT_TRUE(SaveMesh(mesh::Sphere(0.05), Path("ball.obj")).ok());
  std::ofstream(Path("readme.txt")) << "ignored";
  auto db = LoadObjectDirectory(dir_.string());
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  EXPECT_EQ(db->names(), (std::vector<std::string>{"ball", "cube"}));
  EXPECT_NEAR(db->Find("cube")->mesh.Bounds().min_m.z(), 0, 1e-7);
  EXPECT_EQ(LoadObjectDirectory(Path("none")).status().code(), StatusCode::kNotFound);
}

TEST_F(MeshIoTest, AnImportedModelRecordsItsFileFrame) {
  // A box whose file puts it off the origin and turned about +z: the model's
  // mesh is re-centred, and X_MO maps the re-centred vertices back onto the
  // file's own coordinates exactly.
  TriangleMesh box = mesh::Box({0.2, 0.1, 0.05});
  const Pose3 X_file = MakePose(Mat3(Eigen::AngleAxisd(0.7, Vec3::UnitZ())), Vec3(0.3, -0.2, 0.15));
  box.Transform(X_file);
  ASSERT_TRUE(SaveMesh(box, Path("offset.ply")).ok());
  auto model = LoadObjectModel(Path("offset.ply"));
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const Aabb b = model->mesh.Bounds();
  EXPECT_NEAR(b.center_m().x(), 0, 1e-6);
  EXPECT_NEAR(b.center_m().y(), 0, 1e-6);
  EXPECT_NEAR(b.min_m.z(), 0, 1e-6);
  EXPECT_TRUE(model->X_MO.linear().isApprox(Mat3::Identity()));  // the file's +z stays up
  auto file = LoadMesh(Path("offset.ply"));
  ASSERT_TRUE(file.ok());
  ASSERT_EQ(file->vertices_m.size(), model->mesh.vertices_m.size());
  for (size_t i = 0; i < file->vertices_m.size(); ++i) {
    const Vec3 back = model->X_MO * model->mesh.vertices_m[i].cast<double>();
    EXPECT_LT((back - file->vertices_m[i].cast<double>()).norm(), 1e-6) << "vertex " << i;
  }
  // Built-in models have no other frame.
  for (const auto& m : ObjectDatabase::Builtin().models())
    EXPECT_TRUE(m.X_MO.isApprox(Pose3::Identity())) << m.name;
}

TEST_F(MeshIoTest, SaveRejectsUnknownExtension) {
  EXPECT_EQ(SaveMesh(mesh::Box({1, 1, 1}), Path("x.xyz")).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vantage
