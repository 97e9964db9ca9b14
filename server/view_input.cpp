#include "server/view_input.h"

#include "server/proto_convert.h"

namespace vantage::server {

Status DecodeViewInput(const v1::ObserveRequest& request, std::size_t max_pixels, ViewInput* out) {
  const v1::Pose* pose = nullptr;
  std::string pose_field;
  switch (request.input_case()) {
    case v1::ObserveRequest::kDepthImage:
      VANTAGE_RETURN_IF_ERROR(DecodeDepthImage(request.depth_image(), "depth_image", max_pixels, &out->camera,
                                               &out->depth));
      if (request.depth_image().has_x_wc()) pose = &request.depth_image().x_wc();
      pose_field = "depth_image.X_WC";
      break;
    case v1::ObserveRequest::kCloud:
      VANTAGE_RETURN_IF_ERROR(DecodeOrganisedCloud(
          request.cloud(), request.has_cloud_intrinsics() ? &request.cloud_intrinsics() : nullptr, "cloud",
          "cloud_intrinsics", max_pixels, &out->camera, &out->depth));
      if (request.cloud().has_x_wc()) pose = &request.cloud().x_wc();
      pose_field = "cloud.X_WC";
      break;
    default:
      return InvalidArgument("ObserveRequest.input is empty: set depth_image or cloud (with its X_WC)");
  }
  if (!pose) return InvalidArgument(pose_field + " is missing: Observe needs the pose of the camera in the world frame");
  std::string world;
  VANTAGE_RETURN_IF_ERROR(DecodeCameraPose(*pose, pose_field, &out->X_WC, &world));
  if (world != "world")
    return InvalidArgument(pose_field + ".parent_frame is '" + world +
                           "'; a session works in the frame 'world' (or leave it empty)");
  return Status::Ok();
}

}  // namespace vantage::server
