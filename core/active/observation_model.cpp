#include "core/active/observation_model.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

#include "core/common/binary_io.h"
#include "core/common/fnv1a.h"
#include "core/common/parallel.h"
#include "core/common/random.h"
#include "core/recognition/features.h"
#include "core/recognition/recognizer.h"
#include "core/recognition/segmentation.h"
#include "core/recognition/templates.h"
#include "core/render/renderer.h"

namespace vantage {
namespace {
constexpr const char* kMagic = "vantage-observation-model";

Mat3 CameraRotationLookingFrom(const Vec3& dir) { return LookAt(dir, Vec3::Zero(), Vec3::UnitZ()).linear(); }
}  // namespace

NoiseOptions ObservationModelOptions::DefaultSensorNoise() {
  NoiseOptions n;
  n.kind = NoiseKind::kStructuredLight;
  n.max_incidence_rad = 1.35;  // ≈ 77°: grazing returns drop out
  return n;
}

SensorOptions ObservationModelOptions::sensor() const {
  SensorOptions s;
  s.occlusion = occlusion;
  s.min_features = min_features;
  return s;
}

Status ObservationModelOptions::Validate() const {
  if (num_fine_viewpoints < 4 || num_fine_viewpoints > 4096)
    return InvalidArgument("observation_model.num_fine_viewpoints must be in 4..4096");
  if (samples < 1 || samples > 1000) return InvalidArgument("observation_model.samples must be in 1..1000");
  if (!(radius_m > 0)) return InvalidArgument("observation_model.radius_m must be > 0");
  if (min_features < 1) return InvalidArgument("observation_model.min_features must be >= 1");
  if (num_threads < 1) return InvalidArgument("observation_model.num_threads must be >= 1");
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  VANTAGE_RETURN_IF_ERROR(noise.Validate());
  VANTAGE_RETURN_IF_ERROR(range_denoise.Validate());
  return occlusion.Validate();
}

std::string NominalObservationModel::Key(const RecognitionDatabase& db, const ObservationModelOptions& o) {
  Fnv1a k;
  k.Pod<std::int32_t>(kFormatVersion);
  // The database the detector ranks against: its models, templates, options and tree.
  for (const auto& m : db.models()) k.String(m.name);
  k.Pod<std::uint64_t>(db.templates().size());
  WriteFields(k, db.options());
  k.Pod<std::int32_t>(db.tree().num_nodes());
  k.Pod<std::int32_t>(db.tree().branching());
  WriteFields(k, o);
  return k.Hex();
}

void NominalObservationModel::InitViews() {
  directions_O_ = FibonacciDirections(options_.num_fine_viewpoints);
}

Mat3 NominalObservationModel::R_OV(int v) const { return CameraRotationLookingFrom(directions_O_[v]); }

int NominalObservationModel::NearestView(const Vec3& dir_O) const {
  const Vec3 d = dir_O.normalized();
  int best = 0;
  double best_dot = -std::numeric_limits<double>::infinity();
  for (int v = 0; v < num_views(); ++v) {
    const double dot = d.dot(directions_O_[v]);
    if (dot > best_dot) best_dot = dot, best = v;
  }
  return best;
}

Result<std::array<DetectorReading, kNumOcclusionStates>> ReadEveryOcclusionState(
    const std::vector<Eigen::Vector3f>& points_C, const RecognitionDatabase& db, const ObservationModelOptions& options) {
  // One thread per rendering: the learner runs renderings in parallel instead.
  VANTAGE_ASSIGN_OR_RETURN(DescribedQuery q, DescribeQuery(points_C, db, options.range_denoise, 1));
  const ImageExtent extent = ComputeImageExtent(q.points_C);
  std::array<DetectorReading, kNumOcclusionStates> out;
  for (int psi = 0; psi < kNumOcclusionStates; ++psi) {
    std::vector<int> rows;  // the keypoints outside ψ's occluded region
    for (int i = 0; i < q.features.size(); ++i)
      if (!InOccludedRegion(q.features.keypoints[i], psi, extent, options.occlusion.cut_fraction)) rows.push_back(i);
    VANTAGE_ASSIGN_OR_RETURN(out[psi], ReadDetector(psi, options.min_features,
                                                    [&] { return RankDescribedRows(q.features, rows, db.tree()); }));
  }
  return out;
}

Result<NominalObservationModel> NominalObservationModel::Build(const RecognitionDatabase& db,
                                                               const ObjectDatabase& objects,
                                                               const ObservationModelOptions& options,
                                                               const std::function<void(int, int)>& progress) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  const auto t0 = std::chrono::steady_clock::now();
  NominalObservationModel out;
  out.options_ = options;
  out.key_ = Key(db, options);
  out.InitViews();
  Renderer renderer;
  std::vector<std::unique_ptr<RenderScene>> scenes;
  std::vector<Vec3> centres;
  for (const auto& m : db.models()) {
    const ObjectModel* model = objects.Find(m.name);
    if (!model) return NotFound("observation model: database model '" + m.name + "' has no mesh in the object database");
    VANTAGE_ASSIGN_OR_RETURN(int mesh, renderer.AddMesh(model->mesh));
    auto scene = renderer.CreateScene();
    VANTAGE_RETURN_IF_ERROR(scene->AddInstance(mesh, Pose3::Identity(), 1).status());
    scene->Commit();
    scenes.push_back(std::move(scene));
    centres.push_back(TemplateCentre(*model));
    out.model_names_.push_back(m.name);
  }
  const int n_views = out.num_views(), n_models = out.num_models(), n_samples = options.samples;
  out.top_.assign(static_cast<size_t>(n_views) * n_models * kNumOcclusionStates * n_samples, -1);

  const int total = n_views * n_models;
  std::atomic<int> done{0};
  std::mutex mutex;
  Status first_error;
  auto fail = [&](const Status& s) {
    std::lock_guard lock(mutex);
    if (first_error.ok()) first_error = s;
  };
  ParallelFor(total, options.num_threads, [&](int job) {
    {
      std::lock_guard lock(mutex);
      if (!first_error.ok()) return;
    }
    const int v = job / n_models, m = job % n_models;
    const Vec3 eye_O = centres[m] + options.radius_m * out.directions_O_[v];
    const Pose3 X_OC = LookAt(eye_O, centres[m], Vec3::UnitZ());
    RenderOptions ro;
    ro.want_labels = false;
    auto clean = scenes[m]->Render(options.camera, X_OC, ro);
    if (!clean.ok()) return fail(clean.status());
    for (int k = 0; k < n_samples; ++k) {
      RenderOutput noisy = *clean;
      Status s = ApplyDepthNoise(noisy, options.camera, options.noise,
                                 DeriveSeed(options.seed, static_cast<std::uint64_t>(job) * n_samples + k));
      if (!s.ok()) return fail(s);
      std::vector<Eigen::Vector3f> points;
      for (int y = 0; y < options.camera.height_px; ++y)
        for (int x = 0; x < options.camera.width_px; ++x) {
          const float z = noisy.depth.at(x, y);
          if (z > 0) points.push_back((options.camera.RayDirection(x, y) * z).cast<float>());
        }
      auto readings = ReadEveryOcclusionState(points, db, options);
      if (!readings.ok()) return fail(readings.status());
      for (int psi = 0; psi < kNumOcclusionStates; ++psi)
        out.top_[((static_cast<size_t>(v) * n_models + m) * kNumOcclusionStates + psi) * n_samples + k] =
            static_cast<std::int16_t>((*readings)[psi].top_template);
    }
    const int d = ++done;
    if (progress) {
      std::lock_guard lock(mutex);
      progress(d, total);
    }
  });
  if (!first_error.ok()) return first_error;
  out.build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

Status NominalObservationModel::Save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) return NotFound("cannot open '" + path + "' for writing");
  BinaryWriter w(f);
  w.String(kMagic);
  w.Pod<std::int32_t>(kFormatVersion);
  w.String(key_);
  WriteFields(w, options_);
  w.Pod(build_seconds_);
  w.Pod<std::uint64_t>(model_names_.size());
  for (const auto& n : model_names_) w.String(n);
  w.Vector(top_);
  return w.ok() && f.good() ? Status::Ok() : Internal("error while writing '" + path + "'");
}

Result<NominalObservationModel> NominalObservationModel::Load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return NotFound("observation model '" + path + "' does not exist or cannot be read");
  BinaryReader r(f);
  const std::string what = "observation model '" + path + "'";
  if (r.String() != kMagic) return DataLoss(what + " is not a Vantage observation model");
  const int version = r.Pod<std::int32_t>();
  if (version != kFormatVersion)
    return DataLoss(what + " has format version " + std::to_string(version) + "; this build reads version " +
                    std::to_string(kFormatVersion));
  NominalObservationModel m;
  m.key_ = r.String();
  auto& o = m.options_;
  ReadFields(r, o);
  m.build_seconds_ = r.Pod<double>();
  const auto n_models = r.Pod<std::uint64_t>();
  if (!r.ok() || n_models > 100000) return DataLoss(what + " is truncated or corrupt");
  for (std::uint64_t i = 0; i < n_models; ++i) m.model_names_.push_back(r.String());
  m.top_ = r.Vector<std::int16_t>();
  if (!r.ok() || !o.Validate().ok() ||
      m.top_.size() != static_cast<size_t>(o.num_fine_viewpoints) * n_models * kNumOcclusionStates * o.samples)
    return DataLoss(what + " is truncated or corrupt");
  m.InitViews();
  return m;
}

Result<std::shared_ptr<const NominalObservationModel>> LoadOrBuildNominalModel(
    const RecognitionDatabase& db, const ObjectDatabase& objects, const ObservationModelOptions& options,
    const std::string& cache_dir, const std::function<void(int, int)>& progress, bool* from_cache) {
  const std::string key = NominalObservationModel::Key(db, options);
  const std::string path = cache_dir.empty() ? "" : cache_dir + "/observation_model_" + key + ".bin";
  if (from_cache) *from_cache = false;
  if (!path.empty()) {
    auto loaded = NominalObservationModel::Load(path);
    if (loaded.ok() && loaded->key() == key) {
      if (from_cache) *from_cache = true;
      return std::make_shared<const NominalObservationModel>(std::move(loaded).value());
    }
  }
  VANTAGE_ASSIGN_OR_RETURN(NominalObservationModel built, NominalObservationModel::Build(db, objects, options, progress));
  if (!path.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_dir, ec);
    const std::string tmp = path + ".tmp";
    VANTAGE_RETURN_IF_ERROR(built.Save(tmp));
    std::filesystem::rename(tmp, path, ec);
    if (ec) return Internal("cannot move the observation model to '" + path + "': " + ec.message());
  }
  return std::make_shared<const NominalObservationModel>(std::move(built));
}

Result<ObservationSpace> ObservationSpace::Create(const RecognitionDatabase& db, const HypothesisSet& hypotheses) {
  ObservationSpace s;
  const int n_models = static_cast<int>(db.models().size());
  const int gamma = db.options().templates.num_viewpoints;
  std::vector<int> rank(n_models, -1);  // rank among classes of interest, or −1
  for (size_t c = 0; c < hypotheses.classes().size(); ++c) {
    const std::string& name = hypotheses.classes()[c].model;
    const int m = db.ModelIndex(name);
    if (m < 0) return NotFound("class of interest '" + name + "' is not a model of the recognition database");
    rank[m] = static_cast<int>(c);
    s.class_models_.push_back(m);
  }
  const int n_interest = static_cast<int>(s.class_models_.size());
  std::vector<int> other_rank(n_models, -1);
  int n_other = 0;
  for (int m = 0; m < n_models; ++m)
    if (rank[m] < 0) other_rank[m] = n_other++;
  s.size_ = gamma * n_interest + n_other + 1;
  s.names_.resize(s.size_);
  for (int m = 0; m < n_models; ++m) {
    if (rank[m] >= 0)
      for (int g = 0; g < gamma; ++g)
        s.names_[rank[m] * gamma + g] = db.models()[m].name + "/view" + std::to_string(g);
    else
      s.names_[gamma * n_interest + other_rank[m]] = db.models()[m].name;
  }
  s.names_[s.size_ - 1] = "no-detection";
  for (const auto& t : db.templates()) {
    const int m = t.model_index;
    if (t.view_index < 0 || t.view_index >= gamma)
      return Internal("observation space: template view index out of range");
    s.z_of_template_.push_back(rank[m] >= 0 ? rank[m] * gamma + t.view_index : gamma * n_interest + other_rank[m]);
  }
  return s;
}

Status ObservationModelProjection::Validate() const {
  if (!(pseudo_count > 0) || !std::isfinite(pseudo_count))
    return InvalidArgument("observation model: pseudo_count must be > 0 (no likelihood may be zero)");
  if (clutter_yaws < 1) return InvalidArgument("observation model: clutter_yaws must be >= 1");
  if (view_neighbours < 0) return InvalidArgument("observation model: view_neighbours must be >= 0");
  if (!(neighbour_weight >= 0) || !std::isfinite(neighbour_weight))
    return InvalidArgument("observation model: neighbour_weight must be finite and >= 0");
  return Status::Ok();
}

Result<ObservationModel> ObservationModel::Create(std::shared_ptr<const NominalObservationModel> nominal,
                                                  const RecognitionDatabase& db, HypothesisSet hypotheses,
                                                  PlanningViews views, const ObservationModelProjection& projection) {
  if (!nominal) return InvalidArgument("observation model: no nominal model");
  VANTAGE_RETURN_IF_ERROR(projection.Validate());
  if (nominal->model_names().size() != db.models().size())
    return InvalidArgument("observation model: the nominal model was built for " +
                           std::to_string(nominal->model_names().size()) + " models, the database has " +
                           std::to_string(db.models().size()));
  for (size_t m = 0; m < db.models().size(); ++m)
    if (nominal->model_names()[m] != db.models()[m].name)
      return InvalidArgument("observation model: model " + std::to_string(m) + " is '" + nominal->model_names()[m] +
                             "' in the nominal model but '" + db.models()[m].name + "' in the database");
  ObservationModel om;
  VANTAGE_ASSIGN_OR_RETURN(om.space_, ObservationSpace::Create(db, hypotheses));
  om.nominal_ = std::move(nominal);
  om.hypotheses_ = std::move(hypotheses);
  om.views_ = std::move(views);
  om.projection_ = projection;
  const int nz = om.space_.size();
  const auto& nm = *om.nominal_;
  const int n_samples = nm.samples();
  // Nearest fine viewpoints of every fine viewpoint, for pooling.
  const int n_views = nm.num_views();
  const int k_near = std::min(projection.view_neighbours, n_views - 1);
  std::vector<std::vector<int>> near(n_views);
  for (int v = 0; v < n_views; ++v) {
    std::vector<std::pair<double, int>> by_angle;
    for (int u = 0; u < n_views; ++u)
      if (u != v) by_angle.push_back({-nm.view_direction_O(v).dot(nm.view_direction_O(u)), u});
    std::partial_sort(by_angle.begin(), by_angle.begin() + k_near, by_angle.end());
    for (int i = 0; i < k_near; ++i) near[v].push_back(by_angle[i].second);
  }
  om.histograms_.resize(static_cast<size_t>(n_views) * nm.num_models() * kNumOcclusionStates);
  for (int v = 0; v < n_views; ++v)
    for (int m = 0; m < nm.num_models(); ++m)
      for (int psi = 0; psi < kNumOcclusionStates; ++psi) {
        std::vector<float> hist(nz, static_cast<float>(projection.pseudo_count));
        double total = projection.pseudo_count * nz;
        auto add_counts = [&](int view, double weight) -> Status {
          for (int k = 0; k < n_samples; ++k) {
            const int t = nm.TopTemplate(view, m, psi, k);
            if (t >= static_cast<int>(db.templates().size()))
              return DataLoss("observation model: template index " + std::to_string(t) + " is not in the database");
            hist[om.space_.FromTemplate(t)] += static_cast<float>(weight);
            total += weight;
          }
          return Status::Ok();
        };
        VANTAGE_RETURN_IF_ERROR(add_counts(v, 1.0));
        for (int u : near[v]) VANTAGE_RETURN_IF_ERROR(add_counts(u, projection.neighbour_weight));
        for (float& x : hist) x = static_cast<float>(x / total);
        om.histograms_[(static_cast<size_t>(v) * nm.num_models() + m) * kNumOcclusionStates + psi] = std::move(hist);
      }
  std::vector<bool> of_interest(nm.num_models(), false);
  for (int m : om.space_.class_models()) of_interest[m] = true;
  for (int m = 0; m < nm.num_models(); ++m)
    if (!of_interest[m]) om.clutter_models_.push_back(m);
  om.planning_.resize(om.views_.size());
  for (int x = 0; x < om.views_.size(); ++x) {
    const Vec3& dir = om.views_.direction_W(x);
    const Mat3 R_WC = CameraRotationLookingFrom(dir);
    for (int h = 0; h < om.hypotheses_.size(); ++h)
      om.planning_[x].push_back(om.Distribution(h, dir, R_WC, kNotOccluded));
  }
  return om;
}

std::vector<float> ObservationModel::Distribution(int h, const Vec3& dir_W, const Mat3& R_WC, int psi) const {
  const auto& nm = *nominal_;
  // Steps 1–4 of sec. 5.4 for an object of model m with rotation R_WO.
  auto lookup = [&](int m, const Mat3& R_WO) -> const std::vector<float>& {
    const Vec3 dir_O = R_WO.transpose() * dir_W;      // 1. the camera in the object frame
    const int v = nm.NearestView(dir_O);              // 2. nearest fine viewpoint
    const Mat3 R_OC = R_WO.transpose() * R_WC;        // 3. ψ into the camera of v
    const int psi_v = MapOcclusionState(psi, R_OC.transpose() * nm.R_OV(v));
    return Histogram(v, m, psi_v);                    // 4. copy h°
  };
  const Hypothesis& hyp = hypotheses_.hypothesis(h);
  if (hyp.class_index >= 0) return lookup(space_.class_models()[hyp.class_index], hypotheses_.R_WO(h));
  std::vector<float> mix(space_.size(), 0.0f);
  if (clutter_models_.empty()) {  // every model is of interest: "not of interest" sees anything
    for (float& x : mix) x = 1.0f / space_.size();
    return mix;
  }
  const int n_yaw = projection_.clutter_yaws;
  const float w = 1.0f / static_cast<float>(clutter_models_.size() * n_yaw);
  for (int m : clutter_models_)
    for (int k = 0; k < n_yaw; ++k) {
      const auto& hist = lookup(m, RotationFromYawPitchRoll(6.283185307179586 * k / n_yaw, 0, 0));
      for (int z = 0; z < space_.size(); ++z) mix[z] += w * hist[z];
    }
  return mix;
}

std::vector<double> ObservationModel::Likelihoods(int z, const Vec3& dir_W, const Mat3& R_WC, int psi) const {
  std::vector<double> out(hypotheses_.size());
  const Vec3 dir = dir_W.normalized();
  for (int h = 0; h < hypotheses_.size(); ++h) out[h] = Distribution(h, dir, R_WC, psi)[z];
  return out;
}

std::vector<double> ObservationModel::PlanningLikelihoods(int x, int z) const {
  std::vector<double> out(hypotheses_.size());
  for (int h = 0; h < hypotheses_.size(); ++h) out[h] = planning_[x][h][z];
  return out;
}

}  // namespace vantage
