#include "core/recognition/verification.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/common/parallel.h"

namespace vantage {
namespace {

// The pixel window [u0, u1) × [v0, v1) of `camera` that a sphere (centre
// c_C, radius r, camera frame) can project to: the extremes of x/z and y/z
// over the sphere's bounding box. The whole image when the sphere reaches
// the camera plane; empty when it is behind the camera.
struct Window {
  int u0, v0, u1, v1;
  bool empty() const { return u1 <= u0 || v1 <= v0; }
};
Window ProjectedWindow(const PinholeCamera& camera, const Vec3& c_C, double r) {
  const Window whole{0, 0, camera.width_px, camera.height_px};
  if (r <= 0) return whole;
  if (c_C.z() + r <= 0) return {0, 0, 0, 0};
  if (c_C.z() - r <= 1e-6) return whole;
  double x_lo = 1e300, x_hi = -1e300, y_lo = 1e300, y_hi = -1e300;
  for (double z : {c_C.z() - r, c_C.z() + r}) {
    for (double dx : {-r, r}) {
      x_lo = std::min(x_lo, (c_C.x() + dx) / z);
      x_hi = std::max(x_hi, (c_C.x() + dx) / z);
    }
    for (double dy : {-r, r}) {
      y_lo = std::min(y_lo, (c_C.y() + dy) / z);
      y_hi = std::max(y_hi, (c_C.y() + dy) / z);
    }
  }
  // Pixel (u, v) looks along ((u − cx)/fx, (v − cy)/fy); one pixel of margin.
  const auto clamp = [](double v, int hi) { return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi))); };
  return {clamp(std::floor(camera.cx_px + camera.fx_px * x_lo) - 1, camera.width_px),
          clamp(std::floor(camera.cy_px + camera.fy_px * y_lo) - 1, camera.height_px),
          clamp(std::ceil(camera.cx_px + camera.fx_px * x_hi) + 2, camera.width_px),
          clamp(std::ceil(camera.cy_px + camera.fy_px * y_hi) + 2, camera.height_px)};
}

}  // namespace

Status VerificationOptions::Validate() const {
  if (!(inlier_band_m > 0)) return InvalidArgument("verification.inlier_band_m must be > 0");
  if (!(occlusion_margin_m > 0)) return InvalidArgument("verification.occlusion_margin_m must be > 0");
  if (!(occlusion_weight >= 0)) return InvalidArgument("verification.occlusion_weight must be >= 0");
  if (!(min_support_fraction >= 0 && min_support_fraction <= 1))
    return InvalidArgument("verification.min_support_fraction must be in [0, 1]");
  if (!(max_overlap >= 0 && max_overlap <= 1)) return InvalidArgument("verification.max_overlap must be in [0, 1]");
  if (downsample < 1 || downsample > 16) return InvalidArgument("verification.downsample must be in 1..16");
  if (num_threads < 1) return InvalidArgument("verification.num_threads must be >= 1");
  if (!(max_continuation >= 0 && max_continuation <= 1))
    return InvalidArgument("verification.max_continuation must be in [0, 1]");
  if (!(continuity_step_m > 0)) return InvalidArgument("verification.continuity_step_m must be > 0");
  if (!(table_band_m >= 0)) return InvalidArgument("verification.table_band_m must be >= 0");
  if (min_edges < 0) return InvalidArgument("verification.min_edges must be >= 0");
  if (!(max_table_penetration_m >= 0)) return InvalidArgument("verification.max_table_penetration_m must be >= 0");
  return Status::Ok();
}

Result<std::vector<VerificationResult>> VerifyHypotheses(const DepthImage& observed, const PinholeCamera& camera,
                                                         const Renderer& renderer,
                                                         const std::vector<HypothesisToVerify>& hypotheses,
                                                         const VerificationOptions& opt,
                                                         const VerificationContext& context) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  if (observed.width_px != camera.width_px || observed.height_px != camera.height_px)
    return InvalidArgument("verification: the depth image is " + std::to_string(observed.width_px) + "x" +
                           std::to_string(observed.height_px) + " but the camera is " + std::to_string(camera.width_px) +
                           "x" + std::to_string(camera.height_px));
  const int s = opt.downsample;
  const PinholeCamera small = camera.Scaled(camera.width_px / s, camera.height_px / s);
  // Observed depth at the small resolution: the pixel at the centre of each
  // block; and whether that pixel sees the table.
  std::vector<float> obs(static_cast<size_t>(small.width_px) * small.height_px);
  std::vector<char> on_table(obs.size(), 0);
  for (int v = 0; v < small.height_px; ++v)
    for (int u = 0; u < small.width_px; ++u) {
      const int u_full = std::min(u * s + s / 2, camera.width_px - 1), v_full = std::min(v * s + s / 2, camera.height_px - 1);
      const size_t i = static_cast<size_t>(v) * small.width_px + u;
      obs[i] = observed.at(u_full, v_full);
      if (context.has_table_plane && obs[i] > 0) {
        const Eigen::Vector3f p_C = (camera.RayDirection(u_full, v_full) * obs[i]).cast<float>();
        on_table[i] = std::abs(context.table_plane_C.head<3>().dot(p_C) + context.table_plane_C.w()) <= opt.table_band_m;
      }
    }
  // The 8 directions of the continuation test.
  constexpr int kDirections[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};

  std::vector<VerificationResult> results(hypotheses.size());
  std::vector<std::vector<int>> explained(hypotheses.size());
  RenderOptions ro;
  ro.want_incidence = false;
  ro.want_labels = false;
  std::vector<Status> errors(hypotheses.size());
  ParallelFor(static_cast<int>(hypotheses.size()), opt.num_threads, [&](int h) {
    const HypothesisToVerify& hyp = hypotheses[h];
    // Render only the window the hypothesis can cover: a camera with the
    // same rays whose image is that window.
    const Window w =
        ProjectedWindow(small, hyp.X_CO * hyp.bounding_centre_O, hyp.bounding_radius_m);
    VerificationResult& res = results[h];
    if (context.has_table_plane && hyp.samples_O && !hyp.samples_O->empty()) {
      const Eigen::Isometry3f X_CO = hyp.X_CO.cast<float>();
      const Eigen::Vector3f n = context.table_plane_C.head<3>();
      const float d = context.table_plane_C.w();
      Eigen::Vector3f centroid_C = Eigen::Vector3f::Zero();
      float lowest = std::numeric_limits<float>::infinity();
      for (const Eigen::Vector3f& p_O : *hyp.samples_O) {
        const Eigen::Vector3f p_C = X_CO * p_O;
        centroid_C += p_C;
        lowest = std::min(lowest, n.dot(p_C) + d);
      }
      centroid_C /= static_cast<float>(hyp.samples_O->size());
      if (n.dot(centroid_C) + d > 0) res.penetration_m = std::max(0.0f, -lowest);
    }
    if (w.empty()) return;
    PinholeCamera window_camera = small;
    window_camera.width_px = w.u1 - w.u0;
    window_camera.height_px = w.v1 - w.v0;
    window_camera.cx_px -= w.u0;
    window_camera.cy_px -= w.v0;
    auto scene = renderer.CreateScene();
    auto added = scene->AddInstance(hyp.mesh_id, hyp.X_CO, 1);
    if (!added.ok()) {
      errors[h] = added.status();
      return;
    }
    scene->Commit();
    auto r = scene->Render(window_camera, Pose3::Identity(), ro);
    if (!r.ok()) {
      errors[h] = r.status();
      return;
    }
    const auto predicted_at = [&](int u, int v) -> float {  // 0 outside the window
      if (u < w.u0 || u >= w.u1 || v < w.v0 || v >= w.v1) return 0.0f;
      return r->depth.depth_m[static_cast<size_t>(v - w.v0) * window_camera.width_px + (u - w.u0)];
    };
    // Whether the observed surface goes on smoothly from the support pixel
    // (u, v) past the silhouette in direction (du, dv).
    const auto continues = [&](int u, int v, int du, int dv) {
      float previous = obs[static_cast<size_t>(v) * small.width_px + u];
      for (int k : {2, 4}) {
        const int uk = u + k * du, vk = v + k * dv;
        if (uk < 0 || vk < 0 || uk >= small.width_px || vk >= small.height_px) return false;
        const size_t ik = static_cast<size_t>(vk) * small.width_px + uk;
        if (predicted_at(uk, vk) > 0 || on_table[ik] || obs[ik] <= 0) return false;
        if (std::abs(obs[ik] - previous) > opt.continuity_step_m) return false;
        previous = obs[ik];
      }
      return true;
    };
    for (int v = w.v0; v < w.v1; ++v) {
      for (int u = w.u0; u < w.u1; ++u) {
        const float predicted = predicted_at(u, v);
        if (predicted <= 0) continue;
        ++res.rendered_px;
        const size_t i = static_cast<size_t>(v) * small.width_px + u;
        const float seen = obs[i];
        if (seen <= 0) continue;  // no return: neither support nor contradiction
        if (std::abs(seen - predicted) <= opt.inlier_band_m) {
          ++res.support_px;
          explained[h].push_back(static_cast<int>(i));
          for (const auto& d : kDirections) {
            const int un = u + d[0], vn = v + d[1];
            if (un < 0 || vn < 0 || un >= small.width_px || vn >= small.height_px || predicted_at(un, vn) > 0) continue;
            ++res.edges;
            if (continues(u, v, d[0], d[1])) ++res.continuing_edges;
          }
        } else if (predicted < seen - opt.occlusion_margin_m) {
          ++res.occluding_px;
        }
      }
    }
    res.score = res.support_px - opt.occlusion_weight * res.occluding_px;
    res.accepted = res.rendered_px > 0 && res.support_fraction() >= opt.min_support_fraction && res.score > 0 &&
                   res.continuation(opt.min_edges) <= opt.max_continuation &&
                   res.penetration_m <= opt.max_table_penetration_m;
  });
  for (const Status& e : errors) VANTAGE_RETURN_IF_ERROR(e);
  // Non-maximum suppression over the conflict graph, best score first.
  std::vector<size_t> order(hypotheses.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return results[a].score > results[b].score; });
  std::vector<char> taken(obs.size(), 0);
  for (size_t h : order) {
    if (!results[h].accepted) continue;
    int overlap = 0;
    for (int i : explained[h]) overlap += taken[i];
    if (overlap > opt.max_overlap * static_cast<double>(explained[h].size())) continue;
    results[h].kept = true;
    for (int i : explained[h]) taken[i] = 1;
  }
  return results;
}

}  // namespace vantage
