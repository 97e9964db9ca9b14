// The built-in procedural object database: the 21 training classes of the
// dissertation (sec. 4.3, Fig. 5.1) plus a cordless impact wrench (sec. 6.4).
//
// Every model is a union of closed primitive solids (core/mesh/primitives.h)
// placed with poses; parts may overlap (they are rendered by ray casting and
// the physics uses their convex pieces), so the union stays a closed mesh.
// Dimensions are real-world sizes in metres. Each model is built with +z up in
// its natural resting pose and moved by PlaceOnGround into the object-frame
// convention of object_database.h. Long tools that cannot stand (axe, broom,
// shovel, spadefork, wreckbar) lie on the table with their long axis along x.
// Nothing here is random: the same meshes are built on every call.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "core/mesh/object_database.h"
#include "core/mesh/primitives.h"

namespace vantage {
namespace {

using mesh::ArcTube;
using mesh::Box;
using mesh::Cylinder;
using mesh::Frustum;
using mesh::GridBox;
using mesh::HollowTube;
using mesh::Loft;
using mesh::Prism;
using mesh::Revolve;
using mesh::Sphere;
using mesh::Tube;
using Vec2 = Eigen::Vector2d;
using Polygon = std::vector<Vec2>;
using Path = std::vector<Vec3>;

constexpr double kPi = std::numbers::pi;
// Tessellation: segments round bodies of revolution, round handles and hoses,
// and small round parts (caps, stems, knobs).
constexpr int kRevSeg = 48;
constexpr int kTubeSeg = 24;
constexpr int kSmallSeg = 16;
constexpr int kAppleSegments = 32;

// ---------------------------------------------------------------------------
// Pose and shape helpers

Mat3 Rx(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 Ry(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Mat3 Rz(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

Pose3 At(double x, double y, double z) { return MakePose(Mat3::Identity(), Vec3(x, y, z)); }
Pose3 At(const Mat3& R, double x, double y, double z) { return MakePose(R, Vec3(x, y, z)); }

// The pose whose +z axis points from a towards b, with its origin at a.
Pose3 AxisFromTo(const Vec3& a, const Vec3& b) {
  return MakePose(Quat::FromTwoVectors(Vec3::UnitZ(), (b - a).normalized()), a);
}

// Cylinder and truncated cone from point a to point b.
TriangleMesh CylinderBetween(const Vec3& a, const Vec3& b, double r, int segments = 32) {
  TriangleMesh m;
  m.Append(Cylinder(r, (b - a).norm(), segments), AxisFromTo(a, b));
  return m;
}
TriangleMesh FrustumBetween(const Vec3& a, const Vec3& b, double ra, double rb, int segments = 32) {
  TriangleMesh m;
  m.Append(Frustum(ra, rb, (b - a).norm(), segments), AxisFromTo(a, b));
  return m;
}

// Non-uniform scale about the part's origin (keeps a closed mesh closed and
// outward: the determinant is positive; convex pieces stay convex).
void ScaleAxes(TriangleMesh& m, double sx, double sy, double sz) {
  const Eigen::Vector3f s(static_cast<float>(sx), static_cast<float>(sy), static_cast<float>(sz));
  for (auto& v : m.vertices_m) v = v.cwiseProduct(s);
  for (auto& piece : m.convex_pieces_m)
    for (auto& v : piece) v = v.cwiseProduct(s);
}
TriangleMesh Scaled(TriangleMesh m, double sx, double sy, double sz) {
  ScaleAxes(m, sx, sy, sz);
  return m;
}

// CCW polygons for Prism and Loft.
Polygon Ellipse(double a, double b, int n, double cx = 0, double cy = 0) {
  Polygon p;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * kPi * i / n;
    p.emplace_back(cx + a * std::cos(t), cy + b * std::sin(t));
  }
  return p;
}
Polygon Rect(double x0, double x1, double y0, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }
// Rectangle of full size sx x sy centred at (cx, cy) with rounded corners.
Polygon RoundedRect(double sx, double sy, double r, int per_corner, double cx = 0, double cy = 0) {
  Polygon p;
  const double hx = 0.5 * sx - r, hy = 0.5 * sy - r;
  const Vec2 centres[4] = {{hx, -hy}, {hx, hy}, {-hx, hy}, {-hx, -hy}};
  for (int c = 0; c < 4; ++c)
    for (int i = 0; i <= per_corner; ++i) {
      const double t = -kPi / 2 + c * kPi / 2 + (kPi / 2) * i / per_corner;
      p.emplace_back(cx + centres[c].x() + r * std::cos(t), cy + centres[c].y() + r * std::sin(t));
    }
  return p;
}

// A polyline with its inner corners replaced by smooth quadratic arcs of
// about `radius` (for handles, hoses and bent bars swept with Tube).
Path Rounded(const Path& corners, double radius, int steps = 5) {
  const int n = static_cast<int>(corners.size());
  if (n < 3) return corners;
  Path out{corners.front()};
  auto push = [&](const Vec3& p) {
    if ((p - out.back()).norm() > 1e-6) out.push_back(p);
  };
  for (int i = 1; i + 1 < n; ++i) {
    const Vec3 p = corners[i], a = corners[i - 1], b = corners[i + 1];
    const double d = std::min({radius, 0.5 * (a - p).norm(), 0.5 * (b - p).norm()});
    const Vec3 s = p + d * (a - p).normalized(), e = p + d * (b - p).normalized();
    for (int k = 0; k <= steps; ++k) {
      const double t = static_cast<double>(k) / steps;
      push((1 - t) * (1 - t) * s + 2 * (1 - t) * t * p + t * t * e);
    }
  }
  push(corners.back());
  return out;
}

// Points of a circular arc in the plane spanned by unit vectors u and v
// around centre c: c + r (cos a u + sin a v) for a from a0 to a1.
Path Arc(const Vec3& c, double r, const Vec3& u, const Vec3& v, double a0, double a1, int steps) {
  Path p;
  for (int i = 0; i <= steps; ++i) {
    const double a = a0 + (a1 - a0) * i / steps;
    p.push_back(c + r * (std::cos(a) * u + std::sin(a) * v));
  }
  return p;
}

// Profile sampled from a smooth curve through (z, r) control points
// (Catmull-Rom), `n` points from the first to the last control z, as (r, z).
std::vector<Vec2> SmoothProfile(const std::vector<Vec2>& zr, int n) {
  std::vector<Vec2> out;
  const int m = static_cast<int>(zr.size());
  for (int i = 0; i < n; ++i) {
    const double u = (m - 1) * static_cast<double>(i) / (n - 1);
    const int k = std::min(static_cast<int>(u), m - 2);
    const double t = u - k;
    const Vec2 p0 = zr[std::max(k - 1, 0)], p1 = zr[k], p2 = zr[k + 1], p3 = zr[std::min(k + 2, m - 1)];
    const Vec2 q = 0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t +
                          (-p0 + 3 * p1 - 3 * p2 + p3) * t * t * t);
    out.emplace_back(q.y(), q.x());
  }
  return out;
}


// For a long object built lying along x: tilts it about y onto the edge of
// the lower convex hull of its (x, z) silhouette under the centre of mass, so
// it rests where it would settle (e.g. on a broom head and the handle's end).
void RestAlongX(TriangleMesh& m) {
  const double com_x = m.VolumeCentroid().x();
  std::vector<Vec2> pts;
  pts.reserve(m.vertices_m.size());
  for (const auto& v : m.vertices_m) pts.emplace_back(v.x(), v.z());
  std::sort(pts.begin(), pts.end(),
            [](const Vec2& a, const Vec2& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  std::vector<Vec2> hull;  // lower hull, monotone chain
  for (const Vec2& p : pts) {
    while (hull.size() >= 2) {
      const Vec2 a = hull[hull.size() - 2], b = hull.back();
      if ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x() <= 0)
        hull.pop_back();
      else
        break;
    }
    hull.push_back(p);
  }
  for (size_t i = 0; i + 1 < hull.size(); ++i) {
    if (hull[i].x() <= com_x && com_x <= hull[i + 1].x()) {
      const Vec2 d = hull[i + 1] - hull[i];
      m.Transform(At(Ry(std::atan2(d.y(), d.x())), 0, 0, 0));
      return;
    }
  }
}

ObjectModel Finish(std::string name, std::string description, TriangleMesh mesh, const Vec3& stated_size_m,
                   double mass_kg, bool symmetric_about_z = false) {
  PlaceOnGround(mesh);
  ObjectModel model;
  model.name = std::move(name);
  model.description = std::move(description);
  model.mesh = std::move(mesh);
  model.stated_size_m = stated_size_m;
  model.mass_kg = mass_kg;
  model.symmetric_about_z = symmetric_about_z;
  return model;
}

// Solid revolve of a thin-walled vessel: the outer profile (r, z) from the
// base rim up to the lip, then down the inside at `wall` inwards to a floor
// at z = `floor_z`. Starts and ends on the axis, so it is closed by poles.
TriangleMesh Vessel(const std::vector<Vec2>& outer, double wall, double floor_z, int segments) {
  std::vector<Vec2> p{{0, outer.front().y()}};
  for (const Vec2& q : outer) p.push_back(q);
  for (int i = static_cast<int>(outer.size()) - 1; i >= 0; --i) {
    if (outer[i].y() <= floor_z + 1e-9) break;
    p.emplace_back(std::max(outer[i].x() - wall, 1e-3), outer[i].y());
  }
  p.emplace_back(std::max(p.back().x() - 0.5 * wall, 1e-3), floor_z);
  p.emplace_back(0, floor_z);
  return Revolve(p, segments);
}

// A D-grip handle at the end of a shaft lying along x at z = 0, starting at
// x0 (metal ferrule over the shaft end, two arms, a cross bar along y).
TriangleMesh DGrip(double x0, double shaft_r) {
  TriangleMesh m;
  constexpr double kArmR = 0.012;   // grip tube radius
  constexpr double kLen = 0.14;     // ferrule start to the far side of the bar
  constexpr double kHalfW = 0.055;  // half width of the bar
  m.Append(CylinderBetween({x0, 0, 0}, {x0 + 0.05, 0, 0}, shaft_r + 0.002, kRevSeg));
  const double xb = x0 + kLen - kArmR;
  m.Append(Tube(Rounded({{x0 + 0.03, 0, 0},
                         {x0 + 0.07, kHalfW - 0.01, 0},
                         {xb, kHalfW, 0},
                         {xb, -kHalfW, 0},
                         {x0 + 0.07, -kHalfW + 0.01, 0},
                         {x0 + 0.03, 0, 0}},
                        0.018, 5),
                kArmR, kTubeSeg));
  return m;
}

// ---------------------------------------------------------------------------
// The models, in database order.

// Three apples (diameters 74-84 mm) touching in a triangle on the table.
TriangleMesh Apple(double R, double stem_yaw) {
  // Profile from the bottom pole to the top pole: slightly wider at the top,
  // a shallow dimple at the calyx and a deeper one at the stem.
  constexpr int kRings = 20;
  std::vector<Vec2> p;
  for (int i = 0; i <= kRings; ++i) {
    const double t = kPi * i / kRings;
    const double r = R * std::sin(t) * (1.0 - 0.1 * std::cos(t));
    const double z = -0.9 * R * std::cos(t) + 0.15 * R * std::exp(-std::pow(t / 0.35, 2)) -
                     0.25 * R * std::exp(-std::pow((kPi - t) / 0.35, 2));
    p.emplace_back(i == 0 || i == kRings ? 0.0 : r, z);
  }
  double zmin = 0;
  for (const Vec2& q : p) zmin = std::min(zmin, q.y());
  TriangleMesh m;
  m.Append(Revolve(p, kAppleSegments), At(0, 0, -zmin));
  // Stem: 22 mm, leaning away from the axis.
  const double top = p.back().y() - zmin;
  const Vec3 d(std::cos(stem_yaw), std::sin(stem_yaw), 0);
  m.Append(Tube({Vec3(0, 0, top - 0.004), Vec3(0, 0, top + 0.008) + 0.002 * d, Vec3(0, 0, top + 0.018) + 0.007 * d},
                0.0022, 8));
  return m;
}
ObjectModel MakeApples() {
  const double R[3] = {0.040, 0.037, 0.042};  // "radius" parameter; widest ~1.0 R
  // Horizontal distance of two touching spheres resting on a plane: 2 sqrt(r1 r2).
  auto dist = [](double a, double b) { return 2 * std::sqrt(a * b) - 0.0015; };
  const double d01 = dist(R[0], R[1]), d02 = dist(R[0], R[2]), d12 = dist(R[1], R[2]);
  const double cx = (d02 * d02 - d12 * d12 + d01 * d01) / (2 * d01);
  const double cy = std::sqrt(d02 * d02 - cx * cx);
  TriangleMesh m;
  m.Append(Apple(R[0], 0.5), At(Rz(0.3), 0, 0, 0));
  m.Append(Apple(R[1], 2.0), At(Rz(1.1), d01, 0, 0));
  m.Append(Apple(R[2], 4.0), At(Rz(2.3), cx, cy, 0));
  return Finish("apples", "three apples touching in a small pile", std::move(m), {0.152, 0.151, 0.079}, 0.45);
}

// Felling axe lying flat: 0.6 m curved hickory handle with a knob, steel head
// (eye 65 mm, blade flaring to a 130 mm edge, poll), head in the xy-plane.
ObjectModel MakeAxe() {
  TriangleMesh m;
  constexpr double kHeadT = 0.036;  // head thickness at the eye (z)
  // Head: eye around the handle end, poll behind, tapered blade towards +y.
  m.Append(GridBox({0.065, 0.065, kHeadT}, {4, 4, 2}), At(0, 0, 0));
  m.Append(GridBox({0.055, 0.036, kHeadT}, {4, 2, 2}), At(0, -0.05, 0));
  m.Append(Loft(Rect(-0.016, 0.016, -0.032, 0.032), Rect(-0.0015, 0.0015, -0.076, 0.056), 0.10),
           At(Rx(-kPi / 2) * Rz(kPi / 2), 0, 0.03, 0));
  // Handle: oval (32 x 24 mm), slightly curved, ending in a knob.
  TriangleMesh handle = Tube({{-0.04, 0, 0},
                              {0.04, 0, 0},
                              {0.10, 0.0, 0},
                              {0.175, -0.0015, 0},
                              {0.25, -0.004, 0},
                              {0.325, -0.007, 0},
                              {0.40, -0.010, 0},
                              {0.50, -0.010, 0},
                              {0.56, -0.006, 0}},
                             0.016, kTubeSeg);
  ScaleAxes(handle, 1, 1, 0.75);
  m.Append(handle);
  m.Append(Scaled(Sphere(0.021, 12, kTubeSeg), 1.2, 1.0, 0.75), At(0.565, -0.006, 0));
  RestAlongX(m);
  return Finish("axe", "axe lying flat: curved wooden handle, steel head with blade and poll", std::move(m),
                {0.646, 0.198, 0.036}, 1.6);
}

// Toiletry caddy (0.30 x 0.18 tray with a carrying handle) holding a shampoo
// bottle, a pump dispenser, a toothbrush mug with two brushes and a toothpaste
// tube standing on its cap.
ObjectModel MakeBathroomkit() {
  TriangleMesh m;
  constexpr double kL = 0.30, kW = 0.18, kWallH = 0.075, kWall = 0.006, kFloor = 0.008;
  // Tray: floor, four walls, a low divider and the handle (posts and grip).
  m.Append(Box({kL, kW, kFloor}), At(0, 0, kFloor / 2));
  for (double s : {-1.0, 1.0}) {
    m.Append(Box({kL, kWall, kWallH}), At(0, s * (kW - kWall) / 2, kWallH / 2));
    m.Append(Box({kWall, kW, kWallH}), At(s * (kL - kWall) / 2, 0, kWallH / 2));
    m.Append(Box({0.014, 0.022, 0.15}), At(s * 0.135, 0, 0.075));
  }
  m.Append(Box({kL - 0.01, 0.005, 0.05}), At(0, 0, 0.025));
  m.Append(CylinderBetween({-0.142, 0, 0.155}, {0.142, 0, 0.155}, 0.011, kTubeSeg));
  // Shampoo: oval bottle 60 x 37 mm, 0.17 m, with an oval flip cap.
  {
    TriangleMesh b = Revolve(
        {{0, 0}, {0.026, 0}, {0.028, 0.004}, {0.028, 0.14}, {0.024, 0.158}, {0.015, 0.168}, {0.012, 0.17}, {0, 0.17}},
        kRevSeg);
    b.Append(Revolve({{0, 0.165}, {0.016, 0.165}, {0.016, 0.187}, {0.014, 0.19}, {0, 0.19}}, kRevSeg));
    ScaleAxes(b, 1, 0.62, 1);
    m.Append(b, At(-0.07, 0.045, kFloor));
  }
  // Pump dispenser: 60 mm bottle, collar, stem and a head with a spout.
  {
    TriangleMesh b = Revolve(
        {{0, 0}, {0.028, 0}, {0.030, 0.003}, {0.030, 0.115}, {0.026, 0.125}, {0.014, 0.13}, {0, 0.13}}, kRevSeg);
    b.Append(Cylinder(0.016, 0.015, kTubeSeg), At(0, 0, 0.125));
    b.Append(Cylinder(0.005, 0.03, kSmallSeg), At(0, 0, 0.138));
    b.Append(Box({0.045, 0.018, 0.016}), At(0.012, 0, 0.172));
    b.Append(CylinderBetween({0.03, 0, 0.175}, {0.042, 0, 0.175}, 0.0035, kSmallSeg));
    m.Append(b, At(0.07, 0.045, kFloor));
  }
  // Toothbrush mug (70 mm, 0.10 m) with two brushes leaning out of it.
  {
    TriangleMesh c = Vessel({{0.032, 0}, {0.035, 0.003}, {0.035, 0.10}}, 0.003, 0.006, kRevSeg);
    for (int k = 0; k < 2; ++k) {
      const Mat3 R = k == 0 ? Ry(-0.2) * Rx(0.05) : Rx(0.2) * Ry(0.08);
      const Vec3 base = k == 0 ? Vec3(0.01, -0.005, 0.01) : Vec3(-0.008, 0.008, 0.01);
      TriangleMesh brush = Box({0.011, 0.006, 0.18});
      brush.Append(Box({0.012, 0.012, 0.026}), At(0, 0.008, 0.075));  // bristles
      c.Append(brush, MakePose(R, base + R * Vec3(0, 0, 0.09)));
    }
    m.Append(c, At(-0.07, -0.045, kFloor));
  }
  // Toothpaste tube standing on its cap: round at the cap, crimped flat on top.
  {
    TriangleMesh t = Cylinder(0.013, 0.02, kTubeSeg);
    t.Append(Loft(Ellipse(0.018, 0.018, 24), Ellipse(0.026, 0.0025, 24), 0.13), At(0, 0, 0.016));
    t.Append(Box({0.054, 0.006, 0.014}), At(0, 0, 0.146));
    m.Append(t, At(0.07, -0.045, kFloor));
  }
  return Finish("bathroomkit", "toiletry caddy with shampoo, pump bottle, toothbrush mug and toothpaste", std::move(m),
                {0.300, 0.180, 0.198}, 1.3);
}

// Closed cardboard box 0.40 x 0.30 x 0.30 with packing tape over the seam.
ObjectModel MakeBigbox() {
  TriangleMesh m;
  constexpr double kX = 0.40, kY = 0.30, kZ = 0.30;
  m.Append(GridBox({kX, kY, kZ}, {16, 12, 12}), At(0, 0, kZ / 2));
  // Tape (50 mm wide, 2 mm proud) along the top seam and 70 mm down each end.
  m.Append(Box({kX + 0.002, 0.05, 0.002}), At(0, 0, kZ));
  for (double s : {-1.0, 1.0}) m.Append(Box({0.002, 0.05, 0.07}), At(s * kX / 2, 0, kZ - 0.035));
  return Finish("bigbox", "closed cardboard box with tape on the top seam", std::move(m), {0.402, 0.300, 0.301}, 1.0);
}

// Plain 0.7 l bottle: 70 mm body, rounded shoulder, neck with a support ring,
// screw cap; 0.25 m tall.
ObjectModel MakeBottles() {
  TriangleMesh m;
  m.Append(Revolve({{0, 0},
                    {0.030, 0},
                    {0.034, 0.002},
                    {0.035, 0.006},
                    {0.035, 0.150},
                    {0.0345, 0.158},
                    {0.0325, 0.168},
                    {0.029, 0.178},
                    {0.024, 0.188},
                    {0.019, 0.196},
                    {0.0155, 0.203},
                    {0.014, 0.209},
                    {0.014, 0.213},
                    {0.0175, 0.214},
                    {0.0175, 0.217},
                    {0.014, 0.218},
                    {0.014, 0.230},
                    {0, 0.230}},
                   kRevSeg));
  m.Append(Revolve({{0, 0.222}, {0.0155, 0.222}, {0.0155, 0.248}, {0.0145, 0.25}, {0, 0.25}}, kRevSeg));
  return Finish("bottles", "plain bottle: body, shoulder, neck and screw cap", std::move(m), {0.070, 0.070, 0.250}, 0.5,
                true);
}

// Household broom lying flat: 1.0 m long; 0.26 m wide head block, bristle
// tufts fanning out to the tip, threaded socket, 23 mm handle with an end cap.
ObjectModel MakeBroom() {
  TriangleMesh m;
  // Bristles: 25 tufts along y, lofted from the block (x = 0.105) to the
  // tip, fanning out and of slightly uneven length.
  for (int k = 0; k < 25; ++k) {
    const double y = -0.12 + 0.01 * k;
    const double len = 0.100 + 0.005 * std::sin(1.7 * k);
    m.Append(
        Loft(Rect(-0.016, 0.016, y - 0.0055, y + 0.0055), Rect(-0.011, 0.011, 1.12 * y - 0.006, 1.12 * y + 0.006), len),
        At(Ry(-kPi / 2), 0.105, 0, 0));
  }
  m.Append(GridBox({0.05, 0.26, 0.042}, {2, 10, 2}), At(0.13, 0, 0));  // head block
  // Threaded socket: a ridged cone from the block to the handle.
  std::vector<Vec2> socket{{0, 0}};
  for (int i = 0; i <= 8; ++i) {
    const double z = 0.05 * i / 8, r = 0.019 - 0.005 * i / 8;
    socket.emplace_back(r, z);
    if (i < 8) socket.emplace_back(r + 0.0015, z + 0.05 / 16);
  }
  socket.emplace_back(0, 0.05);
  m.Append(Revolve(socket, kRevSeg), At(Ry(kPi / 2), 0.15, 0, 0));
  m.Append(CylinderBetween({0.17, 0, 0}, {0.975, 0, 0}, 0.0115, kRevSeg));  // handle
  m.Append(Revolve({{0, 0}, {0.0135, 0}, {0.0135, 0.01}, {0.010, 0.018}, {0, 0.019}}, kRevSeg),
           At(Ry(kPi / 2), 0.965, 0, 0));                                             // end cap
  m.Append(ArcTube(0.009, 0.0025, 0, 2 * kPi, 16, 8), At(Rx(kPi / 2), 0.986, 0, 0));  // hanging loop
  RestAlongX(m);
  return Finish("broom", "household broom lying flat: long handle, head block and bristles", std::move(m),
                {0.998, 0.281, 0.042}, 0.8);
}

// Scrubbing brush: 160 x 65 mm block on 27 bristle tufts with a handle rising
// at an angle from one end.
ObjectModel MakeBrush() {
  TriangleMesh m;
  constexpr int kTuftSeg = 10;
  m.Append(Prism(RoundedRect(0.16, 0.065, 0.02, 6), 0.026), At(0, 0, 0.020));  // block, 20-46 mm up
  // Tufts: 11 mm diameter, 24 mm long (2 mm inside the block), 3 rows of 9.
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 3; ++j)
      m.Append(Cylinder(0.0055, 0.024, kTuftSeg), At(-0.064 + 0.016 * i, -0.02 + 0.02 * j, 0));
  m.Append(Tube(Rounded({{0.05, 0, 0.036}, {0.09, 0, 0.052}, {0.20, 0, 0.092}}, 0.03, 4), 0.011, kTubeSeg));
  m.Append(Sphere(0.0135, 10, kTubeSeg), At(0.20, 0, 0.092));
  return Finish("brush", "scrubbing brush: bristle block with an angled handle", std::move(m), {0.294, 0.065, 0.105},
                0.25);
}

// Coffee mug: 82 mm diameter, 95 mm tall, 4 mm wall, loop handle.
ObjectModel MakeCups() {
  TriangleMesh m;
  m.Append(Vessel(
      {{0.037, 0}, {0.040, 0.002}, {0.041, 0.006}, {0.041, 0.030}, {0.041, 0.060}, {0.041, 0.093}, {0.040, 0.095}},
      0.004, 0.008, kRevSeg));
  m.Append(ArcTube(0.028, 0.0065, -kPi / 2, kPi / 2, 16, kSmallSeg), At(0.038, 0, 0.050));
  return Finish("cups", "coffee mug with a loop handle", std::move(m), {0.113, 0.082, 0.095}, 0.35);
}

// Garden pressure sprayer (5 l): 160 mm tank with a domed top, screw collar,
// pump rod with a T-handle, spray wand clipped to the side, hose to the valve.
ObjectModel MakeFlowerspray() {
  TriangleMesh m;
  m.Append(Revolve({{0, 0},
                    {0.074, 0},
                    {0.078, 0.004},
                    {0.080, 0.012},
                    {0.080, 0.250},
                    {0.077, 0.268},
                    {0.068, 0.285},
                    {0.052, 0.298},
                    {0.030, 0.305},
                    {0, 0.307}},
                   kRevSeg));
  m.Append(Revolve(
      {{0, 0.29}, {0.032, 0.29}, {0.032, 0.312}, {0.036, 0.312}, {0.036, 0.322}, {0.012, 0.324}, {0, 0.324}}, kRevSeg));
  m.Append(Cylinder(0.008, 0.07, kSmallSeg), At(0, 0, 0.32));                       // pump rod
  m.Append(Cylinder(0.014, 0.02, kSmallSeg), At(0, 0, 0.378));                      // handle hub
  m.Append(CylinderBetween({0, -0.055, 0.39}, {0, 0.055, 0.39}, 0.012, kTubeSeg));  // T-handle
  // Wand clipped to the tank side, nozzle on top, valve grip and lever below.
  constexpr double kWx = 0.094;
  m.Append(CylinderBetween({kWx, 0, 0.08}, {kWx, 0, 0.35}, 0.0055, kTubeSeg));
  m.Append(FrustumBetween({kWx, 0, 0.345}, {kWx + 0.006, 0, 0.375}, 0.006, 0.010, kTubeSeg));
  for (double z : {0.16, 0.30}) m.Append(Box({0.022, 0.014, 0.012}), At(0.086, 0, z));
  m.Append(Box({0.026, 0.024, 0.075}), At(kWx + 0.004, 0, 0.065));
  m.Append(Box({0.006, 0.016, 0.05}), At(Ry(0.15), kWx + 0.022, 0, 0.07));
  // Hose from the tank bottom, looping out on the table, to the valve grip.
  m.Append(Tube(Rounded({{0.06, -0.02, 0.03},
                         {0.10, -0.05, 0.02},
                         {0.15, -0.04, 0.02},
                         {0.15, 0.01, 0.03},
                         {0.12, 0.01, 0.045},
                         {0.098, 0.0, 0.045}},
                        0.02, 4),
                0.006, kSmallSeg));
  return Finish("flowerspray", "garden pressure sprayer: round tank, pump handle, wand and hose", std::move(m),
                {0.236, 0.160, 0.402}, 1.1);
}

// Jerry can (20 l): 0.34 x 0.165 x 0.40 body with rounded corners and the
// X-shaped stiffening ribs, a handle rail on top and a spout with a cap.
ObjectModel MakeGastank() {
  TriangleMesh m;
  constexpr double kX = 0.34, kY = 0.165, kZ = 0.40;
  m.Append(Prism(RoundedRect(kX, kZ, 0.025, 5, 0, kZ / 2), kY), At(Rx(kPi / 2), 0, kY / 2, 0));
  // X ribs on both side faces (3 mm proud).
  const double a = std::atan2(0.32, 0.26), len = std::hypot(0.32, 0.26);
  for (double s : {-1.0, 1.0})
    for (double t : {-1.0, 1.0}) m.Append(Box({len, 0.006, 0.03}), At(Ry(t * a), 0, s * kY / 2, kZ / 2));
  // Handle rail with a middle post.
  m.Append(Tube(
      Rounded({{-0.15, 0, kZ - 0.01}, {-0.13, 0, kZ + 0.045}, {0.04, 0, kZ + 0.045}, {0.06, 0, kZ - 0.01}}, 0.02, 5),
      0.012, kTubeSeg));
  m.Append(Box({0.02, 0.016, 0.05}), At(-0.045, 0, kZ + 0.02));
  // Spout neck tilted 30 degrees forward, cap and its lever.
  const Vec3 base(0.12, 0, kZ - 0.01), dir(std::sin(kPi / 6), 0, std::cos(kPi / 6));
  m.Append(CylinderBetween(base, base + 0.045 * dir, 0.02, kRevSeg));
  m.Append(FrustumBetween(base + 0.04 * dir, base + 0.065 * dir, 0.025, 0.023, kRevSeg));
  m.Append(Box({0.04, 0.012, 0.01}), At(Ry(kPi / 6), base.x() - 0.03, 0, base.z() + 0.05));
  return Finish("gastank", "jerry can: body with X ribs, top handle rail, spout with cap", std::move(m),
                {0.342, 0.171, 0.458}, 1.5);
}

// Tapered drinking glass: 60 mm base, 80 mm rim, 0.14 m, 3 mm wall, thick base.
ObjectModel MakeGlasses() {
  std::vector<Vec2> outer{{0.028, 0}, {0.0295, 0.0015}, {0.030, 0.004}};
  for (int i = 1; i <= 8; ++i) {
    const double z = 0.004 + (0.139 - 0.004) * i / 8;
    outer.emplace_back(0.030 + (0.040 - 0.030) * (z - 0.004) / (0.14 - 0.004), z);
  }
  outer.emplace_back(0.0398, 0.14);
  TriangleMesh m = Vessel(outer, 0.003, 0.014, kRevSeg);
  return Finish("glasses", "tapered drinking glass", std::move(m), {0.080, 0.080, 0.140}, 0.25, true);
}

// Jug with a loop handle (1.5 l): 100 mm body, shoulder, neck and cap, handle
// from the shoulder to the body on the +x side.
ObjectModel MakeHandlebottle() {
  TriangleMesh m;
  m.Append(Revolve({{0, 0},
                    {0.046, 0},
                    {0.050, 0.005},
                    {0.050, 0.090},
                    {0.050, 0.170},
                    {0.047, 0.190},
                    {0.040, 0.207},
                    {0.030, 0.222},
                    {0.022, 0.235},
                    {0.019, 0.245},
                    {0.019, 0.262},
                    {0, 0.262}},
                   kRevSeg));
  m.Append(Revolve({{0, 0.253}, {0.021, 0.253}, {0.021, 0.277}, {0.0195, 0.28}, {0, 0.28}}, kRevSeg));
  m.Append(Tube(Rounded({{0.025, 0, 0.228},
                         {0.075, 0, 0.214},
                         {0.094, 0, 0.185},
                         {0.094, 0, 0.125},
                         {0.072, 0, 0.100},
                         {0.035, 0, 0.095}},
                        0.02, 5),
                0.009, kTubeSeg));
  return Finish("handlebottle", "jug with a loop handle on the side, neck and cap", std::move(m), {0.153, 0.100, 0.280},
                1.0);
}

// Squat oval squeeze bottle of ranch dressing (90 x 63 mm, 0.18 m) with a
// wide flip-top cap (hinge at the back, lid tab at the front).
ObjectModel MakeHeavyranch() {
  TriangleMesh m;
  TriangleMesh body = Revolve({{0, 0},
                               {0.041, 0},
                               {0.045, 0.006},
                               {0.045, 0.060},
                               {0.045, 0.115},
                               {0.042, 0.130},
                               {0.034, 0.142},
                               {0.024, 0.150},
                               {0.022, 0.152},
                               {0, 0.152}},
                              kRevSeg);
  ScaleAxes(body, 1, 0.7, 1);
  m.Append(body);
  m.Append(Revolve({{0, 0.147}, {0.0245, 0.147}, {0.0245, 0.172}, {0.0235, 0.178}, {0, 0.178}}, kRevSeg));
  m.Append(Box({0.008, 0.018, 0.014}), At(-0.026, 0, 0.168));        // hinge
  m.Append(Box({0.008, 0.016, 0.004}), At(0.027, 0, 0.175));         // lid tab
  m.Append(Cylinder(0.006, 0.004, kSmallSeg), At(0.006, 0, 0.177));  // spout bump
  return Finish("heavyranch", "squat oval squeeze bottle with a flip-top cap", std::move(m), {0.090, 0.063, 0.181},
                0.5);
}

// Frying pan: 280 mm rim, 50 mm deep, 5 mm floor, 0.2 m flat handle rising
// 10 degrees, riveted on with a bracket.
ObjectModel MakePan() {
  TriangleMesh m;
  m.Append(Revolve({{0, 0},
                    {0.095, 0},
                    {0.102, 0.003},
                    {0.106, 0.008},
                    {0.120, 0.026},
                    {0.135, 0.045},
                    {0.140, 0.048},
                    {0.140, 0.050},
                    {0.136, 0.050},
                    {0.131, 0.046},
                    {0.116, 0.027},
                    {0.101, 0.009},
                    {0.094, 0.005},
                    {0, 0.005}},
                   kRevSeg));
  const double wall = std::atan2(0.029, 0.037);  // wall slope from vertical
  m.Append(Box({0.006, 0.034, 0.03}), At(Ry(wall), 0.1265 + 0.001 * std::cos(wall), 0, 0.035 - 0.001 * std::sin(wall)));
  TriangleMesh handle = Tube({{0, 0, 0}, {0.10, 0, 0}, {0.20, 0, 0}}, 0.012, kTubeSeg);
  ScaleAxes(handle, 1, 1.1, 0.6);
  handle.Append(Scaled(Sphere(0.015, 10, kTubeSeg), 1.3, 1.0, 0.6), At(0.20, 0, 0));
  m.Append(handle, At(Ry(-0.17), 0.128, 0, 0.036));
  return Finish("pan", "frying pan with a long handle", std::move(m), {0.484, 0.280, 0.079}, 1.2);
}

// Pipe lying on its side: 60 mm outer, 50 mm inner diameter, a 0.33 m run, a
// 90-degree bend of 70 mm radius and a 0.1 m run.
ObjectModel MakePipe() {
  Path path{{0, 0, 0}};
  for (const Vec3& p : Arc({0.33, 0.07, 0}, 0.07, Vec3::UnitX(), Vec3::UnitY(), -kPi / 2, 0, kSmallSeg))
    path.push_back(p);
  path.emplace_back(0.40, 0.17, 0);
  TriangleMesh m = HollowTube(path, 0.030, 0.025, kRevSeg);
  return Finish("pipe", "bent pipe lying on its side", std::move(m), {0.430, 0.200, 0.060}, 1.0);
}

// Round-point shovel lying on its back, 1.0 m: 0.23 m blade with a foot
// step, socket, 36 mm shaft, D-grip. The blade lies below the shaft axis.
ObjectModel MakeShovel() {
  TriangleMesh m;
  constexpr double kBladeZ = -0.026, kT = 0.003;  // blade underside, thickness
  Polygon blade{{0, 0}};
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{
           {0.008, 0.03}, {0.025, 0.06}, {0.05, 0.085}, {0.09, 0.105}, {0.15, 0.115}, {0.30, 0.115}})
    blade.emplace_back(x, -y);
  for (int i = static_cast<int>(blade.size()) - 1; i >= 1; --i) blade.emplace_back(blade[i].x(), -blade[i].y());
  m.Append(Prism(blade, kT), At(0, 0, kBladeZ));
  // Sides of the blade turned up 40 degrees from vertical (a shallow scoop).
  constexpr double kSideTilt = 0.7, kSideH = 0.035;
  for (double s : {-1.0, 1.0})
    m.Append(Box({0.18, 0.003, kSideH}), At(Rx(-s * kSideTilt), 0.21, s * (0.113 + 0.5 * kSideH * std::sin(kSideTilt)),
                                            kBladeZ + kT + 0.5 * kSideH * std::cos(kSideTilt)));
  m.Append(Box({0.02, 0.23, 0.012}), At(0.29, 0, kBladeZ + 0.006));             // foot step
  m.Append(Box({0.11, 0.05, 0.008}), At(0.27, 0, -0.02));                       // frog
  m.Append(FrustumBetween({0.22, 0, 0}, {0.40, 0, 0}, 0.021, 0.019, kRevSeg));  // socket
  m.Append(CylinderBetween({0.38, 0, 0}, {0.86, 0, 0}, 0.018, kRevSeg));        // shaft
  m.Append(DGrip(0.84, 0.018));
  RestAlongX(m);
  return Finish("shovel", "round-point shovel lying on its back: blade, shaft and D-grip", std::move(m),
                {0.980, 0.273, 0.048}, 2.2);
}

// Digging fork lying flat, 1.0 m: four square tines (13 mm, 0.27 m) bent
// down 6 degrees so that their points and the shaft end carry it, cross bar,
// shoulder, socket, shaft and D-grip.
ObjectModel MakeSpadefork() {
  TriangleMesh m;
  constexpr double kTineLen = 0.27, kDroop = 0.10;  // m, rad
  for (double y : {-0.081, -0.027, 0.027, 0.081})
    m.Append(Loft(Rect(-0.0065, 0.0065, -0.0065, 0.0065), Rect(-0.0025, 0.0025, -0.003, 0.003), kTineLen),
             At(Ry(-kPi / 2 - kDroop), kTineLen, y, 0));
  m.Append(Box({0.03, 0.20, 0.016}), At(0.285, 0, 0));  // cross bar
  m.Append(Loft(Rect(-0.007, 0.007, -0.09, 0.09), Rect(-0.012, 0.012, -0.02, 0.02), 0.08),
           At(Ry(kPi / 2), 0.29, 0, 0));                                         // shoulder
  m.Append(FrustumBetween({0.36, 0, 0}, {0.46, 0, 0}, 0.020, 0.0185, kRevSeg));  // socket
  m.Append(CylinderBetween({0.44, 0, 0}, {0.86, 0, 0}, 0.018, kRevSeg));         // shaft
  m.Append(DGrip(0.84, 0.018));
  RestAlongX(m);
  return Finish("spadefork", "digging fork lying flat: four tines, shaft and D-grip", std::move(m),
                {0.979, 0.200, 0.046}, 1.9);
}

// Trigger spray bottle (0.75 l): 78 mm round body, threaded collar, trigger
// head with nozzle and trigger lever, 0.26 m tall.
ObjectModel MakeSpraybottle() {
  TriangleMesh m;
  m.Append(Revolve({{0, 0},
                    {0.036, 0},
                    {0.039, 0.004},
                    {0.039, 0.080},
                    {0.039, 0.160},
                    {0.036, 0.172},
                    {0.028, 0.182},
                    {0.018, 0.188},
                    {0.0145, 0.190},
                    {0.0145, 0.205},
                    {0, 0.205}},
                   kRevSeg));
  m.Append(Revolve({{0, 0.195}, {0.0175, 0.195}, {0.0175, 0.218}, {0, 0.218}}, kTubeSeg));  // collar
  // Shroud: side profile (x, z) extruded 32 mm across y.
  m.Append(
      Prism({{-0.024, 0.215}, {0.048, 0.215}, {0.060, 0.232}, {0.060, 0.254}, {-0.012, 0.262}, {-0.026, 0.250}}, 0.032),
      At(Rx(kPi / 2), 0, 0.016, 0));
  m.Append(CylinderBetween({0.058, 0, 0.243}, {0.072, 0, 0.243}, 0.0065, kSmallSeg));  // nozzle
  m.Append(Box({0.008, 0.014, 0.014}), At(0.074, 0, 0.243));                           // nozzle cap
  TriangleMesh trigger =
      Tube(Rounded({{0.040, 0, 0.222}, {0.052, 0, 0.205}, {0.053, 0, 0.185}, {0.047, 0, 0.170}}, 0.01, 4), 0.0055,
           kSmallSeg);
  ScaleAxes(trigger, 1, 1.6, 1);
  m.Append(trigger);
  return Finish("spraybottle", "trigger spray bottle: round body, trigger head with nozzle", std::move(m),
                {0.117, 0.078, 0.262}, 0.55);
}

// Bulbous vase: 96 mm foot, 180 mm belly, narrow neck, flared lip, 0.28 m
// tall, 6 mm wall.
ObjectModel MakeVases() {
  std::vector<Vec2> outer{{0.045, 0}, {0.048, 0.004}};
  for (const Vec2& p : SmoothProfile({{0.004, 0.048},
                                      {0.03, 0.072},
                                      {0.08, 0.090},
                                      {0.13, 0.086},
                                      {0.18, 0.062},
                                      {0.22, 0.040},
                                      {0.255, 0.040},
                                      {0.277, 0.053}},
                                     22))
    if (p.y() > 0.0041) outer.push_back(p);
  outer.emplace_back(0.0535, 0.28);
  TriangleMesh m = Vessel(outer, 0.006, 0.016, kRevSeg);
  return Finish("vases", "bulbous vase with a narrow neck", std::move(m), {0.182, 0.182, 0.280}, 0.9, true);
}

// Watering can (5 l): 180 mm body, fill opening, spout rising at about 42
// degrees with a rose, and a loop handle from the top to the back.
ObjectModel MakeWatercan() {
  TriangleMesh m;
  constexpr double kR = 0.09;
  m.Append(Revolve({{0, 0},
                    {0.086, 0},
                    {kR, 0.004},
                    {kR, 0.100},
                    {kR, 0.200},
                    {0.086, 0.214},
                    {0.075, 0.226},
                    {0.050, 0.235},
                    {0, 0.238}},
                   kRevSeg));
  m.Append(Vessel({{0.035, 0.20}, {0.035, 0.25}}, 0.005, 0.215, kRevSeg), At(0.005, 0, 0));  // fill opening
  const Vec3 s0(0.06, 0, 0.04), s1(0.275, 0, 0.236);
  m.Append(FrustumBetween(s0, s1, 0.016, 0.009, kTubeSeg));  // spout
  const Vec3 dir = (s1 - s0).normalized();
  m.Append(FrustumBetween(s1 - 0.005 * dir, s1 + 0.03 * dir, 0.010, 0.026, kRevSeg));  // rose
  m.Append(Tube(Rounded({{0.03, 0, 0.22},
                         {0.01, 0, 0.288},
                         {-0.09, 0, 0.288},
                         {-0.125, 0, 0.24},
                         {-0.125, 0, 0.12},
                         {-0.08, 0, 0.07}},
                        0.035, 6),
                0.012, kTubeSeg));
  return Finish("watercan", "watering can: body, spout with rose, loop handle", std::move(m), {0.452, 0.180, 0.300},
                0.9);
}

// Wrecking bar (crowbar) lying flat: 19 mm hex bar, 0.6 m, a gooseneck claw
// at one end and a slightly bent chisel at the other.
ObjectModel MakeWreckbar() {
  TriangleMesh m;
  constexpr double kR = 0.0095;  // corner radius of the hex (19 mm across corners)
  // Claw tip back round the gooseneck (45 mm radius) to the straight bar,
  // then a 17-degree bend of 80 mm radius before the chisel.
  Path path = Arc({0.06, 0.045, 0}, 0.045, Vec3::UnitX(), Vec3::UnitY(), kPi / 3, 3 * kPi / 2, 24);
  for (int i = 1; i <= 22; ++i) path.emplace_back(0.06 + 0.54 * i / 22, 0, 0);  // straight bar
  for (const Vec3& p : Arc({0.60, 0.08, 0}, 0.08, Vec3::UnitX(), Vec3::UnitY(), -kPi / 2, -kPi / 2 + 0.3, 6))
    if (p.x() > 0.6001) path.push_back(p);
  m.Append(Tube(path, kR, 6));  // six segments: a hex bar lying on a flat
  // Flattened wedges at both ends, in the plane of the bar: the chisel and
  // the claw at the hook tip.
  auto wedge = [&](const Vec3& end, const Vec3& before, double len) {
    const Vec3 t = (end - before).normalized();
    m.Append(Loft(Rect(-0.007, 0.007, -0.008, 0.008), Rect(-0.0015, 0.0015, -0.011, 0.011), len),
             MakePose(Mat3(Rz(std::atan2(t.y(), t.x())) * Ry(kPi / 2)), end - 0.004 * t));
  };
  wedge(path.back(), path[path.size() - 2], 0.035);
  wedge(path[0], path[1], 0.028);
  return Finish("wreckbar", "wrecking bar lying flat: hex bar with a gooseneck claw and a chisel end", std::move(m),
                {0.651, 0.109, 0.016}, 1.4);
}

// Cordless 1/2" impact wrench standing on its battery: motor housing along
// x, hammer case, square anvil, pistol grip with trigger, battery pack.
ObjectModel MakeImpactwrench() {
  TriangleMesh m;
  constexpr double kAxisZ = 0.205, kR = 0.033;  // housing axis height, radius
  // Battery pack and the tool's foot.
  m.Append(Prism(RoundedRect(0.115, 0.080, 0.012, 4, 0.0025, 0), 0.065), At(0, 0, 0));
  m.Append(Prism(RoundedRect(0.09, 0.062, 0.01, 4, 0.005, 0), 0.022), At(0, 0, 0.063));
  // Grip raking back towards the bottom.
  m.Append(Loft(Ellipse(0.026, 0.019, 20, -0.012, 0), Ellipse(0.025, 0.019, 20, 0.008, 0), 0.11), At(0, 0, 0.08));
  // Motor housing with a rounded rear cap, hammer case, anvil.
  m.Append(CylinderBetween({-0.07, 0, kAxisZ}, {0.05, 0, kAxisZ}, kR, kRevSeg));
  m.Append(Scaled(Sphere(kR, 12, kRevSeg), 0.5, 1, 1), At(-0.07, 0, kAxisZ));
  m.Append(FrustumBetween({0.05, 0, kAxisZ}, {0.10, 0, kAxisZ}, 0.031, 0.024, kRevSeg));
  m.Append(CylinderBetween({0.095, 0, kAxisZ}, {0.106, 0, kAxisZ}, 0.011, kTubeSeg));
  m.Append(Box({0.02, 0.0127, 0.0127}), At(0.114, 0, kAxisZ));
  // Trigger and the forward/reverse button.
  m.Append(Box({0.012, 0.012, 0.026}), At(Ry(-0.2), 0.034, 0, 0.158));
  m.Append(CylinderBetween({0.012, -0.023, 0.165}, {0.012, 0.023, 0.165}, 0.005, kSmallSeg));
  return Finish("impactwrench", "cordless impact wrench: motor housing, pistol grip, battery, square anvil",
                std::move(m), {0.211, 0.080, 0.238}, 1.6);
}

}  // namespace

std::vector<ObjectModel> BuildBuiltinObjects() {
  std::vector<ObjectModel> models;
  models.push_back(MakeApples());
  models.push_back(MakeAxe());
  models.push_back(MakeBathroomkit());
  models.push_back(MakeBigbox());
  models.push_back(MakeBottles());
  models.push_back(MakeBroom());
  models.push_back(MakeBrush());
  models.push_back(MakeCups());
  models.push_back(MakeFlowerspray());
  models.push_back(MakeGastank());
  models.push_back(MakeGlasses());
  models.push_back(MakeHandlebottle());
  models.push_back(MakeHeavyranch());
  models.push_back(MakePan());
  models.push_back(MakePipe());
  models.push_back(MakeShovel());
  models.push_back(MakeSpadefork());
  models.push_back(MakeSpraybottle());
  models.push_back(MakeVases());
  models.push_back(MakeWatercan());
  models.push_back(MakeWreckbar());
  models.push_back(MakeImpactwrench());
  return models;
}

}  // namespace vantage
