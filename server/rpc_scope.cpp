#include "server/rpc_scope.h"

#include <spdlog/spdlog.h>

#include "proto/grpc_code_name.h"

namespace vantage::server {

RpcScope::RpcScope(const char* rpc, RequestMetrics* metrics)
    : rpc_(rpc), metrics_(metrics), t0_(std::chrono::steady_clock::now()) {
  if (metrics_) metrics_->AddInFlight(1);
}

RpcScope::~RpcScope() {
  if (metrics_) metrics_->AddInFlight(-1);
}

double RpcScope::elapsed_ms() const {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0_).count();
}

grpc::Status RpcScope::Finish(const Status& status) {
  const grpc::Status out = ToGrpcStatus(status);
  const double ms = elapsed_ms();
  if (metrics_) metrics_->RecordRequest(rpc_, out.error_code(), ms / 1000.0);
  if (out.ok())
    spdlog::debug("{} OK in {:.3f} ms", rpc_, ms);
  else
    spdlog::info("{} {} in {:.1f} ms: {}", rpc_, GrpcCodeName(out.error_code()), ms, out.error_message());
  return out;
}

std::chrono::system_clock::time_point CallDeadline(const grpc::ServerContext* context) {
  return context ? context->deadline() : std::chrono::system_clock::time_point::max();
}

Status CallStopReason(const grpc::ServerContext* context, const std::string& where) {
  if (!context) return Status::Ok();
  const std::string suffix = where.empty() ? "" : " " + where;
  const auto deadline = context->deadline();
  if (deadline != std::chrono::system_clock::time_point::max() && std::chrono::system_clock::now() >= deadline)
    return DeadlineExceeded("the client's deadline passed" + suffix);
  if (context->IsCancelled()) return Cancelled("the client cancelled the call" + suffix);
  return Status::Ok();
}

}  // namespace vantage::server
