#pragma once
// Viewpoint-Pose Tree (VP-Tree): joint class and coarse-pose recognition by
// retrieving the best-matching view template (dissertation sec. 4.3; first in
// Sankaran et al. 2013). It is a vocabulary tree (Nistér & Stewénius 2006)
// built over the local descriptors (SHOT, FPFH, ...) of point-cloud templates
// rendered from viewpoints around each model; the retrieved template gives the
// model and, through its viewpoint, the pose.
//
// Training (sec. 4.3.2). All training descriptors are quantised hierarchically
// by k-means. The clustering is SUPERVISED at initialisation: the first-level
// centres are seeded with one feature from each model in the database D, so the
// branching factor is |D| by default; every cell is split the same way (one
// seed feature from each of |D| different models present in the cell; when the
// cell holds features of fewer models, the remaining seeds are drawn k-means++
// style, with probability ∝ squared distance to the nearest seed), level by
// level up to a maximum depth. A cell with fewer features than the branching
// factor, or at the maximum depth, is a leaf.
//
// Weights and vectors. For node i of the tree (the root included, as in
// Nistér & Stewénius; nodes every template reaches get weight 0 anyway):
//   w_i = ln(|T| / η_i),   η_i = number of templates with ≥ 1 feature through i
//   q_i = n_i w_i,  d_i = m_i w_i
// with n_i, m_i the numbers of query and template features whose path down the
// tree passes through node i. The relevance score of template P for query Q is
//   s(q, d) = ‖ d/‖d‖₁ − q/‖q‖₁ ‖₁   ∈ [0, 2],  lowest is best.
//
// Scoring through inverted files (Nistér & Stewénius). For L1-unit
// vectors, |q_i − d_i| = q_i + d_i − 2·min(q_i, d_i), so
//   ‖d − q‖₁ = 2 − Σ_{i: q_i>0, d_i>0} (q_i + d_i − |q_i − d_i|)
//            = 2 − 2 Σ_{i: q_i>0, d_i>0} min(q_i, d_i).
// Every node keeps an inverted file of (template, normalised d_i) for the
// templates through it, so a query only touches templates that share a
// weighted node with it; all other templates score exactly 2.
//
// Conventions. A template (or query) whose vector is zero — no features, or
// features only through weight-0 nodes — has no normalised vector; its score is
// defined as 2, the value for "no shared evidence". An empty query therefore
// scores every template 2. Ties are broken by template index (lower first).
// A trained tree is immutable; its const methods may be called concurrently.
// Training and queries are deterministic for a given seed (single-threaded
// Eigen products, portable samplers).

#include <Eigen/Core>
#include <cstdint>
#include <iosfwd>
#include <vector>

#include "core/common/status.h"
#include "core/common/fields.h"

namespace vantage {

// Largest accepted option values (guards against absurd configurations and
// corrupt files).
inline constexpr int kVpTreeMaxDepth = 16;
inline constexpr int kVpTreeMaxBranching = 4096;
inline constexpr int kVpTreeMaxLloydIterations = 1000;
inline constexpr int kVpTreeMaxDescriptorDim = 1 << 16;
// The smallest useful split; with branching = 0 and a single model the tree
// still splits in two.
inline constexpr int kVpTreeMinBranching = 2;
// Score of a template that shares no weighted node with the query.
inline constexpr double kVpTreeNoMatchScore = 2.0;

struct VpTreeOptions {
  int depth = 3;             // levels below the root (1..kVpTreeMaxDepth)
  int branching = 0;         // children per split; 0 = number of models |D| (the dissertation's choice)
  int lloyd_iterations = 8;  // max k-means rounds per split, fewer once assignments settle (0 = keep the seeds)
  std::uint64_t seed = 0;    // picks the seed features; node i draws from MakeEngine(seed, i)
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h).
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, VpTreeOptions>
void VisitFields(Io& io, S& o) {
  io(o.depth);
  io(o.branching);
  io(o.lloyd_iterations);
  io(o.seed);
}
VANTAGE_FIELDS_COUNTED(VpTreeOptions, 24);

// One training template: the local descriptors of one view of one model.
struct TemplateDescriptors {
  int model_index = 0;           // in [0, num_models)
  int view_index = 0;            // viewpoint of the template (free-form id, e.g. a ViewSphere index)
  Eigen::MatrixXf descriptors;   // one row per feature, D columns; 0 rows allowed
};

// One tree node. Children of a node are contiguous: first_child .. first_child+num_children-1.
struct VpTreeNode {
  int parent = -1;          // −1 for the root (node 0)
  int level = 0;            // 0 at the root
  int first_child = -1;     // −1 for a leaf
  int num_children = 0;     // 0 for a leaf
  int num_templates = 0;    // η_i
  double weight = 0.0;      // w_i = ln(|T|/η_i); 0 when η_i = 0
  bool is_leaf() const { return num_children == 0; }
};

struct VpTemplateMatch {
  int template_index = -1;  // index into the training templates
  int model_index = -1;
  int view_index = -1;
  double score = kVpTreeNoMatchScore;  // s(q, d) in [0, 2], lower is better
};

struct VpModelMatch {
  int model_index = -1;
  int template_index = -1;  // the model's best template; −1 if the model has no template
  int view_index = -1;      // its view
  double score = kVpTreeNoMatchScore;  // best (lowest) score over the model's templates
};

struct VpQueryStats {
  int features_quantised = 0;           // query rows pushed down the tree
  int nodes_weighted = 0;               // nodes with q_i > 0
  int templates_touched = 0;            // templates sharing ≥ 1 weighted node with the query
  std::int64_t postings_visited = 0;    // inverted-file entries read
};

// A sparse L1-normalised vector over tree nodes: (node, value), sorted by node.
using VpSparseVector = std::vector<std::pair<int, double>>;

class VpTree {
 public:
  using CentreMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // Builds the tree. INVALID_ARGUMENT for: no templates, num_models < 1,
  // model_index out of range, descriptors of mixed dimension, NaN/Inf in a
  // descriptor, no descriptors at all, bad options. Templates with 0 features
  // are kept: they match nothing (score 2).
  static Result<VpTree> Train(const std::vector<TemplateDescriptors>& templates, int num_models,
                              const VpTreeOptions& options);

  // Ranks templates for a query (one descriptor per row), best first.
  // top_k = 0 returns every template; otherwise the best min(top_k, |T|).
  // An empty query (0 rows, any column count) is OK and scores every template 2.
  // INVALID_ARGUMENT for a column count other than descriptor_dim(), a
  // non-finite value, or top_k < 0.
  Result<std::vector<VpTemplateMatch>> Query(const Eigen::MatrixXf& descriptors, int top_k = 0,
                                             VpQueryStats* stats = nullptr) const;

  // Class ranking: the best score of each model (all num_models() of them),
  // best first; ties by model index. Same errors as Query.
  Result<std::vector<VpModelMatch>> RankModels(const Eigen::MatrixXf& descriptors,
                                               VpQueryStats* stats = nullptr) const;

  // The leaf reached by each row (nearest child centre at every level,
  // squared Euclidean distance). Same errors as Query.
  Result<std::vector<int>> QuantiseToLeaves(const Eigen::MatrixXf& descriptors) const;

  // The normalised query vector q/‖q‖₁ over weighted nodes (empty when q = 0).
  Result<VpSparseVector> QueryVector(const Eigen::MatrixXf& descriptors) const;
  // The normalised template vector d/‖d‖₁ as stored in the inverted files
  // (empty when d = 0). template_index must be in [0, num_templates()).
  VpSparseVector TemplateVector(int template_index) const;

  // Compact binary format: magic, format version, header, templates, nodes,
  // centres, inverted files, FNV-1a checksum. Host byte order (little-endian).
  Status Save(std::ostream& out) const;
  // DATA_LOSS on a bad magic, an unknown version, a truncated stream, a
  // checksum mismatch or an inconsistent structure.
  static Result<VpTree> Load(std::istream& in);

  int descriptor_dim() const { return descriptor_dim_; }
  int num_templates() const { return static_cast<int>(templates_.size()); }
  int num_models() const { return num_models_; }
  int num_nodes() const { return static_cast<int>(nodes_.size()); }
  int num_leaves() const;
  int depth() const { return options_.depth; }          // configured maximum levels below the root
  int max_level() const;                                // deepest level actually reached
  int branching() const { return branching_; }          // effective branching factor
  const VpTreeOptions& options() const { return options_; }
  const VpTreeNode& node(int i) const { return nodes_[i]; }
  // Centres of node i's children, one row each (num_children × D); empty for a leaf.
  const CentreMatrix& child_centres(int i) const { return centres_[i]; }
  int template_model(int t) const { return templates_[t].model_index; }
  int template_view(int t) const { return templates_[t].view_index; }
  int template_num_features(int t) const { return templates_[t].num_features; }

 private:
  using RowMatrixXf = CentreMatrix;
  struct TemplateInfo {
    int model_index = 0;
    int view_index = 0;
    int num_features = 0;
  };
  struct Posting {
    int template_index = 0;
    double value = 0.0;  // normalised d_i of that template
  };
  Status CheckQuery(const Eigen::MatrixXf& descriptors) const;
  // Leaf per row of x (rows are features), level by level, a node's features at once.
  std::vector<int> Leaves(const Eigen::Ref<const RowMatrixXf>& x) const;
  // Unnormalised per-node counts of a set of leaves: (node, count) for every
  // node on the paths, sorted by node.
  std::vector<std::pair<int, int>> PathCounts(const std::vector<int>& leaves) const;
  VpSparseVector NormalisedVector(const std::vector<std::pair<int, int>>& counts) const;
  // Inverted-file pass: overlap[t] = Σ_{i: q_i>0, d_i>0} min(q_i, d_i) for every
  // template (0 when untouched); touched lists the templates with overlap > 0.
  void Accumulate(const VpSparseVector& q, std::vector<double>* overlap, std::vector<int>* touched,
                  VpQueryStats* stats) const;
  // s = 2 − 2·overlap, clamped to [0, 2] against rounding.
  static double OverlapScore(double overlap);
  Status CheckStructure() const;

  VpTreeOptions options_;
  int descriptor_dim_ = 0;
  int num_models_ = 0;
  int branching_ = 0;
  std::vector<TemplateInfo> templates_;
  std::vector<VpTreeNode> nodes_;
  std::vector<CentreMatrix> centres_;             // per node: its children's centres
  std::vector<Eigen::VectorXf> centre_sq_norms_;  // per node: ‖c‖² of each child centre
  std::vector<std::int64_t> posting_begin_;       // CSR offsets into postings_, num_nodes + 1
  std::vector<Posting> postings_;
};

}  // namespace vantage
