#pragma once
// One depth view of a tabletop turned into the measurements of active
// recognition (dissertation Algorithm 1, lines 5–8): the view's cloud in the
// camera frame, the table plane and the Euclidean clusters above it
// (SegmentTabletop), and for every cluster the detector's reading
// (detector_sensor.h: occlusion state, top template or "no detection") and
// its centroid and footprint in the world frame. ActiveSession::Observe takes
// the result. The session server, the benches and the tests all go through
// here, so they see a view the same way.

#include <chrono>
#include <functional>
#include <vector>

#include "core/active/active_session.h"
#include "core/active/detector_sensor.h"
#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/recognition/segmentation.h"
#include "core/render/depth_image.h"

namespace vantage {

struct SceneObservationOptions {
  SegmentationOptions segmentation;  // use the recognizer's (its voxel is the templates' density)
  SensorOptions sensor;              // the observation model's occlusion options and min_features
  int footprint_points = 500;        // cluster points kept (an even subset) for the occupancy grid
  Status Validate() const;
};

struct SensedCluster {
  ClusterObservation observation;  // world frame, for ActiveSession::Observe
  DetectorReading reading;
  int num_points = 0;
};

struct SceneObservation {
  bool table_found = false;
  std::vector<SensedCluster> clusters;  // largest first
  std::vector<ClusterObservation> ForSession() const;
};

// INVALID_ARGUMENT when the depth image does not match the camera or X_WC is
// not a rigid transform; the classifier's own errors (other than "could not
// be described", which reads as no detection) are returned.
Result<SceneObservation> ObserveScene(const DepthImage& depth, const PinholeCamera& camera, const Pose3& X_WC,
                                      const SceneObservationOptions& options, const TemplateClassifier& classifier,
                                      std::chrono::system_clock::time_point deadline =
                                          std::chrono::system_clock::time_point::max(),
                                      const StopCheck& stop = {});

}  // namespace vantage
