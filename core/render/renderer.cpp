#include "core/render/renderer.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace vantage {

// ---------------------------------------------------------------------------
struct Renderer::Impl {
  RTCDevice device = nullptr;
  mutable std::mutex mutex;
  std::vector<RTCScene> meshes;  // one committed bottom-level scene per mesh

  Impl() { device = rtcNewDevice(nullptr); }
  ~Impl() {
    for (RTCScene s : meshes) rtcReleaseScene(s);
    if (device) rtcReleaseDevice(device);
  }
};

struct RenderScene::Impl {
  std::shared_ptr<Renderer::Impl> renderer;  // keeps device and meshes alive
  RTCScene scene = nullptr;
  struct Instance {
    RTCGeometry geometry;
    Pose3 X_WO;
    std::uint16_t label;
  };
  std::vector<Instance> instances;  // index = Embree geometry id
  bool dirty = true;

  ~Impl() {
    for (auto& i : instances) rtcReleaseGeometry(i.geometry);
    if (scene) rtcReleaseScene(scene);
  }
};

namespace {

void SetTransform(RTCGeometry g, const Pose3& X) {
  float m[12];  // column-major 3x4
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r) m[c * 3 + r] = static_cast<float>(X.matrix()(r, c));
  rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m);
  rtcCommitGeometry(g);
}

// Embree recommends flush-to-zero and denormals-are-zero on rendering threads.
struct FlushDenormals {
  unsigned int saved = _mm_getcsr();
  FlushDenormals() {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  }
  ~FlushDenormals() { _mm_setcsr(saved); }
};

constexpr int kTile = 4;  // 4x4 pixels = one 16-wide ray packet

}  // namespace

Status RenderOptions::Validate() const {
  if (num_threads < 1 || num_threads > 256)
    return InvalidArgument("render.num_threads must be in 1..256 (got " + std::to_string(num_threads) + ")");
  return Status::Ok();
}

Renderer::Renderer() : impl_(std::make_shared<Impl>()) {}
Renderer::~Renderer() = default;

int Renderer::mesh_count() const {
  std::lock_guard lock(impl_->mutex);
  return static_cast<int>(impl_->meshes.size());
}

Result<int> Renderer::AddMesh(const TriangleMesh& mesh) {
  VANTAGE_RETURN_IF_ERROR(mesh.Validate());
  if (!impl_->device) return Internal("Embree device could not be created");
  std::lock_guard lock(impl_->mutex);
  RTCScene s = rtcNewScene(impl_->device);
  // Robust (watertight) traversal: no ray slips through a shared vertex or edge.
  rtcSetSceneFlags(s, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(s, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), mesh.vertices_m.size()));
  auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                           3 * sizeof(unsigned), mesh.triangles.size()));
  if (!v || !t) {
    rtcReleaseGeometry(g);
    rtcReleaseScene(s);
    return ResourceExhausted("Embree could not allocate a mesh of " + std::to_string(mesh.triangles.size()) +
                             " triangles");
  }
  for (size_t i = 0; i < mesh.vertices_m.size(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = mesh.vertices_m[i][k];
  for (size_t i = 0; i < mesh.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
  rtcCommitGeometry(g);
  rtcAttachGeometry(s, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(s);
  impl_->meshes.push_back(s);
  return static_cast<int>(impl_->meshes.size()) - 1;
}

std::unique_ptr<RenderScene> Renderer::CreateScene() const {
  auto impl = std::make_unique<RenderScene::Impl>();
  impl->renderer = impl_;
  impl->scene = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl->scene, RTC_SCENE_FLAG_DYNAMIC | RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl->scene, RTC_BUILD_QUALITY_LOW);
  return std::unique_ptr<RenderScene>(new RenderScene(std::move(impl)));
}

// ---------------------------------------------------------------------------
RenderScene::RenderScene(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RenderScene::~RenderScene() = default;

int RenderScene::instance_count() const { return static_cast<int>(impl_->instances.size()); }

Result<int> RenderScene::AddInstance(int mesh_id, const Pose3& X_WO, std::uint16_t label) {
  RTCScene mesh_scene = nullptr;
  {
    std::lock_guard lock(impl_->renderer->mutex);
    if (mesh_id < 0 || mesh_id >= static_cast<int>(impl_->renderer->meshes.size()))
      return NotFound("render scene: no mesh with id " + std::to_string(mesh_id));
    mesh_scene = impl_->renderer->meshes[mesh_id];
  }
  if (!IsValidPose(X_WO)) return InvalidArgument("render scene: instance pose X_WO is not a finite rigid transform");
  if (label == 0) return InvalidArgument("render scene: label 0 is reserved for 'no return'");
  RTCGeometry g = rtcNewGeometry(impl_->renderer->device, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(g, mesh_scene);
  SetTransform(g, X_WO);
  const unsigned id = rtcAttachGeometry(impl_->scene, g);
  if (id != impl_->instances.size()) return Internal("render scene: unexpected Embree geometry id");
  impl_->instances.push_back({g, X_WO, label});
  impl_->dirty = true;
  return static_cast<int>(id);
}

Status RenderScene::SetPose(int instance, const Pose3& X_WO) {
  if (instance < 0 || instance >= instance_count())
    return NotFound("render scene: no instance " + std::to_string(instance));
  if (!IsValidPose(X_WO)) return InvalidArgument("render scene: instance pose X_WO is not a finite rigid transform");
  auto& inst = impl_->instances[instance];
  inst.X_WO = X_WO;
  SetTransform(inst.geometry, X_WO);
  impl_->dirty = true;
  return Status::Ok();
}

Status RenderScene::SetVisible(int instance, bool visible) {
  if (instance < 0 || instance >= instance_count())
    return NotFound("render scene: no instance " + std::to_string(instance));
  auto g = impl_->instances[instance].geometry;
  visible ? rtcEnableGeometry(g) : rtcDisableGeometry(g);
  impl_->dirty = true;
  return Status::Ok();
}

void RenderScene::Commit() {
  rtcCommitScene(impl_->scene);
  impl_->dirty = false;
}

Result<RenderOutput> RenderScene::Render(const PinholeCamera& camera, const Pose3& X_WC,
                                         const RenderOptions& options) const {
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (!IsValidPose(X_WC)) return InvalidArgument("render: camera pose X_WC is not a finite rigid transform");
  if (impl_->dirty) return FailedPrecondition("render: the scene changed since the last Commit()");

  const int W = camera.width_px, H = camera.height_px;
  RenderOutput out;
  out.depth.width_px = out.labels.width_px = W;
  out.depth.height_px = out.labels.height_px = H;
  out.depth.depth_m.assign(static_cast<size_t>(W) * H, 0.0f);
  if (options.want_labels) out.labels.labels.assign(static_cast<size_t>(W) * H, 0);
  if (options.want_incidence) out.cos_incidence.assign(static_cast<size_t>(W) * H, 0.0f);

  const Eigen::Matrix3f R_WC = X_WC.linear().cast<float>();
  const Eigen::Vector3f p_WC = X_WC.translation().cast<float>();
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile;
  std::atomic<int> next_row{0};
  const Impl& scene = *impl_;

  auto worker = [&]() {
    FlushDenormals ftz;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    alignas(64) int valid[16];
    RTCRayHit16 rh;
    for (int ty; (ty = next_row.fetch_add(1)) < tiles_y;) {
      for (int tx = 0; tx < tiles_x; ++tx) {
        for (int k = 0; k < 16; ++k) {
          const int u = tx * kTile + (k % kTile), v = ty * kTile + (k / kTile);
          valid[k] = (u < W && v < H) ? -1 : 0;
          const Eigen::Vector3f d_W = R_WC * camera.RayDirection(u, v).cast<float>();
          rh.ray.org_x[k] = p_WC.x();
          rh.ray.org_y[k] = p_WC.y();
          rh.ray.org_z[k] = p_WC.z();
          rh.ray.dir_x[k] = d_W.x();
          rh.ray.dir_y[k] = d_W.y();
          rh.ray.dir_z[k] = d_W.z();
          rh.ray.tnear[k] = static_cast<float>(camera.min_range_m);
          rh.ray.tfar[k] = static_cast<float>(camera.max_range_m);
          rh.ray.time[k] = 0.0f;
          rh.ray.mask[k] = 0xFFFFFFFFu;
          rh.ray.id[k] = k;
          rh.ray.flags[k] = 0;
          rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, scene.scene, &context, &rh);
        for (int k = 0; k < 16; ++k) {
          if (!valid[k] || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
          const int u = tx * kTile + (k % kTile), v = ty * kTile + (k / kTile);
          const size_t idx = static_cast<size_t>(v) * W + u;
          out.depth.depth_m[idx] = rh.ray.tfar[k];
          const unsigned inst = rh.hit.instID[0][k];
          if (inst >= scene.instances.size()) continue;
          if (options.want_labels) out.labels.labels[idx] = scene.instances[inst].label;
          if (options.want_incidence) {
            // Ng is in the instanced mesh's frame: rotate it into W.
            const Eigen::Vector3f n_O(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]);
            const Eigen::Vector3f n_W = scene.instances[inst].X_WO.linear().cast<float>() * n_O;
            const Eigen::Vector3f d_W(rh.ray.dir_x[k], rh.ray.dir_y[k], rh.ray.dir_z[k]);
            const float denom = n_W.norm() * d_W.norm();
            out.cos_incidence[idx] = denom > 0 ? std::abs(n_W.dot(d_W)) / denom : 0.0f;
          }
        }
      }
    }
  };

  const int threads = std::min(options.num_threads, tiles_y);
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace vantage
