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

}  // namespace

struct Metrics::Families {
  prometheus::Family<prometheus::Counter>* requests;
  prometheus::Family<prometheus::Histogram>* latency;
  prometheus::Family<prometheus::Histogram>* stages;
  prometheus::Gauge* load_seconds;
  prometheus::Gauge* ready;
  prometheus::Gauge* templates;
  prometheus::Histogram* stage[6];
};

Metrics::Metrics() : registry_(std::make_shared<prometheus::Registry>()), f_(std::make_unique<Families>()) {
  using namespace prometheus;
  f_->requests = &BuildCounter()
                      .Name("vantage_recognition_requests_total")
                      .Help("RecognitionService calls by RPC and gRPC status code")
                      .Register(*registry_);
  f_->latency = &BuildHistogram()
                     .Name("vantage_recognition_request_duration_seconds")
                     .Help("Time in the server per RecognitionService call, seconds")
                     .Register(*registry_);
  f_->stages = &BuildHistogram()
                    .Name("vantage_recognition_stage_duration_seconds")
                    .Help("Time per recognition pipeline stage of successful Recognize calls, seconds")
                    .Register(*registry_);
  const char* names[6] = {"segmentation", "features", "vp_tree", "grouping", "icp", "verification"};
  for (int i = 0; i < 6; ++i) f_->stage[i] = &f_->stages->Add({{"stage", names[i]}}, kLatencyBuckets);
  in_flight_ = &BuildGauge()
                    .Name("vantage_recognition_requests_in_flight")
                    .Help("RecognitionService calls being handled")
                    .Register(*registry_)
                    .Add({});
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

Status Metrics::Serve(const std::string& listen) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(listen, 1);
  } catch (const std::exception& e) {
    return InvalidArgument("--metrics-listen: cannot serve metrics on '" + listen + "': " + e.what());
  }
  exposer_->RegisterCollectable(registry_);
  return Status::Ok();
}

int Metrics::port() const {
  if (!exposer_) return 0;
  const auto ports = exposer_->GetListeningPorts();
  return ports.empty() ? 0 : ports.front();
}

void Metrics::RecordRequest(const std::string& rpc, grpc::StatusCode code, double seconds) {
  f_->requests->Add({{"rpc", rpc}, {"code", GrpcCodeName(code)}}).Increment();
  f_->latency->Add({{"rpc", rpc}}, kLatencyBuckets).Observe(seconds);
}

void Metrics::RecordStages(const StageTimes& t) {
  const double ms[6] = {t.segmentation_ms, t.features_ms, t.vp_tree_ms, t.grouping_ms, t.icp_ms, t.verification_ms};
  for (int i = 0; i < 6; ++i) f_->stage[i]->Observe(ms[i] / 1000.0);
}

void Metrics::AddInFlight(int delta) { in_flight_->Increment(delta); }

void Metrics::SetDatabase(bool ready, double load_seconds, int templates) {
  f_->ready->Set(ready ? 1 : 0);
  f_->load_seconds->Set(load_seconds);
  f_->templates->Set(templates);
}


}  // namespace vantage::server
