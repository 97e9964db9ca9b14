#include "core/recognition/vp_tree.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <string>

#include "core/common/random.h"

namespace vantage {
namespace {

// A database whose answer is known: every model owns its own Gaussian
// clusters (far apart), and each view of a model draws its features from a
// different subset of that model's clusters.
struct ClusterDatabase {
  int num_models = 3;
  int views_per_model = 4;
  int clusters_per_model = 6;  // ViewClusters() is written for 6 clusters and ≤ 4 views
  int features_per_cluster = 10;
  int dim = 16;
  float model_spread = 100.0f;   // std of the model centres
  float cluster_spread = 10.0f;  // std of a model's cluster centres about the model centre
  float feature_noise = 0.1f;    // std of features about their cluster centre
  std::uint64_t seed = 1;

  std::vector<Eigen::VectorXf> centres;  // model m, cluster c at m * clusters_per_model + c

  void MakeCentres() {
    RandomEngine rng = MakeEngine(seed, 0);
    std::normal_distribution<float> g;
    centres.clear();
    for (int m = 0; m < num_models; ++m) {
      Eigen::VectorXf model_centre(dim);
      for (int d = 0; d < dim; ++d) model_centre[d] = model_spread * g(rng);
      for (int c = 0; c < clusters_per_model; ++c) {
        Eigen::VectorXf centre(dim);
        for (int d = 0; d < dim; ++d) centre[d] = model_centre[d] + cluster_spread * g(rng);
        centres.push_back(centre);
      }
    }
  }
  // The clusters of each view: distinct subsets of a model's 6 clusters.
  std::vector<int> ViewClusters(int view) const {
    static const std::vector<std::vector<int>> kSubsets = {{0, 1, 2}, {2, 3, 4}, {4, 5, 0}, {1, 3, 5}};
    return kSubsets[view % kSubsets.size()];
  }
  Eigen::MatrixXf Draw(int model, int view, std::uint64_t stream, float noise) const {
    RandomEngine rng = MakeEngine(seed, stream);
    std::normal_distribution<float> g;
    const std::vector<int> cl = ViewClusters(view);
    Eigen::MatrixXf f(cl.size() * features_per_cluster, dim);
    int row = 0;
    for (int c : cl)
      for (int i = 0; i < features_per_cluster; ++i, ++row)
        for (int d = 0; d < dim; ++d) f(row, d) = centres[model * clusters_per_model + c][d] + noise * g(rng);
    return f;
  }
  std::vector<TemplateDescriptors> Templates() {
    MakeCentres();
    std::vector<TemplateDescriptors> t;
    for (int m = 0; m < num_models; ++m)
      for (int v = 0; v < views_per_model; ++v)
        t.push_back({m, v, Draw(m, v, 1 + m * views_per_model + v, feature_noise)});
    return t;
  }
  int TemplateIndex(int model, int view) const { return model * views_per_model + view; }
};

// Uniform random templates: features in [-1, 1]^dim, varying counts (some 0).
std::vector<TemplateDescriptors> RandomTemplates(int num_models, int views, int max_features, int dim,
                                                 std::uint64_t seed) {
  RandomEngine rng = MakeEngine(seed);
  std::uniform_int_distribution<int> count(0, max_features);
  std::vector<TemplateDescriptors> t;
  for (int m = 0; m < num_models; ++m)
    for (int v = 0; v < views; ++v) {
      const int n = (m + v == 0) ? max_features : count(rng);  // at least one non-empty template
      Eigen::MatrixXf d(n, dim);
      std::uniform_real_distribution<float> u(-1, 1);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < dim; ++j) d(i, j) = u(rng);
      t.push_back({m, v, d});
    }
  return t;
}

Eigen::MatrixXf RandomQuery(int rows, int dim, std::uint64_t seed) {
  RandomEngine rng = MakeEngine(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  Eigen::MatrixXf q(rows, dim);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < dim; ++j) q(i, j) = u(rng);
  return q;
}

VpTree TrainOrDie(const std::vector<TemplateDescriptors>& t, int num_models, const VpTreeOptions& o = {}) {
  auto tree = VpTree::Train(t, num_models, o);
  EXPECT_TRUE(tree.ok()) << tree.status().ToString();
  return std::move(tree).value();
}

std::vector<VpTemplateMatch> QueryOrDie(const VpTree& tree, const Eigen::MatrixXf& q, int top_k = 0,
                                        VpQueryStats* stats = nullptr) {
  auto r = tree.Query(q, top_k, stats);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? r.value() : std::vector<VpTemplateMatch>{};
}

// Brute force, independent of the inverted files: the L1-normalised vector
// d/‖d‖₁ over all nodes from the leaves, the parent links and w_i.
std::map<int, double> BruteForceVector(const VpTree& tree, const Eigen::MatrixXf& descriptors) {
  std::map<int, double> v;
  if (descriptors.rows() == 0) return v;
  auto leaves = tree.QuantiseToLeaves(descriptors);
  EXPECT_TRUE(leaves.ok());
  for (int leaf : *leaves)
    for (int n = leaf; n >= 0; n = tree.node(n).parent) v[n] += tree.node(n).weight;  // m_i w_i
  double l1 = 0;
  for (auto& [n, x] : v) l1 += std::abs(x);
  std::map<int, double> out;
  if (l1 == 0) return out;
  for (auto& [n, x] : v)
    if (x != 0) out[n] = x / l1;
  return out;
}

double BruteForceScore(const std::map<int, double>& d, const std::map<int, double>& q) {
  if (d.empty() || q.empty()) return kVpTreeNoMatchScore;  // the documented convention for zero vectors
  double s = 0;
  for (const auto& [n, x] : d) s += std::abs(x - (q.count(n) ? q.at(n) : 0.0));
  for (const auto& [n, x] : q)
    if (!d.count(n)) s += std::abs(x);
  return s;
}

// ---------------------------------------------------------------------------

TEST(VpTree, KnownAnswerOnSeparatedClusters) {
  ClusterDatabase db;
  const auto templates = db.Templates();
  const VpTree tree = TrainOrDie(templates, db.num_models);
  EXPECT_EQ(tree.branching(), db.num_models);  // branching 0 = |D|
  EXPECT_EQ(tree.num_templates(), db.num_models * db.views_per_model);
  EXPECT_EQ(tree.descriptor_dim(), db.dim);

  // A fresh draw of model 1 / view 2 with small noise.
  const Eigen::MatrixXf query = db.Draw(1, 2, 999, 0.05f);
  VpQueryStats stats;
  const auto ranking = QueryOrDie(tree, query, 3, &stats);
  ASSERT_EQ(ranking.size(), 3u);
  EXPECT_EQ(ranking[0].model_index, 1);
  EXPECT_EQ(ranking[0].view_index, 2);
  EXPECT_EQ(ranking[0].template_index, db.TemplateIndex(1, 2));
  EXPECT_LT(ranking[0].score, ranking[1].score);
  EXPECT_EQ(stats.features_quantised, query.rows());
  // Only model 1's templates share a weighted node with the query.
  EXPECT_GT(stats.templates_touched, 0);
  EXPECT_LE(stats.templates_touched, db.views_per_model);

  auto models = tree.RankModels(query);
  ASSERT_TRUE(models.ok());
  ASSERT_EQ(static_cast<int>(models->size()), db.num_models);
  EXPECT_EQ((*models)[0].model_index, 1);
  EXPECT_EQ((*models)[0].template_index, db.TemplateIndex(1, 2));
  EXPECT_EQ((*models)[1].score, kVpTreeNoMatchScore);
}

TEST(VpTree, EveryViewRetrievesItselfAndItsModel) {
  ClusterDatabase db;
  const auto templates = db.Templates();
  const VpTree tree = TrainOrDie(templates, db.num_models);
  for (int m = 0; m < db.num_models; ++m)
    for (int v = 0; v < db.views_per_model; ++v) {
      // The template's own descriptors reproduce its vector exactly: score 0.
      const auto self = QueryOrDie(tree, templates[db.TemplateIndex(m, v)].descriptors, 1);
      ASSERT_EQ(self.size(), 1u);
      EXPECT_EQ(self[0].template_index, db.TemplateIndex(m, v));
      EXPECT_NEAR(self[0].score, 0.0, 1e-12);
      // A noisy new draw of the same view.
      const auto noisy = QueryOrDie(tree, db.Draw(m, v, 5000 + db.TemplateIndex(m, v), 0.05f), 1);
      ASSERT_EQ(noisy.size(), 1u);
      EXPECT_EQ(noisy[0].template_index, db.TemplateIndex(m, v)) << "model " << m << " view " << v;
    }
}

TEST(VpTree, SupervisedSeedingSeparatesModelsAtTheFirstLevel) {
  ClusterDatabase db;
  const VpTree tree = TrainOrDie(db.Templates(), db.num_models);
  const VpTreeNode& root = tree.node(0);
  ASSERT_EQ(root.num_children, db.num_models);
  // Each first-level cell holds exactly one model's templates (all its views).
  for (int c = root.first_child; c < root.first_child + root.num_children; ++c)
    EXPECT_EQ(tree.node(c).num_templates, db.views_per_model);
  EXPECT_LE(tree.max_level(), tree.depth());
  EXPECT_GT(tree.num_leaves(), db.num_models);
}

TEST(VpTree, InvertedFileScoreEqualsBruteForceL1) {
  const auto templates = RandomTemplates(5, 6, 40, 8, 11);
  VpTreeOptions o;
  o.depth = 3;
  const VpTree tree = TrainOrDie(templates, 5, o);
  for (std::uint64_t s = 0; s < 4; ++s) {
    const Eigen::MatrixXf query = s == 3 ? templates[0].descriptors : RandomQuery(10 + 15 * s, 8, 100 + s);
    const auto q = BruteForceVector(tree, query);
    const auto ranking = QueryOrDie(tree, query);
    ASSERT_EQ(static_cast<int>(ranking.size()), tree.num_templates());
    std::vector<double> score(tree.num_templates(), -1);
    for (const auto& r : ranking) score[r.template_index] = r.score;
    for (int t = 0; t < tree.num_templates(); ++t) {
      const auto d = BruteForceVector(tree, templates[t].descriptors);
      EXPECT_NEAR(score[t], BruteForceScore(d, q), 1e-12) << "template " << t << " query " << s;
    }
    for (size_t i = 1; i < ranking.size(); ++i) EXPECT_LE(ranking[i - 1].score, ranking[i].score);
  }
  // The stored inverted files hold exactly the brute-force template vectors.
  for (int t = 0; t < tree.num_templates(); ++t) {
    const auto d = BruteForceVector(tree, templates[t].descriptors);
    const VpSparseVector stored = tree.TemplateVector(t);
    ASSERT_EQ(stored.size(), d.size()) << "template " << t;
    for (const auto& [n, x] : stored) EXPECT_NEAR(x, d.at(n), 1e-12);
  }
}

TEST(VpTree, IdfWeights) {
  auto templates = RandomTemplates(4, 5, 30, 6, 3);
  for (auto& t : templates)  // every template non-empty
    if (t.descriptors.rows() == 0) t.descriptors = RandomQuery(5, 6, 77);
  const VpTree tree = TrainOrDie(templates, 4);
  const int total = tree.num_templates();
  // η_i by brute force from the template paths.
  std::vector<int> eta(tree.num_nodes(), 0);
  for (const auto& t : templates) {
    std::vector<char> hit(tree.num_nodes(), 0);
    const auto leaves = tree.QuantiseToLeaves(t.descriptors);
    ASSERT_TRUE(leaves.ok());
    for (int leaf : *leaves)
      for (int n = leaf; n >= 0; n = tree.node(n).parent) hit[n] = 1;
    for (int n = 0; n < tree.num_nodes(); ++n) eta[n] += hit[n];
  }
  int all_templates_nodes = 0;
  for (int n = 0; n < tree.num_nodes(); ++n) {
    EXPECT_EQ(tree.node(n).num_templates, eta[n]);
    if (eta[n] == total) {
      EXPECT_EQ(tree.node(n).weight, 0.0) << "node " << n;  // ln(|T|/|T|)
      ++all_templates_nodes;
    } else if (eta[n] > 0) {
      EXPECT_NEAR(tree.node(n).weight, std::log(double(total) / eta[n]), 1e-12);
    }
  }
  EXPECT_GE(all_templates_nodes, 1);  // the root at least
  EXPECT_EQ(tree.node(0).weight, 0.0);

  // An empty template is not counted at the root: w_root = ln(|T| / (|T| − 1)).
  templates.push_back({0, 99, Eigen::MatrixXf(0, 6)});
  const VpTree with_empty = TrainOrDie(templates, 4);
  EXPECT_NEAR(with_empty.node(0).weight, std::log(double(total + 1) / total), 1e-12);
}

TEST(VpTree, ZeroFeatureTemplatesMatchNothing) {
  ClusterDatabase db;
  auto templates = db.Templates();
  templates.push_back({2, 7, Eigen::MatrixXf()});  // 0 × 0
  const VpTree tree = TrainOrDie(templates, db.num_models);
  const int empty = static_cast<int>(templates.size()) - 1;
  EXPECT_EQ(tree.template_num_features(empty), 0);
  EXPECT_TRUE(tree.TemplateVector(empty).empty());
  const auto ranking = QueryOrDie(tree, templates[0].descriptors);
  ASSERT_EQ(ranking.size(), templates.size());
  const auto it = std::find_if(ranking.begin(), ranking.end(),
                               [&](const VpTemplateMatch& r) { return r.template_index == empty; });
  ASSERT_NE(it, ranking.end());
  EXPECT_EQ(it->score, kVpTreeNoMatchScore);
  EXPECT_EQ(it->model_index, 2);
  EXPECT_EQ(it->view_index, 7);
}

TEST(VpTree, EmptyQueryScoresEveryTemplateTwo) {
  ClusterDatabase db;
  const VpTree tree = TrainOrDie(db.Templates(), db.num_models);
  for (const Eigen::MatrixXf& q : {Eigen::MatrixXf(), Eigen::MatrixXf(0, db.dim), Eigen::MatrixXf(0, 5)}) {
    VpQueryStats stats;
    const auto ranking = QueryOrDie(tree, q, 0, &stats);
    ASSERT_EQ(static_cast<int>(ranking.size()), tree.num_templates());
    for (int i = 0; i < tree.num_templates(); ++i) {
      EXPECT_EQ(ranking[i].template_index, i);  // ties by index
      EXPECT_EQ(ranking[i].score, kVpTreeNoMatchScore);
    }
    EXPECT_EQ(stats.templates_touched, 0);
  }
  EXPECT_EQ(QueryOrDie(tree, Eigen::MatrixXf(), 2).size(), 2u);
}

TEST(VpTree, TopKIsAPrefixOfTheFullRanking) {
  const auto templates = RandomTemplates(3, 8, 25, 5, 8);
  const VpTree tree = TrainOrDie(templates, 3);
  const Eigen::MatrixXf q = RandomQuery(12, 5, 9);
  const auto all = QueryOrDie(tree, q);
  for (int k : {1, 3, 7, 24, 100}) {
    const auto top = QueryOrDie(tree, q, k);
    ASSERT_EQ(top.size(), std::min<size_t>(k, all.size()));
    for (size_t i = 0; i < top.size(); ++i) {
      EXPECT_EQ(top[i].template_index, all[i].template_index);
      EXPECT_EQ(top[i].score, all[i].score);
    }
  }
}

TEST(VpTree, SaveLoadRoundTripGivesIdenticalRankings) {
  const auto templates = RandomTemplates(4, 6, 30, 10, 21);
  const VpTree tree = TrainOrDie(templates, 4);
  std::stringstream buffer;
  ASSERT_TRUE(tree.Save(buffer).ok());
  auto loaded = VpTree::Load(buffer);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->num_nodes(), tree.num_nodes());
  EXPECT_EQ(loaded->num_templates(), tree.num_templates());
  EXPECT_EQ(loaded->num_models(), tree.num_models());
  EXPECT_EQ(loaded->descriptor_dim(), tree.descriptor_dim());
  EXPECT_EQ(loaded->depth(), tree.depth());
  EXPECT_EQ(loaded->branching(), tree.branching());
  for (std::uint64_t s = 0; s < 5; ++s) {
    const Eigen::MatrixXf q = RandomQuery(20, 10, 300 + s);
    const auto a = QueryOrDie(tree, q);
    const auto b = QueryOrDie(*loaded, q);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].template_index, b[i].template_index);
      EXPECT_EQ(a[i].model_index, b[i].model_index);
      EXPECT_EQ(a[i].view_index, b[i].view_index);
      EXPECT_EQ(a[i].score, b[i].score);  // bit-identical
    }
  }
  // Saving the loaded tree reproduces the same bytes.
  std::stringstream again;
  ASSERT_TRUE(loaded->Save(again).ok());
  EXPECT_EQ(again.str(), buffer.str());
}

TEST(VpTree, CorruptOrTruncatedStreamIsDataLoss) {
  const VpTree tree = TrainOrDie(RandomTemplates(3, 4, 20, 6, 4), 3);
  std::stringstream buffer;
  ASSERT_TRUE(tree.Save(buffer).ok());
  const std::string bytes = buffer.str();
  auto load = [](const std::string& s) {
    std::istringstream in(s);
    return VpTree::Load(in).status();
  };
  ASSERT_TRUE(load(bytes).ok());
  for (size_t len : {size_t{0}, size_t{3}, size_t{8}, size_t{11}, bytes.size() / 3, bytes.size() / 2, bytes.size() - 1})
    EXPECT_EQ(load(bytes.substr(0, len)).code(), StatusCode::kDataLoss) << "length " << len;
  std::string bad_magic = bytes;
  bad_magic[0] ^= 0x20;
  EXPECT_EQ(load(bad_magic).code(), StatusCode::kDataLoss);
  std::string bad_version = bytes;
  bad_version[8] = 99;
  const Status v = load(bad_version);
  EXPECT_EQ(v.code(), StatusCode::kDataLoss);
  EXPECT_NE(v.message().find("version"), std::string::npos) << v.message();
  // A flipped byte anywhere in the payload (header, nodes, centres, postings, checksum).
  for (size_t pos : {size_t{20}, bytes.size() / 4, bytes.size() / 2, bytes.size() * 3 / 4, bytes.size() - 2}) {
    std::string flipped = bytes;
    flipped[pos] ^= 0x5A;
    EXPECT_EQ(load(flipped).code(), StatusCode::kDataLoss) << "byte " << pos;
  }
}

TEST(VpTree, DeterministicForAGivenSeed) {
  const auto templates = RandomTemplates(4, 6, 35, 12, 31);
  VpTreeOptions o;
  o.seed = 17;
  const VpTree a = TrainOrDie(templates, 4, o);
  const VpTree b = TrainOrDie(templates, 4, o);
  ASSERT_EQ(a.num_nodes(), b.num_nodes());
  for (int n = 0; n < a.num_nodes(); ++n) {
    EXPECT_EQ(a.node(n).first_child, b.node(n).first_child);
    EXPECT_EQ(a.node(n).num_templates, b.node(n).num_templates);
    EXPECT_EQ(a.child_centres(n), b.child_centres(n));
  }
  std::stringstream sa, sb;
  ASSERT_TRUE(a.Save(sa).ok());
  ASSERT_TRUE(b.Save(sb).ok());
  EXPECT_EQ(sa.str(), sb.str());
  const Eigen::MatrixXf q = RandomQuery(25, 12, 5);
  const auto ra = QueryOrDie(a, q), rb = QueryOrDie(b, q);
  for (size_t i = 0; i < ra.size(); ++i) {
    EXPECT_EQ(ra[i].template_index, rb[i].template_index);
    EXPECT_EQ(ra[i].score, rb[i].score);
  }
  // Another seed still trains a valid tree (its seeds may differ).
  o.seed = 18;
  EXPECT_TRUE(VpTree::Train(templates, 4, o).ok());
}

TEST(VpTree, BranchingAboveModelCountFillsWithKMeansPlusPlus) {
  const auto templates = RandomTemplates(2, 6, 40, 4, 12);
  VpTreeOptions o;
  o.branching = 5;
  o.depth = 2;
  const VpTree tree = TrainOrDie(templates, 2, o);
  EXPECT_EQ(tree.branching(), 5);
  EXPECT_EQ(tree.node(0).num_children, 5);
  EXPECT_LE(tree.max_level(), 2);
  for (int n = 0; n < tree.num_nodes(); ++n) EXPECT_LE(tree.node(n).num_children, 5);
}

TEST(VpTree, IdenticalDescriptorsGiveASingleLeaf) {
  std::vector<TemplateDescriptors> t;
  for (int m = 0; m < 3; ++m) t.push_back({m, 0, Eigen::MatrixXf::Ones(10, 4)});
  const VpTree tree = TrainOrDie(t, 3);
  EXPECT_EQ(tree.num_nodes(), 1);  // nothing separates: the root stays a leaf
  for (const auto& r : QueryOrDie(tree, Eigen::MatrixXf::Ones(3, 4))) EXPECT_EQ(r.score, kVpTreeNoMatchScore);
}

TEST(VpTree, RejectsBadTrainingInput) {
  const auto good = RandomTemplates(2, 3, 10, 4, 2);
  auto code = [](const Result<VpTree>& r) { return r.status().code(); };
  auto message = [](const Result<VpTree>& r) { return r.status().message(); };

  EXPECT_EQ(code(VpTree::Train({}, 2, {})), StatusCode::kInvalidArgument);
  EXPECT_EQ(code(VpTree::Train(good, 0, {})), StatusCode::kInvalidArgument);

  auto mixed = good;
  mixed[1].descriptors = Eigen::MatrixXf::Zero(3, 5);
  const auto r_mixed = VpTree::Train(mixed, 2, {});
  EXPECT_EQ(code(r_mixed), StatusCode::kInvalidArgument);
  EXPECT_NE(message(r_mixed).find("mixed dimension"), std::string::npos) << message(r_mixed);

  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    auto nonfinite = good;
    nonfinite[2].descriptors = Eigen::MatrixXf::Zero(4, 4);
    nonfinite[2].descriptors(3, 1) = bad;
    const auto r = VpTree::Train(nonfinite, 2, {});
    EXPECT_EQ(code(r), StatusCode::kInvalidArgument);
    EXPECT_NE(message(r).find("templates[2]"), std::string::npos) << message(r);
    EXPECT_NE(message(r).find("row 3"), std::string::npos) << message(r);
  }

  for (int m : {-1, 2}) {
    auto out_of_range = good;
    out_of_range[1].model_index = m;
    const auto r = VpTree::Train(out_of_range, 2, {});
    EXPECT_EQ(code(r), StatusCode::kInvalidArgument);
    EXPECT_NE(message(r).find("templates[1].model_index"), std::string::npos) << message(r);
  }

  std::vector<TemplateDescriptors> all_empty = {{0, 0, Eigen::MatrixXf()}, {1, 0, Eigen::MatrixXf(0, 4)}};
  EXPECT_EQ(code(VpTree::Train(all_empty, 2, {})), StatusCode::kInvalidArgument);

  VpTreeOptions o;
  o.depth = 0;
  EXPECT_EQ(code(VpTree::Train(good, 2, o)), StatusCode::kInvalidArgument);
  o = {};
  o.branching = 1;
  EXPECT_EQ(code(VpTree::Train(good, 2, o)), StatusCode::kInvalidArgument);
  o = {};
  o.lloyd_iterations = -1;
  EXPECT_EQ(code(VpTree::Train(good, 2, o)), StatusCode::kInvalidArgument);
  EXPECT_TRUE(VpTreeOptions{}.Validate().ok());
}

TEST(VpTree, RejectsBadQueries) {
  const VpTree tree = TrainOrDie(RandomTemplates(2, 3, 10, 4, 2), 2);
  EXPECT_EQ(tree.Query(Eigen::MatrixXf::Zero(3, 5)).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(tree.RankModels(Eigen::MatrixXf::Zero(3, 3)).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(tree.QuantiseToLeaves(Eigen::MatrixXf::Zero(1, 7)).status().code(), StatusCode::kInvalidArgument);
  Eigen::MatrixXf nan = Eigen::MatrixXf::Zero(2, 4);
  nan(1, 2) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(tree.Query(nan).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(tree.Query(Eigen::MatrixXf::Zero(2, 4), -1).status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(tree.Query(Eigen::MatrixXf::Zero(2, 4)).ok());
}

}  // namespace
}  // namespace vantage
