#pragma once
// View spheres: viewpoints on a sphere of radius ρ around an object, each a
// camera looking at the centre (dissertation sec. 4.2 for templates, sec. 5.4
// for the observation model, sec. 5.5 for planning).
//
// Points come from the spherical Fibonacci lattice
//   z_i = 1 − (2i + 1)/N,  φ_i = 2π i / Φ  (Φ the golden ratio),
// whose points are near-uniform: every point has a nearest neighbour at an angle
// of at least kFibonacciMinAngleFactor · sqrt(4π / N) (checked in the tests for
// N = 8..2000), i.e. no two viewpoints nearly coincide.

#include <vector>

#include "core/common/status.h"
#include "core/geometry/pose.h"

namespace vantage {

// Lower bound, as a fraction of the ideal spacing sqrt(4π/N), on the minimum
// pairwise angle of the Fibonacci lattice (the hemisphere variant included).
inline constexpr double kFibonacciMinAngleFactor = 0.6;

struct ViewSphereOptions {
  int num_viewpoints = 48;        // N (48 for templates, 128 fine, 42 planning)
  double radius_m = 1.0;          // ρ, metres
  bool upper_hemisphere = false;  // only directions with z > min_elevation
  double min_elevation_rad = 0.0; // lowest elevation above the equator (hemisphere only)
  int neighbours = 6;             // k for the k-nearest-neighbour movement graph
  Vec3 up_O = Vec3::UnitZ();      // "up" of the object frame, for camera roll
  Status Validate() const;
};

// One viewpoint: unit direction from the centre and the camera pose X_OC of a
// camera at centre + ρ·direction looking at the centre.
struct Viewpoint {
  Vec3 direction_O;
  Pose3 X_OC;
};

class ViewSphere {
 public:
  static Result<ViewSphere> Create(const ViewSphereOptions& options);

  const ViewSphereOptions& options() const { return options_; }
  int size() const { return static_cast<int>(viewpoints_.size()); }
  const Viewpoint& viewpoint(int i) const { return viewpoints_[i]; }
  const std::vector<Viewpoint>& viewpoints() const { return viewpoints_; }

  // Great-circle distance between two viewpoints, metres (ρ · angle).
  double GreatCircleDistance(int i, int j) const;
  // Index of the viewpoint closest in direction to dir_O.
  int Nearest(const Vec3& dir_O) const;

  // Movement graph: symmetrised k-nearest neighbours; edge weight = great-circle
  // distance in metres. adjacency()[i] lists (j, weight).
  const std::vector<std::vector<std::pair<int, double>>>& adjacency() const { return adjacency_; }

 private:
  ViewSphereOptions options_;
  std::vector<Viewpoint> viewpoints_;
  std::vector<std::vector<std::pair<int, double>>> adjacency_;
};

// N near-uniform unit directions (spherical Fibonacci lattice). With
// upper_hemisphere, N directions spread over the cap z >= sin(min_elevation).
std::vector<Vec3> FibonacciDirections(int n, bool upper_hemisphere = false, double min_elevation_rad = 0.0);

// All-pairs shortest path lengths over a weighted undirected graph
// (Floyd–Warshall, O(V^3)); +inf where unreachable. next[i][j] is the first
// vertex after i on a shortest path to j (−1 if none), for path reconstruction.
struct AllPairsPaths {
  std::vector<std::vector<double>> cost;
  std::vector<std::vector<int>> next;
  std::vector<int> Path(int from, int to) const;  // vertices from..to, empty if unreachable
};
AllPairsPaths FloydWarshall(const std::vector<std::vector<std::pair<int, double>>>& adjacency);

// Single-source shortest path lengths (Dijkstra); used to cross-check.
std::vector<double> Dijkstra(const std::vector<std::vector<std::pair<int, double>>>& adjacency, int source);

// True when every vertex is reachable from vertex 0.
bool IsConnected(const std::vector<std::vector<std::pair<int, double>>>& adjacency);

}  // namespace vantage
