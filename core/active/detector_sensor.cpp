#include "core/active/detector_sensor.h"

#include <cmath>

#include "core/recognition/features.h"
#include "core/recognition/recognizer.h"
#include "core/recognition/vp_tree.h"

namespace vantage {
namespace {

class RecognizerClassifier final : public TemplateClassifier {
 public:
  explicit RecognizerClassifier(std::shared_ptr<const Recognizer> recognizer) : recognizer_(std::move(recognizer)) {}
  Result<TemplateRanking> Classify(const std::vector<Eigen::Vector3f>& points_C,
                                   std::chrono::system_clock::time_point) const override {
    VANTAGE_ASSIGN_OR_RETURN(ClusterRanking r, recognizer_->Classify(points_C, 1));
    TemplateRanking out;
    out.num_features = r.num_features;
    if (!r.ranking.empty()) {
      out.top_template = r.ranking[0].template_index;
      out.score = r.ranking[0].score;
    }
    return out;
  }
  std::string Describe() const override { return "in-process"; }

 private:
  std::shared_ptr<const Recognizer> recognizer_;
};

}  // namespace

std::unique_ptr<TemplateClassifier> MakeRecognizerClassifier(std::shared_ptr<const Recognizer> recognizer) {
  return std::make_unique<RecognizerClassifier>(std::move(recognizer));
}

Result<DetectorReading> ReadDetector(int psi, int min_features, const RankFn& rank) {
  if (psi < 0 || psi >= kNumOcclusionStates)
    return InvalidArgument("detector: psi " + std::to_string(psi) + " is not an occlusion state");
  DetectorReading out;
  out.psi = psi;
  if (psi == kFullyOccluded) return out;  // step 2
  Result<TemplateRanking> ranked = rank();  // step 3
  if (!ranked.ok()) {
    if (ranked.status().code() == StatusCode::kInvalidArgument) return out;  // could not be described
    return ranked.status();
  }
  out.classified = true;
  out.num_features = ranked->num_features;
  out.score = ranked->score;
  if (ranked->num_features >= min_features) out.top_template = ranked->top_template;  // steps 4–5
  return out;
}

Result<DetectorReading> SenseObject(const DepthImage& depth, const std::vector<std::uint8_t>& object_mask,
                                    const std::vector<Eigen::Vector3f>& points_C, const SensorOptions& options,
                                    const TemplateClassifier& classifier,
                                    std::chrono::system_clock::time_point deadline) {
  if (object_mask.size() != depth.depth_m.size())
    return InvalidArgument("detector: the object mask has " + std::to_string(object_mask.size()) +
                           " pixels, the depth image " + std::to_string(depth.depth_m.size()));
  const int psi = DetectOcclusionState(depth, object_mask, options.occlusion);  // step 1
  return ReadDetector(psi, options.min_features, [&] { return classifier.Classify(points_C, deadline); });
}

Result<TemplateRanking> RankDescribedRows(const Features& features, const std::vector<int>& rows,
                                          const VpTree& tree) {
  TemplateRanking out;
  out.num_features = static_cast<int>(rows.size());
  if (rows.empty()) return out;
  Eigen::MatrixXf d(static_cast<Eigen::Index>(rows.size()), features.descriptors.cols());
  for (size_t r = 0; r < rows.size(); ++r) {
    if (rows[r] < 0 || rows[r] >= features.size()) return InvalidArgument("detector: row out of range");
    d.row(static_cast<Eigen::Index>(r)) = features.descriptors.row(rows[r]);
  }
  VANTAGE_ASSIGN_OR_RETURN(auto ranking, tree.Query(d, 1));
  if (!ranking.empty()) {
    out.top_template = ranking[0].template_index;
    out.score = ranking[0].score;
  }
  return out;
}

LabelledObject PixelsOfLabel(const DepthImage& depth, const LabelImage& labels, const PinholeCamera& camera,
                             std::uint16_t label) {
  LabelledObject out;
  out.mask.assign(labels.labels.size(), 0);
  for (int v = 0; v < camera.height_px; ++v)
    for (int u = 0; u < camera.width_px; ++u) {
      const size_t i = static_cast<size_t>(v) * camera.width_px + u;
      if (i >= labels.labels.size() || i >= depth.depth_m.size()) return out;
      if (labels.labels[i] != label || !(depth.depth_m[i] > 0)) continue;
      out.mask[i] = 1;
      out.points_C.push_back((camera.RayDirection(u, v) * depth.depth_m[i]).cast<float>());
      out.pixels.push_back(static_cast<int>(i));
    }
  return out;
}

std::vector<std::uint8_t> ClusterMask(const std::vector<Eigen::Vector3f>& points_C, const PinholeCamera& camera,
                                      int splat_px) {
  std::vector<std::uint8_t> mask(static_cast<size_t>(camera.pixel_count()), 0);
  for (const auto& p : points_C) {
    const auto uv = camera.Project(p.cast<double>());
    if (!uv) continue;
    const int u0 = static_cast<int>(std::floor((*uv).x())), v0 = static_cast<int>(std::floor((*uv).y()));
    for (int dv = -splat_px; dv <= splat_px; ++dv)
      for (int du = -splat_px; du <= splat_px; ++du) {
        const int u = u0 + du, v = v0 + dv;
        if (u >= 0 && v >= 0 && u < camera.width_px && v < camera.height_px) mask[v * camera.width_px + u] = 1;
      }
  }
  return mask;
}

}  // namespace vantage
