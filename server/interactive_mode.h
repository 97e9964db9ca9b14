#pragma once
// INTERACTIVE sessions (dissertation sec. 6.4): the request's target, scene
// model and pusher become a core InteractiveSession; Observe feeds it the
// view and the push the robot executed, NextBestPush runs its rollouts on the
// server's worker pool, GetBelief reports the target's pose belief. Only
// proto ⇄ core translation lives here.
#include <memory>

#include "core/common/worker_pool.h"
#include "core/interactive/interactive_session.h"
#include "server/database_loader.h"
#include "server/session_mode.h"
#include "vantage/v1/session.pb.h"

namespace vantage::server {

struct InteractiveBackend {
  std::shared_ptr<const LoadedDatabase> db;  // its objects are the targets and scene models
  WorkerPool* pool = nullptr;                // the rollout workers, shared by the sessions
  InteractiveOptions defaults;               // the server's; a request overrides some
  int max_particles = 2000;
  int max_candidates = 256;
  std::size_t max_pixels = 32u << 20;
};

// Checks the request (INVALID_ARGUMENT / NOT_FOUND naming the field,
// RESOURCE_EXHAUSTED over the limits) and makes the session; fills the mode's
// part of `response` (null when rebuilt from the store).
Result<std::unique_ptr<ModeSession>> CreateInteractiveSession(const InteractiveBackend& backend,
                                                              const v1::CreateSessionRequest& request,
                                                              v1::CreateSessionResponse* response);

}  // namespace vantage::server
