#include "core/active/active_session.h"

#include <algorithm>
#include <cmath>

namespace vantage {

Status ActiveSessionOptions::Validate() const {
  if (!(association_radius_m > 0)) return InvalidArgument("session.association_radius_m must be > 0");
  if (!(min_overlap_fraction > 0 && min_overlap_fraction <= 1))
    return InvalidArgument("session.min_overlap_fraction must be in (0, 1]");
  if (!(grid_cell_m > 0)) return InvalidArgument("session.grid_cell_m must be > 0");
  if (!(min_radius_m > 0 && min_radius_m <= default_radius_m && default_radius_m <= max_radius_m))
    return InvalidArgument("session: need 0 < min_radius_m <= default_radius_m <= max_radius_m");
  if (explore_views < 0) return InvalidArgument("session.explore_views must be >= 0");
  if (max_steps_per_object < 0) return InvalidArgument("session.max_steps_per_object must be >= 0");
  return Status::Ok();
}

Result<ActiveSession> ActiveSession::Create(const ObservationModel& model, const ViewPolicy& policy,
                                            const ActiveSessionOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  ActiveSession s;
  s.model_ = &model;
  s.policy_ = &policy;
  s.options_ = options;
  s.rng_ = MakeEngine(options.seed, 0xac71e);
  return s;
}

const TrackedObject* ActiveSession::Find(int id) const {
  for (const auto& o : objects_)
    if (o.id == id) return &o;
  return nullptr;
}

std::set<std::pair<int, int>> ActiveSession::CellsOf(const ClusterObservation& c) const {
  auto cell = [&](const Vec3& p) {
    return std::pair<int, int>{static_cast<int>(std::floor(p.x() / options_.grid_cell_m)),
                               static_cast<int>(std::floor(p.y() / options_.grid_cell_m))};
  };
  std::set<std::pair<int, int>> cells;
  for (const Vec3& p : c.footprint_W)
    if (p.allFinite()) cells.insert(cell(p));
  if (cells.empty()) cells.insert(cell(c.centroid_W));
  return cells;
}

int ActiveSession::Associate(const ClusterObservation& c, const std::set<std::pair<int, int>>& cells,
                             const std::vector<TrackedObject>& objects) const {
  int best = -1;
  int best_overlap = 0;
  for (const auto& o : objects) {
    int overlap = 0;
    for (const auto& [x, y] : cells) {
      bool hit = false;
      for (int dx = -1; dx <= 1 && !hit; ++dx)
        for (int dy = -1; dy <= 1 && !hit; ++dy) hit = o.cells.count({x + dx, y + dy}) > 0;
      overlap += hit;
    }
    if (overlap > best_overlap) best_overlap = overlap, best = o.id;
  }
  if (best >= 0 && best_overlap >= std::max(1.0, options_.min_overlap_fraction * static_cast<double>(cells.size())))
    return best;
  best = -1;
  double best_d = options_.association_radius_m;
  for (const auto& o : objects) {
    const double d = (o.centroid_W.head<2>() - c.centroid_W.head<2>()).norm();
    if (d <= best_d) best_d = d, best = o.id;
  }
  return best;
}

Status ActiveSession::Observe(const Pose3& X_WC, const std::vector<ClusterObservation>& clusters) {
  if (!IsValidPose(X_WC)) return InvalidArgument("observe: the camera pose X_WC is not a finite rigid transform");
  for (size_t i = 0; i < clusters.size(); ++i) {
    const auto& c = clusters[i];
    const std::string at = "observe: clusters[" + std::to_string(i) + "]";
    if (!c.centroid_W.allFinite()) return InvalidArgument(at + ".centroid_W is not finite");
    if (c.psi < 0 || c.psi >= kNumOcclusionStates) return InvalidArgument(at + ".psi is not an occlusion state");
    for (const Vec3& p : c.footprint_W)
      if (!p.allFinite()) return InvalidArgument(at + ".footprint_W has a non-finite point");
    if (c.top_template < -1 || c.top_template >= model_->space().num_templates())
      return InvalidArgument(at + ".top_template " + std::to_string(c.top_template) + " is not a template of the database (" +
                             std::to_string(model_->space().num_templates()) + ")");
  }
  // Work on copies; commit only when every update succeeded.
  std::vector<TrackedObject> objects = objects_;
  const int n_views = model_->views().size();
  const Vec3 eye_W = X_WC.translation();
  for (const auto& c : clusters) {
    const auto cells = CellsOf(c);
    int id = Associate(c, cells, objects);
    if (id < 0) {
      TrackedObject o;
      o.id = objects.empty() ? 1 : objects.back().id + 1;
      o.centroid_W = c.centroid_W;
      o.belief = UniformBelief(model_->hypotheses().size());
      o.visited.assign(n_views, false);
      objects.push_back(o);
      id = o.id;
    }
    TrackedObject* obj = nullptr;
    for (auto& o : objects)
      if (o.id == id) obj = &o;
    obj->cells.insert(cells.begin(), cells.end());
    if (obj->decided) continue;
    // Running mean of the centroid (it moves as more of the object is seen).
    obj->centroid_W = (obj->centroid_W * obj->measurements + c.centroid_W) / (obj->measurements + 1.0);
    const Vec3 to_camera = eye_W - c.centroid_W;
    const double distance = to_camera.norm();
    if (!(distance > 1e-6)) return InvalidArgument("observe: the camera is at an object's centroid");
    int z = model_->space().no_detection();
    if (c.top_template >= 0) z = model_->space().FromTemplate(c.top_template);
    const auto likelihood = model_->Likelihoods(z, to_camera / distance, X_WC.linear(), c.psi);
    VANTAGE_ASSIGN_OR_RETURN(obj->belief, BayesUpdate(obj->belief, likelihood));
    const int view = model_->views().Nearest(to_camera);
    obj->visited[view] = true;
    obj->last_view = view;
    obj->radius_m = std::clamp(distance, options_.min_radius_m, options_.max_radius_m);
    ++obj->measurements;
  }
  objects_ = std::move(objects);
  if (num_observations_ == 0) first_camera_W_ = eye_W;
  ++num_observations_;
  return Status::Ok();
}

Result<NextView> ActiveSession::NextBestView() {
  if (num_observations_ == 0) return FailedPrecondition("next best view: the session has no observation yet");
  NextView out;
  const int max_steps = options_.max_steps_per_object > 0 ? options_.max_steps_per_object : model_->views().size();
  for (;;) {
    if (current_ < 0) {
      // Line 19–20: the undecided object most likely to be of interest.
      const int none = model_->hypotheses().not_of_interest();
      double best = -1;
      for (const auto& o : objects_)
        if (!o.decided && o.measurements > 0 && 1.0 - o.belief[none] > best) best = 1.0 - o.belief[none], current_ = o.id;
    }
    if (current_ < 0) break;
    TrackedObject& obj = *std::find_if(objects_.begin(), objects_.end(),
                                       [&](const TrackedObject& o) { return o.id == current_; });
    const PolicyInput in{obj.last_view, &obj.belief, &obj.visited, obj.measurements};
    PolicyAction a = policy_->Next(in, rng_);
    if (!a.decide && obj.measurements >= max_steps) a = DecideNow(*model_, obj.belief);
    if (a.decide) {  // line 30–31
      obj.decided = true;
      obj.decision = a.hypothesis;
      obj.decision_probability = obj.belief[a.hypothesis];
      out.decided_now.push_back(obj.id);
      current_ = -1;
      continue;
    }
    out.kind = NextView::Kind::kMove;
    out.object_id = obj.id;
    out.view = a.view;
    out.X_WC = model_->views().CameraPose(a.view, obj.centroid_W, obj.radius_m);
    return out;
  }
  // Line 22–25: no undecided object; look at the rest of the table.
  if (explored_ < options_.explore_views && !objects_.empty()) {
    Vec3 centre = Vec3::Zero();
    for (const auto& o : objects_) centre += o.centroid_W;
    centre /= static_cast<double>(objects_.size());
    const Vec3 d0 = first_camera_W_ - centre;
    const double azimuth0 = std::atan2(d0.y(), d0.x());
    const double distance = std::clamp(Vec3(d0.x(), d0.y(), d0.z()).norm(), options_.min_radius_m, options_.max_radius_m);
    const double az = azimuth0 + 2 * 3.141592653589793 * (explored_ + 1) / (options_.explore_views + 1);
    const double el = options_.explore_elevation_rad;
    const Vec3 eye = centre + distance * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    ++explored_;
    out.kind = NextView::Kind::kExplore;
    out.X_WC = LookAt(eye, centre, Vec3::UnitZ());
    return out;
  }
  out.kind = NextView::Kind::kDone;
  return out;
}

std::vector<std::uint8_t> ClusterMask(const std::vector<Eigen::Vector3f>& points_C, const PinholeCamera& camera,
                                      int splat_px) {
  std::vector<std::uint8_t> mask(static_cast<size_t>(camera.pixel_count()), 0);
  for (const auto& p : points_C) {
    const auto uv = camera.Project(p.cast<double>());
    if (!uv) continue;
    const int u0 = static_cast<int>(std::floor((*uv).x())), v0 = static_cast<int>(std::floor((*uv).y()));
    for (int dv = -splat_px; dv <= splat_px; ++dv)
      for (int du = -splat_px; du <= splat_px; ++du) {
        const int u = u0 + du, v = v0 + dv;
        if (u >= 0 && v >= 0 && u < camera.width_px && v < camera.height_px) mask[v * camera.width_px + u] = 1;
      }
  }
  return mask;
}

}  // namespace vantage
