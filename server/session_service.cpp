#include "server/session_service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <optional>
#include <set>

#include "core/common/fnv1a.h"
#include "core/recognition/segmentation.h"
#include "server/proto_convert.h"
#include "server/status_mapping.h"

namespace vantage::server {

using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kWorld = "world";
constexpr auto kRemoteClassifyTimeout = std::chrono::seconds(30);

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }
double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


// A double's exact bits, for keys.
std::string Bits(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(b));
  return buf;
}

std::string KnownModels(const RecognitionDatabase& db) {
  std::string known;
  for (const auto& m : db.models()) known += (known.empty() ? "" : ", ") + m.name;
  return known;
}

grpc::Status Invalid(const std::string& message) { return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message); }

std::chrono::system_clock::time_point Deadline(const grpc::ServerContext* context) {
  return context ? context->deadline() : std::chrono::system_clock::time_point::max();
}

// Why a call should stop, if it should: the client's deadline or its cancellation.
std::optional<grpc::Status> StopReason(grpc::ServerContext* context, const std::string& where) {
  const auto deadline = Deadline(context);
  if (deadline != std::chrono::system_clock::time_point::max() && std::chrono::system_clock::now() >= deadline)
    return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED, "the client's deadline passed " + where);
  if (context && context->IsCancelled())
    return grpc::Status(grpc::StatusCode::CANCELLED, "the client cancelled the call");
  return std::nullopt;
}

// ---------------------------------------------------------------------------
// Classifiers

class InProcessClassifier final : public ClusterClassifier {
 public:
  explicit InProcessClassifier(std::shared_ptr<const LoadedDatabase> db) : db_(std::move(db)) {}
  grpc::Status Classify(const std::vector<Eigen::Vector3f>& points_C, std::chrono::system_clock::time_point,
                        ClusterClassification* out) const override {
    auto r = db_->recognizer->Classify(points_C, 1);
    if (!r.ok()) return ToGrpcStatus(r.status());
    out->num_features = r->num_features;
    if (!r->ranking.empty()) {
      out->top_template = r->ranking[0].template_index;
      out->score = r->ranking[0].score;
    }
    return grpc::Status::OK;
  }
  std::string Describe() const override { return "in-process"; }

 private:
  std::shared_ptr<const LoadedDatabase> db_;
};

class RemoteClassifier final : public ClusterClassifier {
 public:
  RemoteClassifier(std::shared_ptr<grpc::Channel> channel, std::string address,
                   std::shared_ptr<const LoadedDatabase> db)
      : stub_(v1::RecognitionService::NewStub(channel)), address_(std::move(address)), db_(std::move(db)) {
    const auto& rdb = *db_->database;
    template_of_.assign(rdb.models().size(), {});
    for (size_t t = 0; t < rdb.templates().size(); ++t) {
      const auto& rec = rdb.templates()[t];
      auto& views = template_of_[rec.model_index];
      if (static_cast<int>(views.size()) <= rec.view_index) views.resize(rec.view_index + 1, -1);
      views[rec.view_index] = static_cast<int>(t);
    }
  }

  grpc::Status Classify(const std::vector<Eigen::Vector3f>& points_C, std::chrono::system_clock::time_point deadline,
                        ClusterClassification* out) const override {
    v1::ClassifyRequest req;
    v1::PointCloud* cloud = req.mutable_cloud();
    cloud->set_frame("camera");
    cloud->set_width(static_cast<std::uint32_t>(points_C.size()));
    cloud->set_height(1);
    cloud->mutable_xyz_f32()->resize(points_C.size() * 12);
    char* dst = cloud->mutable_xyz_f32()->data();
    for (size_t i = 0; i < points_C.size(); ++i) std::memcpy(dst + 12 * i, points_C[i].data(), 12);
    req.set_top_k(1);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::min(deadline, std::chrono::system_clock::now() + kRemoteClassifyTimeout));
    v1::ClassifyResponse res;
    const grpc::Status st = stub_->Classify(&ctx, req, &res);
    if (!st.ok()) {
      // The recognition server's own code (UNAVAILABLE, DEADLINE_EXCEEDED, ...) with where it came from.
      return grpc::Status(st.error_code(),
                          "the recognition server at " + address_ + " failed Classify: " + st.error_message());
    }
    out->num_features = res.num_features();
    if (res.ranking_size() > 0) {
      const auto& m = res.ranking(0);
      const int model = db_->database->ModelIndex(m.model());
      const int view = m.view_index();
      if (model < 0 || view < 0 || view >= static_cast<int>(template_of_[model].size()) ||
          template_of_[model][view] < 0)
        return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                            "the recognition server at " + address_ + " answered with template " + m.model() + "/" +
                                std::to_string(view) +
                                ", which the session server's database does not have: both servers must use the "
                                "same recognition database (same --models and --viewpoints)");
      out->top_template = template_of_[model][view];
      out->score = m.score();
    }
    return grpc::Status::OK;
  }
  std::string Describe() const override { return "recognition server at " + address_; }

 private:
  std::unique_ptr<v1::RecognitionService::Stub> stub_;
  std::string address_;
  std::shared_ptr<const LoadedDatabase> db_;
  std::vector<std::vector<int>> template_of_;  // [model][view] → template index
};

// ---------------------------------------------------------------------------
// proto ⇄ core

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

constexpr std::uint32_t kMaxBins = 360;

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
      return NotFound(at + ".model: no model named '" + in.model() +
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

// The key of an observation model: the hypotheses and costs, exactly.
std::string PlanningKey(const HypothesisSet& h) {
  std::string key;
  for (const auto& c : h.classes()) {
    key += c.model + "{";
    for (const auto& o : c.orientations) key += Bits(o.yaw_rad) + "," + Bits(o.roll_rad) + ";";
    key += "}";
  }
  const auto& k = h.costs();
  key += "costs:" + Bits(k.lambda) + "," + Bits(k.false_positive) + "," + Bits(k.false_negative) + "," +
         Bits(k.wrong_orientation);
  return key;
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

}  // namespace

// ---------------------------------------------------------------------------

std::unique_ptr<ClusterClassifier> MakeInProcessClassifier(std::shared_ptr<const LoadedDatabase> db) {
  return std::make_unique<InProcessClassifier>(std::move(db));
}

std::unique_ptr<ClusterClassifier> MakeRemoteClassifier(std::shared_ptr<grpc::Channel> channel, std::string address,
                                                        std::shared_ptr<const LoadedDatabase> db) {
  return std::make_unique<RemoteClassifier>(std::move(channel), std::move(address), std::move(db));
}

grpc::Status CheckRecognitionServer(v1::RecognitionService::StubInterface& stub, const LoadedDatabase& db,
                                    std::chrono::milliseconds timeout, std::string* remote_database_id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  v1::ListModelsResponse r;
  const grpc::Status st = stub.ListModels(&ctx, v1::ListModelsRequest(), &r);
  if (!st.ok()) return st;
  if (remote_database_id) *remote_database_id = r.database_id();
  const auto& rdb = *db.database;
  auto mismatch = [](const std::string& what) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        "the recognition server's database differs from the session server's: " + what +
                            "; start both with the same --models and --viewpoints");
  };
  std::string remote_names;
  for (const auto& m : r.models()) remote_names += (remote_names.empty() ? "" : ", ") + m.name();
  if (r.models_size() != static_cast<int>(rdb.models().size()))
    return mismatch("models [" + remote_names + "] there, [" + KnownModels(rdb) + "] here");
  for (int i = 0; i < r.models_size(); ++i)
    if (r.models(i).name() != rdb.models()[i].name)
      return mismatch("models [" + remote_names + "] there, [" + KnownModels(rdb) + "] here");
  if (static_cast<int>(r.viewpoints_per_model()) != rdb.options().templates.num_viewpoints)
    return mismatch(std::to_string(r.viewpoints_per_model()) + " viewpoints per model there, " +
                    std::to_string(rdb.options().templates.num_viewpoints) + " here");
  if (r.descriptor_kind() != DescriptorKindName(rdb.options().features.kind))
    return mismatch("descriptor " + r.descriptor_kind() + " there, " + DescriptorKindName(rdb.options().features.kind) +
                    " here");
  return grpc::Status::OK;
}

Status SessionServiceOptions::Validate() const {
  if (max_message_bytes < 1024) return InvalidArgument("--max-message-mb must be > 0");
  if (max_sessions < 1)
    return InvalidArgument("--max-sessions must be >= 1 (got " + std::to_string(max_sessions) + ")");
  if (!(idle_timeout_s > 0) || !std::isfinite(idle_timeout_s))
    return InvalidArgument("--session-idle-timeout-s must be > 0 (got " + Num(idle_timeout_s) + ")");
  if (!(pomdp_seconds > 0) || !std::isfinite(pomdp_seconds))
    return InvalidArgument("--pomdp-seconds must be > 0 (got " + Num(pomdp_seconds) + ")");
  if (max_hypotheses < 2) return InvalidArgument("max_hypotheses must be >= 2");
  if (max_cached_models < 1) return InvalidArgument("max_cached_models must be >= 1");
  VANTAGE_RETURN_IF_ERROR(pomdp.Validate());
  VANTAGE_RETURN_IF_ERROR(planning_views.Validate());
  return session.Validate();
}

// What SetBackend makes ready.
struct SessionServiceImpl::Ready {
  std::shared_ptr<const SessionBackend> backend;
  PlanningViews views;
};

// An observation model for one hypothesis set and costs, shared by the
// sessions that use them, and its solved POMDP once a NON_MYOPIC session
// asked for it.
struct SessionServiceImpl::PlanningModel {
  PlanningModel(std::string k, ObservationModel m) : key(std::move(k)), model(std::move(m)) {}
  const std::string key;
  const ObservationModel model;
  std::mutex solve_mutex;                  // one solve per model; later callers wait for it
  std::optional<ActivePomdpPolicy> pomdp;  // guarded by solve_mutex; never changes once set
  std::atomic<Clock::rep> last_used{0};
};

struct SessionServiceImpl::Session {
  std::string id;
  std::shared_ptr<PlanningModel> planning;  // keeps the model (and its POMDP policy) alive
  std::unique_ptr<ViewPolicy> policy;       // refers to planning->model
  PolicyKind policy_kind = PolicyKind::kNonMyopic;
  std::uint64_t seed = 0;
  Clock::time_point created;
  std::atomic<Clock::rep> last_used{0};
  std::mutex mutex;                     // serialises the calls on this session
  std::optional<ActiveSession> active;  // guarded by mutex
  int observations = 0;                 // Observe calls that succeeded (guarded by mutex)

  void Touch() { last_used = Clock::now().time_since_epoch().count(); }
  double IdleSeconds() const {
    return std::chrono::duration<double>(Clock::now().time_since_epoch() - Clock::duration(last_used.load())).count();
  }
};

SessionServiceImpl::SessionServiceImpl(const SessionServiceOptions& options, SessionMetrics* metrics)
    : options_(options), metrics_(metrics), id_engine_(std::random_device{}()) {
  reaper_ = std::thread([this] { ReaperLoop(); });
}

SessionServiceImpl::~SessionServiceImpl() {
  {
    std::lock_guard lock(reaper_mutex_);
    stopping_ = true;
  }
  reaper_cv_.notify_all();
  reaper_.join();
}

Status SessionServiceImpl::SetBackend(std::shared_ptr<const SessionBackend> backend) {
  if (!backend || !backend->db || !backend->nominal || !backend->classifier)
    return Internal("session service: incomplete backend");
  VANTAGE_ASSIGN_OR_RETURN(PlanningViews views, PlanningViews::Create(options_.planning_views));
  auto ready = std::make_shared<Ready>(Ready{std::move(backend), std::move(views)});
  std::lock_guard lock(ready_mutex_);
  ready_ = std::move(ready);
  return Status::Ok();
}

bool SessionServiceImpl::ready() const { return Backend() != nullptr; }

void SessionServiceImpl::SetLoadingState(const std::string& what) {
  std::lock_guard lock(ready_mutex_);
  loading_state_ = what;
}

std::shared_ptr<const SessionServiceImpl::Ready> SessionServiceImpl::Backend() const {
  std::lock_guard lock(ready_mutex_);
  return ready_;
}

grpc::Status SessionServiceImpl::Unavailable() const {
  std::string what;
  {
    std::lock_guard lock(ready_mutex_);
    what = loading_state_;
  }
  return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                      what + "; retry when the health service reports SERVING for vantage.v1.SessionService");
}

grpc::Status SessionServiceImpl::Finish(const char* rpc, Clock::time_point t0, const grpc::Status& status) {
  const double ms = MsSince(t0);
  if (metrics_) metrics_->RecordRequest(rpc, status.error_code(), ms / 1000.0);
  if (status.ok())
    spdlog::debug("{} OK in {:.3f} ms", rpc, ms);
  else
    spdlog::info("{} {} in {:.1f} ms: {}", rpc, GrpcCodeName(status.error_code()), ms, status.error_message());
  return status;
}

grpc::Status SessionServiceImpl::FindSession(const std::string& id, std::shared_ptr<Session>* out) {
  if (id.empty()) return Invalid("session_id is empty");
  std::lock_guard lock(sessions_mutex_);
  auto it = sessions_.find(id);
  if (it == sessions_.end())
    return grpc::Status(grpc::StatusCode::NOT_FOUND, "session_id: no session '" + id +
                                                         "' (never created, closed, or expired after " +
                                                         Num(options_.idle_timeout_s) + " s without a call)");
  it->second->Touch();
  *out = it->second;
  return grpc::Status::OK;
}

Result<std::shared_ptr<SessionServiceImpl::PlanningModel>> SessionServiceImpl::GetPlanningModel(
    const Ready& ready, HypothesisSet hypotheses) {
  const std::string key = PlanningKey(hypotheses);
  const auto now = Clock::now().time_since_epoch().count();
  {
    std::lock_guard lock(models_mutex_);
    if (auto it = models_.find(key); it != models_.end()) {
      it->second->last_used = now;
      return it->second;
    }
  }
  // Built outside the lock (tens of milliseconds); a concurrent twin is dropped.
  const SessionBackend& b = *ready.backend;
  VANTAGE_ASSIGN_OR_RETURN(ObservationModel model,
                           ObservationModel::Create(b.nominal, *b.db->database, std::move(hypotheses), ready.views));
  auto built = std::make_shared<PlanningModel>(key, std::move(model));
  built->last_used = now;
  std::lock_guard lock(models_mutex_);
  auto [it, inserted] = models_.emplace(key, built);
  if (!inserted) return it->second;
  // Evict the least recently used models no session holds.
  while (static_cast<int>(models_.size()) > options_.max_cached_models) {
    auto victim = models_.end();
    for (auto m = models_.begin(); m != models_.end(); ++m)
      if (m->second.use_count() == 1 && m->first != key &&
          (victim == models_.end() || m->second->last_used < victim->second->last_used))
        victim = m;
    if (victim == models_.end()) break;
    models_.erase(victim);
  }
  return it->second;
}

Result<const ActivePomdpPolicy*> SessionServiceImpl::GetPomdpPolicy(const Ready& ready, PlanningModel& pm,
                                                                    std::string* source) {
  std::lock_guard lock(pm.solve_mutex);
  if (pm.pomdp) {
    *source = "memory";
    return &*pm.pomdp;
  }
  // The cache file: keyed by the nominal model, the hypotheses and costs, the
  // planning views, the POMDP options and the solve budget and seed.
  std::string path;
  if (!options_.cache_dir.empty()) {
    Fnv1a h;
    h.String(ready.backend->nominal->key());
    h.String(pm.key);
    const auto& v = options_.planning_views;
    h.Pod<std::int32_t>(v.num_viewpoints);
    h.Pod(v.min_elevation_rad);
    h.Pod<std::int32_t>(v.neighbours);
    h.Pod(v.measurement_cost);
    h.Pod(options_.pomdp.discount);
    h.Pod(options_.pomdp.revisit_penalty);
    h.Pod(options_.pomdp.min_root_probability);
    h.Pod(options_.pomdp_seconds);
    h.Pod(options_.pomdp_seed);
    path = (std::filesystem::path(options_.cache_dir) / ("active-policy-" + h.Hex() + ".policy")).string();
    if (std::filesystem::exists(path)) {
      auto loaded = LoadActivePolicy(pm.model, path);
      if (loaded.ok()) {
        spdlog::info("non-myopic policy loaded from '{}'", path);
        pm.pomdp = std::move(loaded).value();
        *source = "file";
        return &*pm.pomdp;
      }
      spdlog::warn("the cached policy '{}' is unusable ({}); solving again", path, loaded.status().ToString());
    }
  }
  spdlog::info("solving the POMDP of {} hypotheses x {} viewpoints ({:.1f} s budget)...", pm.model.hypotheses().size(),
               pm.model.views().size(), options_.pomdp_seconds);
  VANTAGE_ASSIGN_OR_RETURN(ActivePomdpPolicy solved,
                           SolveActivePomdp(pm.model, options_.pomdp, options_.pomdp_seconds, options_.pomdp_seed));
  spdlog::info("POMDP solved in {:.1f} s: expected reward in [{:.2f}, {:.2f}]", solved.solve_seconds,
               solved.lower_bound, solved.upper_bound);
  if (!path.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options_.cache_dir, ec);
    const std::string tmp = path + ".tmp." + std::to_string(getpid());
    Status st = SaveActivePolicy(solved, tmp);
    if (st.ok()) {
      std::filesystem::rename(tmp, path, ec);
      if (ec) st = Internal(ec.message());
    }
    if (st.ok()) {
      spdlog::info("cached the policy as '{}'", path);
    } else {
      std::filesystem::remove(tmp, ec);
      spdlog::warn("cannot cache the policy in '{}': {}", options_.cache_dir, st.ToString());
    }
  }
  pm.pomdp = std::move(solved);
  *source = "solved";
  return &*pm.pomdp;
}

// ---------------------------------------------------------------------------
// RPCs

grpc::Status SessionServiceImpl::CreateSession(grpc::ServerContext* context, const v1::CreateSessionRequest* request,
                                               v1::CreateSessionResponse* response) {
  const auto t0 = Clock::now();
  const char* rpc = "CreateSession";
  try {
    const auto ready = Backend();
    if (!ready) return Finish(rpc, t0, Unavailable());
    switch (request->mode()) {
      case v1::SESSION_MODE_ACTIVE:
        break;
      case v1::SESSION_MODE_INTERACTIVE:
        return Finish(rpc, t0,
                      grpc::Status(grpc::StatusCode::UNIMPLEMENTED,
                                   "mode SESSION_MODE_INTERACTIVE is reserved and not implemented yet; use "
                                   "SESSION_MODE_ACTIVE"));
      case v1::SESSION_MODE_UNSPECIFIED:
        return Finish(rpc, t0, Invalid("mode is SESSION_MODE_UNSPECIFIED; set SESSION_MODE_ACTIVE"));
      default:
        return Finish(rpc, t0, Invalid("mode " + std::to_string(request->mode()) + " is not a SessionMode"));
    }
    const SessionBackend& b = *ready->backend;
    auto config = DecodeSessionConfig(*request, *b.db->database, options_.max_hypotheses);
    if (!config.ok()) return Finish(rpc, t0, ToGrpcStatus(config.status()));
    {
      std::lock_guard lock(sessions_mutex_);
      if (static_cast<int>(sessions_.size()) >= options_.max_sessions)
        return Finish(
            rpc, t0,
            grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                         std::to_string(sessions_.size()) +
                             " sessions are open, the server's limit "
                             "(--max-sessions); close one (CloseSession) or wait for idle ones to expire (after " +
                             Num(options_.idle_timeout_s) + " s)"));
    }
    auto hyps = HypothesisSet::Create(config->classes, config->costs);
    if (!hyps.ok()) return Finish(rpc, t0, ToGrpcStatus(hyps.status()));
    auto planning = GetPlanningModel(*ready, std::move(hyps).value());
    if (!planning.ok()) return Finish(rpc, t0, ToGrpcStatus(planning.status()));
    std::shared_ptr<PlanningModel> pm = std::move(planning).value();

    auto session = std::make_shared<Session>();
    session->planning = pm;
    session->policy_kind = config->policy;
    session->seed = request->seed();
    const StoppingRule stop{config->stop_probability};
    switch (config->policy) {
      case PolicyKind::kStatic:
        session->policy = MakeStaticPolicy(pm->model);
        break;
      case PolicyKind::kRandom:
        session->policy = MakeRandomPolicy(pm->model, stop);
        break;
      case PolicyKind::kGreedyMi:
        session->policy = MakeGreedyMiPolicy(pm->model, stop);
        break;
      case PolicyKind::kNonMyopic: {
        std::string source;
        auto pomdp = GetPomdpPolicy(*ready, *pm, &source);
        if (!pomdp.ok()) return Finish(rpc, t0, ToGrpcStatus(pomdp.status()));
        session->policy = MakeNonMyopicPolicy(pm->model, **pomdp);
        v1::PolicySolve* solve = response->mutable_solve();
        solve->set_source(source);
        solve->set_solve_seconds((*pomdp)->solve_seconds);
        solve->set_lower_bound((*pomdp)->lower_bound);
        solve->set_upper_bound((*pomdp)->upper_bound);
        if (metrics_) metrics_->PolicyProvided(source);
        break;
      }
    }
    // A solve may outlast the client's deadline: then no session is opened.
    if (auto stop_reason = StopReason(context, "before the session was opened (the policy is cached now)"))
      return Finish(rpc, t0, *stop_reason);
    ActiveSessionOptions so = options_.session;
    so.seed = request->seed();
    const int n_views = pm->model.views().size();
    if (request->max_measurements_per_object() > 0)
      so.max_steps_per_object =
          static_cast<int>(std::min<std::uint32_t>(request->max_measurements_per_object(), n_views));
    const int max_measurements = so.max_steps_per_object > 0 ? so.max_steps_per_object : n_views;
    auto active = ActiveSession::Create(pm->model, *session->policy, so);
    if (!active.ok()) return Finish(rpc, t0, ToGrpcStatus(active.status()));
    session->active.emplace(std::move(active).value());
    session->created = Clock::now();
    session->Touch();
    int open = 0;
    {
      std::lock_guard lock(sessions_mutex_);
      if (static_cast<int>(sessions_.size()) >= options_.max_sessions)
        return Finish(rpc, t0,
                      grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                                   "--max-sessions sessions are open; close one or wait for idle ones to expire"));
      do {
        char id[17];
        std::snprintf(id, sizeof id, "%016llx", static_cast<unsigned long long>(id_engine_()));
        session->id = id;
      } while (sessions_.count(session->id));
      sessions_[session->id] = session;
      open = static_cast<int>(sessions_.size());
    }
    if (metrics_) metrics_->SetSessions(open);

    const HypothesisSet& h = pm->model.hypotheses();
    response->set_session_id(session->id);
    for (int i = 0; i < h.size(); ++i) SetHypothesis(h, i, response->add_hypotheses());
    response->set_policy(EncodePolicy(config->policy));
    response->mutable_costs()->set_lambda(h.costs().lambda);
    response->mutable_costs()->set_false_positive(h.costs().false_positive);
    response->mutable_costs()->set_false_negative(h.costs().false_negative);
    response->mutable_costs()->set_wrong_orientation(h.costs().wrong_orientation);
    response->set_stop_probability(config->stop_probability);
    response->set_seed(request->seed());
    response->set_planning_views(static_cast<std::uint32_t>(pm->model.views().size()));
    response->set_database_id(b.db->id);
    response->set_idle_timeout_s(options_.idle_timeout_s);
    response->set_max_measurements_per_object(static_cast<std::uint32_t>(max_measurements));
    response->set_total_ms(MsSince(t0));
    std::string classes;
    for (const auto& c : h.classes()) classes += (classes.empty() ? "" : ", ") + c.model;
    spdlog::info("session {} opened: {} policy, {} hypotheses ({}), seed {}; {} open", session->id,
                 PolicyKindName(config->policy), h.size(), classes, request->seed(), open);
    return Finish(rpc, t0, grpc::Status::OK);
  } catch (const std::exception& e) {
    return Finish(rpc, t0, grpc::Status(grpc::StatusCode::INTERNAL, std::string("CreateSession: ") + e.what()));
  }
}

grpc::Status SessionServiceImpl::Observe(grpc::ServerContext* context, const v1::ObserveRequest* request,
                                         v1::ObserveResponse* response) {
  const auto t0 = Clock::now();
  const char* rpc = "Observe";
  if (metrics_) metrics_->AddInFlight(1);
  struct Done {
    SessionMetrics* m;
    ~Done() {
      if (m) m->AddInFlight(-1);
    }
  } done{metrics_};
  try {
    const auto ready = Backend();
    if (!ready) return Finish(rpc, t0, Unavailable());
    std::shared_ptr<Session> session;
    if (grpc::Status st = FindSession(request->session_id(), &session); !st.ok()) return Finish(rpc, t0, st);

    // Decode and check everything first.
    const std::size_t max_pixels = options_.max_message_bytes / 2;
    PinholeCamera camera;
    DepthImage depth;
    const v1::Pose* pose = nullptr;
    std::string pose_field;
    Status st;
    switch (request->input_case()) {
      case v1::ObserveRequest::kDepthImage:
        st = DecodeDepthImage(request->depth_image(), "depth_image", max_pixels, &camera, &depth);
        if (request->depth_image().has_x_wc()) pose = &request->depth_image().x_wc();
        pose_field = "depth_image.X_WC";
        break;
      case v1::ObserveRequest::kCloud:
        st = DecodeOrganisedCloud(request->cloud(),
                                  request->has_cloud_intrinsics() ? &request->cloud_intrinsics() : nullptr, "cloud",
                                  "cloud_intrinsics", max_pixels, &camera, &depth);
        if (request->cloud().has_x_wc()) pose = &request->cloud().x_wc();
        pose_field = "cloud.X_WC";
        break;
      default:
        st = InvalidArgument("ObserveRequest.input is empty: set depth_image or cloud (with its X_WC)");
    }
    if (!st.ok()) return Finish(rpc, t0, ToGrpcStatus(st));
    if (!pose)
      return Finish(rpc, t0,
                    Invalid(pose_field + " is missing: Observe needs the pose of the camera in the world frame"));
    Pose3 X_WC;
    std::string world;
    if (st = DecodeCameraPose(*pose, pose_field, &X_WC, &world); !st.ok()) return Finish(rpc, t0, ToGrpcStatus(st));
    if (world != kWorld)
      return Finish(rpc, t0,
                    Invalid(pose_field + ".parent_frame is '" + world +
                            "'; a session works in the frame 'world' (or leave it empty)"));

    // Perception, outside the session's lock: clusters, occlusion states, the VP-Tree's top templates.
    const SessionBackend& b = *ready->backend;
    const OrganisedCloud cloud = DepthToCloud(depth, camera);
    auto seg = SegmentTabletop(cloud.points_C, b.db->recognizer->options().segmentation);
    if (!seg.ok()) return Finish(rpc, t0, ToGrpcStatus(seg.status()));
    const ObservationModelOptions& om = b.nominal->options();
    std::vector<ClusterObservation> clusters;
    for (size_t ci = 0; ci < seg->clusters.size(); ++ci) {
      if (auto stop = StopReason(context, "before cluster " + std::to_string(ci) + " was classified"))
        return Finish(rpc, t0, *stop);
      const Cluster& c = seg->clusters[ci];
      ClusterObservation obs;
      obs.centroid_W = X_WC * c.centroid.cast<double>();
      obs.num_points = static_cast<int>(c.points.size());
      const size_t stride = std::max<size_t>(1, c.points.size() / 500);
      for (size_t i = 0; i < c.points.size(); i += stride) obs.footprint_W.push_back(X_WC * c.points[i].cast<double>());
      obs.psi = DetectOcclusionState(depth, ClusterMask(c.points, camera), om.occlusion);
      ClusterClassification cls;
      if (obs.psi != kFullyOccluded) {
        const grpc::Status cs = b.classifier->Classify(c.points, Deadline(context), &cls);
        if (cs.error_code() == grpc::StatusCode::INVALID_ARGUMENT) {
          spdlog::debug("Observe: cluster {} not classified ({}): no detection", ci, cs.error_message());
          cls = {};
        } else if (!cs.ok()) {
          return Finish(rpc, t0, cs);
        }
        if (cls.num_features < om.min_features) cls.top_template = -1;  // as the observation model was learned
      }
      obs.top_template = cls.top_template;
      clusters.push_back(obs);
      v1::ObservedCluster* out = response->add_clusters();
      SetVector(obs.centroid_W, out->mutable_centroid_w_m());
      out->set_num_points(obs.num_points);
      out->set_num_features(cls.num_features);
      out->set_detected(obs.top_template >= 0);
      if (obs.top_template >= 0) {
        const auto& t = b.db->database->templates()[obs.top_template];
        out->set_top_model(b.db->database->models()[t.model_index].name);
        out->set_top_view_index(t.view_index);
        out->set_top_score(cls.score);
      }
      out->set_occlusion(OcclusionStateName(obs.psi));
    }
    response->set_table_found(seg->plane_found);

    // The update, all or nothing: on a copy, committed when every step succeeded.
    std::lock_guard lock(session->mutex);
    const ActiveSession& as = *session->active;
    ActiveSession next = as;
    if (Status u = next.Observe(X_WC, clusters); !u.ok()) return Finish(rpc, t0, ToGrpcStatus(u));
    // The object under evaluation, in the field of view but joined by no
    // cluster (hidden behind another object, or segmented into a neighbour):
    // a fully occluded "no detection" measurement from this viewpoint — no
    // information about its class, but the view counts as visited. Without
    // it the policy would propose the same view again and again.
    if (const TrackedObject* was = as.Find(as.current_object())) {
      const TrackedObject* now = next.Find(was->id);
      const Vec3 p_C = X_WC.inverse() * now->centroid_W;
      const auto uv = camera.Project(p_C);
      const bool in_view = p_C.z() > 0 && uv && uv->x() >= 0 && uv->y() >= 0 && uv->x() <= camera.width_px - 1 &&
                           uv->y() <= camera.height_px - 1;
      if (!now->decided && now->measurements == was->measurements && in_view) {
        ClusterObservation unseen;
        unseen.centroid_W = now->centroid_W;
        unseen.top_template = -1;
        unseen.psi = kFullyOccluded;
        if (Status u = next.Observe(X_WC, {unseen}); !u.ok()) return Finish(rpc, t0, ToGrpcStatus(u));
        response->set_unseen_object_id(was->id);
      }
    }
    const HypothesisSet& h = session->planning->model.hypotheses();
    for (const auto& o : next.objects()) {
      const TrackedObject* old = as.Find(o.id);
      if (!old || old->measurements != o.measurements) SetObject(h, o, response->add_objects());
    }
    *session->active = std::move(next);
    response->set_observations(++session->observations);
    response->set_total_ms(MsSince(t0));
    session->Touch();
    spdlog::info("Observe {}: {} clusters, {} objects updated, table {} in {:.1f} ms", session->id,
                 response->clusters_size(), response->objects_size(), seg->plane_found ? "found" : "not found",
                 response->total_ms());
    return Finish(rpc, t0, grpc::Status::OK);
  } catch (const std::exception& e) {
    return Finish(rpc, t0, grpc::Status(grpc::StatusCode::INTERNAL, std::string("Observe: ") + e.what()));
  }
}

grpc::Status SessionServiceImpl::NextBestView(grpc::ServerContext*, const v1::NextBestViewRequest* request,
                                              v1::NextBestViewResponse* response) {
  const auto t0 = Clock::now();
  const char* rpc = "NextBestView";
  try {
    if (!Backend()) return Finish(rpc, t0, Unavailable());
    std::shared_ptr<Session> session;
    if (grpc::Status st = FindSession(request->session_id(), &session); !st.ok()) return Finish(rpc, t0, st);
    std::lock_guard lock(session->mutex);
    auto next = session->active->NextBestView();
    if (!next.ok()) return Finish(rpc, t0, ToGrpcStatus(next.status()));
    switch (next->kind) {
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
    if (next->kind != NextView::Kind::kDone) SetPose(next->X_WC, kWorld, "camera", response->mutable_x_wc());
    response->set_object_id(next->kind == NextView::Kind::kMove ? next->object_id : 0);
    response->set_view_index(next->kind == NextView::Kind::kMove ? next->view : -1);
    const HypothesisSet& h = session->planning->model.hypotheses();
    for (int id : next->decided_now)
      if (const TrackedObject* o = session->active->Find(id)) SetDecision(h, *o, response->add_decisions());
    for (const auto& d : response->decisions())
      spdlog::info("session {}: object {} decided: {} (p = {:.2f})", session->id, d.object_id(), d.hypothesis(),
                   d.probability());
    session->Touch();
    response->set_total_ms(MsSince(t0));
    return Finish(rpc, t0, grpc::Status::OK);
  } catch (const std::exception& e) {
    return Finish(rpc, t0, grpc::Status(grpc::StatusCode::INTERNAL, std::string("NextBestView: ") + e.what()));
  }
}

grpc::Status SessionServiceImpl::GetBelief(grpc::ServerContext*, const v1::GetBeliefRequest* request,
                                           v1::GetBeliefResponse* response) {
  const auto t0 = Clock::now();
  const char* rpc = "GetBelief";
  try {
    if (!Backend()) return Finish(rpc, t0, Unavailable());
    std::shared_ptr<Session> session;
    if (grpc::Status st = FindSession(request->session_id(), &session); !st.ok()) return Finish(rpc, t0, st);
    std::lock_guard lock(session->mutex);
    const ActiveSession& as = *session->active;
    const HypothesisSet& h = session->planning->model.hypotheses();
    if (request->object_id() != 0) {
      const TrackedObject* o = as.Find(request->object_id());
      if (!o)
        return Finish(
            rpc, t0,
            grpc::Status(grpc::StatusCode::NOT_FOUND, "object_id: session " + session->id + " has no object " +
                                                          std::to_string(request->object_id()) + " (" +
                                                          std::to_string(as.objects().size()) + " objects)"));
      SetObject(h, *o, response->add_objects());
    } else {
      for (const auto& o : as.objects()) SetObject(h, o, response->add_objects());
    }
    response->set_current_object_id(std::max(0, as.current_object()));
    response->set_observations(session->observations);
    for (int i = 0; i < h.size(); ++i) SetHypothesis(h, i, response->add_hypotheses());
    return Finish(rpc, t0, grpc::Status::OK);
  } catch (const std::exception& e) {
    return Finish(rpc, t0, grpc::Status(grpc::StatusCode::INTERNAL, std::string("GetBelief: ") + e.what()));
  }
}

grpc::Status SessionServiceImpl::CloseSession(grpc::ServerContext*, const v1::CloseSessionRequest* request,
                                              v1::CloseSessionResponse*) {
  const auto t0 = Clock::now();
  const char* rpc = "CloseSession";
  if (!Backend()) return Finish(rpc, t0, Unavailable());
  if (request->session_id().empty()) return Finish(rpc, t0, Invalid("session_id is empty"));
  int open = 0;
  {
    std::lock_guard lock(sessions_mutex_);
    if (sessions_.erase(request->session_id()) == 0)
      return Finish(rpc, t0,
                    grpc::Status(grpc::StatusCode::NOT_FOUND, "session_id: no session '" + request->session_id() +
                                                                  "' (never created, closed, or expired)"));
    open = static_cast<int>(sessions_.size());
  }
  if (metrics_) {
    metrics_->SessionEnded("closed");
    metrics_->SetSessions(open);
  }
  spdlog::info("session {} closed; {} open", request->session_id(), open);
  return Finish(rpc, t0, grpc::Status::OK);
}

grpc::Status SessionServiceImpl::ListSessions(grpc::ServerContext*, const v1::ListSessionsRequest*,
                                              v1::ListSessionsResponse* response) {
  const auto t0 = Clock::now();
  const char* rpc = "ListSessions";
  if (!Backend()) return Finish(rpc, t0, Unavailable());
  std::vector<std::shared_ptr<Session>> sessions;
  {
    std::lock_guard lock(sessions_mutex_);
    for (const auto& [id, s] : sessions_) sessions.push_back(s);
  }
  std::sort(sessions.begin(), sessions.end(), [](const auto& a, const auto& b) {
    return a->created != b->created ? a->created < b->created : a->id < b->id;
  });
  for (const auto& s : sessions) {
    v1::SessionInfo* info = response->add_sessions();
    info->set_session_id(s->id);
    info->set_mode(v1::SESSION_MODE_ACTIVE);
    info->set_policy(EncodePolicy(s->policy_kind));
    const HypothesisSet& h = s->planning->model.hypotheses();
    for (const auto& c : h.classes()) info->add_classes_of_interest(c.model);
    info->set_num_hypotheses(static_cast<std::uint32_t>(h.size()));
    info->set_seed(s->seed);
    info->set_age_s(SecondsSince(s->created));
    info->set_idle_s(s->IdleSeconds());
    std::lock_guard lock(s->mutex);
    info->set_observations(s->observations);
    info->set_objects(static_cast<int>(s->active->objects().size()));
    int decided = 0;
    for (const auto& o : s->active->objects()) decided += o.decided;
    info->set_decided(decided);
  }
  response->set_max_sessions(static_cast<std::uint32_t>(options_.max_sessions));
  response->set_idle_timeout_s(options_.idle_timeout_s);
  return Finish(rpc, t0, grpc::Status::OK);
}

int SessionServiceImpl::ExpireIdleSessions() {
  std::vector<std::string> expired;
  int open = 0;
  {
    std::lock_guard lock(sessions_mutex_);
    for (auto it = sessions_.begin(); it != sessions_.end();) {
      if (it->second->IdleSeconds() > options_.idle_timeout_s) {
        expired.push_back(it->first);
        it = sessions_.erase(it);  // a call still running on it keeps its own reference
      } else {
        ++it;
      }
    }
    open = static_cast<int>(sessions_.size());
  }
  for (const auto& id : expired) {
    spdlog::info("session {} expired after {} s without a call", id, Num(options_.idle_timeout_s));
    if (metrics_) metrics_->SessionEnded("expired");
  }
  if (metrics_ && !expired.empty()) metrics_->SetSessions(open);
  return static_cast<int>(expired.size());
}

void SessionServiceImpl::ReaperLoop() {
  // Checks a few times per timeout, at most once a second.
  const auto period = std::chrono::duration<double>(std::clamp(options_.idle_timeout_s / 4, 0.01, 1.0));
  std::unique_lock lock(reaper_mutex_);
  while (!stopping_) {
    reaper_cv_.wait_for(lock, period, [this] { return stopping_; });
    if (stopping_) break;
    lock.unlock();
    ExpireIdleSessions();
    lock.lock();
  }
}

}  // namespace vantage::server
