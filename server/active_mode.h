#pragma once
// ACTIVE sessions (dissertation ch. 5, Algorithm 1): the request's classes of
// interest, costs and view policy become a HypothesisSet, a shared planning
// model (planning_cache.h) and a ViewPolicy; Observe runs core's scene
// observation (segmentation, occlusion states, the detector as a sensor) and
// ActiveSession's Bayes updates; NextBestView asks the policy. Only proto ⇄
// core translation lives here.
#include <memory>

#include "core/active/active_session.h"
#include "core/active/detector_sensor.h"
#include "core/active/scene_observation.h"
#include "server/database_loader.h"
#include "server/planning_cache.h"
#include "server/session_mode.h"
#include "vantage/v1/session.pb.h"

namespace vantage::server {

// What ACTIVE sessions need of the server; every pointer outlives them.
struct ActiveBackend {
  std::shared_ptr<const LoadedDatabase> db;
  std::shared_ptr<const TemplateClassifier> classifier;
  PlanningCache* planning = nullptr;
  SceneObservationOptions observation;  // the recognizer's segmentation, the observation model's sensor
  ActiveSessionOptions session;         // per-session defaults (seed and step cap from the request)
  int max_hypotheses = 512;
  std::size_t max_pixels = 32u << 20;
};

// Checks the request (INVALID_ARGUMENT / NOT_FOUND naming the field,
// RESOURCE_EXHAUSTED over max_hypotheses) and makes the session; a
// NON_MYOPIC policy may be solved here (or loaded: request.pomdp_policy),
// and `stop_solve` (may be empty) ends such a solve with its status — the
// client gone, its deadline passed. Fills the mode's part of `response` (may
// be null: a session rebuilt from the store).
Result<std::unique_ptr<ModeSession>> CreateActiveSession(const ActiveBackend& backend,
                                                         const v1::CreateSessionRequest& request,
                                                         const StopCheck& stop_solve,
                                                         v1::CreateSessionResponse* response);

}  // namespace vantage::server
