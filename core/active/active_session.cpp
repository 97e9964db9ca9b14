#include "core/active/active_session.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/common/binary_io.h"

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

Status ActiveSession::ApplyClusters(const Pose3& X_WC, const std::vector<ClusterObservation>& clusters,
                                    std::vector<TrackedObject>& objects) const {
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
  return Status::Ok();
}

Result<ObserveOutcome> ActiveSession::Observe(const Pose3& X_WC, const PinholeCamera& camera,
                                              const std::vector<ClusterObservation>& clusters) {
  if (!IsValidPose(X_WC)) return InvalidArgument("observe: the camera pose X_WC is not a finite rigid transform");
  VANTAGE_RETURN_IF_ERROR(camera.Validate());
  for (size_t i = 0; i < clusters.size(); ++i) {
    const auto& c = clusters[i];
    const std::string at = "observe: clusters[" + std::to_string(i) + "]";
    if (!c.centroid_W.allFinite()) return InvalidArgument(at + ".centroid_W is not finite");
    if (c.psi < 0 || c.psi >= kNumOcclusionStates) return InvalidArgument(at + ".psi is not an occlusion state");
    for (const Vec3& p : c.footprint_W)
      if (!p.allFinite()) return InvalidArgument(at + ".footprint_W has a non-finite point");
    if (c.top_template < -1 || c.top_template >= model_->space().num_templates())
      return InvalidArgument(at + ".top_template " + std::to_string(c.top_template) +
                             " is not a template of the database (" + std::to_string(model_->space().num_templates()) +
                             ")");
  }
  // Work on copies; commit only when every update succeeded.
  std::vector<TrackedObject> objects = objects_;
  VANTAGE_RETURN_IF_ERROR(ApplyClusters(X_WC, clusters, objects));
  ObserveOutcome out;
  // The unseen-object rule (see the header).
  if (const TrackedObject* was = Find(current_)) {
    const auto now = std::find_if(objects.begin(), objects.end(), [&](const TrackedObject& o) { return o.id == was->id; });
    const Vec3 p_C = X_WC.inverse() * now->centroid_W;
    const auto uv = camera.Project(p_C);
    const bool in_view = p_C.z() > 0 && uv && uv->x() >= 0 && uv->y() >= 0 && uv->x() <= camera.width_px - 1 &&
                         uv->y() <= camera.height_px - 1;
    if (!now->decided && now->measurements == was->measurements && in_view) {
      ClusterObservation unseen;
      unseen.centroid_W = now->centroid_W;
      unseen.top_template = -1;
      unseen.psi = kFullyOccluded;
      VANTAGE_RETURN_IF_ERROR(ApplyClusters(X_WC, {unseen}, objects));
      out.unseen_object_id = was->id;
    }
  }
  for (const auto& o : objects) {
    const TrackedObject* old = Find(o.id);
    if (!old || old->measurements != o.measurements) out.updated_ids.push_back(o.id);
  }
  objects_ = std::move(objects);
  if (num_observations_ == 0) X_WC_first_ = X_WC;
  ++num_observations_;
  return out;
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
  // Line 22–25: no undecided object; look at the rest of the table: around
  // the objects seen, or where the first camera looked when it saw none.
  if (explored_ < options_.explore_views) {
    const Vec3 eye0 = X_WC_first_.translation();
    Vec3 centre = Vec3::Zero();
    if (!objects_.empty()) {
      for (const auto& o : objects_) centre += o.centroid_W;
      centre /= static_cast<double>(objects_.size());
    } else {
      // The first camera's optical axis (+z) meets the table plane z = 0 ahead
      // of it, or, looking up or level, the point default_radius_m ahead.
      const Vec3 axis = X_WC_first_.linear().col(2);
      const double t = axis.z() < -1e-3 ? -eye0.z() / axis.z() : options_.default_radius_m;
      centre = eye0 + std::min(t, options_.max_radius_m) * axis;
    }
    const Vec3 d0 = eye0 - centre;
    const double azimuth0 = std::atan2(d0.y(), d0.x());
    const double distance = std::clamp(d0.norm(), options_.min_radius_m, options_.max_radius_m);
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

namespace {
constexpr const char* kSnapshotMagic = "vantage-active-session";
constexpr std::int32_t kSnapshotVersion = 1;
}  // namespace

std::string ActiveSession::Snapshot() const {
  std::ostringstream out(std::ios::binary);
  BinaryWriter w(out);
  w.String(kSnapshotMagic);
  w.Pod(kSnapshotVersion);
  w.Pod<std::uint64_t>(objects_.size());
  for (const auto& o : objects_) {
    w.Pod<std::int32_t>(o.id);
    w.Pod(o.centroid_W);
    w.Vector(o.belief);
    std::vector<std::uint8_t> visited(o.visited.begin(), o.visited.end());
    w.Vector(visited);
    w.Pod<std::int32_t>(o.measurements);
    w.Pod<std::uint8_t>(o.decided);
    w.Pod<std::int32_t>(o.decision);
    w.Pod(o.decision_probability);
    w.Pod<std::int32_t>(o.last_view);
    w.Pod(o.radius_m);
    std::vector<std::int32_t> cells;
    for (const auto& [x, y] : o.cells) cells.insert(cells.end(), {x, y});
    w.Vector(cells);
  }
  w.Pod<std::int32_t>(current_);
  w.Pod<std::int32_t>(num_observations_);
  w.Pod<std::int32_t>(explored_);
  w.Pod(X_WC_first_.matrix());
  std::ostringstream engine;
  engine << rng_;
  w.String(engine.str());
  return out.str();
}

Status ActiveSession::Restore(const std::string& bytes) {
  std::istringstream in(bytes, std::ios::binary);
  BinaryReader r(in, 1u << 24);
  const auto bad = [](const std::string& why) { return DataLoss("active session snapshot: " + why); };
  if (r.String() != kSnapshotMagic) return bad("not an active session snapshot");
  if (const auto v = r.Pod<std::int32_t>(); v != kSnapshotVersion)
    return bad("format version " + std::to_string(v) + ", this build reads " + std::to_string(kSnapshotVersion));
  const int n_hyp = model_->hypotheses().size(), n_views = model_->views().size();
  const auto n_objects = r.Pod<std::uint64_t>();
  if (!r.ok() || n_objects > 100000) return bad("truncated or corrupt");
  std::vector<TrackedObject> objects(n_objects);
  for (auto& o : objects) {
    o.id = r.Pod<std::int32_t>();
    o.centroid_W = r.Pod<Vec3>();
    o.belief = r.Vector<double>();
    const auto visited = r.Vector<std::uint8_t>();
    o.visited.assign(visited.begin(), visited.end());
    o.measurements = r.Pod<std::int32_t>();
    o.decided = r.Pod<std::uint8_t>() != 0;
    o.decision = r.Pod<std::int32_t>();
    o.decision_probability = r.Pod<double>();
    o.last_view = r.Pod<std::int32_t>();
    o.radius_m = r.Pod<double>();
    const auto cells = r.Vector<std::int32_t>();
    if (!r.ok()) return bad("truncated or corrupt");
    if (cells.size() % 2) return bad("an odd number of cell coordinates");
    for (size_t i = 0; i < cells.size(); i += 2) o.cells.insert({cells[i], cells[i + 1]});
    if (static_cast<int>(o.belief.size()) != n_hyp || static_cast<int>(o.visited.size()) != n_views)
      return bad("object " + std::to_string(o.id) + " has " + std::to_string(o.belief.size()) + " hypotheses and " +
                 std::to_string(o.visited.size()) + " views; the session's model has " + std::to_string(n_hyp) +
                 " and " + std::to_string(n_views));
    if (o.decision < -1 || o.decision >= n_hyp || o.last_view < -1 || o.last_view >= n_views)
      return bad("object " + std::to_string(o.id) + " has a decision or view out of range");
  }
  const int current = r.Pod<std::int32_t>();
  const int num_observations = r.Pod<std::int32_t>();
  const int explored = r.Pod<std::int32_t>();
  const Eigen::Matrix4d first = r.Pod<Eigen::Matrix4d>();
  const std::string engine_text = r.String();
  if (!r.ok()) return bad("truncated or corrupt");
  RandomEngine engine;
  std::istringstream engine_in(engine_text);
  engine_in >> engine;
  if (engine_in.fail()) return bad("the random engine's state does not parse");
  objects_ = std::move(objects);
  current_ = current;
  num_observations_ = num_observations;
  explored_ = explored;
  X_WC_first_.matrix() = first;
  rng_ = engine;
  return Status::Ok();
}

}  // namespace vantage
