#include "server/remote_classifier.h"

#include <cstring>

#include "server/status_mapping.h"

namespace vantage::server {
namespace {

constexpr auto kRemoteClassifyTimeout = std::chrono::seconds(30);

std::string KnownModels(const RecognitionDatabase& db) {
  std::string known;
  for (const auto& m : db.models()) known += (known.empty() ? "" : ", ") + m.name;
  return known;
}

class RemoteClassifier final : public TemplateClassifier {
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

  Result<TemplateRanking> Classify(const std::vector<Eigen::Vector3f>& points_C,
                                   std::chrono::system_clock::time_point deadline) const override {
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
    // The recognition server's own code (UNAVAILABLE, DEADLINE_EXCEEDED, ...) with where it came from.
    if (!st.ok()) return FromGrpcStatus(st, "the recognition server at " + address_ + " failed Classify");
    TemplateRanking out;
    out.num_features = res.num_features();
    if (res.ranking_size() > 0) {
      const auto& m = res.ranking(0);
      const int model = db_->database->ModelIndex(m.model());
      const int view = m.view_index();
      if (model < 0 || view < 0 || view >= static_cast<int>(template_of_[model].size()) ||
          template_of_[model][view] < 0)
        return FailedPrecondition("the recognition server at " + address_ + " answered with template " + m.model() + "/" +
                                std::to_string(view) +
                                ", which the session server's database does not have: both servers must use the "
                                "same recognition database (same --models and --viewpoints)");
      out.top_template = template_of_[model][view];
      out.score = m.score();
    }
    return out;
  }
  std::string Describe() const override { return "recognition server at " + address_; }

 private:
  std::unique_ptr<v1::RecognitionService::Stub> stub_;
  std::string address_;
  std::shared_ptr<const LoadedDatabase> db_;
  std::vector<std::vector<int>> template_of_;  // [model][view] → template index
};

}  // namespace

std::unique_ptr<TemplateClassifier> MakeRemoteClassifier(std::shared_ptr<grpc::Channel> channel, std::string address,
                                                         std::shared_ptr<const LoadedDatabase> db) {
  return std::make_unique<RemoteClassifier>(std::move(channel), std::move(address), std::move(db));
}

Status CheckRecognitionServer(v1::RecognitionService::StubInterface& stub, const LoadedDatabase& db,
                              std::chrono::milliseconds timeout, std::string* remote_database_id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  v1::ListModelsResponse r;
  const grpc::Status st = stub.ListModels(&ctx, v1::ListModelsRequest(), &r);
  if (!st.ok()) return FromGrpcStatus(st, "the recognition server's ListModels");
  if (remote_database_id) *remote_database_id = r.database_id();
  const auto& rdb = *db.database;
  auto mismatch = [](const std::string& what) {
    return FailedPrecondition("the recognition server's database differs from the session server's: " + what +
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
  return Status::Ok();
}

}  // namespace vantage::server
