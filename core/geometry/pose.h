#pragma once
// Rigid transforms with named frames (monogram notation, as in Drake):
//   X_WC  pose of frame C in frame W: p_W = X_WC * p_C
//   R_WC  rotation of C in W;  p_WQ  point Q measured in W.
// Quaternions at the API boundary are (w, x, y, z).
//
// Camera frame convention (OpenCV / ROS optical): +z forward along the optical
// axis, +x right in the image, +y down in the image.

#include <Eigen/Geometry>
#include <array>

namespace vantage {

using Pose3 = Eigen::Isometry3d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

Pose3 MakePose(const Mat3& R_AB, const Vec3& p_AB);
Pose3 MakePose(const Quat& q_AB, const Vec3& p_AB);

// (w, x, y, z) <-> quaternion; the quaternion is normalised on the way in.
Quat QuatFromWxyz(const std::array<double, 4>& wxyz);
std::array<double, 4> WxyzFromQuat(const Quat& q);

// Rotation about +z by yaw, then +y by pitch, then +x by roll (all radians):
// R = Rz(yaw) * Ry(pitch) * Rx(roll).
Mat3 RotationFromYawPitchRoll(double yaw_rad, double pitch_rad, double roll_rad);

// Camera pose X_WC for a camera at eye_W looking at target_W. The image "up"
// (−y of the camera) is as close as possible to up_W. When the viewing
// direction is parallel to up_W a perpendicular up is chosen, so the result is
// always a valid rotation.
Pose3 LookAt(const Vec3& eye_W, const Vec3& target_W, const Vec3& up_W = Vec3::UnitZ());

// Orientation distance of the dissertation (sec. 5.7.2), in radians, in [0, π]:
//   d(q1, q2) = arccos(2 <q1, q2>^2 − 1)
// which is the angle of the relative rotation q1^-1 q2; d(q, −q) = 0.
double OrientationDistance(const Quat& q1, const Quat& q2);

// Angle of the relative rotation R_1^T R_2, radians in [0, π].
double RotationAngle(const Mat3& R1, const Mat3& R2);

// True when every entry is finite and the rotation block is orthonormal with
// det +1 (to tol).
bool IsValidPose(const Pose3& X, double tol = 1e-6);

}  // namespace vantage
