#include "server/interactive_mode.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "server/proto_convert.h"
#include "server/rpc_scope.h"
#include "server/view_input.h"

namespace vantage::server {
namespace {

constexpr const char* kWorld = "world";

Result<PushPolicy> DecodePushPolicy(int p, PushPolicy fallback) {
  switch (p) {
    case v1::PUSH_POLICY_UNSPECIFIED:
      return fallback;
    case v1::PUSH_POLICY_INFORMATION_GAIN:
      return PushPolicy::kInformationGain;
    case v1::PUSH_POLICY_HEURISTIC:
      return PushPolicy::kHeuristic;
    case v1::PUSH_POLICY_RANDOM:
      return PushPolicy::kRandom;
  }
  return InvalidArgument("push_policy " + std::to_string(p) +
                         " is not a PushPolicy (PUSH_POLICY_INFORMATION_GAIN, _HEURISTIC or _RANDOM)");
}

v1::PushPolicy EncodePushPolicy(PushPolicy p) {
  switch (p) {
    case PushPolicy::kInformationGain:
      return v1::PUSH_POLICY_INFORMATION_GAIN;
    case PushPolicy::kHeuristic:
      return v1::PUSH_POLICY_HEURISTIC;
    case PushPolicy::kRandom:
      return v1::PUSH_POLICY_RANDOM;
  }
  return v1::PUSH_POLICY_UNSPECIFIED;
}

// A setting: 0 = the default; otherwise finite and within (0, max].
Result<double> Setting(double v, double fallback, double max, const std::string& field) {
  if (v == 0) return fallback;
  if (!std::isfinite(v) || v < 0 || v > max)
    return InvalidArgument(field + " must be in (0, " + Num(max) + "] (0 = the default " + Num(fallback) + "); got " +
                           Num(v));
  return v;
}

Result<PushAction> DecodePush(const v1::Push& p, const std::string& field) {
  PushAction a;
  a.contact_W = Vec3(p.contact_w_m().x(), p.contact_w_m().y(), p.contact_w_m().z());
  a.direction_W = Vec3(p.direction_w().x(), p.direction_w().y(), p.direction_w().z());
  a.force_n = p.force_n();
  a.duration_s = p.duration_s();
  if (Status st = a.Validate(); !st.ok()) {
    std::string m = st.message();
    if (m.rfind("push.", 0) == 0) m = m.substr(5);
    // Name the API's fields.
    for (auto [core, api] : {std::pair<std::string, std::string>{"contact_W", "contact_W_m"}})
      if (m.rfind(core, 0) == 0) m = api + m.substr(core.size());
    return InvalidArgument(field + "." + m);
  }
  a.direction_W.normalize();
  return a;
}

void SetPush(const PushAction& a, v1::Push* out) {
  SetVector(a.contact_W, out->mutable_contact_w_m());
  SetVector(a.direction_W, out->mutable_direction_w());
  out->set_force_n(a.force_n);
  out->set_duration_s(a.duration_s);
}

Result<std::vector<Pose3>> DecodeScenePoses(const v1::SceneModel& m, const std::string& field) {
  std::vector<Pose3> out;
  for (int i = 0; i < m.objects_size(); ++i) {
    const std::string at = field + ".objects[" + std::to_string(i) + "]";
    if (!m.objects(i).has_x_wo()) return InvalidArgument(at + ".X_WO is missing");
    Pose3 X;
    std::string parent;
    VANTAGE_RETURN_IF_ERROR(DecodePose(m.objects(i).x_wo(), at + ".X_WO", &X, &parent));
    if (parent != kWorld) return InvalidArgument(at + ".X_WO.parent_frame must be 'world' (got '" + parent + "')");
    out.push_back(X);
  }
  return out;
}

void SetBelief(const TargetBeliefSummary& b, const InteractiveSession& s, v1::TargetBelief* out) {
  SetPose(b.estimate.X_WO, kWorld, "object/target", out->mutable_mean_x_wo());
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c) out->add_covariance(b.estimate.covariance(r, c));
  out->set_position_sd_m(b.position_sd_m);
  out->set_rotation_sd_rad(b.rotation_sd_rad);
  out->set_entropy(b.entropy_bits * std::log(2.0));  // nats in the API
  out->set_effective_sample_size(b.effective_sample_size);
  out->set_particles(static_cast<std::uint32_t>(b.particles));
  out->set_pushes(static_cast<std::uint32_t>(b.pushes));
  out->set_converged(b.converged);
  out->set_core_position_sd_m(b.core_position_sd_m);
  out->set_core_rotation_sd_rad(b.core_rotation_sd_rad);
  if (!s.filter().initialized()) return;
  const auto& particles = s.filter().particles();
  const std::vector<double> w = s.filter().Weights();
  std::vector<int> order(particles.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return w[a] > w[b]; });
  for (size_t k = 0; k < std::min<size_t>(16, order.size()); ++k) {
    v1::WeightedPose* p = out->add_samples();
    SetPose(particles[order[k]].X_WO, kWorld, "object/target", p->mutable_x_wo());
    p->set_weight(w[order[k]]);
  }
}

class InteractiveModeSession final : public ModeSession {
 public:
  InteractiveModeSession(const InteractiveBackend& backend, std::string target_name, PushPolicy policy,
                         std::uint64_t seed, std::optional<Scene> scene_model)
      : backend_(backend), target_name_(std::move(target_name)), policy_(policy), seed_(seed),
        scene_model_(std::move(scene_model)) {}
  Status Init(const InteractiveOptions& options) {
    const ObjectModel* target = backend_.db->objects->Find(target_name_);
    VANTAGE_ASSIGN_OR_RETURN(session_,
                             InteractiveSession::Create(*target, scene_model_ ? &*scene_model_ : nullptr,
                                                        backend_.db->objects.get(), options, backend_.pool,
                                                        backend_.db->recognizer.get()));
    return Status::Ok();
  }

  v1::SessionMode mode() const override { return v1::SESSION_MODE_INTERACTIVE; }
  std::string Snapshot() const override { return session_->Snapshot(); }
  Status Restore(const std::string& state) override { return session_->Restore(state); }

  Status Observe(const v1::ObserveRequest& request, const CallContext& call, v1::ObserveResponse* response) override {
    ViewInput view;
    VANTAGE_RETURN_IF_ERROR(DecodeViewInput(request, backend_.max_pixels, &view));
    std::optional<PushAction> executed;
    if (request.has_executed_push()) {
      VANTAGE_ASSIGN_OR_RETURN(executed, DecodePush(request.executed_push(), "executed_push"));
    }
    std::vector<Pose3> others;
    if (request.has_scene_model()) {
      VANTAGE_ASSIGN_OR_RETURN(others, DecodeScenePoses(request.scene_model(), "scene_model"));
    }
    VANTAGE_RETURN_IF_ERROR(call.stop ? call.stop() : Status::Ok());
    VANTAGE_RETURN_IF_ERROR(session_->Observe(view.depth, view.camera, view.X_WC, executed,
                                              request.has_scene_model() ? &others : nullptr));
    response->set_observations(session_->observations());
    SetBelief(session_->Belief(), *session_, response->mutable_target());
    return Status::Ok();
  }

  Status NextBestPush(const v1::NextBestPushRequest& request, const CallContext& call,
                      v1::NextBestPushResponse* response) override {
    VANTAGE_ASSIGN_OR_RETURN(const PushPolicy policy, DecodePushPolicy(request.push_policy(), policy_));
    const auto stop = [&] { return call.stop && !call.stop().ok(); };
    VANTAGE_ASSIGN_OR_RETURN(PushPlan plan, session_->NextBestPush(policy, stop));
    if (plan.ranked.empty()) return Internal("next best push: no candidate");
    SetPush(plan.ranked[0].action, response->mutable_push());
    response->set_expected_gain(plan.ranked[0].expected_gain_bits * std::log(2.0));
    for (const EvaluatedPush& e : plan.ranked) {
      v1::PushCandidate* c = response->add_ranked();
      SetPush(e.action, c->mutable_push());
      c->set_expected_gain(e.expected_gain_bits * std::log(2.0));
      c->set_utility(e.utility * std::log(2.0));
      c->set_particles_on_path(e.particles_on_path);
      c->set_evaluated(e.evaluated);
    }
    response->set_evaluated(static_cast<std::uint32_t>(plan.evaluated));
    response->set_partial(plan.partial);
    response->set_push_policy(EncodePushPolicy(policy));
    SetPose(plan.X_WO_aimed, kWorld, "object/target", response->mutable_aimed_x_wo());
    response->set_rollout_ms(plan.worker_ms);
    return Status::Ok();
  }

  Status GetBelief(const v1::GetBeliefRequest&, v1::GetBeliefResponse* response) const override {
    response->set_observations(session_->observations());
    SetBelief(session_->Belief(), *session_, response->mutable_target());
    return Status::Ok();
  }

  void Describe(v1::SessionInfo* info) const override {
    info->add_classes_of_interest(target_name_);
    info->set_seed(seed_);
    info->set_observations(session_->observations());
  }

 private:
  const InteractiveBackend& backend_;
  std::string target_name_;
  PushPolicy policy_;
  std::uint64_t seed_;
  std::optional<Scene> scene_model_;
  std::unique_ptr<InteractiveSession> session_;
};

}  // namespace

Result<std::unique_ptr<ModeSession>> CreateInteractiveSession(const InteractiveBackend& backend,
                                                              const v1::CreateSessionRequest& request,
                                                              v1::CreateSessionResponse* response) {
  if (!request.has_interactive())
    return InvalidArgument("interactive is missing: an INTERACTIVE session needs interactive.target_model");
  const v1::InteractiveSettings& in = request.interactive();
  const ObjectDatabase& objects = *backend.db->objects;
  std::string known;
  for (const auto& m : objects.models()) known += (known.empty() ? "" : ", ") + m.name;
  if (in.target_model().empty())
    return InvalidArgument("interactive.target_model is empty: name a model of the recognition database (" + known + ")");
  if (!objects.Find(in.target_model()))
    return NotFound("interactive.target_model: no model named '" + Clip(in.target_model()) +
                    "' in the recognition database (known: " + known + ")");
  InteractiveOptions o = backend.defaults;
  o.seed = request.seed();
  o.filter.seed = DeriveSeed(request.seed(), 1);
  if (in.particles() > static_cast<std::uint32_t>(backend.max_particles))
    return ResourceExhausted("interactive.particles: " + std::to_string(in.particles()) +
                             " is over the server's limit of " + std::to_string(backend.max_particles));
  if (in.candidates() > static_cast<std::uint32_t>(backend.max_candidates))
    return ResourceExhausted("interactive.candidates: " + std::to_string(in.candidates()) +
                             " is over the server's limit of " + std::to_string(backend.max_candidates));
  if (in.particles() > 0) o.filter.num_particles = static_cast<int>(in.particles());
  if (in.candidates() > 0) o.sampling.candidates = static_cast<int>(in.candidates());
  PusherOptions& p = o.rollout.pusher;
  VANTAGE_ASSIGN_OR_RETURN(p.diameter_m, Setting(in.pusher().diameter_m(), p.diameter_m, 0.3, "interactive.pusher.diameter_m"));
  VANTAGE_ASSIGN_OR_RETURN(p.mass_kg, Setting(in.pusher().mass_kg(), p.mass_kg, 100, "interactive.pusher.mass_kg"));
  VANTAGE_ASSIGN_OR_RETURN(p.force_n, Setting(in.pusher().force_n(), p.force_n, 200, "interactive.pusher.force_n"));
  VANTAGE_ASSIGN_OR_RETURN(p.duration_s, Setting(in.pusher().duration_s(), p.duration_s, 10, "interactive.pusher.duration_s"));
  if (!(in.lambda() >= 0) || !std::isfinite(in.lambda()))
    return InvalidArgument("interactive.lambda must be finite and >= 0 (got " + Num(in.lambda()) + ")");
  o.lambda = in.lambda();
  VANTAGE_ASSIGN_OR_RETURN(const PushPolicy policy, DecodePushPolicy(in.push_policy(), PushPolicy::kInformationGain));
  std::optional<Scene> scene;
  if (in.has_scene_model()) {
    const v1::SceneModel& m = in.scene_model();
    Scene s;
    VANTAGE_ASSIGN_OR_RETURN(std::vector<Pose3> poses, DecodeScenePoses(m, "interactive.scene_model"));
    for (int i = 0; i < m.objects_size(); ++i) {
      const std::string& name = m.objects(i).model();
      if (!objects.Find(name))
        return NotFound("interactive.scene_model.objects[" + std::to_string(i) + "].model: no model named '" +
                        Clip(name) + "' in the recognition database");
      s.objects.push_back({name, poses[i], ObjectRole::kClutter});
    }
    VANTAGE_ASSIGN_OR_RETURN(s.table.length_m, Setting(m.table_length_m(), 2.0, 20, "interactive.scene_model.table_length_m"));
    VANTAGE_ASSIGN_OR_RETURN(s.table.width_m, Setting(m.table_width_m(), 2.0, 20, "interactive.scene_model.table_width_m"));
    scene = std::move(s);
  }
  VANTAGE_RETURN_IF_ERROR(o.Validate());
  auto session = std::make_unique<InteractiveModeSession>(backend, in.target_model(), policy, request.seed(),
                                                          std::move(scene));
  VANTAGE_RETURN_IF_ERROR(session->Init(o));
  if (response) {
    v1::InteractiveSettings* eff = response->mutable_interactive();
    *eff = in;
    eff->set_candidates(static_cast<std::uint32_t>(o.sampling.candidates));
    eff->set_particles(static_cast<std::uint32_t>(o.filter.num_particles));
    eff->set_push_policy(EncodePushPolicy(policy));
    eff->mutable_pusher()->set_diameter_m(p.diameter_m);
    eff->mutable_pusher()->set_mass_kg(p.mass_kg);
    eff->mutable_pusher()->set_force_n(p.force_n);
    eff->mutable_pusher()->set_duration_s(p.duration_s);
    response->set_rollout_world(in.has_scene_model() ? "scene model" : "observation");
    response->set_seed(request.seed());
  }
  return std::unique_ptr<ModeSession>(std::move(session));
}

}  // namespace vantage::server
