#pragma once
// The predicted depth image of the target alone at a particle's pose: the d_i
// of the beam model (beam_model.h), at the particle filter's resolution.
//
//   TargetDepthRenderer    the interface the filter calls (tests use analytic
//                          fakes). One instance is used by one thread at a
//                          time; Clone() makes another for another thread.
//   EmbreeTargetRenderer   ray casts the target's mesh with Embree: one
//                          RenderScene holding one instance, moved by
//                          SetPose + Commit (µs) before each Render. The mesh's
//                          bottom-level BVH is shared by all clones. Only the
//                          pixels inside the projection of the mesh's bounding
//                          box (plus one pixel) are ray cast — the silhouette
//                          lies inside it — so a small target costs a few
//                          hundred rays, not the whole map; when a box corner
//                          is not in front of the camera the whole map is cast.
//
// DownsampleDepth turns a full-resolution observation into the filter's map
// (the median of the valid returns of each block); DownsampledCamera is the
// camera that map is seen with.

#include <memory>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/mesh/mesh.h"
#include "core/render/depth_image.h"

namespace vantage {

class Renderer;
class RenderScene;

class TargetDepthRenderer {
 public:
  virtual ~TargetDepthRenderer() = default;
  // The camera the images are rendered with; its size is the filter's map size.
  virtual const PinholeCamera& camera() const = 0;
  // Depth (z in the camera frame, metres; 0 = the ray misses the target) of
  // the target at X_WO seen from a camera at X_WC. INVALID_ARGUMENT for a pose
  // that is not a finite rigid transform. Deterministic: the same poses give
  // the same bytes.
  virtual Result<DepthImage> Render(const Pose3& X_WO, const Pose3& X_WC) = 0;
  // An independent renderer of the same target and camera (for another thread).
  virtual Result<std::unique_ptr<TargetDepthRenderer>> Clone() const = 0;
};

class EmbreeTargetRenderer final : public TargetDepthRenderer {
 public:
  // Uploads `target` (object frame O, metres) to a new Embree device.
  static Result<std::unique_ptr<EmbreeTargetRenderer>> Create(const TriangleMesh& target, const PinholeCamera& camera);
  // Uses mesh `mesh_id` already added to `renderer` (shared with the caller's
  // scenes); `bounds_O` is that mesh's bounding box in its frame (an empty box:
  // always cast the whole map).
  static Result<std::unique_ptr<EmbreeTargetRenderer>> Create(std::shared_ptr<const Renderer> renderer, int mesh_id,
                                                              const Aabb& bounds_O, const PinholeCamera& camera);
  ~EmbreeTargetRenderer() override;

  const PinholeCamera& camera() const override { return camera_; }
  Result<DepthImage> Render(const Pose3& X_WO, const Pose3& X_WC) override;
  Result<std::unique_ptr<TargetDepthRenderer>> Clone() const override;

 private:
  EmbreeTargetRenderer() = default;
  std::shared_ptr<const Renderer> renderer_;
  int mesh_id_ = -1;
  Aabb bounds_O_;
  std::unique_ptr<RenderScene> scene_;
  int instance_ = -1;
  Pose3 X_WO_ = Pose3::Identity();  // the instance's committed pose
  PinholeCamera camera_;
};

// Block `factor` x `factor` of `full` → one pixel: the median of the block's
// valid returns (depth > 0; the lower median for an even count, so the value
// is one a surface returned, never an average across an edge), 0 when the
// block has none. The result is (width / factor) x (height / factor) (integer
// division: a partial block at the right or bottom edge is dropped). A factor
// below 1 is taken as 1; an image whose depth_m does not hold width x height
// values gives an empty (0 x 0) image.
DepthImage DownsampleDepth(const DepthImage& full, int factor);

// The camera of DownsampleDepth's image: focal lengths / factor, principal
// point (c + 0.5) / factor − 0.5 (pixel centres at integers), size
// (width / factor) x (height / factor). Equal to camera.Scaled(w / f, h / f)
// when the factor divides both sides.
PinholeCamera DownsampledCamera(const PinholeCamera& full, int factor);

}  // namespace vantage
