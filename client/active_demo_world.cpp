#include "client/active_demo_world.h"

#include "core/common/random.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

namespace vantage::client {

constexpr double kPi = 3.141592653589793;

std::uint64_t ActiveDemoWorld::NoiseSeed(int step) const { return DeriveSeed(seed, 1000 + static_cast<std::uint64_t>(step)); }

Result<ActiveDemoWorld> MakeActiveDemoWorld(const ObjectDatabase& objects, const ActiveDemoWorldOptions& a) {
  if (a.yaw_bins < 1) return InvalidArgument("--yaw-bins must be >= 1");
  ActiveDemoWorld w;
  w.seed = a.seed;
  RandomEngine rng = MakeEngine(a.seed, 0xde30);
  w.true_bin = std::uniform_int_distribution<int>(0, a.yaw_bins - 1)(rng);
  w.start_azimuth_rad = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
  SceneGeneratorOptions so;
  so.seed = a.seed;
  so.num_objects = a.clutter.empty() ? 0 : a.objects;
  so.candidates = a.clutter;
  so.table.length_m = 1.0;
  so.table.width_m = 0.8;
  so.target = TargetPlacement{a.cls, 0.0, 0.0, 2 * kPi * w.true_bin / a.yaw_bins, false};
  so.occluders.count = a.clutter.empty() ? 0 : a.occluders;
  so.occluders.view_azimuth_rad = w.start_azimuth_rad;
  so.occluders.models = a.clutter;
  VANTAGE_ASSIGN_OR_RETURN(w.scene, GenerateScene(objects, so));
  w.X_WC0 = CameraLookingAt(Vec3(0, 0, 0.05), 1.0, w.start_azimuth_rad, 45 * kPi / 180);
  w.noise.kind = NoiseKind::kStructuredLight;
  w.noise.max_incidence_rad = 1.35;  // as the observation model's sensor
  return w;
}

std::uint64_t InteractiveDemoWorld::NoiseSeed(int step) const {
  return DeriveSeed(seed, 2000 + static_cast<std::uint64_t>(step));
}

Scene InteractiveDemoWorld::Others() const {
  Scene s = scene;
  s.objects.erase(s.objects.begin() + target);
  return s;
}

Result<InteractiveDemoWorld> MakeInteractiveDemoWorld(const ObjectDatabase& objects, std::uint64_t seed, int clutter) {
  InteractiveDemoWorld w;
  w.seed = seed;
  RandomEngine rng = MakeEngine(seed, 0x1d3e);
  const double azimuth = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
  const double yaw = std::uniform_real_distribution<double>(0, 2 * kPi)(rng);
  SceneGeneratorOptions go;
  go.seed = seed;
  go.num_objects = clutter;
  go.table.length_m = 1.2;
  go.table.width_m = 0.9;
  go.candidates = {"bottles", "cups", "vases", "bathroomkit", "brush", "glasses", "heavyranch", "spraybottle", "apples"};
  go.target = TargetPlacement{"impactwrench", 0, 0, yaw, false};
  go.occluders.count = 2;
  go.occluders.view_azimuth_rad = azimuth;
  go.occluders.models = {"bathroomkit", "vases", "spraybottle", "bottles"};
  VANTAGE_ASSIGN_OR_RETURN(w.scene, GenerateScene(objects, go));
  w.target = w.scene.TargetIndex();
  w.X_WC = CameraLookingAt(Vec3(0, 0, 0.05), 1.0, azimuth, 35 * kPi / 180);
  w.noise.kind = NoiseKind::kStructuredLight;
  w.noise.max_incidence_rad = 1.35;
  return w;
}

}  // namespace vantage::client
