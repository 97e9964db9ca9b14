#include "core/active/scene_observation.h"

#include <algorithm>

namespace vantage {

Status SceneObservationOptions::Validate() const {
  VANTAGE_RETURN_IF_ERROR(segmentation.Validate());
  VANTAGE_RETURN_IF_ERROR(sensor.occlusion.Validate());
  if (sensor.min_features < 1) return InvalidArgument("scene observation: sensor.min_features must be >= 1");
  if (sensor.mask_splat_px < 0) return InvalidArgument("scene observation: sensor.mask_splat_px must be >= 0");
  if (footprint_points < 1) return InvalidArgument("scene observation: footprint_points must be >= 1");
  return Status::Ok();
}

std::vector<ClusterObservation> SceneObservation::ForSession() const {
  std::vector<ClusterObservation> out;
  out.reserve(clusters.size());
  for (const auto& c : clusters) out.push_back(c.observation);
  return out;
}

Result<SceneObservation> ObserveScene(const DepthImage& depth, const PinholeCamera& camera, const Pose3& X_WC,
                                      const SceneObservationOptions& options, const TemplateClassifier& classifier,
                                      std::chrono::system_clock::time_point deadline, const StopCheck& stop) {
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  if (depth.width_px != camera.width_px || depth.height_px != camera.height_px ||
      depth.depth_m.size() != static_cast<size_t>(camera.pixel_count()))
    return InvalidArgument("observe: the depth image (" + std::to_string(depth.width_px) + "x" +
                           std::to_string(depth.height_px) + ") does not match the camera (" +
                           std::to_string(camera.width_px) + "x" + std::to_string(camera.height_px) + ")");
  if (!IsValidPose(X_WC)) return InvalidArgument("observe: the camera pose X_WC is not a finite rigid transform");
  const OrganisedCloud cloud = DepthToCloud(depth, camera);
  VANTAGE_ASSIGN_OR_RETURN(Segmentation seg, SegmentTabletop(cloud.points_C, options.segmentation));
  SceneObservation out;
  out.table_found = seg.plane_found;
  for (const Cluster& c : seg.clusters) {
    if (stop) VANTAGE_RETURN_IF_ERROR(stop());
    SensedCluster sensed;
    ClusterObservation& obs = sensed.observation;
    obs.centroid_W = X_WC * c.centroid.cast<double>();
    obs.num_points = sensed.num_points = static_cast<int>(c.points.size());
    const size_t stride = std::max<size_t>(1, c.points.size() / static_cast<size_t>(options.footprint_points));
    for (size_t i = 0; i < c.points.size(); i += stride) obs.footprint_W.push_back(X_WC * c.points[i].cast<double>());
    VANTAGE_ASSIGN_OR_RETURN(sensed.reading,
                             SenseObject(depth, ClusterMask(c.points, camera, options.sensor.mask_splat_px), c.points,
                                         options.sensor, classifier, deadline));
    obs.psi = sensed.reading.psi;
    obs.top_template = sensed.reading.top_template;
    out.clusters.push_back(std::move(sensed));
  }
  return out;
}

}  // namespace vantage
