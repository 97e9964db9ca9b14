#include "client/proto_convert.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace vantage::cli {

void FailGrpc(const std::string& what, const grpc::Status& st) {
  std::fprintf(stderr, "vantage: %s: %s\n", what.c_str(), client::ToString(st).c_str());
  throw CLI::RuntimeError(1);
}

client::Timeout Ms(double seconds) {
  return client::Timeout(static_cast<long>(std::max(0.0, seconds) * 1000.0));
}

ServerClients ConnectServers(const std::string& recognition, const std::string& session, double wait_s) {
  ServerClients c{client::RecognitionClient::Connect(recognition), client::SessionClient::Connect(session)};
  if (wait_s > 0) {
    std::printf("waiting up to %.0f s for %s and %s to report SERVING...\n", wait_s, recognition.c_str(), session.c_str());
    std::fflush(stdout);
    if (auto st = c.recognition->WaitForServing(Ms(wait_s)); !st.ok()) FailGrpc(recognition, st);
    if (auto st = c.sessions->WaitForServing(Ms(wait_s)); !st.ok()) FailGrpc(session, st);
  }
  return c;
}

Vec3 FromProto(const v1::Vector3& v) { return {v.x(), v.y(), v.z()}; }

Pose3 FromProto(const v1::Pose& p) {
  const auto& q = p.rotation();
  return MakePose(QuatFromWxyz({q.w(), q.x(), q.y(), q.z()}), FromProto(p.translation_m()));
}

v1::Pose ToProto(const Pose3& X_WB, const std::string& child_frame) {
  const auto q = WxyzFromQuat(Quat(X_WB.linear()));
  const double p[3] = {X_WB.translation().x(), X_WB.translation().y(), X_WB.translation().z()};
  const double qa[4] = {q[0], q[1], q[2], q[3]};
  v1::Pose pose = client::MakeCameraPose(p, qa);
  pose.set_child_frame(child_frame);
  return pose;
}

std::vector<std::uint16_t> DepthMm(const DepthImage& d) {
  std::vector<std::uint16_t> mm(d.depth_m.size());
  for (size_t i = 0; i < mm.size(); ++i)
    mm[i] = static_cast<std::uint16_t>(std::lround(std::clamp(d.depth_m[i] * 1000.0, 0.0, 65535.0)));
  return mm;
}

double WrapAngle(double a_rad) {
  constexpr double kPi = std::numbers::pi;
  a_rad = std::fmod(a_rad + kPi, 2 * kPi);
  return a_rad < 0 ? a_rad + kPi : a_rad - kPi;
}

double Yaw(const Pose3& X_WO) { return std::atan2(X_WO.linear()(1, 0), X_WO.linear()(0, 0)); }

std::string Fixed(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace vantage::cli
