#include "server/proto_convert.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <sstream>
#include <utility>

namespace vantage::server {
namespace {

static_assert(std::endian::native == std::endian::little, "the wire format is little-endian");

std::string Pixel(std::size_t i, int width) {
  return "(" + std::to_string(i % width) + ", " + std::to_string(i / width) + ")";
}

Status SizeMismatch(const std::string& field, std::size_t bytes, const PinholeCamera& c, int bytes_per_pixel,
                    const char* what) {
  return InvalidArgument(field + " has " + std::to_string(bytes) + " bytes; " + std::to_string(c.width_px) + " x " +
                         std::to_string(c.height_px) + " needs " +
                         std::to_string(static_cast<std::size_t>(c.pixel_count()) * bytes_per_pixel) + " (" + what +
                         ")");
}

}  // namespace

constexpr double kMaxCoordinate_m = 1e4;  // 10 km: a pose farther away is a bug, not a robot

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

Status DecodeIntrinsics(const v1::CameraIntrinsics& in, const std::string& field, std::size_t max_pixels,
                        PinholeCamera* out) {
  if (in.width_px() == 0) return InvalidArgument(field + ".width_px must be > 0 (got 0)");
  if (in.height_px() == 0) return InvalidArgument(field + ".height_px must be > 0 (got 0)");
  const std::uint64_t pixels = std::uint64_t{in.width_px()} * in.height_px();
  if (pixels > max_pixels)
    return ResourceExhausted(field + ": " + std::to_string(in.width_px()) + " x " + std::to_string(in.height_px()) +
                             " = " + std::to_string(pixels) + " pixels is over the server's limit of " +
                             std::to_string(max_pixels) + " pixels (--max-message-mb)");
  const std::pair<const char*, double> focal[] = {{"fx_px", in.fx_px()}, {"fy_px", in.fy_px()}};
  for (const auto& [name, v] : focal)
    if (!(std::isfinite(v) && v > 0)) return InvalidArgument(field + "." + name + " must be > 0 (got " + Num(v) + ")");
  const std::pair<const char*, double> centre[] = {{"cx_px", in.cx_px()}, {"cy_px", in.cy_px()}};
  for (const auto& [name, v] : centre)
    if (!std::isfinite(v)) return InvalidArgument(field + "." + name + " must be finite (got " + Num(v) + ")");
  PinholeCamera c;
  c.width_px = static_cast<int>(in.width_px());
  c.height_px = static_cast<int>(in.height_px());
  c.fx_px = in.fx_px();
  c.fy_px = in.fy_px();
  c.cx_px = in.cx_px();
  c.cy_px = in.cy_px();
  c.max_range_m = 1e6;  // the request's depths are taken as they are
  *out = c;
  return Status::Ok();
}

Status DecodeCameraPose(const v1::Pose& p, const std::string& field, Pose3* X_WC, std::string* world_frame) {
  if (!p.child_frame().empty() && p.child_frame() != "camera")
    return InvalidArgument(field + ".child_frame is '" + p.child_frame() +
                           "'; X_WC is the pose of the camera, child_frame 'camera' (or empty)");
  return DecodePose(p, field, X_WC, world_frame);
}

Status DecodePose(const v1::Pose& p, const std::string& field, Pose3* X, std::string* parent_frame) {
  const auto& t = p.translation_m();
  const auto& q = p.rotation();
  for (double v : {t.x(), t.y(), t.z()})
    if (!std::isfinite(v)) return InvalidArgument(field + ".translation_m must be finite (got " + Num(v) + ")");
  const double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (!(std::abs(n - 1.0) < 1e-3))
    return InvalidArgument(field + ".rotation must be a unit quaternion (w, x, y, z); its norm is " + Num(n));
  for (double v : {t.x(), t.y(), t.z()})
    if (std::abs(v) > kMaxCoordinate_m)
      return InvalidArgument(field + ".translation_m must be within " + Num(kMaxCoordinate_m) + " m of the origin (got " +
                             Num(v) + ")");
  *X = MakePose(Quat(q.w() / n, q.x() / n, q.y() / n, q.z() / n), Vec3(t.x(), t.y(), t.z()));
  *parent_frame = p.parent_frame().empty() ? "world" : p.parent_frame();
  return Status::Ok();
}

Status DecodeDepthImage(const v1::DepthImage& in, const std::string& field, std::size_t max_pixels,
                        PinholeCamera* camera, DepthImage* depth) {
  if (!in.has_intrinsics()) return InvalidArgument(field + ".intrinsics is missing");
  VANTAGE_RETURN_IF_ERROR(DecodeIntrinsics(in.intrinsics(), field + ".intrinsics", max_pixels, camera));
  const std::size_t n = static_cast<std::size_t>(camera->pixel_count());
  depth->width_px = camera->width_px;
  depth->height_px = camera->height_px;
  depth->depth_m.resize(n);
  switch (in.data_case()) {
    case v1::DepthImage::kDepthMmU16: {
      const std::string& b = in.depth_mm_u16();
      if (b.size() != 2 * n) return SizeMismatch(field + ".depth_mm_u16", b.size(), *camera, 2, "uint16 millimetres");
      for (std::size_t i = 0; i < n; ++i) {
        std::uint16_t mm;
        std::memcpy(&mm, b.data() + 2 * i, 2);
        depth->depth_m[i] = static_cast<float>(mm) * 0.001f;
      }
      return Status::Ok();
    }
    case v1::DepthImage::kDepthMF32: {
      const std::string& b = in.depth_m_f32();
      if (b.size() != 4 * n) return SizeMismatch(field + ".depth_m_f32", b.size(), *camera, 4, "float32 metres");
      for (std::size_t i = 0; i < n; ++i) {
        float z;
        std::memcpy(&z, b.data() + 4 * i, 4);
        if (std::isnan(z)) z = 0;  // no return
        if (std::isinf(z) || z < 0)
          return InvalidArgument(field + ".depth_m_f32: pixel " + Pixel(i, camera->width_px) + " is " + Num(z) +
                                 "; depths are metres >= 0 (0 or NaN = no return)");
        depth->depth_m[i] = z;
      }
      return Status::Ok();
    }
    default:
      return InvalidArgument(field + " has no data: set " + field + ".depth_mm_u16 or " + field + ".depth_m_f32");
  }
}

Status DecodeOrganisedCloud(const v1::PointCloud& c, const v1::CameraIntrinsics* intrinsics, const std::string& field,
                            const std::string& intrinsics_field, std::size_t max_pixels, PinholeCamera* camera,
                            DepthImage* depth) {
  if (!c.frame().empty() && c.frame() != "camera")
    return InvalidArgument(field + ".frame is '" + c.frame() + "'; the cloud must be in the camera frame of " +
                           intrinsics_field + " ('camera')");
  if (!intrinsics) return InvalidArgument(intrinsics_field + " is missing (required with " + field + ")");
  VANTAGE_RETURN_IF_ERROR(DecodeIntrinsics(*intrinsics, intrinsics_field, max_pixels, camera));
  if (c.width() != static_cast<std::uint32_t>(camera->width_px) ||
      c.height() != static_cast<std::uint32_t>(camera->height_px))
    return InvalidArgument(field + " is " + std::to_string(c.width()) + " x " + std::to_string(c.height()) + " but " +
                           intrinsics_field + " is " + std::to_string(camera->width_px) + " x " +
                           std::to_string(camera->height_px) + "; an organised cloud of the image size is needed");
  const std::string& bytes = c.xyz_f32();
  const std::string xyz = field + ".xyz_f32";
  if (bytes.empty()) return InvalidArgument(xyz + " is empty");
  if (bytes.size() % 12 != 0)
    return InvalidArgument(xyz + " has " + std::to_string(bytes.size()) +
                           " bytes, not a multiple of 12 (3 float32 per point)");
  const std::size_t n = bytes.size() / 12;
  if (n != static_cast<std::size_t>(camera->pixel_count()))
    return InvalidArgument(xyz + " holds " + std::to_string(n) + " points but " + field + ".width x " + field +
                           ".height = " + std::to_string(camera->pixel_count()));
  depth->width_px = camera->width_px;
  depth->height_px = camera->height_px;
  depth->depth_m.assign(n, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    float p[3];
    std::memcpy(p, bytes.data() + 12 * i, 12);
    if (std::isinf(p[0]) || std::isinf(p[1]) || std::isinf(p[2]))
      return InvalidArgument(xyz + ": point " + std::to_string(i) + " (pixel " + Pixel(i, camera->width_px) +
                             ") is not finite; mark a missing point with NaN");
    if (std::isnan(p[0]) || std::isnan(p[1]) || std::isnan(p[2])) continue;  // a missing point
    if (p[2] < 0)
      return InvalidArgument(xyz + ": point " + std::to_string(i) + " has z = " + Num(p[2]) +
                             " m, behind the camera; camera-frame points have z >= 0 (0 or NaN = missing)");
    depth->depth_m[i] = p[2];
  }
  return Status::Ok();
}

void SetVector(const Eigen::Vector3d& v, v1::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void SetPose(const Pose3& X, const std::string& parent, const std::string& child, v1::Pose* out) {
  out->set_parent_frame(parent);
  out->set_child_frame(child);
  SetVector(X.translation(), out->mutable_translation_m());
  Quat q(X.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one of q, -q: w >= 0
  auto* r = out->mutable_rotation();
  r->set_w(q.w());
  r->set_x(q.x());
  r->set_y(q.y());
  r->set_z(q.z());
}

}  // namespace vantage::server
