#include "core/interactive/particle_filter.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <thread>

#include "core/common/binary_io.h"

namespace vantage {

namespace {

constexpr double kLn2 = 0.6931471805599453;
constexpr const char* kSnapshotMagic = "vantage-particle-filter";
constexpr std::int32_t kSnapshotVersion = 1;

bool SamePose(const Pose3& a, const Pose3& b) {
  return std::memcmp(a.matrix().data(), b.matrix().data(), sizeof(double) * 16) == 0;
}

// A parallel loop over [0, n) whose body also gets the worker's index in
// [0, threads), so each worker can use its own renderer.
template <typename Fn>
void ParallelWorkers(int n, int threads, Fn&& fn) {
  std::atomic<int> next{0};
  auto worker = [&](int w) {
    for (int i = next++; i < n; i = next++) fn(w, i);
  };
  const int t = std::max(1, std::min(threads, n));
  std::vector<std::thread> pool;
  for (int w = 1; w < t; ++w) pool.emplace_back(worker, w);
  worker(0);
  for (auto& th : pool) th.join();
}

Status FirstError(const std::vector<Status>& statuses) {
  for (const auto& s : statuses)
    if (!s.ok()) return s;
  return Status::Ok();
}

// log Σ exp(x), −inf for an empty or all −inf input.
double LogSumExp(const std::vector<double>& x) {
  double m = -std::numeric_limits<double>::infinity();
  for (double v : x) m = std::max(m, v);
  if (!std::isfinite(m)) return m;
  double s = 0.0;
  for (double v : x) s += std::exp(v - m);
  return m + std::log(s);
}

void Normalise(std::vector<double>& log_w) {
  const double z = LogSumExp(log_w);
  for (double& v : log_w) v -= z;
}

ParticleFilter::SparseDepth ToSparse(const DepthImage& image) {
  ParticleFilter::SparseDepth s;
  for (size_t i = 0; i < image.depth_m.size(); ++i)
    if (image.depth_m[i] > 0) {
      s.pixels.push_back(static_cast<int>(i));
      s.depth_m.push_back(image.depth_m[i]);
    }
  return s;
}

float Transitioned(float p, double s) { return static_cast<float>(BeamModel::Transition(p, s)); }

Vec3 LogRotation(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

template <typename T>
std::string Got(const char* field, const char* need, T value) {
  std::ostringstream s;
  s << "filter." << field << " must be " << need << " (got " << value << ")";
  return s.str();
}

std::string OptionBytes(const ParticleFilterOptions& o) {
  std::ostringstream out(std::ios::binary);
  BinaryWriter w(out);
  WriteFields(w, o);
  return out.str();
}

}  // namespace

// ---------------------------------------------------------------------------
Status ParticleFilterOptions::Validate() const {
  if (num_particles < 1 || num_particles > 100000)
    return InvalidArgument(Got("num_particles", "in 1..100000", num_particles));
  if (image_width_px < 1 || image_width_px > 4096)
    return InvalidArgument(Got("image_width_px", "in 1..4096", image_width_px));
  if (image_height_px < 1 || image_height_px > 4096)
    return InvalidArgument(Got("image_height_px", "in 1..4096", image_height_px));
  if (!(std::isfinite(sigma_translation_m) && sigma_translation_m >= 0))
    return InvalidArgument(Got("sigma_translation_m", "finite and >= 0", sigma_translation_m));
  if (!(std::isfinite(sigma_rotation_rad) && sigma_rotation_rad >= 0))
    return InvalidArgument(Got("sigma_rotation_rad", "finite and >= 0", sigma_rotation_rad));
  if (!(resample_ess_fraction >= 0 && resample_ess_fraction <= 1))
    return InvalidArgument(Got("resample_ess_fraction", "in [0, 1]", resample_ess_fraction));
  if (!(replenish_fraction >= 0 && replenish_fraction <= 1))
    return InvalidArgument(Got("replenish_fraction", "in [0, 1]", replenish_fraction));
  if (!(occupancy_prior >= 0 && occupancy_prior <= 1))
    return InvalidArgument(Got("occupancy_prior", "in [0, 1]", occupancy_prior));
  if (!(likelihood_exponent > 0 && likelihood_exponent <= 1))
    return InvalidArgument(Got("likelihood_exponent", "in (0, 1]", likelihood_exponent));
  if (num_threads < 1 || num_threads > 256) return InvalidArgument(Got("num_threads", "in 1..256", num_threads));
  return beam.Validate();
}

Result<ParticleFilter> ParticleFilter::Create(const ParticleFilterOptions& options,
                                              std::unique_ptr<TargetDepthRenderer> renderer) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (!renderer) return InvalidArgument("filter: no target renderer given");
  const PinholeCamera& cam = renderer->camera();
  if (cam.width_px != options.image_width_px || cam.height_px != options.image_height_px)
    return InvalidArgument("filter: the renderer's camera is " + std::to_string(cam.width_px) + "x" +
                           std::to_string(cam.height_px) + ", the filter's map (image_width_px x image_height_px) " +
                           std::to_string(options.image_width_px) + "x" + std::to_string(options.image_height_px));
  VANTAGE_ASSIGN_OR_RETURN(BeamModel beam, BeamModel::Create(options.beam));
  ParticleFilter f;
  f.options_ = options;
  f.beam_ = beam;
  f.rng_ = MakeEngine(options.seed);
  f.renderers_.push_back(std::move(renderer));
  for (int t = 1; t < options.num_threads; ++t) {
    VANTAGE_ASSIGN_OR_RETURN(auto clone, f.renderers_[0]->Clone());
    f.renderers_.push_back(std::move(clone));
  }
  return f;
}

ParticleFilter::ParticleFilter(ParticleFilter&&) noexcept = default;
ParticleFilter& ParticleFilter::operator=(ParticleFilter&&) noexcept = default;
ParticleFilter::~ParticleFilter() = default;

const PinholeCamera& ParticleFilter::camera() const { return renderers_[0]->camera(); }

std::vector<double> ParticleFilter::Weights() const {
  std::vector<double> w(particles_.size());
  for (size_t l = 0; l < w.size(); ++l) w[l] = std::exp(particles_[l].log_weight);
  return w;
}

// ---------------------------------------------------------------------------
Status ParticleFilter::Initialize(const std::vector<Pose3>& poses, const std::vector<double>& weights) {
  const int n = options_.num_particles;
  if (static_cast<int>(poses.size()) != n)
    return InvalidArgument("filter.initialize: " + std::to_string(poses.size()) + " poses, num_particles is " +
                           std::to_string(n));
  for (size_t l = 0; l < poses.size(); ++l)
    if (!IsValidPose(poses[l]))
      return InvalidArgument("filter.initialize: poses[" + std::to_string(l) + "] is not a finite rigid transform");
  std::vector<double> log_w(n, -std::log(static_cast<double>(n)));
  if (!weights.empty()) {
    if (weights.size() != poses.size())
      return InvalidArgument("filter.initialize: " + std::to_string(weights.size()) + " weights for " +
                             std::to_string(poses.size()) + " poses");
    double sum = 0.0;
    for (size_t l = 0; l < weights.size(); ++l) {
      if (!(std::isfinite(weights[l]) && weights[l] >= 0))
        return InvalidArgument("filter.initialize: weights[" + std::to_string(l) + "] must be finite and >= 0");
      sum += weights[l];
    }
    if (!(sum > 0) || !std::isfinite(sum)) return InvalidArgument("filter.initialize: the weights sum to " + std::to_string(sum));
    for (int l = 0; l < n; ++l) log_w[l] = std::log(weights[l] / sum);
    Normalise(log_w);
  }
  const size_t pixels = static_cast<size_t>(options_.image_width_px) * options_.image_height_px;
  std::vector<Particle> particles(n);
  for (int l = 0; l < n; ++l) {
    particles[l].X_WO = poses[l];
    particles[l].log_weight = log_w[l];
    particles[l].occupancy.assign(pixels, static_cast<float>(options_.occupancy_prior));
  }
  particles_ = std::move(particles);
  last_log_likelihood_.assign(n, 0.0);
  cache_.assign(n, CachedImage{});
  pending_switch_ = -1.0;
  RefreshDerived();
  return Status::Ok();
}

// ---------------------------------------------------------------------------
Status ParticleFilter::Predict(const PoseMotion& motion, double noise_scale) {
  if (!initialized()) return FailedPrecondition("filter.predict: the filter has no particles (call Initialize)");
  if (!(std::isfinite(noise_scale) && noise_scale >= 0))
    return InvalidArgument("filter.predict: noise_scale must be finite and >= 0 (got " + std::to_string(noise_scale) + ")");
  const int n = size();
  std::vector<Pose3> poses(n);
  for (int l = 0; l < n; ++l) {
    poses[l] = motion ? motion(particles_[l].X_WO) : particles_[l].X_WO;
    if (!IsValidPose(poses[l]))
      return InvalidArgument("filter.predict: the motion maps particle " + std::to_string(l) +
                             " to a pose that is not a finite rigid transform");
  }
  const double st = options_.sigma_translation_m * noise_scale;
  const double sr = options_.sigma_rotation_rad * noise_scale;
  if (st > 0 || sr > 0) {
    std::normal_distribution<double> normal(0.0, 1.0);
    const bool planar = options_.planar_noise;
    for (int l = 0; l < n; ++l) {
      Vec3 dt = Vec3::Zero(), omega = Vec3::Zero();
      if (st > 0) {
        dt.x() = st * normal(rng_);
        dt.y() = st * normal(rng_);
        if (!planar) dt.z() = st * normal(rng_);
      }
      if (sr > 0) {
        if (!planar) {
          omega.x() = sr * normal(rng_);
          omega.y() = sr * normal(rng_);
        }
        omega.z() = sr * normal(rng_);
      }
      poses[l].translation() += dt;
      const double angle = omega.norm();
      if (angle > 0) poses[l].linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() * poses[l].linear();
    }
  }
  for (int l = 0; l < n; ++l) particles_[l].X_WO = poses[l];
  const double s = beam_.SwitchProbability(static_cast<bool>(motion));
  pending_switch_ = pending_switch_ < 0 ? s : pending_switch_ + s - 2 * pending_switch_ * s;
  ComputeGroups();
  return Status::Ok();
}

// ---------------------------------------------------------------------------
Status ParticleFilter::CheckObservation(const DepthImage& observed, const Pose3& X_WC, const char* what) const {
  const int W = options_.image_width_px, H = options_.image_height_px;
  if (observed.width_px != W || observed.height_px != H)
    return InvalidArgument(std::string(what) + ": observed image is " + std::to_string(observed.width_px) + "x" +
                           std::to_string(observed.height_px) + ", the filter's map is " + std::to_string(W) + "x" +
                           std::to_string(H) + " (use DownsampleDepth)");
  if (observed.depth_m.size() != static_cast<size_t>(W) * H)
    return InvalidArgument(std::string(what) + ": observed.depth_m has " + std::to_string(observed.depth_m.size()) +
                           " values for a " + std::to_string(W) + "x" + std::to_string(H) + " image");
  for (size_t i = 0; i < observed.depth_m.size(); ++i) {
    const float z = observed.depth_m[i];
    if (!std::isfinite(z) || z < 0)
      return InvalidArgument(std::string(what) + ": observed.depth_m[" + std::to_string(i) + "] (u " +
                             std::to_string(i % W) + ", v " + std::to_string(i / W) + ") is " + std::to_string(z) +
                             "; depths must be finite and >= 0 (0 = no return)");
  }
  if (!IsValidPose(X_WC)) return InvalidArgument(std::string(what) + ": X_WC is not a finite rigid transform");
  return Status::Ok();
}

Status ParticleFilter::Update(const DepthImage& observed, const Pose3& X_WC) {
  if (!initialized()) return FailedPrecondition("filter.update: the filter has no particles (call Initialize)");
  VANTAGE_RETURN_IF_ERROR(CheckObservation(observed, X_WC, "filter.update"));
  const int n = size();
  const double s = pending_switch_ < 0 ? beam_.SwitchProbability(false) : pending_switch_;

  // 1. Predicted images of the particles whose pose or camera changed.
  std::vector<char> render(n);
  for (int l = 0; l < n; ++l)
    render[l] = !(cache_[l].valid && SamePose(cache_[l].X_WO, particles_[l].X_WO) && SamePose(cache_[l].X_WC, X_WC));
  std::vector<SparseDepth> fresh(n);
  std::vector<Status> status(n);
  ParallelWorkers(n, options_.num_threads, [&](int w, int l) {
    if (!render[l]) return;
    auto image = renderers_[w]->Render(particles_[l].X_WO, X_WC);
    if (!image.ok()) {
      status[l] = image.status();
      return;
    }
    if (image->width_px != options_.image_width_px || image->height_px != options_.image_height_px ||
        image->depth_m.size() != static_cast<size_t>(image->width_px) * image->height_px) {
      status[l] = Internal("filter.update: the renderer returned an image of the wrong size");
      return;
    }
    fresh[l] = ToSparse(*image);
  });
  VANTAGE_RETURN_IF_ERROR(FirstError(status));

  // 2. Eq. 6.4 per particle: transition, marginal likelihood, posterior.
  std::vector<std::vector<float>> maps(n);
  std::vector<double> ll(n, 0.0);
  ParallelWorkers(n, options_.num_threads, [&](int, int l) {
    const SparseDepth& image = render[l] ? fresh[l] : cache_[l].image;
    const std::vector<float>& prior = particles_[l].occupancy;
    std::vector<float> map(prior.size());
    for (size_t i = 0; i < prior.size(); ++i) map[i] = Transitioned(prior[i], s);
    double sum = 0.0;
    for (size_t k = 0; k < image.pixels.size(); ++k) {
      const int i = image.pixels[k];
      const double z = observed.depth_m[i], d = image.depth_m[k];
      if (!beam_.Informative(z, d)) continue;
      const PixelUpdate u = beam_.Update(z, d, map[i]);
      sum += u.log_likelihood_ratio;
      map[i] = static_cast<float>(u.posterior);
    }
    maps[l] = std::move(map);
    ll[l] = sum;
  });

  // 3. Commit: weights, maps, images.
  std::vector<double> log_w(n);
  for (int l = 0; l < n; ++l) log_w[l] = particles_[l].log_weight + options_.likelihood_exponent * ll[l];
  Normalise(log_w);
  for (int l = 0; l < n; ++l) {
    particles_[l].log_weight = log_w[l];
    particles_[l].occupancy = std::move(maps[l]);
    if (render[l]) {
      cache_[l].valid = true;
      cache_[l].X_WO = particles_[l].X_WO;
      cache_[l].X_WC = X_WC;
      cache_[l].image = std::move(fresh[l]);
      ++images_rendered_;
    }
  }
  last_log_likelihood_ = std::move(ll);
  pending_switch_ = -1.0;
  has_camera_ = true;
  last_X_WC_ = X_WC;
  RefreshDerived();
  return Status::Ok();
}

Status ParticleFilter::WarmCache(const std::vector<int>& which) {
  if (!has_camera_) return Status::Ok();
  std::vector<int> todo;
  for (int l : which)
    if (!(cache_[l].valid && SamePose(cache_[l].X_WO, particles_[l].X_WO) && SamePose(cache_[l].X_WC, last_X_WC_)))
      todo.push_back(l);
  std::vector<SparseDepth> fresh(todo.size());
  std::vector<Status> status(todo.size());
  ParallelWorkers(static_cast<int>(todo.size()), options_.num_threads, [&](int w, int k) {
    auto image = renderers_[w]->Render(particles_[todo[k]].X_WO, last_X_WC_);
    if (!image.ok()) {
      status[k] = image.status();
      return;
    }
    if (image->depth_m.size() != particles_[todo[k]].occupancy.size()) {
      status[k] = Internal("filter: the renderer returned an image of the wrong size");
      return;
    }
    fresh[k] = ToSparse(*image);
  });
  VANTAGE_RETURN_IF_ERROR(FirstError(status));
  for (size_t k = 0; k < todo.size(); ++k) {
    CachedImage& c = cache_[todo[k]];
    c.valid = true;
    c.X_WO = particles_[todo[k]].X_WO;
    c.X_WC = last_X_WC_;
    c.image = std::move(fresh[k]);
    ++images_rendered_;
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
bool ParticleFilter::ResampleIfDegenerate() {
  if (!initialized()) return false;
  if (EffectiveSampleSize() >= options_.resample_ess_fraction * size()) return false;
  Resample();
  return true;
}

Status ParticleFilter::ApplyLogPrior(const std::function<double(const Pose3& X_WO)>& log_prior) {
  if (!initialized()) return FailedPrecondition("filter.apply_log_prior: the filter has no particles (call Initialize)");
  std::vector<double> log_w(particles_.size());
  for (size_t l = 0; l < particles_.size(); ++l) {
    const double lp = log_prior(particles_[l].X_WO);
    if (!std::isfinite(lp))
      return InvalidArgument("filter.apply_log_prior: the prior of particle " + std::to_string(l) + " is not finite");
    log_w[l] = particles_[l].log_weight + lp;
  }
  Normalise(log_w);
  for (size_t l = 0; l < particles_.size(); ++l) particles_[l].log_weight = log_w[l];
  return Status::Ok();
}

void ParticleFilter::Resample() {
  if (!initialized()) return;
  const int n = size();
  const std::vector<double> w = Weights();
  // Systematic (low-variance) resampling, Thrun et al. 2005, Table 4.4: one
  // uniform r in [0, 1/N), the N pointers r + m/N through the cumulative weights.
  const double step = 1.0 / n;
  const double r = std::uniform_real_distribution<double>(0.0, step)(rng_);
  std::vector<int> pick(n);
  double c = w[0];
  int i = 0;
  for (int m = 0; m < n; ++m) {
    const double u = r + m * step;
    while (u > c && i < n - 1) c += w[++i];
    pick[m] = i;
  }
  std::vector<Particle> particles(n);
  std::vector<CachedImage> cache(n);
  std::vector<MapEntropy> map_entropy(n);
  std::vector<double> last_ll(n);
  const double log_uniform = -std::log(static_cast<double>(n));
  for (int m = 0; m < n; ++m) {
    particles[m] = particles_[pick[m]];
    particles[m].log_weight = log_uniform;
    cache[m] = cache_[pick[m]];
    map_entropy[m] = map_entropy_[pick[m]];
    last_ll[m] = last_log_likelihood_[pick[m]];
  }
  particles_ = std::move(particles);
  cache_ = std::move(cache);
  map_entropy_ = std::move(map_entropy);
  last_log_likelihood_ = std::move(last_ll);
  ComputeGroups();
}

Status ParticleFilter::Replenish(const std::vector<Pose3>& candidates) {
  return Replenish(candidates, options_.replenish_fraction);
}

Status ParticleFilter::Replenish(const std::vector<Pose3>& candidates, double fraction) {
  if (!initialized()) return FailedPrecondition("filter.replenish: the filter has no particles (call Initialize)");
  if (!(fraction >= 0 && fraction <= 1))
    return InvalidArgument("filter.replenish: fraction must be in [0, 1] (got " + std::to_string(fraction) + ")");
  const int n = size();
  const int k = static_cast<int>(std::min<long long>(static_cast<long long>(candidates.size()), std::llround(fraction * n)));
  for (int j = 0; j < k; ++j)
    if (!IsValidPose(candidates[j]))
      return InvalidArgument("filter.replenish: candidates[" + std::to_string(j) + "] is not a finite rigid transform");
  if (k == 0) return Status::Ok();
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return particles_[a].log_weight < particles_[b].log_weight; });
  // Their images at the last camera first (the one step that can fail), so
  // the planner's HypotheticalEntropy calls find them cached.
  std::vector<CachedImage> images(k);
  if (has_camera_) {
    std::vector<Status> status(k);
    ParallelWorkers(k, options_.num_threads, [&](int w, int j) {
      auto image = renderers_[w]->Render(candidates[j], last_X_WC_);
      if (!image.ok()) {
        status[j] = image.status();
        return;
      }
      if (image->depth_m.size() != particles_[0].occupancy.size()) {
        status[j] = Internal("filter.replenish: the renderer returned an image of the wrong size");
        return;
      }
      images[j] = {true, candidates[j], last_X_WC_, ToSparse(*image)};
    });
    VANTAGE_RETURN_IF_ERROR(FirstError(status));
    images_rendered_ += k;
  }
  const size_t pixels = static_cast<size_t>(options_.image_width_px) * options_.image_height_px;
  const std::vector<float> prior_map(pixels, static_cast<float>(options_.occupancy_prior));
  const MapEntropy prior_entropy = ComputeMapEntropy(prior_map);
  const double log_mean = -std::log(static_cast<double>(n));  // the mean of normalised weights
  for (int j = 0; j < k; ++j) {
    const int l = order[j];
    particles_[l].X_WO = candidates[j];
    particles_[l].log_weight = log_mean;
    particles_[l].occupancy = prior_map;
    cache_[l] = std::move(images[j]);
    map_entropy_[l] = prior_entropy;
    last_log_likelihood_[l] = 0.0;
  }
  std::vector<double> log_w(n);
  for (int l = 0; l < n; ++l) log_w[l] = particles_[l].log_weight;
  Normalise(log_w);
  for (int l = 0; l < n; ++l) particles_[l].log_weight = log_w[l];
  ComputeGroups();
  return Status::Ok();
}

// ---------------------------------------------------------------------------
Result<PoseEstimate> ParticleFilter::Estimate() const {
  if (!initialized()) return FailedPrecondition("filter.estimate: the filter has no particles (call Initialize)");
  const std::vector<double> w = Weights();
  Vec3 mean_t = Vec3::Zero();
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (int l = 0; l < size(); ++l) {
    mean_t += w[l] * particles_[l].X_WO.translation();
    const Quat q(particles_[l].X_WO.linear());
    const Eigen::Vector4d v(q.w(), q.x(), q.y(), q.z());
    M += w[l] * v * v.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(M);
  const Eigen::Vector4d v = eig.eigenvectors().col(3);  // eigenvalues ascending
  const Mat3 R_mean = Quat(v(0), v(1), v(2), v(3)).normalized().toRotationMatrix();
  PoseEstimate e;
  e.X_WO = MakePose(R_mean, mean_t);
  for (int l = 0; l < size(); ++l) {
    Eigen::Matrix<double, 6, 1> r;
    r.head<3>() = particles_[l].X_WO.translation() - mean_t;
    r.tail<3>() = LogRotation(particles_[l].X_WO.linear() * R_mean.transpose());
    e.covariance += w[l] * r * r.transpose();
  }
  return e;
}

double ParticleFilter::EffectiveSampleSize() const {
  if (!initialized()) return 0.0;
  double s = 0.0;
  for (const auto& p : particles_) s += std::exp(2.0 * p.log_weight);
  return s > 0 ? 1.0 / s : 0.0;
}

double ParticleFilter::WeightEntropyNats(const std::vector<double>& log_w) const {
  std::vector<double> mass(num_groups_, 0.0);
  for (size_t l = 0; l < log_w.size(); ++l) mass[group_[l]] += std::exp(log_w[l]);
  double h = 0.0;
  for (double m : mass)
    if (m > 0) h -= m * std::log(m);
  return h;
}

double ParticleFilter::Entropy() const { return EntropyBreakdown().total(); }

EntropyParts ParticleFilter::EntropyBreakdown() const {
  if (!initialized()) return {};
  std::vector<double> log_w(size());
  double occupancy = 0.0;
  for (int l = 0; l < size(); ++l) {
    log_w[l] = particles_[l].log_weight;
    occupancy += std::exp(log_w[l]) * map_entropy_[l].now;
  }
  return {WeightEntropyNats(log_w) / kLn2, occupancy / kLn2};
}

Result<double> ParticleFilter::HypotheticalEntropy(const DepthImage& expected_observation, const Pose3& X_WC,
                                                   const PoseMotion& motion, double noise_scale,
                                                   TargetDepthRenderer& renderer) const {
  VANTAGE_ASSIGN_OR_RETURN(EntropyParts parts,
                           HypotheticalEntropyBreakdown(expected_observation, X_WC, motion, noise_scale, renderer));
  return parts.total();
}

Result<EntropyParts> ParticleFilter::HypotheticalEntropyBreakdown(const DepthImage& expected_observation,
                                                                  const Pose3& X_WC, const PoseMotion& motion,
                                                                  double noise_scale,
                                                                  TargetDepthRenderer& renderer) const {
  if (!initialized())
    return FailedPrecondition("filter.hypothetical_entropy: the filter has no particles (call Initialize)");
  if (pending_switch_ >= 0)
    return FailedPrecondition("filter.hypothetical_entropy: a Predict awaits its Update; plan from an updated filter");
  VANTAGE_RETURN_IF_ERROR(CheckObservation(expected_observation, X_WC, "filter.hypothetical_entropy"));
  if (!(std::isfinite(noise_scale) && noise_scale >= 0))
    return InvalidArgument("filter.hypothetical_entropy: noise_scale must be finite and >= 0 (got " +
                           std::to_string(noise_scale) + ")");
  const PinholeCamera& cam = renderer.camera();
  if (cam.width_px != options_.image_width_px || cam.height_px != options_.image_height_px)
    return InvalidArgument("filter.hypothetical_entropy: the renderer's camera is " + std::to_string(cam.width_px) +
                           "x" + std::to_string(cam.height_px) + ", not the filter's map size");
  const int n = size();
  const bool push = static_cast<bool>(motion);
  const double s = beam_.SwitchProbability(push);
  const double st = noise_scale * options_.sigma_translation_m;
  const double extra_variance = st * st;
  std::vector<double> log_w(n), map_h(n);
  SparseDepth scratch;
  for (int l = 0; l < n; ++l) {
    const Particle& p = particles_[l];
    const Pose3 X = push ? motion(p.X_WO) : p.X_WO;
    if (!IsValidPose(X))
      return InvalidArgument("filter.hypothetical_entropy: the motion maps particle " + std::to_string(l) +
                             " to a pose that is not a finite rigid transform");
    const SparseDepth* image = &cache_[l].image;
    if (!(cache_[l].valid && SamePose(cache_[l].X_WO, X) && SamePose(cache_[l].X_WC, X_WC))) {
      VANTAGE_ASSIGN_OR_RETURN(const DepthImage rendered, renderer.Render(X, X_WC));
      if (rendered.depth_m.size() != p.occupancy.size())
        return Internal("filter.hypothetical_entropy: the renderer returned an image of the wrong size");
      scratch = ToSparse(rendered);
      image = &scratch;
    }
    double ll = 0.0, dh = 0.0;
    for (size_t k = 0; k < image->pixels.size(); ++k) {
      const int i = image->pixels[k];
      const double z = expected_observation.depth_m[i], d = image->depth_m[k];
      if (!beam_.Informative(z, d)) continue;
      const float prior = Transitioned(p.occupancy[i], s);
      const PixelUpdate u = beam_.Update(z, d, prior, extra_variance);
      ll += u.log_likelihood_ratio;
      dh += BinaryEntropy(static_cast<float>(u.posterior)) - BinaryEntropy(prior);
    }
    log_w[l] = p.log_weight + options_.likelihood_exponent * ll;
    map_h[l] = (push ? map_entropy_[l].after_push : map_entropy_[l].after_look) + dh;
  }
  Normalise(log_w);
  double occupancy = 0.0;
  for (int l = 0; l < n; ++l) occupancy += std::exp(log_w[l]) * map_h[l];
  return EntropyParts{WeightEntropyNats(log_w) / kLn2, occupancy / kLn2};
}

// ---------------------------------------------------------------------------
ParticleFilter::MapEntropy ParticleFilter::ComputeMapEntropy(const std::vector<float>& occupancy) const {
  const double s_look = options_.beam.switch_after_look, s_push = options_.beam.switch_after_push;
  MapEntropy e;
  // Runs of equal values are common (pixels never covered keep the prior's
  // trajectory), so the last value's entropies are reused.
  float last = std::numeric_limits<float>::quiet_NaN();
  double h_now = 0, h_look = 0, h_push = 0;
  for (const float p : occupancy) {
    if (!(p == last)) {
      last = p;
      h_now = BinaryEntropy(p);
      h_look = BinaryEntropy(Transitioned(p, s_look));
      h_push = BinaryEntropy(Transitioned(p, s_push));
    }
    e.now += h_now;
    e.after_look += h_look;
    e.after_push += h_push;
  }
  return e;
}

void ParticleFilter::RefreshDerived() {
  map_entropy_.assign(particles_.size(), MapEntropy{});
  ParallelWorkers(size(), options_.num_threads,
                  [&](int, int l) { map_entropy_[l] = ComputeMapEntropy(particles_[l].occupancy); });
  ComputeGroups();
}

void ParticleFilter::ComputeGroups() {
  const int n = size();
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  const auto pose_bytes = [&](int l) { return particles_[l].X_WO.matrix().data(); };
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const int c = std::memcmp(pose_bytes(a), pose_bytes(b), sizeof(double) * 16);
    return c != 0 ? c < 0 : a < b;
  });
  group_.assign(n, -1);
  num_groups_ = 0;
  for (int begin = 0; begin < n;) {
    int end = begin + 1;
    while (end < n && SamePose(particles_[order[begin]].X_WO, particles_[order[end]].X_WO)) ++end;
    // Within a run of equal poses, equal maps make one atom.
    for (int a = begin; a < end; ++a) {
      const int la = order[a];
      for (int b = begin; b < a && group_[la] < 0; ++b)
        if (particles_[order[b]].occupancy == particles_[la].occupancy) group_[la] = group_[order[b]];
      if (group_[la] < 0) group_[la] = num_groups_++;
    }
    begin = end;
  }
}

// ---------------------------------------------------------------------------
std::string ParticleFilter::Snapshot() const {
  std::ostringstream out(std::ios::binary);
  BinaryWriter w(out);
  w.String(kSnapshotMagic);
  w.Pod(kSnapshotVersion);
  w.String(OptionBytes(options_));
  w.Pod<std::uint64_t>(particles_.size());
  for (size_t l = 0; l < particles_.size(); ++l) {
    w.Pod(Eigen::Matrix4d(particles_[l].X_WO.matrix()));
    w.Pod(particles_[l].log_weight);
    w.Vector(particles_[l].occupancy);
    w.Pod(last_log_likelihood_[l]);
  }
  w.Pod(pending_switch_);
  w.Pod<std::uint8_t>(has_camera_ ? 1 : 0);
  w.Pod(Eigen::Matrix4d(last_X_WC_.matrix()));
  std::ostringstream engine;
  engine << rng_;
  w.String(engine.str());
  return out.str();
}

Status ParticleFilter::Restore(const std::string& bytes) {
  std::istringstream in(bytes, std::ios::binary);
  BinaryReader r(in, 1u << 26);
  const auto bad = [](const std::string& why) { return DataLoss("particle filter snapshot: " + why); };
  if (r.String() != kSnapshotMagic) return bad("not a particle filter snapshot");
  if (const auto v = r.Pod<std::int32_t>(); v != kSnapshotVersion)
    return bad("format version " + std::to_string(v) + ", this build reads " + std::to_string(kSnapshotVersion));
  if (r.String() != OptionBytes(options_)) return bad("taken with other filter options than this filter's");
  const auto n = r.Pod<std::uint64_t>();
  if (!r.ok()) return bad("truncated or corrupt");
  if (n != 0 && n != static_cast<std::uint64_t>(options_.num_particles))
    return bad(std::to_string(n) + " particles, num_particles is " + std::to_string(options_.num_particles));
  const size_t pixels = static_cast<size_t>(options_.image_width_px) * options_.image_height_px;
  std::vector<Particle> particles(n);
  std::vector<double> last_ll(n);
  for (size_t l = 0; l < n; ++l) {
    const Eigen::Matrix4d X = r.Pod<Eigen::Matrix4d>();
    particles[l].X_WO.matrix() = X;
    particles[l].log_weight = r.Pod<double>();
    particles[l].occupancy = r.Vector<float>();
    last_ll[l] = r.Pod<double>();
    if (!r.ok()) return bad("truncated or corrupt");
    const std::string which = "particle " + std::to_string(l);
    if (!IsValidPose(particles[l].X_WO) || X.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      return bad(which + " has a pose that is not a finite rigid transform");
    if (std::isnan(particles[l].log_weight) || particles[l].log_weight > 1e-9)
      return bad(which + " has a log weight that is NaN or positive");
    if (particles[l].occupancy.size() != pixels)
      return bad(which + " has " + std::to_string(particles[l].occupancy.size()) + " occupancy values for " +
                 std::to_string(pixels) + " pixels");
    for (float p : particles[l].occupancy)
      if (!(p >= 0 && p <= 1)) return bad(which + " has an occupancy outside [0, 1]");
    if (!std::isfinite(last_ll[l])) return bad(which + " has a non-finite log-likelihood");
  }
  const double pending_switch = r.Pod<double>();
  const bool has_camera = r.Pod<std::uint8_t>() != 0;
  Pose3 last_X_WC = Pose3::Identity();
  last_X_WC.matrix() = r.Pod<Eigen::Matrix4d>();
  const std::string engine_text = r.String();
  if (!r.ok()) return bad("truncated or corrupt");
  if (in.peek() != std::char_traits<char>::eof()) return bad("trailing bytes after the end");
  if (!(pending_switch == -1.0 || (pending_switch >= 0 && pending_switch <= 0.5)))
    return bad("the pending switch probability is out of range");
  if (!IsValidPose(last_X_WC) || last_X_WC.matrix().row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    return bad("the last camera pose is not a finite rigid transform");
  if (n > 0) {
    std::vector<double> log_w(n);
    for (size_t l = 0; l < n; ++l) log_w[l] = particles[l].log_weight;
    if (!(std::abs(LogSumExp(log_w)) < 1e-6)) return bad("the weights do not sum to 1");
  }
  RandomEngine engine;
  std::istringstream engine_in(engine_text);
  engine_in >> engine;
  if (engine_in.fail()) return bad("the random engine's state does not parse");

  // The images of the restored particles; on a render error the filter goes
  // back to what it was.
  std::vector<Particle> old_particles = std::move(particles_);
  std::vector<CachedImage> old_cache = std::move(cache_);
  const bool old_has_camera = has_camera_;
  const Pose3 old_X_WC = last_X_WC_;
  const std::int64_t old_rendered = images_rendered_;
  particles_ = std::move(particles);
  cache_.assign(n, CachedImage{});
  has_camera_ = has_camera;
  last_X_WC_ = last_X_WC;
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  if (Status st = WarmCache(all); !st.ok()) {
    particles_ = std::move(old_particles);
    cache_ = std::move(old_cache);
    has_camera_ = old_has_camera;
    last_X_WC_ = old_X_WC;
    images_rendered_ = old_rendered;
    return st;
  }
  last_log_likelihood_ = std::move(last_ll);
  pending_switch_ = pending_switch;
  rng_ = engine;
  RefreshDerived();
  return Status::Ok();
}

}  // namespace vantage
