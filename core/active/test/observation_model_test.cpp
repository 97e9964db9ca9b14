// The nominal observation model on a small database, its projection onto
// hypotheses and planning views, and the view policies on it.
#include "core/active/observation_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <unistd.h>

#include "core/active/active_pomdp.h"
#include "core/active/active_session.h"
#include "core/active/policies.h"
#include "core/active/pomdp_io.h"

namespace vantage {
namespace {

constexpr double kPi = 3.141592653589793;
const std::vector<std::string> kModels = {"handlebottle", "watercan", "gastank"};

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
  auto solved = SolveActivePomdp(model, ActivePomdpOptions{}, 5.0, 1);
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
  std::filesystem::remove(path);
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
  ASSERT_TRUE(session->Observe(X_WC, {{a, bottle_template, kNotOccluded, 500}, {b, gastank_template, kNotOccluded, 500}}).ok());
  ASSERT_EQ(session->objects().size(), 2u);
  // A cluster 2 cm from the first object joins it.
  ASSERT_TRUE(session->Observe(X_WC, {{a + Vec3(0.02, 0, 0), bottle_template, kNotOccluded, 500}}).ok());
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
    ASSERT_TRUE(s2->Observe(X_WC, {first}).ok());
    ASSERT_TRUE(s2->Observe(X_WC, {second}).ok());
    EXPECT_EQ(s2->objects().size(), 1u);
    ClusterObservation elsewhere{Vec3(0.5, 0.3, 0.1), bottle_template, kNotOccluded, 200, {Vec3(0.5, 0.3, 0.1)}};
    ASSERT_TRUE(s2->Observe(X_WC, {elsewhere}).ok());
    EXPECT_EQ(s2->objects().size(), 2u);
  }
  // Bad input changes nothing.
  const Belief before = session->objects()[0].belief;
  Pose3 bad = X_WC;
  bad.translation().x() = NAN;
  EXPECT_EQ(session->Observe(bad, {{a, bottle_template, kNotOccluded, 500}}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(session->Observe(X_WC, {{a, 1 << 20, kNotOccluded, 500}}).code(), StatusCode::kInvalidArgument);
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
    ASSERT_TRUE(session->Observe(cam, seen).ok());
    next = session->NextBestView();
  }
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(next->kind, NextView::Kind::kDone);
  for (const auto& o : session->objects()) EXPECT_TRUE(o.decided);
  EXPECT_NE(session->objects()[1].decision, -1);
}

}  // namespace
}  // namespace vantage
