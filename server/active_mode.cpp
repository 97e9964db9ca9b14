#include "server/active_mode.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "core/active/policies.h"
#include "server/proto_convert.h"
#include "server/rpc_scope.h"
#include "server/view_input.h"

namespace vantage::server {
namespace {

constexpr const char* kWorld = "world";
constexpr std::uint32_t kMaxBins = 360;

std::string KnownModels(const RecognitionDatabase& db) {
  std::string known;
  for (const auto& m : db.models()) known += (known.empty() ? "" : ", ") + m.name;
  return known;
}

Result<PolicyKind> DecodePolicy(int p) {
  switch (p) {
    case v1::VIEW_POLICY_UNSPECIFIED:
    case v1::VIEW_POLICY_NON_MYOPIC:
      return PolicyKind::kNonMyopic;
    case v1::VIEW_POLICY_STATIC:
      return PolicyKind::kStatic;
    case v1::VIEW_POLICY_RANDOM:
      return PolicyKind::kRandom;
    case v1::VIEW_POLICY_GREEDY_MI:
      return PolicyKind::kGreedyMi;
  }
  return InvalidArgument("policy " + std::to_string(p) +
                         " is not a ViewPolicy (VIEW_POLICY_STATIC, _RANDOM, _GREEDY_MI or _NON_MYOPIC)");
}

v1::ViewPolicy EncodePolicy(PolicyKind k) {
  switch (k) {
    case PolicyKind::kStatic:
      return v1::VIEW_POLICY_STATIC;
    case PolicyKind::kRandom:
      return v1::VIEW_POLICY_RANDOM;
    case PolicyKind::kGreedyMi:
      return v1::VIEW_POLICY_GREEDY_MI;
    case PolicyKind::kNonMyopic:
      return v1::VIEW_POLICY_NON_MYOPIC;
  }
  return v1::VIEW_POLICY_UNSPECIFIED;
}

// A cost field: 0 = the default; otherwise finite and > 0.
Result<double> CostOrDefault(double v, double fallback, const char* field) {
  if (v == 0) return fallback;
  if (!std::isfinite(v) || v < 0)
    return InvalidArgument(std::string("costs.") + field + " must be finite and >= 0 (0 = the default " +
                           Num(fallback) + "); got " + Num(v));
  return v;
}

struct SessionConfig {
  std::vector<ClassOfInterest> classes;
  DecisionCosts costs;
  PolicyKind policy = PolicyKind::kNonMyopic;
  double stop_probability = 0.6;
};

Result<SessionConfig> DecodeSessionConfig(const v1::CreateSessionRequest& r, const RecognitionDatabase& db,
                                          int max_hypotheses) {
  SessionConfig c;
  if (r.classes_of_interest().empty())
    return InvalidArgument("classes_of_interest is empty: name at least one model of the recognition database (" +
                           KnownModels(db) + ")");
  std::set<std::string> seen;
  std::size_t total = 1;  // "not of interest"
  for (int i = 0; i < r.classes_of_interest_size(); ++i) {
    const v1::ClassOfInterest& in = r.classes_of_interest(i);
    const std::string at = "classes_of_interest[" + std::to_string(i) + "]";
    if (in.model().empty()) return InvalidArgument(at + ".model is empty");
    if (db.ModelIndex(in.model()) < 0)
      return NotFound(at + ".model: no model named '" + Clip(in.model()) +
                      "' in the recognition database (known: " + KnownModels(db) + ")");
    if (!seen.insert(in.model()).second)
      return InvalidArgument(at + ".model: '" + in.model() + "' is a class of interest twice");
    ClassOfInterest out;
    out.model = in.model();
    if (in.orientations_size() > 0) {
      if (in.yaw_bins() != 0 || in.roll_bins() != 0)
        return InvalidArgument(at + ": give either orientations or yaw_bins/roll_bins, not both");
      for (int k = 0; k < in.orientations_size(); ++k) {
        const auto& o = in.orientations(k);
        const std::string ok = at + ".orientations[" + std::to_string(k) + "]";
        if (!std::isfinite(o.yaw_rad()))
          return InvalidArgument(ok + ".yaw_rad must be finite (got " + Num(o.yaw_rad()) + ")");
        if (!std::isfinite(o.roll_rad()))
          return InvalidArgument(ok + ".roll_rad must be finite (got " + Num(o.roll_rad()) + ")");
        out.orientations.push_back({o.yaw_rad(), o.roll_rad()});
      }
    } else {
      if (in.yaw_bins() > kMaxBins)
        return InvalidArgument(at + ".yaw_bins must be <= " + std::to_string(kMaxBins) + " (got " +
                               std::to_string(in.yaw_bins()) + ")");
      if (in.roll_bins() > kMaxBins)
        return InvalidArgument(at + ".roll_bins must be <= " + std::to_string(kMaxBins) + " (got " +
                               std::to_string(in.roll_bins()) + ")");
      const int yaw = std::max<int>(1, static_cast<int>(in.yaw_bins()));
      const int roll = std::max<int>(1, static_cast<int>(in.roll_bins()));
      out.orientations = YawRollHypotheses(yaw, roll);
    }
    total += out.orientations.size();
    if (total > static_cast<std::size_t>(max_hypotheses))
      return ResourceExhausted("classes_of_interest: " + std::to_string(total) +
                               "+ hypotheses, over the server's limit of " + std::to_string(max_hypotheses));
    c.classes.push_back(std::move(out));
  }
  const DecisionCosts defaults;
  const auto& k = r.costs();
  VANTAGE_ASSIGN_OR_RETURN(c.costs.lambda, CostOrDefault(k.lambda(), defaults.lambda, "lambda"));
  VANTAGE_ASSIGN_OR_RETURN(c.costs.false_positive,
                           CostOrDefault(k.false_positive(), defaults.false_positive, "false_positive"));
  VANTAGE_ASSIGN_OR_RETURN(c.costs.false_negative,
                           CostOrDefault(k.false_negative(), defaults.false_negative, "false_negative"));
  VANTAGE_ASSIGN_OR_RETURN(c.costs.wrong_orientation,
                           CostOrDefault(k.wrong_orientation(), defaults.wrong_orientation, "wrong_orientation"));
  VANTAGE_ASSIGN_OR_RETURN(c.policy, DecodePolicy(r.policy()));
  const double sp = r.stop_probability();
  if (sp != 0) {
    if (!(sp > 0 && sp <= 1))
      return InvalidArgument("stop_probability must be in (0, 1] (0 = the default 0.6); got " + Num(sp));
    c.stop_probability = sp;
  }
  return c;
}

void SetHypothesis(const HypothesisSet& hyps, int h, v1::HypothesisInfo* out) {
  const Hypothesis& hyp = hyps.hypothesis(h);
  out->set_name(hyp.name);
  out->set_of_interest(hyp.class_index >= 0);
  if (hyp.class_index >= 0) {
    const auto& cls = hyps.classes()[hyp.class_index];
    out->set_model(cls.model);
    out->set_yaw_rad(cls.orientations[hyp.orientation_index].yaw_rad);
    out->set_roll_rad(cls.orientations[hyp.orientation_index].roll_rad);
  }
}

void SetDecision(const HypothesisSet& hyps, const TrackedObject& o, v1::Decision* out) {
  out->set_object_id(o.id);
  if (o.decision >= 0) {
    v1::HypothesisInfo info;
    SetHypothesis(hyps, o.decision, &info);
    out->set_hypothesis(info.name());
    out->set_of_interest(info.of_interest());
    out->set_model(info.model());
    out->set_yaw_rad(info.yaw_rad());
    out->set_roll_rad(info.roll_rad());
  }
  out->set_probability(o.decision_probability);
  SetVector(o.centroid_W, out->mutable_centroid_w_m());
}

void SetObject(const HypothesisSet& hyps, const TrackedObject& o, v1::ObjectBelief* out) {
  out->set_object_id(o.id);
  SetVector(o.centroid_W, out->mutable_centroid_w_m());
  out->set_measurements(o.measurements);
  out->set_decided(o.decided);
  if (o.decided) SetDecision(hyps, o, out->mutable_decision());
  for (int h = 0; h < hyps.size(); ++h) {
    auto* p = out->add_hypotheses();
    p->set_name(hyps.hypothesis(h).name);
    p->set_probability(h < static_cast<int>(o.belief.size()) ? o.belief[h] : 0.0);
  }
  out->set_last_view_index(o.last_view);
  out->set_view_radius_m(o.radius_m);
}

class ActiveModeSession final : public ModeSession {
 public:
  // `policy` refers to planning->model; `active` to both.
  ActiveModeSession(const ActiveBackend& backend, std::shared_ptr<PlanningModel> planning,
                    std::unique_ptr<ViewPolicy> policy, PolicyKind kind, std::uint64_t seed)
      : backend_(backend), planning_(std::move(planning)), policy_(std::move(policy)), kind_(kind), seed_(seed) {}
  Status Init(const ActiveSessionOptions& options) {
    VANTAGE_ASSIGN_OR_RETURN(auto active, ActiveSession::Create(planning_->model, *policy_, options));
    active_.emplace(std::move(active));
    return Status::Ok();
  }

  v1::SessionMode mode() const override { return v1::SESSION_MODE_ACTIVE; }
  std::string Snapshot() const override { return active_->Snapshot(); }
  Status Restore(const std::string& state) override { return active_->Restore(state); }

  Status Observe(const v1::ObserveRequest& request, const CallContext& call,
                 v1::ObserveResponse* response) override {
    ViewInput view;
    VANTAGE_RETURN_IF_ERROR(DecodeViewInput(request, backend_.max_pixels, &view));
    VANTAGE_ASSIGN_OR_RETURN(SceneObservation scene,
                             ObserveScene(view.depth, view.camera, view.X_WC, backend_.observation,
                                          *backend_.classifier, call.deadline, call.stop));
    const RecognitionDatabase& db = *backend_.db->database;
    for (const SensedCluster& c : scene.clusters) {
      v1::ObservedCluster* out = response->add_clusters();
      SetVector(c.observation.centroid_W, out->mutable_centroid_w_m());
      out->set_num_points(c.num_points);
      out->set_num_features(c.reading.num_features);
      out->set_detected(c.reading.top_template >= 0);
      if (c.reading.top_template >= 0) {
        const auto& t = db.templates()[c.reading.top_template];
        out->set_top_model(db.models()[t.model_index].name);
        out->set_top_view_index(t.view_index);
        out->set_top_score(c.reading.score);
      }
      out->set_occlusion(OcclusionStateName(c.reading.psi));
    }
    response->set_table_found(scene.table_found);
    VANTAGE_ASSIGN_OR_RETURN(ObserveOutcome outcome, active_->Observe(view.X_WC, view.camera, scene.ForSession()));
    const HypothesisSet& h = planning_->model.hypotheses();
    for (int id : outcome.updated_ids) SetObject(h, *active_->Find(id), response->add_objects());
    response->set_unseen_object_id(outcome.unseen_object_id);
    response->set_observations(active_->observations());
    return Status::Ok();
  }

  Status NextBestView(v1::NextBestViewResponse* response) override {
    VANTAGE_ASSIGN_OR_RETURN(NextView next, active_->NextBestView());
    switch (next.kind) {
      case NextView::Kind::kMove:
        response->set_kind(v1::NextBestViewResponse::MOVE);
        break;
      case NextView::Kind::kExplore:
        response->set_kind(v1::NextBestViewResponse::EXPLORE);
        break;
      case NextView::Kind::kDone:
        response->set_kind(v1::NextBestViewResponse::DONE);
        break;
    }
    if (next.kind != NextView::Kind::kDone) SetPose(next.X_WC, kWorld, "camera", response->mutable_x_wc());
    response->set_object_id(next.kind == NextView::Kind::kMove ? next.object_id : 0);
    response->set_view_index(next.kind == NextView::Kind::kMove ? next.view : -1);
    const HypothesisSet& h = planning_->model.hypotheses();
    for (int id : next.decided_now)
      if (const TrackedObject* o = active_->Find(id)) SetDecision(h, *o, response->add_decisions());
    return Status::Ok();
  }

  Status GetBelief(const v1::GetBeliefRequest& request, v1::GetBeliefResponse* response) const override {
    const HypothesisSet& h = planning_->model.hypotheses();
    if (request.object_id() != 0) {
      const TrackedObject* o = active_->Find(request.object_id());
      if (!o)
        return NotFound("object_id: the session has no object " + std::to_string(request.object_id()) + " (" +
                        std::to_string(active_->objects().size()) + " objects)");
      SetObject(h, *o, response->add_objects());
    } else {
      for (const auto& o : active_->objects()) SetObject(h, o, response->add_objects());
    }
    response->set_current_object_id(std::max(0, active_->current_object()));
    response->set_observations(active_->observations());
    for (int i = 0; i < h.size(); ++i) SetHypothesis(h, i, response->add_hypotheses());
    return Status::Ok();
  }

  void Describe(v1::SessionInfo* info) const override {
    info->set_policy(EncodePolicy(kind_));
    const HypothesisSet& h = planning_->model.hypotheses();
    for (const auto& c : h.classes()) info->add_classes_of_interest(c.model);
    info->set_num_hypotheses(static_cast<std::uint32_t>(h.size()));
    info->set_seed(seed_);
    info->set_observations(active_->observations());
    info->set_objects(static_cast<int>(active_->objects().size()));
    int decided = 0;
    for (const auto& o : active_->objects()) decided += o.decided;
    info->set_decided(decided);
  }

 private:
  const ActiveBackend& backend_;
  std::shared_ptr<PlanningModel> planning_;  // keeps the model (and its POMDP policy) alive
  std::unique_ptr<ViewPolicy> policy_;
  PolicyKind kind_;
  std::uint64_t seed_;
  std::optional<ActiveSession> active_;
};

}  // namespace

Result<std::unique_ptr<ModeSession>> CreateActiveSession(const ActiveBackend& backend,
                                                         const v1::CreateSessionRequest& request,
                                                         const StopCheck& stop_solve,
                                                         v1::CreateSessionResponse* response) {
  const RecognitionDatabase& db = *backend.db->database;
  VANTAGE_ASSIGN_OR_RETURN(SessionConfig config, DecodeSessionConfig(request, db, backend.max_hypotheses));
  if (!request.pomdp_policy().empty() && config.policy != PolicyKind::kNonMyopic)
    return InvalidArgument("pomdp_policy is for VIEW_POLICY_NON_MYOPIC sessions; this one asks for " +
                           v1::ViewPolicy_Name(EncodePolicy(config.policy)));
  VANTAGE_ASSIGN_OR_RETURN(HypothesisSet hyps, HypothesisSet::Create(config.classes, config.costs));
  VANTAGE_ASSIGN_OR_RETURN(std::shared_ptr<PlanningModel> pm, backend.planning->Model(std::move(hyps)));
  const StoppingRule stop{config.stop_probability};
  std::unique_ptr<ViewPolicy> policy;
  switch (config.policy) {
    case PolicyKind::kStatic:
      policy = MakeStaticPolicy(pm->model);
      break;
    case PolicyKind::kRandom:
      policy = MakeRandomPolicy(pm->model, stop);
      break;
    case PolicyKind::kGreedyMi:
      policy = MakeGreedyMiPolicy(pm->model, stop);
      break;
    case PolicyKind::kNonMyopic: {
      VANTAGE_ASSIGN_OR_RETURN(PolicyHandle pomdp, request.pomdp_policy().empty()
                                                       ? backend.planning->Policy(*pm, stop_solve)
                                                       : backend.planning->SuppliedPolicy(*pm, request.pomdp_policy()));
      policy = MakeNonMyopicPolicy(pm->model, *pomdp.policy);
      if (response) {
        v1::PolicySolve* solve = response->mutable_solve();
        solve->set_source(pomdp.source);
        solve->set_solve_seconds(pomdp.policy->solve_seconds);
        solve->set_lower_bound(pomdp.policy->lower_bound);
        solve->set_upper_bound(pomdp.policy->upper_bound);
        solve->set_solve_backups(pomdp.policy->solve_backups);
        if (pomdp.source == "solved") solve->set_stop(PomdpSolveStopName(pomdp.policy->stop));
      }
      break;
    }
  }
  ActiveSessionOptions so = backend.session;
  so.seed = request.seed();
  const int n_views = pm->model.views().size();
  if (request.max_measurements_per_object() > 0)
    so.max_steps_per_object = static_cast<int>(std::min<std::uint32_t>(request.max_measurements_per_object(), n_views));
  const int max_measurements = so.max_steps_per_object > 0 ? so.max_steps_per_object : n_views;
  auto session = std::make_unique<ActiveModeSession>(backend, pm, std::move(policy), config.policy, request.seed());
  VANTAGE_RETURN_IF_ERROR(session->Init(so));
  if (response) {
    const HypothesisSet& h = pm->model.hypotheses();
    for (int i = 0; i < h.size(); ++i) SetHypothesis(h, i, response->add_hypotheses());
    response->set_policy(EncodePolicy(config.policy));
    response->mutable_costs()->set_lambda(h.costs().lambda);
    response->mutable_costs()->set_false_positive(h.costs().false_positive);
    response->mutable_costs()->set_false_negative(h.costs().false_negative);
    response->mutable_costs()->set_wrong_orientation(h.costs().wrong_orientation);
    response->set_stop_probability(config.stop_probability);
    response->set_seed(request.seed());
    response->set_planning_views(static_cast<std::uint32_t>(n_views));
    response->set_max_measurements_per_object(static_cast<std::uint32_t>(max_measurements));
  }
  return std::unique_ptr<ModeSession>(std::move(session));
}

}  // namespace vantage::server
