#pragma once
// A trained recognition database: the templates of every model (their camera
// poses, keypoints and descriptors), the VP-Tree over the descriptors, and
// surface samples of every model for pose refinement and verification.
// Saved to and loaded from one versioned binary file.

#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/mesh/object_database.h"
#include "core/recognition/features.h"
#include "core/recognition/symmetry.h"
#include "core/recognition/templates.h"
#include "core/recognition/vp_tree.h"
#include "core/common/fields.h"

namespace vantage {

struct RecognitionDatabaseOptions {
  TemplateOptions templates;
  FeatureOptions features;
  VpTreeOptions tree;
  double cloud_voxel_m = 0.003;  // template and query clouds are voxel-downsampled to this first,
                                 // so that point density does not depend on distance
  int model_samples = 12000;  // surface points per model (ICP)
  int num_threads = 2;       // feature extraction workers
  SymmetryOptions symmetry;   // each model's symmetries, found at training time
  // Descriptors kept as 8 bits per value with a minimum and a step per
  // descriptor (in memory as in the file, so a loaded database is the one
  // trained). Off by default: on the built-in scenes it cut the file from
  // 381 to 117 MB but recall from 0.839 to 0.821 (docs/BENCHMARKS.md).
  bool quantize_descriptors = false;
  Status Validate() const;
};

// The fields that shape results, for files and cache keys (core/common/fields.h);
// not num_threads, which does not change them.
template <class Io, class S>
  requires std::same_as<std::remove_const_t<S>, RecognitionDatabaseOptions>
void VisitFields(Io& io, S& o) {
  io(o.templates);
  io(o.features);
  io(o.tree);
  io(o.cloud_voxel_m);
  io(o.model_samples);
  io(o.symmetry);
  io(o.quantize_descriptors);
}
VANTAGE_FIELDS_COUNTED(RecognitionDatabaseOptions, 248);

struct TemplateRecord {
  int model_index = 0;
  int view_index = 0;
  Pose3 X_OT;                     // template camera in the object frame
  Eigen::Vector3f centroid_T;     // centroid of the visible points, in T
  Features features;              // keypoints in T
};

struct ModelRecord {
  std::string name;
  Eigen::Vector3d size_m;
  double diameter_m = 0;          // largest extent, for ADD thresholds
  bool symmetric_about_z = false;
  Pose3 X_MO = Pose3::Identity(); // object frame in the model's file frame (ObjectModel::X_MO)
  ModelSymmetry symmetry;         // found from the mesh (symmetry.h)
  SurfaceSamples samples_O;       // surface points and normals in O
};

class RecognitionDatabase {
 public:
  static constexpr int kFormatVersion = 6;  // 3: options written field by field; 4: X_MO; 5: symmetries; 6: 8-bit descriptors

  // Renders the templates, computes their features and trains the VP-Tree.
  static Result<RecognitionDatabase> Build(const ObjectDatabase& objects, const RecognitionDatabaseOptions& options,
                                           const ProgressFn& progress = {});
  Status Save(const std::string& path) const;
  // NOT_FOUND for a missing file; DATA_LOSS for a corrupt file or another format version.
  static Result<RecognitionDatabase> Load(const std::string& path);

  const RecognitionDatabaseOptions& options() const { return options_; }
  const std::vector<ModelRecord>& models() const { return models_; }
  const std::vector<TemplateRecord>& templates() const { return templates_; }
  const VpTree& tree() const { return tree_; }
  int ModelIndex(const std::string& name) const;  // -1 if unknown

 private:
  RecognitionDatabaseOptions options_;
  std::vector<ModelRecord> models_;
  std::vector<TemplateRecord> templates_;
  VpTree tree_;
};

// The cache file name of a database trained from these models with these
// options: "recognition-<16 hex digits>.vdb", the hash covering the format
// version, the options' fields as the database file lists them (VisitFields
// of RecognitionDatabaseOptions), and each model's name and mesh. Thread
// counts are left out: they do not change the result.
std::string RecognitionDatabaseCacheName(const ObjectDatabase& objects, const RecognitionDatabaseOptions& options);

}  // namespace vantage
