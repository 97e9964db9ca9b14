#pragma once
// The object and recognition databases the bench programs share: the 21
// training classes of the dissertation and a trained recognition database
// cached in a directory (training takes minutes; loading seconds).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "bench_util.h"
#include "core/mesh/object_database.h"
#include "core/recognition/recognition_database.h"

namespace vantage::bench {

// The 21 training classes of the dissertation (the impact wrench is not one).
inline ObjectDatabase DissertationClasses(int count = 21) {
  ObjectDatabase db;
  for (const auto& m : ObjectDatabase::Builtin().models())
    if (m.name != "impactwrench" && db.size() < count) (void)db.Add(m);
  return db;
}

// Loads `cache_dir`/RecognitionDatabaseCacheName(...) — the name covers the
// models and every option that shapes the data — or trains and saves it.
// Exits the program with a message when training fails.
inline std::shared_ptr<const RecognitionDatabase> LoadOrBuildRecognitionDatabase(
    const ObjectDatabase& objects, const RecognitionDatabaseOptions& options, const std::string& cache_dir) {
  const std::string path = cache_dir + "/" + RecognitionDatabaseCacheName(objects, options);
  if (auto db = RecognitionDatabase::Load(path); db.ok() && db->models().size() == static_cast<size_t>(objects.size())) {
    std::printf("loaded %s\n", path.c_str());
    return std::make_shared<const RecognitionDatabase>(std::move(db).value());
  }
  std::printf("training a database of %d models (%d views each)...\n", objects.size(),
              options.templates.num_viewpoints);
  const double t0 = NowSeconds();
  int last = -1;
  auto db = RecognitionDatabase::Build(objects, options, [&](int done, int total) {
    const int pct = 100 * done / total;
    if (pct / 10 != last / 10) std::printf("  %3d%%\n", pct), std::fflush(stdout), last = pct;
  });
  if (!db.ok()) {
    std::fprintf(stderr, "training failed: %s\n", db.status().ToString().c_str());
    std::exit(1);
  }
  std::printf("trained in %.1f s\n", NowSeconds() - t0);
  std::filesystem::create_directories(cache_dir);
  (void)db->Save(path);
  return std::make_shared<const RecognitionDatabase>(std::move(db).value());
}

}  // namespace vantage::bench
