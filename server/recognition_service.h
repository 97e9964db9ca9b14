#pragma once
// RecognitionService (proto/vantage/v1/recognition.proto) over core's
// Recognizer: each method checks and translates the request into core types,
// calls core, and translates the result back. Errors go through
// ToGrpcStatus (status_mapping.h); a request never crashes the server.
//
// Until SetDatabase is called every RPC returns UNAVAILABLE ("the database is
// loading"). Recognize and Classify run on at most `max_concurrent` calls at
// once; the others wait for a worker (until their deadline). The client's
// deadline and cancellation stop a Recognize between pipeline stages
// (DEADLINE_EXCEEDED / CANCELLED).

#include <chrono>
#include <memory>
#include <mutex>
#include <semaphore>
#include <string>

#include "server/database_loader.h"
#include "server/metrics.h"
#include "vantage/v1/recognition.grpc.pb.h"

namespace vantage::server {

struct ServiceOptions {
  std::size_t max_message_bytes = 64u << 20;  // requests above are RESOURCE_EXHAUSTED
  int max_concurrent = 2;                     // Recognize/Classify calls computed at once
  Status Validate() const;
};

class RecognitionServiceImpl final : public v1::RecognitionService::Service {
 public:
  // `metrics` and `progress` (optional) must outlive the service.
  RecognitionServiceImpl(const ServiceOptions& options, Metrics* metrics, const LoadProgress* progress = nullptr);

  // Makes the service ready (thread-safe).
  void SetDatabase(std::shared_ptr<const LoadedDatabase> db);
  bool ready() const;

  grpc::Status Recognize(grpc::ServerContext* context, const v1::RecognizeRequest* request,
                         v1::RecognizeResponse* response) override;
  grpc::Status Classify(grpc::ServerContext* context, const v1::ClassifyRequest* request,
                        v1::ClassifyResponse* response) override;
  grpc::Status ListModels(grpc::ServerContext* context, const v1::ListModelsRequest* request,
                          v1::ListModelsResponse* response) override;

 private:
  std::shared_ptr<const LoadedDatabase> Database() const;
  Status Unavailable() const;
  // Waits for a worker slot until the call's deadline or cancellation.
  Status AcquireWorker(grpc::ServerContext* context);

  ServiceOptions options_;
  Metrics* metrics_;
  const LoadProgress* progress_;
  mutable std::mutex mutex_;
  std::shared_ptr<const LoadedDatabase> db_;
  std::counting_semaphore<> workers_;
};

}  // namespace vantage::server
