#include "core/recognition/verification.h"

#include <algorithm>
#include <numeric>

namespace vantage {

Status VerificationOptions::Validate() const {
  if (!(inlier_band_m > 0)) return InvalidArgument("verification.inlier_band_m must be > 0");
  if (!(occlusion_margin_m > 0)) return InvalidArgument("verification.occlusion_margin_m must be > 0");
  if (!(occlusion_weight >= 0)) return InvalidArgument("verification.occlusion_weight must be >= 0");
  if (!(min_support_fraction >= 0 && min_support_fraction <= 1))
    return InvalidArgument("verification.min_support_fraction must be in [0, 1]");
  if (!(max_overlap >= 0 && max_overlap <= 1)) return InvalidArgument("verification.max_overlap must be in [0, 1]");
  if (downsample < 1 || downsample > 16) return InvalidArgument("verification.downsample must be in 1..16");
  return Status::Ok();
}

Result<std::vector<VerificationResult>> VerifyHypotheses(const DepthImage& observed, const PinholeCamera& camera,
                                                         const Renderer& renderer,
                                                         const std::vector<HypothesisToVerify>& hypotheses,
                                                         const VerificationOptions& opt) {
  VANTAGE_RETURN_IF_ERROR(opt.Validate());
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  if (observed.width_px != camera.width_px || observed.height_px != camera.height_px)
    return InvalidArgument("verification: the depth image is " + std::to_string(observed.width_px) + "x" +
                           std::to_string(observed.height_px) + " but the camera is " + std::to_string(camera.width_px) +
                           "x" + std::to_string(camera.height_px));
  const int s = opt.downsample;
  const PinholeCamera small = camera.Scaled(camera.width_px / s, camera.height_px / s);
  // Observed depth at the small resolution: the pixel at the centre of each block.
  std::vector<float> obs(static_cast<size_t>(small.width_px) * small.height_px);
  for (int v = 0; v < small.height_px; ++v)
    for (int u = 0; u < small.width_px; ++u)
      obs[static_cast<size_t>(v) * small.width_px + u] = observed.at(std::min(u * s + s / 2, camera.width_px - 1),
                                                                     std::min(v * s + s / 2, camera.height_px - 1));

  std::vector<VerificationResult> results(hypotheses.size());
  std::vector<std::vector<int>> explained(hypotheses.size());
  RenderOptions ro;
  ro.want_incidence = false;
  ro.want_labels = false;
  for (size_t h = 0; h < hypotheses.size(); ++h) {
    auto scene = renderer.CreateScene();
    VANTAGE_RETURN_IF_ERROR(scene->AddInstance(hypotheses[h].mesh_id, hypotheses[h].X_CO, 1).status());
    scene->Commit();
    VANTAGE_ASSIGN_OR_RETURN(RenderOutput r, scene->Render(small, Pose3::Identity(), ro));
    VerificationResult& res = results[h];
    for (size_t i = 0; i < obs.size(); ++i) {
      const float predicted = r.depth.depth_m[i];
      if (predicted <= 0) continue;
      ++res.rendered_px;
      const float seen = obs[i];
      if (seen <= 0) continue;  // no return: neither support nor contradiction
      if (std::abs(seen - predicted) <= opt.inlier_band_m) {
        ++res.support_px;
        explained[h].push_back(static_cast<int>(i));
      } else if (predicted < seen - opt.occlusion_margin_m) {
        ++res.occluding_px;
      }
    }
    res.score = res.support_px - opt.occlusion_weight * res.occluding_px;
    res.accepted = res.rendered_px > 0 && res.support_fraction() >= opt.min_support_fraction && res.score > 0;
  }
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
