#pragma once
// The view an Observe call carries, decoded from the proto and checked.
#include <cstddef>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/render/depth_image.h"
#include "vantage/v1/session.pb.h"

namespace vantage::server {

// The view of an ObserveRequest: a depth image (or an organised cloud) with
// its intrinsics and the camera pose X_WC in the frame "world".
struct ViewInput {
  PinholeCamera camera;
  DepthImage depth;
  Pose3 X_WC = Pose3::Identity();
};
// INVALID_ARGUMENT naming the field; RESOURCE_EXHAUSTED over `max_pixels`.
Status DecodeViewInput(const v1::ObserveRequest& request, std::size_t max_pixels, ViewInput* out);

}  // namespace vantage::server
