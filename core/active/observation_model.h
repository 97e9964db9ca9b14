#pragma once
// The observation model of the VP-Tree detector (dissertation sec. 5.4).
//
// Observation space Z. The detector's output for an object's point cloud is
// its top-ranked template P_{g,l} (model l, viewpoint g). For a class of
// interest the observation is the template (class and coarse pose), for any
// other model only the model:
//   z = (rank(l) − 1)·Γ + g        if l ∈ I        (Γ templates per model)
//   z = Γ·|I| + rank'(l)           otherwise
// plus one observation "no detection" (too few points or features).
//
// Nominal model h°(z | v, α, ψ): for every model α of the database, every
// fine viewpoint v of a 128-point view sphere around it (object frame) and
// every occlusion state ψ, the detector's top template in `samples` noisy
// renderings. Each rendering is described once; an occlusion state removes
// the keypoints of its occluded region (sec. 5.4: "remove the points within
// the occlusion region" — here the keypoints, so each rendering's descriptors
// are computed once, not 17 times). The raw top templates are stored, so one
// nominal model serves any choice of classes of interest and hypotheses.
//
// Model h(z | x, α, θ, ψ) from h° by the four steps of sec. 5.4:
//  1. the camera of viewpoint x in the frame of an object with rotation θ,
//  2. the nearest fine viewpoint v,
//  3. ψ mapped into the camera of v (roll about the optical axis),
//  4. h(z | x, α, θ, ψ) = h°(z | v, α, ψ_v).
// The "not of interest" hypothesis averages h° over the models not of
// interest and over `clutter_yaws` yaws (upright objects of unknown yaw).
// Histograms pool neighbouring fine viewpoints and are smoothed with a
// pseudo-count so no likelihood is zero (ObservationModelProjection).

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/active/detector_sensor.h"
#include "core/active/hypotheses.h"
#include "core/active/occlusion.h"
#include "core/active/planning_views.h"
#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/view_sphere.h"
#include "core/mesh/object_database.h"
#include "core/recognition/range_denoise.h"
#include "core/recognition/recognition_database.h"
#include "core/render/noise.h"
#include "core/common/fields.h"

namespace vantage {

struct ObservationModelOptions {
  int num_fine_viewpoints = 128;  // |V°_ρ| (sec. 5.4)
  int samples = 20;               // detector runs per (viewpoint, model); every occlusion state is cut from each
  double radius_m = 1.0;          // ρ of the training view sphere
  PinholeCamera camera;           // the simulated sensor (Xtion, 640x480)
  NoiseOptions noise = DefaultSensorNoise();
  OcclusionOptions occlusion;
  int min_features = 5;           // fewer query features than this: "no detection"
  // The detector smooths noisy ranges before describing a cloud, as
  // Recognizer::Classify does (the same defaults).
  RangeDenoiseOptions range_denoise;
  int num_threads = 2;            // (viewpoint, model) jobs run in parallel
  std::uint64_t seed = 0;
  Status Validate() const;
  // The sensor this model describes: its occlusion options and min_features.
  SensorOptions sensor() const;
  // Structured-light noise of an Xtion-class sensor with grazing dropout.
  static NoiseOptions DefaultSensorNoise();
};

// The fields that shape results, for files and cache keys (core/common/fields.h);
// not num_threads, which does not change them.
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, ObservationModelOptions>
void VisitFields(Io& io, S& o) {
  io(o.num_fine_viewpoints);
  io(o.samples);
  io(o.radius_m);
  io(o.camera);
  io(o.noise);
  io(o.occlusion);
  io(o.min_features);
  io(o.range_denoise);
  io(o.seed);
}
VANTAGE_FIELDS_COUNTED(ObservationModelOptions, 328);

// The detector's readings of one rendering of an isolated object (its points
// in the camera frame) for every occlusion state ψ: the points are described
// once (DescribeQuery, as Recognizer::Classify describes them), the keypoints
// in ψ's occluded region (training definition, occlusion.h) are left out, and
// ReadDetector (detector_sensor.h) decides each reading. The learner's sensor.
Result<std::array<DetectorReading, kNumOcclusionStates>> ReadEveryOcclusionState(
    const std::vector<Eigen::Vector3f>& points_C, const RecognitionDatabase& db, const ObservationModelOptions& options);

class NominalObservationModel {
 public:
  static constexpr int kFormatVersion = 2;  // 2: options written field by field
  // Renders every (fine viewpoint, model), `samples` noisy times, runs the
  // detector for every occlusion state. `progress` gets (done, total) jobs.
  static Result<NominalObservationModel> Build(const RecognitionDatabase& db, const ObjectDatabase& objects,
                                               const ObservationModelOptions& options,
                                               const std::function<void(int, int)>& progress = {});
  Status Save(const std::string& path) const;
  // NOT_FOUND for a missing file, DATA_LOSS for a corrupt one or another version.
  static Result<NominalObservationModel> Load(const std::string& path);
  // Identifies a database (its models, templates and feature options) and the
  // options; a cached model is valid for a database when the keys match.
  static std::string Key(const RecognitionDatabase& db, const ObservationModelOptions& options);

  const std::string& key() const { return key_; }
  const ObservationModelOptions& options() const { return options_; }
  const std::vector<std::string>& model_names() const { return model_names_; }
  int num_views() const { return options_.num_fine_viewpoints; }
  int num_models() const { return static_cast<int>(model_names_.size()); }
  int samples() const { return options_.samples; }
  // Unit direction of fine viewpoint v (object frame) and its camera rotation R_OV.
  const Vec3& view_direction_O(int v) const { return directions_O_[v]; }
  Mat3 R_OV(int v) const;
  int NearestView(const Vec3& dir_O) const;
  // Top template index of one detector run, −1 = no detection.
  int TopTemplate(int view, int model, int psi, int sample) const {
    return top_[((static_cast<size_t>(view) * num_models() + model) * kNumOcclusionStates + psi) * samples() + sample];
  }
  double build_seconds() const { return build_seconds_; }

 private:
  void InitViews();
  ObservationModelOptions options_;
  std::string key_;
  std::vector<std::string> model_names_;
  std::vector<Vec3> directions_O_;
  std::vector<std::int16_t> top_;
  double build_seconds_ = 0;
};

// The nominal model for (db, options) from `cache_dir`/observation_model_<key>.bin,
// or built (with progress) and saved there. An empty cache_dir builds without
// saving. *from_cache (optional) tells which happened.
Result<std::shared_ptr<const NominalObservationModel>> LoadOrBuildNominalModel(
    const RecognitionDatabase& db, const ObjectDatabase& objects, const ObservationModelOptions& options,
    const std::string& cache_dir, const std::function<void(int, int)>& progress = {}, bool* from_cache = nullptr);

class ObservationSpace {
 public:
  // NOT_FOUND when a class of interest is not a model of the database.
  static Result<ObservationSpace> Create(const RecognitionDatabase& db, const HypothesisSet& hypotheses);
  int size() const { return size_; }
  int no_detection() const { return size_ - 1; }
  int num_templates() const { return static_cast<int>(z_of_template_.size()); }
  // z of a detector output: its top template (−1 = no detection).
  int FromTemplate(int template_index) const {
    return template_index < 0 ? no_detection() : z_of_template_[template_index];
  }
  std::string Name(int z) const { return names_[z]; }
  // Database model index of each class of interest.
  const std::vector<int>& class_models() const { return class_models_; }

 private:
  int size_ = 0;
  std::vector<int> z_of_template_;
  std::vector<std::string> names_;
  std::vector<int> class_models_;
};

// How h° becomes histograms: the counts of fine viewpoint v are pooled with
// `neighbour_weight` times those of its `view_neighbours` nearest fine
// viewpoints (the detector changes little over ~15°, and few samples per view
// are noisy), then `pseudo_count` is added to every bin so no likelihood is 0.
struct ObservationModelProjection {
  double pseudo_count = 0.01;    // per bin, in samples
  int view_neighbours = 4;
  double neighbour_weight = 0.5;
  int clutter_yaws = 12;         // yaws averaged for the "not of interest" hypothesis
  Status Validate() const;
};

class ObservationModel {
 public:
  // INVALID_ARGUMENT / NOT_FOUND when the hypotheses do not match the database
  // the nominal model was built for.
  static Result<ObservationModel> Create(std::shared_ptr<const NominalObservationModel> nominal,
                                         const RecognitionDatabase& db, HypothesisSet hypotheses,
                                         PlanningViews views, const ObservationModelProjection& projection = {});

  const HypothesisSet& hypotheses() const { return hypotheses_; }
  const PlanningViews& views() const { return views_; }
  const ObservationSpace& space() const { return space_; }
  const NominalObservationModel& nominal() const { return *nominal_; }
  int num_observations() const { return space_.size(); }

  // h(z | x, α, θ, ψ) for every hypothesis, for a camera with orientation
  // R_WC at unit direction dir_W from the object's centre (looking at it) and
  // the occlusion state psi seen by that camera.
  std::vector<double> Likelihoods(int z, const Vec3& dir_W, const Mat3& R_WC, int psi) const;
  // The planning table (ψ = none) of planning viewpoint x: [hypothesis][z].
  const std::vector<std::vector<float>>& PlanningTable(int x) const { return planning_[x]; }
  std::vector<double> PlanningLikelihoods(int x, int z) const;

 private:
  const std::vector<float>& Histogram(int v, int model, int psi) const {
    return histograms_[(static_cast<size_t>(v) * nominal_->num_models() + model) * kNumOcclusionStates + psi];
  }
  // h(· | camera, hypothesis h, ψ) as a distribution over z.
  std::vector<float> Distribution(int h, const Vec3& dir_W, const Mat3& R_WC, int psi) const;

  std::shared_ptr<const NominalObservationModel> nominal_;
  HypothesisSet hypotheses_;
  PlanningViews views_;
  ObservationSpace space_;
  ObservationModelProjection projection_;
  std::vector<int> clutter_models_;
  std::vector<std::vector<float>> histograms_;
  std::vector<std::vector<std::vector<float>>> planning_;  // [x][h][z]
};

}  // namespace vantage
