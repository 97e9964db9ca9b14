// vantage scene generate | render | demo
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "client/commands.h"
#include "core/common/random.h"
#include "core/render/image_io.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

namespace vantage::cli {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct DatabaseArgs {
  std::string models_dir;
  double scale = 1.0;
  void Add(CLI::App* c) {
    c->add_option("--models", models_dir, "Directory of mesh files (default: the built-in database)");
    c->add_option("--scale", scale, "Scale of the mesh files (0.001 for millimetres)");
  }
};

// Camera intrinsics and pose options shared by render and demo.
struct CameraArgs {
  PinholeCamera camera = PinholeCamera::AsusXtion();
  int width = 640, height = 480;
  double distance_m = 1.1, azimuth_deg = 180.0, elevation_deg = 45.0;
  std::vector<double> look_at{0, 0, 0.05};
  std::vector<double> pose;  // x y z qw qx qy qz (X_WC)
  CLI::Option *fx = nullptr, *fy = nullptr, *cx = nullptr, *cy = nullptr;

  void Add(CLI::App* c) {
    c->add_option("--width", width, "Image width, pixels")->capture_default_str();
    c->add_option("--height", height, "Image height, pixels")->capture_default_str();
    fx = c->add_option("--fx", camera.fx_px, "Focal length x, pixels (default: Asus Xtion, scaled to the size)");
    fy = c->add_option("--fy", camera.fy_px, "Focal length y, pixels");
    cx = c->add_option("--cx", camera.cx_px, "Principal point x, pixels");
    cy = c->add_option("--cy", camera.cy_px, "Principal point y, pixels");
    c->add_option("--distance", distance_m, "Camera distance from the look-at point, metres")->capture_default_str();
    c->add_option("--azimuth-deg", azimuth_deg, "Camera azimuth about +z from +x, degrees")->capture_default_str();
    c->add_option("--elevation-deg", elevation_deg, "Camera elevation above the table, degrees")->capture_default_str();
    c->add_option("--look-at", look_at, "Point the camera looks at, world frame, metres (x y z)")->expected(3);
    c->add_option("--camera-pose", pose, "Camera pose X_WC instead: x y z qw qx qy qz (metres, unit quaternion)")
        ->expected(7);
  }
  PinholeCamera Intrinsics() const {
    PinholeCamera c = PinholeCamera::AsusXtion().Scaled(width, height);
    if (fx->count()) c.fx_px = camera.fx_px;
    if (fy->count()) c.fy_px = camera.fy_px;
    if (cx->count()) c.cx_px = camera.cx_px;
    if (cy->count()) c.cy_px = camera.cy_px;
    OrFail(c.Validate());
    return c;
  }
  Pose3 CameraPose(double azimuth_override_deg = NAN) const {
    if (!pose.empty()) {
      const double n = std::sqrt(pose[3] * pose[3] + pose[4] * pose[4] + pose[5] * pose[5] + pose[6] * pose[6]);
      if (!(std::abs(n - 1) < 1e-2)) Fail(InvalidArgument("--camera-pose: the quaternion must have norm 1 (got " + std::to_string(n) + ")"));
      return MakePose(QuatFromWxyz({pose[3], pose[4], pose[5], pose[6]}), Vec3(pose[0], pose[1], pose[2]));
    }
    if (!(distance_m > 0)) Fail(InvalidArgument("--distance must be > 0"));
    const double az = std::isnan(azimuth_override_deg) ? azimuth_deg : azimuth_override_deg;
    return CameraLookingAt(Vec3(look_at[0], look_at[1], look_at[2]), distance_m, az * kDeg, elevation_deg * kDeg);
  }
};

struct NoiseArgs {
  std::string kind = "none";
  double sigma_m = 0.005;
  double max_incidence_deg = 90.0;
  CLI::Option* max_incidence_flag = nullptr;
  std::uint64_t seed = 0;
  void Add(CLI::App* c, const char* default_kind) {
    kind = default_kind;
    c->add_option("--noise", kind,
                  "Noise model: none, gaussian (along the ray), structured-light (axial noise, disparity steps) or "
                  "kinect (structured-light plus projector shadows, lateral noise, mixed edge pixels, dropout)")
        ->capture_default_str();
    c->add_option("--sigma-m", sigma_m, "Gaussian noise sigma along the ray, metres")->capture_default_str();
    max_incidence_flag = c->add_option("--max-incidence-deg", max_incidence_deg,
                                       "Drop returns seen at a steeper angle (90 = off; kinect: 77 unless given)")
                             ->capture_default_str();
    c->add_option("--noise-seed", seed, "Seed of the noise")->capture_default_str();
  }
  NoiseOptions Options() const {
    const NoiseKind k = OrFail(ParseNoiseKind(kind));
    NoiseOptions n = k == NoiseKind::kKinect ? NoiseOptions::Kinect() : NoiseOptions{};
    n.kind = k;
    n.sigma_m = sigma_m;
    if (k != NoiseKind::kKinect || max_incidence_flag->count()) n.max_incidence_rad = max_incidence_deg * kDeg;
    OrFail(n.Validate());
    return n;
  }
};

void WriteCameraJson(const PinholeCamera& c, const Pose3& X_WC, const std::string& path) {
  const auto q = WxyzFromQuat(Quat(X_WC.linear()));
  const Vec3 p = X_WC.translation();
  nlohmann::json j = {{"intrinsics",
                       {{"width_px", c.width_px}, {"height_px", c.height_px}, {"fx_px", c.fx_px}, {"fy_px", c.fy_px},
                        {"cx_px", c.cx_px}, {"cy_px", c.cy_px}}},
                      {"X_WC", {{"p_m", {p.x(), p.y(), p.z()}}, {"q_wxyz", {q[0], q[1], q[2], q[3]}}}},
                      {"depth_png", "uint16 millimetres, 0 = no return"}};
  std::ofstream(path) << j.dump(2) << "\n";
}

struct ViewFiles {
  RgbImage label_preview, depth_preview;
};

// Renders one view and writes PREFIX_{depth,depth_preview,label,label_preview}.png,
// PREFIX_cloud.{pcd,ply} and PREFIX_camera.json.
ViewFiles RenderAndWrite(const SceneRenderer& sr, const PinholeCamera& camera, const Pose3& X_WC,
                         const NoiseOptions& noise, std::uint64_t noise_seed, int threads, const std::string& prefix) {
  RenderOptions ro;
  ro.num_threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  RenderOutput out = OrFail(sr.Render(camera, X_WC, ro, noise, noise_seed));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ViewFiles v{LabelPreview(out.labels, out.cos_incidence), DepthPreview(out.depth)};
  OrFail(WriteDepthPng(out.depth, prefix + "_depth.png"));
  OrFail(WriteRgbPng(v.depth_preview, prefix + "_depth_preview.png"));
  OrFail(WriteLabelPng(out.labels, prefix + "_label.png"));
  OrFail(WriteRgbPng(v.label_preview, prefix + "_label_preview.png"));
  const OrganisedCloud cloud = DepthToCloud(out.depth, camera);
  OrFail(WriteCloudPcd(cloud, prefix + "_cloud.pcd"));
  OrFail(WriteCloudPly(cloud, prefix + "_cloud.ply"));
  WriteCameraJson(camera, X_WC, prefix + "_camera.json");
  std::printf("  %s_*: %dx%d, %d returns (%.1f ms to render)\n", prefix.c_str(), camera.width_px, camera.height_px,
              out.depth.valid_count(), ms);
  return v;
}

void PrintScene(const Scene& s, const SettleReport& r) {
  std::printf("scene (seed %llu): %zu objects on a %.2f x %.2f m table\n", static_cast<unsigned long long>(s.seed),
              s.objects.size(), s.table.length_m, s.table.width_m);
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const auto& o = s.objects[i];
    const Vec3 p = o.X_WO.translation();
    std::printf("  [%2zu] label %2d %-13s %-8s at (%+.3f, %+.3f, %+.3f) m\n", i, Scene::LabelOfObject(static_cast<int>(i)),
                o.model.c_str(), ObjectRoleName(o.role), p.x(), p.y(), p.z());
  }
  std::printf("settled: %s after %.2f s simulated; max speed %.4f m/s, deepest contact %.2f mm%s\n",
              r.settled ? "yes" : "NO (time limit)", r.simulated_time_s, r.max_linear_speed_m_s,
              r.max_penetration_m * 1000, r.not_placed ? " (some objects did not fit)" : "");
}

struct GenerateArgs {
  std::uint64_t seed = 0;
  int objects = 6;
  std::string out, target;
  double target_yaw_deg = 0, target_x = 0, target_y = 0;
  int occluders = 0;
  double occluder_azimuth_deg = 180;
  double table_length = 1.6, table_width = 1.0;
  std::vector<std::string> candidates;
  DatabaseArgs db;
  void Add(CLI::App* c) {
    c->add_option("--seed", seed, "Seed: the same seed gives the same scene")->capture_default_str();
    c->add_option("--objects", objects, "Number of clutter objects")->capture_default_str();
    c->add_option("--target", target, "Put this model at --target-x/--target-y with --target-yaw-deg");
    c->add_option("--target-yaw-deg", target_yaw_deg, "Yaw of the target, degrees")->capture_default_str();
    c->add_option("--target-x", target_x, "Target position on the table, metres")->capture_default_str();
    c->add_option("--target-y", target_y, "Target position on the table, metres")->capture_default_str();
    c->add_option("--occluders", occluders, "Objects placed between the target and the viewer")->capture_default_str();
    c->add_option("--occluder-azimuth-deg", occluder_azimuth_deg, "Direction of the viewer from the target, degrees")
        ->capture_default_str();
    c->add_option("--candidates", candidates, "Models to draw clutter from (default: all)");
    c->add_option("--table-length", table_length, "Table length along x, metres")->capture_default_str();
    c->add_option("--table-width", table_width, "Table width along y, metres")->capture_default_str();
    db.Add(c);
  }
  SceneGeneratorOptions Options() const {
    SceneGeneratorOptions o;
    o.seed = seed;
    o.num_objects = objects;
    o.candidates = candidates;
    o.table.length_m = table_length;
    o.table.width_m = table_width;
    if (!target.empty()) o.target = TargetPlacement{target, target_x, target_y, target_yaw_deg * kDeg, false};
    o.occluders.count = occluders;
    o.occluders.view_azimuth_rad = occluder_azimuth_deg * kDeg;
    return o;
  }
};

}  // namespace

void AddSceneCommands(CLI::App& app) {
  // --- scene generate
  auto* scene = app.add_subcommand("scene", "Tabletop scenes settled with Bullet");
  scene->require_subcommand(1);
  auto gen = std::make_shared<GenerateArgs>();
  auto gen_out = std::make_shared<std::string>();
  auto* g = scene->add_subcommand("generate", "Generate a settled tabletop scene and save it as JSON");
  gen->Add(g);
  g->add_option("--out", *gen_out, "Output scene file (.json)")->required();
  g->callback([gen, gen_out] {
    ObjectDatabase storage;
    const ObjectDatabase& db = SelectDatabase(gen->db.models_dir, gen->db.scale, storage);
    SettleReport report;
    Scene s = OrFail(GenerateScene(db, gen->Options(), &report));
    if (!gen->db.models_dir.empty()) s.database = gen->db.models_dir;
    OrFail(SaveScene(s, *gen_out));
    PrintScene(s, report);
    std::printf("wrote %s\n", gen_out->c_str());
  });

  // --- render
  struct RenderArgs {
    std::string scene, out;
    int threads = 1;
    CameraArgs camera;
    NoiseArgs noise;
    DatabaseArgs db;
  };
  auto ra = std::make_shared<RenderArgs>();
  auto* r = app.add_subcommand("render", "Render a scene: depth PNG (mm), previews, labels, PCD and PLY clouds");
  r->add_option("--scene", ra->scene, "Scene file from `vantage scene generate`")->required();
  r->add_option("--out", ra->out, "Output prefix: PREFIX_depth.png, PREFIX_cloud.pcd, ...")->required();
  r->add_option("--threads", ra->threads, "Rendering threads")->capture_default_str();
  ra->camera.Add(r);
  ra->noise.Add(r, "none");
  ra->db.Add(r);
  r->callback([ra] {
    ObjectDatabase storage;
    Scene s = OrFail(LoadScene(ra->scene));
    const std::string dir = ra->db.models_dir.empty() && s.database != "builtin" ? s.database : ra->db.models_dir;
    const ObjectDatabase& db = SelectDatabase(dir, ra->db.scale, storage);
    auto sr = OrFail(SceneRenderer::Create(s, db));
    const auto parent = std::filesystem::path(ra->out).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    RenderAndWrite(*sr, ra->camera.Intrinsics(), ra->camera.CameraPose(), ra->noise.Options(), ra->noise.seed,
                   ra->threads, ra->out);
  });

  // --- demo
  struct DemoArgs {
    std::string out = "vantage-demo";
    GenerateArgs gen;
    CameraArgs camera;
    NoiseArgs noise;
    int views = 4;
  };
  auto da = std::make_shared<DemoArgs>();
  da->gen.objects = 8;
  da->gen.target = "watercan";
  da->gen.target_yaw_deg = 30;
  da->gen.occluders = 1;
  auto* d = app.add_subcommand("demo", "Generate a cluttered scene, render it from several views, write pictures");
  d->add_option("--out", da->out, "Output directory")->capture_default_str();
  d->add_option("--views", da->views, "Views around the table")->capture_default_str();
  da->gen.Add(d);
  da->camera.Add(d);
  da->noise.Add(d, "structured-light");
  d->callback([da] {
    ObjectDatabase storage;
    const ObjectDatabase& db = SelectDatabase(da->gen.db.models_dir, da->gen.db.scale, storage);
    std::filesystem::create_directories(da->out);
    std::printf("[1/3] generating and settling a scene with Bullet...\n");
    SettleReport report;
    const Scene s = OrFail(GenerateScene(db, da->gen.Options(), &report));
    PrintScene(s, report);
    OrFail(SaveScene(s, da->out + "/scene.json"));
    std::printf("[2/3] rendering %d views with Embree (noise: %s)...\n", da->views, da->noise.kind.c_str());
    auto sr = OrFail(SceneRenderer::Create(s, db));
    std::vector<RgbImage> labels, depths;
    const PinholeCamera camera = da->camera.Intrinsics();
    for (int k = 0; k < da->views; ++k) {
      const double az = da->camera.azimuth_deg + 360.0 * k / std::max(1, da->views);
      char prefix[64];
      std::snprintf(prefix, sizeof prefix, "/view%d", k);
      ViewFiles v = RenderAndWrite(*sr, camera, da->camera.CameraPose(az), da->noise.Options(),
                                   DeriveSeed(da->noise.seed, k), 2, da->out + prefix);
      labels.push_back(std::move(v.label_preview));
      depths.push_back(std::move(v.depth_preview));
    }
    std::printf("[3/3] composing the overview...\n");
    std::vector<RgbImage> all = labels;
    all.insert(all.end(), depths.begin(), depths.end());
    OrFail(WriteRgbPng(TileImages(all, std::max(1, da->views)), da->out + "/overview.png"));
    std::printf("wrote %s/overview.png (top: objects by label, shaded; bottom: depth, near = red)\n", da->out.c_str());
  });
}

}  // namespace vantage::cli
