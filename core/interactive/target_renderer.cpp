#include "core/interactive/target_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/render/renderer.h"

namespace vantage {

namespace {

constexpr std::uint16_t kTargetLabel = 1;

bool SamePose(const Pose3& a, const Pose3& b) {
  return std::memcmp(a.matrix().data(), b.matrix().data(), sizeof(double) * 16) == 0;
}

}  // namespace

Result<std::unique_ptr<EmbreeTargetRenderer>> EmbreeTargetRenderer::Create(const TriangleMesh& target,
                                                                            const PinholeCamera& camera) {
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  auto renderer = std::make_shared<Renderer>();
  VANTAGE_ASSIGN_OR_RETURN(const int mesh_id, renderer->AddMesh(target));
  return Create(std::move(renderer), mesh_id, target.Bounds(), camera);
}

Result<std::unique_ptr<EmbreeTargetRenderer>> EmbreeTargetRenderer::Create(std::shared_ptr<const Renderer> renderer,
                                                                            int mesh_id, const Aabb& bounds_O,
                                                                            const PinholeCamera& camera) {
  if (!renderer) return InvalidArgument("target renderer: no renderer given");
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  if (!bounds_O.empty() && !(bounds_O.min_m.allFinite() && bounds_O.max_m.allFinite()))
    return InvalidArgument("target renderer: bounds_O is not finite");
  std::unique_ptr<EmbreeTargetRenderer> out(new EmbreeTargetRenderer());
  out->renderer_ = std::move(renderer);
  out->mesh_id_ = mesh_id;
  out->bounds_O_ = bounds_O;
  out->camera_ = camera;
  out->scene_ = out->renderer_->CreateScene();
  VANTAGE_ASSIGN_OR_RETURN(out->instance_, out->scene_->AddInstance(mesh_id, out->X_WO_, kTargetLabel));
  out->scene_->Commit();
  return out;
}

EmbreeTargetRenderer::~EmbreeTargetRenderer() = default;

Result<DepthImage> EmbreeTargetRenderer::Render(const Pose3& X_WO, const Pose3& X_WC) {
  if (!SamePose(X_WO, X_WO_)) {
    VANTAGE_RETURN_IF_ERROR(scene_->SetPose(instance_, X_WO));
    scene_->Commit();
    X_WO_ = X_WO;
  }
  if (!IsValidPose(X_WC)) return InvalidArgument("target renderer: camera pose X_WC is not a finite rigid transform");
  RenderOptions options;
  options.want_labels = false;
  options.want_incidence = false;
  const int W = camera_.width_px, H = camera_.height_px;

  // The window of pixels the box's projection can reach (corners in front of
  // the camera: the silhouette lies inside the hull of their projections).
  bool window = !bounds_O_.empty();
  double u_min = W, u_max = -1, v_min = H, v_max = -1;
  if (window) {
    const Pose3 X_CO = X_WC.inverse(Eigen::Isometry) * X_WO;
    const double near = std::max(camera_.min_range_m, 1e-6);
    for (int k = 0; k < 8 && window; ++k) {
      const Vec3 corner_O((k & 1) ? bounds_O_.max_m.x() : bounds_O_.min_m.x(),
                          (k & 2) ? bounds_O_.max_m.y() : bounds_O_.min_m.y(),
                          (k & 4) ? bounds_O_.max_m.z() : bounds_O_.min_m.z());
      const Vec3 p_C = X_CO * corner_O;
      if (!(p_C.z() > near)) {
        window = false;  // a corner beside or behind the camera: cast everything
        break;
      }
      const double u = camera_.fx_px * p_C.x() / p_C.z() + camera_.cx_px;
      const double v = camera_.fy_px * p_C.y() / p_C.z() + camera_.cy_px;
      u_min = std::min(u_min, u), u_max = std::max(u_max, u);
      v_min = std::min(v_min, v), v_max = std::max(v_max, v);
    }
  }
  if (!window) {
    VANTAGE_ASSIGN_OR_RETURN(RenderOutput out, scene_->Render(camera_, X_WC, options));
    return std::move(out.depth);
  }
  DepthImage depth;
  depth.width_px = W;
  depth.height_px = H;
  depth.depth_m.assign(static_cast<size_t>(W) * H, 0.0f);
  // One pixel of margin; pixel centres are at integers.
  const int u0 = static_cast<int>(std::max(0.0, std::floor(u_min) - 1));
  const int u1 = static_cast<int>(std::min(W - 1.0, std::ceil(u_max) + 1));
  const int v0 = static_cast<int>(std::max(0.0, std::floor(v_min) - 1));
  const int v1 = static_cast<int>(std::min(H - 1.0, std::ceil(v_max) + 1));
  if (u0 > u1 || v0 > v1) return depth;  // out of view
  PinholeCamera crop = camera_;  // the same rays as the map's pixels u0.., v0..
  crop.width_px = u1 - u0 + 1;
  crop.height_px = v1 - v0 + 1;
  crop.cx_px = camera_.cx_px - u0;
  crop.cy_px = camera_.cy_px - v0;
  VANTAGE_ASSIGN_OR_RETURN(RenderOutput out, scene_->Render(crop, X_WC, options));
  for (int v = 0; v < crop.height_px; ++v)
    std::copy_n(out.depth.depth_m.begin() + static_cast<long>(v) * crop.width_px, crop.width_px,
                depth.depth_m.begin() + static_cast<long>(v0 + v) * W + u0);
  return depth;
}

Result<std::unique_ptr<TargetDepthRenderer>> EmbreeTargetRenderer::Clone() const {
  VANTAGE_ASSIGN_OR_RETURN(auto copy, Create(renderer_, mesh_id_, bounds_O_, camera_));
  return std::unique_ptr<TargetDepthRenderer>(std::move(copy));
}

DepthImage DownsampleDepth(const DepthImage& full, int factor) {
  factor = std::max(factor, 1);
  DepthImage out;
  if (full.width_px < 0 || full.height_px < 0 ||
      full.depth_m.size() != static_cast<size_t>(full.width_px) * static_cast<size_t>(full.height_px))
    return out;
  out.width_px = full.width_px / factor;
  out.height_px = full.height_px / factor;
  out.depth_m.assign(static_cast<size_t>(out.width_px) * out.height_px, 0.0f);
  std::vector<float> block;
  block.reserve(static_cast<size_t>(factor) * factor);
  for (int v = 0; v < out.height_px; ++v)
    for (int u = 0; u < out.width_px; ++u) {
      block.clear();
      for (int dv = 0; dv < factor; ++dv)
        for (int du = 0; du < factor; ++du) {
          const float z = full.at(u * factor + du, v * factor + dv);
          if (z > 0) block.push_back(z);  // NaN and negative values are no returns too
        }
      if (block.empty()) continue;
      const auto mid = block.begin() + static_cast<long>((block.size() - 1) / 2);
      std::nth_element(block.begin(), mid, block.end());
      out.depth_m[static_cast<size_t>(v) * out.width_px + u] = *mid;
    }
  return out;
}

PinholeCamera DownsampledCamera(const PinholeCamera& full, int factor) {
  factor = std::max(factor, 1);
  PinholeCamera c = full;
  c.width_px = full.width_px / factor;
  c.height_px = full.height_px / factor;
  c.fx_px = full.fx_px / factor;
  c.fy_px = full.fy_px / factor;
  c.cx_px = (full.cx_px + 0.5) / factor - 0.5;
  c.cy_px = (full.cy_px + 0.5) / factor - 0.5;
  return c;
}

}  // namespace vantage
