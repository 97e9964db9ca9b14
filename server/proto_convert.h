#pragma once
// proto ⇄ core conversions shared by the servers, with the input checks of
// the API: every rejection is INVALID_ARGUMENT (or RESOURCE_EXHAUSTED for an
// image over the size limit) with a message that names the field, e.g.
// "depth_image.intrinsics.fx_px must be > 0 (got 0)".

#include <cstddef>
#include <string>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/render/depth_image.h"
#include "vantage/v1/common.pb.h"

namespace vantage::server {

// "0.25", "nan", "inf": a value for a message.
std::string Num(double v);

// Pinhole intrinsics; `field` names the message ("depth_image.intrinsics").
// RESOURCE_EXHAUSTED when width x height is over `max_pixels`.
Status DecodeIntrinsics(const v1::CameraIntrinsics& in, const std::string& field, std::size_t max_pixels,
                        PinholeCamera* out);
// X_WC: the camera (child "camera" or empty) in a world frame (parent; "world"
// if empty). Translation finite, rotation a unit quaternion (to 1e-3, then
// normalised).
Status DecodeCameraPose(const v1::Pose& p, const std::string& field, Pose3* X_WC, std::string* world_frame);
// Any pose X_parent_child (the child frame is not checked); positions beyond
// 10 km from the origin are INVALID_ARGUMENT.
Status DecodePose(const v1::Pose& p, const std::string& field, Pose3* X, std::string* parent_frame);
// A depth image with intrinsics (required) and data; `field` is the message's
// name ("depth_image").
Status DecodeDepthImage(const v1::DepthImage& in, const std::string& field, std::size_t max_pixels,
                        PinholeCamera* camera, DepthImage* depth);
// An organised camera-frame cloud ("camera" or empty frame) with the
// intrinsics of its camera, as a depth image (z per pixel; NaN = missing).
// `field` / `intrinsics_field` name the two messages ("cloud",
// "cloud_intrinsics"); `intrinsics` is null when it was not given.
Status DecodeOrganisedCloud(const v1::PointCloud& cloud, const v1::CameraIntrinsics* intrinsics,
                            const std::string& field, const std::string& intrinsics_field, std::size_t max_pixels,
                            PinholeCamera* camera, DepthImage* depth);

void SetVector(const Eigen::Vector3d& v, v1::Vector3* out);
// X_parent_child; the quaternion with w >= 0.
void SetPose(const Pose3& X, const std::string& parent, const std::string& child, v1::Pose* out);

}  // namespace vantage::server
