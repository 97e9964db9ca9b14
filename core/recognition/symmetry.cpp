#include "core/recognition/symmetry.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "core/common/random.h"
#include "core/recognition/point_index.h"

namespace vantage {
namespace {

constexpr double kPi = std::numbers::pi;

Mat3 AxisRotation(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

// Mean distance from the moved query points to the reference surface.
class SymmetryTester {
 public:
  SymmetryTester(const TriangleMesh& mesh, const SymmetryOptions& o)
      : reference_(SampleSurface(mesh, o.reference_samples, DeriveSeed(o.seed, 1)).points_m),
        query_(SampleSurface(mesh, o.query_samples, DeriveSeed(o.seed, 2)).points_m) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& p : reference_.points()) sum += p.cast<double>();
    centre_ = sum / std::max(1, reference_.size());
    tolerance_m_ = std::max(o.min_tolerance_m, o.tolerance_fraction * mesh.Diameter());
    quantile_ = o.quantile;
  }
  const Vec3& centre() const { return centre_; }
  const std::vector<Eigen::Vector3f>& reference_points() const { return reference_.points(); }
  double tolerance_m() const { return tolerance_m_; }

  // The given quantile of the distances from the moved query points to the
  // reference surface; stops early, returning infinity, once more than the
  // allowed share of points is beyond `stop_beyond_m`.
  double QuantileDistance(const Mat3& R, double stop_beyond_m) const {
    const Eigen::Matrix3f Rf = R.cast<float>();
    const Eigen::Vector3f c = centre_.cast<float>();
    const size_t allowed = static_cast<size_t>((1.0 - quantile_) * static_cast<double>(query_.size()));
    const float stop_sq = static_cast<float>(stop_beyond_m * stop_beyond_m);
    std::vector<float> d;
    d.reserve(query_.size());
    size_t beyond = 0;
    for (const auto& q : query_) {
      const float dsq = reference_.Nearest(Rf * (q - c) + c).second;
      d.push_back(dsq);
      if (dsq > stop_sq && ++beyond > allowed) return std::numeric_limits<double>::infinity();
    }
    if (d.empty()) return 0.0;
    const size_t k = std::min(d.size() - 1, static_cast<size_t>(quantile_ * static_cast<double>(d.size())));
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
    return std::sqrt(d[k]);
  }
  bool Passes(const Mat3& R) const { return QuantileDistance(R, tolerance_m_) <= tolerance_m_; }

 private:
  PointIndex reference_;
  std::vector<Eigen::Vector3f> query_;
  Vec3 centre_ = Vec3::Zero();
  double tolerance_m_ = 0;
  double quantile_ = 0.95;
};

// Turns `axis` in small steps (2° down to 0.25°) while the distance quantile
// of the rotation by `angle` about it falls.
Vec3 RefineAxis(const SymmetryTester& t, Vec3 axis, double angle, double* score) {
  const double wide = 5 * t.tolerance_m();
  double best = t.QuantileDistance(AxisRotation(axis, angle), wide);
  *score = best;
  if (best <= t.tolerance_m()) return axis;  // passes as it is: do not chase sampling noise
  for (double step_deg : {2.0, 1.0, 0.5, 0.25}) {
    for (bool improved = true; improved;) {
      improved = false;
      const Vec3 u = axis.unitOrthogonal(), v = axis.cross(u);
      for (const Vec3 dir : {Vec3(u), Vec3(-u), Vec3(v), Vec3(-v)}) {
        const Vec3 candidate = (axis + std::tan(step_deg * kPi / 180) * dir).normalized();
        const double sc = t.QuantileDistance(AxisRotation(candidate, angle), wide);
        if (sc < best) best = sc, axis = candidate, improved = true;
      }
    }
  }
  *score = best;
  return axis;
}

bool SameRotation(const Mat3& a, const Mat3& b) { return RotationAngle(a, b) < 3.0 * kPi / 180; }

void AddUnique(std::vector<Mat3>& set, const Mat3& R) {
  for (const Mat3& s : set)
    if (SameRotation(s, R)) return;
  set.push_back(R);
}

std::vector<Vec3> CandidateAxes(const SymmetryTester& t, const SymmetryOptions& o) {
  std::vector<Vec3> axes = {Vec3::UnitZ()};
  const int steps = std::max(1, static_cast<int>(std::lround(180.0 / o.horizontal_step_deg)));
  for (int k = 0; k < steps; ++k) {
    const double a = kPi * k / steps;
    axes.emplace_back(std::cos(a), std::sin(a), 0.0);
  }
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : t.reference_points()) {
    const Vec3 d = p.cast<double>() - t.centre();
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  for (int i = 0; i < 3; ++i) {
    const Vec3 a = eig.eigenvectors().col(i).normalized();
    bool dup = false;
    for (const Vec3& b : axes) dup |= std::abs(a.dot(b)) > 0.9995;
    if (!dup) axes.push_back(a);
  }
  return axes;
}

}  // namespace

std::string ModelSymmetry::Describe() const {
  if (spherical) return "spherical";
  char buf[160];
  const int discrete = static_cast<int>(rotations.size());
  if (continuous) {
    std::snprintf(buf, sizeof buf, "continuous about (%.2f, %.2f, %.2f)%s", axis_O.x(), axis_O.y(), axis_O.z(),
                  discrete > 1 ? " + flip" : "");
    return buf;
  }
  if (discrete <= 1) return "none";
  std::snprintf(buf, sizeof buf, "%d rotations", discrete);
  return buf;
}

std::vector<Pose3> ModelSymmetry::Motions(int continuous_steps) const {
  std::vector<Mat3> Rs;
  if (spherical) {
    // Rotations spread over SO(3): a deterministic grid of axis-angle pairs.
    const int n = std::max(2, continuous_steps);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const double z = -1 + 2.0 * (i + 0.5) / n, phi = 2 * kPi * (i * 0.618034);
        const Vec3 axis(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
        Rs.push_back(AxisRotation(axis, 2 * kPi * j / n));
      }
  } else if (continuous) {
    for (const Mat3& R : rotations)
      for (int k = 0; k < std::max(1, continuous_steps); ++k) Rs.push_back(AxisRotation(axis_O, 2 * kPi * k / continuous_steps) * R);
  } else {
    Rs = rotations;
  }
  std::vector<Pose3> out;
  out.reserve(Rs.size());
  for (const Mat3& R : Rs) out.push_back(MakePose(R, centre_O - R * centre_O));
  return out;
}

ModelSymmetry FindSymmetry(const TriangleMesh& mesh_O, const SymmetryOptions& o) {
  const SymmetryTester t(mesh_O, o);
  ModelSymmetry sym;
  sym.centre_O = t.centre();
  if (!(t.tolerance_m() > 0)) return sym;  // no tolerance: no symmetry
  const std::vector<Vec3> axes = CandidateAxes(t, o);
  // Angles unrelated to any small n-fold order.
  const double kContinuousAngles[] = {0.41, 1.23, 2.71};
  std::vector<Vec3> continuous_axes;
  std::vector<Mat3> generators;
  // A candidate within `wide` of passing gets its axis refined, then tested.
  const double wide = 5 * t.tolerance_m();
  struct Found {
    Vec3 axis;
    int order;  // 0: continuous
    double score;
  };
  std::vector<Found> found;
  for (const Vec3& axis0 : axes) {
    double sc = t.QuantileDistance(AxisRotation(axis0, kContinuousAngles[0]), wide);
    if (sc <= wide) {
      const Vec3 axis = RefineAxis(t, axis0, kContinuousAngles[0], &sc);
      bool continuous = sc <= t.tolerance_m();
      for (double a : kContinuousAngles) continuous = continuous && t.Passes(AxisRotation(axis, a));
      if (continuous) {
        found.push_back({axis, 0, sc});
        continue;
      }
    }
    for (int n = o.max_order; n >= 2; --n) {
      sc = t.QuantileDistance(AxisRotation(axis0, 2 * kPi / n), wide);
      if (sc > wide) continue;
      const Vec3 axis = RefineAxis(t, axis0, 2 * kPi / n, &sc);
      if (sc <= t.tolerance_m()) {
        found.push_back({axis, n, sc});
        break;
      }
    }
  }
  // Neighbouring candidates refine to the same axis: keep the best of each.
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) { return a.score < b.score; });
  std::vector<Found> kept;
  for (const Found& f : found) {
    bool dup = false;
    for (const Found& k : kept) dup |= k.order == f.order && std::abs(k.axis.dot(f.axis)) > std::cos(3 * kPi / 180);
    if (!dup) kept.push_back(f);
  }
  for (const Found& f : kept) {
    if (f.order == 0) {
      bool dup = false;
      for (const Vec3& a : continuous_axes) dup |= std::abs(a.dot(f.axis)) > std::cos(3 * kPi / 180);
      if (!dup) continuous_axes.push_back(f.axis);
    } else {
      generators.push_back(AxisRotation(f.axis, 2 * kPi / f.order));
    }
  }
  if (continuous_axes.size() >= 2) {
    sym.spherical = true;
    return sym;
  }
  if (continuous_axes.size() == 1) {
    sym.continuous = true;
    sym.axis_O = continuous_axes.front();
    // One flip perpendicular to the axis, if any: the rest follow by turning.
    for (const Mat3& g : generators) {
      const Eigen::AngleAxisd aa(g);
      if (std::abs(aa.axis().dot(sym.axis_O)) < 0.05 && std::abs(aa.angle() - kPi) < 1e-6) {
        sym.rotations.push_back(g);
        break;
      }
    }
    return sym;
  }
  // Close the discrete generators into a group (capped), keeping elements
  // that still pass (products of near-symmetries may drift out).
  constexpr size_t kMaxGroup = 64;
  std::vector<Mat3>& group = sym.rotations;
  for (const Mat3& g : generators) AddUnique(group, g);
  for (bool grew = true; grew && group.size() < kMaxGroup;) {
    grew = false;
    const std::vector<Mat3> current = group;
    for (const Mat3& a : current)
      for (const Mat3& b : current) {
        const Mat3 ab = a * b;
        bool known = false;
        for (const Mat3& s : group) known |= SameRotation(s, ab);
        if (known || group.size() >= kMaxGroup || !t.Passes(ab)) continue;
        group.push_back(ab);
        grew = true;
      }
  }
  return sym;
}

double MssdError(const std::vector<Eigen::Vector3f>& points_O, const std::vector<Pose3>& motions, const Pose3& X_est,
                 const Pose3& X_true) {
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Isometry3f E = X_est.cast<float>();
  const std::vector<Pose3> identity{Pose3::Identity()};
  for (const Pose3& S : motions.empty() ? identity : motions) {
    const Eigen::Isometry3f T = (X_true * S).cast<float>();
    double worst = 0;
    for (const auto& p : points_O) {
      worst = std::max(worst, static_cast<double>((E * p - T * p).norm()));
      if (worst >= best) break;
    }
    best = std::min(best, worst);
  }
  return best;
}

double SymmetricRotationError(const std::vector<Pose3>& motions, const Pose3& X_est, const Pose3& X_true) {
  double best = RotationAngle(X_est.linear(), X_true.linear());
  for (const Pose3& S : motions) best = std::min(best, RotationAngle(X_est.linear(), X_true.linear() * S.linear()));
  return best;
}

double SymmetricOriginDistance(const std::vector<Pose3>& motions, const Pose3& X_est, const Pose3& X_true) {
  double best = (X_est.translation() - X_true.translation()).norm();
  for (const Pose3& S : motions) best = std::min(best, (X_est.translation() - (X_true * S).translation()).norm());
  return best;
}

}  // namespace vantage
