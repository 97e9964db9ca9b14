#pragma once
// The one place where core's StatusCode becomes a gRPC status code
// (DESIGN.md §4): every server method returns ToGrpcStatus(core status).

#include <grpcpp/support/status.h>

#include <string>

#include "core/common/status.h"

namespace vantage::server {

grpc::StatusCode ToGrpcCode(StatusCode code);
// The code mapped by ToGrpcCode and the message unchanged.
grpc::Status ToGrpcStatus(const Status& status);
// The other way, for a call this server made (a remote classifier): the code
// mapped back, the message prefixed with `context` (where it came from).
Status FromGrpcStatus(const grpc::Status& status, const std::string& context = "");

}  // namespace vantage::server
