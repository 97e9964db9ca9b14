#include "client/recognition_client.h"

#include "proto/grpc_code_name.h"

#include <algorithm>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"

namespace vantage::client {
namespace {

constexpr const char* kServiceName = "vantage.v1.RecognitionService";

void SetDeadline(grpc::ClientContext* context, Timeout timeout) {
  if (timeout.count() > 0) context->set_deadline(std::chrono::system_clock::now() + timeout);
}

}  // namespace

std::unique_ptr<RecognitionClient> RecognitionClient::Connect(const std::string& address,
                                                              const ClientOptions& options) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_receive_message_mb << 20);
  args.SetMaxSendMessageSize(-1);  // the server enforces its own limit
  return std::make_unique<RecognitionClient>(
      grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

RecognitionClient::RecognitionClient(std::shared_ptr<grpc::Channel> channel)
    : channel_(std::move(channel)), stub_(v1::RecognitionService::NewStub(channel_)) {}

grpc::Status CheckServing(const std::shared_ptr<grpc::Channel>& channel, const std::string& service, bool* serving,
                          Timeout timeout) {
  auto health = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status st = health->Check(&context, request, &response);
  *serving = st.ok() && response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  if (st.ok() && !*serving)
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        std::string("health: ") + grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status()));
  return st;
}

grpc::Status WaitForServiceServing(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                                   Timeout timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  grpc::Status last;
  for (;;) {
    bool serving = false;
    const auto left = std::chrono::duration_cast<Timeout>(end - std::chrono::steady_clock::now());
    last = CheckServing(channel, service, &serving, std::clamp(left, Timeout(1), Timeout(2000)));
    if (serving) return grpc::Status::OK;
    if (std::chrono::steady_clock::now() >= end)
      return grpc::Status(grpc::StatusCode::DEADLINE_EXCEEDED,
                          "the server did not report SERVING within " + std::to_string(timeout.count()) +
                              " ms (last: " + ToString(last) + ")");
    std::this_thread::sleep_for(std::min(Timeout(100), left));
  }
}

grpc::Status RecognitionClient::IsServing(bool* serving, Timeout timeout) {
  return CheckServing(channel_, kServiceName, serving, timeout);
}

grpc::Status RecognitionClient::WaitForServing(Timeout timeout) {
  return WaitForServiceServing(channel_, kServiceName, timeout);
}

grpc::Status RecognitionClient::Recognize(const v1::RecognizeRequest& request, v1::RecognizeResponse* response,
                                          Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  return stub_->Recognize(&context, request, response);
}

grpc::Status RecognitionClient::RecognizeDepthMm(const std::vector<std::uint16_t>& depth_mm,
                                                 const v1::CameraIntrinsics& intrinsics, const v1::Pose* X_WC,
                                                 v1::RecognizeResponse* response, Timeout timeout) {
  v1::RecognizeRequest request;
  *request.mutable_depth_image() = MakeDepthImageMm(depth_mm, intrinsics);
  if (X_WC) *request.mutable_depth_image()->mutable_x_wc() = *X_WC;
  return Recognize(request, response, timeout);
}

grpc::Status RecognitionClient::Classify(const v1::ClassifyRequest& request, v1::ClassifyResponse* response,
                                         Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  return stub_->Classify(&context, request, response);
}

grpc::Status RecognitionClient::ListModels(v1::ListModelsResponse* response, Timeout timeout) {
  grpc::ClientContext context;
  SetDeadline(&context, timeout);
  return stub_->ListModels(&context, v1::ListModelsRequest(), response);
}

v1::CameraIntrinsics MakeIntrinsics(std::uint32_t width_px, std::uint32_t height_px, double fx_px, double fy_px,
                                    double cx_px, double cy_px) {
  v1::CameraIntrinsics c;
  c.set_width_px(width_px);
  c.set_height_px(height_px);
  c.set_fx_px(fx_px);
  c.set_fy_px(fy_px);
  c.set_cx_px(cx_px);
  c.set_cy_px(cy_px);
  return c;
}

v1::Pose MakeCameraPose(const double p[3], const double q[4], const std::string& world) {
  v1::Pose pose;
  pose.set_parent_frame(world);
  pose.set_child_frame("camera");
  pose.mutable_translation_m()->set_x(p[0]);
  pose.mutable_translation_m()->set_y(p[1]);
  pose.mutable_translation_m()->set_z(p[2]);
  pose.mutable_rotation()->set_w(q[0]);
  pose.mutable_rotation()->set_x(q[1]);
  pose.mutable_rotation()->set_y(q[2]);
  pose.mutable_rotation()->set_z(q[3]);
  return pose;
}

v1::DepthImage MakeDepthImageMm(const std::vector<std::uint16_t>& depth_mm, const v1::CameraIntrinsics& intrinsics) {
  v1::DepthImage d;
  *d.mutable_intrinsics() = intrinsics;
  // Little-endian on the wire, as on every platform Vantage builds for.
  d.set_depth_mm_u16(std::string(reinterpret_cast<const char*>(depth_mm.data()), depth_mm.size() * 2));
  return d;
}

v1::PointCloud MakePointCloud(const std::vector<float>& xyz_m, std::uint32_t width, std::uint32_t height,
                              const std::string& frame) {
  v1::PointCloud c;
  c.set_frame(frame);
  c.set_width(width);
  c.set_height(height);
  c.set_xyz_f32(std::string(reinterpret_cast<const char*>(xyz_m.data()), xyz_m.size() * sizeof(float)));
  return c;
}

const char* StatusCodeName(grpc::StatusCode code) { return GrpcCodeName(code); }

std::string ToString(const grpc::Status& status) {
  if (status.ok()) return "OK";
  return std::string(StatusCodeName(status.error_code())) + ": " + status.error_message();
}

}  // namespace vantage::client
