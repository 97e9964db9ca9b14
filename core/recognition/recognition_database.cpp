#include "core/recognition/recognition_database.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <mutex>
#include <sstream>

#include "core/common/binary_io.h"
#include "core/common/fnv1a.h"
#include "core/common/parallel.h"
#include "core/common/random.h"
#include "core/recognition/segmentation.h"

namespace vantage {

namespace {

// 8-bit descriptors: per row a minimum and a step, value = min + q · step.
struct QuantisedRows {
  std::vector<float> min, step;
  std::vector<std::uint8_t> values;  // row-major
};

QuantisedRows Quantise(const Eigen::MatrixXf& d) {
  QuantisedRows q;
  const Eigen::Index rows = d.rows(), cols = d.cols();
  q.min.resize(rows), q.step.resize(rows), q.values.resize(static_cast<size_t>(rows * cols));
  for (Eigen::Index r = 0; r < rows; ++r) {
    const float lo = d.row(r).minCoeff(), hi = d.row(r).maxCoeff();
    const float step = hi > lo ? (hi - lo) / 255.0f : 0.0f;
    q.min[r] = lo, q.step[r] = step;
    for (Eigen::Index c = 0; c < cols; ++c)
      q.values[static_cast<size_t>(r * cols + c)] =
          step > 0 ? static_cast<std::uint8_t>(std::lround(std::clamp((d(r, c) - lo) / step, 0.0f, 255.0f))) : 0;
  }
  return q;
}

Eigen::MatrixXf Dequantise(const QuantisedRows& q, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXf d(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r)
    for (Eigen::Index c = 0; c < cols; ++c)
      d(r, c) = q.min[r] + static_cast<float>(q.values[static_cast<size_t>(r * cols + c)]) * q.step[r];
  return d;
}
constexpr char kMagic[] = "VANTAGE-RECOGNITION-DB";
}

Status RecognitionDatabaseOptions::Validate() const {
  VANTAGE_RETURN_IF_ERROR(templates.Validate());
  VANTAGE_RETURN_IF_ERROR(features.Validate());
  VANTAGE_RETURN_IF_ERROR(tree.Validate());
  if (!(cloud_voxel_m >= 0)) return InvalidArgument("recognition_db.cloud_voxel_m must be >= 0");
  if (model_samples < 100) return InvalidArgument("recognition_db.model_samples must be >= 100");
  if (num_threads < 1) return InvalidArgument("recognition_db.num_threads must be >= 1");
  return Status::Ok();
}

int RecognitionDatabase::ModelIndex(const std::string& name) const {
  for (size_t i = 0; i < models_.size(); ++i)
    if (models_[i].name == name) return static_cast<int>(i);
  return -1;
}

Result<RecognitionDatabase> RecognitionDatabase::Build(const ObjectDatabase& objects,
                                                       const RecognitionDatabaseOptions& options,
                                                       const ProgressFn& progress) {
  VANTAGE_RETURN_IF_ERROR(options.Validate());
  if (objects.size() == 0) return InvalidArgument("recognition_db: the object database is empty");
  RecognitionDatabase db;
  db.options_ = options;
  for (const auto& m : objects.models()) {
    ModelRecord r;
    r.name = m.name;
    r.size_m = m.mesh.Bounds().size_m();
    r.diameter_m = m.mesh.Diameter();
    r.symmetric_about_z = m.symmetric_about_z;
    r.X_MO = m.X_MO;
    r.samples_O = SampleSurface(m.mesh, options.model_samples, DeriveSeed(options.features.seed, db.models_.size()));
    db.models_.push_back(std::move(r));
  }

  // Symmetries, one model per thread.
  ParallelFor(objects.size(), options.num_threads, [&](int i) {
    SymmetryOptions so = options.symmetry;
    so.seed = DeriveSeed(options.symmetry.seed, i);
    db.models_[i].symmetry = FindSymmetry(objects.models()[i].mesh, so);
  });

  // Progress: rendering is the first third, features the rest.
  const int n_views = objects.size() * options.templates.num_viewpoints;
  auto report = [&](int done) {
    if (progress) progress(done, 3 * n_views);
  };
  VANTAGE_ASSIGN_OR_RETURN(std::vector<TemplateView> views,
                           RenderTemplates(objects, options.templates, [&](int d, int) { report(d); }));

  db.templates_.resize(views.size());
  std::atomic<int> done{0};
  std::mutex mutex;
  Status first_error;
  ParallelFor(static_cast<int>(views.size()), options.num_threads, [&](int i) {
    {
      std::lock_guard lock(mutex);
      if (!first_error.ok()) return;
    }
    FeatureOptions fo = options.features;
    fo.num_threads = 1;  // parallel over templates instead
    const TemplateView& v = views[i];
    TemplateRecord& t = db.templates_[i];
    t.model_index = v.model_index;
    t.view_index = v.view_index;
    t.X_OT = v.X_OT;
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (const auto& p : v.points_T) sum += p;
    t.centroid_T = v.points_T.empty() ? sum : Eigen::Vector3f(sum / static_cast<float>(v.points_T.size()));
    fo.seed = DeriveSeed(options.features.seed, i);
    auto f = ComputeFeatures(VoxelDownsample(v.points_T, options.cloud_voxel_m), fo);
    if (!f.ok()) {
      std::lock_guard lock(mutex);
      first_error = f.status();
      return;
    }
    t.features = std::move(f).value();
    if (options.quantize_descriptors) {  // what a loaded copy will hold
      const Eigen::MatrixXf& d = t.features.descriptors;
      t.features.descriptors = Dequantise(Quantise(d), d.rows(), d.cols());
    }
    const int d = ++done;
    std::lock_guard lock(mutex);
    report(n_views + 2 * d);
  });
  if (!first_error.ok()) return first_error;

  std::vector<TemplateDescriptors> train;
  train.reserve(db.templates_.size());
  for (const auto& t : db.templates_) train.push_back({t.model_index, t.view_index, t.features.descriptors});
  VANTAGE_ASSIGN_OR_RETURN(db.tree_, VpTree::Train(train, objects.size(), options.tree));
  return db;
}

Status RecognitionDatabase::Save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) return NotFound("cannot open '" + path + "' for writing");
  BinaryWriter w(f);
  w.String(kMagic);
  w.Pod<std::int32_t>(kFormatVersion);
  // Options that shape the data (for a reader to check compatibility).
  WriteFields(w, options_);
  w.Pod<std::uint64_t>(models_.size());
  for (const auto& m : models_) {
    w.String(m.name);
    w.Pod(m.size_m);
    w.Pod(m.diameter_m);
    w.Pod<std::uint8_t>(m.symmetric_about_z);
    w.Pod(m.X_MO.matrix());
    w.Pod(m.symmetry.centre_O);
    w.Pod<std::uint8_t>(m.symmetry.continuous);
    w.Pod<std::uint8_t>(m.symmetry.spherical);
    w.Pod(m.symmetry.axis_O);
    w.Vector(m.symmetry.rotations);
    w.Vector(m.samples_O.points_m);
    w.Vector(m.samples_O.normals);
  }
  w.Pod<std::uint64_t>(templates_.size());
  for (const auto& t : templates_) {
    w.Pod<std::int32_t>(t.model_index);
    w.Pod<std::int32_t>(t.view_index);
    w.Pod(t.X_OT.matrix());
    w.Pod(t.centroid_T);
    w.Vector(t.features.keypoints);
    w.Pod<std::int64_t>(t.features.descriptors.cols());
    if (options_.quantize_descriptors) {
      const QuantisedRows q = Quantise(t.features.descriptors);
      w.Vector(q.min);
      w.Vector(q.step);
      w.Vector(q.values);
    } else {
      w.Array(t.features.descriptors.data(), static_cast<std::uint64_t>(t.features.descriptors.size()));
    }
  }
  VANTAGE_RETURN_IF_ERROR(tree_.Save(f));
  return w.ok() && f.good() ? Status::Ok() : Internal("error while writing '" + path + "'");
}

Result<RecognitionDatabase> RecognitionDatabase::Load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return NotFound("recognition database '" + path + "' does not exist or cannot be read");
  BinaryReader r(f);
  const std::string what = "recognition database '" + path + "'";
  if (r.String() != kMagic) return DataLoss(what + " is not a Vantage recognition database");
  const int version = r.Pod<std::int32_t>();
  if (version != kFormatVersion)
    return DataLoss(what + " has format version " + std::to_string(version) + "; this build reads version " +
                    std::to_string(kFormatVersion) + " (rebuild it with `vantage train`)");
  RecognitionDatabase db;
  ReadFields(r, db.options_);
  const auto n_models = r.Pod<std::uint64_t>();
  if (!r.ok() || n_models > 100000) return DataLoss(what + " is truncated or corrupt (header)");
  for (std::uint64_t i = 0; i < n_models && r.ok(); ++i) {
    ModelRecord m;
    m.name = r.String();
    m.size_m = r.Pod<Eigen::Vector3d>();
    m.diameter_m = r.Pod<double>();
    m.symmetric_about_z = r.Pod<std::uint8_t>() != 0;
    m.X_MO.matrix() = r.Pod<Eigen::Matrix4d>();
    m.symmetry.centre_O = r.Pod<Vec3>();
    m.symmetry.continuous = r.Pod<std::uint8_t>() != 0;
    m.symmetry.spherical = r.Pod<std::uint8_t>() != 0;
    m.symmetry.axis_O = r.Pod<Vec3>();
    m.symmetry.rotations = r.Vector<Mat3>();
    if (m.symmetry.rotations.empty() || m.symmetry.rotations.size() > 1000) r.Fail();
    m.samples_O.points_m = r.Vector<Eigen::Vector3f>();
    m.samples_O.normals = r.Vector<Eigen::Vector3f>();
    db.models_.push_back(std::move(m));
  }
  const auto n_templates = r.Pod<std::uint64_t>();
  if (!r.ok() || n_templates > 10000000) return DataLoss(what + " is truncated or corrupt (models)");
  db.templates_.reserve(n_templates);
  for (std::uint64_t i = 0; i < n_templates && r.ok(); ++i) {
    TemplateRecord t;
    t.model_index = r.Pod<std::int32_t>();
    t.view_index = r.Pod<std::int32_t>();
    t.X_OT.matrix() = r.Pod<Eigen::Matrix4d>();
    t.centroid_T = r.Pod<Eigen::Vector3f>();
    t.features.keypoints = r.Vector<Eigen::Vector3f>();
    const auto cols = r.Pod<std::int64_t>();
    const auto rows = static_cast<Eigen::Index>(t.features.keypoints.size());
    if (db.options_.quantize_descriptors) {
      QuantisedRows q;
      q.min = r.Vector<float>();
      q.step = r.Vector<float>();
      q.values = r.Vector<std::uint8_t>();
      if (cols <= 0 || q.min.size() != static_cast<size_t>(rows) || q.step.size() != static_cast<size_t>(rows) ||
          q.values.size() != static_cast<size_t>(rows * cols)) {
        r.Fail();
        break;
      }
      t.features.descriptors = Dequantise(q, rows, cols);
    } else {
      const auto values = r.Vector<float>();
      if (cols <= 0 || values.size() != static_cast<size_t>(rows * cols)) {
        r.Fail();
        break;
      }
      t.features.descriptors = Eigen::Map<const Eigen::MatrixXf>(values.data(), rows, cols);
    }
    if (t.model_index < 0 || t.model_index >= static_cast<int>(n_models)) r.Fail();
    db.templates_.push_back(std::move(t));
  }
  if (!r.ok()) return DataLoss(what + " is truncated or corrupt (templates)");
  VANTAGE_ASSIGN_OR_RETURN(db.tree_, VpTree::Load(f));
  return db;
}

std::string RecognitionDatabaseCacheName(const ObjectDatabase& objects, const RecognitionDatabaseOptions& o) {
  Fnv1a h;
  h.Pod<std::int32_t>(RecognitionDatabase::kFormatVersion);
  WriteFields(h, o);
  for (const auto& m : objects.models()) {
    h.String(m.name);
    h.Pod<std::uint8_t>(m.symmetric_about_z);
    h.Bytes(m.X_MO.matrix().data(), 16 * sizeof(double));
    h.Pod<std::uint64_t>(m.mesh.vertices_m.size());
    h.Bytes(m.mesh.vertices_m.data(), m.mesh.vertices_m.size() * sizeof(Eigen::Vector3f));
    h.Pod<std::uint64_t>(m.mesh.triangles.size());
    h.Bytes(m.mesh.triangles.data(), m.mesh.triangles.size() * sizeof(Eigen::Vector3i));
  }
  return "recognition-" + h.Hex() + ".vdb";
}

}  // namespace vantage
