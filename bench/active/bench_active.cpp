// bench/active: the simulation experiment of dissertation sec. 5.7.1
// (Table 5.1). Object of interest: the Handlebottle with 6 yaw hypotheses and
// "not a Handlebottle". Scenes: `--scenes-per-hypothesis` (10) per true
// hypothesis, the true object fixed in the middle of the table, two occluders
// and clutter around it. From every scene, `--starts` (50) episodes from
// random starting viewpoints for each policy: static, random, greedy MI and
// non-myopic (the POMDP of sec. 5.5 solved offline by our point-based solver).
//
// The detector is the real VP-Tree on rendered depth images with
// structured-light noise: for every scene and planning viewpoint the target's
// points (taken from the renderer's labels — segmentation is not what is
// measured here) are classified once, and the occlusion state is detected
// from the depth image; episodes replay those observations. The observation
// model is learned in simulation first (cached in --db-cache).
//
// Options: --json FILE, --db-cache DIR, --obs-samples N (20 in the
// dissertation), --obs-views N (128), --scenes-per-hypothesis N, --starts N,
// --pomdp-backups N, --pomdp-policy FILE, --plain-pomdp, --seed S, --trace (print
// the first episode of every scene).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

#include "active_setup.h"
#include "bench_util.h"
#include "core/active/active_pomdp.h"
#include "core/active/detector_sensor.h"
#include "core/active/observation_model.h"
#include "core/active/policies.h"
#include "core/common/random.h"
#include "core/recognition/recognizer.h"
#include "core/recognition/templates.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;
using bench::PercentPrinter;

namespace {

constexpr double kPi = 3.141592653589793;


struct SimScene {
  Scene scene;
  int truth = 0;           // true hypothesis
  int target = 0;          // object index of the object in the middle
  Vec3 centre_W;           // its template centre in W
};

struct ViewObservation {
  int z = 0;
  int psi = 0;
};

struct Stat {
  std::vector<double> values;
  void Add(double v) { values.push_back(v); }
  double Mean() const {
    double s = 0;
    for (double v : values) s += v;
    return values.empty() ? 0 : s / values.size();
  }
  double Ci95() const {  // half-width of the normal 95% interval of the mean
    if (values.size() < 2) return 0;
    const double m = Mean();
    double ss = 0;
    for (double v : values) ss += (v - m) * (v - m);
    return 1.96 * std::sqrt(ss / (values.size() - 1) / values.size());
  }
  json Json() const { return {{"mean", Mean()}, {"ci95", Ci95()}, {"n", values.size()}}; }
};

std::vector<SimScene> MakeScenes(const ObjectDatabase& objects, const HypothesisSet& hyps, int per_hypothesis,
                                 std::uint64_t seed) {
  std::vector<std::string> others;
  for (const auto& m : objects.models())
    if (m.name != "handlebottle") others.push_back(m.name);
  std::vector<SimScene> scenes;
  for (int truth = 0; truth < hyps.size(); ++truth)
    for (int i = 0; i < per_hypothesis; ++i) {
      const std::uint64_t s = DeriveSeed(seed, 1000 * truth + i);
      RandomEngine rng = MakeEngine(s);
      SceneGeneratorOptions o;
      o.seed = s;
      o.num_objects = 3;
      o.occluders.count = 2;
      o.occluders.view_azimuth_rad = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
      // For "not a Handlebottle", a random other model; models too long for
      // the middle of the table at the drawn yaw are drawn again.
      Result<Scene> generated = InvalidArgument("no scene");
      for (int attempt = 0; attempt < 50 && !generated.ok(); ++attempt) {
        TargetPlacement t;
        if (truth != hyps.not_of_interest()) {
          t.model = "handlebottle";
          t.yaw_rad = hyps.classes()[0].orientations[hyps.hypothesis(truth).orientation_index].yaw_rad;
        } else {
          t.model = others[std::uniform_int_distribution<size_t>(0, others.size() - 1)(rng)];
          t.yaw_rad = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
        }
        t.fixed = true;
        o.target = t;
        generated = GenerateScene(objects, o);
        if (truth != hyps.not_of_interest()) break;
      }
      Scene scene = OrDie(std::move(generated), "scene generation");
      SimScene sim;
      sim.scene = scene;
      sim.truth = truth;
      sim.target = scene.TargetIndex();
      const auto& obj = scene.objects[sim.target];
      sim.centre_W = obj.X_WO * TemplateCentre(*objects.Find(obj.model));
      scenes.push_back(std::move(sim));
    }
  return scenes;
}

// The detector's output at every planning viewpoint of every scene.
std::vector<std::vector<ViewObservation>> ObserveScenes(const std::vector<SimScene>& scenes,
                                                        const ObjectDatabase& objects, const TemplateClassifier& classifier,
                                                        const ObservationModel& model, const NoiseOptions& noise,
                                                        int threads, std::uint64_t seed) {
  const int n_views = model.views().size();
  const int total = static_cast<int>(scenes.size()) * n_views;
  std::vector<std::vector<ViewObservation>> out(scenes.size(), std::vector<ViewObservation>(n_views));
  std::vector<std::unique_ptr<SceneRenderer>> renderers;
  for (const auto& s : scenes) renderers.push_back(OrDie(SceneRenderer::Create(s.scene, objects), "scene renderer"));
  const PinholeCamera camera;
  std::atomic<int> next{0}, done{0};
  std::mutex mutex;
  auto progress = PercentPrinter("observing scenes");
  const SensorOptions sensor = model.nominal().options().sensor();
  auto worker = [&] {
    for (int job; (job = next.fetch_add(1)) < total;) {
      const int si = job / n_views, x = job % n_views;
      const SimScene& s = scenes[si];
      const Pose3 X_WC = model.views().CameraPose(x, s.centre_W, 1.0);
      RenderOptions ro;
      auto r = OrDie(renderers[si]->Render(camera, X_WC, ro, noise, DeriveSeed(seed, job)), "render");
      const LabelledObject target = PixelsOfLabel(r.depth, r.labels, camera, Scene::LabelOfObject(s.target));
      const DetectorReading reading = OrDie(SenseObject(r.depth, target.mask, target.points_C, sensor, classifier), "detector");
      ViewObservation obs;
      obs.psi = reading.psi;
      obs.z = model.space().FromTemplate(reading.top_template);
      out[si][x] = obs;
      const int d = ++done;
      std::lock_guard lock(mutex);
      progress(d, total);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return out;
}

json RunPolicy(const ViewPolicy& policy, const ObservationModel& model, const std::vector<SimScene>& scenes,
               const std::vector<std::vector<ViewObservation>>& observed, int starts, std::uint64_t seed, bool trace) {
  const HypothesisSet& hyps = model.hypotheses();
  const int n = hyps.size();
  std::vector<std::vector<int>> predicted(n, std::vector<int>(n, 0));
  std::vector<Stat> measurements(n), movement(n), decision(n), total(n);
  Stat all_total, all_measurements, all_movement, all_decision;
  int psi_occluded = 0, psi_total = 0;
  for (size_t si = 0; si < scenes.size(); ++si) {
    const SimScene& s = scenes[si];
    for (int k = 0; k < starts; ++k) {
      RandomEngine rng = MakeEngine(seed, si * 1000 + k);
      const int start = std::uniform_int_distribution<int>(0, model.views().size() - 1)(rng);
      MeasureFn measure = [&](int x) -> Result<Measurement> {
        const ViewObservation& o = observed[si][x];
        const Pose3 X_WC = model.views().CameraPose(x, Vec3::Zero(), 1.0);
        return Measurement{o.z, o.psi, model.Likelihoods(o.z, model.views().direction_W(x), X_WC.linear(), o.psi)};
      };
      Episode e = OrDie(RunEpisode(model, policy, start, measure, s.truth, rng), "episode");
      if (trace && k == 0) {
        std::printf("    scene %zu (truth %s), start %d:", si, hyps.hypothesis(s.truth).name.c_str(), start);
        for (const auto& step : e.steps)
          std::printf(" [v%d z=%s psi=%s p_true=%.2f max=%.2f]", step.view, model.space().Name(step.z).c_str(),
                      OcclusionStateName(step.psi).c_str(), step.belief[s.truth],
                      *std::max_element(step.belief.begin(), step.belief.end()));
        std::printf(" -> %s\n", hyps.hypothesis(e.decision).name.c_str());
      }
      for (const auto& step : e.steps) psi_occluded += step.psi != kNotOccluded, ++psi_total;
      predicted[s.truth][e.decision]++;
      measurements[s.truth].Add(static_cast<double>(e.steps.size()));
      movement[s.truth].Add(e.movement_cost);
      decision[s.truth].Add(e.decision_cost);
      total[s.truth].Add(e.total_cost());
      all_measurements.Add(static_cast<double>(e.steps.size()));
      all_movement.Add(e.movement_cost);
      all_decision.Add(e.decision_cost);
      all_total.Add(e.total_cost());
    }
  }
  json rows = json::array();
  std::printf("\n%s\n  %-22s", PolicyKindName(policy.kind()), "true \\ predicted %");
  for (int h = 0; h < n; ++h) std::printf(" %6s", h == hyps.not_of_interest() ? "H(0)" : ("H" + std::to_string(60 * h)).c_str());
  std::printf("   meas  move   decision  total\n");
  for (int t = 0; t < n; ++t) {
    const double count = static_cast<double>(measurements[t].values.size());
    std::vector<double> pct;
    for (int h = 0; h < n; ++h) pct.push_back(count > 0 ? 100.0 * predicted[t][h] / count : 0);
    std::printf("  %-22s", hyps.hypothesis(t).name.c_str());
    for (double p : pct) std::printf(" %6.2f", p);
    std::printf("   %4.2f  %4.2f  %6.2f  %6.2f ± %.2f\n", measurements[t].Mean(), movement[t].Mean(),
                decision[t].Mean(), total[t].Mean(), total[t].Ci95());
    rows.push_back({{"true_hypothesis", hyps.hypothesis(t).name},
                    {"predicted_percent", pct},
                    {"measurements", measurements[t].Json()},
                    {"movement_cost", movement[t].Json()},
                    {"decision_cost", decision[t].Json()},
                    {"total_cost", total[t].Json()}});
  }
  std::printf("  average total cost %.2f ± %.2f (measurements %.2f, movement %.2f, decision %.2f)\n",
              all_total.Mean(), all_total.Ci95(), all_measurements.Mean(), all_movement.Mean(), all_decision.Mean());
  return {{"policy", PolicyKindName(policy.kind())},
          {"rows", rows},
          {"average", {{"measurements", all_measurements.Json()},
                       {"movement_cost", all_movement.Json()},
                       {"decision_cost", all_decision.Json()},
                       {"total_cost", all_total.Json()}}},
          {"share_of_measurements_occluded", psi_total ? static_cast<double>(psi_occluded) / psi_total : 0.0}};
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path, cache = "bench-cache";
  int per_hypothesis = 10, starts = 50;
  std::int64_t pomdp_backups = 7000;  // about 60 s on the reference machine
  std::string pomdp_policy;
  bool plain_pomdp = false;
  std::uint64_t seed = 1;
  bool trace = false;
  ObservationModelOptions obs = bench::DissertationObservationModel();
  CLI::App app{
      "bench_active: Table 5.1 (dissertation sec. 5.7.1), static, random, greedy MI and non-myopic view "
      "policies on the Handlebottle with 6 yaw hypotheses, with the real VP-Tree detector on rendered depth."};
  bench::AddActiveSetupOptions(app, &json_path, &cache, &obs);
  app.add_option("--scenes-per-hypothesis", per_hypothesis, "Scenes per true hypothesis")->capture_default_str();
  app.add_option("--starts", starts, "Episodes from random starting viewpoints per scene and policy")
      ->capture_default_str();
  app.add_option("--pomdp-backups", pomdp_backups,
                 "Budget of the offline POMDP solve, backups (the same budget and seed give the same policy)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--pomdp-policy", pomdp_policy,
                 "Run the non-myopic policy from this .policy file (APPL/SARSOP XML for the model bench_pomdp "
                 "--pomdp-out exports) instead of solving")
      ->check(CLI::ExistingFile);
  app.add_flag("--plain-pomdp", plain_pomdp,
               "Solve the POMDP as a plain one (default: the viewpoint as an observed part, mixed observability)");
  app.add_option("--seed", seed, "Seed of the scenes, the sensor noise, the starts and the solver")
      ->capture_default_str();
  app.add_flag("--trace", trace, "Print the first episode of every scene");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const int threads = std::max(1u, std::thread::hardware_concurrency());
  obs.num_threads = threads;

  json out;
  out["bench"] = "active";
  out["machine"] = bench::Machine();
  {
    const bench::ActiveSetup setup = bench::LoadActiveSetup(cache, obs);
    const auto& db = setup.db;
    const ObjectDatabase& objects = setup.objects;
    const auto& nominal = setup.nominal;
    const ObservationModel model = bench::ProjectModel(
        setup, OrDie(HypothesisSet::Create({{"handlebottle", YawHypotheses(6)}}), "hypotheses"));
    RecognizerOptions ro;
    ro.num_threads = 1;  // scenes are observed in parallel instead
    const auto classifier =
        MakeRecognizerClassifier(std::shared_ptr<const Recognizer>(OrDie(Recognizer::Create(db, objects, ro), "recognizer")));
    const double t_scenes = bench::NowSeconds();
    const auto scenes = MakeScenes(objects, model.hypotheses(), per_hypothesis, seed);
    const auto observed = ObserveScenes(scenes, objects, *classifier, model, ObservationModelOptions::DefaultSensorNoise(),
                                        threads, seed);
    std::printf("%zu scenes observed from %d viewpoints in %.1f s\n", scenes.size(), model.views().size(),
                bench::NowSeconds() - t_scenes);
    // Detector accuracy per viewpoint, for the record.
    int right_class = 0, n_obs = 0;
    for (size_t si = 0; si < scenes.size(); ++si)
      for (const auto& o : observed[si]) {
        ++n_obs;
        const bool said_bottle = o.z < db->options().templates.num_viewpoints;
        right_class += said_bottle == (scenes[si].truth != model.hypotheses().not_of_interest());
      }
    out["single_view_bottle_vs_not_accuracy"] = static_cast<double>(right_class) / n_obs;

    ActivePomdpOptions po;
    po.mixed_observability = !plain_pomdp;
    const double t_solve = bench::NowSeconds();
    ActivePomdpPolicy pomdp;
    if (pomdp_policy.empty()) {
      pomdp = OrDie(SolveActivePomdp(model, po, pomdp_backups, seed), "POMDP");
      std::printf("POMDP solved in %.1f s, %lld backups (%s): root bounds [%.3f, %.3f] (costs %.3f .. %.3f)\n",
                  bench::NowSeconds() - t_solve, static_cast<long long>(pomdp.solve_backups),
                  PomdpSolveStopName(pomdp.stop), pomdp.lower_bound, pomdp.upper_bound, -pomdp.upper_bound,
                  -pomdp.lower_bound);
    } else {
      pomdp = OrDie(LoadActivePolicy(model, pomdp_policy, po), "the --pomdp-policy file");
      std::printf("non-myopic policy from '%s': %zu alpha vectors\n", pomdp_policy.c_str(),
                  pomdp.policy.alpha_vectors.size());
    }
    const auto nonmyopic = MakeNonMyopicPolicy(model, pomdp);
    const auto stat = MakeStaticPolicy(model);
    const auto rnd = MakeRandomPolicy(model);
    const auto gmi = MakeGreedyMiPolicy(model);
    // Online cost of the non-myopic policy: one lookup per step.
    {
      RandomEngine rng = MakeEngine(seed, 77);
      std::gamma_distribution<double> g(0.3, 1.0);
      std::vector<double> us;
      for (int i = 0; i < 20000; ++i) {
        Belief b(model.hypotheses().size());
        double sum = 0;
        for (double& p : b) sum += (p = g(rng) + 1e-12);
        for (double& p : b) p /= sum;
        std::vector<bool> visited(model.views().size(), false);
        const int view = static_cast<int>(rng() % visited.size());
        for (int k = 0; k < 3; ++k) visited[rng() % visited.size()] = true;
        visited[view] = true;
        const PolicyInput in{view, &b, &visited, 1};
        const double t0 = bench::NowSeconds();
        (void)nonmyopic->Next(in, rng);
        us.push_back(1e6 * (bench::NowSeconds() - t0));
      }
      std::sort(us.begin(), us.end());
      const double p50 = us[us.size() / 2], p99 = us[us.size() * 99 / 100];
      std::printf("non-myopic lookup: p50 %.1f us, p99 %.1f us (%zu alpha vectors)\n", p50, p99,
                  pomdp.policy.alpha_vectors.size());
      out["nonmyopic_lookup_us"] = {{"p50", p50}, {"p99", p99}, {"alpha_vectors", pomdp.policy.alpha_vectors.size()}};
    }
    json policies = json::array();
    for (const ViewPolicy* p : {stat.get(), rnd.get(), gmi.get(), nonmyopic.get()})
      policies.push_back(RunPolicy(*p, model, scenes, observed, starts, seed, trace));
    out["table_5_1"] = {{"scenes", scenes.size()},
                        {"starts_per_scene", starts},
                        {"observation_model",
                         {{"fine_viewpoints", obs.num_fine_viewpoints},
                          {"samples", obs.samples},
                          {"build_seconds", nominal->build_seconds()},
                          {"threads", threads}}},
                        {"pomdp",
                         {{"budget_backups", pomdp_backups},
                          {"policy_file", pomdp_policy},
                          {"mixed_observability", po.mixed_observability},
                          {"seconds", pomdp.solve_seconds},
                          {"stop", pomdp_policy.empty() ? PomdpSolveStopName(pomdp.stop) : "file"},
                          {"lower_bound", pomdp.lower_bound},
                          {"upper_bound", pomdp.upper_bound},
                          {"alpha_vectors", pomdp.policy.alpha_vectors.size()}}},
                        {"policies", policies}};
  }
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
