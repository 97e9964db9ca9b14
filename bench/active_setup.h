#pragma once
// The observation model of the active-recognition benchmarks: the 21-class
// recognition database and the nominal model learned from it, both cached in
// --db-cache, projected on a set of hypotheses and the 42 planning views.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "bench_databases.h"
#include "core/active/observation_model.h"

namespace vantage::bench {

inline std::function<void(int, int)> PercentPrinter(const char* what) {
  auto last = std::make_shared<int>(-1);
  return [what, last](int done, int total) {
    const int pct = 100 * done / total;
    if (pct / 5 != *last / 5) {
      std::printf("  %s %3d%% (%d/%d)\n", what, pct, done, total);
      std::fflush(stdout);
      *last = pct;
    }
  };
}

template <typename T>
T OrDie(Result<T> r, const char* what) {
  if (!r.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, r.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(r).value();
}

// The observation model of the dissertation: 128 fine viewpoints, 20 samples.
inline ObservationModelOptions DissertationObservationModel() {
  ObservationModelOptions obs;
  obs.samples = 20;
  obs.num_fine_viewpoints = 128;
  return obs;
}

// The flags every bench on the active setup has: --json, --db-cache, --obs-samples, --obs-views.
inline void AddActiveSetupOptions(CLI::App& app, std::string* json_path, std::string* cache,
                                  ObservationModelOptions* obs) {
  app.add_option("--json", *json_path, "Write the results as JSON to FILE");
  app.add_option("--db-cache", *cache, "Directory where the recognition database and the observation model are cached")
      ->capture_default_str();
  app.add_option("--obs-samples", obs->samples,
                 "Observation model: detector runs per (viewpoint, model) (dissertation: 20)")
      ->capture_default_str();
  app.add_option("--obs-views", obs->num_fine_viewpoints, "Observation model: fine viewpoints")->capture_default_str();
}

struct ActiveSetup {
  ObjectDatabase objects;
  std::shared_ptr<const RecognitionDatabase> db;
  std::shared_ptr<const NominalObservationModel> nominal;
  bool nominal_from_cache = false;
};

inline ActiveSetup LoadActiveSetup(const std::string& cache, const ObservationModelOptions& obs) {
  ActiveSetup s;
  s.objects = DissertationClasses();
  s.db = LoadOrBuildRecognitionDatabase(s.objects, RecognitionDatabaseOptions{}, cache);
  std::printf("observation model: %d fine viewpoints x %d models x %d samples x %d occlusion states\n",
              obs.num_fine_viewpoints, s.objects.size(), obs.samples, kNumOcclusionStates);
  s.nominal = OrDie(LoadOrBuildNominalModel(*s.db, s.objects, obs, cache, PercentPrinter("observation model"),
                                            &s.nominal_from_cache),
                    "observation model");
  std::printf("observation model %s (built in %.1f s on %d threads)\n",
              s.nominal_from_cache ? "loaded from the cache" : "built", s.nominal->build_seconds(), obs.num_threads);
  return s;
}

inline ObservationModel ProjectModel(const ActiveSetup& s, HypothesisSet hyps) {
  auto views = OrDie(PlanningViews::Create(), "planning views");
  return OrDie(ObservationModel::Create(s.nominal, *s.db, std::move(hyps), std::move(views)), "observation model");
}

}  // namespace vantage::bench
