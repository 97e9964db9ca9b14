// bench_render: depth rendering throughput of Vantage's renderer against a bare
// Embree loop over the same rays and the same scene, in the same run.
//
//  1. A 640x480 tabletop scene (table + 10 objects, >= 100k triangles),
//     1 and 2 threads. Bare loops: single rays, 16-wide packets (4x4 tiles)
//     and 64-ray streams; the best of them is the baseline.
//  2. The particle-filter case: move one object, commit, render 160x120,
//     1,000 poses, on 1 thread and on 2 threads (one scene per thread).
//
// Usage: bench_render [--json FILE] [--quick]   (--help lists the flags)
#include <CLI/CLI.hpp>
#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <atomic>
#include <cstdio>
#include <map>
#include <thread>

#include "bench_util.h"
#include "core/common/random.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

namespace vantage {
namespace {

using bench::Median;
using bench::Time;

// The same instanced structure as the renderer: one BVH per mesh, instances
// in a top-level scene.
struct BareScene {
  RTCDevice device = rtcNewDevice(nullptr);
  std::vector<RTCScene> meshes;
  RTCScene top = nullptr;
  std::vector<RTCGeometry> instances;
  ~BareScene() {
    for (auto g : instances) rtcReleaseGeometry(g);
    if (top) rtcReleaseScene(top);
    for (auto s : meshes) rtcReleaseScene(s);
    rtcReleaseDevice(device);
  }
  RTCScene NewTop() {
    RTCScene s = rtcNewScene(device);
    rtcSetSceneFlags(s, RTC_SCENE_FLAG_DYNAMIC);
    rtcSetSceneBuildQuality(s, RTC_BUILD_QUALITY_LOW);
    return s;
  }
  int AddMesh(const TriangleMesh& m) {
    RTCScene s = rtcNewScene(device);
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, m.vertices_m.size()));
    auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, m.triangles.size()));
    for (size_t i = 0; i < m.vertices_m.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = m.vertices_m[i][k];
    for (size_t i = 0; i < m.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) t[3 * i + k] = m.triangles[i][k];
    rtcCommitGeometry(g);
    rtcAttachGeometry(s, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(s);
    meshes.push_back(s);
    return static_cast<int>(meshes.size()) - 1;
  }
  static void SetPose(RTCGeometry g, const Pose3& X) {
    float m[12];
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 3; ++r) m[c * 3 + r] = static_cast<float>(X.matrix()(r, c));
    rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, m);
    rtcCommitGeometry(g);
  }
  RTCGeometry AddInstance(RTCScene into, int mesh, const Pose3& X) {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(g, meshes[mesh]);
    SetPose(g, X);
    rtcAttachGeometry(into, g);
    instances.push_back(g);
    return g;
  }
};

enum class Mode { kSingle, kPacket16, kStream64 };
const char* ModeName(Mode m) { return m == Mode::kSingle ? "single" : m == Mode::kPacket16 ? "packet16" : "stream64"; }

// Renders depth into `depth` with the bare Embree API, rows of 4-pixel tiles
// shared by `threads` threads (the same split as the renderer).
void BareRender(RTCScene scene, const PinholeCamera& cam, const Pose3& X_WC, Mode mode, int threads, std::vector<float>& depth) {
  const int W = cam.width_px, H = cam.height_px;
  depth.assign(static_cast<size_t>(W) * H, 0.0f);
  const Eigen::Matrix3f R = X_WC.linear().cast<float>();
  const Eigen::Vector3f o = X_WC.translation().cast<float>();
  std::atomic<int> next{0};
  const int rows = (H + 3) / 4;
  auto worker = [&] {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    auto make_ray = [&](int u, int v, RTCRay& r) {
      const Eigen::Vector3f d = R * cam.RayDirection(u, v).cast<float>();
      r.org_x = o.x(), r.org_y = o.y(), r.org_z = o.z();
      r.dir_x = d.x(), r.dir_y = d.y(), r.dir_z = d.z();
      r.tnear = static_cast<float>(cam.min_range_m), r.tfar = static_cast<float>(cam.max_range_m);
      r.time = 0, r.mask = 0xFFFFFFFFu, r.id = 0, r.flags = 0;
    };
    std::vector<RTCRayHit> stream(static_cast<size_t>(W) * 4);
    for (int ty; (ty = next.fetch_add(1)) < rows;) {
      if (mode == Mode::kSingle) {
        for (int v = ty * 4; v < std::min(H, ty * 4 + 4); ++v)
          for (int u = 0; u < W; ++u) {
            RTCRayHit rh;
            make_ray(u, v, rh.ray);
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(scene, &ctx, &rh);
            if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) depth[static_cast<size_t>(v) * W + u] = rh.ray.tfar;
          }
      } else if (mode == Mode::kPacket16) {
        alignas(64) int valid[16];
        RTCRayHit16 rh;
        for (int tx = 0; tx < (W + 3) / 4; ++tx) {
          for (int k = 0; k < 16; ++k) {
            const int u = tx * 4 + k % 4, v = ty * 4 + k / 4;
            valid[k] = (u < W && v < H) ? -1 : 0;
            const Eigen::Vector3f d = R * cam.RayDirection(u, v).cast<float>();
            rh.ray.org_x[k] = o.x(), rh.ray.org_y[k] = o.y(), rh.ray.org_z[k] = o.z();
            rh.ray.dir_x[k] = d.x(), rh.ray.dir_y[k] = d.y(), rh.ray.dir_z[k] = d.z();
            rh.ray.tnear[k] = static_cast<float>(cam.min_range_m), rh.ray.tfar[k] = static_cast<float>(cam.max_range_m);
            rh.ray.time[k] = 0, rh.ray.mask[k] = 0xFFFFFFFFu, rh.ray.id[k] = k, rh.ray.flags[k] = 0;
            rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
          }
          rtcIntersect16(valid, scene, &ctx, &rh);
          for (int k = 0; k < 16; ++k) {
            const int u = tx * 4 + k % 4, v = ty * 4 + k / 4;
            if (valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) depth[static_cast<size_t>(v) * W + u] = rh.ray.tfar[k];
          }
        }
      } else {
        int n = 0;
        for (int v = ty * 4; v < std::min(H, ty * 4 + 4); ++v)
          for (int u = 0; u < W; ++u) {
            make_ray(u, v, stream[n].ray);
            stream[n].hit.geomID = RTC_INVALID_GEOMETRY_ID;
            ++n;
          }
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        for (int s = 0; s < n; s += 64) rtcIntersect1M(scene, &ctx, &stream[s], std::min(64, n - s), sizeof(RTCRayHit));
        n = 0;
        for (int v = ty * 4; v < std::min(H, ty * 4 + 4); ++v)
          for (int u = 0; u < W; ++u, ++n)
            if (stream[n].hit.geomID != RTC_INVALID_GEOMETRY_ID) depth[static_cast<size_t>(v) * W + u] = stream[n].ray.tfar;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

}  // namespace
}  // namespace vantage

int main(int argc, char** argv) {
  using namespace vantage;
  bool quick = false;
  std::string json_path;
  CLI::App app{
      "bench_render: depth rendering throughput of Vantage's renderer against a bare Embree loop over the "
      "same rays and scene (640x480 full frames and the 160x120 particle-filter case, 1 and 2 threads)."};
  app.add_option("--json", json_path, "Write the results as JSON to FILE");
  app.add_flag("--quick", quick, "Fewer repeats (5 instead of 40) and particle poses (200 instead of 1000)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const int repeats = quick ? 5 : 40;
  const int particle_poses = quick ? 200 : 1000;

  // --- the scene: a table and 10 objects. The built-in meshes are subdivided
  // (which changes neither their shape nor their physics) until the scene
  // holds >= 100k triangles, the size the issue asks for.
  const ObjectDatabase& base = ObjectDatabase::Builtin();
  SceneGeneratorOptions so;
  so.seed = 2018;
  so.num_objects = 9;
  so.target = TargetPlacement{"watercan", 0, 0, 0.5, false};
  so.table.length_m = 1.6;
  so.table.width_m = 1.0;
  SettleReport report;
  auto scene = GenerateScene(base, so, &report);
  // The first seed from 2018 on whose scene holds all 10 objects.
  while (scene.ok() && scene->objects.size() < 10 && so.seed < 2100) (++so.seed, scene = GenerateScene(base, so, &report));
  if (!scene.ok()) {
    std::fprintf(stderr, "bench_render: %s\n", scene.status().ToString().c_str());
    return 1;
  }
  size_t triangles = 0;
  for (const auto& o : scene->objects) triangles += base.Find(o.model)->mesh.triangles.size();
  int levels = 0;
  while ((triangles << (2 * levels)) < 100000) ++levels;
  ObjectDatabase db;
  for (const auto& m : base.models()) {
    ObjectModel fine = m;
    fine.mesh = m.mesh.Subdivided(levels);
    (void)db.Add(std::move(fine));
  }
  triangles = TableMesh(scene->table).triangles.size();
  for (const auto& o : scene->objects) triangles += db.Find(o.model)->mesh.triangles.size();
  auto sr = SceneRenderer::Create(*scene, db);
  if (!sr.ok()) return 1;
  std::printf("scene: %zu objects, %zu triangles (meshes subdivided %d time(s), instanced)\n", scene->objects.size(),
              triangles, levels);

  const PinholeCamera vga;
  const Pose3 X_WC = CameraLookingAt(Vec3(0, 0, 0.1), 1.2, M_PI, 0.7);
  const double rays = vga.pixel_count();

  // Bare Embree copy of the same scene.
  BareScene bare;
  std::map<std::string, int> mesh_of;
  bare.top = bare.NewTop();
  bare.AddInstance(bare.top, bare.AddMesh(TableMesh(scene->table)), Pose3::Identity());
  for (const auto& o : scene->objects) {
    if (!mesh_of.count(o.model)) mesh_of[o.model] = bare.AddMesh(db.Find(o.model)->mesh);
    bare.AddInstance(bare.top, mesh_of[o.model], o.X_WO);
  }
  rtcCommitScene(bare.top);

  nlohmann::json out;
  out["bench"] = "render";
  out["machine"] = bench::Machine();
  out["scene"] = {{"objects", scene->objects.size()}, {"triangles", triangles}, {"subdivision_levels", levels}, {"seed", so.seed}};

  std::printf("\n%-28s %8s %10s %12s\n", "640x480 full frame", "threads", "median ms", "Mrays/s");
  for (int threads : {1, 2}) {
    RenderOptions ro;
    ro.num_threads = threads;
    ro.want_incidence = false;
    const double vt = Median(Time(repeats, 3, [&] { (void)(*sr)->Render(vga, X_WC, ro); }));
    std::printf("%-28s %8d %10.2f %12.1f\n", "vantage (depth + labels)", threads, vt * 1e3, rays / vt / 1e6);
    double best = 1e9;
    std::string best_mode;
    std::vector<float> depth;
    for (Mode m : {Mode::kSingle, Mode::kPacket16, Mode::kStream64}) {
      const double bt = Median(Time(repeats, 3, [&] { BareRender(bare.top, vga, X_WC, m, threads, depth); }));
      std::printf("%-28s %8d %10.2f %12.1f\n", (std::string("bare embree ") + ModeName(m)).c_str(), threads, bt * 1e3,
                  rays / bt / 1e6);
      out["full_frame"]["bare_" + std::string(ModeName(m))][std::to_string(threads) + "_threads"] = {
          {"median_ms", bt * 1e3}, {"mrays_per_s", rays / bt / 1e6}};
      if (bt < best) best = bt, best_mode = ModeName(m);
    }
    const double ratio = best / vt;
    std::printf("%-28s %8d %10s %12.2f  (goal >= 0.70; best bare: %s)\n", "ratio vantage / best bare", threads, "",
                ratio, best_mode.c_str());
    out["full_frame"]["vantage"][std::to_string(threads) + "_threads"] = {
        {"median_ms", vt * 1e3}, {"mrays_per_s", rays / vt / 1e6}, {"ratio_to_best_bare", ratio}, {"best_bare", best_mode}};
  }

  // --- particle-filter case: one object at many poses, 160x120
  const PinholeCamera small = vga.Scaled(160, 120);
  const int target = scene->TargetIndex();
  const Pose3 X_WO0 = scene->objects[target].X_WO;
  auto pose_k = [&](int k) {
    RandomEngine rng = MakeEngine(7, k);
    std::uniform_real_distribution<double> u(-1, 1);
    const Mat3 R = RotationFromYawPitchRoll(u(rng) * M_PI, 0, 0) * X_WO0.linear();
    return MakePose(R, Vec3(X_WO0.translation() + Vec3(0.05 * u(rng), 0.05 * u(rng), 0)));
  };
  std::printf("\n%-28s %8s %12s\n", "particle poses 160x120", "threads", "poses/s");
  for (int threads : {1, 2}) {
    // Vantage: each thread its own scene (the documented pattern).
    std::vector<std::unique_ptr<SceneRenderer>> per_thread;
    for (int t = 0; t < threads; ++t) per_thread.push_back(std::move(SceneRenderer::Create(*scene, db).value()));
    RenderOptions ro;
    ro.want_incidence = false;
    auto run_vantage = [&] {
      std::vector<std::thread> pool;
      for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
          for (int k = t; k < particle_poses; k += threads) {
            (void)per_thread[t]->SetObjectPose(target, pose_k(k));
            (void)per_thread[t]->Render(small, X_WC, ro);
          }
        });
      for (auto& p : pool) p.join();
    };
    const double vt = Median(Time(quick ? 2 : 5, 1, run_vantage));
    // Bare: same, with raw Embree calls (packets, the fastest loop above).
    std::vector<RTCScene> tops;
    std::vector<RTCGeometry> moving;
    for (int t = 0; t < threads; ++t) {
      RTCScene top = bare.NewTop();
      bare.AddInstance(top, bare.AddMesh(TableMesh(scene->table)), Pose3::Identity());
      for (int i = 0; i < static_cast<int>(scene->objects.size()); ++i) {
        RTCGeometry g = bare.AddInstance(top, mesh_of[scene->objects[i].model], scene->objects[i].X_WO);
        if (i == target) moving.push_back(g);
      }
      rtcCommitScene(top);
      tops.push_back(top);
    }
    auto run_bare = [&] {
      std::vector<std::thread> pool;
      for (int t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
          std::vector<float> depth;
          for (int k = t; k < particle_poses; k += threads) {
            BareScene::SetPose(moving[t], pose_k(k));
            rtcCommitScene(tops[t]);
            BareRender(tops[t], small, X_WC, Mode::kPacket16, 1, depth);
          }
        });
      for (auto& p : pool) p.join();
    };
    const double bt = Median(Time(quick ? 2 : 5, 1, run_bare));
    for (auto s : tops) rtcReleaseScene(s);
    std::printf("%-28s %8d %12.0f\n", "vantage", threads, particle_poses / vt);
    std::printf("%-28s %8d %12.0f\n", "bare embree packet16", threads, particle_poses / bt);
    std::printf("%-28s %8d %12.2f  (goal >= 0.70)\n", "ratio vantage / bare", threads, bt / vt);
    out["particle_poses"][std::to_string(threads) + "_threads"] = {
        {"poses", particle_poses}, {"vantage_poses_per_s", particle_poses / vt}, {"bare_poses_per_s", particle_poses / bt},
        {"ratio", bt / vt}};
  }

  if (!json_path.empty()) {
    std::ofstream(json_path) << out.dump(2) << "\n";
    std::printf("\nwrote %s\n", json_path.c_str());
  }
  return 0;
}
