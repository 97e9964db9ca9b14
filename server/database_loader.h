#pragma once
// Where the recognition server's database comes from: a trained database file
// (--database), or the object models (built-in or --models DIR) trained on
// first start and cached in --cache-dir, keyed by the models and the training
// options. No gRPC here; the service gets a ready LoadedDatabase.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/recognition/recognizer.h"

namespace vantage::server {

struct DatabaseSource {
  std::string models_dir;     // mesh directory; empty = ObjectDatabase::Builtin()
  double models_scale = 1.0;  // scale of the mesh files (0.001 for millimetres)
  std::string database_file;  // a trained database to load; empty = train (or use the cache)
  std::string cache_dir;      // where trained databases are kept; empty = no cache
  RecognitionDatabaseOptions training;  // options when training
  RecognizerOptions recognizer;
};

// What ListModels reports of a model.
struct ModelSummary {
  std::string name;
  std::string description;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // mesh bounds in the object frame
  double mass_kg = 0;
  bool symmetric_about_z = false;
  Pose3 X_MO = Pose3::Identity();  // object frame in the model (file) frame
  ModelSymmetry symmetry;
  int triangle_count = 0;
};

struct LoadedDatabase {
  std::shared_ptr<const RecognitionDatabase> database;
  std::unique_ptr<Recognizer> recognizer;
  // The object models (meshes) the database was checked against: the built-in
  // database or the loaded --models directory (the session server renders
  // them to learn its observation model).
  std::shared_ptr<const ObjectDatabase> objects;
  std::vector<ModelSummary> models;  // in database order
  std::string id;                    // "fnv1a64:<16 hex digits>" of the database file
  std::string origin;                // where it came from, for the log
  double load_seconds = 0;           // wall time to load or train
};

// Progress of a load, readable from other threads (for UNAVAILABLE messages
// and the log).
struct LoadProgress {
  std::atomic<int> done{0};
  std::atomic<int> total{0};
  std::atomic<bool> training{false};
};

// Logs progress through spdlog (info). NOT_FOUND / DATA_LOSS for a missing
// or corrupt --database file or mesh directory; NOT_FOUND when the database
// has a model whose mesh is not in the object models (they are rendered for
// verification).
Result<std::shared_ptr<const LoadedDatabase>> LoadOrTrainDatabase(const DatabaseSource& source,
                                                                  LoadProgress* progress = nullptr);

// $VANTAGE_CACHE_DIR, else $HOME/.cache/vantage, else "" (no cache).
std::string DefaultCacheDir();
// "fnv1a64:<hex>" of a file's bytes.
Result<std::string> FileId(const std::string& path);

}  // namespace vantage::server
