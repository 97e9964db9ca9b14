#pragma once
// The canonical name of a gRPC status code ("DEADLINE_EXCEEDED"), shared by
// the servers (metrics labels, logs) and the client library (messages).
#include <grpcpp/support/status.h>

namespace vantage {
const char* GrpcCodeName(grpc::StatusCode code);
}  // namespace vantage
