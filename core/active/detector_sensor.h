#pragma once
// The VP-Tree detector as the sensor of active recognition (dissertation
// sec. 5.4): what one look at one object yields. The observation model is
// learned from this sensor in simulation and used with it online, so the
// live session server, the simulated benches and the learner all read it
// through the functions here:
//   1. the occlusion state ψ of the object in the depth image
//      (DetectOcclusionState over the object's pixels);
//   2. ψ = full: no detection; the detector is not run;
//   3. otherwise the object's points are described and ranked against the
//      templates (Recognizer::Classify, locally or on a recognition server);
//   4. fewer than `min_features` described keypoints: no detection;
//   5. otherwise z = the top template.
// The learner knows ψ (it cuts the occluded region out of one rendering) and
// enters at step 2 (ReadDetector); the others enter at step 1 (SenseObject).

#include <Eigen/Core>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/active/occlusion.h"
#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/render/depth_image.h"

namespace vantage {

class Recognizer;
struct Features;
class VpTree;

// The detector's top template for one object's points.
struct TemplateRanking {
  int top_template = -1;  // database template index, −1 = none ranked
  int num_features = 0;   // described keypoints of the query
  double score = 0;       // VP-Tree score of the top template (lower is better)
};

// Who ranks the templates: a Recognizer of this process, or a recognition
// server (server/). Thread-safe.
class TemplateClassifier {
 public:
  virtual ~TemplateClassifier() = default;
  // Points of one object in the camera frame, metres. Stops at `deadline`
  // (a remote call is cut off there). INVALID_ARGUMENT means the points could
  // not be described (too few, degenerate): the sensor reads "no detection".
  virtual Result<TemplateRanking> Classify(const std::vector<Eigen::Vector3f>& points_C,
                                           std::chrono::system_clock::time_point deadline) const = 0;
  // For logs: "in-process", "recognition server at HOST:PORT".
  virtual std::string Describe() const = 0;
};

// The in-process classifier: Recognizer::Classify with top_k = 1.
std::unique_ptr<TemplateClassifier> MakeRecognizerClassifier(std::shared_ptr<const Recognizer> recognizer);

struct DetectorReading {
  int psi = kNotOccluded;  // occlusion state in the observing camera
  int top_template = -1;   // the observation: the top template, −1 = no detection
  int num_features = 0;    // 0 when the detector did not run
  double score = 0;
  bool classified = false;  // steps 3–5 ran
};

using RankFn = std::function<Result<TemplateRanking>()>;

// Steps 2–5 for an object seen with occlusion state `psi`; `rank` runs the
// detector (step 3). A rank error of INVALID_ARGUMENT reads as no detection;
// other errors are returned.
Result<DetectorReading> ReadDetector(int psi, int min_features, const RankFn& rank);

struct SensorOptions {
  OcclusionOptions occlusion;  // step 1
  int min_features = 5;        // step 4 (ObservationModelOptions::min_features)
  int mask_splat_px = 1;       // a point marks this many pixels around its projection (ClusterMask)
};

// Steps 1–5 for an object whose pixels in `depth` are `object_mask` (1 =
// object; row-major, one per pixel) and whose points are `points_C`.
Result<DetectorReading> SenseObject(const DepthImage& depth, const std::vector<std::uint8_t>& object_mask,
                                    const std::vector<Eigen::Vector3f>& points_C, const SensorOptions& options,
                                    const TemplateClassifier& classifier,
                                    std::chrono::system_clock::time_point deadline =
                                        std::chrono::system_clock::time_point::max());

// The pixels of one labelled object in a simulated view (the renderer's
// labels), with a return: its mask and its points in the camera frame.
struct LabelledObject {
  std::vector<std::uint8_t> mask;         // per pixel, 1 = the object
  std::vector<Eigen::Vector3f> points_C;  // one per object pixel with depth > 0
  std::vector<int> pixels;                // their pixel indices (row-major)
};
LabelledObject PixelsOfLabel(const DepthImage& depth, const LabelImage& labels, const PinholeCamera& camera,
                             std::uint16_t label);

// Step 3 for a subset of an already described cloud: the VP-Tree's top
// template of the descriptors in `rows` (the learner's occluded views).
Result<TemplateRanking> RankDescribedRows(const Features& features, const std::vector<int>& rows, const VpTree& tree);

// Pixels of an object: its points (camera frame) projected into the image,
// each marking a (2·splat_px+1)² square. For DetectOcclusionState.
std::vector<std::uint8_t> ClusterMask(const std::vector<Eigen::Vector3f>& points_C, const PinholeCamera& camera,
                                      int splat_px = 1);

}  // namespace vantage
