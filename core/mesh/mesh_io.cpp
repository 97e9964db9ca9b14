#include "core/mesh/mesh_io.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <sstream>
#include <cstdint>
#include <filesystem>
#include <fstream>

namespace vantage {
namespace fs = std::filesystem;

Status MeshImportOptions::Validate() const {
  if (!(std::isfinite(scale) && scale > 0))
    return InvalidArgument("mesh import scale must be finite and > 0 (got " + std::to_string(scale) + ")");
  return Status::Ok();
}

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool IsMeshExtension(const std::string& ext) {
  static const char* kKnown[] = {".ply", ".obj", ".stl", ".off", ".dae", ".fbx", ".gltf", ".glb", ".3ds"};
  return std::any_of(std::begin(kKnown), std::end(kKnown), [&](const char* k) { return ext == k; });
}

void AppendNode(const aiScene* scene, const aiNode* node, const aiMatrix4x4& parent, TriangleMesh& out) {
  const aiMatrix4x4 world = parent * node->mTransformation;
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    const aiMesh* m = scene->mMeshes[node->mMeshes[i]];
    const int offset = static_cast<int>(out.vertices_m.size());
    for (unsigned v = 0; v < m->mNumVertices; ++v) {
      const aiVector3D p = world * m->mVertices[v];
      out.vertices_m.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < m->mNumFaces; ++f) {
      const aiFace& face = m->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      out.triangles.emplace_back(offset + face.mIndices[0], offset + face.mIndices[1], offset + face.mIndices[2]);
    }
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) AppendNode(scene, node->mChildren[c], world, out);
}

// Merges vertices at exactly the same position (STL files store each
// triangle's corners separately; Assimp keeps them apart when their normals differ).
void WeldVertices(TriangleMesh& mesh) {
  std::map<std::array<float, 3>, int> index;
  std::vector<Eigen::Vector3f> unique;
  std::vector<int> remap(mesh.vertices_m.size());
  for (size_t i = 0; i < mesh.vertices_m.size(); ++i) {
    const auto& v = mesh.vertices_m[i];
    auto [it, fresh] = index.try_emplace({v.x(), v.y(), v.z()}, static_cast<int>(unique.size()));
    if (fresh) unique.push_back(v);
    remap[i] = it->second;
  }
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3i f(remap[t[0]], remap[t[1]], remap[t[2]]);
    if (f[0] != f[1] && f[1] != f[2] && f[0] != f[2]) tris.push_back(f);
  }
  mesh.vertices_m = std::move(unique);
  mesh.triangles = std::move(tris);
}

// Assimp 5.2 loops forever on some malformed PLY headers: check the header
// ourselves first. Every line up to end_header must be a PLY header keyword.
Status CheckPlyHeader(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string line;
  if (!std::getline(f, line) || (line != "ply" && line != "ply\r"))
    return DataLoss("mesh file '" + path + "' is not a PLY file (no 'ply' magic line)");
  for (int n = 1; n < 10000 && std::getline(f, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "end_header") return Status::Ok();
    if (key == "format" || key == "comment" || key == "obj_info" || key.empty()) continue;
    if (key == "element") {
      std::string name;
      long long count = -1;
      if (!(words >> name >> count) || count < 0)
        return DataLoss("mesh file '" + path + "': bad PLY element line " + std::to_string(n + 1) + ": '" + line + "'");
      continue;
    }
    if (key == "property") {
      std::string type, a, b, c;
      if (!(words >> type >> a) || (type == "list" && !(words >> b >> c)))
        return DataLoss("mesh file '" + path + "': bad PLY property line " + std::to_string(n + 1) + ": '" + line + "'");
      continue;
    }
    return DataLoss("mesh file '" + path + "': unexpected PLY header line " + std::to_string(n + 1) + ": '" + line + "'");
  }
  return DataLoss("mesh file '" + path + "': PLY header has no end_header");
}

}  // namespace

Result<TriangleMesh> LoadMesh(const std::string& path, const MeshImportOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return NotFound("mesh file '" + path + "' does not exist");
  if (Lower(fs::path(path).extension().string()) == ".ply") VANTAGE_RETURN_IF_ERROR(CheckPlyHeader(path));
  Assimp::Importer importer;
  // No aiProcess_ValidateDataStructure reordering tricks: keep vertex order;
  // join identical vertices so that closed files are closed meshes.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                                     aiProcess_SortByPType);
  if (!scene || !scene->mRootNode)
    return DataLoss("cannot read mesh file '" + path + "': " + importer.GetErrorString());
  TriangleMesh mesh;
  AppendNode(scene, scene->mRootNode, aiMatrix4x4(), mesh);
  if (mesh.triangles.empty()) return DataLoss("mesh file '" + path + "' contains no triangles");
  VANTAGE_RETURN_IF_ERROR(mesh.Validate("mesh file '" + path + "'"));  // before welding: NaN has no order
  WeldVertices(mesh);
  if (mesh.triangles.empty()) return DataLoss("mesh file '" + path + "' has only degenerate triangles");
  if (options.scale != 1.0) mesh.Scale(options.scale);
  if (options.place_on_ground) PlaceOnGround(mesh);
  return mesh;
}

namespace {

Status WritePly(const TriangleMesh& mesh, std::ofstream& f) {
  f << "ply\nformat binary_little_endian 1.0\ncomment vantage mesh, metres\n"
    << "element vertex " << mesh.vertices_m.size() << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "element face " << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const auto& v : mesh.vertices_m) f.write(reinterpret_cast<const char*>(v.data()), 3 * sizeof(float));
  for (const auto& t : mesh.triangles) {
    const std::uint8_t three = 3;
    f.write(reinterpret_cast<const char*>(&three), 1);
    f.write(reinterpret_cast<const char*>(t.data()), 3 * sizeof(int));
  }
  return Status::Ok();
}

Status WriteObj(const TriangleMesh& mesh, std::ofstream& f) {
  f << "# vantage mesh, metres\n";
  f.precision(9);
  for (const auto& v : mesh.vertices_m) f << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const auto& t : mesh.triangles) f << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  return Status::Ok();
}

Status WriteStl(const TriangleMesh& mesh, std::ofstream& f) {
  char header[80] = "vantage mesh, metres";
  f.write(header, sizeof header);
  const std::uint32_t n = static_cast<std::uint32_t>(mesh.triangles.size());
  f.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices_m[t[0]], b = mesh.vertices_m[t[1]], c = mesh.vertices_m[t[2]];
    const Eigen::Vector3f normal = (b - a).cross(c - a).normalized();
    f.write(reinterpret_cast<const char*>(normal.data()), 12);
    for (const auto* v : {&a, &b, &c}) f.write(reinterpret_cast<const char*>(v->data()), 12);
    const std::uint16_t attr = 0;
    f.write(reinterpret_cast<const char*>(&attr), 2);
  }
  return Status::Ok();
}

}  // namespace

Status SaveMesh(const TriangleMesh& mesh, const std::string& path) {
  VANTAGE_RETURN_IF_ERROR(mesh.Validate("mesh for '" + path + "'"));
  const std::string ext = Lower(fs::path(path).extension().string());
  if (ext != ".ply" && ext != ".obj" && ext != ".stl")
    return InvalidArgument("cannot write mesh '" + path + "': use a .ply, .obj or .stl extension");
  std::ofstream f(path, std::ios::binary);
  if (!f) return NotFound("cannot open '" + path + "' for writing");
  Status st = ext == ".ply" ? WritePly(mesh, f) : ext == ".obj" ? WriteObj(mesh, f) : WriteStl(mesh, f);
  if (st.ok() && !f.good()) return Internal("error while writing '" + path + "'");
  return st;
}

Result<ObjectModel> LoadObjectModel(const std::string& path, const MeshImportOptions& options, double density) {
  MeshImportOptions opt = options;
  opt.place_on_ground = false;  // below, keeping the move: poses are reported in the file's frame too
  VANTAGE_ASSIGN_OR_RETURN(TriangleMesh mesh, LoadMesh(path, opt));
  ObjectModel model;
  model.X_MO = PlaceOnGround(mesh).inverse();
  model.name = Lower(fs::path(path).stem().string());
  model.description = "imported from " + path;
  model.stated_size_m = mesh.Bounds().size_m();
  const double volume = std::abs(mesh.Volume());
  // Open meshes have no meaningful volume: fall back to a tenth of the box.
  const double box = model.stated_size_m.prod();
  model.mass_kg = density * ((volume > 1e-9 && volume <= box * 1.01) ? volume : 0.1 * box);
  if (!(model.mass_kg > 0)) model.mass_kg = 0.1;
  model.mesh = std::move(mesh);
  model.source = path;
  return model;
}

Result<ObjectDatabase> LoadObjectDirectory(const std::string& dir, const MeshImportOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFound("model directory '" + dir + "' does not exist");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && IsMeshExtension(Lower(e.path().extension().string()))) files.push_back(e.path());
  std::sort(files.begin(), files.end(),
            [](const fs::path& a, const fs::path& b) { return Lower(a.filename().string()) < Lower(b.filename().string()); });
  if (files.empty()) return NotFound("model directory '" + dir + "' holds no mesh files (.ply, .obj, .stl, ...)");
  ObjectDatabase db;
  for (const auto& p : files) {
    VANTAGE_ASSIGN_OR_RETURN(ObjectModel model, LoadObjectModel(p.string(), options));
    VANTAGE_RETURN_IF_ERROR(db.Add(std::move(model)));
  }
  return db;
}

}  // namespace vantage
