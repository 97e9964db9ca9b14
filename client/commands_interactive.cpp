// vantage interactive-demo: interactive recognition (dissertation sec. 6.4)
// driven entirely over gRPC. The impact wrench stands hidden in clutter on a
// generated table (client/active_demo_world.h, the world of bench/interactive);
// the session server holds the particle belief over its pose and chooses the
// pushes (Observe → NextBestPush → the robot pushes → Observe ...). The robot
// is a ground-truth Bullet world (core/interactive/rollout_world.h, colliding
// the real shapes) that executes each push on the true scene, and the fixed
// depth camera renders the next view with sensor noise (core/sim).
//
// Each step prints the push the server chose and the belief after the view,
// with its error against the truth, and writes DIR/step_NNN.png: left, the
// camera's depth view (grey) with the heaviest particles, the belief's mean,
// the true pose and the chosen push drawn in; right, the same from above.
// At the end DIR/pose_error.png plots the position and orientation error of
// the belief's mean per push, and DIR/steps.json holds every number.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>

#include "client/active_demo_world.h"
#include "client/commands.h"
#include "client/proto_convert.h"
#include "client/recognition_client.h"
#include "client/session_client.h"
#include "core/interactive/interactive_session.h"
#include "core/interactive/rollout_world.h"
#include "core/render/draw.h"
#include "core/render/image_io.h"
#include "core/sim/scene_renderer.h"

namespace vantage::cli {
namespace {

using client::Timeout;
using nlohmann::json;

constexpr double kPi = std::numbers::pi;
constexpr double kDegPerRad = 180.0 / kPi;
constexpr double kCmPerM = 100.0;
constexpr const char* kTargetModel = "impactwrench";  // the object the demo looks for (Fig. 6.10)
constexpr const char* kWorldFrame = "world";
constexpr int kRenderThreads = 2;
constexpr double kShortCallTimeoutS = 30;  // ListModels, GetBelief, CloseSession

// Pictures.
constexpr double kArrowLengthM = 0.10;  // the drawn push: contact_W → contact_W + 0.1 m · direction_W
constexpr int kArrowHeadPx = 14;
constexpr double kArrowHeadHalfAngleRad = 25 * kPi / 180;
constexpr int kArrowThicknessPx = 3;
constexpr int kSampleMarkerPx = 7;            // a particle's projected box centre: a square this wide
constexpr int kTruthCrossPx = 9;              // half-size of the truth's X
constexpr double kMinSampleBrightness = 0.3;  // the lightest particle; the heaviest is 1
constexpr double kTargetTintAlpha = 0.45;     // the visible part of the true target
constexpr int kTopViewSizePx = 480;           // the top view is square, as tall as the camera picture
constexpr int kTopViewMarginPx = 30;          // room for the caption and the footer
constexpr int kCameraMarkerRoomPx = 30;       // room beside the table for the camera's arrow
constexpr int kCameraArrowGapPx = 6;          // between the table edge and the camera's arrow
constexpr int kCameraArrowPx = 26;
constexpr int kCameraLabelOffsetPx = 10;  // "camera" beyond the arrow's tail
constexpr Rgb kTruthColour{60, 230, 60};
constexpr Rgb kMeanColour{255, 215, 0};
constexpr Rgb kSampleColour{0, 210, 255};
constexpr Rgb kPushColour{255, 50, 40};
constexpr Rgb kCaptionColour = kWhite;
constexpr Rgb kTableColour{215, 205, 185};
constexpr Rgb kOtherObjectColour{110, 110, 110};
constexpr Rgb kTopBackground{40, 40, 40};
constexpr int kChartWidthPx = 720;
constexpr int kChartHeightPx = 270;
constexpr Rgb kPositionLineColour{70, 130, 180};
constexpr Rgb kOrientationLineColour{230, 85, 13};
constexpr Rgb kAxisColour{60, 60, 60};
constexpr Rgb kGridColour{225, 225, 225};

// --- Proto conversions -------------------------------------------------------

PushAction PushFromProto(const v1::Push& p) {
  PushAction a;
  a.contact_W = FromProto(p.contact_w_m());
  a.direction_W = FromProto(p.direction_w());
  a.force_n = p.force_n();
  a.duration_s = p.duration_s();
  return a;
}

// The scene model a client knows: every object but the target, and the table.
v1::SceneModel SceneModelOf(const Scene& scene, int target) {
  v1::SceneModel m;
  for (size_t i = 0; i < scene.objects.size(); ++i) {
    if (static_cast<int>(i) == target) continue;
    v1::SceneModelObject* o = m.add_objects();
    o->set_model(scene.objects[i].model);
    *o->mutable_x_wo() = ToProto(scene.objects[i].X_WO, "object/" + scene.objects[i].model);
  }
  m.set_table_length_m(scene.table.length_m);
  m.set_table_width_m(scene.table.width_m);
  return m;
}

// "information-gain" -> PUSH_POLICY_INFORMATION_GAIN, by the enum's own names.
std::optional<v1::PushPolicy> ParsePolicy(const std::string& name) {
  std::string proto_name = "PUSH_POLICY_";
  for (char c : name) proto_name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  v1::PushPolicy p;
  if (name.empty() || !v1::PushPolicy_Parse(proto_name, &p) || p == v1::PUSH_POLICY_UNSPECIFIED) return std::nullopt;
  return p;
}

json JsonOf(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// --- The ground truth --------------------------------------------------------

// The scene after `push` on the truth: a fresh Bullet world of the current
// scene (every rollout starts from the world as built), colliding the real
// shapes rather than single convex hulls, with the session's pusher.
Result<Scene> ExecutePush(const Scene& truth, int target, const ObjectDatabase& objects, const PushAction& push,
                          const v1::PusherSettings& pusher) {
  RolloutOptions options;
  options.physics.single_hull = false;
  if (pusher.diameter_m() > 0) options.pusher.diameter_m = pusher.diameter_m();
  if (pusher.mass_kg() > 0) options.pusher.mass_kg = pusher.mass_kg();
  VANTAGE_ASSIGN_OR_RETURN(auto world, RolloutWorld::Create(truth, target, objects, options));
  VANTAGE_ASSIGN_OR_RETURN(const RolloutResult r, world->Run(truth.objects[target].X_WO, push));
  Scene after = truth;
  for (size_t i = 0; i < after.objects.size(); ++i) after.objects[i].X_WO = r.X_WO_objects_after[i];
  return after;
}

struct PoseError {
  double position_m = 0;
  double orientation_rad = 0;  // the dissertation's quaternion metric (sec. 5.7.2)
};

PoseError ErrorOf(const Pose3& X_WO_estimate, const Pose3& X_WO_true) {
  return {(X_WO_estimate.translation() - X_WO_true.translation()).norm(),
          OrientationDistance(Quat(X_WO_estimate.linear()), Quat(X_WO_true.linear()))};
}

// --- Pictures ----------------------------------------------------------------

using Pixel = Eigen::Vector2i;

Pixel Rounded(const Eigen::Vector2d& p) {
  return Pixel(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
}

// The pixel of a world point in the camera at X_WC; empty behind the camera.
std::optional<Pixel> PixelOf(const PinholeCamera& camera, const Pose3& X_WC, const Vec3& p_W) {
  const Vec3 p_C = X_WC.inverse() * p_W;
  if (p_C.z() <= 0) return std::nullopt;
  const auto uv = camera.Project(p_C);
  if (!uv) return std::nullopt;
  return Rounded(*uv);
}

// An arrow from `from` to `to`: the shaft and two strokes of the head.
void DrawArrow(RgbImage& img, const Eigen::Vector2d& from, const Eigen::Vector2d& to, Rgb colour) {
  const Pixel a = Rounded(from), b = Rounded(to);
  DrawLine(img, a.x(), a.y(), b.x(), b.y(), colour, kArrowThicknessPx);
  const Eigen::Vector2d shaft = to - from;
  if (shaft.norm() < 1) return;
  const Eigen::Vector2d back = -shaft.normalized() * kArrowHeadPx;
  for (const double s : {-1.0, 1.0}) {
    const Eigen::Vector2d stroke = Eigen::Rotation2Dd(s * kArrowHeadHalfAngleRad) * back;
    const Pixel c = Rounded(to + stroke);
    DrawLine(img, b.x(), b.y(), c.x(), c.y(), colour, kArrowThicknessPx);
  }
}

void DrawCross(RgbImage& img, const Pixel& p, int half_px, Rgb colour, int thickness) {
  DrawLine(img, p.x() - half_px, p.y() - half_px, p.x() + half_px, p.y() + half_px, colour, thickness);
  DrawLine(img, p.x() - half_px, p.y() + half_px, p.x() + half_px, p.y() - half_px, colour, thickness);
}

void DrawPlus(RgbImage& img, const Pixel& p, int half_px, Rgb colour, int thickness) {
  DrawLine(img, p.x() - half_px, p.y(), p.x() + half_px, p.y(), colour, thickness);
  DrawLine(img, p.x(), p.y() - half_px, p.x(), p.y() + half_px, colour, thickness);
}

Rgb Scaled(Rgb c, double f) {
  const auto s = [f](unsigned char v) { return static_cast<unsigned char>(std::lround(std::clamp(f, 0.0, 1.0) * v)); };
  return {s(c.r), s(c.g), s(c.b)};
}

// The 8 corners of a model's bounding box (object frame) at X_WO, in W.
std::array<Vec3, 8> BoxCorners_W(const Aabb& box_O, const Pose3& X_WO) {
  std::array<Vec3, 8> c;
  for (int i = 0; i < 8; ++i)
    c[i] = X_WO * Vec3(i & 1 ? box_O.max_m.x() : box_O.min_m.x(), i & 2 ? box_O.max_m.y() : box_O.min_m.y(),
                       i & 4 ? box_O.max_m.z() : box_O.min_m.z());
  return c;
}

// The 12 edges of a box as corner index pairs (corners differ in one bit).
constexpr std::array<std::pair<int, int>, 12> kBoxEdges{
    {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3}, {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}}};

// What a step picture shows: the belief after a view, the truth, the push chosen next.
struct StepOverlay {
  const Aabb* target_box_O = nullptr;
  Pose3 X_WO_true = Pose3::Identity();
  Pose3 X_WO_mean = Pose3::Identity();
  std::vector<std::pair<Pose3, double>> samples;  // X_WO and weight, heaviest first
  std::optional<PushAction> push;                 // the next push (none at the last step)
};

StepOverlay OverlayOf(const v1::TargetBelief& belief, const Aabb& target_box_O, const Pose3& X_WO_true,
                      const std::optional<PushAction>& push) {
  StepOverlay o;
  o.target_box_O = &target_box_O;
  o.X_WO_true = X_WO_true;
  o.X_WO_mean = FromProto(belief.mean_x_wo());
  for (const auto& s : belief.samples()) o.samples.emplace_back(FromProto(s.x_wo()), s.weight());
  o.push = push;
  return o;
}

// The relative brightness of each sample: kMinSampleBrightness .. 1 by weight.
std::vector<double> SampleBrightness(const StepOverlay& o) {
  double w_max = 0;
  for (const auto& s : o.samples) w_max = std::max(w_max, s.second);
  std::vector<double> b;
  for (const auto& s : o.samples)
    b.push_back(w_max > 0 ? kMinSampleBrightness + (1 - kMinSampleBrightness) * s.second / w_max : 1.0);
  return b;
}

// A black bar with lines of text at scale 2 across the top of an image.
void DrawCaption(RgbImage& img, const std::vector<std::string>& lines, int scale) {
  const int line_px = kLineHeightPx * scale;
  FillRect(img, 0, 0, img.width_px, static_cast<int>(lines.size()) * line_px + 6, kBlack);
  for (size_t i = 0; i < lines.size(); ++i)
    DrawText(img, 4, 4 + static_cast<int>(i) * line_px, lines[i], kCaptionColour, scale);
}

void DrawFooter(RgbImage& img, const std::string& text) {
  const int h = kLineHeightPx + 6;
  FillRect(img, 0, img.height_px - h, img.width_px, h, kBlack);
  DrawText(img, 4, img.height_px - h + 3, text, kCaptionColour, 1);
}

// The depth view in grey (as the active demo's), the visible part of the
// true target tinted, the true box in green with an X at its centre, the
// mean's box centre as a yellow +, the heaviest particles' box centres as
// cyan squares (brighter = heavier), the next push as a red arrow.
RgbImage CameraPanel(const RenderOutput& view, std::uint16_t target_label, const PinholeCamera& camera,
                     const Pose3& X_WC, const StepOverlay& o, const std::vector<std::string>& caption) {
  RgbImage img = DepthPreview(view.depth);
  for (size_t i = 0; i < img.rgb.size(); i += 3) {
    const double grey = 0.3 * img.rgb[i] + 0.59 * img.rgb[i + 1] + 0.11 * img.rgb[i + 2];
    img.rgb[i] = img.rgb[i + 1] = img.rgb[i + 2] = static_cast<unsigned char>(40 + 0.7 * grey);
  }
  OrFail(BlendMask(img, view.labels, target_label, kTruthColour, kTargetTintAlpha));
  const Aabb& box = *o.target_box_O;
  const auto corners = BoxCorners_W(box, o.X_WO_true);
  for (const auto& [i, j] : kBoxEdges) {
    const auto a = PixelOf(camera, X_WC, corners[i]), b = PixelOf(camera, X_WC, corners[j]);
    if (a && b) DrawLine(img, a->x(), a->y(), b->x(), b->y(), kTruthColour, 1);
  }
  const std::vector<double> brightness = SampleBrightness(o);
  // Lightest first, so the heaviest particles are drawn on top.
  for (int k = static_cast<int>(o.samples.size()) - 1; k >= 0; --k)
    if (const auto p = PixelOf(camera, X_WC, o.samples[k].first * box.center_m())) {
      const int h = kSampleMarkerPx / 2;
      FillRect(img, p->x() - h - 1, p->y() - h - 1, kSampleMarkerPx + 2, kSampleMarkerPx + 2, kBlack);
      FillRect(img, p->x() - h, p->y() - h, kSampleMarkerPx, kSampleMarkerPx, Scaled(kSampleColour, brightness[k]));
    }
  if (const auto p = PixelOf(camera, X_WC, o.X_WO_mean * box.center_m()))
    DrawPlus(img, *p, kTruthCrossPx, kMeanColour, 3);
  if (const auto p = PixelOf(camera, X_WC, o.X_WO_true * box.center_m()))
    DrawCross(img, *p, kTruthCrossPx, kTruthColour, 3);
  if (o.push) {
    const auto a = PixelOf(camera, X_WC, o.push->contact_W);
    const auto b = PixelOf(camera, X_WC, o.push->contact_W + kArrowLengthM * o.push->direction_W.normalized());
    if (a && b) DrawArrow(img, a->cast<double>(), b->cast<double>(), kPushColour);
  }
  DrawCaption(img, caption, 2);
  DrawFooter(img,
             "camera: green X/box = true wrench, yellow + = belief mean, cyan = heaviest particles, red = next push");
  return img;
}

// World x → right, world y → up, the table centred.
struct TopViewMap {
  double px_per_m = 1;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d Px(const Vec3& p_W) const { return centre_px + px_per_m * Eigen::Vector2d(p_W.x(), -p_W.y()); }
  Pixel Pi(const Vec3& p_W) const { return Rounded(Px(p_W)); }
};

void DrawBoxFromAbove(RgbImage& img, const TopViewMap& map, const Aabb& box_O, const Pose3& X_WO, Rgb colour,
                      int thickness) {
  const auto corners = BoxCorners_W(box_O, X_WO);
  for (const auto& [i, j] : kBoxEdges) {
    const Pixel a = map.Pi(corners[i]), b = map.Pi(corners[j]);
    DrawLine(img, a.x(), a.y(), b.x(), b.y(), colour, thickness);
  }
}

// The object's +x direction from its box centre to the +x face: the heading
// the orientation error is about (a box alone looks the same turned by 180°).
void DrawHeadingFromAbove(RgbImage& img, const TopViewMap& map, const Aabb& box_O, const Pose3& X_WO, Rgb colour) {
  const Vec3 c_O = box_O.center_m();
  const Pixel a = map.Pi(X_WO * c_O), b = map.Pi(X_WO * Vec3(box_O.max_m.x(), c_O.y(), c_O.z()));
  DrawLine(img, a.x(), a.y(), b.x(), b.y(), colour, 3);
  FillRect(img, b.x() - 3, b.y() - 3, 7, 7, colour);
}

// Where the camera stands: an arrow just off the table (t0 top-left, t1
// bottom-right corner) pointing at the table centre, "camera" behind it.
void DrawCameraMarker(RgbImage& img, const TopViewMap& map, const Pixel& t0, const Pixel& t1, const Pose3& X_WC) {
  const Eigen::Vector2d to_camera = Eigen::Vector2d(X_WC.translation().x(), -X_WC.translation().y()).normalized();
  const double half_x = (t1.x() - t0.x()) / 2.0 + kCameraArrowGapPx;
  const double half_y = (t1.y() - t0.y()) / 2.0 + kCameraArrowGapPx;
  // How far from the centre the ray towards the camera leaves the table (plus the gap).
  constexpr double kEpsilon = 1e-9, kFar = 1e9;
  const double reach = std::min(std::abs(to_camera.x()) > kEpsilon ? half_x / std::abs(to_camera.x()) : kFar,
                                std::abs(to_camera.y()) > kEpsilon ? half_y / std::abs(to_camera.y()) : kFar);
  const Eigen::Vector2d tail_px = map.centre_px + (reach + kCameraArrowPx) * to_camera;
  DrawArrow(img, tail_px, map.centre_px + reach * to_camera, kWhite);
  const Eigen::Vector2d label_px = tail_px + kCameraLabelOffsetPx * to_camera;
  const std::string label = "camera";
  const int label_x =
      std::clamp(static_cast<int>(label_px.x()) - TextWidthPx(label) / 2, 2, img.width_px - TextWidthPx(label) - 2);
  DrawText(img, label_x, static_cast<int>(label_px.y()) - kGlyphHeightPx / 2, label, kWhite, 1);
}

// The table from above: the other objects' boxes in grey, the true wrench in
// green, the mean in yellow, the particles as cyan squares, the push in red,
// and where the camera stands.
RgbImage TopPanel(const Scene& truth, int target, const ObjectDatabase& objects, const Pose3& X_WC,
                  const StepOverlay& o) {
  RgbImage img(kTopViewSizePx, kTopViewSizePx);
  FillRect(img, 0, 0, img.width_px, img.height_px, kTopBackground);
  const double usable_px = kTopViewSizePx - 2 * (kTopViewMarginPx + kCameraMarkerRoomPx);
  TopViewMap map;
  map.px_per_m = std::min(usable_px / truth.table.length_m, usable_px / truth.table.width_m);
  map.centre_px = Eigen::Vector2d(kTopViewSizePx / 2.0, kTopViewSizePx / 2.0);
  const Pixel t0 = map.Pi(Vec3(-truth.table.length_m / 2, truth.table.width_m / 2, 0));
  const Pixel t1 = map.Pi(Vec3(truth.table.length_m / 2, -truth.table.width_m / 2, 0));
  FillRect(img, t0.x(), t0.y(), t1.x() - t0.x(), t1.y() - t0.y(), kTableColour);
  for (size_t i = 0; i < truth.objects.size(); ++i) {
    if (static_cast<int>(i) == target) continue;
    if (const ObjectModel* m = objects.Find(truth.objects[i].model))
      DrawBoxFromAbove(img, map, m->mesh.Bounds(), truth.objects[i].X_WO, kOtherObjectColour, 2);
  }
  const Aabb& box = *o.target_box_O;
  const std::vector<double> brightness = SampleBrightness(o);
  for (int k = static_cast<int>(o.samples.size()) - 1; k >= 0; --k) {
    const Pixel p = map.Pi(o.samples[k].first * box.center_m());
    FillRect(img, p.x() - 3, p.y() - 3, 6, 6, Scaled(kSampleColour, brightness[k]));
  }
  DrawBoxFromAbove(img, map, box, o.X_WO_true, kTruthColour, 2);
  DrawHeadingFromAbove(img, map, box, o.X_WO_true, kTruthColour);
  DrawBoxFromAbove(img, map, box, o.X_WO_mean, kMeanColour, 1);
  DrawHeadingFromAbove(img, map, box, o.X_WO_mean, kMeanColour);
  if (o.push)
    DrawArrow(img, map.Px(o.push->contact_W),
              map.Px(o.push->contact_W + kArrowLengthM * o.push->direction_W.normalized()), kPushColour);
  DrawCameraMarker(img, map, t0, t1, X_WC);
  DrawCaption(img,
              {"top view (table " + Fixed(truth.table.length_m, 1) + " x " + Fixed(truth.table.width_m, 1) + " m)"}, 2);
  DrawFooter(img, "grey: other objects; green: true wrench, yellow: mean (line: +x); red: push");
  return img;
}

// --- The pose-error plot -----------------------------------------------------

// The smallest 1, 2 or 5 × 10^k at or above v (1 for v <= 0): a tick step.
double NiceCeiling(double v) {
  if (!(v > 0)) return 1;
  const double decade = std::pow(10.0, std::floor(std::log10(v)));
  for (const double m : {1.0, 2.0, 5.0})
    if (m * decade >= v * (1 - 1e-9)) return m * decade;
  return 10 * decade;
}

std::string TickLabel(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// A line chart on white of values per push (x = 0, 1, ...): axes, ticks and
// labels, a grid, the line with a dot at every push and its value above it.
RgbImage LineChart(const std::vector<double>& values, const std::string& title, const std::string& x_label, Rgb colour,
                   int width_px, int height_px) {
  constexpr int kLeftPx = 60, kRightPx = 24, kTopPx = 44, kBottomPx = 44, kMaxYTicks = 5, kMaxXTicks = 12;
  RgbImage img(width_px, height_px, 255);
  DrawText(img, kLeftPx, 8, title, kBlack, 2);
  const int plot_w = width_px - kLeftPx - kRightPx, plot_h = height_px - kTopPx - kBottomPx;
  // The y axis: at most kMaxYTicks ticks of a 1-2-5 step, up to the largest value.
  const double v_max = values.empty() ? 0 : *std::max_element(values.begin(), values.end());
  const double y_step = NiceCeiling(v_max / kMaxYTicks);
  const int y_ticks = std::max(1, static_cast<int>(std::ceil(v_max / y_step - 1e-9)));
  const double y_max = y_step * y_ticks;
  const int n = std::max<int>(1, static_cast<int>(values.size()) - 1);
  const auto x_px = [&](int k) { return kLeftPx + static_cast<int>(std::lround(plot_w * static_cast<double>(k) / n)); };
  const auto y_px = [&](double v) {
    return kTopPx + plot_h - static_cast<int>(std::lround(plot_h * std::clamp(v / y_max, 0.0, 1.0)));
  };
  for (int t = 0; t <= y_ticks; ++t) {
    const double v = y_step * t;
    const int y = y_px(v);
    if (t > 0) DrawLine(img, kLeftPx + 1, y, kLeftPx + plot_w, y, kGridColour);
    DrawLine(img, kLeftPx - 5, y, kLeftPx, y, kAxisColour);
    const std::string label = TickLabel(v);
    DrawText(img, kLeftPx - 8 - TextWidthPx(label), y - kGlyphHeightPx / 2, label, kAxisColour);
  }
  const int x_step = std::max(1, (n + kMaxXTicks - 1) / kMaxXTicks);
  for (int k = 0; k <= n; k += x_step) {
    const int x = x_px(k);
    DrawLine(img, x, kTopPx + plot_h, x, kTopPx + plot_h + 5, kAxisColour);
    const std::string label = std::to_string(k);
    DrawText(img, x - TextWidthPx(label) / 2, kTopPx + plot_h + 9, label, kAxisColour);
  }
  DrawLine(img, kLeftPx, kTopPx, kLeftPx, kTopPx + plot_h, kAxisColour, 2);
  DrawLine(img, kLeftPx, kTopPx + plot_h, kLeftPx + plot_w, kTopPx + plot_h, kAxisColour, 2);
  DrawText(img, kLeftPx + plot_w / 2 - TextWidthPx(x_label) / 2, kTopPx + plot_h + 24, x_label, kAxisColour);
  for (size_t k = 1; k < values.size(); ++k)
    DrawLine(img, x_px(static_cast<int>(k) - 1), y_px(values[k - 1]), x_px(static_cast<int>(k)), y_px(values[k]),
             colour, 2);
  for (size_t k = 0; k < values.size(); ++k) {
    const int x = x_px(static_cast<int>(k)), y = y_px(values[k]);
    FillRect(img, x - 3, y - 3, 7, 7, colour);
    // The value above its dot, kept clear of the y axis and inside the image.
    const std::string label = Fixed(values[k], 1);
    const int label_x = std::clamp(x - TextWidthPx(label) / 2, kLeftPx + 4, width_px - TextWidthPx(label) - 2);
    DrawText(img, label_x, y - 14, label, kBlack);
  }
  return img;
}

RgbImage PoseErrorPlot(const std::vector<double>& position_cm, const std::vector<double>& orientation_deg,
                       const std::string& policy) {
  const std::string x_label = "pushes executed (" + policy + ")";
  return VStack({LineChart(position_cm, "position error of the belief's mean, cm", x_label, kPositionLineColour,
                           kChartWidthPx, kChartHeightPx),
                 LineChart(orientation_deg, "orientation error of the belief's mean, deg", x_label,
                           kOrientationLineColour, kChartWidthPx, kChartHeightPx)},
                8);
}

// --- The demo ----------------------------------------------------------------

struct InteractiveDemoArgs {
  std::string recognition = "127.0.0.1:50051";
  std::string session = "127.0.0.1:50052";
  std::uint64_t seed = 0;
  int pushes = 10;
  std::string out = "vantage-interactive-demo";
  std::string policy = "information-gain";
  int particles = 200;
  int candidates = 32;
  bool observed_world = false;
  std::string models_dir;
  double scale = 1.0;
  double wait_s = 600;
  double timeout_s = 300;
};

void Validate(const InteractiveDemoArgs& a) {
  if (!ParsePolicy(a.policy))
    Fail(InvalidArgument("--policy: unknown policy '" + a.policy + "' (information-gain, heuristic, random)"));
  if (a.pushes < 0) Fail(InvalidArgument("--pushes must be >= 0"));
  if (a.particles < 1) Fail(InvalidArgument("--particles must be >= 1"));
  if (a.candidates < 1) Fail(InvalidArgument("--candidates must be >= 1"));
  if (!(a.timeout_s > 0)) Fail(InvalidArgument("--timeout-s must be > 0"));
}

// The models the simulated world is made of: the wrench, the clutter and the occluders.
std::set<std::string> WorldModels(const client::InteractiveDemoWorld& world) {
  std::set<std::string> names;
  for (const auto& o : world.scene.objects) names.insert(o.model);
  return names;
}

// The recognition server must know the wrench (the session's target) and,
// with a scene model, every model of the scene.
void CheckServerModels(const v1::ListModelsResponse& models, const std::set<std::string>& needed,
                       const std::string& address) {
  std::set<std::string> known;
  for (const auto& m : models.models()) known.insert(m.name());
  std::string missing;
  for (const auto& n : needed)
    if (!known.count(n)) missing += (missing.empty() ? "" : ", ") + n;
  if (missing.empty()) return;
  Fail(NotFound("the recognition server at " + address + " has no model " + missing +
                ": start both servers with the built-in database (no --models) or with --models DIR holding " +
                kTargetModel + " and the clutter models, and pass the same --models DIR here"));
}

struct StepRecord {
  json j;
  double position_cm = 0, orientation_deg = 0;
};

// Prints the belief after a view and its error against the truth.
StepRecord RecordBelief(int step, const v1::TargetBelief& b, const Pose3& X_WO_true, double observe_ms) {
  const Pose3 X_WO_mean = FromProto(b.mean_x_wo());
  const PoseError e = ErrorOf(X_WO_mean, X_WO_true);
  const Vec3 p = X_WO_mean.translation(), p_true = X_WO_true.translation();
  StepRecord r;
  r.position_cm = kCmPerM * e.position_m;
  r.orientation_deg = kDegPerRad * e.orientation_rad;
  std::printf(
      "         belief: mean at (%+.3f, %+.3f, %+.3f) m, truth (%+.3f, %+.3f, %+.3f) m: error %.1f cm, %.1f deg; "
      "core sd %.1f cm, %.1f deg; ESS %.0f of %u; converged %s (%.0f ms)\n",
      p.x(), p.y(), p.z(), p_true.x(), p_true.y(), p_true.z(), r.position_cm, r.orientation_deg,
      kCmPerM * b.core_position_sd_m(), kDegPerRad * b.core_rotation_sd_rad(), b.effective_sample_size(), b.particles(),
      b.converged() ? "yes" : "no", observe_ms);
  r.j = {{"step", step},
         {"pushes_executed", b.pushes()},
         {"true_p_W_m", JsonOf(p_true)},
         {"mean_p_W_m", JsonOf(p)},
         {"true_yaw_deg", kDegPerRad * Yaw(X_WO_true)},
         {"mean_yaw_deg", kDegPerRad * Yaw(X_WO_mean)},
         {"position_error_cm", r.position_cm},
         {"orientation_error_deg", r.orientation_deg},
         {"position_sd_m", b.position_sd_m()},
         {"rotation_sd_rad", b.rotation_sd_rad()},
         {"core_position_sd_m", b.core_position_sd_m()},
         {"core_rotation_sd_rad", b.core_rotation_sd_rad()},
         {"entropy_nats", b.entropy()},
         {"effective_sample_size", b.effective_sample_size()},
         {"converged", b.converged()},
         {"observe_ms", observe_ms}};
  return r;
}

json PrintPush(int push_index, const v1::NextBestPushResponse& next, double client_ms) {
  const Vec3 c = FromProto(next.push().contact_w_m()), d = FromProto(next.push().direction_w());
  // The heuristic's score of the chosen push (the ranked list is best first).
  const int on_path = next.ranked_size() > 0 ? next.ranked(0).particles_on_path() : 0;
  std::printf(
      "push %2d: contact (%+.3f, %+.3f, %+.3f) m, direction (%+.2f, %+.2f, %+.2f), expected gain %.3f nats, "
      "%u of %d candidates evaluated%s, %d particles on its path (%.0f ms)\n",
      push_index, c.x(), c.y(), c.z(), d.x(), d.y(), d.z(), next.expected_gain(), next.evaluated(), next.ranked_size(),
      next.partial() ? ", partial (deadline)" : "", on_path, client_ms);
  std::fflush(stdout);
  return {{"push", push_index},
          {"contact_W_m", JsonOf(c)},
          {"direction_W", JsonOf(d)},
          {"force_n", next.push().force_n()},
          {"duration_s", next.push().duration_s()},
          {"expected_gain_nats", next.expected_gain()},
          {"evaluated", next.evaluated()},
          {"candidates", next.ranked_size()},
          {"partial", next.partial()},
          {"particles_on_path", on_path},
          {"aimed_p_W_m", JsonOf(FromProto(next.aimed_x_wo().translation_m()))},
          {"server_ms", next.total_ms()},
          {"rollout_ms", next.rollout_ms()},
          {"client_ms", client_ms}};
}

void WriteJson(const json& j, const std::string& path) {
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) Fail(Internal("could not write " + path));
}

std::string StepFile(const std::string& dir, int step) {
  char file[32];
  std::snprintf(file, sizeof file, "/step_%03d.png", step);
  return dir + file;
}

void RunInteractiveDemo(const InteractiveDemoArgs& a) {
  Validate(a);
  const v1::PushPolicy policy = *ParsePolicy(a.policy);
  ObjectDatabase storage;
  const ObjectDatabase& objects = SelectDatabase(a.models_dir, a.scale, storage);
  const ObjectModel* wrench = objects.Find(kTargetModel);
  if (!wrench)
    Fail(NotFound(std::string("--models: no mesh of '") + kTargetModel + "' in " + a.models_dir +
                  " to simulate (export it with `vantage objects export " + kTargetModel + "`)"));

  // 1. Both servers, and the models the world needs.
  auto [recognition, sessions] = ConnectServers(a.recognition, a.session, a.wait_s);
  v1::ListModelsResponse models;
  if (auto st = recognition->ListModels(&models, Ms(kShortCallTimeoutS)); !st.ok())
    FailGrpc("ListModels on " + a.recognition, st);
  CheckServerModels(models, {kTargetModel}, a.recognition);
  std::printf("recognition server %s: %d models, database %s\n", a.recognition.c_str(), models.models_size(),
              models.database_id().c_str());

  // 2. The world: the wrench in the middle, occluders towards the camera, clutter around.
  const client::InteractiveDemoWorld world = OrFail(client::MakeInteractiveDemoWorld(objects, a.seed));
  const int target = world.target;
  if (!a.observed_world) CheckServerModels(models, WorldModels(world), a.recognition);
  Scene truth = world.scene;
  std::printf("scene (seed %llu): %zu objects, the camera fixed at (%+.2f, %+.2f, %+.2f) m\n",
              static_cast<unsigned long long>(a.seed), truth.objects.size(), world.X_WC.translation().x(),
              world.X_WC.translation().y(), world.X_WC.translation().z());
  for (size_t i = 0; i < truth.objects.size(); ++i) {
    const auto& o = truth.objects[i];
    const Vec3 p = o.X_WO.translation();
    std::printf("  [%zu] %-13s %-8s at (%+.3f, %+.3f) m\n", i, o.model.c_str(), ObjectRoleName(o.role), p.x(), p.y());
  }
  auto renderer = OrFail(SceneRenderer::Create(truth, objects));
  const PinholeCamera camera = PinholeCamera::AsusXtion();
  const v1::CameraIntrinsics intrinsics =
      client::MakeIntrinsics(camera.width_px, camera.height_px, camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);
  const v1::Pose X_WC_proto = ToProto(world.X_WC, "camera");
  const Aabb target_box_O = wrench->mesh.Bounds();
  const std::uint16_t target_label = Scene::LabelOfObject(target);

  // 3. The session: the wrench as the target, the others as the scene model.
  v1::CreateSessionRequest request;
  request.set_mode(v1::SESSION_MODE_INTERACTIVE);
  request.set_seed(a.seed);
  v1::InteractiveSettings* settings = request.mutable_interactive();
  settings->set_target_model(kTargetModel);
  settings->set_particles(static_cast<std::uint32_t>(a.particles));
  settings->set_candidates(static_cast<std::uint32_t>(a.candidates));
  settings->set_push_policy(policy);
  if (!a.observed_world) *settings->mutable_scene_model() = SceneModelOf(truth, target);
  v1::CreateSessionResponse created;
  if (auto st = sessions->CreateSession(request, &created, Ms(a.timeout_s)); !st.ok())
    FailGrpc("CreateSession on " + a.session, st);
  const std::string& id = created.session_id();
  std::printf(
      "session %s: interactive, target %s, policy %s, %u particles, %u candidates per push, pushes simulated "
      "in the %s\n",
      id.c_str(), kTargetModel, a.policy.c_str(), created.interactive().particles(), created.interactive().candidates(),
      created.rollout_world().c_str());
  std::fflush(stdout);

  // 4. The loop: look, ask for a push, draw the step, the truth executes the push, look again.
  std::filesystem::create_directories(a.out);
  json steps = json::array(), pushes = json::array();
  std::vector<double> position_cm, orientation_deg;
  std::optional<v1::Push> executed;
  for (int step = 0; step <= a.pushes; ++step) {
    for (size_t i = 0; i < truth.objects.size(); ++i)
      OrFail(renderer->SetObjectPose(static_cast<int>(i), truth.objects[i].X_WO));
    RenderOptions ro;
    ro.num_threads = kRenderThreads;
    const RenderOutput view = OrFail(renderer->Render(camera, world.X_WC, ro, world.noise, world.NoiseSeed(step)));
    v1::ObserveRequest observe;
    observe.set_session_id(id);
    *observe.mutable_depth_image() = client::MakeDepthImageMm(DepthMm(view.depth), intrinsics);
    *observe.mutable_depth_image()->mutable_x_wc() = X_WC_proto;
    if (executed) {
      *observe.mutable_executed_push() = *executed;
      if (!a.observed_world) *observe.mutable_scene_model() = SceneModelOf(truth, target);
    }
    v1::ObserveResponse observed;
    if (auto st = sessions->Observe(observe, &observed, Ms(a.timeout_s)); !st.ok())
      FailGrpc("Observe (step " + std::to_string(step) + ")", st);
    std::printf("step %2d: observed after %u pushes\n", step, observed.target().pushes());
    const Pose3 X_WO_true = truth.objects[target].X_WO;
    StepRecord record = RecordBelief(step, observed.target(), X_WO_true, observed.total_ms());
    position_cm.push_back(record.position_cm);
    orientation_deg.push_back(record.orientation_deg);

    // The next push (none after the last view).
    std::optional<v1::NextBestPushResponse> next;
    if (step < a.pushes) {
      next.emplace();
      const auto t0 = std::chrono::steady_clock::now();
      const grpc::Status st = sessions->NextBestPush(id, &*next, Ms(a.timeout_s));
      const double client_ms = 1000 * SecondsSince(t0);
      if (st.error_code() == grpc::StatusCode::FAILED_PRECONDITION) {
        // No observed surface in reach of the sampled pose: the robot only looks again.
        std::printf("push %2d: none (%s); looking again\n", step + 1, st.error_message().c_str());
        record.j["push"] = nullptr;
        next.reset();
      } else if (!st.ok()) {
        FailGrpc("NextBestPush (push " + std::to_string(step + 1) + ")", st);
      } else {
        record.j["push"] = PrintPush(step + 1, *next, client_ms);
      }
    }
    const std::optional<PushAction> push = next ? std::optional(PushFromProto(next->push())) : std::nullopt;

    // The picture of this step: the view, the belief after it, the push chosen next.
    const StepOverlay overlay = OverlayOf(observed.target(), target_box_O, X_WO_true, push);
    const std::vector<std::string> caption = {
        "step " + std::to_string(step) + " of " + std::to_string(a.pushes) + " (" + a.policy + ")" +
            (observed.target().converged() ? ", converged" : ""),
        "error " + Fixed(record.position_cm, 1) + " cm, " + Fixed(record.orientation_deg, 1) + " deg" +
            (push ? "; red: next push" : "")};
    const RgbImage picture = HStack({CameraPanel(view, target_label, camera, world.X_WC, overlay, caption),
                                     TopPanel(truth, target, objects, world.X_WC, overlay)},
                                    8);
    OrFail(WriteRgbPng(picture, StepFile(a.out, step)));

    // The robot pushes: the ground truth executes it.
    executed.reset();
    if (push) {
      const auto t0 = std::chrono::steady_clock::now();
      truth = OrFail(ExecutePush(truth, target, objects, *push, created.interactive().pusher()));
      const PoseError moved = ErrorOf(truth.objects[target].X_WO, X_WO_true);
      std::printf("         executed on the ground truth (%.0f ms): the wrench moved %.1f cm, %.1f deg\n",
                  1000 * SecondsSince(t0), kCmPerM * moved.position_m, kDegPerRad * moved.orientation_rad);
      std::fflush(stdout);
      record.j["push"]["wrench_moved_cm"] = kCmPerM * moved.position_m;
      record.j["push"]["wrench_turned_deg"] = kDegPerRad * moved.orientation_rad;
      pushes.push_back(record.j["push"]);
      executed = next->push();
    }
    steps.push_back(record.j);
  }

  // 5. The plot and the numbers.
  OrFail(WriteRgbPng(PoseErrorPlot(position_cm, orientation_deg, a.policy), a.out + "/pose_error.png"));
  v1::GetBeliefResponse final_belief;
  if (auto st = sessions->GetBelief(id, &final_belief, 0, Ms(kShortCallTimeoutS)); !st.ok()) FailGrpc("GetBelief", st);
  const bool converged = final_belief.target().converged();
  WriteJson({{"seed", a.seed},
             {"policy", a.policy},
             {"rollout_world", created.rollout_world()},
             {"particles", created.interactive().particles()},
             {"candidates", created.interactive().candidates()},
             {"session_id", id},
             {"converged", converged},
             {"steps", steps},
             {"pushes", pushes}},
            a.out + "/steps.json");
  std::printf("final: position error %.1f -> %.1f cm, orientation error %.1f -> %.1f deg after %zu pushes; %s\n",
              position_cm.front(), position_cm.back(), orientation_deg.front(), orientation_deg.back(), pushes.size(),
              converged ? "converged" : "not converged");
  std::printf("pictures in %s/step_*.png, the plot in %s/pose_error.png, the numbers in %s/steps.json\n", a.out.c_str(),
              a.out.c_str(), a.out.c_str());
  if (auto st = sessions->CloseSession(id, Ms(kShortCallTimeoutS)); !st.ok()) FailGrpc("CloseSession", st);
}

}  // namespace

void AddInteractiveCommands(CLI::App& app) {
  auto a = std::make_shared<InteractiveDemoArgs>();
  auto* c = app.add_subcommand(
      "interactive-demo",
      "A simulated robot finds the impact wrench hidden in clutter by pushing things, the pushes chosen over gRPC by "
      "a session server (INTERACTIVE mode) and executed by a Bullet ground-truth world; writes a picture per step, "
      "pose_error.png and steps.json");
  c->add_option("--recognition", a->recognition, "Recognition server HOST:PORT")->capture_default_str();
  c->add_option("--session", a->session, "Session server HOST:PORT")->capture_default_str();
  c->add_option("--seed", a->seed, "Seed of the scene, the camera, the sensor noise and the session")
      ->capture_default_str();
  c->add_option("--pushes", a->pushes, "Pushes to execute")->capture_default_str();
  c->add_option("--out", a->out, "Output directory for step_NNN.png, pose_error.png and steps.json")
      ->capture_default_str();
  c->add_option("--policy", a->policy, "Push policy: information-gain, heuristic or random")->capture_default_str();
  c->add_option("--particles", a->particles, "Pose samples of the session's particle filter")->capture_default_str();
  c->add_option("--candidates", a->candidates, "Candidate pushes the session evaluates per push")
      ->capture_default_str();
  c->add_flag("--observed-world", a->observed_world,
              "Send no scene model: the server simulates pushes in a world built from the observation");
  c->add_option("--models", a->models_dir, "Mesh directory of the simulated world (the servers' --models)");
  c->add_option("--scale", a->scale, "Scale of the mesh files")->capture_default_str();
  c->add_option("--wait-s", a->wait_s, "First wait this long for both servers to report SERVING (0 = do not wait)")
      ->capture_default_str();
  c->add_option("--timeout-s", a->timeout_s, "Deadline of CreateSession, Observe and NextBestPush, seconds")
      ->capture_default_str();
  c->callback([a] { RunInteractiveDemo(*a); });
}

}  // namespace vantage::cli
