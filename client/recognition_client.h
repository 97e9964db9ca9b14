#pragma once
// A small C++ client of vantage.v1.RecognitionService (the API in
// proto/vantage/v1/recognition.proto). It talks to a server only through the
// gRPC API; it needs neither core/ nor PCL.
//
//   auto client = vantage::client::RecognitionClient::Connect("127.0.0.1:50051");
//   if (auto st = client->WaitForServing(std::chrono::seconds(120)); !st.ok()) ...
//   vantage::v1::RecognizeResponse r;
//   auto st = client->RecognizeDepthMm(depth_mm, MakeIntrinsics(640, 480, 525, 525, 319.5, 239.5), nullptr, &r);
//
// Every call returns the grpc::Status of the RPC (the server's message names
// the offending field) and takes a per-call timeout; 0 = no deadline.

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vantage/v1/recognition.grpc.pb.h"

namespace vantage::client {

using Timeout = std::chrono::milliseconds;

struct ClientOptions {
  int max_receive_message_mb = 64;  // largest response accepted
};

class RecognitionClient {
 public:
  // Insecure channel (loopback or a trusted network). Does not block; a
  // server that is not there shows up as UNAVAILABLE on the first call.
  static std::unique_ptr<RecognitionClient> Connect(const std::string& address, const ClientOptions& options = {});
  explicit RecognitionClient(std::shared_ptr<grpc::Channel> channel);

  // Polls the standard health service until vantage.v1.RecognitionService is
  // SERVING. DEADLINE_EXCEEDED after `timeout`, with the last state seen
  // (e.g. NOT_SERVING while the server trains its database, or UNAVAILABLE
  // when nothing listens).
  grpc::Status WaitForServing(Timeout timeout);
  // One health check: true when SERVING.
  grpc::Status IsServing(bool* serving, Timeout timeout = Timeout(2000));

  grpc::Status Recognize(const v1::RecognizeRequest& request, v1::RecognizeResponse* response,
                         Timeout timeout = Timeout(0));
  // A 16-bit depth image in millimetres (0 = no return), row-major,
  // intrinsics.width_px x intrinsics.height_px values; X_WC optional.
  grpc::Status RecognizeDepthMm(const std::vector<std::uint16_t>& depth_mm, const v1::CameraIntrinsics& intrinsics,
                                const v1::Pose* X_WC, v1::RecognizeResponse* response, Timeout timeout = Timeout(0));
  grpc::Status Classify(const v1::ClassifyRequest& request, v1::ClassifyResponse* response,
                        Timeout timeout = Timeout(0));
  grpc::Status ListModels(v1::ListModelsResponse* response, Timeout timeout = Timeout(0));

  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::RecognitionService::Stub> stub_;
};

// The standard health service (grpc.health.v1) of any Vantage server: one
// check of `service` (true when SERVING; UNAVAILABLE with the state
// otherwise), and polling until it is SERVING (DEADLINE_EXCEEDED after
// `timeout`, with the last state seen).
grpc::Status CheckServing(const std::shared_ptr<grpc::Channel>& channel, const std::string& service, bool* serving,
                          Timeout timeout = Timeout(2000));
grpc::Status WaitForServiceServing(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                                   Timeout timeout);

// Builders for request fields.
v1::CameraIntrinsics MakeIntrinsics(std::uint32_t width_px, std::uint32_t height_px, double fx_px, double fy_px,
                                    double cx_px, double cy_px);
// X_WC from a translation (metres) and a unit quaternion (w, x, y, z).
v1::Pose MakeCameraPose(const double p_WC_m[3], const double q_WC_wxyz[4], const std::string& world = "world");
v1::DepthImage MakeDepthImageMm(const std::vector<std::uint16_t>& depth_mm, const v1::CameraIntrinsics& intrinsics);
// Packed xyz triples, metres; width x height = points for an organised cloud, height 1 otherwise.
v1::PointCloud MakePointCloud(const std::vector<float>& xyz_m, std::uint32_t width, std::uint32_t height,
                              const std::string& frame = "camera");

// "OK", "INVALID_ARGUMENT", ...
const char* StatusCodeName(grpc::StatusCode code);
// "INVALID_ARGUMENT: depth_image.intrinsics.fx_px must be > 0 (got 0)"
std::string ToString(const grpc::Status& status);

}  // namespace vantage::client
