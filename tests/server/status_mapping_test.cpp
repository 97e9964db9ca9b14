// The one vantage::StatusCode -> grpc::StatusCode mapping covers every code.
#include "server/status_mapping.h"

#include <gtest/gtest.h>

namespace vantage::server {
namespace {

TEST(StatusMapping, EveryCoreCodeHasItsGrpcCode) {
  using G = grpc::StatusCode;
  const std::pair<StatusCode, G> expected[] = {
      {StatusCode::kOk, G::OK},
      {StatusCode::kInvalidArgument, G::INVALID_ARGUMENT},
      {StatusCode::kNotFound, G::NOT_FOUND},
      {StatusCode::kFailedPrecondition, G::FAILED_PRECONDITION},
      {StatusCode::kResourceExhausted, G::RESOURCE_EXHAUSTED},
      {StatusCode::kDataLoss, G::DATA_LOSS},
      {StatusCode::kInternal, G::INTERNAL},
      {StatusCode::kCancelled, G::CANCELLED},
      {StatusCode::kDeadlineExceeded, G::DEADLINE_EXCEEDED},
      {StatusCode::kUnavailable, G::UNAVAILABLE},
      {StatusCode::kAborted, G::ABORTED},
      {StatusCode::kUnimplemented, G::UNIMPLEMENTED},
      {StatusCode::kAlreadyExists, G::ALREADY_EXISTS},
      {StatusCode::kPermissionDenied, G::PERMISSION_DENIED},
      {StatusCode::kUnauthenticated, G::UNAUTHENTICATED},
  };
  for (const auto& [core, grpc_code] : expected) {
    EXPECT_EQ(ToGrpcCode(core), grpc_code) << StatusCodeName(core);
    const grpc::Status st = ToGrpcStatus(Status(core, "the message"));
    EXPECT_EQ(st.error_code(), grpc_code);
    if (core != StatusCode::kOk) {
      EXPECT_EQ(st.error_message(), "the message");
    }
  }
  EXPECT_TRUE(ToGrpcStatus(Status::Ok()).ok());
}

TEST(StatusMapping, GrpcCodesMapBackWithTheirContext) {
  for (int c = 0; c <= static_cast<int>(StatusCode::kUnauthenticated); ++c) {
    const auto core = static_cast<StatusCode>(c);
    if (core == StatusCode::kOk) continue;
    const Status back = FromGrpcStatus(ToGrpcStatus(Status(core, "why")), "the recognition server");
    EXPECT_EQ(back.code(), core) << StatusCodeName(core);
    EXPECT_EQ(back.message(), "the recognition server: why");
  }
  EXPECT_TRUE(FromGrpcStatus(grpc::Status::OK).ok());
  EXPECT_EQ(FromGrpcStatus(grpc::Status(grpc::StatusCode::UNKNOWN, "?")).code(), StatusCode::kInternal);
}

}  // namespace
}  // namespace vantage::server
