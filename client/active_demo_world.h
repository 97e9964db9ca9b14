#pragma once
// The simulated world of `vantage active-demo`, shared with the tests that
// drive a session the way the demo does: the class of interest in the middle
// of a 1.0 x 0.8 m table at one of its yaw bins, occluders between it and the
// first camera, clutter around. Deterministic for a seed.
#include <cstdint>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"
#include "core/mesh/object_database.h"
#include "core/render/noise.h"
#include "core/sim/scene.h"

namespace vantage::client {

struct ActiveDemoWorldOptions {
  std::uint64_t seed = 0;
  std::string cls = "handlebottle";    // the class of interest
  int yaw_bins = 6;
  int objects = 3;                     // clutter objects
  int occluders = 1;
  std::vector<std::string> clutter;    // models to place around it (empty: none)
};

struct ActiveDemoWorld {
  Scene scene;
  int true_bin = 0;             // the yaw bin the class of interest stands at
  double start_azimuth_rad = 0;
  Pose3 X_WC0;                  // the first camera: 1 m from the table centre, 45° up
  NoiseOptions noise;           // the observation model's sensor (structured light, grazing dropout)
  // The seed of the sensor noise of step k.
  std::uint64_t NoiseSeed(int step) const;
  std::uint64_t seed = 0;
};

Result<ActiveDemoWorld> MakeActiveDemoWorld(const ObjectDatabase& objects, const ActiveDemoWorldOptions& options);

// The world of `vantage interactive-demo` and bench/interactive (Fig. 6.10):
// the impact wrench at a random yaw in the middle of a 1.2 x 0.9 m table, two
// occluders between it and the camera, clutter around; the camera fixed 1 m
// from the table centre at 35° elevation, at a random azimuth. Seeded.
struct InteractiveDemoWorld {
  Scene scene;
  int target = -1;       // index of the wrench in scene.objects
  Pose3 X_WC;            // the fixed camera
  NoiseOptions noise;    // structured light, grazing dropout
  std::uint64_t NoiseSeed(int step) const;
  std::uint64_t seed = 0;
  // The scene without the target: the scene model a client knows.
  Scene Others() const;
};
Result<InteractiveDemoWorld> MakeInteractiveDemoWorld(const ObjectDatabase& objects, std::uint64_t seed,
                                                      int clutter = 6);

}  // namespace vantage::client
