// vantage active-demo: a simulated robot with a depth camera in a generated
// cluttered scene, driven entirely over gRPC: the recognition server lists
// its models (the scene is made of them), the session server holds the
// beliefs and chooses the views (Observe → NextBestView until DONE). The
// robot itself — scene generation, depth rendering with sensor noise — is
// core/sim and core/render, as in every demo.
//
// Each step prints what was seen and decided and writes DIR/step_NNN.png:
// left, the camera's view (depth in grey) with the object under evaluation
// tinted; right, that object's belief as a bar chart over the hypotheses.
// At the end the decisions are compared with the scene's ground truth.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <set>

#include "client/commands.h"
#include "client/proto_convert.h"
#include "client/active_demo_world.h"
#include "client/recognition_client.h"
#include "client/session_client.h"
#include "core/common/random.h"
#include "core/render/draw.h"
#include "core/render/image_io.h"
#include "core/sim/scene_generator.h"
#include "core/sim/scene_renderer.h"

namespace vantage::cli {
namespace {

using client::Timeout;

constexpr double kPi = std::numbers::pi;
constexpr Rgb kHighlight{255, 120, 0};

// The scene object nearest (on the table) to a centroid, within 12 cm; −1 if none.
int NearestSceneObject(const Scene& scene, const Vec3& centroid_W) {
  int best = -1;
  double best_d = 0.12;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const double d = (scene.objects[i].X_WO.translation().head<2>() - centroid_W.head<2>()).norm();
    if (d < best_d) best_d = d, best = static_cast<int>(i);
  }
  return best;
}

// The label of the scene object at a centroid in a rendered view: the most
// common object label in a window around the centroid's pixel, else the
// nearest scene object's label.
std::uint16_t LabelAt(const LabelImage& labels, const PinholeCamera& camera, const Pose3& X_WC, const Scene& scene,
                      const Vec3& centroid_W) {
  const Vec3 p_C = X_WC.inverse() * centroid_W;
  if (const auto uv = camera.Project(p_C); uv && p_C.z() > 0) {
    std::map<std::uint16_t, int> votes;
    const int u0 = static_cast<int>(std::lround(uv->x())), v0 = static_cast<int>(std::lround(uv->y()));
    constexpr int r = 12;
    for (int v = v0 - r; v <= v0 + r; ++v)
      for (int u = u0 - r; u <= u0 + r; ++u)
        if (u >= 0 && v >= 0 && u < labels.width_px && v < labels.height_px && labels.at(u, v) > Scene::kTableLabel)
          ++votes[labels.at(u, v)];
    if (!votes.empty())
      return std::max_element(votes.begin(), votes.end(), [](auto& a, auto& b) { return a.second < b.second; })->first;
  }
  const int i = NearestSceneObject(scene, centroid_W);
  return i < 0 ? 0 : Scene::LabelOfObject(i);
}

// The hypothesis the scene's truth corresponds to, by class and nearest yaw.
std::string TruthHypothesis(const SceneObject& o, const v1::CreateSessionResponse& session) {
  std::string best = "not-of-interest";
  double best_d = 1e9;
  for (const auto& h : session.hypotheses()) {
    if (!h.of_interest() || h.model() != o.model) continue;
    const double d = std::abs(WrapAngle(Yaw(o.X_WO) - h.yaw_rad()));
    if (d < best_d) best_d = d, best = h.name();
  }
  return best;
}

// The depth in grey, the object under evaluation tinted, a caption on top.
RgbImage CameraPicture(const RenderOutput& view, std::uint16_t label, const std::string& caption) {
  RgbImage img = DepthPreview(view.depth);
  for (size_t i = 0; i < img.rgb.size(); i += 3) {
    const double grey = 0.3 * img.rgb[i] + 0.59 * img.rgb[i + 1] + 0.11 * img.rgb[i + 2];
    img.rgb[i] = img.rgb[i + 1] = img.rgb[i + 2] = static_cast<unsigned char>(40 + 0.7 * grey);
  }
  if (label > 0) OrFail(BlendMask(img, view.labels, label, kHighlight, 0.65));
  FillRect(img, 0, 0, img.width_px, 2 * kLineHeightPx + 6, kBlack);
  DrawText(img, 4, 4, caption, kWhite, 2);
  return img;
}

struct ActiveDemoArgs {
  std::string recognition = "127.0.0.1:50051";
  std::string session = "127.0.0.1:50052";
  std::uint64_t seed = 0;
  std::string out = "vantage-active-demo";
  std::string cls = "handlebottle";
  int yaw_bins = 6;
  std::string policy = "non-myopic";
  int objects = 3;
  int occluders = 1;
  int max_steps = 60;
  int max_measurements = 10;
  std::string noise = "structured-light";
  std::string models_dir;
  double scale = 1.0;
  double wait_s = 600;
  double timeout_s = 300;
};

void RunActiveDemo(const ActiveDemoArgs& a) {
  v1::ViewPolicy policy;
  if (!client::ParseViewPolicy(a.policy, &policy))
    Fail(InvalidArgument("--policy: unknown policy '" + a.policy + "' (static, random, greedy-mi, non-myopic)"));
  if (a.yaw_bins < 1) Fail(InvalidArgument("--yaw-bins must be >= 1"));
  if (a.max_steps < 1) Fail(InvalidArgument("--max-steps must be >= 1"));
  const NoiseKind noise_kind = OrFail(ParseNoiseKind(a.noise));
  ObjectDatabase storage;
  const ObjectDatabase& objects = SelectDatabase(a.models_dir, a.scale, storage);

  // 1. Both servers, and the models they know.
  auto [recognition, sessions] = ConnectServers(a.recognition, a.session, a.wait_s);
  v1::ListModelsResponse models;
  if (auto st = recognition->ListModels(&models, Ms(30)); !st.ok()) FailGrpc("ListModels on " + a.recognition, st);
  std::vector<std::string> clutter;
  bool class_known = false;
  for (const auto& m : models.models()) {
    if (m.name() == a.cls)
      class_known = true;
    else if (objects.Find(m.name()))
      clutter.push_back(m.name());
  }
  if (!class_known) Fail(NotFound("--class: the recognition server has no model '" + a.cls + "'"));
  if (!objects.Find(a.cls))
    Fail(NotFound("--class: no mesh of '" + a.cls + "' here to simulate (pass the servers' --models)"));
  std::printf("recognition server %s: %d models, database %s\n", a.recognition.c_str(), models.models_size(),
              models.database_id().c_str());

  // 2. The world: the object of interest in the middle at one of the yaw
  //    bins, occluders towards the first camera, clutter around.
  client::ActiveDemoWorldOptions wo;
  wo.seed = a.seed;
  wo.cls = a.cls;
  wo.yaw_bins = a.yaw_bins;
  wo.objects = a.objects;
  wo.occluders = a.occluders;
  wo.clutter = clutter;
  const client::ActiveDemoWorld world = OrFail(client::MakeActiveDemoWorld(objects, wo));
  NoiseOptions noise = world.noise;
  noise.kind = noise_kind;
  const Scene& scene = world.scene;
  std::printf("scene (seed %llu): %zu objects\n", static_cast<unsigned long long>(a.seed), scene.objects.size());
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& o = scene.objects[i];
    const Vec3 p = o.X_WO.translation();
    std::printf("  [%zu] %-13s %-8s at (%+.3f, %+.3f) m, yaw %4.0f deg\n", i, o.model.c_str(), ObjectRoleName(o.role),
                p.x(), p.y(), Yaw(o.X_WO) * 180 / kPi);
  }
  auto renderer = OrFail(SceneRenderer::Create(scene, objects));
  const PinholeCamera camera = PinholeCamera::AsusXtion();
  const v1::CameraIntrinsics intrinsics =
      client::MakeIntrinsics(camera.width_px, camera.height_px, camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);

  // 3. The session.
  v1::CreateSessionResponse created;
  std::printf("creating a %s session for %s with %d yaw bins (a non-myopic policy is solved on first use)...\n",
              a.policy.c_str(), a.cls.c_str(), a.yaw_bins);
  std::fflush(stdout);
  v1::CreateSessionRequest request =
      client::MakeActiveSessionRequest(a.cls, static_cast<std::uint32_t>(a.yaw_bins), policy, a.seed);
  request.set_max_measurements_per_object(static_cast<std::uint32_t>(std::max(0, a.max_measurements)));
  if (auto st = sessions->CreateSession(request, &created, Ms(a.timeout_s)); !st.ok())
    FailGrpc("CreateSession on " + a.session, st);
  const std::string& id = created.session_id();
  std::printf("session %s: %d hypotheses, %u planning views%s\n", id.c_str(), created.hypotheses_size(),
              created.planning_views(),
              created.has_solve() ? (", policy " + created.solve().source() +
                                     (created.solve().source() == "solved" || created.solve().source() == "memory"
                                          ? " (solved in " + Fixed(created.solve().solve_seconds(), 1) + " s, " +
                                                std::to_string(created.solve().solve_backups()) + " backups)"
                                          : std::string()))
                                        .c_str()
                                  : "");
  // Bar labels: "yaw=60" for the one class of interest, "none" for "not of interest".
  std::vector<std::string> names;
  for (const auto& h : created.hypotheses()) {
    std::string n = h.name();
    if (!h.of_interest())
      n = "none";
    else if (n.rfind(a.cls + "@", 0) == 0)
      n = n.substr(a.cls.size() + 1);
    names.push_back(n);
  }

  // 4. The loop: observe, ask, move.
  std::filesystem::create_directories(a.out);
  Pose3 X_WC = world.X_WC0;
  bool done = false;
  int step = 0;
  for (; step < a.max_steps && !done; ++step) {
    RenderOptions ro;
    ro.num_threads = 2;
    const RenderOutput view = OrFail(renderer->Render(camera, X_WC, ro, noise, world.NoiseSeed(step)));
    v1::ObserveResponse observed;
    if (auto st =
            sessions->ObserveDepthMm(id, DepthMm(view.depth), intrinsics, ToProto(X_WC, "camera"), &observed, Ms(a.timeout_s));
        !st.ok())
      FailGrpc("Observe", st);
    const Vec3 eye = X_WC.translation();
    std::printf("step %2d: camera at (%+.2f, %+.2f, %+.2f) m: %d clusters, %d objects updated (%.0f ms)\n", step,
                eye.x(), eye.y(), eye.z(), observed.clusters_size(), observed.objects_size(), observed.total_ms());
    for (const auto& c : observed.clusters()) {
      const Vec3 p = FromProto(c.centroid_w_m());
      std::printf("         cluster at (%+.3f, %+.3f, %+.3f) m, %d points, %d features, occlusion %s: %s\n", p.x(),
                  p.y(), p.z(), c.num_points(), c.num_features(), c.occlusion().c_str(),
                  c.detected() ? (c.top_model() + "/" + std::to_string(c.top_view_index())).c_str() : "no detection");
    }
    for (const auto& o : observed.objects()) {
      int best = 0;
      for (int h = 1; h < o.hypotheses_size(); ++h)
        if (o.hypotheses(h).probability() > o.hypotheses(best).probability()) best = h;
      std::printf("         object #%d (%d measurements): most likely %s (p = %.2f)\n", o.object_id(), o.measurements(),
                  o.hypotheses(best).name().c_str(), o.hypotheses(best).probability());
    }
    if (observed.unseen_object_id() > 0)
      std::printf("         object #%d not seen from here: counted as fully occluded\n", observed.unseen_object_id());
    v1::NextBestViewResponse next;
    if (auto st = sessions->NextBestView(id, &next, Ms(30)); !st.ok()) FailGrpc("NextBestView", st);
    for (const auto& d : next.decisions())
      std::printf("         decision: object #%d is %s (p = %.2f)\n", d.object_id(), d.hypothesis().c_str(),
                  d.probability());
    int shown = next.kind() == v1::NextBestViewResponse::MOVE ? next.object_id() : 0;
    if (shown == 0 && next.decisions_size() > 0) shown = next.decisions(next.decisions_size() - 1).object_id();
    std::string caption = "step " + std::to_string(step);
    switch (next.kind()) {
      case v1::NextBestViewResponse::MOVE:
        std::printf("         next: look at object #%d from planning view %d\n", next.object_id(), next.view_index());
        caption += ": object #" + std::to_string(next.object_id()) + ", next view " + std::to_string(next.view_index());
        break;
      case v1::NextBestViewResponse::EXPLORE:
        std::printf("         next: explore the rest of the table\n");
        caption += ": explore";
        break;
      default:
        std::printf("         next: DONE\n");
        caption += ": done";
        done = true;
    }

    // The picture of this step.
    std::vector<RgbImage> panels;
    std::uint16_t label = 0;
    RgbImage chart;
    if (shown > 0) {
      v1::GetBeliefResponse belief;
      if (auto st = sessions->GetBelief(id, &belief, shown, Ms(30)); !st.ok()) FailGrpc("GetBelief", st);
      const v1::ObjectBelief& o = belief.objects(0);
      label = LabelAt(view.labels, camera, X_WC, scene, FromProto(o.centroid_w_m()));
      std::vector<double> p;
      for (const auto& h : o.hypotheses()) p.push_back(h.probability());
      const int best = static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
      std::string title = "object #" + std::to_string(shown) + ": P(" + a.cls + " at yaw, or none)";
      if (o.decided()) title += ": decided " + o.decision().hypothesis();
      chart = BarChart(names, p, best, 720, camera.height_px, title);
    } else {
      chart = BarChart(names, std::vector<double>(names.size(), 0.0), -1, 720, camera.height_px, "no object");
    }
    panels.push_back(CameraPicture(view, label, caption));
    panels.push_back(std::move(chart));
    char file[64];
    std::snprintf(file, sizeof file, "/step_%03d.png", step);
    OrFail(WriteRgbPng(HStack(panels, 8), a.out + file));
    if (!done) X_WC = FromProto(next.x_wc());
  }
  std::printf("%s after %d steps; pictures in %s/step_*.png\n", done ? "DONE" : "stopped (--max-steps)", step,
              a.out.c_str());

  // 5. Decisions against the ground truth.
  v1::GetBeliefResponse final_belief;
  if (auto st = sessions->GetBelief(id, &final_belief, 0, Ms(30)); !st.ok()) FailGrpc("GetBelief", st);
  int decided = 0, correct = 0;
  std::set<int> matched;
  std::printf("decisions vs ground truth:\n");
  for (const auto& o : final_belief.objects()) {
    const int si = NearestSceneObject(scene, FromProto(o.centroid_w_m()));
    const std::string truth = si < 0 ? "(no scene object here)" : TruthHypothesis(scene.objects[si], created);
    const std::string what = si < 0 ? "?" : scene.objects[si].model;
    if (si >= 0) matched.insert(si);
    if (o.decided()) {
      ++decided;
      const bool ok = o.decision().hypothesis() == truth;
      correct += ok;
      std::printf("  object #%d (%s): decided %s (p = %.2f), truth %s: %s\n", o.object_id(), what.c_str(),
                  o.decision().hypothesis().c_str(), o.decision().probability(), truth.c_str(),
                  ok ? "correct" : "WRONG");
    } else {
      std::printf("  object #%d (%s): undecided after %d measurements, truth %s\n", o.object_id(), what.c_str(),
                  o.measurements(), truth.c_str());
    }
  }
  const int target = scene.TargetIndex();
  if (target >= 0 && !matched.count(target))
    std::printf("  the %s (the object of interest) was never seen\n", a.cls.c_str());
  std::printf("final: %d of %d objects decided, %d correct\n", decided, final_belief.objects_size(), correct);
  if (auto st = sessions->CloseSession(id, Ms(30)); !st.ok()) FailGrpc("CloseSession", st);
}

}  // namespace

void AddActiveCommands(CLI::App& app) {
  auto a = std::make_shared<ActiveDemoArgs>();
  auto* c = app.add_subcommand(
      "active-demo",
      "A simulated robot recognises the objects of a generated cluttered scene by moving its depth camera, driven "
      "over gRPC by a session server (Observe / NextBestView) and a recognition server; writes a picture per step");
  c->add_option("--recognition", a->recognition, "Recognition server HOST:PORT")->capture_default_str();
  c->add_option("--session", a->session, "Session server HOST:PORT")->capture_default_str();
  c->add_option("--seed", a->seed, "Seed of the scene, the first camera and the sensor noise")->capture_default_str();
  c->add_option("--out", a->out, "Output directory for step_NNN.png")->capture_default_str();
  c->add_option("--class", a->cls, "The class of interest (a model of the servers' database)")->capture_default_str();
  c->add_option("--yaw-bins", a->yaw_bins, "Yaw hypotheses of the class of interest")->capture_default_str();
  c->add_option("--policy", a->policy, "View policy: static, random, greedy-mi or non-myopic")->capture_default_str();
  c->add_option("--objects", a->objects, "Clutter objects around the object of interest")->capture_default_str();
  c->add_option("--occluders", a->occluders, "Objects between the object of interest and the first camera")
      ->capture_default_str();
  c->add_option("--max-steps", a->max_steps, "Stop after this many observations")->capture_default_str();
  c->add_option("--max-measurements", a->max_measurements,
                "The session decides an object after this many measurements (0 = one per planning view)")
      ->capture_default_str();
  c->add_option("--noise", a->noise, "Sensor noise: none, gaussian, structured-light or kinect")->capture_default_str();
  c->add_option("--models", a->models_dir, "Mesh directory of the simulated world (the servers' --models)");
  c->add_option("--scale", a->scale, "Scale of the mesh files")->capture_default_str();
  c->add_option("--wait-s", a->wait_s, "First wait this long for both servers to report SERVING (0 = do not wait)")
      ->capture_default_str();
  c->add_option("--timeout-s", a->timeout_s, "Deadline of CreateSession and Observe, seconds")->capture_default_str();
  c->callback([a] { RunActiveDemo(*a); });
}

}  // namespace vantage::cli
