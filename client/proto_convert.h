#pragma once
// Small helpers the CLI commands share: proto ↔ core conversions of poses
// and depth images, gRPC failures as CLI exits, connecting to both servers,
// angle and number formatting.

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <string>
#include <vector>

#include "client/recognition_client.h"
#include "client/session_client.h"
#include "core/geometry/pose.h"
#include "core/render/depth_image.h"
#include "vantage/v1/common.pb.h"

namespace vantage::cli {

// Prints "vantage: <what>: <status>" and throws CLI::RuntimeError(1).
[[noreturn]] void FailGrpc(const std::string& what, const grpc::Status& st);

client::Timeout Ms(double seconds);  // seconds (< 0 → 0) as a call timeout

// Channels to a recognition and a session server; with wait_s > 0, first
// waits (printing a line) until both report SERVING, else exits via FailGrpc.
struct ServerClients {
  std::unique_ptr<client::RecognitionClient> recognition;
  std::unique_ptr<client::SessionClient> sessions;
};
ServerClients ConnectServers(const std::string& recognition, const std::string& session, double wait_s);

Vec3 FromProto(const v1::Vector3& v);
Pose3 FromProto(const v1::Pose& p);
// X_WB as a proto pose with parent "world" and child `child_frame`.
v1::Pose ToProto(const Pose3& X_WB, const std::string& child_frame);

// Depth in metres → millimetres (0 stays 0 = no return; clamped to 65535).
std::vector<std::uint16_t> DepthMm(const DepthImage& d);

double WrapAngle(double a_rad);        // into [-π, π)
double Yaw(const Pose3& X_WO);         // rotation about world +z of the object's +x axis, rad
std::string Fixed(double v, int digits = 2);  // "%.*f"

}  // namespace vantage::cli
