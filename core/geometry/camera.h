#pragma once
// Pinhole depth camera model. Pixel (u, v) has its centre at integer
// coordinates (OpenCV convention); a point p_C in the camera frame (+z forward,
// +x right, +y down) projects to u = fx * x / z + cx, v = fy * y / z + cy.

#include <Eigen/Core>
#include <optional>
#include <string>

#include "core/common/status.h"
#include "core/common/fields.h"

namespace vantage {

struct PinholeCamera {
  int width_px = 640;         // image width, pixels (> 0)
  int height_px = 480;        // image height, pixels (> 0)
  double fx_px = 525.0;       // focal length along x, pixels (> 0)
  double fy_px = 525.0;       // focal length along y, pixels (> 0)
  double cx_px = 319.5;       // principal point x, pixels
  double cy_px = 239.5;       // principal point y, pixels
  double min_range_m = 0.0;   // no return closer than this (metres, >= 0)
  double max_range_m = 10.0;  // no return farther than this (metres, > min)

  // Asus Xtion PRO LIVE depth stream at VGA, as used in the dissertation.
  static PinholeCamera AsusXtion();
  // The same field of view at another resolution (e.g. 160x120 for particle
  // filters): focal lengths and principal point scale with the image.
  PinholeCamera Scaled(int width_px, int height_px) const;

  // OK, or INVALID_ARGUMENT naming the first bad field.
  Status Validate() const;

  // Ray direction through pixel (u, v) in the camera frame, scaled so that
  // its z component is 1: the hit distance along it equals the depth.
  Eigen::Vector3d RayDirection(double u, double v) const {
    return {(u - cx_px) / fx_px, (v - cy_px) / fy_px, 1.0};
  }
  // Pixel of a camera-frame point; empty when behind the camera.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C) const;
  int pixel_count() const { return width_px * height_px; }
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, PinholeCamera>
void VisitFields(Io& io, S& o) {
  io(o.width_px);
  io(o.height_px);
  io(o.fx_px);
  io(o.fy_px);
  io(o.cx_px);
  io(o.cy_px);
  io(o.min_range_m);
  io(o.max_range_m);
}
VANTAGE_FIELDS_COUNTED(PinholeCamera, 56);

}  // namespace vantage
