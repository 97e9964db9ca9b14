#include "core/recognition/vp_tree.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#include <istream>
#include <numeric>
#include <ostream>
#include <string>

#include "core/common/random.h"

namespace vantage {
namespace {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

static_assert(std::endian::native == std::endian::little, "the VP-Tree file format is little-endian");

// Features gathered per matrix product in the assignment step: big enough for
// an efficient GEMM, small enough that the gathered block stays in cache.
constexpr int kAssignChunkRows = 1024;

// File format.
constexpr char kMagic[8] = {'V', 'N', 'T', 'G', 'V', 'P', 'T', 'R'};
constexpr std::uint32_t kFormatVersion = 1;
// Elements read per step, so a corrupt count cannot trigger a huge allocation
// before the stream runs out.
constexpr std::size_t kReadChunkElements = 1 << 14;
constexpr std::uint64_t kFnvOffsetBasis = 0xcbf29ce484222325ULL;
constexpr std::uint64_t kFnvPrime = 0x100000001b3ULL;

// Portable uniform integer in [0, n) (rejection sampling; std distributions
// differ between standard libraries, which would break cross-platform seeds).
std::uint64_t UniformBelow(RandomEngine& rng, std::uint64_t n) {
  const std::uint64_t limit = RandomEngine::max() - RandomEngine::max() % n;
  std::uint64_t r;
  do r = rng(); while (r >= limit);
  return r % n;
}

// Portable uniform double in [0, 1): the top 53 bits.
double UniformUnit(RandomEngine& rng) {
  constexpr int kMantissaBits = 53;
  return static_cast<double>(rng() >> (64 - kMantissaBits)) * std::ldexp(1.0, -kMantissaBits);
}

// For each listed row of x, the index of the nearest centre (squared Euclidean
// distance, ties to the lower index) and optionally that squared distance.
// ‖x − c‖² = ‖x‖² − 2 c·x + ‖c‖²; the ‖x‖² term does not change the argmin,
// so the search uses ‖c‖² − 2 c·x from one matrix product per chunk.
void NearestCentres(const Eigen::Ref<const RowMatrixXf>& x, const int* rows, int n, const RowMatrixXf& centres,
                    const Eigen::VectorXf& centre_sq_norms, int* labels, float* sq_dist) {
  const int k = static_cast<int>(centres.rows());
  const int chunk = std::min(n, kAssignChunkRows);
  RowMatrixXf block(chunk, x.cols());
  RowMatrixXf dots(chunk, k);
  for (int start = 0; start < n; start += chunk) {
    const int m = std::min(chunk, n - start);
    for (int r = 0; r < m; ++r) block.row(r) = x.row(rows[start + r]);
    dots.topRows(m).noalias() = block.topRows(m) * centres.transpose();
    for (int r = 0; r < m; ++r) {
      int best = 0;
      float best_d = centre_sq_norms[0] - 2.0f * dots(r, 0);
      for (int j = 1; j < k; ++j) {
        const float d = centre_sq_norms[j] - 2.0f * dots(r, j);
        if (d < best_d) best_d = d, best = j;
      }
      labels[start + r] = best;
      if (sq_dist) sq_dist[start + r] = std::max(0.0f, best_d + block.row(r).squaredNorm());
    }
  }
}

Eigen::VectorXf SquaredNorms(const RowMatrixXf& centres) { return centres.rowwise().squaredNorm(); }

// The supervised seeding of sec. 4.3.2: one feature from each of up to k
// different models present in the cell (chosen at random when more than k are
// present), then k-means++ (D²) seeding for the rest. Fewer than k seeds come
// back only when every feature coincides with a seed.
RowMatrixXf SeedCentres(const RowMatrixXf& x, const std::vector<int>& feature_model, int num_models,
                        const std::vector<int>& cell, int k, RandomEngine& rng) {
  std::vector<int> per_model(num_models, 0);
  for (int f : cell) ++per_model[feature_model[f]];
  std::vector<int> models;
  for (int m = 0; m < num_models; ++m)
    if (per_model[m] > 0) models.push_back(m);
  const int from_models = std::min<int>(k, static_cast<int>(models.size()));
  for (int i = 0; i < from_models; ++i)  // partial Fisher–Yates
    std::swap(models[i], models[i + UniformBelow(rng, models.size() - i)]);
  models.resize(from_models);
  std::sort(models.begin(), models.end());  // children follow model order

  // One uniformly chosen feature of each selected model: its rank among the
  // model's features in the cell, then one scan.
  std::vector<int> wanted_rank(num_models, -1), seen(num_models, 0), seed_feature(num_models, -1);
  for (int m : models) wanted_rank[m] = static_cast<int>(UniformBelow(rng, per_model[m]));
  for (int f : cell) {
    const int m = feature_model[f];
    if (seen[m]++ == wanted_rank[m]) seed_feature[m] = f;
  }
  std::vector<int> seeds;
  for (int m : models) seeds.push_back(seed_feature[m]);

  if (static_cast<int>(seeds.size()) < k) {
    const int n = static_cast<int>(cell.size());
    std::vector<float> d2(n);
    if (seeds.empty()) {
      std::fill(d2.begin(), d2.end(), 1.0f);  // first seed uniform
    } else {
      RowMatrixXf c(seeds.size(), x.cols());
      for (size_t s = 0; s < seeds.size(); ++s) c.row(s) = x.row(seeds[s]);
      std::vector<int> labels(n);
      NearestCentres(x, cell.data(), n, c, SquaredNorms(c), labels.data(), d2.data());
    }
    while (static_cast<int>(seeds.size()) < k) {
      double total = 0;
      for (float d : d2) total += d;
      if (!(total > 0)) break;
      const double target = UniformUnit(rng) * total;
      double run = 0;
      int pick = n - 1;
      for (int i = 0; i < n; ++i) {
        run += d2[i];
        if (run > target && d2[i] > 0) {
          pick = i;
          break;
        }
      }
      while (d2[pick] <= 0) --pick;  // rounding at the end of the scan
      seeds.push_back(cell[pick]);
      const auto c = x.row(cell[pick]);
      for (int i = 0; i < n; ++i) d2[i] = std::min(d2[i], (x.row(cell[i]) - c).squaredNorm());
    }
  }
  RowMatrixXf centres(seeds.size(), x.cols());
  for (size_t s = 0; s < seeds.size(); ++s) centres.row(s) = x.row(seeds[s]);
  return centres;
}

// Lloyd's k-means on one cell from the given seeds. On return labels[i] is the
// nearest final centre of cell[i]; an emptied cluster keeps its last centre.
void Lloyd(const RowMatrixXf& x, const std::vector<int>& cell, int iterations, RowMatrixXf* centres,
           std::vector<int>* labels) {
  const int n = static_cast<int>(cell.size());
  const int k = static_cast<int>(centres->rows());
  labels->assign(n, 0);
  NearestCentres(x, cell.data(), n, *centres, SquaredNorms(*centres), labels->data(), nullptr);
  std::vector<int> next(n);
  RowMatrixXd sums(k, x.cols());
  std::vector<int> counts(k);
  for (int it = 0; it < iterations; ++it) {
    sums.setZero();
    std::fill(counts.begin(), counts.end(), 0);
    for (int i = 0; i < n; ++i) {
      sums.row((*labels)[i]) += x.row(cell[i]).cast<double>();
      ++counts[(*labels)[i]];
    }
    for (int j = 0; j < k; ++j)
      if (counts[j] > 0) centres->row(j) = (sums.row(j) / counts[j]).cast<float>();
    NearestCentres(x, cell.data(), n, *centres, SquaredNorms(*centres), next.data(), nullptr);
    const bool changed = next != *labels;
    labels->swap(next);
    if (!changed) break;
  }
}

// FNV-1a hashing writer / reader over raw little-endian fields.
class Writer {
 public:
  explicit Writer(std::ostream& out) : out_(out) {}
  void Bytes(const void* data, std::size_t size) {
    Hash(data, size);
    out_.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  template <typename T>
  void Put(T v) {
    Bytes(&v, sizeof(T));
  }
  std::uint64_t hash() const { return hash_; }
  bool ok() const { return static_cast<bool>(out_); }

 private:
  void Hash(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) hash_ = (hash_ ^ p[i]) * kFnvPrime;
  }
  std::ostream& out_;
  std::uint64_t hash_ = kFnvOffsetBasis;
};

class Reader {
 public:
  explicit Reader(std::istream& in) : in_(in) {}
  bool Bytes(void* data, std::size_t size) {
    if (!ok_) return false;
    in_.read(static_cast<char*>(data), static_cast<std::streamsize>(size));
    if (in_.gcount() != static_cast<std::streamsize>(size)) return ok_ = false;
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) hash_ = (hash_ ^ p[i]) * kFnvPrime;
    return true;
  }
  template <typename T>
  bool Get(T* v) {
    return Bytes(v, sizeof(T));
  }
  // count elements of T, read in bounded steps.
  template <typename T>
  bool Array(std::int64_t count, std::vector<T>* out) {
    out->clear();
    if (count < 0) return ok_ = false;
    for (std::int64_t done = 0; done < count;) {
      const std::size_t step = static_cast<std::size_t>(std::min<std::int64_t>(count - done, kReadChunkElements));
      const std::size_t old = out->size();
      out->resize(old + step);
      if (!Bytes(out->data() + old, step * sizeof(T))) return false;
      done += static_cast<std::int64_t>(step);
    }
    return true;
  }
  std::uint64_t hash() const { return hash_; }
  bool ok() const { return ok_; }

 private:
  std::istream& in_;
  std::uint64_t hash_ = kFnvOffsetBasis;
  bool ok_ = true;
};

std::string Str(long long v) { return std::to_string(v); }

}  // namespace

Status VpTreeOptions::Validate() const {
  if (depth < 1 || depth > kVpTreeMaxDepth)
    return InvalidArgument("vp_tree.depth must be in 1.." + Str(kVpTreeMaxDepth) + " (got " + Str(depth) + ")");
  if (branching != 0 && (branching < kVpTreeMinBranching || branching > kVpTreeMaxBranching))
    return InvalidArgument("vp_tree.branching must be 0 (= number of models) or in " + Str(kVpTreeMinBranching) +
                           ".." + Str(kVpTreeMaxBranching) + " (got " + Str(branching) + ")");
  if (lloyd_iterations < 0 || lloyd_iterations > kVpTreeMaxLloydIterations)
    return InvalidArgument("vp_tree.lloyd_iterations must be in 0.." + Str(kVpTreeMaxLloydIterations) + " (got " +
                           Str(lloyd_iterations) + ")");
  return Status::Ok();
}

Result<VpTree> VpTree::Train(const std::vector<TemplateDescriptors>& templates, int num_models,
                             const VpTreeOptions& options) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (num_models < 1) return InvalidArgument("vp_tree: num_models must be >= 1 (got " + Str(num_models) + ")");
  if (templates.empty()) return InvalidArgument("vp_tree: no training templates");
  if (templates.size() > static_cast<std::size_t>(INT_MAX))
    return ResourceExhausted("vp_tree: too many templates (" + Str(templates.size()) + ")");

  int dim = 0, dim_source = -1;
  std::int64_t total_features = 0;
  for (std::size_t t = 0; t < templates.size(); ++t) {
    const TemplateDescriptors& tp = templates[t];
    const std::string name = "vp_tree: templates[" + Str(t) + "]";
    if (tp.model_index < 0 || tp.model_index >= num_models)
      return InvalidArgument(name + ".model_index must be in [0, " + Str(num_models) + ") (got " +
                             Str(tp.model_index) + ")");
    if (tp.descriptors.rows() == 0) continue;
    if (dim_source < 0) {
      dim = static_cast<int>(std::min<Eigen::Index>(tp.descriptors.cols(), INT_MAX));
      dim_source = static_cast<int>(t);
      if (dim < 1 || dim > kVpTreeMaxDescriptorDim)
        return InvalidArgument(name + ".descriptors must have 1.." + Str(kVpTreeMaxDescriptorDim) +
                               " columns (got " + Str(tp.descriptors.cols()) + ")");
    } else if (tp.descriptors.cols() != dim) {
      return InvalidArgument(name + ".descriptors has " + Str(tp.descriptors.cols()) + " columns but templates[" +
                             Str(dim_source) + "] has " + Str(dim) + " (descriptors of mixed dimension)");
    }
    if (!tp.descriptors.allFinite()) {
      Eigen::Index row = 0;
      while (tp.descriptors.row(row).allFinite()) ++row;
      return InvalidArgument(name + ".descriptors has a non-finite value (NaN or Inf) in row " + Str(row));
    }
    total_features += tp.descriptors.rows();
  }
  if (total_features == 0) return InvalidArgument("vp_tree: no descriptors (every template has 0 features)");
  if (total_features > INT_MAX) return ResourceExhausted("vp_tree: too many features (" + Str(total_features) + ")");

  VpTree tree;
  tree.options_ = options;
  tree.descriptor_dim_ = dim;
  tree.num_models_ = num_models;
  tree.branching_ = options.branching > 0 ? options.branching : std::max(kVpTreeMinBranching, num_models);

  // All training features, row-major, with the model of each.
  const int n = static_cast<int>(total_features);
  RowMatrixXf x(n, dim);
  std::vector<int> feature_model(n);
  std::vector<int> template_first_row(templates.size());
  {
    int row = 0;
    for (std::size_t t = 0; t < templates.size(); ++t) {
      const TemplateDescriptors& tp = templates[t];
      const int rows = static_cast<int>(tp.descriptors.rows());
      template_first_row[t] = row;
      tree.templates_.push_back({tp.model_index, tp.view_index, rows});
      if (rows == 0) continue;
      x.middleRows(row, rows) = tp.descriptors;
      std::fill(feature_model.begin() + row, feature_model.begin() + row + rows, tp.model_index);
      row += rows;
    }
  }

  // Level-by-level splitting: the cells of one level, each with its node.
  const int k = tree.branching_;
  tree.nodes_.push_back(VpTreeNode{});
  tree.centres_.emplace_back();
  std::vector<std::pair<int, std::vector<int>>> level_cells;
  level_cells.emplace_back(0, std::vector<int>(n));
  std::iota(level_cells[0].second.begin(), level_cells[0].second.end(), 0);
  for (int level = 0; level < options.depth && !level_cells.empty(); ++level) {
    std::vector<std::pair<int, std::vector<int>>> next_cells;
    for (auto& [node_id, cell] : level_cells) {
      if (static_cast<int>(cell.size()) < k) continue;  // leaf: too few features to split
      RandomEngine rng = MakeEngine(options.seed, static_cast<std::uint64_t>(node_id));
      RowMatrixXf centres = SeedCentres(x, feature_model, num_models, cell, k, rng);
      std::vector<int> labels;
      Lloyd(x, cell, options.lloyd_iterations, &centres, &labels);

      std::vector<std::vector<int>> groups(centres.rows());
      for (std::size_t i = 0; i < cell.size(); ++i) groups[labels[i]].push_back(cell[i]);
      std::vector<int> kept;
      for (int j = 0; j < static_cast<int>(groups.size()); ++j)
        if (!groups[j].empty()) kept.push_back(j);
      if (kept.size() < 2) continue;  // leaf: the features do not separate

      const int first_child = static_cast<int>(tree.nodes_.size());
      tree.nodes_[node_id].first_child = first_child;
      tree.nodes_[node_id].num_children = static_cast<int>(kept.size());
      RowMatrixXf child_centres(kept.size(), dim);
      for (std::size_t c = 0; c < kept.size(); ++c) {
        child_centres.row(c) = centres.row(kept[c]);
        VpTreeNode child;
        child.parent = node_id;
        child.level = level + 1;
        tree.nodes_.push_back(child);
        tree.centres_.emplace_back();
        next_cells.emplace_back(first_child + static_cast<int>(c), std::move(groups[kept[c]]));
      }
      tree.centres_[node_id] = std::move(child_centres);
      std::vector<int>().swap(cell);
    }
    level_cells = std::move(next_cells);
  }
  tree.centre_sq_norms_.resize(tree.nodes_.size());
  for (std::size_t i = 0; i < tree.nodes_.size(); ++i)
    if (!tree.nodes_[i].is_leaf()) tree.centre_sq_norms_[i] = SquaredNorms(tree.centres_[i]);

  // Template paths: every template is quantised exactly as a query would be,
  // so querying with a template's own descriptors reproduces its vector.
  std::vector<std::vector<std::pair<int, int>>> counts(templates.size());
  for (std::size_t t = 0; t < templates.size(); ++t) {
    const int rows = tree.templates_[t].num_features;
    if (rows == 0) continue;
    counts[t] = tree.PathCounts(tree.Leaves(x.middleRows(template_first_row[t], rows)));
    for (const auto& [node, c] : counts[t]) ++tree.nodes_[node].num_templates;
  }
  const double num_templates = static_cast<double>(templates.size());
  for (VpTreeNode& node : tree.nodes_)
    node.weight = node.num_templates > 0 ? std::log(num_templates / node.num_templates) : 0.0;

  // Inverted files (CSR by node).
  std::vector<VpSparseVector> vectors(templates.size());
  std::vector<std::int64_t> per_node(tree.nodes_.size(), 0);
  for (std::size_t t = 0; t < templates.size(); ++t) {
    vectors[t] = tree.NormalisedVector(counts[t]);
    for (const auto& [node, v] : vectors[t]) ++per_node[node];
  }
  tree.posting_begin_.assign(tree.nodes_.size() + 1, 0);
  for (std::size_t i = 0; i < tree.nodes_.size(); ++i) tree.posting_begin_[i + 1] = tree.posting_begin_[i] + per_node[i];
  tree.postings_.resize(tree.posting_begin_.back());
  std::vector<std::int64_t> fill(tree.posting_begin_.begin(), tree.posting_begin_.end() - 1);
  for (std::size_t t = 0; t < templates.size(); ++t)  // templates in increasing order within each file
    for (const auto& [node, v] : vectors[t]) tree.postings_[fill[node]++] = {static_cast<int>(t), v};
  return tree;
}

int VpTree::num_leaves() const {
  return static_cast<int>(std::count_if(nodes_.begin(), nodes_.end(), [](const VpTreeNode& n) { return n.is_leaf(); }));
}

int VpTree::max_level() const {
  int deepest = 0;
  for (const VpTreeNode& n : nodes_) deepest = std::max(deepest, n.level);
  return deepest;
}

std::vector<int> VpTree::Leaves(const Eigen::Ref<const RowMatrixXf>& x) const {
  const int n = static_cast<int>(x.rows());
  std::vector<int> at(n, 0);
  if (nodes_[0].is_leaf()) return at;
  std::vector<int> active(n);  // features still at an internal node
  std::iota(active.begin(), active.end(), 0);
  std::vector<int> labels;
  while (!active.empty()) {
    std::stable_sort(active.begin(), active.end(), [&](int a, int b) { return at[a] < at[b]; });
    std::vector<int> next;
    for (std::size_t begin = 0; begin < active.size();) {
      const int node = at[active[begin]];
      std::size_t end = begin;
      while (end < active.size() && at[active[end]] == node) ++end;
      const int count = static_cast<int>(end - begin);
      labels.resize(count);
      NearestCentres(x, active.data() + begin, count, centres_[node], centre_sq_norms_[node], labels.data(), nullptr);
      for (int i = 0; i < count; ++i) {
        const int f = active[begin + i];
        at[f] = nodes_[node].first_child + labels[i];
        if (!nodes_[at[f]].is_leaf()) next.push_back(f);
      }
      begin = end;
    }
    active.swap(next);
  }
  return at;
}

std::vector<std::pair<int, int>> VpTree::PathCounts(const std::vector<int>& leaves) const {
  std::vector<int> visits;
  for (int leaf : leaves)
    for (int node = leaf; node >= 0; node = nodes_[node].parent) visits.push_back(node);
  std::sort(visits.begin(), visits.end());
  std::vector<std::pair<int, int>> counts;
  for (std::size_t i = 0; i < visits.size();) {
    std::size_t j = i;
    while (j < visits.size() && visits[j] == visits[i]) ++j;
    counts.emplace_back(visits[i], static_cast<int>(j - i));
    i = j;
  }
  return counts;
}

VpSparseVector VpTree::NormalisedVector(const std::vector<std::pair<int, int>>& counts) const {
  VpSparseVector v;
  double l1 = 0;
  for (const auto& [node, c] : counts) {
    const double value = c * nodes_[node].weight;
    if (value > 0) v.emplace_back(node, value), l1 += value;
  }
  for (auto& [node, value] : v) value /= l1;
  return v;
}

Status VpTree::CheckQuery(const Eigen::MatrixXf& descriptors) const {
  if (descriptors.rows() == 0) return Status::Ok();
  if (descriptors.cols() != descriptor_dim_)
    return InvalidArgument("vp_tree: query descriptors have " + Str(descriptors.cols()) +
                           " columns, the tree expects " + Str(descriptor_dim_));
  if (!descriptors.allFinite()) return InvalidArgument("vp_tree: query descriptors contain NaN or Inf");
  if (descriptors.rows() > INT_MAX) return ResourceExhausted("vp_tree: too many query descriptors");
  return Status::Ok();
}

Result<std::vector<int>> VpTree::QuantiseToLeaves(const Eigen::MatrixXf& descriptors) const {
  VANTAGE_RETURN_IF_ERROR(CheckQuery(descriptors));
  if (descriptors.rows() == 0) return std::vector<int>{};
  const RowMatrixXf x = descriptors;
  return Leaves(x);
}

Result<VpSparseVector> VpTree::QueryVector(const Eigen::MatrixXf& descriptors) const {
  VANTAGE_ASSIGN_OR_RETURN(const std::vector<int> leaves, QuantiseToLeaves(descriptors));
  return NormalisedVector(PathCounts(leaves));
}

VpSparseVector VpTree::TemplateVector(int template_index) const {
  VpSparseVector v;
  for (int node = 0; node < num_nodes(); ++node)
    for (std::int64_t p = posting_begin_[node]; p < posting_begin_[node + 1]; ++p)
      if (postings_[p].template_index == template_index) v.emplace_back(node, postings_[p].value);
  return v;
}

void VpTree::Accumulate(const VpSparseVector& q, std::vector<double>* overlap, std::vector<int>* touched,
                        VpQueryStats* stats) const {
  overlap->assign(templates_.size(), 0.0);
  touched->clear();
  std::int64_t visited = 0;
  for (const auto& [node, qv] : q) {
    for (std::int64_t p = posting_begin_[node]; p < posting_begin_[node + 1]; ++p) {
      const Posting& post = postings_[p];
      double& acc = (*overlap)[post.template_index];
      if (acc == 0.0) touched->push_back(post.template_index);  // every term is > 0
      // q_i + d_i − |q_i − d_i| = 2 min(q_i, d_i); the 2 is applied in OverlapScore.
      acc += std::min(qv, post.value);
    }
    visited += posting_begin_[node + 1] - posting_begin_[node];
  }
  if (stats) {
    stats->nodes_weighted = static_cast<int>(q.size());
    stats->templates_touched = static_cast<int>(touched->size());
    stats->postings_visited = visited;
  }
}

double VpTree::OverlapScore(double overlap) {
  return std::clamp(kVpTreeNoMatchScore - 2.0 * overlap, 0.0, kVpTreeNoMatchScore);
}

Result<std::vector<VpTemplateMatch>> VpTree::Query(const Eigen::MatrixXf& descriptors, int top_k,
                                                   VpQueryStats* stats) const {
  if (top_k < 0) return InvalidArgument("vp_tree: top_k must be >= 0 (0 = all templates; got " + Str(top_k) + ")");
  VANTAGE_ASSIGN_OR_RETURN(const VpSparseVector q, QueryVector(descriptors));
  if (stats) *stats = VpQueryStats{.features_quantised = static_cast<int>(descriptors.rows())};
  std::vector<double> overlap;
  std::vector<int> touched;
  Accumulate(q, &overlap, &touched, stats);

  const int total = num_templates();
  const std::size_t limit = top_k == 0 ? total : std::min(top_k, total);
  auto score = [&](int t) { return overlap[t] > 0 ? OverlapScore(overlap[t]) : kVpTreeNoMatchScore; };
  auto better = [&](int a, int b) {
    const double sa = score(a), sb = score(b);
    return sa != sb ? sa < sb : a < b;
  };
  const std::size_t ranked = std::min(limit, touched.size());
  std::partial_sort(touched.begin(), touched.begin() + ranked, touched.end(), better);

  // Merge the ranked touched templates with the untouched ones (score 2, by index).
  std::vector<VpTemplateMatch> out;
  out.reserve(limit);
  std::size_t a = 0;
  int u = 0;
  while (out.size() < limit) {
    while (u < total && overlap[u] > 0) ++u;
    int t;
    if (a < ranked && (u >= total || better(touched[a], u))) {
      t = touched[a++];
    } else if (u < total) {
      t = u++;
    } else {
      break;
    }
    out.push_back({t, templates_[t].model_index, templates_[t].view_index, score(t)});
  }
  return out;
}

Result<std::vector<VpModelMatch>> VpTree::RankModels(const Eigen::MatrixXf& descriptors, VpQueryStats* stats) const {
  VANTAGE_ASSIGN_OR_RETURN(const std::vector<VpTemplateMatch> ranking, Query(descriptors, 0, stats));
  std::vector<VpModelMatch> models(num_models_);
  for (int m = 0; m < num_models_; ++m) models[m].model_index = m;
  for (const VpTemplateMatch& match : ranking) {  // best first: the first hit per model is its best
    VpModelMatch& mm = models[match.model_index];
    if (mm.template_index < 0) mm = {match.model_index, match.template_index, match.view_index, match.score};
  }
  std::stable_sort(models.begin(), models.end(), [](const VpModelMatch& a, const VpModelMatch& b) {
    return a.score != b.score ? a.score < b.score : a.model_index < b.model_index;
  });
  return models;
}

Status VpTree::Save(std::ostream& out) const {
  Writer w(out);
  w.Bytes(kMagic, sizeof(kMagic));
  w.Put<std::uint32_t>(kFormatVersion);
  w.Put<std::int32_t>(descriptor_dim_);
  w.Put<std::int32_t>(num_models_);
  w.Put<std::int32_t>(branching_);
  w.Put<std::int32_t>(options_.depth);
  w.Put<std::int32_t>(options_.branching);
  w.Put<std::int32_t>(options_.lloyd_iterations);
  w.Put<std::uint64_t>(options_.seed);
  w.Put<std::int32_t>(num_templates());
  w.Put<std::int32_t>(num_nodes());
  w.Put<std::int64_t>(static_cast<std::int64_t>(postings_.size()));
  for (const TemplateInfo& t : templates_) {
    w.Put<std::int32_t>(t.model_index);
    w.Put<std::int32_t>(t.view_index);
    w.Put<std::int32_t>(t.num_features);
  }
  for (const VpTreeNode& n : nodes_) {
    w.Put<std::int32_t>(n.parent);
    w.Put<std::int32_t>(n.level);
    w.Put<std::int32_t>(n.first_child);
    w.Put<std::int32_t>(n.num_children);
    w.Put<std::int32_t>(n.num_templates);
    w.Put<double>(n.weight);
  }
  for (int i = 0; i < num_nodes(); ++i)
    if (!nodes_[i].is_leaf()) w.Bytes(centres_[i].data(), sizeof(float) * centres_[i].size());
  for (std::int64_t b : posting_begin_) w.Put<std::int64_t>(b);
  for (const Posting& p : postings_) {
    w.Put<std::int32_t>(p.template_index);
    w.Put<double>(p.value);
  }
  const std::uint64_t checksum = w.hash();
  w.Put<std::uint64_t>(checksum);
  if (!w.ok()) return DataLoss("vp_tree: writing the VP-Tree stream failed");
  return Status::Ok();
}

Result<VpTree> VpTree::Load(std::istream& in) {
  Reader r(in);
  auto truncated = [] { return DataLoss("vp_tree: truncated VP-Tree stream"); };
  char magic[sizeof(kMagic)];
  if (!r.Bytes(magic, sizeof(magic))) return truncated();
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) return DataLoss("vp_tree: not a VP-Tree stream (bad magic)");
  std::uint32_t version = 0;
  if (!r.Get(&version)) return truncated();
  if (version != kFormatVersion)
    return DataLoss("vp_tree: unsupported format version " + Str(version) + " (expected " + Str(kFormatVersion) + ")");

  VpTree tree;
  std::int32_t dim, num_models, branching, depth, opt_branching, lloyd, num_templates, num_nodes;
  std::uint64_t seed;
  std::int64_t num_postings;
  if (!(r.Get(&dim) && r.Get(&num_models) && r.Get(&branching) && r.Get(&depth) && r.Get(&opt_branching) &&
        r.Get(&lloyd) && r.Get(&seed) && r.Get(&num_templates) && r.Get(&num_nodes) && r.Get(&num_postings)))
    return truncated();
  tree.descriptor_dim_ = dim;
  tree.num_models_ = num_models;
  tree.branching_ = branching;
  tree.options_ = {.depth = depth, .branching = opt_branching, .lloyd_iterations = lloyd, .seed = seed};
  if (!tree.options_.Validate().ok() || dim < 1 || dim > kVpTreeMaxDescriptorDim || num_models < 1 ||
      branching < kVpTreeMinBranching || branching > kVpTreeMaxBranching || num_templates < 1 || num_nodes < 1 ||
      num_postings < 0 ||
      branching != (opt_branching > 0 ? opt_branching : std::max(kVpTreeMinBranching, num_models)))
    return DataLoss("vp_tree: corrupt VP-Tree header");

  std::vector<std::int32_t> ints;
  if (!r.Array<std::int32_t>(3 * static_cast<std::int64_t>(num_templates), &ints)) return truncated();
  for (std::int32_t t = 0; t < num_templates; ++t)
    tree.templates_.push_back({ints[3 * t], ints[3 * t + 1], ints[3 * t + 2]});
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    VpTreeNode n;
    if (!(r.Get(&n.parent) && r.Get(&n.level) && r.Get(&n.first_child) && r.Get(&n.num_children) &&
          r.Get(&n.num_templates) && r.Get(&n.weight)))
      return truncated();
    if (n.num_children < 0 || n.num_children > branching) return DataLoss("vp_tree: corrupt VP-Tree node " + Str(i));
    tree.nodes_.push_back(n);
  }
  tree.centres_.resize(num_nodes);
  tree.centre_sq_norms_.resize(num_nodes);
  std::vector<float> floats;
  for (std::int32_t i = 0; i < num_nodes; ++i) {
    const int children = tree.nodes_[i].num_children;
    if (children == 0) continue;
    if (!r.Array<float>(static_cast<std::int64_t>(children) * dim, &floats)) return truncated();
    tree.centres_[i] = Eigen::Map<const RowMatrixXf>(floats.data(), children, dim);
    tree.centre_sq_norms_[i] = SquaredNorms(tree.centres_[i]);
  }
  if (!r.Array<std::int64_t>(static_cast<std::int64_t>(num_nodes) + 1, &tree.posting_begin_)) return truncated();
  for (std::int64_t p = 0; p < num_postings; ++p) {
    Posting post;
    if (!(r.Get(&post.template_index) && r.Get(&post.value))) return truncated();
    tree.postings_.push_back(post);
  }
  const std::uint64_t expected = r.hash();
  std::uint64_t checksum = 0;
  if (!r.Get(&checksum)) return truncated();
  if (checksum != expected) return DataLoss("vp_tree: VP-Tree stream checksum mismatch (corrupt data)");
  VANTAGE_RETURN_IF_ERROR(tree.CheckStructure());
  return tree;
}

Status VpTree::CheckStructure() const {
  auto corrupt = [](const std::string& what) { return DataLoss("vp_tree: inconsistent VP-Tree stream: " + what); };
  const int nn = num_nodes(), nt = num_templates();
  for (int t = 0; t < nt; ++t)
    if (templates_[t].model_index < 0 || templates_[t].model_index >= num_models_ || templates_[t].num_features < 0)
      return corrupt("template " + Str(t));
  if (nodes_[0].parent != -1 || nodes_[0].level != 0) return corrupt("root");
  for (int i = 0; i < nn; ++i) {
    const VpTreeNode& n = nodes_[i];
    if (n.num_templates < 0 || n.num_templates > nt || !std::isfinite(n.weight) || n.weight < 0)
      return corrupt("node " + Str(i) + " weight");
    if (i > 0) {
      if (n.parent < 0 || n.parent >= i) return corrupt("node " + Str(i) + " parent");
      const VpTreeNode& p = nodes_[n.parent];
      if (n.level != p.level + 1 || n.level > options_.depth || i < p.first_child ||
          i >= p.first_child + p.num_children)
        return corrupt("node " + Str(i) + " position");
    }
    if (n.is_leaf()) {
      if (n.first_child != -1) return corrupt("leaf " + Str(i));
      continue;
    }
    if (n.first_child <= i || n.first_child > nn - n.num_children) return corrupt("node " + Str(i) + " children");
    for (int c = n.first_child; c < n.first_child + n.num_children; ++c)
      if (nodes_[c].parent != i) return corrupt("node " + Str(i) + " children");
    if (!centres_[i].allFinite()) return corrupt("node " + Str(i) + " centres");
  }
  if (static_cast<int>(posting_begin_.size()) != nn + 1 || posting_begin_[0] != 0 ||
      posting_begin_[nn] != static_cast<std::int64_t>(postings_.size()))
    return corrupt("inverted file offsets");
  for (int i = 0; i < nn; ++i) {
    const std::int64_t size = posting_begin_[i + 1] - posting_begin_[i];
    if (size < 0 || size > nodes_[i].num_templates) return corrupt("inverted file of node " + Str(i));
  }
  for (const Posting& p : postings_)
    if (p.template_index < 0 || p.template_index >= nt || !(p.value > 0 && p.value <= 1))
      return corrupt("inverted file entry");
  return Status::Ok();
}

}  // namespace vantage
