#include "server/metrics.h"

#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/family.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <exception>

#include "core/recognition/recognizer.h"

namespace vantage::server {
namespace {

// Seconds: 1 ms .. ~30 s, roughly x2.5 per bucket.
const prometheus::Histogram::BucketBoundaries kLatencyBuckets = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
                                                                 0.25,  0.5,    1.0,   2.5,  5.0,   10.0, 30.0};
// Seconds: 10 µs .. ~60 s, for the session server, whose NextBestView and
// GetBelief take microseconds and whose CreateSession may solve a POMDP.
const prometheus::Histogram::BucketBoundaries kSessionLatencyBuckets = {
    0.00001, 0.000025, 0.00005, 0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
    0.05,    0.1,      0.25,    0.5,    1.0,     2.5,    5.0,   10.0,   30.0,  60.0};

}  // namespace

struct RequestMetrics::Families {
  prometheus::Family<prometheus::Counter>* requests;
  prometheus::Family<prometheus::Histogram>* latency;
  prometheus::Gauge* in_flight;
  prometheus::Histogram::BucketBoundaries buckets;
};

struct Metrics::Families {
  prometheus::Family<prometheus::Histogram>* stages;
  prometheus::Gauge* load_seconds;
  prometheus::Gauge* ready;
  prometheus::Gauge* templates;
  prometheus::Histogram* stage[6];
};

MetricsEndpoint::MetricsEndpoint() : registry_(std::make_shared<prometheus::Registry>()) {}
MetricsEndpoint::~MetricsEndpoint() = default;

Status MetricsEndpoint::Serve(const std::string& listen) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(listen, 1);
  } catch (const std::exception& e) {
    return InvalidArgument("--metrics-listen: cannot serve metrics on '" + listen + "': " + e.what());
  }
  exposer_->RegisterCollectable(registry_);
  return Status::Ok();
}

int MetricsEndpoint::port() const {
  if (!exposer_) return 0;
  const auto ports = exposer_->GetListeningPorts();
  return ports.empty() ? 0 : ports.front();
}

RequestMetrics::RequestMetrics(const Names& names, std::vector<double> latency_buckets_s)
    : f_(std::make_unique<Families>()) {
  const std::string& service = names.service;
  using namespace prometheus;
  f_->buckets = std::move(latency_buckets_s);
  f_->requests = &BuildCounter()
                      .Name(names.requests_total)
                      .Help(service + " calls by RPC and gRPC status code")
                      .Register(*registry_);
  f_->latency = &BuildHistogram()
                     .Name(names.duration_seconds)
                     .Help("Time in the server per " + service + " call, seconds")
                     .Register(*registry_);
  f_->in_flight = &BuildGauge()
                       .Name(names.in_flight)
                       .Help(service + " calls being handled")
                       .Register(*registry_)
                       .Add({});
}

RequestMetrics::~RequestMetrics() = default;

void RequestMetrics::RecordRequest(const std::string& rpc, grpc::StatusCode code, double seconds) {
  f_->requests->Add({{"rpc", rpc}, {"code", GrpcCodeName(code)}}).Increment();
  f_->latency->Add({{"rpc", rpc}}, f_->buckets).Observe(seconds);
}

void RequestMetrics::AddInFlight(int delta) { f_->in_flight->Increment(delta); }

Metrics::Metrics()
    : RequestMetrics({"vantage_recognition_requests_total", "vantage_recognition_request_duration_seconds",
                      "vantage_recognition_requests_in_flight", "RecognitionService"},
                     kLatencyBuckets),
      f_(std::make_unique<Families>()) {
  using namespace prometheus;
  f_->stages = &BuildHistogram()
                    .Name("vantage_recognition_stage_duration_seconds")
                    .Help("Time per recognition pipeline stage of successful Recognize calls, seconds")
                    .Register(*registry_);
  const char* names[6] = {"segmentation", "features", "vp_tree", "grouping", "icp", "verification"};
  for (int i = 0; i < 6; ++i) f_->stage[i] = &f_->stages->Add({{"stage", names[i]}}, kLatencyBuckets);
  f_->load_seconds = &BuildGauge()
                          .Name("vantage_recognition_database_load_seconds")
                          .Help("Wall time it took to load or train the recognition database, seconds (0 until loaded)")
                          .Register(*registry_)
                          .Add({});
  f_->ready = &BuildGauge()
                   .Name("vantage_recognition_database_ready")
                   .Help("1 when the recognition database is loaded and the server is SERVING, else 0")
                   .Register(*registry_)
                   .Add({});
  f_->templates = &BuildGauge()
                       .Name("vantage_recognition_database_templates")
                       .Help("Templates in the loaded recognition database")
                       .Register(*registry_)
                       .Add({});
}

Metrics::~Metrics() = default;

void Metrics::RecordStages(const StageTimes& t) {
  const double ms[6] = {t.segmentation_ms, t.features_ms, t.vp_tree_ms, t.grouping_ms, t.icp_ms, t.verification_ms};
  for (int i = 0; i < 6; ++i) f_->stage[i]->Observe(ms[i] / 1000.0);
}

void Metrics::SetDatabase(bool ready, double load_seconds, int templates) {
  f_->ready->Set(ready ? 1 : 0);
  f_->load_seconds->Set(load_seconds);
  f_->templates->Set(templates);
}

struct SessionMetrics::Families {
  prometheus::Family<prometheus::Counter>* ended;
  prometheus::Family<prometheus::Counter>* policies;
  prometheus::Gauge* sessions;
  prometheus::Gauge* ready;
  prometheus::Gauge* load_seconds;
};

SessionMetrics::SessionMetrics()
    : RequestMetrics({"vantage_session_requests_total", "vantage_session_request_duration_seconds",
                      "vantage_session_requests_in_flight", "SessionService"},
                     kSessionLatencyBuckets),
      f_(std::make_unique<Families>()) {
  using namespace prometheus;
  f_->ended = &BuildCounter()
                   .Name("vantage_session_sessions_ended_total")
                   .Help("Sessions ended, by reason: closed by the client or expired after the idle timeout")
                   .Register(*registry_);
  f_->policies = &BuildCounter()
                      .Name("vantage_session_policies_total")
                      .Help("NON_MYOPIC policies given to new sessions, by source: solved, memory or file")
                      .Register(*registry_);
  f_->sessions = &BuildGauge()
                      .Name("vantage_session_sessions")
                      .Help("Open sessions")
                      .Register(*registry_)
                      .Add({});
  f_->ready = &BuildGauge()
                   .Name("vantage_session_model_ready")
                   .Help("1 when the database and the observation model are ready and the server is SERVING, else 0")
                   .Register(*registry_)
                   .Add({});
  f_->load_seconds = &BuildGauge()
                          .Name("vantage_session_model_load_seconds")
                          .Help("Wall time to load the database and load or build the observation model, seconds")
                          .Register(*registry_)
                          .Add({});
  for (const char* reason : {"closed", "expired"}) f_->ended->Add({{"reason", reason}});
}

SessionMetrics::~SessionMetrics() = default;

void SessionMetrics::SetSessions(int open) { f_->sessions->Set(open); }
void SessionMetrics::SessionEnded(const std::string& reason) { f_->ended->Add({{"reason", reason}}).Increment(); }
void SessionMetrics::PolicyProvided(const std::string& source) { f_->policies->Add({{"source", source}}).Increment(); }
void SessionMetrics::SetModel(bool ready, double load_seconds) {
  f_->ready->Set(ready ? 1 : 0);
  f_->load_seconds->Set(load_seconds);
}

}  // namespace vantage::server
