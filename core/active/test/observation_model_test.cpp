// The nominal observation model on a small database, its projection onto
// hypotheses and planning views, and the view policies on it.
#include "core/active/observation_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <set>
#include <unistd.h>

#include "core/active/active_pomdp.h"
#include "core/active/active_session.h"
#include "core/active/detector_sensor.h"
#include "core/active/policies.h"
#include "core/active/pomdp_io.h"
#include "core/recognition/recognizer.h"
#include "core/recognition/templates.h"
#include "core/render/renderer.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;
const std::vector<std::string> kModels = {"handlebottle", "watercan", "gastank"};
const PinholeCamera kCamera = PinholeCamera::AsusXtion();

const ObjectDatabase& Objects() {
  static const ObjectDatabase db = [] {
    ObjectDatabase d;
    for (const auto& n : kModels) EXPECT_TRUE(d.Add(*ObjectDatabase::Builtin().Find(n)).ok());
    return d;
  }();
  return db;
}

const RecognitionDatabase& Database() {
  static const RecognitionDatabase db = [] {
    RecognitionDatabaseOptions o;
    o.templates.num_viewpoints = 16;
    auto built = RecognitionDatabase::Build(Objects(), o);
    EXPECT_TRUE(built.ok()) << built.status().ToString();
    return std::move(built).value();
  }();
  return db;
}

ObservationModelOptions SmallOptions() {
  ObservationModelOptions o;
  o.num_fine_viewpoints = 16;
  o.samples = 2;
  o.seed = 5;
  return o;
}

std::shared_ptr<const NominalObservationModel> Nominal() {
  static std::shared_ptr<const NominalObservationModel> m = [] {
    int last_done = 0, last_total = 0;
    auto built = NominalObservationModel::Build(Database(), Objects(), SmallOptions(), [&](int d, int t) {
      EXPECT_GT(d, last_done);
      last_done = d, last_total = t;
    });
    EXPECT_TRUE(built.ok()) << built.status().ToString();
    EXPECT_EQ(last_done, last_total);
    EXPECT_EQ(last_total, 16 * 3);
    return std::make_shared<const NominalObservationModel>(std::move(built).value());
  }();
  return m;
}

ObservationModel Model() {
  auto hyps = HypothesisSet::Create({{"handlebottle", YawHypotheses(6)}});
  auto views = PlanningViews::Create();
  EXPECT_TRUE(hyps.ok() && views.ok());
  auto model = ObservationModel::Create(Nominal(), Database(), *hyps, *views);
  EXPECT_TRUE(model.ok()) << model.status().ToString();
  return std::move(model).value();
}

TEST(ObservationSpace, TemplatesOfInterestKeepTheirViewOthersOnlyTheModel) {
  auto hyps = HypothesisSet::Create({{"watercan", YawHypotheses(2)}});
  ASSERT_TRUE(hyps.ok());
  auto space = ObservationSpace::Create(Database(), *hyps);
  ASSERT_TRUE(space.ok());
  EXPECT_EQ(space->size(), 16 * 1 + 2 + 1);
  const auto& db = Database();
  for (size_t t = 0; t < db.templates().size(); ++t) {
    const auto& rec = db.templates()[t];
    const int z = space->FromTemplate(static_cast<int>(t));
    if (db.models()[rec.model_index].name == "watercan") EXPECT_EQ(z, rec.view_index);
    else EXPECT_GE(z, 16);
  }
  EXPECT_EQ(space->FromTemplate(-1), space->no_detection());
  EXPECT_EQ(space->Name(space->no_detection()), "no-detection");
  auto unknown = HypothesisSet::Create({{"no-such-model", YawHypotheses(2)}});
  EXPECT_EQ(ObservationSpace::Create(Database(), *unknown).status().code(), StatusCode::kNotFound);
}

TEST(NominalObservationModel, NoiseFreeishDetectorMostlyNamesTheRightModel) {
  const auto nm = Nominal();
  const auto& db = Database();
  int right = 0, total = 0;
  for (int v = 0; v < nm->num_views(); ++v)
    for (int m = 0; m < nm->num_models(); ++m)
      for (int k = 0; k < nm->samples(); ++k) {
        const int t = nm->TopTemplate(v, m, kNotOccluded, k);
        ++total;
        right += t >= 0 && db.templates()[t].model_index == m;
        EXPECT_EQ(nm->TopTemplate(v, m, kFullyOccluded, k), -1);
      }
  EXPECT_GT(static_cast<double>(right) / total, 0.8);
  EXPECT_GT(nm->build_seconds(), 0);
}

TEST(NominalObservationModel, SaveLoadKeepsEverySampleAndTheKey) {
  const auto nm = Nominal();
  const std::string path =
      (std::filesystem::temp_directory_path() / ("vantage_obs_" + std::to_string(getpid()) + ".bin")).string();
  ASSERT_TRUE(nm->Save(path).ok());
  auto back = NominalObservationModel::Load(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->key(), nm->key());
  EXPECT_EQ(back->key(), NominalObservationModel::Key(Database(), SmallOptions()));
  for (int v = 0; v < nm->num_views(); ++v)
    for (int m = 0; m < nm->num_models(); ++m)
      for (int psi = 0; psi < kNumOcclusionStates; ++psi)
        for (int k = 0; k < nm->samples(); ++k)
          ASSERT_EQ(back->TopTemplate(v, m, psi, k), nm->TopTemplate(v, m, psi, k));
  ObservationModelOptions other = SmallOptions();
  other.samples = 3;
  EXPECT_NE(NominalObservationModel::Key(Database(), other), nm->key());
  std::filesystem::resize_file(path, 100);
  EXPECT_EQ(NominalObservationModel::Load(path).status().code(), StatusCode::kDataLoss);
  std::filesystem::remove(path);
  EXPECT_EQ(NominalObservationModel::Load(path).status().code(), StatusCode::kNotFound);
}

TEST(ObservationModel, EveryRowIsASmoothedDistribution) {
  const ObservationModel model = Model();
  for (int x = 0; x < model.views().size(); ++x)
    for (int h = 0; h < model.hypotheses().size(); ++h) {
      double sum = 0;
      for (float p : model.PlanningTable(x)[h]) {
        EXPECT_GT(p, 0.0f);
        sum += p;
      }
      EXPECT_NEAR(sum, 1.0, 1e-5);
    }
}

TEST(ObservationModel, LookupFollowsTheObjectsRotation) {
  // Rotating the object by a hypothesis' yaw and the camera with it must give
  // that hypothesis the likelihoods the yaw-0 hypothesis has for the unrotated camera.
  const ObservationModel model = Model();
  const Mat3 R = RotationFromYawPitchRoll(kPi / 3, 0, 0);  // hypothesis 1 is yaw 60°
  for (int x = 0; x < model.views().size(); x += 5) {
    const Vec3 dir = model.views().direction_W(x);
    const Mat3 R_WC = LookAt(dir, Vec3::Zero()).linear();
    for (int psi : {int{kNotOccluded}, int{kOccludedLeft}, kOccludedTop | kOccludedRight})
      for (int z = 0; z < model.num_observations(); ++z) {
        const auto at_zero = model.Likelihoods(z, dir, R_WC, psi);
        const auto rotated = model.Likelihoods(z, R * dir, R * R_WC, psi);
        ASSERT_FLOAT_EQ(rotated[1], at_zero[0]) << "x=" << x << " z=" << z << " psi=" << psi;
        ASSERT_FLOAT_EQ(rotated[2], at_zero[1]);
      }
  }
}

TEST(ObservationModel, RefusesANominalModelOfAnotherDatabase) {
  ObjectDatabase two;
  ASSERT_TRUE(two.Add(*ObjectDatabase::Builtin().Find("handlebottle")).ok());
  ASSERT_TRUE(two.Add(*ObjectDatabase::Builtin().Find("cups")).ok());
  RecognitionDatabaseOptions o;
  o.templates.num_viewpoints = 8;
  auto other = RecognitionDatabase::Build(two, o);
  ASSERT_TRUE(other.ok());
  auto hyps = HypothesisSet::Create({{"handlebottle", YawHypotheses(6)}});
  auto views = PlanningViews::Create();
  EXPECT_EQ(ObservationModel::Create(Nominal(), *other, *hyps, *views).status().code(), StatusCode::kInvalidArgument);
}

// A measurement drawn from the model's own planning table for a true hypothesis.
MeasureFn SampleFrom(const ObservationModel& model, int truth, RandomEngine& rng) {
  return [&model, truth, &rng](int view) -> Result<Measurement> {
    const auto& row = model.PlanningTable(view)[truth];
    std::discrete_distribution<int> pick(row.begin(), row.end());
    const int z = pick(rng);
    return Measurement{z, kNotOccluded, model.PlanningLikelihoods(view, z)};
  };
}

TEST(Policies, StaticLooksOnceOthersNeverRevisit) {
  const ObservationModel model = Model();
  RandomEngine rng = MakeEngine(11);
  const auto stat = MakeStaticPolicy(model);
  const auto rnd = MakeRandomPolicy(model);
  const auto gmi = MakeGreedyMiPolicy(model);
  for (int truth = 0; truth < model.hypotheses().size(); ++truth)
    for (int start = 0; start < model.views().size(); start += 7) {
      auto s = RunEpisode(model, *stat, start, SampleFrom(model, truth, rng), truth, rng);
      ASSERT_TRUE(s.ok());
      EXPECT_EQ(s->steps.size(), 1u);
      EXPECT_DOUBLE_EQ(s->movement_cost, 0.0);
      for (const ViewPolicy* p : {rnd.get(), gmi.get()}) {
        auto e = RunEpisode(model, *p, start, SampleFrom(model, truth, rng), truth, rng);
        ASSERT_TRUE(e.ok()) << e.status().ToString();
        std::set<int> seen;
        for (const auto& step : e->steps) EXPECT_TRUE(seen.insert(step.view).second) << PolicyKindName(p->kind());
        // Stops as soon as a hypothesis reaches 0.6, or when every view is used.
        for (size_t i = 0; i + 1 < e->steps.size(); ++i)
          EXPECT_LT(*std::max_element(e->steps[i].belief.begin(), e->steps[i].belief.end()), 0.6);
        const auto& last = e->steps.back().belief;
        if (e->steps.size() < static_cast<size_t>(model.views().size())) {
          EXPECT_GE(last[e->decision], 0.6);
        }
        EXPECT_NEAR(e->measurement_cost, static_cast<double>(e->steps.size()), 1e-12);
        EXPECT_DOUBLE_EQ(e->decision_cost, e->decision == truth ? 0.0 : 75.0);
      }
    }
}

TEST(ActivePomdp, ExportParsesBackToTheSameModel) {
  const ObservationModel model = Model();
  auto pomdp = BuildActivePomdp(model);
  ASSERT_TRUE(pomdp.ok()) << pomdp.status().ToString();
  EXPECT_EQ(pomdp->num_states, 42 * 7 + 1);
  EXPECT_EQ(pomdp->num_actions, 42 + 7);
  EXPECT_EQ(pomdp->num_observations, model.num_observations() + 1);
  auto text = FormatPomdp(*pomdp);
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("values: reward"), std::string::npos);
  auto back = ParsePomdpString(*text);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->num_states, pomdp->num_states);
  EXPECT_DOUBLE_EQ(back->discount, pomdp->discount);
  for (int a = 0; a < pomdp->num_actions; ++a)
    for (int s = 0; s < pomdp->num_states; ++s) {
      ASSERT_NEAR(back->reward[a][s], pomdp->reward[a][s], 1e-9);
      auto dense = [](const std::vector<SparseEntry>& row, int n) {
        std::vector<double> d(n, 0.0);
        for (const auto& e : row) d[e.index] += e.p;
        return d;
      };
      const auto t0 = dense(pomdp->transition[a][s], pomdp->num_states), t1 = dense(back->transition[a][s], back->num_states);
      const auto o0 = dense(pomdp->observation[a][s], pomdp->num_observations),
                 o1 = dense(back->observation[a][s], back->num_observations);
      for (size_t i = 0; i < t0.size(); ++i) ASSERT_NEAR(t0[i], t1[i], 1e-9);
      for (size_t i = 0; i < o0.size(); ++i) ASSERT_NEAR(o0[i], o1[i], 1e-9);
    }
  // The terminal state self-loops with reward exactly 0 under every action.
  const int terminal = pomdp->num_states - 1;
  for (int a = 0; a < pomdp->num_actions; ++a) {
    EXPECT_EQ(pomdp->reward[a][terminal], 0.0);
    ASSERT_EQ(pomdp->transition[a][terminal].size(), 1u);
    EXPECT_EQ(pomdp->transition[a][terminal][0].index, terminal);
  }
}

TEST(ActivePomdp, NonMyopicPolicyNeverRevisitsAndBeatsStaticOnItsOwnModel) {
  const ObservationModel model = Model();
  auto solved = SolveActivePomdp(model, ActivePomdpOptions{}, 1500, 1);
  ASSERT_TRUE(solved.ok()) << solved.status().ToString();
  EXPECT_LE(solved->lower_bound, solved->upper_bound + 1e-9);
  // Certain of a hypothesis, the policy decides it at once (value 0).
  const int X = model.views().size(), M = model.hypotheses().size();
  for (int x = 0; x < X; x += 10)
    for (int h = 0; h < M; ++h) {
      Belief certain(M, 0.0);
      certain[h] = 1.0;
      EXPECT_EQ(solved->policy.BestAction(ActiveBelief(x, certain)), X + h) << "x=" << x << " h=" << h;
      EXPECT_NEAR(solved->policy.Value(ActiveBelief(x, certain)), 0.0, 1e-9);
    }
  const auto nvp = MakeNonMyopicPolicy(model, *solved);
  const auto stat = MakeStaticPolicy(model);
  RandomEngine rng = MakeEngine(2);
  double nvp_cost = 0, static_cost = 0;
  int episodes = 0;
  for (int truth = 0; truth < model.hypotheses().size(); ++truth)
    for (int start = 0; start < model.views().size(); start += 3) {
      auto e = RunEpisode(model, *nvp, start, SampleFrom(model, truth, rng), truth, rng);
      ASSERT_TRUE(e.ok()) << e.status().ToString();
      std::set<int> seen;
      for (const auto& step : e->steps) EXPECT_TRUE(seen.insert(step.view).second);
      auto s = RunEpisode(model, *stat, start, SampleFrom(model, truth, rng), truth, rng);
      ASSERT_TRUE(s.ok());
      nvp_cost += e->total_cost();
      static_cost += s->total_cost();
      ++episodes;
    }
  EXPECT_LT(nvp_cost / episodes, static_cost / episodes);
  // Saved beside the database and loaded back, it chooses the same actions.
  const std::string path =
      (std::filesystem::temp_directory_path() / ("vantage_policy_" + std::to_string(getpid()) + ".policy")).string();
  ASSERT_TRUE(SaveActivePolicy(*solved, path).ok());
  auto loaded = LoadActivePolicy(model, path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ASSERT_EQ(loaded->policy.alpha_vectors.size(), solved->policy.alpha_vectors.size());
  const Belief b = UniformBelief(model.hypotheses().size());
  for (int x = 0; x < model.views().size(); ++x)
    EXPECT_EQ(loaded->policy.BestAction(ActiveBelief(x, b)), solved->policy.BestAction(ActiveBelief(x, b)));
  // Run as a session's policy, the loaded copy walks the same episodes.
  const auto loaded_nvp = MakeNonMyopicPolicy(model, *loaded);
  for (int truth = 0; truth < model.hypotheses().size(); ++truth) {
    RandomEngine a = MakeEngine(7 + truth), c = MakeEngine(7 + truth);
    auto e1 = RunEpisode(model, *nvp, 3, SampleFrom(model, truth, a), truth, a);
    auto e2 = RunEpisode(model, *loaded_nvp, 3, SampleFrom(model, truth, c), truth, c);
    ASSERT_TRUE(e1.ok() && e2.ok());
    ASSERT_EQ(e1->steps.size(), e2->steps.size()) << "truth " << truth;
    for (std::size_t i = 0; i < e1->steps.size(); ++i) EXPECT_EQ(e1->steps[i].view, e2->steps[i].view);
    EXPECT_EQ(e1->decision, e2->decision);
  }
  std::filesystem::remove(path);
}

TEST(ActivePomdp, TheMemoryEstimateCountsTheModelAndARefusalComesBeforeBuildingIt) {
  const ObservationModel model = Model();
  auto pomdp = BuildActivePomdp(model);
  ASSERT_TRUE(pomdp.ok());
  // The analytic successor count is the built model's.
  const int M = model.hypotheses().size();
  PomdpBelief root;
  for (int h = 0; h < M; ++h) root.entries.push_back({h, 1.0 / M});
  const PomdpSize measured = MeasurePomdp(*pomdp, {{root, 1.0}});
  const PomdpSolverOptions so;
  const ActiveSolveBytes need = EstimateActiveSolveBytes(model, so);
  EXPECT_EQ(need.solver, EstimatePomdpSolveBytes(measured, so));
  EXPECT_GT(need.model, static_cast<std::size_t>(pomdp->num_actions) * pomdp->num_states * sizeof(double));
  // 511 orientations (the server's limit) do not fit the default 2 GiB.
  auto big = HypothesisSet::Create({{"handlebottle", YawHypotheses(511)}});
  ASSERT_TRUE(big.ok());
  auto big_model = ObservationModel::Create(Nominal(), Database(), *big, model.views());
  ASSERT_TRUE(big_model.ok());
  const ActiveSolveBytes big_need = EstimateActiveSolveBytes(*big_model, so);
  EXPECT_GT(big_need.total(), std::size_t{2} << 30);
  PomdpSolveLimits limits;
  limits.max_memory_bytes = std::size_t{2} << 30;
  const auto t0 = std::chrono::steady_clock::now();
  auto refused = SolveActivePomdp(*big_model, ActivePomdpOptions{}, 1000, 0, limits);
  ASSERT_EQ(refused.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(refused.status().message().find("512 hypotheses x 42 viewpoints (21505 states)"), std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("over its bound of 2048 MiB"), std::string::npos);
  std::printf("memory estimate: %zu MiB for 7 hypotheses, %zu MiB for 512; refused in %.3f s\n",
              need.total() >> 20, big_need.total() >> 20,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

TEST(ActivePomdp, APolicyOfAnotherModelIsRejectedNamingTheMismatch) {
  const ObservationModel model = Model();
  auto pomdp = BuildActivePomdp(model);
  ASSERT_TRUE(pomdp.ok());
  const std::string dir = std::filesystem::temp_directory_path() / ("vantage_fit_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  // A vector one state short (a model with one hypothesis fewer, say).
  PomdpPolicy short_vectors;
  short_vectors.num_states = pomdp->num_states - 1;
  short_vectors.alpha_vectors = {{0, std::vector<double>(pomdp->num_states - 1, 0.0)}};
  ASSERT_TRUE(WritePolicyFile(short_vectors, dir + "/short.policy").ok());
  auto r = LoadActivePolicy(model, dir + "/short.policy");
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("vectorLength " + std::to_string(pomdp->num_states - 1)), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find(std::to_string(pomdp->num_states) + " states"), std::string::npos);
  // The right length, an action past the model's.
  PomdpPolicy bad_action;
  bad_action.num_states = pomdp->num_states;
  bad_action.alpha_vectors = {{0, std::vector<double>(pomdp->num_states, 0.0)},
                              {pomdp->num_actions, std::vector<double>(pomdp->num_states, 0.0)}};
  ASSERT_TRUE(WritePolicyFile(bad_action, dir + "/action.policy").ok());
  r = LoadActivePolicy(model, dir + "/action.policy");
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("vector 1 has action " + std::to_string(pomdp->num_actions)), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find(std::to_string(pomdp->num_actions) + " actions"), std::string::npos);
  EXPECT_EQ(LoadActivePolicy(model, dir + "/missing.policy").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(CheckPolicyFits(PomdpPolicy{}, *pomdp).code(), StatusCode::kInvalidArgument);
  std::filesystem::remove_all(dir);
}

TEST(ActiveSession, TracksObjectsAndDecidesThroughTheLoop) {
  const ObservationModel model = Model();
  const auto gmi = MakeGreedyMiPolicy(model);
  auto session = ActiveSession::Create(model, *gmi);
  ASSERT_TRUE(session.ok());
  EXPECT_EQ(session->NextBestView().status().code(), StatusCode::kFailedPrecondition);
  // Two objects 30 cm apart; the detector sees a handlebottle template for the
  // first and the gastank for the second.
  const auto& db = Database();
  int bottle_template = -1, gastank_template = -1;
  for (size_t t = 0; t < db.templates().size(); ++t) {
    const std::string& name = db.models()[db.templates()[t].model_index].name;
    if (name == "handlebottle" && bottle_template < 0) bottle_template = static_cast<int>(t);
    if (name == "gastank" && gastank_template < 0) gastank_template = static_cast<int>(t);
  }
  const Vec3 a(0.0, 0.0, 0.1), b(0.3, 0.0, 0.1);
  const Pose3 X_WC = LookAt(Vec3(-0.8, 0.2, 0.6), Vec3(0.15, 0, 0.1));
  ASSERT_TRUE(session->Observe(X_WC, kCamera, {{a, bottle_template, kNotOccluded, 500}, {b, gastank_template, kNotOccluded, 500}}).ok());
  ASSERT_EQ(session->objects().size(), 2u);
  // A cluster 2 cm from the first object joins it.
  ASSERT_TRUE(session->Observe(X_WC, kCamera, {{a + Vec3(0.02, 0, 0), bottle_template, kNotOccluded, 500}}).ok());
  ASSERT_EQ(session->objects().size(), 2u);
  EXPECT_EQ(session->objects()[0].measurements, 2);
  // Seen from the other side, the visible half of the first object has its
  // centroid 9 cm away, but its footprint overlaps what was seen: same object.
  {
    auto s2 = ActiveSession::Create(model, *gmi);
    ASSERT_TRUE(s2.ok());
    std::vector<Vec3> near_half, far_half;
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 10; ++j) {
        near_half.push_back(Vec3(-0.10 + 0.01 * i, -0.10 + 0.01 * j, 0.1));  // y in [-0.10, 0.00]
        far_half.push_back(Vec3(-0.10 + 0.01 * i, -0.01 + 0.01 * j, 0.1));   // y in [-0.01, 0.08]
      }
    ClusterObservation first{Vec3(0, -0.05, 0.1), bottle_template, kNotOccluded, 200, near_half};
    ClusterObservation second{Vec3(0, 0.04, 0.1), bottle_template, kNotOccluded, 200, far_half};
    ASSERT_TRUE(s2->Observe(X_WC, kCamera, {first}).ok());
    ASSERT_TRUE(s2->Observe(X_WC, kCamera, {second}).ok());
    EXPECT_EQ(s2->objects().size(), 1u);
    ClusterObservation elsewhere{Vec3(0.5, 0.3, 0.1), bottle_template, kNotOccluded, 200, {Vec3(0.5, 0.3, 0.1)}};
    ASSERT_TRUE(s2->Observe(X_WC, kCamera, {elsewhere}).ok());
    EXPECT_EQ(s2->objects().size(), 2u);
  }
  // Bad input changes nothing.
  const Belief before = session->objects()[0].belief;
  Pose3 bad = X_WC;
  bad.translation().x() = NAN;
  EXPECT_EQ(session->Observe(bad, kCamera, {{a, bottle_template, kNotOccluded, 500}}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(session->Observe(X_WC, kCamera, {{a, 1 << 20, kNotOccluded, 500}}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(session->objects()[0].belief, before);
  // The object more likely to be of interest is evaluated first.
  auto next = session->NextBestView();
  ASSERT_TRUE(next.ok());
  if (next->kind == NextView::Kind::kMove) {
    EXPECT_EQ(next->object_id, session->objects()[0].id);
    EXPECT_TRUE(IsValidPose(next->X_WC));
  }
  // Keep answering with the same detector output until everything is decided.
  for (int step = 0; step < 200 && next.ok() && next->kind != NextView::Kind::kDone; ++step) {
    const Pose3 cam = next->X_WC;
    const TrackedObject* obj = session->Find(next->object_id);
    std::vector<ClusterObservation> seen;
    if (obj) seen.push_back({obj->centroid_W, obj->id == 1 ? bottle_template : gastank_template, kNotOccluded, 500});
    ASSERT_TRUE(session->Observe(cam, kCamera, seen).ok());
    next = session->NextBestView();
  }
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(next->kind, NextView::Kind::kDone);
  for (const auto& o : session->objects()) EXPECT_TRUE(o.decided);
  EXPECT_NE(session->objects()[1].decision, -1);
}

}  // namespace
}  // namespace vantage

namespace vantage {
namespace {

// A noise-free view of one isolated model from fine viewpoint `v` of the
// learner's view sphere: the depth image and the object's points and mask.
struct IsolatedView {
  DepthImage depth;
  LabelledObject object;
};
IsolatedView RenderIsolated(const std::string& model_name, const Vec3& dir_O, const ObservationModelOptions& o) {
  const ObjectModel& model = *Objects().Find(model_name);
  Renderer renderer;
  const int mesh = renderer.AddMesh(model.mesh).value();
  auto scene = renderer.CreateScene();
  EXPECT_TRUE(scene->AddInstance(mesh, Pose3::Identity(), 1).ok());
  scene->Commit();
  const Vec3 centre = TemplateCentre(model);
  const Pose3 X_OC = LookAt(centre + o.radius_m * dir_O, centre, Vec3::UnitZ());
  auto r = scene->Render(o.camera, X_OC, {});
  EXPECT_TRUE(r.ok());
  IsolatedView out;
  out.depth = r->depth;
  out.object = PixelsOfLabel(r->depth, r->labels, o.camera, 1);
  return out;
}

TEST(DetectorSensor, TheLiveSensorAndTheLearnerReadTheSameTemplateOnANoiseFreeRender) {
  ObservationModelOptions o = SmallOptions();
  o.noise.kind = NoiseKind::kNone;
  auto recognizer = Recognizer::Create(std::shared_ptr<const RecognitionDatabase>(&Database(), [](auto*) {}), Objects());
  ASSERT_TRUE(recognizer.ok()) << recognizer.status().ToString();
  const auto classifier = MakeRecognizerClassifier(std::shared_ptr<const Recognizer>(std::move(recognizer).value()));
  const auto dirs = FibonacciDirections(8);
  int detected = 0;
  for (const auto& name : kModels)
    for (const Vec3& dir : dirs) {
      const IsolatedView view = RenderIsolated(name, dir, o);
      ASSERT_GT(view.object.points_C.size(), 100u) << name;
      auto live = SenseObject(view.depth, view.object.mask, view.object.points_C, o.sensor(), *classifier);
      ASSERT_TRUE(live.ok()) << live.status().ToString();
      ASSERT_EQ(live->psi, kNotOccluded) << name << ": an isolated object at 1 m is seen whole";
      auto learned = ReadEveryOcclusionState(view.object.points_C, Database(), o);
      ASSERT_TRUE(learned.ok()) << learned.status().ToString();
      const DetectorReading& l = (*learned)[kNotOccluded];
      EXPECT_EQ(live->top_template, l.top_template) << name << " from " << dir.transpose();
      EXPECT_EQ(live->num_features, l.num_features) << name;
      detected += live->top_template >= 0;
      // Fully occluded: no detection, and the detector does not run.
      EXPECT_EQ((*learned)[kFullyOccluded].top_template, -1);
      EXPECT_FALSE((*learned)[kFullyOccluded].classified);
    }
  EXPECT_GT(detected, 20);  // of 24 views: the comparison is not between two empty answers
}

TEST(DetectorSensor, ReadsNoDetectionWhenOccludedOrTooFewFeaturesAndPassesOtherErrors) {
  int calls = 0;
  const RankFn rich = [&]() -> Result<TemplateRanking> { return ++calls, TemplateRanking{7, 40, 0.3}; };
  const RankFn poor = []() -> Result<TemplateRanking> { return TemplateRanking{7, 4, 0.3}; };
  auto full = ReadDetector(kFullyOccluded, 5, rich);
  ASSERT_TRUE(full.ok());
  EXPECT_EQ(full->top_template, -1);
  EXPECT_EQ(calls, 0);
  auto seen = ReadDetector(kOccludedLeft, 5, rich);
  ASSERT_TRUE(seen.ok());
  EXPECT_EQ(seen->top_template, 7);
  EXPECT_EQ(seen->psi, kOccludedLeft);
  EXPECT_EQ(ReadDetector(kNotOccluded, 5, poor)->top_template, -1);
  EXPECT_EQ(ReadDetector(kNotOccluded, 4, poor)->top_template, 7);
  const RankFn degenerate = []() -> Result<TemplateRanking> { return InvalidArgument("3 points"); };
  EXPECT_EQ(ReadDetector(kNotOccluded, 5, degenerate)->top_template, -1);
  const RankFn down = []() -> Result<TemplateRanking> { return Unavailable("the recognition server is down"); };
  EXPECT_EQ(ReadDetector(kNotOccluded, 5, down).status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(ReadDetector(kNumOcclusionStates, 5, rich).status().code(), StatusCode::kInvalidArgument);
}

int TemplateOf(const std::string& model) {
  const auto& db = Database();
  for (size_t t = 0; t < db.templates().size(); ++t)
    if (db.models()[db.templates()[t].model_index].name == model) return static_cast<int>(t);
  return -1;
}

TEST(ActiveSession, ARestoredSnapshotContinuesExactlyAsTheOriginal) {
  const ObservationModel model = Model();
  const auto random = MakeRandomPolicy(model);  // uses the session's random engine
  ActiveSessionOptions so;
  so.seed = 42;
  auto original = ActiveSession::Create(model, *random, so);
  ASSERT_TRUE(original.ok());
  const Vec3 a(0, 0, 0.1), b(0.3, 0, 0.1);
  const int bottle = TemplateOf("handlebottle"), gastank = TemplateOf("gastank");
  const Pose3 X_WC0 = LookAt(Vec3(-0.8, 0.2, 0.6), Vec3(0.15, 0, 0.1));
  auto look = [&](ActiveSession& s, const Pose3& X_WC, int step) {
    std::vector<ClusterObservation> seen = {{a, step % 3 ? bottle : -1, kNotOccluded, 500},
                                            {b, gastank, step % 2 ? kOccludedLeft : kNotOccluded, 500}};
    ASSERT_TRUE(s.Observe(X_WC, kCamera, seen).ok());
  };
  look(*original, X_WC0, 0);
  Pose3 X_WC = X_WC0;
  for (int step = 1; step <= 3; ++step) {
    auto next = original->NextBestView();
    ASSERT_TRUE(next.ok());
    if (next->kind != NextView::Kind::kDone) X_WC = next->X_WC;
    look(*original, X_WC, step);
  }
  const std::string bytes = original->Snapshot();
  auto restored = ActiveSession::Create(model, *random, so);
  ASSERT_TRUE(restored.ok());
  ASSERT_TRUE(restored->Restore(bytes).ok());
  EXPECT_EQ(restored->Snapshot(), bytes);
  for (int step = 4; step < 30; ++step) {
    auto n1 = original->NextBestView();
    auto n2 = restored->NextBestView();
    ASSERT_TRUE(n1.ok() && n2.ok());
    ASSERT_EQ(static_cast<int>(n1->kind), static_cast<int>(n2->kind)) << step;
    EXPECT_EQ(n1->object_id, n2->object_id);
    EXPECT_EQ(n1->view, n2->view);
    EXPECT_TRUE(n1->X_WC.isApprox(n2->X_WC, 0)) << step;
    EXPECT_EQ(n1->decided_now, n2->decided_now);
    if (n1->kind == NextView::Kind::kDone) break;
    look(*original, n1->X_WC, step);
    look(*restored, n2->X_WC, step);
  }
  EXPECT_EQ(original->Snapshot(), restored->Snapshot());
  // Bytes that are not a snapshot, or cut short, change nothing.
  const std::string before = restored->Snapshot();
  EXPECT_EQ(restored->Restore("not a snapshot").code(), StatusCode::kDataLoss);
  EXPECT_EQ(restored->Restore(bytes.substr(0, bytes.size() / 2)).code(), StatusCode::kDataLoss);
  EXPECT_EQ(restored->Snapshot(), before);
  // A snapshot of a session with other hypotheses does not fit.
  auto hyps = HypothesisSet::Create({{"watercan", YawHypotheses(3)}});
  auto other_model = ObservationModel::Create(Nominal(), Database(), *hyps, *PlanningViews::Create());
  ASSERT_TRUE(other_model.ok());
  const auto other_policy = MakeStaticPolicy(*other_model);
  auto other = ActiveSession::Create(*other_model, *other_policy);
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(other->Restore(bytes).code(), StatusCode::kDataLoss);
}

TEST(ActiveSession, AnEmptyFirstViewExploresTheTableInsteadOfEndingTheScene) {
  const ObservationModel model = Model();
  const auto policy = MakeStaticPolicy(model);
  auto session = ActiveSession::Create(model, *policy);
  ASSERT_TRUE(session.ok());
  const Vec3 table_point(0.1, -0.05, 0);
  const Pose3 X_WC = LookAt(Vec3(-0.7, 0.3, 0.6), table_point);
  ASSERT_TRUE(session->Observe(X_WC, kCamera, {}).ok());
  auto next = session->NextBestView();
  ASSERT_TRUE(next.ok());
  ASSERT_EQ(next->kind, NextView::Kind::kExplore);
  // The proposed camera looks at the point the first camera looked at.
  const Vec3 axis = next->X_WC.linear().col(2);
  const Vec3 to_point = (table_point - next->X_WC.translation()).normalized();
  EXPECT_GT(axis.dot(to_point), 0.999);
  int explores = 1;
  for (; explores < 20; ++explores) {
    ASSERT_TRUE(session->Observe(next->X_WC, kCamera, {}).ok());
    next = session->NextBestView();
    ASSERT_TRUE(next.ok());
    if (next->kind != NextView::Kind::kExplore) break;
  }
  EXPECT_EQ(next->kind, NextView::Kind::kDone);
  EXPECT_EQ(explores, ActiveSessionOptions().explore_views);
}

TEST(ActiveSession, TheObjectUnderEvaluationSeenByNoClusterGetsAFullyOccludedLook) {
  const ObservationModel model = Model();
  const auto policy = MakeGreedyMiPolicy(model);
  auto session = ActiveSession::Create(model, *policy);
  ASSERT_TRUE(session.ok());
  const Vec3 a(0, 0, 0.1);
  const Pose3 X_WC = LookAt(Vec3(-0.8, 0.2, 0.6), a);
  ASSERT_TRUE(session->Observe(X_WC, kCamera, {{a, TemplateOf("handlebottle"), kNotOccluded, 500}}).ok());
  auto next = session->NextBestView();
  ASSERT_TRUE(next.ok());
  ASSERT_EQ(next->kind, NextView::Kind::kMove);
  const int id = next->object_id;
  const int before = session->Find(id)->measurements;
  // From the proposed view it is hidden: no cluster joins it.
  auto hidden = session->Observe(next->X_WC, kCamera, {});
  ASSERT_TRUE(hidden.ok());
  EXPECT_EQ(hidden->unseen_object_id, id);
  EXPECT_EQ(session->Find(id)->measurements, before + 1);
  EXPECT_TRUE(session->Find(id)->visited[next->view]);
  // A camera looking away from it does not count as a look.
  const Pose3 away = LookAt(Vec3(-0.8, 0.2, 0.6), Vec3(-2, 2, 0.1));
  auto elsewhere = session->Observe(away, kCamera, {});
  ASSERT_TRUE(elsewhere.ok());
  EXPECT_EQ(elsewhere->unseen_object_id, 0);
  EXPECT_EQ(session->Find(id)->measurements, before + 1);
}

}  // namespace
}  // namespace vantage
