#include "core/geometry/pose.h"

#include <algorithm>
#include <cmath>

namespace vantage {

Pose3 MakePose(const Mat3& R_AB, const Vec3& p_AB) {
  Pose3 X = Pose3::Identity();
  X.linear() = R_AB;
  X.translation() = p_AB;
  return X;
}

Pose3 MakePose(const Quat& q_AB, const Vec3& p_AB) {
  return MakePose(q_AB.normalized().toRotationMatrix(), p_AB);
}

Quat QuatFromWxyz(const std::array<double, 4>& wxyz) {
  return Quat(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized();
}

std::array<double, 4> WxyzFromQuat(const Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }

Mat3 RotationFromYawPitchRoll(double yaw_rad, double pitch_rad, double roll_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch_rad, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Vec3::UnitX()))
      .toRotationMatrix();
}

Pose3 LookAt(const Vec3& eye_W, const Vec3& target_W, const Vec3& up_W) {
  Vec3 z = target_W - eye_W;
  if (z.norm() < 1e-12) z = Vec3::UnitX();
  z.normalize();
  Vec3 up = up_W.norm() > 1e-12 ? up_W.normalized() : Vec3::UnitZ();
  if (std::abs(z.dot(up)) > 1.0 - 1e-9) {
    // Looking along up: pick the world axis least aligned with z as "up".
    up = std::abs(z.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  }
  // Image down (+y) is opposite to the projection of up onto the image plane.
  Vec3 y = -(up - up.dot(z) * z).normalized();
  Vec3 x = y.cross(z);
  Mat3 R_WC;
  R_WC.col(0) = x;
  R_WC.col(1) = y;
  R_WC.col(2) = z;
  return MakePose(R_WC, eye_W);
}

double OrientationDistance(const Quat& q1, const Quat& q2) {
  const double d = q1.normalized().dot(q2.normalized());
  return std::acos(std::clamp(2.0 * d * d - 1.0, -1.0, 1.0));
}

double RotationAngle(const Mat3& R1, const Mat3& R2) {
  const double c = ((R1.transpose() * R2).trace() - 1.0) / 2.0;
  return std::acos(std::clamp(c, -1.0, 1.0));
}

bool IsValidPose(const Pose3& X, double tol) {
  if (!X.matrix().allFinite()) return false;
  const Mat3 R = X.linear();
  return (R.transpose() * R - Mat3::Identity()).norm() < tol && std::abs(R.determinant() - 1.0) < tol;
}

}  // namespace vantage
