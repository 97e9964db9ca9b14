#include "server/status_mapping.h"

namespace vantage::server {
namespace {

// The one table between the two code sets.
constexpr std::pair<StatusCode, grpc::StatusCode> kCodes[] = {
    {StatusCode::kOk, grpc::StatusCode::OK},
    {StatusCode::kInvalidArgument, grpc::StatusCode::INVALID_ARGUMENT},
    {StatusCode::kNotFound, grpc::StatusCode::NOT_FOUND},
    {StatusCode::kFailedPrecondition, grpc::StatusCode::FAILED_PRECONDITION},
    {StatusCode::kResourceExhausted, grpc::StatusCode::RESOURCE_EXHAUSTED},
    {StatusCode::kDataLoss, grpc::StatusCode::DATA_LOSS},
    {StatusCode::kInternal, grpc::StatusCode::INTERNAL},
    {StatusCode::kCancelled, grpc::StatusCode::CANCELLED},
    {StatusCode::kDeadlineExceeded, grpc::StatusCode::DEADLINE_EXCEEDED},
    {StatusCode::kUnavailable, grpc::StatusCode::UNAVAILABLE},
    {StatusCode::kAborted, grpc::StatusCode::ABORTED},
    {StatusCode::kUnimplemented, grpc::StatusCode::UNIMPLEMENTED},
    {StatusCode::kAlreadyExists, grpc::StatusCode::ALREADY_EXISTS},
    {StatusCode::kPermissionDenied, grpc::StatusCode::PERMISSION_DENIED},
    {StatusCode::kUnauthenticated, grpc::StatusCode::UNAUTHENTICATED},
};

}  // namespace

grpc::StatusCode ToGrpcCode(StatusCode code) {
  for (const auto& [core, grpc_code] : kCodes)
    if (core == code) return grpc_code;
  return grpc::StatusCode::UNKNOWN;
}

grpc::Status ToGrpcStatus(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(ToGrpcCode(status.code()), status.message());
}

Status FromGrpcStatus(const grpc::Status& status, const std::string& context) {
  if (status.ok()) return Status::Ok();
  StatusCode code = StatusCode::kInternal;  // UNKNOWN and OUT_OF_RANGE have no core twin
  for (const auto& [core, grpc_code] : kCodes)
    if (grpc_code == status.error_code()) code = core;
  return Status(code, context.empty() ? status.error_message() : context + ": " + status.error_message());
}

}  // namespace vantage::server
