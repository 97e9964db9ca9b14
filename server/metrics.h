#pragma once
#include "proto/grpc_code_name.h"
// Prometheus metrics of the recognition server (prometheus-cpp), served over
// HTTP at /metrics by an Exposer when a metrics address is given:
//   vantage_recognition_requests_total{rpc, code}            counter
//   vantage_recognition_request_duration_seconds{rpc}        histogram (all codes)
//   vantage_recognition_stage_duration_seconds{stage}        histogram (successful Recognize calls)
//     stage = segmentation | features | vp_tree | grouping | icp | verification
//   vantage_recognition_requests_in_flight                   gauge
//   vantage_recognition_database_load_seconds                gauge (0 until loaded)
//   vantage_recognition_database_ready                       gauge (0 loading, 1 serving)
//   vantage_recognition_database_templates                   gauge

#include <grpcpp/support/status_code_enum.h>

#include <memory>
#include <string>
#include <vector>

#include "core/common/status.h"

namespace prometheus {
class Registry;
class Exposer;
class Gauge;
}  // namespace prometheus

namespace vantage {
struct StageTimes;
}

namespace vantage::server {

class Metrics {
 public:
  Metrics();
  ~Metrics();
  // Starts the HTTP endpoint on HOST:PORT (port 0: the OS picks one).
  // INVALID_ARGUMENT when it cannot listen there.
  Status Serve(const std::string& listen);
  int port() const;  // the port served on, 0 when not serving

  void RecordRequest(const std::string& rpc, grpc::StatusCode code, double seconds);
  void RecordStages(const StageTimes& times_ms);
  void SetDatabase(bool ready, double load_seconds, int templates);
  void AddInFlight(int delta);  // +1 when a call starts, -1 when it ends

 private:
  struct Families;
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<Families> f_;
  prometheus::Gauge* in_flight_ = nullptr;
  std::unique_ptr<prometheus::Exposer> exposer_;
};


}  // namespace vantage::server
