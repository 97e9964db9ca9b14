#pragma once
// Depth rendering by ray casting with Embree 3 (no Embree type in this header).
//
//   Renderer       owns the Embree device and the geometry of every mesh added
//                  to it (one bottom-level BVH per mesh, built once).
//   RenderScene    a set of instances of those meshes at poses X_WO. Moving or
//                  hiding an instance re-commits only the top-level BVH (µs),
//                  so a particle filter can render one object at many poses.
//
// Threading: AddMesh and CreateScene may be called from any thread (they
// lock). A RenderScene is modified by one thread at a time; Render() is const
// and may be called from many threads at once between modifications. For many
// poses on many threads, give each thread its own RenderScene.
//
// Depth is z in the camera frame (see camera.h): a ray through pixel (u, v)
// has direction ((u − cx)/fx, (v − cy)/fy, 1) in C, so the hit distance along
// it is the depth.

#include <cstdint>
#include <memory>

#include "core/common/status.h"
#include "core/geometry/camera.h"
#include "core/geometry/pose.h"
#include "core/mesh/mesh.h"
#include "core/render/depth_image.h"

namespace vantage {

struct RenderOptions {
  int num_threads = 1;        // rows of 4x4 tiles are shared among this many threads
  bool want_labels = true;    // fill RenderOutput::labels
  bool want_incidence = true; // fill RenderOutput::cos_incidence (for grazing-angle dropout)
  Status Validate() const;
};

struct RenderOutput {
  DepthImage depth;
  LabelImage labels;
  // |cos| of the angle between the ray and the surface normal, per pixel
  // (0 where there is no return). Empty unless want_incidence.
  std::vector<float> cos_incidence;
};

class RenderScene;

class Renderer {
 public:
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Uploads a mesh (validated first) and returns its id.
  Result<int> AddMesh(const TriangleMesh& mesh);
  int mesh_count() const;
  std::unique_ptr<RenderScene> CreateScene() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

class RenderScene {
 public:
  ~RenderScene();
  RenderScene(const RenderScene&) = delete;
  RenderScene& operator=(const RenderScene&) = delete;

  // Adds an instance of mesh `mesh_id` at pose X_WO with a label (> 0) that
  // its pixels carry. Returns the instance id.
  Result<int> AddInstance(int mesh_id, const Pose3& X_WO, std::uint16_t label);
  Status SetPose(int instance, const Pose3& X_WO);
  Status SetVisible(int instance, bool visible);
  int instance_count() const;
  // Rebuilds the top-level BVH; needed after AddInstance, SetPose or
  // SetVisible before the next Render.
  void Commit();

  // Renders camera `camera` at pose X_WC. INVALID_ARGUMENT for a bad camera,
  // a non-rigid or non-finite pose, or bad options; FAILED_PRECONDITION when
  // the scene changed since the last Commit.
  Result<RenderOutput> Render(const PinholeCamera& camera, const Pose3& X_WC, const RenderOptions& options = {}) const;

  struct Impl;

 private:
  friend class Renderer;
  explicit RenderScene(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace vantage
