#pragma once
// The recognition server as the session server's template classifier: each
// cluster's points go to RecognitionService.Classify; its (model, view)
// answer is mapped to the session's own database's template index, so both
// servers must serve the same database (CheckRecognitionServer).
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "core/active/detector_sensor.h"
#include "server/database_loader.h"
#include "vantage/v1/recognition.grpc.pb.h"

namespace vantage::server {

// Thread-safe. Errors keep the recognition server's code (UNAVAILABLE,
// DEADLINE_EXCEEDED, ...) with where they came from in the message.
std::unique_ptr<TemplateClassifier> MakeRemoteClassifier(std::shared_ptr<grpc::Channel> channel, std::string address,
                                                         std::shared_ptr<const LoadedDatabase> db);

// ListModels on the recognition server and a comparison with `db`: OK when
// the models (names, in order), the viewpoints per model and the descriptor
// agree; FAILED_PRECONDITION naming the difference otherwise; the RPC's own
// status (e.g. UNAVAILABLE while it loads) when the call fails.
// *remote_database_id gets the server's database id.
Status CheckRecognitionServer(v1::RecognitionService::StubInterface& stub, const LoadedDatabase& db,
                              std::chrono::milliseconds timeout, std::string* remote_database_id);

}  // namespace vantage::server
