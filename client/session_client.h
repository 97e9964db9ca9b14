#pragma once
// A small C++ client of vantage.v1.SessionService (the API in
// proto/vantage/v1/session.proto). Like RecognitionClient it talks to a server
// only through the gRPC API; it needs neither core/ nor PCL.
//
//   auto s = vantage::client::SessionClient::Connect("127.0.0.1:50052");
//   s->WaitForServing(std::chrono::minutes(5));
//   v1::CreateSessionResponse created;
//   s->CreateSession(MakeActiveSessionRequest("handlebottle", 6, v1::VIEW_POLICY_NON_MYOPIC, 1), &created,
//                    std::chrono::seconds(120));
//   loop: s->ObserveDepthMm(created.session_id(), depth_mm, intrinsics, X_WC, &observed);
//         s->NextBestView(created.session_id(), &next);   // MOVE: put the camera at next.x_wc()
//
// Every call returns the grpc::Status of the RPC (the server's message names
// the offending field) and takes a per-call timeout; 0 = no deadline.

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "client/recognition_client.h"
#include "vantage/v1/session.grpc.pb.h"

namespace vantage::client {

class SessionClient {
 public:
  // Insecure channel (loopback or a trusted network); does not block.
  static std::unique_ptr<SessionClient> Connect(const std::string& address, const ClientOptions& options = {});
  explicit SessionClient(std::shared_ptr<grpc::Channel> channel);

  // Health of vantage.v1.SessionService, as RecognitionClient's.
  grpc::Status WaitForServing(Timeout timeout);
  grpc::Status IsServing(bool* serving, Timeout timeout = Timeout(2000));

  grpc::Status CreateSession(const v1::CreateSessionRequest& request, v1::CreateSessionResponse* response,
                             Timeout timeout = Timeout(0));
  grpc::Status Observe(const v1::ObserveRequest& request, v1::ObserveResponse* response, Timeout timeout = Timeout(0));
  // A 16-bit depth image in millimetres (0 = no return), row-major,
  // intrinsics.width_px x intrinsics.height_px values, seen from X_WC.
  grpc::Status ObserveDepthMm(const std::string& session_id, const std::vector<std::uint16_t>& depth_mm,
                              const v1::CameraIntrinsics& intrinsics, const v1::Pose& X_WC,
                              v1::ObserveResponse* response, Timeout timeout = Timeout(0));
  grpc::Status NextBestView(const std::string& session_id, v1::NextBestViewResponse* response,
                            Timeout timeout = Timeout(0));
  // INTERACTIVE sessions: the push to execute next.
  grpc::Status NextBestPush(const std::string& session_id, v1::NextBestPushResponse* response,
                            Timeout timeout = Timeout(0));
  // object_id 0 = every object.
  grpc::Status GetBelief(const std::string& session_id, v1::GetBeliefResponse* response, int object_id = 0,
                         Timeout timeout = Timeout(0));
  grpc::Status CloseSession(const std::string& session_id, Timeout timeout = Timeout(0));
  grpc::Status ListSessions(v1::ListSessionsResponse* response, Timeout timeout = Timeout(0));

  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::SessionService::Stub> stub_;
};

// An ACTIVE session request with one class of interest and `yaw_bins` evenly
// spaced yaw hypotheses (costs: the defaults).
v1::CreateSessionRequest MakeActiveSessionRequest(const std::string& model, std::uint32_t yaw_bins,
                                                  v1::ViewPolicy policy, std::uint64_t seed);
// "static", "random", "greedy-mi", "non-myopic" → the enum; false for another name.
bool ParseViewPolicy(const std::string& name, v1::ViewPolicy* policy);
const char* ViewPolicyName(v1::ViewPolicy policy);  // the names above

}  // namespace vantage::client
