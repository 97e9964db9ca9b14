#include "client/session_client.h"

namespace vantage::client {
namespace {

constexpr const char* kServiceName = "vantage.v1.SessionService";

void SetDeadline(grpc::ClientContext* context, Timeout timeout) {
  if (timeout.count() > 0) context->set_deadline(std::chrono::system_clock::now() + timeout);
}

}  // namespace

std::unique_ptr<SessionClient> SessionClient::Connect(const std::string& address, const ClientOptions& options) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_receive_message_mb << 20);
  args.SetMaxSendMessageSize(-1);  // the server enforces its own limit
  return std::make_unique<SessionClient>(grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

SessionClient::SessionClient(std::shared_ptr<grpc::Channel> channel)
    : channel_(std::move(channel)), stub_(v1::SessionService::NewStub(channel_)) {}

grpc::Status SessionClient::WaitForServing(Timeout timeout) {
  return WaitForServiceServing(channel_, kServiceName, timeout);
}

grpc::Status SessionClient::IsServing(bool* serving, Timeout timeout) {
  return CheckServing(channel_, kServiceName, serving, timeout);
}

grpc::Status SessionClient::CreateSession(const v1::CreateSessionRequest& request, v1::CreateSessionResponse* response,
                                          Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  return stub_->CreateSession(&context, request, response);
}

grpc::Status SessionClient::Observe(const v1::ObserveRequest& request, v1::ObserveResponse* response, Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  return stub_->Observe(&context, request, response);
}

grpc::Status SessionClient::ObserveDepthMm(const std::string& session_id, const std::vector<std::uint16_t>& depth_mm,
                                           const v1::CameraIntrinsics& intrinsics, const v1::Pose& X_WC,
                                           v1::ObserveResponse* response, Timeout timeout) {
  v1::ObserveRequest request;
  request.set_session_id(session_id);
  *request.mutable_depth_image() = MakeDepthImageMm(depth_mm, intrinsics);
  *request.mutable_depth_image()->mutable_x_wc() = X_WC;
  return Observe(request, response, timeout);
}

grpc::Status SessionClient::NextBestView(const std::string& session_id, v1::NextBestViewResponse* response,
                                         Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  v1::NextBestViewRequest request;
  request.set_session_id(session_id);
  return stub_->NextBestView(&context, request, response);
}

grpc::Status SessionClient::NextBestPush(const std::string& session_id, v1::NextBestPushResponse* response,
                                         Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  v1::NextBestPushRequest request;
  request.set_session_id(session_id);
  return stub_->NextBestPush(&context, request, response);
}

grpc::Status SessionClient::GetBelief(const std::string& session_id, v1::GetBeliefResponse* response, int object_id,
                                      Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  v1::GetBeliefRequest request;
  request.set_session_id(session_id);
  request.set_object_id(object_id);
  return stub_->GetBelief(&context, request, response);
}

grpc::Status SessionClient::CloseSession(const std::string& session_id, Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  v1::CloseSessionRequest request;
  request.set_session_id(session_id);
  v1::CloseSessionResponse response;
  return stub_->CloseSession(&context, request, &response);
}

grpc::Status SessionClient::ListSessions(v1::ListSessionsResponse* response, Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  return stub_->ListSessions(&context, v1::ListSessionsRequest(), response);
}

v1::CreateSessionRequest MakeActiveSessionRequest(const std::string& model, std::uint32_t yaw_bins,
                                                  v1::ViewPolicy policy, std::uint64_t seed) {
  v1::CreateSessionRequest r;
  r.set_mode(v1::SESSION_MODE_ACTIVE);
  v1::ClassOfInterest* c = r.add_classes_of_interest();
  c->set_model(model);
  c->set_yaw_bins(yaw_bins);
  r.set_policy(policy);
  r.set_seed(seed);
  return r;
}

bool ParseViewPolicy(const std::string& name, v1::ViewPolicy* policy) {
  for (v1::ViewPolicy p :
       {v1::VIEW_POLICY_STATIC, v1::VIEW_POLICY_RANDOM, v1::VIEW_POLICY_GREEDY_MI, v1::VIEW_POLICY_NON_MYOPIC})
    if (name == ViewPolicyName(p)) {
      *policy = p;
      return true;
    }
  return false;
}

const char* ViewPolicyName(v1::ViewPolicy policy) {
  switch (policy) {
    case v1::VIEW_POLICY_STATIC:
      return "static";
    case v1::VIEW_POLICY_RANDOM:
      return "random";
    case v1::VIEW_POLICY_GREEDY_MI:
      return "greedy-mi";
    case v1::VIEW_POLICY_NON_MYOPIC:
      return "non-myopic";
    default:
      return "unspecified";
  }
}

}  // namespace vantage::client
