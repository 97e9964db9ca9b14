#pragma once
#include "proto/grpc_code_name.h"
// Prometheus metrics of the servers (prometheus-cpp), served over HTTP at
// /metrics by an Exposer when a metrics address is given.
//
// Metrics: the recognition server (names used by deploy/grafana; keep them):
//   vantage_recognition_requests_total{rpc, code}            counter
//   vantage_recognition_request_duration_seconds{rpc}        histogram (all codes)
//   vantage_recognition_stage_duration_seconds{stage}        histogram (successful Recognize calls)
//     stage = segmentation | features | vp_tree | grouping | icp | verification
//   vantage_recognition_requests_in_flight                   gauge
//   vantage_recognition_database_load_seconds                gauge (0 until loaded)
//   vantage_recognition_database_ready                       gauge (0 loading, 1 serving)
//   vantage_recognition_database_templates                   gauge
//
// SessionMetrics: the session server:
//   vantage_session_requests_total{rpc, code}                counter
//   vantage_session_request_duration_seconds{rpc}            histogram (all codes; buckets from 10 µs,
//                                                            fine enough for NextBestView's 1 ms budget)
//   vantage_session_requests_in_flight                       gauge
//   vantage_session_sessions                                 gauge (open sessions)
//   vantage_session_sessions_ended_total{reason}             counter, reason = closed | expired
//   vantage_session_policies_total{source}                   counter of NON_MYOPIC policies handed to
//                                                            sessions, source = solved | memory | file
//   vantage_session_model_ready                              gauge (0 loading, 1 serving)
//   vantage_session_model_load_seconds                       gauge (database + observation model; 0 until ready)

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

// A registry and its HTTP endpoint; the metric sets below derive from it.
class MetricsEndpoint {
 public:
  MetricsEndpoint();
  virtual ~MetricsEndpoint();
  // Starts the HTTP endpoint on HOST:PORT (port 0: the OS picks one).
  // INVALID_ARGUMENT when it cannot listen there.
  Status Serve(const std::string& listen);
  int port() const;  // the port served on, 0 when not serving

 protected:
  std::shared_ptr<prometheus::Registry> registry_;

 private:
  std::unique_ptr<prometheus::Exposer> exposer_;
};

// What every server counts of its calls (RpcScope records them): calls by
// RPC and code, their durations, and the calls in flight.
class RequestMetrics : public MetricsEndpoint {
 public:
  ~RequestMetrics() override;
  void RecordRequest(const std::string& rpc, grpc::StatusCode code, double seconds);
  void AddInFlight(int delta);  // +1 when a call starts, -1 when it ends

 protected:
  struct Names {
    std::string requests_total;     // counter {rpc, code}
    std::string duration_seconds;   // histogram {rpc}
    std::string in_flight;          // gauge
    std::string service;            // "RecognitionService", for the help texts
  };
  RequestMetrics(const Names& names, std::vector<double> latency_buckets_s);

 private:
  struct Families;
  std::unique_ptr<Families> f_;
};

class Metrics : public RequestMetrics {
 public:
  Metrics();
  ~Metrics() override;

  void RecordStages(const StageTimes& times_ms);
  void SetDatabase(bool ready, double load_seconds, int templates);

 private:
  struct Families;
  std::unique_ptr<Families> f_;
};

class SessionMetrics : public RequestMetrics {
 public:
  SessionMetrics();
  ~SessionMetrics() override;

  void SetSessions(int open);
  void SessionEnded(const std::string& reason);  // "closed" or "expired"
  void PolicyProvided(const std::string& source);  // "solved", "memory" or "file"
  void SetModel(bool ready, double load_seconds);

 private:
  struct Families;
  std::unique_ptr<Families> f_;
};

}  // namespace vantage::server
