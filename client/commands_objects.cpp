// vantage objects list | symmetry | export
#include <cmath>
#include <cstdio>
#include <iostream>

#include "client/commands.h"
#include "core/common/random.h"
#include "core/mesh/mesh_io.h"
#include "core/recognition/symmetry.h"
#include "core/render/image_io.h"
#include "core/render/renderer.h"

namespace vantage::cli {

void AddGalleryCommand(CLI::App* objects);

void AddObjectsCommands(CLI::App& app) {
  auto* objects = app.add_subcommand("objects", "The object database: list models, export meshes, gallery");
  objects->require_subcommand(1);
  AddGalleryCommand(objects);

  struct ListArgs {
    std::string models_dir;
    double scale = 1.0;
  };
  auto list_args = std::make_shared<ListArgs>();
  auto* list = objects->add_subcommand("list", "List the models with their sizes");
  list->add_option("--models", list_args->models_dir, "Directory of mesh files (default: the built-in database)");
  list->add_option("--scale", list_args->scale, "Scale of the mesh files (0.001 for millimetres)");
  list->callback([list_args] {
    ObjectDatabase storage;
    const ObjectDatabase& db = SelectDatabase(list_args->models_dir, list_args->scale, storage);
    std::printf("%-14s %8s %8s %8s %7s %9s  %s\n", "name", "x [m]", "y [m]", "z [m]", "kg", "triangles", "description");
    for (const auto& m : db.models()) {
      const auto s = m.mesh.Bounds().size_m();
      std::printf("%-14s %8.3f %8.3f %8.3f %7.2f %9zu  %s\n", m.name.c_str(), s.x(), s.y(), s.z(), m.mass_kg,
                  m.mesh.triangles.size(), m.description.c_str());
    }
    std::printf("%d models\n", db.size());
  });

  auto sym_args = std::make_shared<ListArgs>();
  auto sym_tol = std::make_shared<double>(SymmetryOptions{}.tolerance_fraction);
  auto* sym = objects->add_subcommand("symmetry", "Find each model's rotational symmetries from its mesh (as training does)");
  sym->add_option("--models", sym_args->models_dir, "Directory of mesh files (default: the built-in database)");
  sym->add_option("--scale", sym_args->scale, "Scale of the mesh files (0.001 for millimetres)");
  sym->add_option("--tolerance", *sym_tol, "Mean surface distance after a symmetry motion, share of the diameter")
      ->capture_default_str();
  sym->callback([sym_args, sym_tol] {
    ObjectDatabase storage;
    const ObjectDatabase& db = SelectDatabase(sym_args->models_dir, sym_args->scale, storage);
    SymmetryOptions o;
    o.tolerance_fraction = *sym_tol;
    std::printf("%-26s %s (tolerance %.1f %% of the diameter)\n", "name", "symmetry", 100 * o.tolerance_fraction);
    for (int i = 0; i < db.size(); ++i) {
      const ObjectModel& m = db.models()[i];
      SymmetryOptions so = o;
      so.seed = DeriveSeed(o.seed, i);  // as RecognitionDatabase::Build does: the same answer as training
      const ModelSymmetry found = FindSymmetry(m.mesh, so);
      std::printf("%-26s %s\n", m.name.c_str(), found.Describe().c_str());
      std::fflush(stdout);
    }
  });

  struct ExportArgs {
    std::string name, out, models_dir;
    double scale = 1.0;
  };
  auto ex = std::make_shared<ExportArgs>();
  auto* exp = objects->add_subcommand("export", "Write a model's mesh to a .ply, .obj or .stl file");
  exp->add_option("name", ex->name, "Model name (see `vantage objects list`)")->required();
  exp->add_option("--out", ex->out, "Output file; the format follows the extension")->required();
  exp->add_option("--models", ex->models_dir, "Directory of mesh files (default: the built-in database)");
  exp->add_option("--scale", ex->scale, "Scale of the mesh files (0.001 for millimetres)");
  exp->callback([ex] {
    ObjectDatabase storage;
    const ObjectDatabase& db = SelectDatabase(ex->models_dir, ex->scale, storage);
    const ObjectModel* m = OrFail(db.Get(ex->name));
    OrFail(SaveMesh(m->mesh, ex->out));
    std::printf("wrote %s (%zu triangles, metres, object frame)\n", ex->out.c_str(), m->mesh.triangles.size());
  });
}

void AddGalleryCommand(CLI::App* objects) {
  struct GalleryArgs {
    std::string out, models_dir;
    double scale = 1.0;
    int columns = 6, size_px = 240;
  };
  auto ga = std::make_shared<GalleryArgs>();
  auto* g = objects->add_subcommand("gallery", "Render every model to one PNG contact sheet");
  g->add_option("--out", ga->out, "Output PNG")->required();
  g->add_option("--columns", ga->columns, "Models per row")->capture_default_str();
  g->add_option("--size", ga->size_px, "Width of one picture, pixels")->capture_default_str();
  g->add_option("--models", ga->models_dir, "Directory of mesh files (default: the built-in database)");
  g->add_option("--scale", ga->scale, "Scale of the mesh files (0.001 for millimetres)");
  g->callback([ga] {
    if (ga->columns < 1 || ga->size_px < 16) Fail(InvalidArgument("--columns must be >= 1 and --size >= 16"));
    ObjectDatabase storage;
    const ObjectDatabase& db = SelectDatabase(ga->models_dir, ga->scale, storage);
    Renderer renderer;
    const PinholeCamera cam = PinholeCamera().Scaled(ga->size_px, ga->size_px * 3 / 4);
    std::vector<RgbImage> tiles;
    for (int i = 0; i < db.size(); ++i) {
      const ObjectModel& m = db.models()[i];
      const int mesh = OrFail(renderer.AddMesh(m.mesh));
      auto scene = renderer.CreateScene();
      OrFail(scene->AddInstance(mesh, Pose3::Identity(), static_cast<std::uint16_t>(2 + i)).status());
      scene->Commit();
      // A three-quarter view from the front left, far enough to fit the model.
      const Vec3 centre = m.mesh.Bounds().center_m();
      const double radius = 0.5 * m.mesh.Bounds().size_m().norm();
      const double distance = 1.15 * radius / std::tan(std::atan(0.5 * cam.height_px / cam.fy_px));
      const Vec3 eye = centre + distance * Vec3(-0.55, -0.7, 0.45).normalized();
      RenderOutput out = OrFail(scene->Render(cam, LookAt(eye, centre)));
      tiles.push_back(LabelPreview(out.labels, out.cos_incidence));
    }
    OrFail(WriteRgbPng(TileImages(tiles, ga->columns), ga->out));
    std::printf("wrote %s (%d models, in the order of `vantage objects list`)\n", ga->out.c_str(), db.size());
  });
}

}  // namespace vantage::cli
