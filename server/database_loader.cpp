#include "server/database_loader.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>

#include "core/common/fnv1a.h"
#include "core/mesh/mesh_io.h"

namespace vantage::server {
namespace {

namespace fs = std::filesystem;


double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<ModelSummary> Summaries(const RecognitionDatabase& db, const ObjectDatabase& objects) {
  std::vector<ModelSummary> out;
  for (const auto& m : db.models()) {
    ModelSummary s;
    s.name = m.name;
    s.size_m = m.size_m;
    s.symmetric_about_z = m.symmetric_about_z;
    s.X_MO = m.X_MO;
    s.symmetry = m.symmetry;
    if (const ObjectModel* o = objects.Find(m.name)) {
      s.description = o->description;
      s.mass_kg = o->mass_kg;
      s.triangle_count = static_cast<int>(o->mesh.triangles.size());
    }
    out.push_back(std::move(s));
  }
  return out;
}

// The loaded database must hold exactly the models it was trained for (a
// guard against a stale or foreign cache file).
bool SameModels(const RecognitionDatabase& db, const ObjectDatabase& objects) {
  if (static_cast<int>(db.models().size()) != objects.size()) return false;
  for (size_t i = 0; i < db.models().size(); ++i)
    if (db.models()[i].name != objects.models()[i].name) return false;
  return true;
}

// Logs training progress at every 10 %.
ProgressFn LoggingProgress(LoadProgress* progress, std::chrono::steady_clock::time_point t0) {
  auto last_decile = std::make_shared<int>(-1);
  auto mutex = std::make_shared<std::mutex>();
  return [=](int done, int total) {
    if (progress) {
      progress->done = done;
      progress->total = total;
    }
    const int decile = total > 0 ? 10 * done / total : 10;
    std::lock_guard lock(*mutex);
    if (decile > *last_decile) {
      *last_decile = decile;
      spdlog::info("training: {}% ({}/{} steps, {:.1f} s)", 10 * decile, done, total, SecondsSince(t0));
    }
  };
}

// Saves next to the final path and renames, so concurrent servers never read
// a half-written file.
Status SaveAtomically(const RecognitionDatabase& db, const std::string& path) {
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  Status st = db.Save(tmp);
  if (!st.ok()) {
    std::error_code ec;
    fs::remove(tmp, ec);
    return st;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    return Internal("cannot move the trained database to '" + path + "': " + ec.message());
  }
  return Status::Ok();
}

}  // namespace

std::string DefaultCacheDir() {
  if (const char* d = std::getenv("VANTAGE_CACHE_DIR"); d && *d) return d;
  if (const char* home = std::getenv("HOME"); home && *home) return std::string(home) + "/.cache/vantage";
  return "";
}

Result<std::string> FileId(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("cannot read '" + path + "'");
  Fnv1a h;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h.Bytes(buf.data(), static_cast<size_t>(in.gcount()));
  }
  return "fnv1a64:" + h.Hex();
}

Result<std::shared_ptr<const LoadedDatabase>> LoadOrTrainDatabase(const DatabaseSource& source,
                                                                  LoadProgress* progress) {
  const auto t0 = std::chrono::steady_clock::now();
  // The built-in database is a static: shared without owning it.
  std::shared_ptr<const ObjectDatabase> objects_owner(std::shared_ptr<const ObjectDatabase>(), &ObjectDatabase::Builtin());
  if (!source.models_dir.empty()) {
    MeshImportOptions mo;
    mo.scale = source.models_scale;
    VANTAGE_ASSIGN_OR_RETURN(ObjectDatabase storage, LoadObjectDirectory(source.models_dir, mo));
    if (storage.size() == 0) return NotFound("--models: no mesh files in '" + source.models_dir + "'");
    objects_owner = std::make_shared<const ObjectDatabase>(std::move(storage));
  }
  const ObjectDatabase* objects = objects_owner.get();
  spdlog::info("object models: {} from {}", objects->size(),
               source.models_dir.empty() ? std::string("the built-in database") : "'" + source.models_dir + "'");

  auto loaded = std::make_shared<LoadedDatabase>();
  std::string file;  // the database file the id is computed from
  if (!source.database_file.empty()) {
    spdlog::info("loading the recognition database '{}'", source.database_file);
    VANTAGE_ASSIGN_OR_RETURN(RecognitionDatabase db, RecognitionDatabase::Load(source.database_file));
    loaded->database = std::make_shared<const RecognitionDatabase>(std::move(db));
    loaded->origin = "file '" + source.database_file + "'";
    file = source.database_file;
  } else {
    VANTAGE_RETURN_IF_ERROR(source.training.Validate());
    std::string cached;
    if (!source.cache_dir.empty()) cached = (fs::path(source.cache_dir) / RecognitionDatabaseCacheName(*objects, source.training)).string();
    if (!cached.empty() && fs::exists(cached)) {
      spdlog::info("loading the cached recognition database '{}'", cached);
      auto db = RecognitionDatabase::Load(cached);
      if (db.ok() && SameModels(*db, *objects)) {
        loaded->database = std::make_shared<const RecognitionDatabase>(std::move(db).value());
        loaded->origin = "cache '" + cached + "'";
        file = cached;
      } else {
        spdlog::warn("the cached database '{}' is unusable ({}); training again", cached,
                     db.ok() ? "other models" : db.status().ToString());
      }
    }
    if (!loaded->database) {
      spdlog::info("training the recognition database: {} models x {} viewpoints, {} descriptors, {} threads",
                   objects->size(), source.training.templates.num_viewpoints,
                   DescriptorKindName(source.training.features.kind), source.training.num_threads);
      if (progress) progress->training = true;
      VANTAGE_ASSIGN_OR_RETURN(RecognitionDatabase db,
                               RecognitionDatabase::Build(*objects, source.training, LoggingProgress(progress, t0)));
      loaded->database = std::make_shared<const RecognitionDatabase>(std::move(db));
      // The file is the database's identity; without a cache it is written to
      // a temporary file just to compute it.
      bool keep = false;
      if (!cached.empty()) {
        std::error_code ec;
        fs::create_directories(source.cache_dir, ec);
        const Status st = ec ? Internal(ec.message()) : SaveAtomically(*loaded->database, cached);
        if (st.ok()) {
          spdlog::info("cached the trained database as '{}'", cached);
          keep = true;
        } else {
          spdlog::warn("cannot cache the trained database in '{}': {}", source.cache_dir, st.ToString());
        }
      }
      if (!keep) {
        cached = (fs::temp_directory_path() / ("vantage-db-" + std::to_string(getpid()) + ".vdb")).string();
        VANTAGE_RETURN_IF_ERROR(SaveAtomically(*loaded->database, cached));
      }
      loaded->origin = keep ? "training (cached as '" + cached + "')" : "training (not cached)";
      file = cached;
      auto id = FileId(file);
      if (!keep) {
        std::error_code ec;
        fs::remove(file, ec);
      }
      VANTAGE_RETURN_IF_ERROR(id.status());
      loaded->id = *id;
    }
  }
  if (loaded->id.empty()) {
    VANTAGE_ASSIGN_OR_RETURN(loaded->id, FileId(file));
  }
  auto recognizer = Recognizer::Create(loaded->database, *objects, source.recognizer);
  if (!recognizer.ok()) {
    const Status& st = recognizer.status();
    return Status(st.code(), "the recognition database does not fit the object models (" +
                                 (source.models_dir.empty() ? std::string("built-in") : "--models " + source.models_dir) +
                                 "): " + st.message());
  }
  loaded->recognizer = std::move(recognizer).value();
  loaded->models = Summaries(*loaded->database, *objects);
  loaded->objects = std::move(objects_owner);
  loaded->load_seconds = SecondsSince(t0);
  return std::shared_ptr<const LoadedDatabase>(std::move(loaded));
}

}  // namespace vantage::server
