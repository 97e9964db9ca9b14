#include "core/geometry/camera.h"

#include <cmath>
#include <sstream>

namespace vantage {

PinholeCamera PinholeCamera::AsusXtion() {
  PinholeCamera c;
  c.min_range_m = 0.35;  // the Xtion's near limit is about 0.35-0.8 m
  c.max_range_m = 3.5;
  return c;
}

PinholeCamera PinholeCamera::Scaled(int width, int height) const {
  PinholeCamera c = *this;
  const double sx = static_cast<double>(width) / width_px;
  const double sy = static_cast<double>(height) / height_px;
  c.width_px = width;
  c.height_px = height;
  c.fx_px = fx_px * sx;
  c.fy_px = fy_px * sy;
  // Pixel centres at integers: the image's edge is at -0.5.
  c.cx_px = (cx_px + 0.5) * sx - 0.5;
  c.cy_px = (cy_px + 0.5) * sy - 0.5;
  return c;
}

namespace {
template <typename T>
std::string Got(const char* field, const char* need, T value) {
  std::ostringstream s;
  s << "camera." << field << " must be " << need << " (got " << value << ")";
  return s.str();
}
}  // namespace

Status PinholeCamera::Validate() const {
  constexpr int kMaxSide = 16384;
  if (width_px <= 0 || width_px > kMaxSide) return InvalidArgument(Got("width_px", "in 1..16384", width_px));
  if (height_px <= 0 || height_px > kMaxSide) return InvalidArgument(Got("height_px", "in 1..16384", height_px));
  if (!(std::isfinite(fx_px) && fx_px > 0)) return InvalidArgument(Got("fx_px", "finite and > 0", fx_px));
  if (!(std::isfinite(fy_px) && fy_px > 0)) return InvalidArgument(Got("fy_px", "finite and > 0", fy_px));
  if (!std::isfinite(cx_px)) return InvalidArgument(Got("cx_px", "finite", cx_px));
  if (!std::isfinite(cy_px)) return InvalidArgument(Got("cy_px", "finite", cy_px));
  if (!(std::isfinite(min_range_m) && min_range_m >= 0))
    return InvalidArgument(Got("min_range_m", "finite and >= 0", min_range_m));
  if (!(max_range_m > min_range_m)) return InvalidArgument(Got("max_range_m", "> min_range_m", max_range_m));
  return Status::Ok();
}

std::optional<Eigen::Vector2d> PinholeCamera::Project(const Eigen::Vector3d& p_C) const {
  if (p_C.z() <= 0) return std::nullopt;
  return Eigen::Vector2d(fx_px * p_C.x() / p_C.z() + cx_px, fy_px * p_C.y() / p_C.z() + cy_px);
}

}  // namespace vantage
