// bench_recognition: the static recognition experiments of the dissertation's
// chapter 4 on the built-in database, plus what the issue asks for on top.
//
//   --part confusion   Fig. 4.4: class accuracy and the confusion matrix, with
//                      (a) the template views themselves as queries (the
//                      dissertation's protocol) and (b) 48 held-out views.
//   --part noise       Fig. 4.5: class accuracy against Gaussian noise along
//                      the ray, σ = 0.05, 0.1, 0.5, 1, 5 cm.
//   --part scenes      cluttered tabletop scenes: precision, recall, pose
//                      errors and ADD(-S) < 10% of the diameter, for the VP-Tree
//                      alone, + grouping, + ICP, + verification; stage times.
//   --part scaling     VP-Tree query time against database size (5, 10, 21
//                      models) and brute-force descriptor matching.
//   --part baseline    PCL's classic pipeline (SHOT, brute-force matching
//                      against every template, grouping, ICP; no VP-Tree)
//                      against the VP-Tree on the first --baseline-scenes N
//                      (10) scenes; not part of "all" (seconds per cluster).
//   --part all         everything else (default).
// Scenes of other models: --models DIR (mesh files in their own frames; only
// --part scenes), --objects MIN MAX, --distance MIN MAX, --noise kinect.
// Options: --json FILE, --db-cache DIR (trained databases are cached there),
//          --smoothing M (surface smoothing radius of the features, metres),
//          --scenes N (default 50; 10 with --quick), --quick (fewer queries
//          and scenes), --tree-seed N (the VP-Tree's k-means seed; one
//          --db-cache per seed), --scene-offset N, --full-only,
//          --detections-csv FILE, and RecognizerOptions overrides for
//          experiments (--threads, --icp-points, --min-support, --no-denoise,
//          ...). `bench_recognition --help` lists every flag with its default.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <random>

#include "bench_databases.h"
#include "bench_util.h"
#include "core/common/parallel.h"
#include "core/common/random.h"
#include "core/mesh/mesh_io.h"
#include "core/recognition/recognizer.h"
#include "core/recognition/symmetry.h"
#include "core/render/noise.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

namespace vantage {
namespace {

using nlohmann::json;

// Database options of this run (--smoothing M sets the surface smoothing radius).
RecognitionDatabaseOptions g_db_options;
RecognizerOptions g_recognizer_options;  // the defaults, or overridden by flags for experiments
// Scenes are numbered from here: 0 is the reported test set (seeds 5000+);
// choose parameters on another range (e.g. --scene-offset 1000), not on it.
int g_scene_offset = 0;
// --detections-csv: every detection of every pipeline configuration run,
// with its verification numbers, how it was counted, and its errors against
// the nearest visible object of its model (for studying false positives).
std::string g_detections_csv;
// --bop-csv: the whole pipeline's detections in the BOP challenge's result
// format (scene_id = scene number, im_id 0, obj_id = 1 + model index; the
// pose of the model's file frame, R row-major, t in mm; time in seconds).
std::string g_bop_csv;

std::shared_ptr<const RecognitionDatabase> LoadOrBuild(const ObjectDatabase& objects, const std::string& cache_dir) {
  return bench::LoadOrBuildRecognitionDatabase(objects, g_db_options, cache_dir);
}

// Renders model `m` alone from camera pose X_OC (object at the origin) and
// returns its points in C, with optional Gaussian noise along the ray.
std::vector<Eigen::Vector3f> RenderView(const RenderScene& scene, const PinholeCamera& cam, const Pose3& X_OC,
                                        double sigma_m, std::uint64_t seed) {
  auto out = scene.Render(cam, X_OC, RenderOptions{1, false, false});
  if (!out.ok()) return {};
  if (sigma_m > 0) {
    NoiseOptions n;
    n.kind = NoiseKind::kGaussianRay;
    n.sigma_m = sigma_m;
    (void)ApplyDepthNoise(*out, cam, n, seed);
  }
  std::vector<Eigen::Vector3f> pts;
  for (const auto& p : DepthToCloud(out->depth, cam).points_C)
    if (std::isfinite(p.z())) pts.push_back(p);
  return pts;
}

struct ClassificationRun {
  int queries = 0, correct = 0;
  double range_noise_sum_m = 0;  // of the recognizer's estimates
  std::vector<std::vector<int>> confusion;  // [true][predicted]
  double seconds = 0;
  double accuracy() const { return queries ? static_cast<double>(correct) / queries : 0.0; }
};

// Classifies views of every model: `held_out` = a rotated viewpoint set,
// otherwise the template viewpoints. `stride` skips views for speed.
ClassificationRun Classify(const Recognizer& rec, const ObjectDatabase& objects, bool held_out, double sigma_m, int stride) {
  const auto& db = rec.database();
  const int n = objects.size();
  ClassificationRun run;
  run.confusion.assign(n, std::vector<int>(n, 0));
  Renderer renderer;
  std::vector<std::unique_ptr<RenderScene>> scenes;
  for (const auto& m : objects.models()) {
    auto s = renderer.CreateScene();
    (void)s->AddInstance(renderer.AddMesh(m.mesh).value(), Pose3::Identity(), 1);
    s->Commit();
    scenes.push_back(std::move(s));
  }
  // Held-out viewpoints: the template sphere turned by a fixed rotation.
  const Mat3 R_turn = RotationFromYawPitchRoll(0.37, 0.21, 0.53);
  struct Job {
    int model, view;
    Pose3 X_OC;
  };
  std::vector<Job> jobs;
  for (const auto& t : db.templates()) {
    if (t.view_index % stride) continue;
    Pose3 X = t.X_OT;
    if (held_out) {
      const Vec3 c = TemplateCentre(*objects.Find(db.models()[t.model_index].name));
      const Vec3 eye = c + R_turn * (t.X_OT.translation() - c);
      X = LookAt(eye, c);
    }
    jobs.push_back({t.model_index, t.view_index, X});
  }
  std::mutex mutex;
  const double t0 = bench::NowSeconds();
  ParallelFor(static_cast<int>(jobs.size()), 2, [&](int j) {
    const Job& job = jobs[j];
    const auto pts = RenderView(*scenes[job.model], db.options().templates.camera, job.X_OC, sigma_m, DeriveSeed(99, j));
    auto r = rec.Classify(pts, 1);
    const int predicted = (r.ok() && !r->ranking.empty()) ? r->ranking.front().model_index : -1;
    std::lock_guard lock(mutex);
    ++run.queries;
    if (r.ok()) run.range_noise_sum_m += r->range_noise_m;
    if (predicted == job.model) ++run.correct;
    if (predicted >= 0) ++run.confusion[job.model][predicted];
  });
  run.seconds = bench::NowSeconds() - t0;
  return run;
}

json ConfusionJson(const ClassificationRun& r, const ObjectDatabase& objects) {
  return {{"queries", r.queries}, {"accuracy", r.accuracy()}, {"confusion", r.confusion}, {"classes", objects.names()},
          {"seconds", r.seconds}};
}

// --- cluttered scenes ------------------------------------------------------

struct StageConfig {
  const char* name;
  bool grouping, icp, verification;
  bool vp_tree = true;  // false: PCL's classic pipeline (brute-force matching against every template)
};

// How --part scenes makes its scenes (flags --models, --noise, --objects,
// --distance). The defaults are the built-in protocol of the earlier runs.
struct SceneProtocol {
  int min_objects = 5, max_objects = 10;
  double min_distance_m = 1.0, max_distance_m = 1.3;  // camera from the look-at point above the table centre
  NoiseKind noise = NoiseKind::kStructuredLight;
  std::string models = "21 built-in classes";
};
SceneProtocol g_protocol;

// Per model, of the full pipeline.
struct ModelStats {
  int visible = 0, true_positives = 0, detections = 0, add_ok = 0, mssd_ok = 0;
};
// --no-symmetric-matching: match detections to objects by their origins
// alone, as the runs before the symmetry finder did.
bool g_symmetric_matching = true;

// ADD-S with the nearest moved sample, for any model with a symmetry.
double AddSError(const ModelRecord& m, const Pose3& X_est, const Pose3& X_true) {
  const auto& pts = m.samples_O.points_m;
  const size_t step = std::max<size_t>(1, pts.size() / 500);
  std::vector<Eigen::Vector3f> truth;
  for (size_t i = 0; i < pts.size(); i += step) truth.push_back((X_true.cast<float>() * pts[i]));
  if (m.symmetry.none() && !m.symmetric_about_z) {
    double sum = 0;
    int n = 0;
    for (size_t i = 0, k = 0; i < pts.size(); i += step, ++k, ++n) sum += ((X_est.cast<float>() * pts[i]) - truth[k]).norm();
    return n ? sum / n : 0;
  }
  PointIndex index(truth);
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < pts.size(); i += step, ++n) sum += std::sqrt(index.Nearest(X_est.cast<float>() * pts[i]).second);
  return n ? sum / n : 0;
}

struct SceneStats {
  std::vector<ModelStats> per_model;
  int gt_visible = 0, detections = 0, true_positives = 0;
  std::vector<double> rot_err_deg, trans_err_cm;
  int add_ok = 0;  // true positives with ADD(-S) < 10% of the diameter
  int adds_ok = 0;  // ADD-S (for every model with a symmetry found) < 10% of the diameter
  std::vector<double> mssd_over_diameter;  // per true positive, MSSD / diameter (BOP)
  // Why the false positives are false: the right model at an object with
  // fewer than 1,000 visible pixels (not counted as visible), a second
  // detection of an object already found, the wrong model at an object, or
  // no object near at all (table edges, fragments).
  int fp_barely_visible = 0, fp_duplicate = 0, fp_wrong_model = 0, fp_no_object = 0;
  std::vector<double> scene_ms;
  std::vector<double> cluster_noise_mm;  // estimated range noise per cluster (range_denoise.h)
  StageTimes stage_sum;
};

// Mean distance between the model's samples under two poses (ADD), or to the
// closest transformed sample (ADD-S, for symmetric objects).
double AddError(const ModelRecord& m, const Pose3& X_est, const Pose3& X_true) {
  const auto& pts = m.samples_O.points_m;
  const size_t step = std::max<size_t>(1, pts.size() / 500);
  std::vector<Eigen::Vector3f> truth;
  for (size_t i = 0; i < pts.size(); i += step) truth.push_back((X_true.cast<float>() * pts[i]));
  double sum = 0;
  int n = 0;
  if (m.symmetric_about_z) {
    PointIndex index(truth);
    for (size_t i = 0; i < pts.size(); i += step, ++n) sum += std::sqrt(index.Nearest(X_est.cast<float>() * pts[i]).second);
  } else {
    for (size_t i = 0, k = 0; i < pts.size(); i += step, ++k, ++n) sum += ((X_est.cast<float>() * pts[i]) - truth[k]).norm();
  }
  return n ? sum / n : 0;
}

double RotationErrorDeg(const ModelRecord& m, const Pose3& a, const Pose3& b) {
  if (m.symmetric_about_z) {  // only the axis is observable
    const double c = std::clamp(a.linear().col(2).dot(b.linear().col(2)), -1.0, 1.0);
    return std::acos(c) * 180 / M_PI;
  }
  return RotationAngle(a.linear(), b.linear()) * 180 / M_PI;
}

const std::vector<StageConfig> kStageConfigs = {{"vp_tree", false, false, false},
                                               {"+grouping", true, false, false},
                                               {"+icp", true, true, false},
                                               {"+verification", true, true, true}};
// The baseline: the same stages without the VP-Tree, against the tree.
const std::vector<StageConfig> kBaselineConfigs = {{"vp_tree+grouping+icp", true, true, false, true},
                                                   {"classic:grouping+icp", true, true, false, false},
                                                   {"vp_tree+grouping+icp+verification", true, true, true, true},
                                                   {"classic:grouping+icp+verification", true, true, true, false}};

json RunScenes(const std::shared_ptr<const RecognitionDatabase>& db, const ObjectDatabase& objects, int num_scenes,
               const std::vector<StageConfig>& configs) {
  std::vector<std::unique_ptr<Recognizer>> recognizers;
  for (const auto& c : configs) {
    RecognizerOptions o = g_recognizer_options;
    o.use_grouping = c.grouping;
    o.use_icp = c.icp;
    o.use_verification = c.verification;
    o.use_vp_tree = c.vp_tree;
    recognizers.push_back(Recognizer::Create(db, objects, o).value());
  }
  std::vector<SceneStats> stats(configs.size());
  std::ofstream csv;
  std::vector<Eigen::Vector3f> centroids_O;  // per model: of its surface samples, for the CSV
  for (const ModelRecord& m : db->models()) {
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    for (const auto& p : m.samples_O.points_m) c += p;
    centroids_O.push_back(c / static_cast<float>(std::max<size_t>(1, m.samples_O.points_m.size())));
  }
  std::ofstream bop;
  if (!g_bop_csv.empty()) {
    bop.open(g_bop_csv);
    bop << "scene_id,im_id,obj_id,score,R,t,time\n";
  }
  if (!g_detections_csv.empty()) {
    csv.open(g_detections_csv);
    csv << "config,scene,model,outcome,score,support_fraction,continuation,vp_tree_score,icp_rmse_m,centroid_dist_m,origin_dist_m,rot_deg,penetration_m,axis_x,axis_y,axis_z\n";
  }
  const PinholeCamera cam;
  const SceneProtocol& pr = g_protocol;
  NoiseOptions noise = pr.noise == NoiseKind::kKinect ? NoiseOptions::Kinect() : NoiseOptions{};
  noise.kind = pr.noise;
  for (auto& st : stats) st.per_model.assign(db->models().size(), {});
  std::vector<std::vector<Pose3>> motions;        // per model: its symmetry motions
  std::vector<std::vector<Eigen::Vector3f>> mssd_points;  // per model: 300 surface samples for MSSD
  for (const ModelRecord& m : db->models()) {
    motions.push_back(m.symmetry.Motions(36));
    std::vector<Eigen::Vector3f> pts;
    const size_t step = std::max<size_t>(1, m.samples_O.points_m.size() / 300);
    for (size_t i = 0; i < m.samples_O.points_m.size(); i += step) pts.push_back(m.samples_O.points_m[i]);
    mssd_points.push_back(std::move(pts));
  }
  const std::vector<Pose3> no_motion{Pose3::Identity()};
  const auto match_distance = [&](int model, const Pose3& X_est, const Pose3& X_true) {
    return SymmetricOriginDistance(g_symmetric_matching ? motions[model] : no_motion, X_est, X_true);
  };
  for (int s = g_scene_offset; s < g_scene_offset + num_scenes; ++s) {
    RandomEngine rng = MakeEngine(2024, s);
    std::uniform_real_distribution<double> u(0, 1);
    SceneGeneratorOptions so;
    so.seed = 5000 + s;
    so.num_objects = pr.min_objects + static_cast<int>(rng() % (pr.max_objects - pr.min_objects + 1));
    auto scene = GenerateScene(objects, so);
    if (!scene.ok()) continue;
    auto sr = SceneRenderer::Create(*scene, objects).value();
    // The three draws stay in one call, as in the runs recorded before the
    // protocol flags: the order they are evaluated in decides the scenes.
    const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.05), pr.min_distance_m + (pr.max_distance_m - pr.min_distance_m) * u(rng),
                                       2 * M_PI * u(rng), (35 + 20 * u(rng)) * M_PI / 180);
    auto out = sr->Render(cam, X_WC, RenderOptions{2, true, true}, noise, DeriveSeed(7, s)).value();
    // Ground truth: objects with at least 1000 visible pixels.
    std::map<int, int> pixels;
    for (auto l : out.labels.labels) ++pixels[l];
    struct Gt {
      int model;
      Pose3 X_CO;
    };
    std::vector<Gt> gt, barely;  // visible (>= 1000 px), and seen but below that
    for (size_t i = 0; i < scene->objects.size(); ++i) {
      const int px = pixels[Scene::LabelOfObject(static_cast<int>(i))];
      const Gt g{db->ModelIndex(scene->objects[i].model), X_WC.inverse() * scene->objects[i].X_WO};
      if (px >= 1000) gt.push_back(g);
      else if (px > 0) barely.push_back(g);
    }
    // The full pipeline first: a Recognize right after others on the same
    // image runs on warm caches and measured ~15 % faster than a first call.
    for (size_t c = configs.size(); c-- > 0;) {
      auto result = recognizers[c]->Recognize(out.depth, cam);
      if (!result.ok()) continue;
      SceneStats& st = stats[c];
      if (bop.is_open() && c + 1 == configs.size())
        for (const Detection& d : result->detections) {
          const Mat3 R = d.X_CM.linear();
          const Vec3 t = 1000.0 * d.X_CM.translation();
          char row[512];
          std::snprintf(row, sizeof row, "%d,0,%d,%.6f,%.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f %.9f,%.4f %.4f %.4f,%.4f\n",
                        s, d.model_index + 1, d.score, R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                        R(2, 1), R(2, 2), t.x(), t.y(), t.z(), result->times.total_ms / 1000);
          bop << row;
        }
      st.gt_visible += static_cast<int>(gt.size());
      st.detections += static_cast<int>(result->detections.size());
      st.scene_ms.push_back(result->times.total_ms);
      st.stage_sum.segmentation_ms += result->times.segmentation_ms;
      st.stage_sum.features_ms += result->times.features_ms;
      st.stage_sum.vp_tree_ms += result->times.vp_tree_ms;
      st.stage_sum.grouping_ms += result->times.grouping_ms;
      st.stage_sum.icp_ms += result->times.icp_ms;
      st.stage_sum.verification_ms += result->times.verification_ms;
      for (const ClusterRanking& cl : result->clusters) st.cluster_noise_mm.push_back(1000 * cl.range_noise_m);
      std::vector<char> used(gt.size(), 0);
      const auto log_detection = [&](const Detection& d, const char* outcome) {
        if (!csv.is_open()) return;
        // The nearest visible object of the same model, by the distance of the samples' centroids.
        const ModelRecord& m = db->models()[d.model_index];
        const Eigen::Vector3f& c_O = centroids_O[d.model_index];
        double best_c = 1e9, best_o = 1e9, best_rot = -1;
        Eigen::Vector3d axis_O = Eigen::Vector3d::Zero();  // of the error rotation, in the true object frame
        for (const Gt& g : gt) {
          if (g.model != d.model_index) continue;
          const double dc = ((g.X_CO.cast<float>() * c_O) - (d.X_CO.cast<float>() * c_O)).norm();
          if (dc >= best_c) continue;
          best_c = dc;
          best_o = (g.X_CO.translation() - d.X_CO.translation()).norm();
          best_rot = RotationErrorDeg(m, d.X_CO, g.X_CO);
          axis_O = Eigen::AngleAxisd(g.X_CO.linear().transpose() * d.X_CO.linear()).axis();
        }
        csv << configs[c].name << ',' << s << ',' << d.model << ',' << outcome << ',' << d.score << ','
            << d.support_fraction << ',' << d.continuation << ',' << d.vp_tree_score << ',' << d.icp_rmse_m << ','
            << best_c << ',' << best_o << ',' << best_rot << ',' << d.table_penetration_m << ',' << axis_O.x() << ',' << axis_O.y() << ','
            << axis_O.z() << '\n';
      };
      for (const Gt& g : gt) ++st.per_model[g.model].visible;
      for (const Detection& d : result->detections) ++st.per_model[d.model_index].detections;
      for (const Detection& d : result->detections) {  // best score first
        const ModelRecord& m = db->models()[d.model_index];
        const double gate = std::max(0.05, 0.25 * m.diameter_m);
        int best = -1;
        double best_dist = gate;
        for (size_t g = 0; g < gt.size(); ++g) {
          if (used[g] || gt[g].model != d.model_index) continue;
          const double dist = match_distance(d.model_index, d.X_CO, gt[g].X_CO);
          if (dist < best_dist) best_dist = dist, best = static_cast<int>(g);
        }
        if (best < 0) {
          const auto near = [&](const std::vector<Gt>& objs, bool same_model) {
            for (const Gt& g : objs) {
              if (same_model && g.model != d.model_index) continue;
              if (match_distance(same_model ? d.model_index : g.model, d.X_CO, g.X_CO) < gate) return true;
            }
            return false;
          };
          const char* outcome = "fp_no_object";
          if (near(barely, true)) ++st.fp_barely_visible, outcome = "fp_barely_visible";
          else if (near(gt, true)) ++st.fp_duplicate, outcome = "fp_duplicate";
          else if (near(gt, false) || near(barely, false)) ++st.fp_wrong_model, outcome = "fp_wrong_model";
          else ++st.fp_no_object;
          log_detection(d, outcome);
          continue;
        }
        log_detection(d, "tp");
        used[best] = 1;
        ++st.true_positives;
        st.trans_err_cm.push_back(100 * best_dist);
        st.rot_err_deg.push_back(std::min(RotationErrorDeg(m, d.X_CO, gt[best].X_CO),
                                          SymmetricRotationError(motions[d.model_index], d.X_CO, gt[best].X_CO) * 180 / M_PI));
        ++st.per_model[d.model_index].true_positives;
        if (AddError(m, d.X_CO, gt[best].X_CO) < 0.1 * m.diameter_m) ++st.add_ok, ++st.per_model[d.model_index].add_ok;
        if (AddSError(m, d.X_CO, gt[best].X_CO) < 0.1 * m.diameter_m) ++st.adds_ok;
        const double mssd = MssdError(mssd_points[d.model_index], motions[d.model_index], d.X_CO, gt[best].X_CO);
        st.mssd_over_diameter.push_back(mssd / m.diameter_m);
        if (mssd < 0.1 * m.diameter_m) ++st.per_model[d.model_index].mssd_ok;
      }
    }
    std::printf("  scene %2d: %zu objects, %zu visible\n", s, scene->objects.size(), gt.size());
    std::fflush(stdout);
  }
  json out;
  std::printf("\n%-15s %9s %9s %12s %12s %10s %10s\n", "stage", "precision", "recall", "median rot", "median trans",
              "ADD<10%", "median ms");
  for (size_t c = 0; c < configs.size(); ++c) {
    const SceneStats& st = stats[c];
    const double precision = st.detections ? static_cast<double>(st.true_positives) / st.detections : 0;
    const double recall = st.gt_visible ? static_cast<double>(st.true_positives) / st.gt_visible : 0;
    const double add = st.true_positives ? static_cast<double>(st.add_ok) / st.true_positives : 0;
    const double med_r = bench::Median(st.rot_err_deg), med_t = bench::Median(st.trans_err_cm);
    // BOP: MSSD recall, the share of visible objects found with MSSD below
    // a threshold, averaged over thresholds of 5 ... 50 % of the diameter.
    double ar_mssd = 0, mssd10 = 0;
    for (int k = 1; k <= 10; ++k) {
      int below = 0;
      for (double e : st.mssd_over_diameter) below += e < 0.05 * k;
      ar_mssd += st.gt_visible ? static_cast<double>(below) / st.gt_visible / 10 : 0;
      if (k == 2) mssd10 = st.true_positives ? static_cast<double>(below) / st.true_positives : 0;
    }
    const double adds = st.true_positives ? static_cast<double>(st.adds_ok) / st.true_positives : 0;
    // Objects with 1-999 visible pixels as "don't care": a detection of one
    // counts neither way.
    const int counted = st.detections - st.fp_barely_visible;
    const double precision_dont_care = counted ? static_cast<double>(st.true_positives) / counted : 0;
    std::printf("%-15s %9.3f %9.3f %10.1f° %10.2fcm %10.3f %10.0f   false positives: %d barely visible, %d duplicate, "
                "%d wrong model, %d no object\n",
                configs[c].name, precision, recall, med_r, med_t, add, bench::Median(st.scene_ms), st.fp_barely_visible,
                st.fp_duplicate, st.fp_wrong_model, st.fp_no_object);
    const double noise_mm = bench::Median(st.cluster_noise_mm);
    std::printf("%-15s median estimated range noise of the clusters: %.2f mm; ADD-S<10%% %.3f, MSSD<10%% %.3f "
                "(of true positives), BOP AR_MSSD %.3f; precision with barely visible objects as don't-care %.3f\n",
                "", noise_mm, adds, mssd10, ar_mssd, precision_dont_care);
    const double n = std::max<size_t>(1, st.scene_ms.size());
    out[configs[c].name] = {{"precision", precision},
                            {"recall", recall},
                            {"true_positives", st.true_positives},
                            {"detections", st.detections},
                            {"visible_objects", st.gt_visible},
                            {"false_positives",
                             {{"right_model_at_barely_visible_object", st.fp_barely_visible},
                              {"duplicate", st.fp_duplicate},
                              {"wrong_model", st.fp_wrong_model},
                              {"no_object_near", st.fp_no_object}}},
                            {"median_rotation_error_deg", med_r},
                            {"median_translation_error_cm", med_t},
                            {"add_under_10pct_of_diameter", add},
                            {"adds_under_10pct_of_diameter", adds},
                            {"mssd_under_10pct_of_diameter", mssd10},
                            {"bop_ar_mssd", ar_mssd},
                            {"precision_barely_visible_dont_care", precision_dont_care},
                            {"median_scene_ms", bench::Median(st.scene_ms)},
                            {"median_cluster_range_noise_mm", noise_mm},
                            {"mean_stage_ms",
                             {{"segmentation", st.stage_sum.segmentation_ms / n},
                              {"features", st.stage_sum.features_ms / n},
                              {"vp_tree", st.stage_sum.vp_tree_ms / n},
                              {"grouping", st.stage_sum.grouping_ms / n},
                              {"icp", st.stage_sum.icp_ms / n},
                              {"verification", st.stage_sum.verification_ms / n}}}};
  }
  // Per model, the whole pipeline (the last configuration).
  const SceneStats& full = stats.back();
  std::printf("\n%s per model:\n  %-24s %8s %6s %10s %10s %8s %9s  %s\n", configs.back().name, "model", "visible",
              "found", "detections", "precision", "ADD<10%", "MSSD<10%", "symmetry");
  json per_model = json::object();
  for (size_t m = 0; m < db->models().size(); ++m) {
    const ModelStats& ms = full.per_model[m];
    const double precision = ms.detections ? static_cast<double>(ms.true_positives) / ms.detections : 0;
    std::printf("  %-24s %8d %6d %10d %10.3f %8d %9d  %s\n", db->models()[m].name.c_str(), ms.visible,
                ms.true_positives, ms.detections, precision, ms.add_ok, ms.mssd_ok,
                db->models()[m].symmetry.Describe().c_str());
    per_model[db->models()[m].name] = {{"visible", ms.visible},
                                       {"true_positives", ms.true_positives},
                                       {"detections", ms.detections},
                                       {"add_under_10pct_of_diameter", ms.add_ok},
                                       {"mssd_under_10pct_of_diameter", ms.mssd_ok},
                                       {"symmetry", db->models()[m].symmetry.Describe()}};
  }
  out["per_model"] = per_model;
  out["scenes"] = num_scenes;
  char protocol[768];
  std::snprintf(protocol, sizeof protocol,
                "%d-%d random objects (%s) settled on a 1.6 x 1.0 m table, camera %.2f-%.2f m from the table centre "
                "at 35-55 deg elevation and a random azimuth, %s noise; an object counts as visible with >= 1000 "
                "pixels; a detection is a true positive when its model matches a visible object whose origin lies "
                "within max(5 cm, diameter/4) of the detected one%s",
                pr.min_objects, pr.max_objects, pr.models.c_str(), pr.min_distance_m, pr.max_distance_m,
                NoiseKindName(pr.noise),
                g_symmetric_matching ? " or of one of its symmetric twins (symmetries found from the mesh)" : "");
  out["protocol"] = protocol;
  return out;
}

// --- scaling ------------------------------------------------------------------

json RunScaling(const std::string& cache_dir, int queries) {
  json out = json::array();
  std::printf("\n%-8s %10s %14s %16s %8s\n", "models", "templates", "vp-tree ms", "brute-force ms", "speed-up");
  for (int n : {5, 10, 21}) {
    const ObjectDatabase objects = bench::DissertationClasses(n);
    auto db = LoadOrBuild(objects, cache_dir);
    // All template descriptors stacked, for brute-force matching.
    Eigen::Index rows = 0;
    for (const auto& t : db->templates()) rows += t.features.descriptors.rows();
    Eigen::MatrixXf all(rows, db->tree().descriptor_dim());
    Eigen::Index r = 0;
    for (const auto& t : db->templates()) {
      all.middleRows(r, t.features.descriptors.rows()) = t.features.descriptors;
      r += t.features.descriptors.rows();
    }
    const Eigen::VectorXf norms = all.rowwise().squaredNorm();
    std::vector<double> vt, bt;
    for (int q = 0; q < queries; ++q) {
      const auto& query = db->templates()[(q * 37) % db->templates().size()].features.descriptors;
      double t0 = bench::NowSeconds();
      (void)db->tree().Query(query, 10);
      vt.push_back(bench::NowSeconds() - t0);
      t0 = bench::NowSeconds();
      // Brute force: every query descriptor against every template descriptor.
      const Eigen::MatrixXf d = (-2.0f * (query * all.transpose())).rowwise() + norms.transpose();
      volatile Eigen::Index sink = 0;
      for (Eigen::Index k = 0; k < d.rows(); ++k) {
        Eigen::Index best;
        d.row(k).minCoeff(&best);
        sink = sink + best;
      }
      bt.push_back(bench::NowSeconds() - t0);
    }
    const double v = bench::Median(vt) * 1e3, b = bench::Median(bt) * 1e3;
    std::printf("%-8d %10zu %14.3f %16.2f %7.0fx\n", n, db->templates().size(), v, b, b / v);
    out.push_back({{"models", n}, {"templates", db->templates().size()}, {"descriptors", rows},
                   {"vp_tree_query_ms", v}, {"brute_force_ms", b}, {"speed_up", b / v}});
  }
  return out;
}

}  // namespace
}  // namespace vantage

int main(int argc, char** argv) {
  using namespace vantage;
  std::string part = "all", json_path, cache = "bench-cache";
  bool quick = false, full_only = false, no_alternative_flips = false, no_denoise = false, denoise_planar = false;
  std::optional<int> scenes_flag;
  int baseline_scenes = 10;
  auto& ro = g_recognizer_options;
  auto& alt = ro.pose_alternatives;
  auto& ver = ro.verification;
  auto& den = ro.range_denoise;

  CLI::App app{
      "bench_recognition: the static recognition experiments of the dissertation's chapter 4 (Fig. 4.4, "
      "Fig. 4.5), cluttered tabletop scenes, VP-Tree scaling and PCL's classic pipeline as a baseline."};
  app.add_option("--part", part,
                 "confusion (Fig. 4.4), noise (Fig. 4.5), scenes, scaling, baseline (not in all) or all")
      ->check(CLI::IsMember({"confusion", "noise", "scenes", "scaling", "baseline", "all"}))
      ->capture_default_str();
  app.add_option("--json", json_path, "Write the results as JSON to FILE");
  app.add_option("--db-cache", cache, "Directory where trained databases are cached")->capture_default_str();
  app.add_flag("--quick", quick, "Fewer queries and scenes");
  app.add_option("--scenes", scenes_flag, "Cluttered scenes of --part scenes (default: 50, or 10 with --quick)");
  app.add_option("--scene-offset", g_scene_offset,
                 "Number the scenes from here (0 = the reported test set; tune parameters on another range)")
      ->capture_default_str();
  app.add_flag("--full-only", full_only, "--part scenes: only the whole pipeline (for timing experiments)");
  app.add_option("--baseline-scenes", baseline_scenes, "Scenes of --part baseline")->capture_default_str();
  std::string models_dir, noise_name = "structured-light";
  double models_scale = 1.0;
  std::vector<int> objects_range;
  std::vector<double> distance_range;
  app.add_option("--models", models_dir, "Mesh directory to benchmark instead of the built-in classes (their own frames)");
  app.add_option("--scale", models_scale, "Scale of the --models mesh files (0.001 for millimetres)")->capture_default_str();
  app.add_option("--noise", noise_name, "--part scenes: sensor noise (structured-light or kinect)")->capture_default_str();
  app.add_option("--objects", objects_range, "--part scenes: objects per scene, MIN MAX (default 5 10)")->expected(2);
  app.add_option("--distance", distance_range, "--part scenes: camera distance, MIN MAX metres (default 1.0 1.3)")
      ->expected(2);
  bool quantize_descriptors = false;
  app.add_flag("--quantize-descriptors", quantize_descriptors,
               "Store 8-bit descriptors in the database (the size experiment; its own cached database)");
  bool no_symmetry = false;
  app.add_flag("--no-symmetry", no_symmetry, "Train without looking for symmetries (an ablation; its own cached database)");
  bool no_symmetric_matching = false;
  app.add_flag("--no-symmetric-matching", no_symmetric_matching,
               "--part scenes: match detections by the object's origin alone, not up to its symmetries");
  app.add_option("--bop-csv", g_bop_csv,
                 "--part scenes: write the whole pipeline's detections in the BOP challenge's result CSV format");
  app.add_option("--detections-csv", g_detections_csv,
                 "Write every detection of every pipeline configuration, how it was counted and its errors, to FILE");
  const char* db_group = "Database (trained once, then loaded from --db-cache)";
  app.add_option("--tree-seed", g_db_options.tree.seed,
                 "The VP-Tree's k-means seed (the cache does not key on it: use another --db-cache per seed)")
      ->capture_default_str()
      ->group(db_group);
  app.add_option("--smoothing", g_db_options.features.smoothing_radius_m,
                 "Surface smoothing radius of the features, metres (one cached database per value)")
      ->capture_default_str()
      ->group(db_group);
  const char* rec_group = "Recognizer (experiments; the defaults are RecognizerOptions')";
  app.add_option("--threads", ro.num_threads, "Threads of one recognizer call")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--icp-points", ro.icp_max_points, "Cluster points used by ICP (an even subset)")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--top-templates", ro.top_templates, "Templates per cluster turned into pose hypotheses")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--icp-shrink", ro.icp.shrink_per_iteration, "Factor applied to ICP's inlier distance each iteration")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--icp-iterations", ro.icp.max_iterations, "ICP iterations per hypothesis")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--query-keypoints", ro.query_max_keypoints,
                 "Keypoints described per cluster (0 = as many as the templates have)")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--min-support", ver.min_support_fraction,
                 "Verification: least support / rendered pixels of a detection")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--occlusion-weight", ver.occlusion_weight, "Verification: weight w of the occlusion in the score")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--max-overlap", ver.max_overlap,
                 "Verification: largest overlap of two detections, of the smaller one")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--max-continuation", ver.max_continuation,
                 "Verification: share of the edges that may continue (1 = test off)")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--continuity-step", ver.continuity_step_m,
                 "Verification: largest depth step of a smooth surface per 2 pixels, metres")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--max-penetration", ver.max_table_penetration_m,
                 "Verification: largest depth below the table plane, metres (1e9 = test off)")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--alternatives", alt.max_alternatives, "Turned pose alternatives tried per detection (0 = off)")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--alternative-yaw-steps", alt.yaw_steps,
                 "Pose alternatives: turns about the object's z axis, 360 deg / N apart (0 = none)")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--alternative-min-gain", alt.min_gain_fraction,
                 "Pose alternatives: an alternative must explain this fraction of the points more")
      ->capture_default_str()
      ->group(rec_group);
  app.add_flag("--no-alternative-flips", no_alternative_flips, "Pose alternatives: no 180 deg flips about x and y")
      ->group(rec_group);
  app.add_flag("--no-denoise", no_denoise, "Do not measure and smooth the range noise of the queries")
      ->group(rec_group);
  app.add_option("--denoise-trigger", den.trigger_sigma_m,
                 "Smooth only when the estimated range noise exceeds this, metres")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--denoise-target", den.target_sigma_m, "The range noise left after smoothing, metres")
      ->capture_default_str()
      ->group(rec_group);
  app.add_option("--denoise-max-radius", den.max_radius_m, "Lateral smoothing radius cap, metres")
      ->capture_default_str()
      ->group(rec_group);
  app.add_flag("--denoise-planar", denoise_planar,
               "Smooth with planes (less variance) rather than paraboloids (keep curvature)")
      ->group(rec_group);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const int num_scenes = scenes_flag.value_or(quick ? 10 : 50);
  g_symmetric_matching = !no_symmetric_matching;
  if (no_symmetry) g_db_options.symmetry.tolerance_fraction = g_db_options.symmetry.min_tolerance_m = 0;
  g_db_options.quantize_descriptors = quantize_descriptors;
  if (auto k = ParseNoiseKind(noise_name); k.ok()) g_protocol.noise = *k;
  else return std::fprintf(stderr, "--noise: %s\n", k.status().message().c_str()), 2;
  if (!objects_range.empty()) {
    g_protocol.min_objects = objects_range[0], g_protocol.max_objects = objects_range[1];
    if (g_protocol.min_objects < 1 || g_protocol.max_objects < g_protocol.min_objects)
      return std::fprintf(stderr, "--objects: need 1 <= MIN <= MAX\n"), 2;
  }
  if (!distance_range.empty()) {
    g_protocol.min_distance_m = distance_range[0], g_protocol.max_distance_m = distance_range[1];
    if (!(g_protocol.min_distance_m > 0.2 && g_protocol.max_distance_m >= g_protocol.min_distance_m))
      return std::fprintf(stderr, "--distance: need 0.2 < MIN <= MAX\n"), 2;
  }
  bool all = part == "all";
  alt.flips = !no_alternative_flips;
  den.enabled = !no_denoise;
  den.quadratic_fit = !denoise_planar;

  nlohmann::json out;
  out["bench"] = "recognition";
  out["recognizer"] = {{"icp_max_points", g_recognizer_options.icp_max_points},
                       {"top_templates", g_recognizer_options.top_templates},
                       {"icp_shrink_per_iteration", g_recognizer_options.icp.shrink_per_iteration},
                       {"icp_max_iterations", g_recognizer_options.icp.max_iterations},
                       {"query_max_keypoints", g_recognizer_options.query_max_keypoints},
                       {"min_support_fraction", g_recognizer_options.verification.min_support_fraction},
                       {"occlusion_weight", g_recognizer_options.verification.occlusion_weight},
                       {"max_overlap", g_recognizer_options.verification.max_overlap},
                       {"max_continuation", g_recognizer_options.verification.max_continuation},
                       {"continuity_step_m", g_recognizer_options.verification.continuity_step_m},
                       {"max_table_penetration_m", g_recognizer_options.verification.max_table_penetration_m},
                       {"pose_alternatives",
                        {{"max_alternatives", g_recognizer_options.pose_alternatives.max_alternatives},
                         {"yaw_steps", g_recognizer_options.pose_alternatives.yaw_steps},
                         {"flips", g_recognizer_options.pose_alternatives.flips},
                         {"min_gain_fraction", g_recognizer_options.pose_alternatives.min_gain_fraction}}},
                       {"num_threads", g_recognizer_options.num_threads},
                       {"range_denoise",
                        {{"enabled", g_recognizer_options.range_denoise.enabled},
                         {"trigger_sigma_m", g_recognizer_options.range_denoise.trigger_sigma_m},
                         {"target_sigma_m", g_recognizer_options.range_denoise.target_sigma_m},
                         {"max_radius_m", g_recognizer_options.range_denoise.max_radius_m}}}};
  out["scene_offset"] = g_scene_offset;
  out["machine"] = bench::Machine();
  out["feature_smoothing_radius_m"] = g_db_options.features.smoothing_radius_m;
  ObjectDatabase objects;
  if (models_dir.empty()) {
    objects = bench::DissertationClasses();
  } else {
    MeshImportOptions mo;
    mo.scale = models_scale;
    auto loaded = LoadObjectDirectory(models_dir, mo);
    if (!loaded.ok()) return std::fprintf(stderr, "--models: %s\n", loaded.status().ToString().c_str()), 2;
    objects = std::move(loaded).value();
    g_protocol.models = std::to_string(objects.size()) + " models of " + models_dir;
    if (all) part = "scenes", all = false;  // the classification parts are the built-in database's
  }
  out["models"] = g_protocol.models;
  auto db = LoadOrBuild(objects, cache);
  auto rec = Recognizer::Create(db, objects, g_recognizer_options).value();
  const int stride = quick ? 4 : 1;

  if (all || part == "confusion") {
    std::printf("\nclass accuracy (%zu templates)\n", db->templates().size());
    const auto own = Classify(*rec, objects, false, 0.0, stride);
    std::printf("  template views as queries: %.3f (%d queries, %.0f s)\n", own.accuracy(), own.queries, own.seconds);
    const auto held = Classify(*rec, objects, true, 0.0, stride);
    std::printf("  held-out views:            %.3f (%d queries, %.0f s)\n", held.accuracy(), held.queries, held.seconds);
    out["confusion"]["template_views"] = ConfusionJson(own, objects);
    out["confusion"]["held_out_views"] = ConfusionJson(held, objects);
  }
  if (all || part == "noise") {
    std::printf(
        "\nclass accuracy against Gaussian noise along the ray\n  sigma [cm]   template views   held-out views   "
        "estimated sigma [cm]\n");
    for (double sigma_cm : {0.05, 0.1, 0.5, 1.0, 5.0}) {
      const auto own = Classify(*rec, objects, false, sigma_cm / 100, 2 * stride);
      const auto held = Classify(*rec, objects, true, sigma_cm / 100, 2 * stride);
      const double estimated_cm = 100 * (own.range_noise_sum_m + held.range_noise_sum_m) /
                                  std::max(1, own.queries + held.queries);
      std::printf("  %10.2f %16.3f %16.3f %22.3f\n", sigma_cm, own.accuracy(), held.accuracy(), estimated_cm);
      std::fflush(stdout);
      out["noise"].push_back({{"sigma_cm", sigma_cm},
                              {"template_views_accuracy", own.accuracy()},
                              {"held_out_accuracy", held.accuracy()},
                              {"estimated_sigma_cm", estimated_cm},
                              {"queries", own.queries + held.queries}});
    }
  }
  if (all || part == "scenes") {
    std::printf("\ncluttered scenes (%d)\n", num_scenes);
    // --full-only: just the whole pipeline (for timing experiments).
    const auto configs = full_only ? std::vector<StageConfig>{kStageConfigs.back()} : kStageConfigs;
    out["scenes"] = RunScenes(db, objects, num_scenes, configs);
  }
  if (part == "baseline") {  // not in "all": brute-force matching takes seconds per cluster
    const int n = baseline_scenes;
    std::printf("\nbaseline: PCL's classic pipeline (no VP-Tree) against the VP-Tree, %d scenes\n", n);
    out["baseline"] = RunScenes(db, objects, n, kBaselineConfigs);
  }
  if (all || part == "scaling") out["scaling"] = RunScaling(cache, quick ? 20 : 100);

  if (!json_path.empty()) {
    std::ofstream(json_path) << out.dump(2) << "\n";
    std::printf("\nwrote %s\n", json_path.c_str());
  }
  return 0;
}
