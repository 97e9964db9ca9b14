// bench/observation_model: builds (or loads from --db-cache) the nominal
// observation model h° of dissertation sec. 5.4 for the 21-class database and
// records its build time, and measures the parallel speed-up of the build on
// a small database (3 models, 16 templates, 32 fine viewpoints, 2 samples) with
// 1 and 2 threads.
//
// Options: --json FILE, --db-cache DIR, --obs-samples N (20 in the
// dissertation), --obs-views N (128), --part speedup|build|all (default all).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <thread>

#include "active_setup.h"
#include "bench_util.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;

namespace {

json Speedup() {
  ObjectDatabase objects;
  for (const char* n : {"handlebottle", "watercan", "gastank"}) (void)objects.Add(*ObjectDatabase::Builtin().Find(n));
  RecognitionDatabaseOptions dbo;
  dbo.templates.num_viewpoints = 16;
  const auto db = OrDie(RecognitionDatabase::Build(objects, dbo), "small database");
  json out = json::array();
  double t1 = 0;
  for (int threads : {1, 2}) {
    ObservationModelOptions o;
    o.num_fine_viewpoints = 32;
    o.samples = 2;
    o.num_threads = threads;
    const auto m = OrDie(NominalObservationModel::Build(db, objects, o), "nominal model");
    const double s = m.build_seconds();
    if (threads == 1) t1 = s;
    const int runs = 32 * 3 * 2;
    std::printf("small observation model (3 models x 32 views x 2 samples = %d detector runs): %d thread(s) %.1f s "
                "(%.0f ms per run), speed-up %.2f\n",
                runs, threads, s, 1000 * s / runs, t1 / s);
    out.push_back({{"threads", threads}, {"seconds", s}, {"detector_runs", runs}, {"speedup", t1 / s}});
  }
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  std::string json_path, cache = "bench-cache", part = "all";
  ObservationModelOptions obs = bench::DissertationObservationModel();
  CLI::App app{
      "bench_observation_model: builds (or loads from --db-cache) the nominal observation model of "
      "dissertation sec. 5.4 for the 21-class database, and measures the parallel speed-up of the build on a "
      "small database with 1 and 2 threads."};
  bench::AddActiveSetupOptions(app, &json_path, &cache, &obs);
  app.add_option("--part", part, "build (the 21-class model), speedup (the small one, 1 and 2 threads) or all")
      ->check(CLI::IsMember({"build", "speedup", "all"}))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  obs.num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  json out;
  out["bench"] = "observation_model";
  out["machine"] = bench::Machine();
  if (part == "build" || part == "all") {
    const bench::ActiveSetup setup = bench::LoadActiveSetup(cache, obs);
    const int runs = obs.num_fine_viewpoints * setup.objects.size() * obs.samples;
    out["build"] = {{"fine_viewpoints", obs.num_fine_viewpoints},
                    {"models", setup.objects.size()},
                    {"samples", obs.samples},
                    {"occlusion_states", kNumOcclusionStates},
                    {"detector_runs", runs},
                    {"threads", obs.num_threads},
                    {"seconds", setup.nominal->build_seconds()},
                    {"from_cache", setup.nominal_from_cache}};
    std::printf("%d detector runs (each cut into %d occlusion states) in %.1f s\n", runs, kNumOcclusionStates,
                setup.nominal->build_seconds());
  }
  if (part == "speedup" || part == "all") out["speedup"] = Speedup();
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
