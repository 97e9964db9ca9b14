// vantage: command-line tool for Vantage (objects, scenes, rendering, demo, recognition).
#include <spdlog/spdlog.h>

#include <iostream>

#include "client/commands.h"
#include "core/mesh/mesh_io.h"

namespace vantage::cli {

void Fail(const Status& status) {
  std::cerr << "vantage: " << status.ToString() << "\n";
  throw CLI::RuntimeError(1);
}

const ObjectDatabase& SelectDatabase(const std::string& models_dir, double scale, ObjectDatabase& storage) {
  if (models_dir.empty()) return ObjectDatabase::Builtin();
  MeshImportOptions opt;
  opt.scale = scale;
  storage = OrFail(LoadObjectDirectory(models_dir, opt));
  return storage;
}

}  // namespace vantage::cli

int main(int argc, char** argv) {
  CLI::App app{"vantage — active and interactive 3D object recognition.\n"
               "Objects, tabletop scenes and depth rendering of the simulated world; training and querying\n"
               "a recognition server; active and interactive recognition demos against the session server."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "vantage 0.1.0");
  vantage::cli::AddObjectsCommands(app);
  vantage::cli::AddSceneCommands(app);
  vantage::cli::AddRecognitionCommands(app);
  vantage::cli::AddActiveCommands(app);
  vantage::cli::AddInteractiveCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}
