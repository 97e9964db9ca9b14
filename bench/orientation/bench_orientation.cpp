// bench/orientation: accuracy of the orientation estimates (dissertation sec.
// 5.7.2, Fig. 5.3). Object of interest: the Watercan with 6 yaw × 4 roll
// hypotheses (+ "not a Watercan"). The true orientation is swept over yaw and
// roll in steps of --step-deg (7.5 in the dissertation); for each, an active
// episode (non-myopic policy, real VP-Tree detector on rendered depth) runs
// from a random start until it decides. When it decides "Watercan at θ̂", the
// surfaces seen so far are aligned with the model by ICP started at θ̂ and the
// error of the refined orientation is measured with the quaternion metric of
// sec. 5.7.2. ICP starts from the 3 most probable orientation hypotheses of the
// class, each also turned by ±30° in yaw, and keeps the alignment with the
// most inliers. Output: mean error before and after ICP, measurements, the
// share of episodes that called the Watercan something else, and a heat map
// (--png FILE) of the error over (yaw, roll).
//
// Options: --json FILE, --png FILE, --db-cache DIR, --obs-samples N,
//          --obs-views N, --step-deg D, --pomdp-backups N, --seed S.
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
#include "core/active/policies.h"
#include "core/recognition/icp.h"
#include "core/recognition/point_index.h"
#include "core/active/detector_sensor.h"
#include "core/recognition/recognizer.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/templates.h"
#include "core/render/draw.h"
#include "core/render/image_io.h"
#include "core/sim/scene_renderer.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;

namespace {
constexpr double kPi = 3.141592653589793;


struct Trial {
  double yaw_deg = 0, roll_deg = 0;
  bool called_watercan = false;
  double error_hypothesis_deg = 0;  // orientation of the chosen hypothesis
  double error_icp_deg = 0;         // after ICP on the accumulated surfaces
  int measurements = 0;
};

// Blue (0°) → red (90°+) colour ramp.
Rgb ErrorColour(double deg) {
  const double t = std::clamp(deg / 90.0, 0.0, 1.0);
  return {static_cast<unsigned char>(255 * t), static_cast<unsigned char>(255 * (1 - std::abs(2 * t - 1))),
          static_cast<unsigned char>(255 * (1 - t))};
}

RgbImage HeatMap(const std::vector<Trial>& trials, int n_yaw, int n_roll, double step_deg, const std::string& title) {
  const int cell = std::max(6, 480 / std::max(n_yaw, n_roll)), left = 60, top = 40;
  RgbImage img(left + n_yaw * cell + 140, top + n_roll * cell + 50, 255);
  DrawText(img, left, 10, title, kBlack, 2);
  for (const auto& t : trials) {
    const int yi = static_cast<int>(std::lround(t.yaw_deg / step_deg)), ri = static_cast<int>(std::lround(t.roll_deg / step_deg));
    const Rgb c = t.called_watercan ? ErrorColour(t.error_icp_deg) : Rgb{80, 80, 80};
    FillRect(img, left + yi * cell, top + ri * cell, cell, cell, c);
  }
  DrawText(img, left, top + n_roll * cell + 8, "yaw 0 .. 360 deg", kBlack, 1);
  DrawText(img, 4, top, "roll", kBlack, 1);
  DrawText(img, 4, top + 12, "0..360", kBlack, 1);
  const int lx = left + n_yaw * cell + 20;
  for (int i = 0; i <= 9; ++i) FillRect(img, lx, top + i * 20, 20, 20, ErrorColour(10.0 * i));
  for (int i = 0; i <= 9; i += 3) DrawText(img, lx + 26, top + i * 20 + 6, std::to_string(10 * i) + " deg", kBlack, 1);
  FillRect(img, lx, top + 220, 20, 20, Rgb{80, 80, 80});
  DrawText(img, lx + 26, top + 226, "missed", kBlack, 1);
  return img;
}
}  // namespace

int main(int argc, char** argv) {
  std::string json_path, png_path, cache = "bench-cache";
  double step_deg = 7.5;
  std::int64_t pomdp_backups = 7000;  // about 60 s on the reference machine
  std::uint64_t seed = 1;
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  ObservationModelOptions obs = bench::DissertationObservationModel();
  CLI::App app{
      "bench_orientation: Fig. 5.3 (dissertation sec. 5.7.2), accuracy of the orientation estimates of "
      "active episodes on the Watercan (6 yaw x 4 roll hypotheses), before and after ICP."};
  bench::AddActiveSetupOptions(app, &json_path, &cache, &obs);
  app.add_option("--png", png_path, "Write a heat map of the error over (yaw, roll) to FILE");
  app.add_option("--step-deg", step_deg, "Step of the sweep of the true yaw and roll, degrees (dissertation: 7.5)")
      ->check(bench::Positive())
      ->capture_default_str();
  app.add_option("--pomdp-backups", pomdp_backups, "Budget of the offline POMDP solve, backups")
      ->check(bench::Positive())
      ->capture_default_str();
  app.add_option("--seed", seed, "Seed of the solver, the starts and the sensor noise")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  obs.num_threads = threads;

  const bench::ActiveSetup setup = bench::LoadActiveSetup(cache, obs);
  const ObservationModel model =
      bench::ProjectModel(setup, OrDie(HypothesisSet::Create({{"watercan", YawRollHypotheses(6, 4)}}), "hypotheses"));
  const HypothesisSet& hyps = model.hypotheses();
  std::printf("solving the POMDP (%d hypotheses, %lld backups)...\n", hyps.size(),
              static_cast<long long>(pomdp_backups));
  const auto pomdp = OrDie(SolveActivePomdp(model, ActivePomdpOptions{}, pomdp_backups, seed), "POMDP");
  std::printf("POMDP bounds [%.3f, %.3f], %zu alpha vectors\n", pomdp.lower_bound, pomdp.upper_bound,
              pomdp.policy.alpha_vectors.size());
  const auto policy = MakeNonMyopicPolicy(model, pomdp);
  RecognizerOptions ro;
  ro.num_threads = 1;
  const auto classifier = MakeRecognizerClassifier(
      std::shared_ptr<const Recognizer>(OrDie(Recognizer::Create(setup.db, setup.objects, ro), "recognizer")));
  const SensorOptions sensor = model.nominal().options().sensor();
  const int m_watercan = setup.db->ModelIndex("watercan");
  const ModelRecord& record = setup.db->models()[m_watercan];
  const PointIndex model_index(record.samples_O.points_m);
  const ObjectModel& watercan = *setup.objects.Find("watercan");
  const Vec3 centre_O = TemplateCentre(watercan);
  const double lift_m = 0.5 * record.diameter_m + 0.02;  // floats above the table: rolled poses do not rest

  const int n_yaw = static_cast<int>(std::lround(360.0 / step_deg)), n_roll = n_yaw;
  std::vector<Trial> trials(static_cast<size_t>(n_yaw) * n_roll);
  std::atomic<int> next{0}, done{0};
  std::mutex mutex;
  auto progress = bench::PercentPrinter("orientations");
  const PinholeCamera camera;
  const NoiseOptions noise = ObservationModelOptions::DefaultSensorNoise();
  auto worker = [&] {
    for (int job; (job = next.fetch_add(1)) < static_cast<int>(trials.size());) {
      Trial& t = trials[job];
      t.yaw_deg = step_deg * (job % n_yaw);
      t.roll_deg = step_deg * (job / n_yaw);
      const Mat3 R_WO = RotationFromYawPitchRoll(t.yaw_deg * kPi / 180, 0, t.roll_deg * kPi / 180);
      const Vec3 centre_W(0, 0, lift_m);
      Scene scene;
      scene.objects.push_back({"watercan", MakePose(R_WO, centre_W - R_WO * centre_O), ObjectRole::kTarget});
      auto renderer = OrDie(SceneRenderer::Create(scene, setup.objects), "scene renderer");
      std::vector<Eigen::Vector3f> surface_W;
      MeasureFn measure = [&](int x) -> Result<Measurement> {
        const Pose3 X_WC = model.views().CameraPose(x, centre_W, 1.0);
        VANTAGE_ASSIGN_OR_RETURN(RenderOutput r,
                                 renderer->Render(camera, X_WC, {}, noise, DeriveSeed(seed, job * 64 + x)));
        const LabelledObject can = PixelsOfLabel(r.depth, r.labels, camera, Scene::LabelOfObject(0));
        for (size_t k = 0; k < can.points_C.size(); ++k)
          if (can.pixels[k] % 4 == 0) surface_W.push_back((X_WC * can.points_C[k].cast<double>()).cast<float>());
        VANTAGE_ASSIGN_OR_RETURN(const DetectorReading reading,
                                 SenseObject(r.depth, can.mask, can.points_C, sensor, *classifier));
        Measurement m;
        m.psi = reading.psi;
        m.z = model.space().FromTemplate(reading.top_template);
        m.likelihood = model.Likelihoods(m.z, model.views().direction_W(x), X_WC.linear(), m.psi);
        return m;
      };
      RandomEngine rng = MakeEngine(seed, job);
      const int start = std::uniform_int_distribution<int>(0, model.views().size() - 1)(rng);
      Episode e = OrDie(RunEpisode(model, *policy, start, measure, -1, rng), "episode");
      t.measurements = static_cast<int>(e.steps.size());
      const Hypothesis& decided = hyps.hypothesis(e.decision);
      t.called_watercan = decided.class_index == 0;
      if (t.called_watercan) {
        const Mat3 R_hyp = hyps.R_WO(e.decision);
        t.error_hypothesis_deg = 180 / kPi * OrientationDistance(Quat(R_hyp), Quat(R_WO));
        // ICP of the accumulated surface (W) to the model (O). Starts: the
        // class's orientation hypotheses most probable at the end (up to
        // kStarts), each also turned by ±half a yaw bin, since the truth can
        // lie anywhere between hypotheses; the alignment with the most inliers
        // (then the lowest RMSE) wins — chosen from the data, not the truth.
        constexpr int kStarts = 3;
        const Belief& final_belief = e.steps.back().belief;
        std::vector<int> order;
        for (int h = 0; h < hyps.size(); ++h)
          if (hyps.hypothesis(h).class_index == 0) order.push_back(h);
        std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return final_belief[a] > final_belief[b]; });
        order.erase(std::remove(order.begin(), order.end(), e.decision), order.end());
        order.insert(order.begin(), e.decision);
        order.resize(std::min<size_t>(order.size(), kStarts));
        const std::vector<Eigen::Vector3f> sampled = VoxelDownsample(surface_W, 0.004);
        Mat3 R_est = R_hyp;
        double best_inliers = -1, best_rmse = 0;
        for (int h : order)
          for (double dyaw : {0.0, -kPi / 6, kPi / 6}) {
            const Mat3 R0 = RotationFromYawPitchRoll(dyaw, 0, 0) * hyps.R_WO(h);
            const Pose3 X_WO0 = MakePose(R0, centre_W - R0 * centre_O);
            auto icp = AlignIcp(sampled, model_index, X_WO0.inverse(), IcpOptions{}, &record.samples_O.normals);
            if (!icp.ok()) continue;
            if (icp->inlier_fraction > best_inliers + 1e-9 ||
                (std::abs(icp->inlier_fraction - best_inliers) <= 1e-9 && icp->rmse_m < best_rmse)) {
              best_inliers = icp->inlier_fraction, best_rmse = icp->rmse_m;
              R_est = icp->X_TS.inverse().linear();
            }
          }
        t.error_icp_deg = 180 / kPi * OrientationDistance(Quat(R_est), Quat(R_WO));
      }
      const int d = ++done;
      std::lock_guard lock(mutex);
      progress(d, static_cast<int>(trials.size()));
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();

  double sum_h = 0, sum_icp = 0, sum_meas = 0;
  int called = 0;
  std::vector<double> icp_errors;
  for (const auto& t : trials) {
    sum_meas += t.measurements;
    if (!t.called_watercan) continue;
    ++called;
    sum_h += t.error_hypothesis_deg;
    sum_icp += t.error_icp_deg;
    icp_errors.push_back(t.error_icp_deg);
  }
  const double mean_h = called ? sum_h / called : 0, mean_icp = called ? sum_icp / called : 0;
  std::printf("%zu orientations: called a Watercan %d (%.1f%%), measurements %.2f, mean error hypothesis %.2f deg, "
              "after ICP %.2f deg (median %.2f)\n",
              trials.size(), called, 100.0 * called / trials.size(), sum_meas / trials.size(), mean_h, mean_icp,
              bench::Median(icp_errors));
  json out;
  out["bench"] = "orientation";
  out["machine"] = bench::Machine();
  out["step_deg"] = step_deg;
  out["observation_model"] = {{"fine_viewpoints", obs.num_fine_viewpoints}, {"samples", obs.samples}};
  out["pomdp"] = {{"budget_backups", pomdp_backups}, {"seconds", pomdp.solve_seconds}, {"lower", pomdp.lower_bound}, {"upper", pomdp.upper_bound}};
  out["orientations"] = trials.size();
  out["called_watercan_share"] = static_cast<double>(called) / trials.size();
  out["mean_measurements"] = sum_meas / trials.size();
  out["mean_error_hypothesis_deg"] = mean_h;
  out["mean_error_icp_deg"] = mean_icp;
  out["median_error_icp_deg"] = bench::Median(icp_errors);
  json cells = json::array();
  for (const auto& t : trials)
    cells.push_back({t.yaw_deg, t.roll_deg, t.called_watercan, t.error_hypothesis_deg, t.error_icp_deg, t.measurements});
  out["cells_yaw_roll_called_errhyp_erricp_meas"] = cells;
  if (!png_path.empty()) {
    char title[128];
    std::snprintf(title, sizeof title, "Watercan: error after ICP, mean %.1f deg", mean_icp);
    const auto s = WriteRgbPng(HeatMap(trials, n_yaw, n_roll, step_deg, title), png_path);
    if (!s.ok()) std::fprintf(stderr, "bench_orientation: %s\n", s.ToString().c_str());
    else std::printf("wrote %s\n", png_path.c_str());
  }
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
