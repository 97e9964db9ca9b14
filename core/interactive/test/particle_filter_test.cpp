// The Rao-Blackwellised particle filter of sec. 6.4.1, its beam model and the
// target renderer, against hand computations, the exact grid posterior of a
// one-row toy world, and invariants (resampling, snapshots, bad input).
#include "core/interactive/particle_filter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>
#include <map>
#include <random>
#include <thread>

#include "core/common/parallel.h"
#include "core/interactive/beam_model.h"
#include "core/interactive/target_renderer.h"
#include "core/mesh/object_database.h"
#include "core/mesh/primitives.h"
#include "core/render/renderer.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kPitch = 0.01;  // metres of target x per pixel of the one-row sensor

// ---------------------------------------------------------------------------
// A one-row depth sensor (W x 1 pixels) for toy worlds: the target is a bar
// covering the pixels u with |u − c| <= half_width, c = x(X_WO) / kPitch, at
// the depth z(X_WO) − z(X_WC). Counts its renders (shared by its clones).
class LineRenderer final : public TargetDepthRenderer {
 public:
  LineRenderer(int width, double half_width_px, std::shared_ptr<std::atomic<int>> renders = nullptr)
      : half_width_(half_width_px), renders_(renders ? renders : std::make_shared<std::atomic<int>>(0)) {
    camera_.width_px = width;
    camera_.height_px = 1;
    camera_.cx_px = (width - 1) / 2.0;
    camera_.cy_px = 0;
  }
  const PinholeCamera& camera() const override { return camera_; }
  Result<DepthImage> Render(const Pose3& X_WO, const Pose3& X_WC) override {
    if (!IsValidPose(X_WO) || !IsValidPose(X_WC)) return InvalidArgument("line renderer: bad pose");
    ++*renders_;
    DepthImage d;
    d.width_px = camera_.width_px;
    d.height_px = 1;
    d.depth_m.assign(camera_.width_px, 0.0f);
    const double c = X_WO.translation().x() / kPitch;
    const double depth = X_WO.translation().z() - X_WC.translation().z();
    for (int u = 0; u < camera_.width_px; ++u)
      if (std::abs(u - c) <= half_width_ + 1e-9 && depth > 0) d.depth_m[u] = static_cast<float>(depth);
    return d;
  }
  Result<std::unique_ptr<TargetDepthRenderer>> Clone() const override {
    return std::unique_ptr<TargetDepthRenderer>(new LineRenderer(*this));
  }
  int renders() const { return *renders_; }
  std::shared_ptr<std::atomic<int>> counter() const { return renders_; }

 private:
  PinholeCamera camera_;
  double half_width_;
  std::shared_ptr<std::atomic<int>> renders_;
};

// A one-row renderer that always fails.
class Failing final : public TargetDepthRenderer {
 public:
  explicit Failing(int w) { cam_.width_px = w, cam_.height_px = 1; }
  const PinholeCamera& camera() const override { return cam_; }
  Result<DepthImage> Render(const Pose3&, const Pose3&) override { return Internal("renderer broke"); }
  Result<std::unique_ptr<TargetDepthRenderer>> Clone() const override {
    return std::unique_ptr<TargetDepthRenderer>(new Failing(cam_.width_px));
  }

 private:
  PinholeCamera cam_;
};

Pose3 At(double c_px, double depth_m = 1.0) { return MakePose(Mat3::Identity(), Vec3(c_px * kPitch, 0, depth_m)); }
double PixelOf(const Pose3& X) { return X.translation().x() / kPitch; }

DepthImage Row(const std::vector<float>& z) {
  DepthImage d;
  d.width_px = static_cast<int>(z.size());
  d.height_px = 1;
  d.depth_m = z;
  return d;
}

ParticleFilterOptions LineOptions(int particles, int width) {
  ParticleFilterOptions o;
  o.num_particles = particles;
  o.image_width_px = width;
  o.image_height_px = 1;
  o.sigma_translation_m = 0;
  o.sigma_rotation_rad = 0;
  return o;
}

ParticleFilter MakeLineFilter(const ParticleFilterOptions& o, double half_width_px = 1.0,
                              std::shared_ptr<std::atomic<int>> renders = nullptr) {
  auto f = ParticleFilter::Create(o, std::make_unique<LineRenderer>(o.image_width_px, half_width_px, renders));
  EXPECT_TRUE(f.ok()) << f.status().ToString();
  return std::move(f).value();
}

// Translation by `dc` pixels along the row.
PoseMotion Shift(double dc) {
  return [dc](const Pose3& X) {
    Pose3 out = X;
    out.translation().x() += dc * kPitch;
    return out;
  };
}

// ---------------------------------------------------------------------------
TEST(BeamModel, DensitiesAndPosteriorByHand) {
  const BeamModel m;  // defaults
  const BeamModelOptions& o = m.options();
  const double eps = o.outlier_probability, R = o.max_range_m;
  EXPECT_NEAR(m.Sigma(1.0), 0.005, 1e-12);  // the documented 5 mm at 1 m
  EXPECT_NEAR(m.Sigma(2.0), 0.014, 1e-12);
  const double s = 0.005, g0 = 1.0 / (std::sqrt(2 * kPi) * s);
  EXPECT_NEAR(m.VisibleDensity(1.0, 1.0), (1 - eps) * g0 + eps / R, 1e-9);
  EXPECT_NEAR(m.VisibleDensity(1.005, 1.0), (1 - eps) * g0 * std::exp(-0.5) + eps / R, 1e-9);
  EXPECT_NEAR(m.VisibleDensity(1.5, 1.0), eps / R, 1e-12);  // only the outlier is left
  // Extra variance widens the Gaussian: σ² = 25e-6 + 75e-6 → σ = 1 cm.
  EXPECT_NEAR(m.VisibleDensity(1.0, 1.0, 75e-6), (1 - eps) / (std::sqrt(2 * kPi) * 0.01) + eps / R, 1e-9);
  EXPECT_NEAR(m.OccludedDensity(0.6, 1.0), (1 - eps) / 1.0 + eps / R, 1e-12);
  EXPECT_NEAR(m.OccludedDensity(0.6, 2.0), (1 - eps) / 2.0 + eps / R, 1e-12);
  EXPECT_NEAR(m.OccludedDensity(1.2, 1.0), eps / R, 1e-12);

  const double pi = 0.3, z = 0.6, d = 1.0;
  const double p1 = m.OccludedDensity(z, d), p0 = m.VisibleDensity(z, d);
  EXPECT_NEAR(m.PixelLikelihood(z, d, pi), pi * p1 + (1 - pi) * p0, 1e-12);
  EXPECT_NEAR(m.OccupancyPosterior(z, d, pi), pi * p1 / (pi * p1 + (1 - pi) * p0), 1e-12);
  const PixelUpdate u = m.Update(z, d, pi);
  EXPECT_NEAR(u.log_likelihood_ratio, std::log((pi * p1 + (1 - pi) * p0) * R), 1e-12);
  EXPECT_NEAR(u.posterior, m.OccupancyPosterior(z, d, pi), 1e-15);

  // Uninformative pixels: no return, beyond range, target off the ray.
  for (auto [zz, dd] : {std::pair{0.0, 1.0}, std::pair{3.6, 1.0}, std::pair{0.8, 0.0}}) {
    EXPECT_FALSE(m.Informative(zz, dd));
    EXPECT_DOUBLE_EQ(m.PixelLikelihood(zz, dd, pi), 1.0 / R);
    EXPECT_EQ(m.Update(zz, dd, pi).log_likelihood_ratio, 0.0);
    EXPECT_EQ(m.Update(zz, dd, pi).posterior, pi);
  }
  // The occupancy chain.
  EXPECT_NEAR(BeamModel::Transition(1.0, 0.2), 0.8, 1e-15);
  EXPECT_NEAR(BeamModel::Transition(0.0, 0.2), 0.2, 1e-15);
  EXPECT_NEAR(BeamModel::Transition(0.5, 0.2), 0.5, 1e-15);
  EXPECT_EQ(m.SwitchProbability(false), o.switch_after_look);
  EXPECT_EQ(m.SwitchProbability(true), o.switch_after_push);
  EXPECT_GT(o.switch_after_push, o.switch_after_look);
  EXPECT_NEAR(BinaryEntropy(0.5), std::log(2.0), 1e-15);
  EXPECT_EQ(BinaryEntropy(0.0), 0.0);
  EXPECT_EQ(BinaryEntropy(1.0), 0.0);

  // The background variant of the occluded branch.
  BeamModelOptions bg;
  bg.occluder_density = OccluderDensity::kBackground;
  auto mb = BeamModel::Create(bg);
  ASSERT_TRUE(mb.ok());
  EXPECT_NEAR(mb->OccludedDensity(0.6, 1.0), (1 - eps) / R + eps / R, 1e-12);
  EXPECT_NEAR(mb->OccludedDensity(1.2, 1.0), eps / R, 1e-12);
}

TEST(BeamModel, ValidateNamesTheField) {
  auto bad = [](auto mutate, const char* field) {
    BeamModelOptions o;
    mutate(o);
    const Status st = o.Validate();
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << field;
    EXPECT_NE(st.message().find(field), std::string::npos) << st.message();
    EXPECT_FALSE(BeamModel::Create(o).ok());
  };
  EXPECT_TRUE(BeamModelOptions{}.Validate().ok());
  bad([](BeamModelOptions& o) { o.sigma_a_m = 0; }, "sigma_a_m");
  bad([](BeamModelOptions& o) { o.sigma_b_per_m = -1; }, "sigma_b_per_m");
  bad([](BeamModelOptions& o) { o.max_range_m = std::nan(""); }, "max_range_m");
  bad([](BeamModelOptions& o) { o.outlier_probability = 0; }, "outlier_probability");
  bad([](BeamModelOptions& o) { o.switch_after_look = 0.6; }, "switch_after_look");
  bad([](BeamModelOptions& o) { o.switch_after_push = -0.1; }, "switch_after_push");
}

// ---------------------------------------------------------------------------
// The exact posterior of the one-row world: for every grid position c of the
// target, the likelihood of the observation sequence is a product over pixels
// of a sum over every occupancy sequence (o_0 .. o_T) of that pixel — written
// out by enumeration here, independently of the filter's recursion.
struct ToyStep {
  double shift_px = 0;  // push before the observation (0 and !push: a look)
  bool push = false;
  std::vector<float> z;
};

double ToyDensity(const BeamModelOptions& b, double z, double d, int o) {
  const double eps = b.outlier_probability, R = b.max_range_m;
  if (o == 0) {
    const double s = b.sigma_a_m + b.sigma_b_per_m * d * d;
    return (1 - eps) * std::exp(-0.5 * (z - d) * (z - d) / (s * s)) / (std::sqrt(2 * kPi) * s) + eps / R;
  }
  return (1 - eps) * (z < d ? 1.0 / d : 0.0) + eps / R;
}

std::vector<double> ExactToyPosterior(const std::vector<int>& positions, const std::vector<ToyStep>& steps,
                                      const BeamModelOptions& b, double prior_occupied, int width, double half_width) {
  const int T = static_cast<int>(steps.size());
  std::vector<double> log_post;
  for (int c0 : positions) {
    double log_l = 0;
    for (int u = 0; u < width; ++u) {
      // Target depth at pixel u at every step.
      std::vector<double> d(T + 1, 0.0);
      double c = c0;
      for (int t = 1; t <= T; ++t) {
        c += steps[t - 1].shift_px;
        d[t] = std::abs(u - c) <= half_width + 1e-9 ? 1.0 : 0.0;
      }
      double total = 0;
      for (int mask = 0; mask < (1 << (T + 1)); ++mask) {
        const auto o = [&](int t) { return (mask >> t) & 1; };
        double p = o(0) ? prior_occupied : 1 - prior_occupied;
        for (int t = 1; t <= T; ++t) {
          const double s = steps[t - 1].push ? b.switch_after_push : b.switch_after_look;
          p *= o(t) == o(t - 1) ? 1 - s : s;
          const double z = steps[t - 1].z[u];
          if (d[t] > 0 && z > 0 && z <= b.max_range_m) p *= ToyDensity(b, z, d[t], o(t)) * b.max_range_m;
        }
        total += p;
      }
      log_l += std::log(total);
    }
    log_post.push_back(log_l);  // uniform prior over positions
  }
  const double m = *std::max_element(log_post.begin(), log_post.end());
  double sum = 0;
  for (double& v : log_post) sum += (v = std::exp(v - m));
  for (double& v : log_post) v /= sum;
  return log_post;
}

TEST(ParticleFilter, MatchesTheExactGridPosteriorOfAOneRowWorld) {
  // 16 pixels; the target is 3 pixels wide at 1 m, at one of 14 positions;
  // an occluder at 0.6 m covers pixels 3..7; a wall at 1.3 m is behind.
  const int W = 16;
  const double half_width = 1.0;
  std::vector<int> positions;
  for (int c = 1; c <= 14; ++c) positions.push_back(c);
  ParticleFilterOptions o = LineOptions(20000, W);
  o.beam.sigma_a_m = 0.2;  // a coarse sensor (σ = 20 cm), so the posterior stays spread
  o.beam.sigma_b_per_m = 0;
  o.beam.switch_after_look = 0.05;
  o.beam.switch_after_push = 0.25;
  o.occupancy_prior = 0.3;
  o.resample_ess_fraction = 0.5;

  RandomEngine noise = MakeEngine(7);
  std::normal_distribution<double> n01(0, 0.01);
  auto observe = [&](int target_c) {
    std::vector<float> z(W);
    for (int u = 0; u < W; ++u) {
      double v = 1.3;
      if (std::abs(u - target_c) <= half_width) v = 1.0;
      if (u >= 3 && u <= 7) v = 0.6;
      z[u] = static_cast<float>(v + n01(noise));
    }
    z[12] = 0;  // a dropout
    return z;
  };
  // The true target starts at c = 5, hidden; two looks, a push by +4 (c = 9:
  // in view), a push by −2 (c = 7: half hidden).
  std::vector<ToyStep> steps = {{0, false, observe(5)}, {0, false, observe(5)}, {4, true, observe(9)},
                                {-2, true, observe(7)}};

  ParticleFilter f = MakeLineFilter(o, half_width);
  RandomEngine draw = MakeEngine(11);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(positions.size()) - 1);
  std::vector<Pose3> poses;
  for (int l = 0; l < o.num_particles; ++l) poses.push_back(At(positions[pick(draw)]));
  ASSERT_TRUE(f.Initialize(poses).ok());
  int resamples = 0;
  double shift = 0;
  for (const ToyStep& s : steps) {
    ASSERT_TRUE(f.Predict(s.push ? Shift(s.shift_px) : PoseMotion{}, 0.0).ok());
    shift += s.shift_px;
    ASSERT_TRUE(f.Update(Row(s.z), Pose3::Identity()).ok());
    resamples += f.ResampleIfDegenerate();
  }
  EXPECT_GE(resamples, 1);  // the comparison covers resampled sets too

  const std::vector<double> exact = ExactToyPosterior(positions, steps, o.beam, o.occupancy_prior, W, half_width);
  std::vector<double> filtered(positions.size(), 0.0);
  const std::vector<double> w = f.Weights();
  for (int l = 0; l < f.size(); ++l) {
    const int c = static_cast<int>(std::lround(PixelOf(f.particles()[l].X_WO) - shift));
    ASSERT_GE(c, 1);
    ASSERT_LE(c, 14);
    filtered[c - 1] += w[l];
  }
  // Tolerance: the particle posterior differs from the exact one through the
  // random initial counts (relative sd sqrt(K/N) ≈ 2.6%) and resampling. Over
  // 12 seeds of the initial draw the largest error was 0.014 (typically
  // 0.007), so 0.03 absolute is about 4 sd. (With N/K particles per position
  // and no resampling the two agree to 1e-5: the filter is exact on a grid.)
  int spread = 0;
  for (size_t k = 0; k < positions.size(); ++k) {
    EXPECT_NEAR(filtered[k], exact[k], 0.03) << "position " << positions[k];
    spread += exact[k] > 0.05;
  }
  EXPECT_GE(spread, 2) << "the toy should leave the posterior spread over several positions";
  // The truth (c = 5) is the most probable position.
  EXPECT_EQ(std::max_element(exact.begin(), exact.end()) - exact.begin(), 4);
}

// ---------------------------------------------------------------------------
TEST(ParticleFilter, TruePoseWinsFreeSpaceLosesHiddenStaysNeutral) {
  // 16 pixels. Occluder at 0.6 m on pixels 1..5, wall at 1.5 m, the target
  // (3 wide, 1 m) visible at c = 10.
  const int W = 16;
  std::vector<float> z(W, 1.5f);
  for (int u = 1; u <= 5; ++u) z[u] = 0.6f;
  for (int u = 9; u <= 11; ++u) z[u] = 1.0f;
  const DepthImage obs = Row(z);
  for (const OccluderDensity density : {OccluderDensity::kUniformToTarget, OccluderDensity::kBackground}) {
    ParticleFilterOptions o = LineOptions(4, W);
    o.beam.occluder_density = density;
    ParticleFilter f = MakeLineFilter(o);
    // A: the true pose; B: in free space (wall seen behind it); C: hidden behind
    // the occluder; D: out of view.
    ASSERT_TRUE(f.Initialize({At(10), At(13), At(3), At(40)}).ok());
    ASSERT_TRUE(f.Update(obs, Pose3::Identity()).ok());
    const auto& ll = f.last_log_likelihoods();
    const double R = o.beam.max_range_m, eps = o.beam.outlier_probability;
    EXPECT_GT(ll[0], 3 * 4.0);                         // ≈ log(π·N(0)·R) ≈ 4.9 per pixel
    EXPECT_NEAR(ll[1], 3 * std::log(eps), 1e-6);       // free space: only the outlier explains it
    EXPECT_EQ(ll[3], 0.0);                             // out of view: the reference
    const std::vector<double> w = f.Weights();
    EXPECT_GT(w[0], 0.99);
    EXPECT_GT(w[2], 1e3 * w[1]);
    if (density == OccluderDensity::kUniformToTarget) {
      // Not penalised, and at most the Occam factor log(R / d) per occluded pixel.
      EXPECT_GE(ll[2], 0.0);
      EXPECT_LE(ll[2], 3 * std::log(R / 1.0) + 1e-9);
    } else {
      EXPECT_LE(ll[2], 0.0);
      EXPECT_GE(ll[2], 3 * std::log(0.5 * (1 - eps)));  // log π⁻ per pixel at the first look
    }
    // Occupancy: in front of the hidden particle → 1; in front of the true one → 0;
    // the out-of-view particle's map only transitions (prior 0.5 stays 0.5).
    for (int u = 2; u <= 4; ++u) EXPECT_GT(f.particles()[2].occupancy[u], 0.99) << u;
    for (int u = 9; u <= 11; ++u) EXPECT_LT(f.particles()[0].occupancy[u], 0.01) << u;
    for (float p : f.particles()[3].occupancy) EXPECT_FLOAT_EQ(p, 0.5f);

    // More looks: the hidden particle's per-look score settles at log((1−s)-ish)
    // per pixel (background variant: ≈ 0) or at most the Occam factor.
    for (int t = 0; t < 5; ++t) {
      ASSERT_TRUE(f.Predict({}, 0).ok());
      ASSERT_TRUE(f.Update(obs, Pose3::Identity()).ok());
    }
    if (density == OccluderDensity::kBackground)
      EXPECT_LT(std::abs(f.last_log_likelihoods()[2]), 0.1);
    else
      EXPECT_NEAR(f.last_log_likelihoods()[2], 3 * std::log(R * (0.98 * (1 - eps) + eps)), 0.05);
  }
}

// ---------------------------------------------------------------------------
TEST(ParticleFilter, EstimateOfKnownParticles) {
  ParticleFilterOptions o = LineOptions(4, 8);
  ParticleFilter f = MakeLineFilter(o);
  // Yaws π ± θ straddle the ±π wrap (quaternions near (0, 0, 0, ±1)).
  const double a = 0.03, b = 0.02, th = 0.2, base = kPi;
  const Vec3 c(0.5, -0.2, 1.0);
  auto yaw = [](double y) { return Mat3(Eigen::AngleAxisd(y, Vec3::UnitZ())); };
  const std::vector<Pose3> poses = {MakePose(yaw(base), c + Vec3(a, 0, 0)), MakePose(yaw(base), c + Vec3(-a, 0, 0)),
                                    MakePose(yaw(base + th), c + Vec3(0, b, 0)),
                                    MakePose(yaw(base - th), c + Vec3(0, -b, 0))};
  ASSERT_TRUE(f.Initialize(poses).ok());
  auto e = f.Estimate();
  ASSERT_TRUE(e.ok());
  EXPECT_LT((e->X_WO.translation() - c).norm(), 1e-12);
  EXPECT_LT(RotationAngle(e->X_WO.linear(), yaw(base)), 1e-9);
  Eigen::Matrix<double, 6, 6> expect = Eigen::Matrix<double, 6, 6>::Zero();
  expect(0, 0) = a * a / 2;
  expect(1, 1) = b * b / 2;
  expect(5, 5) = th * th / 2;
  expect(1, 5) = expect(5, 1) = b * th / 2;  // the rotated particles are the y-displaced ones
  EXPECT_LT((e->covariance - expect).norm(), 1e-9) << e->covariance;

  // Weighted, and rotations about x near π (where the quaternion's sign from
  // the matrix flips between w > 0 and x > 0 branches).
  auto rx = [](double r) { return Mat3(Eigen::AngleAxisd(r, Vec3::UnitX())); };
  const std::vector<Pose3> flips = {MakePose(rx(kPi - 0.1), c), MakePose(rx(-kPi + 0.1), c),
                                    MakePose(rx(kPi - 0.1), c), MakePose(rx(-kPi + 0.1), c)};
  ASSERT_TRUE(f.Initialize(flips, {1, 3, 1, 3}).ok());
  e = f.Estimate();
  ASSERT_TRUE(e.ok());
  // Mean: the rotation π + 0.05 (weights 1/4 at π − 0.1 and 3/4 at π + 0.1, up to
  // the quaternion average's second-order difference from the geodesic mean).
  EXPECT_LT(RotationAngle(e->X_WO.linear(), rx(kPi + 0.05)), 1e-3);
  EXPECT_NEAR(e->covariance(3, 3), 0.25 * 0.15 * 0.15 + 0.75 * 0.05 * 0.05, 1e-4);
  EXPECT_NEAR(e->covariance(4, 4), 0.0, 1e-12);
  EXPECT_LT((e->covariance.topLeftCorner<3, 3>()).norm(), 1e-20);
}

// ---------------------------------------------------------------------------
TEST(ParticleFilter, LowVarianceResamplingKeepsMeansAndCounts) {
  const int n = 1000;
  ParticleFilterOptions o = LineOptions(n, 8);
  ParticleFilter f = MakeLineFilter(o);
  RandomEngine rng = MakeEngine(3);
  std::vector<double> xs(n), w(n);
  for (double& x : xs) x = std::uniform_real_distribution<double>(0, 7)(rng);
  std::sort(xs.begin(), xs.end());  // sorted: the mean's error is bounded by range / N
  for (double& v : w) v = std::exponential_distribution<double>(1.0)(rng);
  std::vector<Pose3> poses;
  for (double x : xs) poses.push_back(At(x));
  ASSERT_TRUE(f.Initialize(poses, w).ok());
  const std::vector<double> wn = f.Weights();
  double m1 = 0, m2 = 0;
  for (int l = 0; l < n; ++l) m1 += wn[l] * xs[l], m2 += wn[l] * xs[l] * xs[l];
  f.Resample();
  double r1 = 0, r2 = 0;
  std::map<double, int> copies;
  for (const Particle& p : f.particles()) {
    const double x = PixelOf(p.X_WO);
    r1 += x / n, r2 += x * x / n;
    ++copies[p.X_WO.translation().x()];
    EXPECT_NEAR(p.log_weight, -std::log(n), 1e-12);
  }
  // Systematic resampling: each particle is copied floor(N w) or ceil(N w) times, so
  // for a monotone f over the sorted particles |Δ mean| <= (f_max − f_min) / N.
  EXPECT_LE(std::abs(r1 - m1), 7.0 / n + 1e-12);
  EXPECT_LE(std::abs(r2 - m2), 49.0 / n + 1e-12);
  for (int l = 0; l < n; ++l) {
    const double key = poses[l].translation().x();
    const int k = copies.count(key) ? copies[key] : 0;
    EXPECT_GE(k, std::floor(n * wn[l]) - 1e-9) << l;
    EXPECT_LE(k, std::ceil(n * wn[l]) + 1e-9) << l;
  }

  // Equal weights: the same particles, in the same order, and no resampling when
  // the ESS is N.
  ASSERT_TRUE(f.Initialize(poses).ok());
  EXPECT_NEAR(f.EffectiveSampleSize(), n, 1e-6);
  EXPECT_FALSE(f.ResampleIfDegenerate());
  f.Resample();
  for (int l = 0; l < n; ++l) EXPECT_TRUE(f.particles()[l].X_WO.isApprox(poses[l], 0)) << l;
}

TEST(ParticleFilter, ResamplingCarriesTheOccupancyMaps) {
  const int W = 12;
  ParticleFilterOptions o = LineOptions(6, W);
  ParticleFilter f = MakeLineFilter(o);
  ASSERT_TRUE(f.Initialize({At(2), At(4), At(6), At(8), At(9), At(10)}).ok());
  std::vector<float> z(W, 1.4f);
  for (int u = 0; u <= 5; ++u) z[u] = 0.5f;  // an occluder over the first half
  z[8] = z[9] = z[10] = 1.0f;              // the target at 9
  ASSERT_TRUE(f.Update(Row(z), Pose3::Identity()).ok());
  std::map<double, std::vector<float>> map_of;
  for (const Particle& p : f.particles()) map_of[PixelOf(p.X_WO)] = p.occupancy;
  EXPECT_LT(f.EffectiveSampleSize(), 0.5 * 6);
  EXPECT_TRUE(f.ResampleIfDegenerate());
  for (const Particle& p : f.particles()) EXPECT_EQ(p.occupancy, map_of[PixelOf(p.X_WO)]);
  // Copies are one atom for the entropy: H(w) is over the distinct particles
  // (a copy has the same pose and map), not log2 N.
  std::map<double, int> count;
  for (const Particle& p : f.particles()) ++count[p.X_WO.translation().x()];
  ASSERT_LT(count.size(), 6u);
  double expected = 0;
  for (const auto& [x, c] : count) expected -= c / 6.0 * std::log2(c / 6.0);
  for (const Particle& p : f.particles())
    for (float q : p.occupancy) expected += BinaryEntropy(q) / std::log(2.0) / 6.0;
  EXPECT_NEAR(f.Entropy(), expected, 1e-9);
}

TEST(ParticleFilter, ReplenishReplacesTheLightestWithTheMeanWeight) {
  const int W = 12;
  ParticleFilterOptions o = LineOptions(5, W);
  o.occupancy_prior = 0.25;
  ParticleFilter f = MakeLineFilter(o);
  ASSERT_TRUE(f.Initialize({At(1), At(3), At(5), At(7), At(9)}, {0.05, 0.4, 0.1, 0.3, 0.15}).ok());
  std::vector<float> z(W, 0.7f);  // everything hidden: maps change, weights a little
  ASSERT_TRUE(f.Update(Row(z), Pose3::Identity()).ok());
  const std::vector<double> before = f.Weights();
  ASSERT_TRUE(f.Replenish({At(2.5), At(4.5), At(6.5)}, 0.4).ok());  // k = round(0.4 * 5) = 2
  const std::vector<double> after = f.Weights();
  // Particles 0 and 2 were the lightest; they are now the first two candidates.
  EXPECT_DOUBLE_EQ(PixelOf(f.particles()[0].X_WO), 2.5);
  EXPECT_DOUBLE_EQ(PixelOf(f.particles()[2].X_WO), 4.5);
  const double total = before[1] + before[3] + before[4] + 2 * 0.2;
  EXPECT_NEAR(after[0], 0.2 / total, 1e-12);
  EXPECT_NEAR(after[2], 0.2 / total, 1e-12);
  EXPECT_NEAR(after[1], before[1] / total, 1e-12);
  for (float p : f.particles()[0].occupancy) EXPECT_EQ(p, 0.25f);
  EXPECT_NE(f.particles()[1].occupancy, f.particles()[0].occupancy);
  // The new particles were rendered at the last camera: a plan finds them cached.
  LineRenderer planner(W, 1.0);
  ASSERT_TRUE(f.HypotheticalEntropy(Row(z), Pose3::Identity(), {}, 1.0, planner).ok());
  EXPECT_EQ(planner.renders(), 0);
  // Default fraction (5% of 5 → 0) replaces nothing; bad input is refused.
  ASSERT_TRUE(f.Replenish({At(11)}).ok());
  EXPECT_DOUBLE_EQ(PixelOf(f.particles()[4].X_WO), 9);
  EXPECT_EQ(f.Replenish({At(1)}, 1.5).code(), StatusCode::kInvalidArgument);
  Pose3 nan_pose = At(1);
  nan_pose(0, 3) = std::nan("");
  const std::string snap = f.Snapshot();
  EXPECT_EQ(f.Replenish({nan_pose}, 1.0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(f.Snapshot(), snap);
}

// ---------------------------------------------------------------------------
TEST(ParticleFilter, PredictNoiseHasTheStatedSpread) {
  const int n = 4000;
  for (const bool planar : {true, false}) {
    ParticleFilterOptions o = LineOptions(n, 8);
    o.sigma_translation_m = 0.005;
    o.sigma_rotation_rad = 0.02;
    o.planar_noise = planar;
    ParticleFilter f = MakeLineFilter(o);
    const Pose3 X0 = MakePose(Mat3(Eigen::AngleAxisd(0.3, Vec3::UnitZ())), Vec3(0.04, 0.0, 1.0));
    ASSERT_TRUE(f.Initialize(std::vector<Pose3>(n, X0)).ok());
    ASSERT_TRUE(f.Predict({}, 2.0).ok());
    Vec3 var_t = Vec3::Zero(), var_r = Vec3::Zero();
    for (const Particle& p : f.particles()) {
      ASSERT_TRUE(IsValidPose(p.X_WO));
      const Vec3 dt = p.X_WO.translation() - X0.translation();
      const Eigen::AngleAxisd aa(p.X_WO.linear() * X0.linear().transpose());
      const Vec3 w = aa.angle() * aa.axis();
      var_t += dt.cwiseProduct(dt) / n;
      var_r += w.cwiseProduct(w) / n;
    }
    const double st = 0.01, sr = 0.04;  // scale 2
    EXPECT_NEAR(std::sqrt(var_t.x()), st, 0.05 * st);
    EXPECT_NEAR(std::sqrt(var_t.y()), st, 0.05 * st);
    EXPECT_NEAR(std::sqrt(var_r.z()), sr, 0.05 * sr);
    if (planar) {
      EXPECT_EQ(var_t.z(), 0.0);
      EXPECT_LT(var_r.x() + var_r.y(), 1e-20);
    } else {
      EXPECT_NEAR(std::sqrt(var_t.z()), st, 0.05 * st);
      EXPECT_NEAR(std::sqrt(var_r.x()), sr, 0.05 * sr);
    }
  }
}

// ---------------------------------------------------------------------------
// A filter unsure where a hidden target is: 12 particles over the row, all
// behind an occluder that covers the whole row.
struct HiddenToy {
  static constexpr int W = 16;
  std::shared_ptr<std::atomic<int>> renders = std::make_shared<std::atomic<int>>(0);
  ParticleFilterOptions options = LineOptions(12, W);
  ParticleFilter filter = MakeLineFilter(options, 1.0, renders);
  DepthImage occluded = Row(std::vector<float>(W, 0.5f));
  DepthImage revealed;  // the occluder pushed away: the target at c = 6, the wall at 1.5 m
  HiddenToy() {
    std::vector<Pose3> poses;
    for (int c = 2; c <= 13; ++c) poses.push_back(At(c));
    EXPECT_TRUE(filter.Initialize(poses).ok());
    EXPECT_TRUE(filter.Update(occluded, Pose3::Identity()).ok());
    std::vector<float> z(W, 1.5f);
    z[5] = z[6] = z[7] = 1.0f;
    revealed = Row(z);
  }
};

TEST(ParticleFilter, HypotheticalEntropyPrefersAnInformativeObservation) {
  HiddenToy toy;
  ParticleFilter& f = toy.filter;
  const double h0 = f.Entropy();
  LineRenderer renderer(HiddenToy::W, 1.0);
  const PoseMotion stay = [](const Pose3& X) { return X; };  // a push that misses the target
  auto h_revealed = f.HypotheticalEntropy(toy.revealed, Pose3::Identity(), stay, 1.0, renderer);
  auto h_nothing = f.HypotheticalEntropy(toy.occluded, Pose3::Identity(), stay, 1.0, renderer);
  ASSERT_TRUE(h_revealed.ok()) << h_revealed.status().ToString();
  ASSERT_TRUE(h_nothing.ok());
  EXPECT_LT(*h_revealed, *h_nothing - 2.0);
  EXPECT_GT(h0 - *h_revealed, 3.0);  // most of log2(12) ≈ 3.6 bits of position, plus occupancy
  EXPECT_EQ(renderer.renders(), 0);  // nothing moved: every image came from the cache
}

TEST(ParticleFilter, HypotheticalEntropyEqualsTheEntropyAfterTheRealStep) {
  for (const bool push : {false, true}) {
    HiddenToy toy;
    ParticleFilter& f = toy.filter;
    const std::string before = f.Snapshot();
    // Move the particles left of c = 8 by +1: a partial push.
    const PoseMotion motion = push ? PoseMotion([](const Pose3& X) {
      return PixelOf(X) < 8 ? Shift(1)(X) : X;
    })
                                   : PoseMotion{};
    LineRenderer renderer(HiddenToy::W, 1.0);
    auto h = f.HypotheticalEntropy(toy.revealed, Pose3::Identity(), motion, 0.0, renderer);
    ASSERT_TRUE(h.ok());
    EXPECT_EQ(renderer.renders(), push ? 6 : 0);  // only the moved particles were rendered
    EXPECT_EQ(f.Snapshot(), before);              // const in fact, not only in name

    // The real step on a copy.
    ParticleFilter g = MakeLineFilter(toy.options);
    ASSERT_TRUE(g.Restore(before).ok());
    ASSERT_TRUE(g.Predict(motion, 0.0).ok());
    ASSERT_TRUE(g.Update(toy.revealed, Pose3::Identity()).ok());
    EXPECT_NEAR(*h, g.Entropy(), 1e-9 * std::max(1.0, std::abs(*h)));
    // Process noise is allowed for, not sampled: a wider likelihood, less gain.
    auto h_noisy = f.HypotheticalEntropy(toy.revealed, Pose3::Identity(), motion, 3.0, renderer);
    ASSERT_TRUE(h_noisy.ok());
    auto h_noisy_again = f.HypotheticalEntropy(toy.revealed, Pose3::Identity(), motion, 3.0, renderer);
    EXPECT_EQ(*h_noisy, *h_noisy_again);  // deterministic
  }
}

TEST(ParticleFilter, HypotheticalEntropyRunsConcurrently) {
  HiddenToy toy;
  const ParticleFilter& f = toy.filter;
  const PoseMotion motion = [](const Pose3& X) { return PixelOf(X) > 9 ? Shift(-1)(X) : X; };
  LineRenderer r0(HiddenToy::W, 1.0);
  auto expected = f.HypotheticalEntropy(toy.revealed, Pose3::Identity(), motion, 1.0, r0);
  ASSERT_TRUE(expected.ok());
  std::vector<double> got(64);
  ParallelFor(static_cast<int>(got.size()), 2, [&](int i) {
    thread_local LineRenderer mine(HiddenToy::W, 1.0);
    auto h = f.HypotheticalEntropy(i % 2 ? toy.revealed : toy.occluded, Pose3::Identity(), motion, 1.0, mine);
    got[i] = h.ok() ? *h : -1;
  });
  auto nothing = f.HypotheticalEntropy(toy.occluded, Pose3::Identity(), motion, 1.0, r0);
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], i % 2 ? *expected : *nothing) << i;
}

TEST(ParticleFilter, OccupancyTransitionFollowsThePredictsSinceTheLastUpdate) {
  const int W = 8;
  ParticleFilterOptions o = LineOptions(1, W);
  o.occupancy_prior = 0.2;
  const double look = o.beam.switch_after_look, push = o.beam.switch_after_push;
  const DepthImage nothing = Row(std::vector<float>(W, 0.0f));  // no returns: transitions only
  auto occupancy_after = [&](const std::vector<PoseMotion>& predicts) {
    ParticleFilter f = MakeLineFilter(o);
    EXPECT_TRUE(f.Initialize({At(3)}).ok());
    for (const PoseMotion& m : predicts) EXPECT_TRUE(f.Predict(m, 0).ok());
    EXPECT_TRUE(f.Update(nothing, Pose3::Identity()).ok());
    return static_cast<double>(f.particles()[0].occupancy[0]);
  };
  const auto T = [](double p, double s) { return p + s * (1 - 2 * p); };
  EXPECT_NEAR(occupancy_after({}), T(0.2, look), 1e-7);             // an Update alone is a look
  EXPECT_NEAR(occupancy_after({PoseMotion{}}), T(0.2, look), 1e-7);
  EXPECT_NEAR(occupancy_after({Shift(0)}), T(0.2, push), 1e-7);     // a push, even one that moves nothing
  const double both = push + look - 2 * push * look;                // two steps of the chain in one
  EXPECT_NEAR(occupancy_after({Shift(1), PoseMotion{}}), T(0.2, both), 1e-7);
  EXPECT_NEAR(occupancy_after({Shift(1), PoseMotion{}}), T(T(0.2, push), look), 1e-7);

  // Planning waits for the Update of a pending Predict.
  ParticleFilter f = MakeLineFilter(o);
  ASSERT_TRUE(f.Initialize({At(3)}).ok());
  ASSERT_TRUE(f.Update(nothing, Pose3::Identity()).ok());
  LineRenderer r(W, 1.0);
  EXPECT_TRUE(f.HypotheticalEntropy(nothing, Pose3::Identity(), {}, 1, r).ok());
  ASSERT_TRUE(f.Predict(Shift(1), 0).ok());
  EXPECT_EQ(f.HypotheticalEntropy(nothing, Pose3::Identity(), {}, 1, r).status().code(),
            StatusCode::kFailedPrecondition);
}

// ---------------------------------------------------------------------------
TEST(ParticleFilter, UpdateRendersOnlyChangedParticles) {
  HiddenToy toy;  // its Update rendered all 12
  ParticleFilter& f = toy.filter;
  EXPECT_EQ(toy.renders->load(), 12);
  ASSERT_TRUE(f.Predict({}, 0.0).ok());
  ASSERT_TRUE(f.Update(toy.occluded, Pose3::Identity()).ok());
  EXPECT_EQ(toy.renders->load(), 12);  // nothing moved
  ASSERT_TRUE(f.Predict([](const Pose3& X) { return PixelOf(X) < 5 ? Shift(1)(X) : X; }, 0.0).ok());
  ASSERT_TRUE(f.Update(toy.occluded, Pose3::Identity()).ok());
  EXPECT_EQ(toy.renders->load(), 12 + 3);  // c = 2, 3, 4 moved
  ASSERT_TRUE(f.Update(toy.occluded, MakePose(Mat3::Identity(), Vec3(0, 0, -0.1))).ok());
  EXPECT_EQ(toy.renders->load(), 12 + 3 + 12);  // a new camera pose
  EXPECT_EQ(f.images_rendered(), 27);
}

// ---------------------------------------------------------------------------
// A filter with noise, resampling and replenishment for the snapshot tests.
struct NoisyToy {
  static constexpr int W = 20;
  ParticleFilterOptions options;
  NoisyToy(int threads = 1) {
    options = LineOptions(64, W);
    options.sigma_translation_m = 0.004;
    options.sigma_rotation_rad = 0.01;
    options.seed = 42;
    options.num_threads = threads;
  }
  DepthImage Observation(int t) const {
    std::vector<float> z(W, 1.3f);
    for (int u = 2; u <= 7; ++u) z[u] = 0.6f;
    const int c = 9 + t % 3;
    for (int u = c - 1; u <= c + 1; ++u) z[u] = 1.0f + 0.002f * t;
    return Row(z);
  }
  void Step(ParticleFilter& f, int t) const {
    ASSERT_TRUE(f.Predict(t % 2 ? Shift(0.5) : PoseMotion{}, t % 2 ? 3.0 : 1.0).ok());
    ASSERT_TRUE(f.Update(Observation(t), Pose3::Identity()).ok());
    f.ResampleIfDegenerate();
    ASSERT_TRUE(f.Replenish({At(3 + t), At(15 - t)}, 0.05).ok());
  }
  std::vector<Pose3> Start() const {
    std::vector<Pose3> poses;
    for (int l = 0; l < options.num_particles; ++l) poses.push_back(At(1 + 17.0 * l / options.num_particles));
    return poses;
  }
};

TEST(ParticleFilter, SnapshotRestoreContinuesBitIdentically) {
  NoisyToy toy;
  ParticleFilter a = MakeLineFilter(toy.options);
  ASSERT_TRUE(a.Initialize(toy.Start()).ok());
  for (int t = 0; t < 3; ++t) toy.Step(a, t);
  const std::string snap = a.Snapshot();
  ParticleFilter b = MakeLineFilter(toy.options);
  ASSERT_TRUE(b.Restore(snap).ok());
  EXPECT_EQ(b.Snapshot(), snap);
  EXPECT_EQ(a.Entropy(), b.Entropy());
  // Restore rendered the images: planning on the restored filter renders nothing.
  LineRenderer planner(NoisyToy::W, 1.0);
  auto ha = a.HypotheticalEntropy(toy.Observation(5), Pose3::Identity(), {}, 1.0, planner);
  auto hb = b.HypotheticalEntropy(toy.Observation(5), Pose3::Identity(), {}, 1.0, planner);
  ASSERT_TRUE(ha.ok() && hb.ok());
  EXPECT_EQ(*ha, *hb);
  EXPECT_EQ(planner.renders(), 0);
  for (int t = 3; t < 7; ++t) {
    toy.Step(a, t);
    toy.Step(b, t);
  }
  EXPECT_EQ(a.Snapshot(), b.Snapshot());
  for (int l = 0; l < a.size(); ++l)
    EXPECT_EQ(std::memcmp(a.particles()[l].X_WO.matrix().data(), b.particles()[l].X_WO.matrix().data(), 128), 0);

  // The thread count does not change results.
  NoisyToy two(2);
  ParticleFilter c = MakeLineFilter(two.options);
  ASSERT_TRUE(c.Initialize(two.Start()).ok());
  ParticleFilter d = MakeLineFilter(toy.options);
  ASSERT_TRUE(d.Initialize(toy.Start()).ok());
  for (int t = 0; t < 7; ++t) {
    two.Step(c, t);
    toy.Step(d, t);
  }
  EXPECT_EQ(c.Snapshot(), d.Snapshot());  // num_threads is not in the snapshot's options
}

TEST(ParticleFilter, RestoreRefusesBadBytesAndKeepsTheFilter) {
  NoisyToy toy;
  ParticleFilter a = MakeLineFilter(toy.options);
  ASSERT_TRUE(a.Initialize(toy.Start()).ok());
  toy.Step(a, 0);
  const std::string snap = a.Snapshot();
  ParticleFilter b = MakeLineFilter(toy.options);
  ASSERT_TRUE(b.Initialize(toy.Start()).ok());
  const std::string b_before = b.Snapshot();
  for (size_t cut : {size_t{0}, size_t{5}, snap.size() / 2, snap.size() - 1}) {
    const Status st = b.Restore(snap.substr(0, cut));
    EXPECT_EQ(st.code(), StatusCode::kDataLoss) << cut;
    EXPECT_EQ(b.Snapshot(), b_before);
  }
  EXPECT_EQ(b.Restore("not a snapshot at all").code(), StatusCode::kDataLoss);
  EXPECT_EQ(b.Restore(snap + "x").code(), StatusCode::kDataLoss);
  std::string corrupt = snap;
  corrupt[40] ^= 0x5a;  // inside the options
  EXPECT_EQ(b.Restore(corrupt).code(), StatusCode::kDataLoss);
  ParticleFilterOptions other = toy.options;
  other.sigma_translation_m = 0.003;
  ParticleFilter c = MakeLineFilter(other);
  const Status st = c.Restore(snap);
  EXPECT_EQ(st.code(), StatusCode::kDataLoss);
  EXPECT_NE(st.message().find("options"), std::string::npos) << st.message();
  EXPECT_EQ(b.Snapshot(), b_before);
  // A renderer error while Restore re-renders the images: the filter is kept.
  auto broken = ParticleFilter::Create(toy.options, std::make_unique<Failing>(NoisyToy::W));
  ASSERT_TRUE(broken.ok());
  const std::string broken_before = broken->Snapshot();
  EXPECT_EQ(broken->Restore(snap).code(), StatusCode::kInternal);
  EXPECT_EQ(broken->Snapshot(), broken_before);
  // An uninitialised filter round-trips too.
  ParticleFilter e = MakeLineFilter(toy.options);
  ParticleFilter g = MakeLineFilter(toy.options);
  ASSERT_TRUE(g.Restore(e.Snapshot()).ok());
  EXPECT_FALSE(g.initialized());
}

TEST(ParticleFilter, BadInputGivesAClearStatusAndChangesNothing) {
  const int W = 10;
  ParticleFilterOptions o = LineOptions(3, W);
  o.sigma_translation_m = 0.01;
  ParticleFilter f = MakeLineFilter(o);
  const DepthImage good = Row(std::vector<float>(W, 1.2f));
  // Before Initialize.
  EXPECT_EQ(f.Update(good, Pose3::Identity()).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(f.Predict().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(f.Estimate().status().code(), StatusCode::kFailedPrecondition);
  LineRenderer r(W, 1.0);
  EXPECT_EQ(f.HypotheticalEntropy(good, Pose3::Identity(), {}, 1, r).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(f.Entropy(), 0.0);
  EXPECT_FALSE(f.ResampleIfDegenerate());

  auto expect_invalid = [](const Status& st, const std::string& needle) {
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << st.ToString();
    EXPECT_NE(st.message().find(needle), std::string::npos) << st.message();
  };
  Pose3 nan_pose = At(3);
  nan_pose(1, 3) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(f.Initialize({}), "0 poses");
  expect_invalid(f.Initialize({At(1), At(2)}), "num_particles");
  expect_invalid(f.Initialize({At(1), nan_pose, At(2)}), "poses[1]");
  expect_invalid(f.Initialize({At(1), At(2), At(3)}, {1, 2}), "2 weights");
  expect_invalid(f.Initialize({At(1), At(2), At(3)}, {1, -2, 1}), "weights[1]");
  expect_invalid(f.Initialize({At(1), At(2), At(3)}, {0, 0, 0}), "sum");
  EXPECT_FALSE(f.initialized());

  ASSERT_TRUE(f.Initialize({At(2), At(5), At(8)}).ok());
  ASSERT_TRUE(f.Update(good, Pose3::Identity()).ok());
  const std::string before = f.Snapshot();
  DepthImage wide = Row(std::vector<float>(W + 1, 1.0f));
  expect_invalid(f.Update(wide, Pose3::Identity()), "observed image is 11x1");
  DepthImage lying = good;
  lying.depth_m.pop_back();
  expect_invalid(f.Update(lying, Pose3::Identity()), "observed.depth_m has 9");
  DepthImage nan_depth = good;
  nan_depth.depth_m[4] = std::nanf("");
  expect_invalid(f.Update(nan_depth, Pose3::Identity()), "observed.depth_m[4]");
  DepthImage negative = good;
  negative.depth_m[7] = -1;
  expect_invalid(f.Update(negative, Pose3::Identity()), "observed.depth_m[7]");
  expect_invalid(f.Update(good, nan_pose), "X_WC");
  expect_invalid(f.Predict({}, -1), "noise_scale");
  expect_invalid(f.Predict([&](const Pose3&) { return nan_pose; }), "particle 0");
  Pose3 sheared = At(3);
  sheared(0, 1) = 0.3;
  expect_invalid(f.Predict([&](const Pose3& X) { return PixelOf(X) > 6 ? sheared : X; }), "particle 2");
  expect_invalid(f.HypotheticalEntropy(wide, Pose3::Identity(), {}, 1, r).status(), "observed image");
  expect_invalid(f.HypotheticalEntropy(good, Pose3::Identity(), {}, std::nan(""), r).status(), "noise_scale");
  LineRenderer other_size(W + 2, 1.0);
  expect_invalid(f.HypotheticalEntropy(good, Pose3::Identity(), {}, 1, other_size).status(), "renderer's camera");
  // A renderer that fails: the error comes back and the filter keeps its state.
  Failing failing(W);
  EXPECT_EQ(f.HypotheticalEntropy(good, Pose3::Identity(), Shift(1), 1, failing).status().code(), StatusCode::kInternal);
  EXPECT_EQ(f.Snapshot(), before);  // the engine too: the failed Predicts drew nothing

  auto g = ParticleFilter::Create(o, std::make_unique<Failing>(W));
  ASSERT_TRUE(g.ok());
  ASSERT_TRUE(g->Initialize({At(2), At(5), At(8)}).ok());
  const std::string g_before = g->Snapshot();
  EXPECT_EQ(g->Update(good, Pose3::Identity()).code(), StatusCode::kInternal);
  EXPECT_EQ(g->Snapshot(), g_before);

  // Create: options and renderer.
  ParticleFilterOptions bad = o;
  bad.num_particles = 0;
  auto c1 = ParticleFilter::Create(bad, std::make_unique<LineRenderer>(W, 1.0));
  expect_invalid(c1.status(), "num_particles");
  bad = o;
  bad.beam.outlier_probability = 1.5;
  expect_invalid(ParticleFilter::Create(bad, std::make_unique<LineRenderer>(W, 1.0)).status(), "outlier_probability");
  bad = o;
  bad.resample_ess_fraction = 2;
  expect_invalid(ParticleFilter::Create(bad, std::make_unique<LineRenderer>(W, 1.0)).status(), "resample_ess_fraction");
  expect_invalid(ParticleFilter::Create(o, std::make_unique<LineRenderer>(W + 1, 1.0)).status(), "renderer's camera");
  expect_invalid(ParticleFilter::Create(o, nullptr).status(), "renderer");
}

// ---------------------------------------------------------------------------
TEST(TargetRenderer, EmbreeBoxRendersAtItsDistance) {
  const PinholeCamera full = PinholeCamera::AsusXtion();
  const PinholeCamera cam = DownsampledCamera(full, 8);
  auto r = EmbreeTargetRenderer::Create(mesh::Box(Vec3(0.2, 0.2, 0.2)), cam);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // The box centred 1 m in front of the camera: its front face at 0.9 m.
  const Pose3 X_WO = MakePose(Mat3::Identity(), Vec3(0, 0, 1.0));
  auto img = (*r)->Render(X_WO, Pose3::Identity());
  ASSERT_TRUE(img.ok()) << img.status().ToString();
  ASSERT_EQ(img->width_px, 80);
  ASSERT_EQ(img->height_px, 60);
  EXPECT_NEAR(img->at(40, 30), 0.9, 1e-5);
  EXPECT_NEAR(img->at(39, 29), 0.9, 1e-5);
  EXPECT_EQ(img->at(0, 0), 0.0f);
  EXPECT_EQ(img->at(79, 59), 0.0f);
  // Its silhouette: the face's half-width 0.1 m at 0.9 m is fx · 0.1 / 0.9 pixels.
  int covered = 0;
  for (int u = 0; u < 80; ++u) covered += img->at(u, 30) > 0;
  EXPECT_NEAR(covered, 2 * cam.fx_px * 0.1 / 0.9, 1.0);
  // The camera moved back by 0.5 m (and the box rotated about its axis): 1.4 m.
  const Pose3 X_WC = MakePose(Mat3::Identity(), Vec3(0, 0, -0.5));
  auto back = (*r)->Render(MakePose(Mat3(Eigen::AngleAxisd(0.3, Vec3::UnitZ())), Vec3(0, 0, 1.0)), X_WC);
  ASSERT_TRUE(back.ok());
  EXPECT_NEAR(back->at(40, 30), 1.4, 1e-5);
  // A clone renders the same bytes; bad poses are refused.
  auto clone = (*r)->Clone();
  ASSERT_TRUE(clone.ok());
  auto again = (*clone)->Render(X_WO, Pose3::Identity());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->depth_m, img->depth_m);
  Pose3 nan_pose = X_WO;
  nan_pose(2, 3) = std::nan("");
  EXPECT_EQ((*r)->Render(nan_pose, Pose3::Identity()).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ((*r)->Render(X_WO, nan_pose).status().code(), StatusCode::kInvalidArgument);
}

TEST(TargetRenderer, TheBoundingBoxWindowRendersWhatTheWholeMapDoes) {
  // The same mesh through the windowed renderer and through one without bounds
  // (which casts every pixel): the same bytes, for poses in view, half out of
  // view, beside the camera and behind it.
  const ObjectModel* wrench = ObjectDatabase::Builtin().Find("impactwrench");
  ASSERT_NE(wrench, nullptr);
  const PinholeCamera cam = DownsampledCamera(PinholeCamera::AsusXtion(), 8);
  auto renderer = std::make_shared<Renderer>();
  auto id = renderer->AddMesh(wrench->mesh);
  ASSERT_TRUE(id.ok());
  auto windowed = EmbreeTargetRenderer::Create(renderer, *id, wrench->mesh.Bounds(), cam);
  auto whole = EmbreeTargetRenderer::Create(renderer, *id, Aabb{}, cam);
  ASSERT_TRUE(windowed.ok() && whole.ok());
  const Pose3 X_WC = LookAt(Vec3(0.0, -0.7, 0.6), Vec3(0, 0, 0.05));
  RandomEngine rng = MakeEngine(9);
  std::uniform_real_distribution<double> xy(-0.6, 0.6), yaw(-kPi, kPi);
  int in_view = 0;
  for (int k = 0; k < 60; ++k) {
    const Pose3 X_WO = MakePose(RotationFromYawPitchRoll(yaw(rng), 0.3 * yaw(rng), 0), Vec3(xy(rng), xy(rng) - 0.4, 0));
    auto a = (*windowed)->Render(X_WO, X_WC);
    auto b = (*whole)->Render(X_WO, X_WC);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(a->depth_m, b->depth_m) << k;
    in_view += b->valid_count() > 0;
  }
  EXPECT_GT(in_view, 10);
  EXPECT_LT(in_view, 60);
}

TEST(TargetRenderer, DownsampleTakesTheMedianOfValidReturns) {
  DepthImage full;
  full.width_px = 4;
  full.height_px = 2;
  full.depth_m = {0, 0, 1, 2,   //
                  0, 0, 3, 0};  // block (0,0): none valid; block (1,0): {1, 2, 3}
  DepthImage d = DownsampleDepth(full, 2);
  ASSERT_EQ(d.width_px, 2);
  ASSERT_EQ(d.height_px, 1);
  EXPECT_EQ(d.depth_m[0], 0.0f);
  EXPECT_EQ(d.depth_m[1], 2.0f);
  full.depth_m = {5, 1, 0, 0, 4, 2, 0, 0};  // {5, 1, 4, 2}: the lower median 2
  d = DownsampleDepth(full, 2);
  EXPECT_EQ(d.depth_m[0], 2.0f);
  // 5 x 3 by 2: the partial column and row are dropped.
  full.width_px = 5, full.height_px = 3;
  full.depth_m.assign(15, 1.5f);
  d = DownsampleDepth(full, 2);
  EXPECT_EQ(d.width_px, 2);
  EXPECT_EQ(d.height_px, 1);
  full.depth_m.pop_back();
  EXPECT_EQ(DownsampleDepth(full, 2).depth_m.size(), 0u);

  // The matching camera: 640 x 480 / 8 is Scaled(80, 60); the pixel centres line up.
  const PinholeCamera c = PinholeCamera::AsusXtion();
  const PinholeCamera s = DownsampledCamera(c, 8), t = c.Scaled(80, 60);
  EXPECT_EQ(s.width_px, 80);
  EXPECT_EQ(s.height_px, 60);
  EXPECT_DOUBLE_EQ(s.fx_px, t.fx_px);
  EXPECT_DOUBLE_EQ(s.cx_px, t.cx_px);
  EXPECT_DOUBLE_EQ(s.cy_px, t.cy_px);
  // A point seen at the centre of block (u, v) projects to pixel (u, v).
  const Eigen::Vector3d p_C = c.RayDirection(8 * 10 + 3.5, 8 * 20 + 3.5) * 1.3;
  const auto uv = s.Project(p_C);
  ASSERT_TRUE(uv.has_value());
  EXPECT_NEAR(uv->x(), 10, 1e-9);
  EXPECT_NEAR(uv->y(), 20, 1e-9);
}

// ---------------------------------------------------------------------------
// Not a test of speed (no bound is asserted): prints the time of Update and of
// the planner's 32 HypotheticalEntropy calls for 200 particles at 80 x 60 with
// the impact wrench, on 1 and 2 threads.
TEST(ParticleFilterTiming, PrintsUpdateAndHypotheticalEntropyTimes) {
  const ObjectModel* wrench = ObjectDatabase::Builtin().Find("impactwrench");
  ASSERT_NE(wrench, nullptr);
  const PinholeCamera full = PinholeCamera::AsusXtion();
  const PinholeCamera cam = DownsampledCamera(full, 8);
  const Pose3 X_WC = LookAt(Vec3(0.0, -0.7, 0.6), Vec3(0, 0, 0.05));
  const Pose3 truth = MakePose(Mat3(Eigen::AngleAxisd(0.4, Vec3::UnitZ())), Vec3(0.02, 0.01, 0));
  auto full_renderer = EmbreeTargetRenderer::Create(wrench->mesh, full);
  ASSERT_TRUE(full_renderer.ok());
  auto full_image = (*full_renderer)->Render(truth, X_WC);
  ASSERT_TRUE(full_image.ok());
  const DepthImage observed = DownsampleDepth(*full_image, 8);

  RandomEngine rng = MakeEngine(5);
  std::normal_distribution<double> dxy(0, 0.02), dyaw(0, 0.3);
  std::vector<Pose3> poses;
  for (int l = 0; l < 200; ++l)
    poses.push_back(MakePose(Mat3(Eigen::AngleAxisd(0.4 + dyaw(rng), Vec3::UnitZ())),
                             Vec3(0.02 + dxy(rng), 0.01 + dxy(rng), 0)));
  using Clock = std::chrono::steady_clock;
  const auto ms = [](Clock::time_point a) { return std::chrono::duration<double, std::milli>(Clock::now() - a).count(); };
  // Process CPU time (all threads), ms: wall time above it on 1 thread means
  // the machine was busy with other work.
  const auto cpu_ms = [] { return 1000.0 * static_cast<double>(std::clock()) / CLOCKS_PER_SEC; };
  for (const int threads : {1, 2}) {
    ParticleFilterOptions o;  // 200 particles, 80 x 60
    o.planar_noise = true;
    o.num_threads = threads;
    auto base = EmbreeTargetRenderer::Create(wrench->mesh, cam);
    ASSERT_TRUE(base.ok());
    std::vector<std::unique_ptr<TargetDepthRenderer>> planners;
    for (int t = 0; t < threads; ++t) planners.push_back(std::move((*base)->Clone()).value());
    auto created = ParticleFilter::Create(o, std::move(base).value());
    ASSERT_TRUE(created.ok()) << created.status().ToString();
    ParticleFilter& f = *created;
    ASSERT_TRUE(f.Initialize(poses).ok());
    const Status first = f.Update(observed, X_WC);
    ASSERT_TRUE(first.ok()) << first.ToString();
    double update_ms = 0, update_cpu = 0;
    const int reps = 5;
    for (int k = 0; k < reps; ++k) {
      ASSERT_TRUE(f.Predict({}, 1.0).ok());  // noise: every particle is re-rendered
      const auto t0 = Clock::now();
      const double c0 = cpu_ms();
      ASSERT_TRUE(f.Update(observed, X_WC).ok());
      update_ms += ms(t0) / reps;
      update_cpu += (cpu_ms() - c0) / reps;
    }
    // 32 candidates; each moves the particles within 3 cm of a point on the
    // table by 1 cm and 0.1 rad (Assumption 6.1), or none, or all.
    for (const double radius : {0.0, 0.03, 1e9}) {
      std::vector<double> h(32);
      int moved = 0;
      for (const Particle& p : f.particles()) moved += (p.X_WO.translation() - truth.translation()).norm() < radius;
      const auto t0 = Clock::now();
      const double c0 = cpu_ms();
      std::atomic<int> next{0};
      auto work = [&](int worker) {
        for (int i = next++; i < 32; i = next++) {
        const Pose3 delta = MakePose(Mat3(Eigen::AngleAxisd(0.1, Vec3::UnitZ())), Vec3(0.01 * std::cos(i), 0.01 * std::sin(i), 0));
        const PoseMotion motion = [&](const Pose3& X) {
          return (X.translation() - truth.translation()).norm() < radius ? Pose3(delta * X) : X;
        };
        auto r = f.HypotheticalEntropy(observed, X_WC, motion, 3.0, *planners[worker]);
        h[i] = r.ok() ? *r : -1;
        }
      };
      std::vector<std::thread> pool;
      for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
      work(0);
      for (auto& th : pool) th.join();
      const double t = ms(t0), cpu = cpu_ms() - c0;
      for (double v : h) EXPECT_GE(v, 0);
      std::printf("[timing] threads %d: Update %.1f ms wall, %.1f ms cpu (200 particles re-rendered); "
                  "32 x HypotheticalEntropy with %d of 200 particles moved: %.1f ms wall, %.1f ms cpu\n",
                  threads, update_ms, update_cpu, moved, t, cpu);
    }
  }
}

}  // namespace
}  // namespace vantage
