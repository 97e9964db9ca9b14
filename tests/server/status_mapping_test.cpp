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

}  // namespace
}  // namespace vantage::server
