// vantage objects list | export
#include <cstdio>
#include <iostream>

#include "client/commands.h"
#include "core/mesh/mesh_io.h"

namespace vantage::cli {

void AddObjectsCommands(CLI::App& app) {
  auto* objects = app.add_subcommand("objects", "The object database: list models, export meshes");
  objects->require_subcommand(1);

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

}  // namespace vantage::cli
