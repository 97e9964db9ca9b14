#include "server/recognition_service.h"

#include <spdlog/spdlog.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <map>
#include <optional>
#include <sstream>

#include "server/proto_convert.h"
#include "server/rpc_scope.h"
#include "server/status_mapping.h"

namespace vantage::server {
namespace {

static_assert(std::endian::native == std::endian::little, "the wire format is little-endian");

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// ---------------------------------------------------------------------------
// proto -> core, with a message naming the field for every rejection.

// Points of xyz_f32 (3 little-endian float32 each).
Result<std::size_t> PointCount(const std::string& field, const std::string& bytes) {
  if (bytes.empty()) return InvalidArgument(field + " is empty");
  if (bytes.size() % 12 != 0)
    return InvalidArgument(field + " has " + std::to_string(bytes.size()) +
                           " bytes, not a multiple of 12 (3 float32 per point)");
  return bytes.size() / 12;
}

Eigen::Vector3f PointAt(const std::string& bytes, std::size_t i) {
  float xyz[3];
  std::memcpy(xyz, bytes.data() + 12 * i, 12);
  return {xyz[0], xyz[1], xyz[2]};
}

// Classify's cloud: organised (NaN = missing) or unorganised (all finite).
Result<std::vector<Eigen::Vector3f>> DecodeObjectCloud(const v1::PointCloud& c) {
  VANTAGE_ASSIGN_OR_RETURN(const std::size_t n, PointCount("cloud.xyz_f32", c.xyz_f32()));
  const std::uint64_t wh = std::uint64_t{c.width()} * c.height();
  const bool organised = c.height() > 1;
  if ((c.width() != 0 || c.height() != 0) && wh != n)
    return InvalidArgument("cloud.width x cloud.height = " + std::to_string(c.width()) + " x " +
                           std::to_string(c.height()) + " = " + std::to_string(wh) + " but cloud.xyz_f32 holds " +
                           std::to_string(n) + " points");
  std::vector<Eigen::Vector3f> points;
  points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p = PointAt(c.xyz_f32(), i);
    if (p.array().isInf().any()) return InvalidArgument("cloud.xyz_f32: point " + std::to_string(i) + " is infinite");
    if (p.array().isNaN().any()) {
      if (organised) continue;
      return InvalidArgument("cloud.xyz_f32: point " + std::to_string(i) +
                             " is NaN; an unorganised cloud (height <= 1) must hold finite points only");
    }
    points.push_back(p);
  }
  if (points.empty()) return InvalidArgument("cloud.xyz_f32 holds no finite point");
  return points;
}

// model_filter -> a mask over the database's models (empty filter: all).
Result<std::vector<bool>> DecodeFilter(const google::protobuf::RepeatedPtrField<std::string>& names,
                                       const RecognitionDatabase& db) {
  std::vector<bool> keep(db.models().size(), names.empty());
  for (int i = 0; i < names.size(); ++i) {
    const int m = db.ModelIndex(names[i]);
    if (m < 0) {
      std::string known;
      for (const auto& r : db.models()) known += (known.empty() ? "" : ", ") + r.name;
      return NotFound("model_filter[" + std::to_string(i) + "]: no model named '" + names[i] +
                      "' in the database (known: " + known + ")");
    }
    keep[m] = true;
  }
  return keep;
}

// ---------------------------------------------------------------------------
// core -> proto

void SetMatch(const RecognitionDatabase& db, const VpTemplateMatch& m, v1::TemplateMatch* out) {
  const std::string& model = db.models()[m.model_index].name;
  out->set_model(model);
  out->set_view_index(m.view_index);
  out->set_score(m.score);
  SetPose(db.templates()[m.template_index].X_OT, "object/" + model,
          "template/" + model + "/" + std::to_string(m.view_index), out->mutable_x_ot());
}

// Releases a worker slot on scope exit.
class WorkerSlot {
 public:
  explicit WorkerSlot(std::counting_semaphore<>* s) : s_(s) {}
  ~WorkerSlot() { s_->release(); }
  WorkerSlot(const WorkerSlot&) = delete;
  WorkerSlot& operator=(const WorkerSlot&) = delete;

 private:
  std::counting_semaphore<>* s_;
};

}  // namespace

Status ServiceOptions::Validate() const {
  if (max_message_bytes < 1024) return InvalidArgument("--max-message-mb must be > 0");
  if (max_concurrent < 1) return InvalidArgument("--threads must be >= 1");
  return Status::Ok();
}

RecognitionServiceImpl::RecognitionServiceImpl(const ServiceOptions& options, Metrics* metrics,
                                               const LoadProgress* progress)
    : options_(options), metrics_(metrics), progress_(progress), workers_(options.max_concurrent) {}

void RecognitionServiceImpl::SetDatabase(std::shared_ptr<const LoadedDatabase> db) {
  std::lock_guard lock(mutex_);
  db_ = std::move(db);
}

bool RecognitionServiceImpl::ready() const { return Database() != nullptr; }

std::shared_ptr<const LoadedDatabase> RecognitionServiceImpl::Database() const {
  std::lock_guard lock(mutex_);
  return db_;
}

Status RecognitionServiceImpl::Unavailable() const {
  std::string what = "the recognition database is loading";
  if (progress_ && progress_->training && progress_->total > 0)
    what += " (training: " + std::to_string(100 * progress_->done / progress_->total) + "%)";
  return vantage::Unavailable(what + "; retry when the health service reports SERVING for vantage.v1.RecognitionService");
}

Status RecognitionServiceImpl::AcquireWorker(grpc::ServerContext* context) {
  while (!workers_.try_acquire_for(std::chrono::milliseconds(20))) {
    if (Status stop = CallStopReason(context, "while the call waited for a free worker (--threads " +
                                                  std::to_string(options_.max_concurrent) + ")");
        !stop.ok())
      return stop;
  }
  return Status::Ok();
}

grpc::Status RecognitionServiceImpl::Recognize(grpc::ServerContext* context, const v1::RecognizeRequest* request,
                                               v1::RecognizeResponse* response) {
  return ServeRpc("Recognize", metrics_, [&](RpcScope& rpc) -> Status {
    const auto db = Database();
    if (!db) return Unavailable();
    const std::size_t max_pixels = options_.max_message_bytes / 2;  // the smallest encoding: 2 bytes per pixel

    // Decode.
    PinholeCamera camera;
    DepthImage depth;
    std::optional<Pose3> X_WC;
    std::string world = "world";
    Status st;
    switch (request->input_case()) {
      case v1::RecognizeRequest::kDepthImage:
        st = DecodeDepthImage(request->depth_image(), "depth_image", max_pixels, &camera, &depth);
        if (st.ok() && request->depth_image().has_x_wc()) {
          X_WC.emplace();
          st = DecodeCameraPose(request->depth_image().x_wc(), "depth_image.X_WC", &*X_WC, &world);
        }
        break;
      case v1::RecognizeRequest::kCloud:
        st = DecodeOrganisedCloud(request->cloud(), request->has_cloud_intrinsics() ? &request->cloud_intrinsics() : nullptr,
                                  "cloud", "cloud_intrinsics", max_pixels, &camera, &depth);
        if (st.ok() && request->cloud().has_x_wc()) {
          X_WC.emplace();
          st = DecodeCameraPose(request->cloud().x_wc(), "cloud.X_WC", &*X_WC, &world);
        }
        break;
      default:
        st = InvalidArgument("RecognizeRequest.input is empty: set depth_image or cloud");
    }
    if (!st.ok()) return st;
    auto keep = DecodeFilter(request->model_filter(), *db->database);
    if (!keep.ok()) return keep.status();
    const double decode_ms = rpc.elapsed_ms();

    // Compute, stopping between stages when the client gives up.
    const auto tq = Clock::now();
    st = AcquireWorker(context);
    if (!st.ok()) return st;
    WorkerSlot slot(&workers_);
    const double queue_ms = MsSince(tq);
    Status stop_reason;
    auto result = db->recognizer->Recognize(depth, camera, [&] {
      stop_reason = CallStopReason(context);
      return !stop_reason.ok();
    });
    if (!result.ok()) {
      if (result.status().code() == StatusCode::kCancelled && !stop_reason.ok())
        return Status(stop_reason.code(), stop_reason.message() + "; " + result.status().message());
      return result.status();
    }

    // Encode.
    const RecognitionDatabase& rdb = *db->database;
    std::map<std::string, int> instances;
    for (const Detection& d : result->detections) {
      if (!(*keep)[d.model_index]) continue;
      v1::Detection* out = response->add_detections();
      const std::string instance = d.model + "#" + std::to_string(instances[d.model]++);
      out->set_model(d.model);
      SetPose(d.X_CO, "camera", "object/" + instance, out->mutable_x_co());
      SetPose(d.X_CM, "camera", "model/" + instance, out->mutable_x_cm());
      if (X_WC) {
        SetPose(*X_WC * d.X_CO, world, "object/" + instance, out->mutable_x_wo());
        SetPose(*X_WC * d.X_CM, world, "model/" + instance, out->mutable_x_wm());
      }
      out->set_score(d.score);
      out->set_support_fraction(d.support_fraction);
      out->set_vp_tree_score(d.vp_tree_score);
      out->set_cluster(d.cluster);
      out->set_view_index(rdb.templates()[d.template_index].view_index);
      out->set_icp_rmse_m(d.icp_rmse_m);
    }
    for (size_t ci = 0; ci < result->clusters.size(); ++ci) {
      const ClusterRanking& c = result->clusters[ci];
      v1::ClusterRanking* out = response->add_clusters();
      out->set_cluster(static_cast<int>(ci));
      SetVector(c.centroid_C.cast<double>(), out->mutable_centroid_c_m());
      out->set_num_points(c.num_points);
      out->set_num_features(c.num_features);
      out->set_range_noise_m(c.range_noise_m);
      for (const VpTemplateMatch& m : c.ranking)
        if ((*keep)[m.model_index]) SetMatch(rdb, m, out->add_ranking());
    }
    response->set_table_found(result->table_found);
    const StageTimes& t = result->times;
    v1::StageTimes* times = response->mutable_times();
    times->set_queue_ms(queue_ms);
    times->set_decode_ms(decode_ms);
    times->set_segmentation_ms(t.segmentation_ms);
    times->set_features_ms(t.features_ms);
    times->set_vp_tree_ms(t.vp_tree_ms);
    times->set_grouping_ms(t.grouping_ms);
    times->set_icp_ms(t.icp_ms);
    times->set_verification_ms(t.verification_ms);
    times->set_total_ms(rpc.elapsed_ms());
    response->set_database_id(db->id);
    if (metrics_) metrics_->RecordStages(t);
    spdlog::info("Recognize: {} detections, {} clusters, table {} in {:.1f} ms", response->detections_size(),
                 response->clusters_size(), result->table_found ? "found" : "not found", times->total_ms());
    return Status::Ok();
  });
}

grpc::Status RecognitionServiceImpl::Classify(grpc::ServerContext* context, const v1::ClassifyRequest* request,
                                              v1::ClassifyResponse* response) {
  return ServeRpc("Classify", metrics_, [&](RpcScope& rpc) -> Status {
    const auto db = Database();
    if (!db) return Unavailable();
    if (!request->has_cloud()) return InvalidArgument("cloud is missing");
    auto points = DecodeObjectCloud(request->cloud());
    if (!points.ok()) return points.status();
    auto keep = DecodeFilter(request->model_filter(), *db->database);
    if (!keep.ok()) return keep.status();
    const RecognitionDatabase& rdb = *db->database;
    const int n_templates = rdb.tree().num_templates();
    const int top_k = std::min<int>(request->top_k() == 0 ? 10 : static_cast<int>(std::min<std::uint32_t>(request->top_k(), 1u << 30)), n_templates);
    Status st = AcquireWorker(context);
    if (!st.ok()) return st;
    WorkerSlot slot(&workers_);
    // With a filter, rank everything and keep the best top_k of the kept models.
    auto ranking = db->recognizer->Classify(*points, request->model_filter().empty() ? top_k : n_templates);
    if (!ranking.ok()) return ranking.status();
    if (Status stop = CallStopReason(context); !stop.ok()) return stop;
    for (const VpTemplateMatch& m : ranking->ranking) {
      if (response->ranking_size() >= top_k) break;
      if ((*keep)[m.model_index]) SetMatch(rdb, m, response->add_ranking());
    }
    response->set_num_points(ranking->num_points);
    response->set_num_features(ranking->num_features);
    response->set_range_noise_m(ranking->range_noise_m);
    SetVector(ranking->centroid_C.cast<double>(), response->mutable_centroid_m());
    response->set_database_id(db->id);
    response->set_total_ms(rpc.elapsed_ms());
    return Status::Ok();
  });
}

grpc::Status RecognitionServiceImpl::ListModels(grpc::ServerContext*, const v1::ListModelsRequest*,
                                                v1::ListModelsResponse* response) {
  return ServeRpc("ListModels", metrics_, [&](RpcScope&) -> Status {
  const auto db = Database();
  if (!db) return Unavailable();
  for (const ModelSummary& m : db->models) {
    v1::ModelInfo* out = response->add_models();
    out->set_name(m.name);
    out->set_description(m.description);
    SetVector(m.size_m, out->mutable_size_m());
    out->set_mass_kg(m.mass_kg);
    out->set_symmetric_about_z(m.symmetric_about_z);
    out->set_triangle_count(static_cast<std::uint32_t>(m.triangle_count));
    SetPose(m.X_MO, "model/" + m.name, "object/" + m.name, out->mutable_x_mo());
    v1::Symmetry* sym = out->mutable_symmetry();
    sym->set_description(m.symmetry.Describe());
    SetVector(m.symmetry.centre_O, sym->mutable_centre_m());
    sym->set_continuous(m.symmetry.continuous);
    SetVector(m.symmetry.axis_O, sym->mutable_axis());
    sym->set_spherical(m.symmetry.spherical);
    for (const Mat3& R : m.symmetry.rotations) {
      const Quat q(R);
      v1::Quaternion* qo = sym->add_rotations();
      qo->set_w(q.w()), qo->set_x(q.x()), qo->set_y(q.y()), qo->set_z(q.z());
    }
  }
  const auto& o = db->database->options();
  response->set_database_id(db->id);
  response->set_viewpoints_per_model(static_cast<std::uint32_t>(o.templates.num_viewpoints));
  response->set_view_sphere_radius_m(o.templates.radius_m);
  response->set_descriptor_kind(DescriptorKindName(o.features.kind));
  response->set_num_templates(static_cast<std::uint32_t>(db->database->templates().size()));
  return Status::Ok();
  });
}

}  // namespace vantage::server
