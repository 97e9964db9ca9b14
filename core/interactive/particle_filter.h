#pragma once
// The Rao-Blackwellised particle filter of dissertation sec. 6.4.1 over the
// 6-DoF pose b = X_WO of one known target object, with the occupancy depth
// map o of the filter's (downsampled) depth image, and the particle
// approximation of the joint entropy that the push planner's information gain
// (eq. 6.5–6.7) is computed from.
//
// Eq. 6.3 splits the posterior as p(b_{1:t}, o_t | Z, U) = p(o_t | b_{1:t}, Z, U)
// p(b_{1:t} | Z, U). The pose factor is sampled: particle l carries a pose
// b_l, a log weight, and — the Rao-Blackwellisation — its own occupancy map
// p_il = p(o_i = 1 | b_l, Z) for every pixel i, updated analytically by eq.
// 6.4 (beam_model.h) against the target's depth d_il rendered at b_l.
//
//   Predict    process model p(b_{t+1} | u, b_t): the executed push maps each
//              pose (`motion`; none when the robot only looked), then zero-mean
//              Gaussian noise: translation σ_t·scale per axis, rotation a
//              small axis-angle ω ~ N(0, (σ_r·scale)² I) applied in the world
//              frame about the object origin, R ← Exp(ω) R. With planar_noise
//              (objects resting on a table, world +z up) only x, y of the
//              translation and the yaw about world z are perturbed.
//   Update     per particle: the occupancy chain's transition (the switch
//              probability after a push or a look, by what the Predicts since
//              the last Update were; a look's when there was none), the per-pixel marginal likelihood (eq. 6.4's
//              denominator) summed in log space over the pixels into the
//              particle's log-likelihood p(z_{t+1} | Z_t, b_{t+1}), the
//              occupancy posterior, and the normalised weights.
//   ResampleIfDegenerate  low-variance (systematic) resampling of Thrun et al.
//              2005 when ESS < fraction·N; occupancy maps travel with their
//              particles.
//   Replenish  the dissertation's replenishment with poses from the occluded
//              volume: the lowest-weight particles are replaced.
//
// Entropy of the particle approximation (bits):
//   H(b, o) ≈ H(w) + Σ_l w_l Σ_i h(p_il)
// where H(w) is the entropy of the weights over the distinct particles
// (copies made by resampling — same pose and same map — are one atom, so a
// resampled set does not gain entropy by duplication) and h the binary
// entropy. The occupancy term covers every pixel of the map: pixels a particle
// does not cover drift to 1/2 under the transition, so the entropy does not
// fall when the target leaves the view.
//
// HypotheticalEntropy is the entropy after a simulated push and an expected
// observation ẑ (eq. 6.5 with the one-sample approximation of eq. 6.7): the
// motion is applied without noise, the occupancy is transitioned and updated
// and the weights reweighted exactly as Predict + Update would, but nothing
// is stored and nothing is drawn. Departure: the process noise is not sampled
// but allowed for in the depth likelihood, σ² → σ(d)² + (scale·σ_t)² (the
// spread of a particle's depth along the ray). It is const and may run on
// several threads at once, each with its own renderer.
//
// Predicted depth images are rendered once per pose and camera and cached
// (sparse: the covered pixels and their depths): Update renders only the
// particles whose pose or camera changed since their image was made,
// Replenish and Restore render their new particles at the last Update's
// camera, and HypotheticalEntropy reuses the image of every particle the
// motion leaves bit-identical; only moved particles are rendered.
//
// Reading the numbers: the occupancy term counts every pixel, so Entropy() is
// of the order of (pixels x 1 bit) and is meant for differences. A push's
// transition (switch_after_push) raises the entropy of every pixel it does
// not re-observe, by about the same amount for every push; compare the gains
// of pushes with pushes (and of looks with looks).
//
// Determinism: every random draw comes from the filter's engine, seeded from
// options.seed; results do not depend on num_threads. Snapshot/Restore keep
// the particles, their maps, the engine, the pending switch kind and the last
// camera; a restored filter continues bit-identically (its images are
// re-rendered, deterministically, by Restore).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/common/fields.h"
#include "core/common/random.h"
#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/interactive/beam_model.h"
#include "core/interactive/target_renderer.h"
#include "core/render/depth_image.h"

namespace vantage {

struct ParticleFilterOptions {
  int num_particles = 200;   // N; Initialize takes exactly this many poses (1..100000)
  int image_width_px = 80;   // the filter's map: 80 x 60 = a 640 x 480 camera downsampled by 8
  int image_height_px = 60;
  double sigma_translation_m = 0.005;  // process noise per look step, per axis (>= 0); Predict scales it
  double sigma_rotation_rad = 0.02;    // per axis of the axis-angle (>= 0), about 1.1°
  bool planar_noise = false;           // noise in world x, y and yaw about world z only
  double resample_ess_fraction = 0.5;  // resample when ESS < fraction·N, in [0, 1]
  double replenish_fraction = 0.05;    // Replenish(candidates) replaces this fraction of N, in [0, 1]
  double occupancy_prior = 0.5;        // p(o_i = 1) of a new particle's map, in [0, 1]
  // The pixels' log-likelihoods are summed and multiplied by this before they
  // weigh a particle, in (0, 1]. 1 is the product of independent pixels of
  // eq. 6.4; neighbouring pixels of a downsampled map are far from
  // independent (they see one surface), and counting each as a separate
  // measurement makes one update pick a single particle out of hundreds. A
  // tempered (power) likelihood, as in annealed and tempered particle filters.
  double likelihood_exponent = 1.0;
  BeamModelOptions beam;
  std::uint64_t seed = 0;
  int num_threads = 1;  // renders and pixel updates in Update (not in VisitFields: results do not depend on it)
  // OK, or INVALID_ARGUMENT naming the first bad field ("filter.num_particles ...").
  Status Validate() const;
};

template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, ParticleFilterOptions>
void VisitFields(Io& io, S& o) {
  io(o.num_particles);
  io(o.image_width_px);
  io(o.image_height_px);
  io(o.sigma_translation_m);
  io(o.sigma_rotation_rad);
  io(o.planar_noise);
  io(o.resample_ess_fraction);
  io(o.replenish_fraction);
  io(o.occupancy_prior);
  io(o.likelihood_exponent);
  io(o.beam);
  io(o.seed);
}
VANTAGE_FIELDS_COUNTED(ParticleFilterOptions, 144);

struct Particle {
  Pose3 X_WO = Pose3::Identity();
  double log_weight = 0.0;      // normalised: Σ_l exp(log_weight) = 1
  std::vector<float> occupancy; // p(o_i = 1), one per pixel of the map, row-major (v * width + u)
};

// Weighted mean pose and its covariance. Translation: the weighted mean.
// Rotation: the weighted quaternion average, the principal eigenvector of
// Σ w q qᵀ (q and −q give the same matrix, so signs do not matter).
// Covariance: Σ_l w_l r_l r_lᵀ of the residuals r_l = [p_l − p̄; Log(R_l R̄ᵀ)]
// (the rotation residual a world-frame rotation vector), translation block in
// m², rotation block in rad², order [x y z ωx ωy ωz].
struct PoseEstimate {
  Pose3 X_WO = Pose3::Identity();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

// What a push does to a target pose: X_WO before → after. An empty function
// means the robot only looked (the pose is unchanged and the occupancy
// switches with switch_after_look); a non-empty one is a push (switch_after_push),
// even where it returns a pose unchanged. It must return rigid transforms and,
// for HypotheticalEntropy on several threads, be safe to call concurrently.
using PoseMotion = std::function<Pose3(const Pose3& X_WO)>;

// The two parts of the entropy, bits: H(w) of the pose atoms, and the
// weighted occupancy entropy Σ_l w_l Σ_i h(p_il).
struct EntropyParts {
  double pose_bits = 0;
  double occupancy_bits = 0;
  double total() const { return pose_bits + occupancy_bits; }
};

class ParticleFilter {
 public:
  // `renderer` renders the target at the filter's resolution: its camera must
  // be image_width_px x image_height_px. num_threads − 1 clones are made for
  // Update's worker threads.
  static Result<ParticleFilter> Create(const ParticleFilterOptions& options,
                                       std::unique_ptr<TargetDepthRenderer> renderer);
  ParticleFilter(ParticleFilter&&) noexcept;
  ParticleFilter& operator=(ParticleFilter&&) noexcept;
  ~ParticleFilter();

  // Sets the particles (the caller samples them around static-recognition
  // detections and in the occluded parts of the table). `weights`: empty for
  // uniform, else one per pose, >= 0, finite, with a positive sum (they are
  // normalised). Maps start at occupancy_prior. INVALID_ARGUMENT for a count
  // other than num_particles, a pose that is not a finite rigid transform, or
  // bad weights; on error nothing changes.
  Status Initialize(const std::vector<Pose3>& poses, const std::vector<double>& weights = {});

  // The process model (see the top). noise_scale multiplies both σ's (1 after
  // a look; the caller passes more after a push), finite and >= 0; 0 draws
  // nothing. FAILED_PRECONDITION before Initialize; INVALID_ARGUMENT for a bad
  // scale or a motion that returns a non-rigid pose; on error nothing changes.
  Status Predict(const PoseMotion& motion = {}, double noise_scale = 1.0);

  // The measurement update with the observed map (DownsampleDepth of the
  // sensor image) seen from X_WC. INVALID_ARGUMENT naming the field for a map
  // of the wrong size or with a NaN, infinite or negative depth, or a bad
  // camera pose; FAILED_PRECONDITION before Initialize; a render error is
  // passed on. On error nothing changes.
  Status Update(const DepthImage& observed, const Pose3& X_WC);

  // Systematic resampling when EffectiveSampleSize() < resample_ess_fraction·N;
  // true when it resampled. Resample() does it unconditionally. Both draw one
  // uniform from the engine when they resample; no-ops before Initialize.
  bool ResampleIfDegenerate();
  void Resample();

  // Multiplies each particle's weight by exp(log_prior(X_WO)) and
  // renormalises: a prior over poses the images cannot give (a pose inside
  // another object is impossible, however well it explains the pixels).
  // INVALID_ARGUMENT for a non-finite value or when every weight would be 0;
  // FAILED_PRECONDITION before Initialize; on error nothing changes.
  Status ApplyLogPrior(const std::function<double(const Pose3& X_WO)>& log_prior);

  // Replaces the k = min(|candidates|, round(fraction·N)) lowest-weight
  // particles by the first k candidates (the caller draws them from the
  // unexplained, occluded volume), with maps at occupancy_prior and each with
  // the current mean weight 1/N before renormalising. Why the mean: a new
  // particle has no history, and the region it comes from is one the
  // observations have not explained — its occluded pixels are (nearly)
  // neutral — so it enters as an average particle: not at the weight of the
  // particle it replaces, which would starve it, nor above the particles the
  // evidence supports. INVALID_ARGUMENT for a fraction outside [0, 1] or a bad
  // pose; FAILED_PRECONDITION before Initialize; on error nothing changes.
  Status Replenish(const std::vector<Pose3>& candidates, double fraction);
  Status Replenish(const std::vector<Pose3>& candidates);  // fraction = replenish_fraction

  // FAILED_PRECONDITION before Initialize.
  Result<PoseEstimate> Estimate() const;
  double EffectiveSampleSize() const;  // 1 / Σ w², 0 before Initialize
  double Entropy() const;              // bits (see the top); 0 before Initialize
  EntropyParts EntropyBreakdown() const;  // Entropy() = its total()

  // The entropy (bits) the filter would have after the push `motion` (applied
  // without noise) and then observing `expected_observation` from X_WC — see
  // the top. gain = Entropy() − HypotheticalEntropy(...). `renderer` renders
  // the particles the motion moves (its camera must match the map); give each
  // concurrent call its own. Errors as for Predict and Update, and
  // FAILED_PRECONDITION while a Predict awaits its Update (the hypothetical
  // step starts from an updated filter).
  Result<double> HypotheticalEntropy(const DepthImage& expected_observation, const Pose3& X_WC,
                                     const PoseMotion& motion, double noise_scale,
                                     TargetDepthRenderer& renderer) const;
  // The same, in its two parts.
  Result<EntropyParts> HypotheticalEntropyBreakdown(const DepthImage& expected_observation, const Pose3& X_WC,
                                                    const PoseMotion& motion, double noise_scale,
                                                    TargetDepthRenderer& renderer) const;

  // Versioned bytes of the state (see the top) and back. Restore needs a
  // filter made with the same options (num_threads aside); DATA_LOSS for
  // bytes that are truncated, of another format or version, taken with other
  // options, or with values out of range; on error nothing changes.
  std::string Snapshot() const;
  Status Restore(const std::string& bytes);

  const ParticleFilterOptions& options() const { return options_; }
  const BeamModel& beam() const { return beam_; }
  const PinholeCamera& camera() const;   // the map's camera (the renderer's)
  bool initialized() const { return !particles_.empty(); }
  int size() const { return static_cast<int>(particles_.size()); }
  const std::vector<Particle>& particles() const { return particles_; }
  std::vector<double> Weights() const;  // normalised
  // Each particle's log-likelihood ratio against "the target is on no ray"
  // from the last Update (0 before any), nats.
  const std::vector<double>& last_log_likelihoods() const { return last_log_likelihood_; }
  // Images this filter object rendered (Update, Replenish, Restore;
  // HypotheticalEntropy's are the caller's renderer's). Not in snapshots.
  std::int64_t images_rendered() const { return images_rendered_; }

  // A predicted image, sparse: the pixels the target covers and its depth there.
  struct SparseDepth {
    std::vector<int> pixels;
    std::vector<float> depth_m;
  };

 private:
  ParticleFilter() = default;
  struct CachedImage {
    bool valid = false;
    Pose3 X_WO = Pose3::Identity();
    Pose3 X_WC = Pose3::Identity();
    SparseDepth image;
  };
  // Σ_i h(p_i) of a map: as it is, after a look's transition, after a push's (nats).
  struct MapEntropy {
    double now = 0, after_look = 0, after_push = 0;
  };
  Status CheckObservation(const DepthImage& observed, const Pose3& X_WC, const char* what) const;
  // Renders the particles among `which` whose image is not cached, at the last
  // Update's camera (nothing before the first Update); commits nothing on error.
  Status WarmCache(const std::vector<int>& which);
  MapEntropy ComputeMapEntropy(const std::vector<float>& occupancy) const;
  void RefreshDerived();  // map entropies and duplicate groups of all particles
  void ComputeGroups();
  double WeightEntropyNats(const std::vector<double>& log_w) const;

  ParticleFilterOptions options_;
  BeamModel beam_;
  std::vector<std::unique_ptr<TargetDepthRenderer>> renderers_;  // one per worker thread
  std::vector<Particle> particles_;
  std::vector<double> last_log_likelihood_;
  std::vector<CachedImage> cache_;     // per particle
  std::vector<MapEntropy> map_entropy_;  // per particle
  std::vector<int> group_;             // per particle: the id of its atom (identical pose and map)
  int num_groups_ = 0;
  // The switch probability of the occupancy transition the next Update
  // applies: that of the Predicts since the last Update, composed (two steps
  // s1, s2 switch with s1 + s2 − 2 s1 s2); −1 when there was none (a look's).
  double pending_switch_ = -1.0;
  bool has_camera_ = false;    // an Update has run: last_X_WC_ is its camera
  Pose3 last_X_WC_ = Pose3::Identity();
  RandomEngine rng_;
  std::int64_t images_rendered_ = 0;
};

}  // namespace vantage
