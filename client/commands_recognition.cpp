// vantage recognize | models | train
//
// `recognize` and `models` talk to a vantage-recognition server through the
// gRPC API only (client/recognition_client.h); `train` builds a recognition
// database locally from mesh files, for the server's --database.
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "client/bop_csv.h"
#include "client/cloud_files.h"
#include "client/commands.h"
#include "client/proto_convert.h"
#include "client/recognition_client.h"
#include "core/recognition/recognition_database.h"
#include "core/render/image_io.h"
#include "core/render/renderer.h"

namespace vantage::cli {
namespace {

using client::RecognitionClient;
using client::Timeout;

std::unique_ptr<RecognitionClient> ConnectAndWait(const std::string& server, double wait_s) {
  auto client = RecognitionClient::Connect(server);
  if (wait_s > 0) {
    std::printf("waiting up to %.0f s for %s to report SERVING...\n", wait_s, server.c_str());
    std::fflush(stdout);
    if (grpc::Status st = client->WaitForServing(Ms(wait_s)); !st.ok()) FailGrpc(server, st);
  }
  return client;
}

v1::CameraIntrinsics ToProto(const PinholeCamera& c) {
  return client::MakeIntrinsics(c.width_px, c.height_px, c.fx_px, c.fy_px, c.cx_px, c.cy_px);
}

// Intrinsics and the optional camera pose, from --camera-json and the flags.
struct CameraSetup {
  PinholeCamera camera;
  std::optional<v1::Pose> X_WC;  // as written in the file (sent unchanged)
};

// The camera file of `vantage render`: {"intrinsics": {...}, "X_WC": {"p_m": [..], "q_wxyz": [..]}}.
CameraSetup ReadCameraJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) Fail(NotFound("--camera-json: '" + path + "' does not exist or cannot be read"));
  CameraSetup s;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    const auto& i = j.at("intrinsics");
    s.camera.width_px = i.at("width_px").get<int>();
    s.camera.height_px = i.at("height_px").get<int>();
    s.camera.fx_px = i.at("fx_px").get<double>();
    s.camera.fy_px = i.at("fy_px").get<double>();
    s.camera.cx_px = i.at("cx_px").get<double>();
    s.camera.cy_px = i.at("cy_px").get<double>();
    if (j.contains("X_WC")) {
      const auto p = j["X_WC"].at("p_m").get<std::vector<double>>();
      const auto q = j["X_WC"].at("q_wxyz").get<std::vector<double>>();
      if (p.size() != 3 || q.size() != 4) throw std::runtime_error("X_WC needs p_m[3] and q_wxyz[4]");
      s.X_WC = client::MakeCameraPose(p.data(), q.data());
    }
  } catch (const std::exception& e) {
    Fail(DataLoss("--camera-json: '" + path + "' is not a camera file of `vantage render`: " + e.what()));
  }
  return s;
}

// Depth z per pixel of an unorganised camera-frame cloud (nearest point wins).
DepthImage ProjectCloud(const CloudFile& cloud, const PinholeCamera& camera) {
  DepthImage d;
  d.width_px = camera.width_px;
  d.height_px = camera.height_px;
  d.depth_m.assign(static_cast<size_t>(camera.pixel_count()), 0.0f);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Vec3 p(cloud.xyz_m[3 * i], cloud.xyz_m[3 * i + 1], cloud.xyz_m[3 * i + 2]);
    if (!p.allFinite() || p.z() <= 0) continue;
    const auto px = camera.Project(p);
    if (!px) continue;
    const int u = static_cast<int>(std::lround(px->x())), v = static_cast<int>(std::lround(px->y()));
    if (u < 0 || v < 0 || u >= camera.width_px || v >= camera.height_px) continue;
    float& z = d.depth_m[static_cast<size_t>(v) * camera.width_px + u];
    if (z == 0 || p.z() < z) z = static_cast<float>(p.z());
  }
  return d;
}

std::string Hex(const unsigned char rgb[3]) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
  return buf;
}

// Label (and colour, see LabelColour) of detection i in the picture.
unsigned DetectionLabel(int i) { return 2 + static_cast<unsigned>(i); }

// The observed depth (left) and, right, each detected model rendered at its
// pose X_CO, tinted in its colour and outlined, over the depth in grey.
RgbImage DrawDetections(const DepthImage& observed, const PinholeCamera& camera, const v1::RecognizeResponse& r,
                        const ObjectDatabase& objects) {
  const RgbImage preview = DepthPreview(observed);
  RgbImage overlay(preview.width_px, preview.height_px);
  for (size_t i = 0; i < preview.rgb.size(); i += 3) {
    const double grey = 0.3 * preview.rgb[i] + 0.59 * preview.rgb[i + 1] + 0.11 * preview.rgb[i + 2];
    overlay.rgb[i] = overlay.rgb[i + 1] = overlay.rgb[i + 2] = static_cast<unsigned char>(0.45 * grey);
  }
  Renderer renderer;
  std::map<std::string, int> mesh_of;
  auto scene = renderer.CreateScene();
  int drawn = 0;
  for (int i = 0; i < r.detections_size(); ++i) {
    const auto& d = r.detections(i);
    const ObjectModel* model = objects.Find(d.model());
    if (!model) {
      std::fprintf(stderr, "vantage: not drawing '%s': no such model here (pass the server's --models)\n",
                   d.model().c_str());
      continue;
    }
    if (!mesh_of.count(d.model())) mesh_of[d.model()] = OrFail(renderer.AddMesh(model->mesh));
    OrFail(scene->AddInstance(mesh_of[d.model()], FromProto(d.x_co()), static_cast<std::uint16_t>(DetectionLabel(i))));
    ++drawn;
  }
  if (drawn > 0) {
    scene->Commit();
    RenderOptions ro;
    ro.num_threads = 2;
    const RenderOutput out = OrFail(scene->Render(camera, Pose3::Identity(), ro));
    const int w = camera.width_px, h = camera.height_px;
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const unsigned label = out.labels.at(u, v);
        if (label == 0) continue;
        unsigned char c[3];
        LabelColour(label, c);
        bool edge = false;
        for (auto [du, dv] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
          const int uu = u + du, vv = v + dv;
          edge |= uu < 0 || vv < 0 || uu >= w || vv >= h || out.labels.at(uu, vv) != label;
        }
        unsigned char* px = overlay.at(u, v);
        const double shade = 0.45 + 0.55 * out.cos_incidence[static_cast<size_t>(v) * w + u];
        for (int k = 0; k < 3; ++k)
          px[k] = edge ? static_cast<unsigned char>(127 + c[k] / 2) : static_cast<unsigned char>(std::min(255.0, 0.4 * px[k] + 0.6 * shade * c[k]));
      }
  }
  return TileImages({preview, overlay}, 2);
}

void PrintPose(const char* name, const v1::Pose& p) {
  const auto& t = p.translation_m();
  const auto& q = p.rotation();
  std::printf("      %s (%s -> %s): p = (%+.4f, %+.4f, %+.4f) m, q_wxyz = (%+.4f, %+.4f, %+.4f, %+.4f)\n", name,
              p.parent_frame().c_str(), p.child_frame().c_str(), t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z());
}

void PrintResponse(const v1::RecognizeResponse& r) {
  const auto& t = r.times();
  std::printf("%d detection(s); table %s; database %s\n", r.detections_size(), r.table_found() ? "found" : "NOT found",
              r.database_id().c_str());
  std::printf("server time %.1f ms (segmentation %.1f, features %.1f, vp_tree %.1f, grouping %.1f, icp %.1f, "
              "verification %.1f, queue %.1f)\n",
              t.total_ms(), t.segmentation_ms(), t.features_ms(), t.vp_tree_ms(), t.grouping_ms(), t.icp_ms(),
              t.verification_ms(), t.queue_ms());
  for (int i = 0; i < r.detections_size(); ++i) {
    const auto& d = r.detections(i);
    unsigned char c[3];
    LabelColour(DetectionLabel(i), c);
    std::printf("  [%d] %-14s score %.0f px  support %.2f  vp-tree %.3f  cluster %d  view %d  icp rmse %.1f mm  (drawn %s)\n",
                i, d.model().c_str(), d.score(), d.support_fraction(), d.vp_tree_score(), d.cluster(), d.view_index(),
                d.icp_rmse_m() * 1000, Hex(c).c_str());
    PrintPose("X_CO", d.x_co());
    if (d.has_x_wo()) PrintPose("X_WO", d.x_wo());
    // A model trained from a mesh file: the pose of the file's own frame too.
    const auto& a = d.x_co().translation_m();
    const auto& b = d.x_cm().translation_m();
    if (std::abs(a.x() - b.x()) + std::abs(a.y() - b.y()) + std::abs(a.z() - b.z()) > 1e-9) {
      PrintPose("X_CM", d.x_cm());
      if (d.has_x_wm()) PrintPose("X_WM", d.x_wm());
    }
  }
  for (const auto& c : r.clusters()) {
    std::printf("  cluster %d: %d points, %d features, centroid (%+.3f, %+.3f, %+.3f) m:", c.cluster(), c.num_points(),
                c.num_features(), c.centroid_c_m().x(), c.centroid_c_m().y(), c.centroid_c_m().z());
    for (const auto& m : c.ranking()) std::printf(" %s/%d %.3f", m.model().c_str(), m.view_index(), m.score());
    std::printf("\n");
  }
}

void WriteJson(const google::protobuf::Message& m, const std::string& path) {
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = true;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  std::string s;
  if (!google::protobuf::util::MessageToJsonString(m, &s, o).ok()) Fail(Internal("cannot convert the response to JSON"));
  std::ofstream f(path);
  if (!(f << s << "\n")) Fail(NotFound("--json: cannot write '" + path + "'"));
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

void AddRecognitionCommands(CLI::App& app) {
  // --- recognize
  struct RecognizeArgs {
    std::string server = "127.0.0.1:50051";
    std::string file, camera_json, out_png, json_out, models_dir;
    double scale = 1.0;
    PinholeCamera flags_camera;
    CLI::Option *fx = nullptr, *fy = nullptr, *cx = nullptr, *cy = nullptr;
    double timeout_s = 60, wait_s = 0;
    std::vector<std::string> only;
    std::string bop_csv;
    int bop_scene_id = 0, bop_image_id = 0;
  };
  auto a = std::make_shared<RecognizeArgs>();
  auto* r = app.add_subcommand("recognize",
                               "Send a depth PNG (16-bit, millimetres) or a .pcd/.ply cloud (camera frame, metres) to a "
                               "recognition server; print the detections, draw them with --out");
  r->add_option("--server", a->server, "Server address HOST:PORT")->capture_default_str();
  r->add_option("FILE", a->file, "Depth PNG (uint16 mm, 0 = no return), or a .pcd / .ply cloud")->required();
  a->fx = r->add_option("--fx", a->flags_camera.fx_px, "Focal length x, pixels (default: Asus Xtion, scaled to the image)");
  a->fy = r->add_option("--fy", a->flags_camera.fy_px, "Focal length y, pixels");
  a->cx = r->add_option("--cx", a->flags_camera.cx_px, "Principal point x, pixels");
  a->cy = r->add_option("--cy", a->flags_camera.cy_px, "Principal point y, pixels");
  r->add_option("--camera-json", a->camera_json,
                "Camera file of `vantage render` (intrinsics and X_WC; the flags above override it)");
  r->add_option("--out", a->out_png, "Write a PNG: the depth, and the detections drawn over it");
  r->add_option("--json", a->json_out, "Write the response as JSON (proto field names)");
  r->add_option("--models", a->models_dir, "Mesh directory for drawing (default: the built-in models)");
  r->add_option("--scale", a->scale, "Scale of the mesh files")->capture_default_str();
  r->add_option("--only", a->only, "Report only these models (the request's model_filter)");
  r->add_option("--bop-csv", a->bop_csv,
                "Append the detections to this CSV in the BOP challenge's result format (poses X_CM, mm)");
  r->add_option("--bop-scene-id", a->bop_scene_id, "scene_id of the --bop-csv rows")->capture_default_str();
  r->add_option("--bop-image-id", a->bop_image_id, "im_id of the --bop-csv rows")->capture_default_str();
  r->add_option("--timeout-s", a->timeout_s, "Deadline of the call, seconds (0 = none)")->capture_default_str();
  r->add_option("--wait-s", a->wait_s, "First wait this long for the server to report SERVING (0 = do not wait)")
      ->capture_default_str();
  r->callback([a] {
    // The camera: the Xtion at the input's size, then --camera-json, then the flags.
    std::optional<CameraSetup> json;
    if (!a->camera_json.empty()) json = ReadCameraJson(a->camera_json);
    auto camera_for = [&](int width, int height) {
      PinholeCamera c = json ? json->camera : PinholeCamera::AsusXtion().Scaled(width, height);
      if (a->fx->count()) c.fx_px = a->flags_camera.fx_px;
      if (a->fy->count()) c.fy_px = a->flags_camera.fy_px;
      if (a->cx->count()) c.cx_px = a->flags_camera.cx_px;
      if (a->cy->count()) c.cy_px = a->flags_camera.cy_px;
      OrFail(c.Validate());
      return c;
    };

    v1::RecognizeRequest request;
    DepthImage depth;  // for the picture
    PinholeCamera camera;
    if (EndsWith(a->file, ".png")) {
      depth = OrFail(ReadDepthPng(a->file));
      camera = camera_for(depth.width_px, depth.height_px);
      if (camera.width_px != depth.width_px || camera.height_px != depth.height_px)
        Fail(InvalidArgument("--camera-json is " + std::to_string(camera.width_px) + "x" +
                             std::to_string(camera.height_px) + " but '" + a->file + "' is " +
                             std::to_string(depth.width_px) + "x" + std::to_string(depth.height_px)));
      std::vector<std::uint16_t> mm(depth.depth_m.size());
      for (size_t i = 0; i < mm.size(); ++i)
        mm[i] = static_cast<std::uint16_t>(std::lround(std::clamp(depth.depth_m[i] * 1000.0, 0.0, 65535.0)));
      *request.mutable_depth_image() = client::MakeDepthImageMm(mm, ToProto(camera));
    } else {
      const CloudFile cloud = OrFail(ReadCloudFile(a->file));
      if (cloud.organised()) {
        camera = camera_for(static_cast<int>(cloud.width), static_cast<int>(cloud.height));
        *request.mutable_cloud() = client::MakePointCloud(cloud.xyz_m, cloud.width, cloud.height, "camera");
        *request.mutable_cloud_intrinsics() = ToProto(camera);
        depth.width_px = static_cast<int>(cloud.width);
        depth.height_px = static_cast<int>(cloud.height);
        depth.depth_m.resize(cloud.size());
        for (size_t i = 0; i < cloud.size(); ++i) {
          const float z = cloud.xyz_m[3 * i + 2];
          depth.depth_m[i] = std::isfinite(z) && z > 0 ? z : 0.0f;
        }
      } else {
        // An unorganised cloud: projected into the camera to make a depth image.
        camera = camera_for(640, 480);
        depth = ProjectCloud(cloud, camera);
        v1::DepthImage* d = request.mutable_depth_image();
        *d->mutable_intrinsics() = ToProto(camera);
        d->set_depth_m_f32(std::string(reinterpret_cast<const char*>(depth.depth_m.data()), depth.depth_m.size() * 4));
      }
    }
    if (json && json->X_WC) {
      if (request.has_depth_image()) *request.mutable_depth_image()->mutable_x_wc() = *json->X_WC;
      else *request.mutable_cloud()->mutable_x_wc() = *json->X_WC;
    }
    for (const auto& m : a->only) request.add_model_filter(m);

    auto client = ConnectAndWait(a->server, a->wait_s);
    v1::RecognizeResponse response;
    const auto t0 = std::chrono::steady_clock::now();
    grpc::Status st = client->Recognize(request, &response, Ms(a->timeout_s));
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!st.ok()) FailGrpc("Recognize on " + a->server, st);
    std::printf("%s: %dx%d, %.1f ms round trip\n", a->file.c_str(), camera.width_px, camera.height_px, ms);
    PrintResponse(response);
    if (!a->json_out.empty()) {
      WriteJson(response, a->json_out);
      std::printf("wrote %s\n", a->json_out.c_str());
    }
    if (!a->bop_csv.empty()) {
      v1::ListModelsResponse models;
      if (grpc::Status ls = client->ListModels(&models, Ms(a->timeout_s)); !ls.ok()) FailGrpc("ListModels on " + a->server, ls);
      std::vector<std::string> names;
      for (const auto& m : models.models()) names.push_back(m.name());
      OrFail(AppendBopCsv(a->bop_csv, a->bop_scene_id, a->bop_image_id, response, names, ms / 1000.0));
      std::printf("appended %d row(s) to %s (scene %d, image %d)\n", response.detections_size(), a->bop_csv.c_str(),
                  a->bop_scene_id, a->bop_image_id);
    }
    if (!a->out_png.empty()) {
      ObjectDatabase storage;
      const ObjectDatabase& objects = SelectDatabase(a->models_dir, a->scale, storage);
      OrFail(WriteRgbPng(DrawDetections(depth, camera, response, objects), a->out_png));
      std::printf("wrote %s (left: depth; right: detections in their colours over the depth)\n", a->out_png.c_str());
    }
  });

  // --- models
  struct ModelsArgs {
    std::string server = "127.0.0.1:50051";
    double wait_s = 0, timeout_s = 10;
  };
  auto ma = std::make_shared<ModelsArgs>();
  auto* m = app.add_subcommand("models", "List the models a recognition server knows (ListModels)");
  m->add_option("--server", ma->server, "Server address HOST:PORT")->capture_default_str();
  m->add_option("--wait-s", ma->wait_s, "First wait this long for the server to report SERVING")->capture_default_str();
  m->add_option("--timeout-s", ma->timeout_s, "Deadline of the call, seconds")->capture_default_str();
  m->callback([ma] {
    auto client = ConnectAndWait(ma->server, ma->wait_s);
    v1::ListModelsResponse r;
    if (grpc::Status st = client->ListModels(&r, Ms(ma->timeout_s)); !st.ok()) FailGrpc("ListModels on " + ma->server, st);
    std::printf("%d models, %u templates (%u viewpoints each at %.2f m, %s descriptors); database %s\n", r.models_size(),
                r.num_templates(), r.viewpoints_per_model(), r.view_sphere_radius_m(), r.descriptor_kind().c_str(),
                r.database_id().c_str());
    for (const auto& i : r.models()) {
      std::printf("%-14s %.3f x %.3f x %.3f m  %6.3f kg  %6u triangles%s  %s\n", i.name().c_str(), i.size_m().x(),
                  i.size_m().y(), i.size_m().z(), i.mass_kg(), i.triangle_count(),
                  i.symmetric_about_z() ? "  symmetric" : "", i.description().c_str());
      if (i.symmetry().description() != "none" && !i.symmetry().description().empty())
        std::printf("%-14s symmetry: %s\n", "", i.symmetry().description().c_str());
      const auto& t = i.x_mo().translation_m();
      if (t.x() != 0 || t.y() != 0 || t.z() != 0)
        std::printf("%-14s object frame at (%+.4f, %+.4f, %+.4f) m in the file's frame\n", "", t.x(), t.y(), t.z());
    }
  });

  // --- train
  struct TrainArgs {
    std::string models_dir, out, descriptor = "shot";
    double scale = 1.0;
    int viewpoints = 48;
    int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  };
  auto ta = std::make_shared<TrainArgs>();
  auto* t = app.add_subcommand("train", "Build a recognition database (templates, features, VP-Tree) from meshes, for "
                                        "vantage-recognition --database");
  t->add_option("--models", ta->models_dir, "Directory of mesh files (default: the built-in database)");
  t->add_option("--scale", ta->scale, "Scale of the mesh files (0.001 for millimetres)")->capture_default_str();
  t->add_option("--out", ta->out, "Output database file")->required();
  t->add_option("--viewpoints", ta->viewpoints, "Training viewpoints per model")->capture_default_str();
  t->add_option("--descriptor", ta->descriptor, "Local descriptor: shot or fpfh")->capture_default_str();
  t->add_option("--threads", ta->threads, "Worker threads")->capture_default_str();
  t->callback([ta] {
    ObjectDatabase storage;
    const ObjectDatabase& objects = SelectDatabase(ta->models_dir, ta->scale, storage);
    RecognitionDatabaseOptions o;
    o.templates.num_viewpoints = ta->viewpoints;
    o.templates.num_threads = ta->threads;
    o.num_threads = ta->threads;
    o.features.kind = OrFail(ParseDescriptorKind(ta->descriptor));
    OrFail(o.Validate());
    std::printf("training %d models x %d viewpoints (%s, %d threads)\n", objects.size(), ta->viewpoints,
                ta->descriptor.c_str(), ta->threads);
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    int last = -1;
    const RecognitionDatabase db = OrFail(RecognitionDatabase::Build(objects, o, [&](int done, int total) {
      const int pct = total > 0 ? 100 * done / total : 100;
      if (pct / 5 == last / 5) return;
      last = pct;
      std::printf("  %3d%% (%d/%d steps, %.1f s)\n", pct, done, total,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      std::fflush(stdout);
    }));
    const auto parent = std::filesystem::path(ta->out).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    OrFail(db.Save(ta->out));
    std::printf("wrote %s: %zu models, %zu templates, VP-Tree of %d nodes (%.1f s)\n", ta->out.c_str(),
                db.models().size(), db.templates().size(), db.tree().num_nodes(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  });
}

}  // namespace vantage::cli
