#pragma once
// One scope per RPC, shared by both servers: it counts the call in flight,
// times it, maps its core Status to the gRPC status through the one mapping
// (status_mapping.h), records both in the request metrics, logs failures, and
// turns an exception escaping the handler into INTERNAL. A handler returns a
// core Status; no handler builds a grpc::Status.
//
//   grpc::Status Service::Observe(ServerContext* ctx, const Req* req, Res* res) {
//     return ServeRpc("Observe", metrics_, [&](RpcScope& rpc) { return DoObserve(ctx, *req, res); });
//   }

#include <grpcpp/server_context.h>

#include <chrono>
#include <exception>
#include <string>
#include <utility>

#include "core/common/status.h"
#include "server/metrics.h"
#include "server/status_mapping.h"

namespace vantage::server {

class RpcScope {
 public:
  // `metrics` may be null (tests).
  RpcScope(const char* rpc, RequestMetrics* metrics);
  ~RpcScope();
  RpcScope(const RpcScope&) = delete;
  RpcScope& operator=(const RpcScope&) = delete;

  // Records and logs the outcome; returns it as a grpc::Status.
  grpc::Status Finish(const Status& status);
  double elapsed_ms() const;
  const char* rpc() const { return rpc_; }

 private:
  const char* rpc_;
  RequestMetrics* metrics_;
  std::chrono::steady_clock::time_point t0_;
};

template <typename Handler>
grpc::Status ServeRpc(const char* rpc, RequestMetrics* metrics, Handler&& handler) {
  RpcScope scope(rpc, metrics);
  try {
    return scope.Finish(handler(scope));
  } catch (const std::exception& e) {
    return scope.Finish(Internal(std::string(rpc) + ": " + e.what()));
  } catch (...) {
    return scope.Finish(Internal(std::string(rpc) + ": an unknown exception"));
  }
}

// Why a call should stop now, if it should: DEADLINE_EXCEEDED once the
// client's deadline has passed, CANCELLED when it cancelled; OK otherwise.
// `where` ends the message ("before cluster 3 was classified").
Status CallStopReason(const grpc::ServerContext* context, const std::string& where = "");
// The client's deadline (time_point::max() when none, or without a context).
std::chrono::system_clock::time_point CallDeadline(const grpc::ServerContext* context);

}  // namespace vantage::server
